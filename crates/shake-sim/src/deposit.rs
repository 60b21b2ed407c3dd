//! The sequential deposit (docs/model.md section 4): spheres added one at a time
//! at a uniformly random (x, y) above the local top, each settled by the
//! kernel over the spheres already placed, which never move.

use crate::rng;
use packing_core::geometry::Vec3;
use packing_core::{BoxError, CellGrid, Packing, PeriodicBox, SettleError, Settler, Support};

/// Parameters of a sequential deposit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepositParams {
    /// Number of spheres. The paper's bed: 1300.
    pub n: usize,
    /// Repeat length L of the box in x and y. The paper's: 8.
    pub box_length: f64,
    /// Seed of the run's random stream.
    pub seed: u64,
}

impl Default for DepositParams {
    /// The paper's default bed: N = 1300 in L = 8, about 20 diameters deep.
    fn default() -> Self {
        Self {
            n: 1300,
            box_length: 8.0,
            seed: 1,
        }
    }
}

/// Why a deposit failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DepositError {
    /// A bad box length.
    #[error(transparent)]
    Box(#[from] BoxError),
    /// N = 0.
    #[error("the number of spheres n must be at least 1")]
    NoSpheres,
    /// The kernel failed.
    #[error(transparent)]
    Settle(#[from] SettleError),
}

/// Height above the local top at which a new sphere starts: enough to clear
/// everything within one diameter horizontally. Starting higher would only
/// lengthen the vertical fall, which ends at the same first contact.
const DROP_CLEARANCE: f64 = 1.5;

/// Deposits `params.n` spheres sequentially. `progress(k)` is called after
/// every 1024 spheres and at the end with the number placed.
pub fn deposit(
    params: &DepositParams,
    mut progress: impl FnMut(usize),
) -> Result<Packing, DepositError> {
    if params.n == 0 {
        return Err(DepositError::NoSpheres);
    }
    let bbox = PeriodicBox::new(params.box_length)?;
    let mut rng = rng::stream(params.seed, 0);
    let mut packing = Packing::new(bbox);
    packing.pos.reserve(params.n);
    let mut grid = CellGrid::new(bbox, 1.0);
    let l = bbox.length();
    // The bed's height at the sequential packing's number density (volume
    // fraction 0.58 of unit spheres: 1.11 centres per unit volume), with a
    // tenth to spare; a taller bed still fits, the grid just grows.
    grid.reserve_height(1.1 * params.n as f64 / (1.11 * l * l) + 2.0);
    let mut settler = Settler::new();
    for k in 0..params.n {
        let x = l * rng::uniform(&mut rng);
        let y = l * rng::uniform(&mut rng);
        let top = grid.top_near(x, y, 1.0);
        let z = (top + DROP_CLEARANCE).max(0.5 + DROP_CLEARANCE);
        // Not in the grid until it rests: the kernel inserts it there, so the
        // column tops stay the heights of resting spheres.
        let id = packing.push(Vec3::new(x, y, z), Support::None);
        let mut tie = || rng::uniform(&mut rng);
        settler.settle(&mut packing, &mut grid, id.index(), &mut tie)?;
        if (k + 1) % 1024 == 0 {
            progress(k + 1);
        }
    }
    progress(params.n);
    Ok(packing)
}
