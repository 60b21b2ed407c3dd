//! What a bed of a given size needs in memory, known before any work, so
//! that a size the machine cannot hold is refused up front rather than met
//! by an allocation failure halfway through a run.
//!
//! The cell grid covers the box's L x L columns whatever the number of
//! spheres, so a thin bed in a wide box pays for its columns; a deep bed
//! pays for its spheres. Both are counted, for the deepest the bed gets (a
//! dilation lifts every height by 1 + eps) and for the two grids a cycle
//! holds at once (the bed's, and the Monte Carlo's grid of references).

use packing_core::GridSize;

/// Bytes per sphere of everything that is not a grid, for a run with its
/// tables: positions, images and supports, the Monte Carlo's unwrapped
/// positions, references and neighbour lists, the kernel's buffers, the
/// frame as an Arrow batch and its Parquet encoding. Measured as the peak
/// resident memory of `powder run` (two cycles at eps = 0.5): 16 MB at
/// N = 1300 in L = 8, 43 MB at N = 20,000 and 101 MB at N = 80,000 in
/// L = 32, so 1.08 kB per sphere grids included; with this figure the
/// footprint of the last is 98 MB.
pub const BYTES_PER_SPHERE: f64 = 1000.0;

/// Sphere centres per unit volume that an estimate of a bed's height
/// assumes: a volume fraction of 0.5 (a deposit holds 0.58 in its bulk, less
/// at its base and top), so the height is an overestimate.
const LOW_NUMBER_DENSITY: f64 = 0.5 * 6.0 / std::f64::consts::PI;

/// The memory a bed of `n` spheres in a box of side `box_length`, shaken at
/// intensities up to `max_eps` (0 for a deposit alone), takes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// The cell grid of the deepest configuration.
    pub grid: GridSize,
    /// The checkerboard's board ([`crate::checkerboard::board_bytes`]) of
    /// the deepest configuration, if a stage takes that scheme, else 0.
    pub board: f64,
    /// Bytes in all: two grids, the board and the spheres.
    pub bytes: f64,
}

impl Footprint {
    /// The footprint of a run of `n` spheres in a box of side `box_length`
    /// shaken at intensities up to `max_eps`.
    pub fn of(n: usize, box_length: f64, max_eps: f64) -> Self {
        let grid = GridSize::of(box_length, 1.0, deepest_top(n, box_length, max_eps));
        Self {
            grid,
            board: 0.0,
            bytes: 2.0 * grid.bytes + n as f64 * BYTES_PER_SPHERE,
        }
    }

    /// The footprint with the checkerboard's board added (a run with a
    /// stage of `mc = "checkerboard"`): counted, the board is the largest
    /// part of such a footprint at N = 1e5, L = 70.2 (31 MiB, against two
    /// grids of 11 MiB), since every column has room for the densest
    /// packing of its height.
    pub fn with_checkerboard(mut self, n: usize, box_length: f64, max_eps: f64) -> Self {
        self.board =
            crate::checkerboard::board_bytes(box_length, deepest_top(n, box_length, max_eps));
        self.bytes += self.board;
        self
    }
}

/// The height the deepest configuration's centres may reach: the bed at
/// [`LOW_NUMBER_DENSITY`], a diameter above and below, dilated by
/// `max_eps`.
fn deepest_top(n: usize, box_length: f64, max_eps: f64) -> f64 {
    let height = n as f64 / (LOW_NUMBER_DENSITY * box_length * box_length) + 2.0;
    height * (1.0 + max_eps.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_bed_is_small_and_absurd_boxes_are_huge_but_finite_or_infinite() {
        let paper = Footprint::of(1300, 8.0, 0.5);
        assert!(paper.bytes < 1e8 && paper.grid.codes_fit(), "{paper:?}");
        assert_eq!(paper.grid.columns, 64.0);
        // A box of 1e5: 1e10 columns, terabytes, whatever the spheres.
        let wide = Footprint::of(100, 1e5, 0.5);
        assert!(wide.bytes > 1e12 && !wide.grid.codes_fit(), "{wide:?}");
        // 1e300 overflows to infinity in f64: still refused, never wrapped.
        let absurd = Footprint::of(100, 1e300, 0.5);
        assert!(absurd.bytes > 1e15, "{absurd:?}");
        // Four billion spheres: terabytes of spheres.
        let many = Footprint::of(4_000_000_000, 8.0, 0.0);
        assert!(many.bytes > 1e12, "{many:?}");
        // The checkerboard's board: about four grids' worth, and finite.
        let board = Footprint::of(100_000, 70.2, 0.5).with_checkerboard(100_000, 70.2, 0.5);
        assert!(
            board.board > 2.0 * board.grid.bytes && board.board < 1e9,
            "{board:?}"
        );
        let absurd = Footprint::of(100, 1e300, 0.5).with_checkerboard(100, 1e300, 0.5);
        assert!(absurd.bytes > 1e15, "{absurd:?}");
        // Dilation deepens the grid.
        assert!(Footprint::of(1300, 8.0, 100.0).grid.layers > 50.0 * paper.grid.layers);
    }
}
