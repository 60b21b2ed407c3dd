//! The Monte Carlo consolidation on several cores: the checkerboard scheme
//! of massively parallel hard-particle Monte Carlo (Anderson, Jankowski,
//! Grubb, Engel and Glotzer, J. Comput. Phys. 254, 27 (2013)), with the
//! downhill rule of docs/model.md section 5, phase 2.
//!
//! **The board.** The spheres are kept, for the whole phase, in square
//! columns of side `a = L / n` just over one diameter (`n = floor(L / (1 +
//! CELL_SLACK))`), each column holding its spheres' positions sorted by
//! layer (of height `LAYER`, half a diameter) in a fixed number of slots: so many that
//! non-overlapping spheres can never fill them ([`column_capacity`]).
//! Every sphere within one diameter of a point lies in the 3 x 3 columns
//! around the point's, in one run of layers each, and a move is written in
//! place (or into the layer or column it enters): nothing is binned or
//! gathered again, batch after batch.
//!
//! **The scheme.** Each batch, the board's columns are cut into `m x m`
//! square domains of whole cells (`m` even, [`domains_per_side`]), the cut
//! shifted by a whole number of cells drawn uniformly in each of x and y,
//! so that no sphere sits at a domain edge for long. The domains are
//! coloured by the parities of their column and row; the four colours are
//! taken in turn, and the domains of one colour are consolidated at once,
//! each by its own Monte Carlo: `K n_D` trials (n_D its spheres, K the
//! batch in sweeps), each picking one of its spheres uniformly and
//! proposing `r + d a` as the serial phase does; accepted if lower, above
//! the base, overlapping nothing, **and still inside the domain**. Two
//! domains of one colour are a whole domain apart (at least a cell, wider
//! than a sphere), so spheres kept inside them can never touch, and a
//! domain reads no cell beyond the ring of cells around it, which belongs
//! to frozen domains: each domain's decisions are exact, and independent of
//! the others'. (The domains of a colour write disjoint cells of one shared
//! board; its slots are atomics read and written with `Relaxed` ordering,
//! which compile to plain loads and stores, and the colours are ordered by
//! rayon's joins.)
//!
//! **Determinism.** A batch draws a key and its shift from the cycle's
//! stream; domain k of colour c draws from `rng::stream(key, 4 k + c)`. A
//! domain's decisions depend only on the board, its cells' order and its
//! stream, so the result depends on the scene (through `m` and `n`, derived
//! from L) and the seed, never on the number of threads.
//!
//! **What differs from the serial phase**: the order of trials (domain by
//! domain, colour by colour, rather than one stream over the bed), and the
//! trials rejected for leaving their domain (a fraction about `2 d / w` of
//! the lateral steps near an edge; the stop counts them as rejections).
//! Measured against the serial scheme on the paper's bed in docs/scale.md.

use crate::bed::Bed;
use crate::phase::{ConsolidationReport, CycleError};
use crate::rng::{Stream, index, stream};
use crate::trial::Trials;
use rand::RngExt;
use rayon::prelude::*;

mod board;

use board::{Board, Domain};
pub use board::{board_bytes, column_capacity};

/// The domain width the scheme aims at: wide enough that the frozen ring
/// around a domain (one cell) is not most of what it reads, narrow enough
/// that a bed of 1e4 spheres has tens of domains per colour to share
/// between threads.
pub const TARGET_WIDTH: f64 = 4.0;

/// Domains per side for a box of side `l`: the even number whose width is
/// nearest [`TARGET_WIDTH`] from above, at least 2 (so one domain per colour
/// below L = 16).
pub fn domains_per_side(l: f64) -> usize {
    (2 * (l / (2.0 * TARGET_WIDTH)).floor() as usize).max(2)
}

/// The smallest box the scheme takes: two domains per side, each at least
/// a cell wide and the board at least three cells a side.
pub const MIN_BOX: f64 = 4.0;

/// The consolidation by the checkerboard scheme (see the module).
pub(crate) fn consolidate(
    c: &Trials,
    bed: &mut Bed,
    rng: &mut Stream,
) -> Result<ConsolidationReport, CycleError> {
    let n = bed.packing.len();
    let l = bed.packing.bbox.length();
    assert!(
        l >= MIN_BOX,
        "the checkerboard scheme needs a box of at least {MIN_BOX}"
    );
    if !bed.packing.all_unit() {
        return Err(CycleError::Unsupported(
            "mc = \"checkerboard\" takes unit spheres only; use \"serial\" with sizes".into(),
        ));
    }
    let board = Board::new(bed)?;
    let m = domains_per_side(l);
    assert!(m <= board.n, "{m} domains a side on {} cells", board.n);
    let edges: Vec<usize> = (0..=m).map(|j| j * board.n / m).collect();
    let sweeps = c.batch.unwrap_or(n as u64).max(1).div_ceil(n.max(1) as u64);
    let (mut trials, mut accepted_total) = (0u64, 0u64);
    let last_acceptance = loop {
        let key = rng.random::<u64>();
        let shift = [index(rng, board.n), index(rng, board.n)];
        let domain = |k: usize| {
            let (jx, jy) = (k % m, k / m);
            Domain {
                x0: (edges[jx] + shift[0]) % board.n,
                wx: edges[jx + 1] - edges[jx],
                y0: (edges[jy] + shift[1]) % board.n,
                wy: edges[jy + 1] - edges[jy],
            }
        };
        let mut accepted = 0u64;
        for colour in 0..4 {
            let active: Vec<usize> = (0..m * m)
                .filter(|&k| (k % m) % 2 + 2 * ((k / m) % 2) == colour)
                .collect();
            accepted += active
                .par_iter()
                .map(|&k| {
                    let mut s = stream(key, 4 * k as u64 + colour as u64);
                    board.run_domain(&domain(k), c.d, sweeps, &mut s)
                })
                .sum::<u64>();
        }
        let batch = sweeps * n as u64;
        trials += batch;
        accepted_total += accepted;
        let acceptance = accepted as f64 / batch as f64;
        if acceptance < c.e {
            break acceptance;
        }
    };
    board.write_back(bed);
    bed.rebuild_grid();
    Ok(ConsolidationReport {
        trials,
        accepted: accepted_total,
        last_acceptance,
        phi_bed: bed.bed_volume_fraction(),
    })
}

#[cfg(test)]
mod tests;
