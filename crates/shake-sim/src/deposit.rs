//! The sequential deposit (docs/model.md section 4): spheres added one at a time
//! at a uniformly random (x, y) above the local top, each settled by the
//! kernel over the spheres already placed, which never move.

use crate::rng;
use crate::sizes::{Place, SizeError, Sizes, radius_of};
use packing_core::container::ContainerError;
use packing_core::geometry::Vec3;
use packing_core::{
    BoxError, CellGrid, Container, ContainerKind, Packing, PeriodicBox, SettleError, Settler,
    Support,
};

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
    /// Sizes the engine does not support.
    #[error(transparent)]
    Sizes(#[from] SizeError),
    /// A container that cannot be built.
    #[error(transparent)]
    Container(#[from] ContainerError),
    /// An intruder placed outside the container.
    #[error("an intruder at x = {x}, y = {y} (diameter {diameter}) lies outside the container")]
    IntruderOutside {
        /// Its x.
        x: f64,
        /// Its y.
        y: f64,
        /// Its diameter.
        diameter: f64,
    },
}

/// Height above the local top at which a new sphere starts: enough to clear
/// everything within one diameter horizontally. Starting higher would only
/// lengthen the vertical fall, which ends at the same first contact.
const DROP_CLEARANCE: f64 = 1.5;

/// Deposits `params.n` spheres of the unit diameter sequentially.
/// `progress(k)` is called after every 1024 spheres and at the end with the
/// number placed.
pub fn deposit(
    params: &DepositParams,
    progress: impl FnMut(usize),
) -> Result<Packing, DepositError> {
    deposit_sized(params, &Sizes::default(), progress)
}

/// Deposits `params.n` spheres, `sizes`'s intruders among them and the
/// others' diameters drawn from its distribution: the intruders on the base
/// first, where they rest, then the drawn spheres in their seeded order,
/// each dropped at a uniformly random (x, y) from above everything it
/// could touch; an intruder at a height is dropped at its (x, y) once the
/// highest centre has reached that height. Unit spheres without intruders
/// are the paper's deposit, bit for bit.
pub fn deposit_sized(
    params: &DepositParams,
    sizes: &Sizes,
    mut progress: impl FnMut(usize),
) -> Result<Packing, DepositError> {
    if params.n == 0 {
        return Err(DepositError::NoSpheres);
    }
    let bbox = PeriodicBox::new(params.box_length)?;
    if sizes.is_unit() {
        return unit_deposit(params, bbox, progress);
    }
    sizes.check(bbox.length())?;
    if sizes.intruders.len() >= params.n {
        return Err(DepositError::Sizes(SizeError::Intruders {
            intruders: sizes.intruders.len(),
            n: params.n,
        }));
    }
    let drawn = sizes.drawn_radii(params.n - sizes.intruders.len(), params.seed);
    let intruders: Vec<(f64, f64, f64, Place)> = sizes
        .intruders
        .iter()
        .map(|i| {
            let l = bbox.length();
            let (x, y) = (i.x.unwrap_or(0.5 * l), i.y.unwrap_or(0.5 * l));
            (x, y, radius_of(i.diameter), i.place)
        })
        .collect();
    let radii = drawn.iter().copied().chain(intruders.iter().map(|i| i.2));
    let grid = CellGrid::for_radii(bbox, radii);
    let mut packing = Packing::new(bbox);
    packing.pos.reserve(params.n + intruders.len());
    let l = bbox.length();
    let mut bed = (packing, grid, Settler::new(), rng::stream(params.seed, 0));
    let pick = |bed: &mut Dropping, _: f64| {
        let x = l * rng::uniform(&mut bed.3);
        let y = l * rng::uniform(&mut bed.3);
        (x, y)
    };
    drop_all(&mut bed, &drawn, &intruders, pick, &mut progress)?;
    progress(params.n);
    Ok(bed.0)
}

/// A deposit under way: the packing, its grid, the kernel and the stream.
type Dropping = (Packing, CellGrid, Settler, rng::Stream);

/// Drops the intruders on the base, then the drawn spheres in their order,
/// each at the (x, y) `pick` draws for its radius, and the intruders at a
/// height once the highest centre has reached it (or on top at the end).
fn drop_all(
    bed: &mut Dropping,
    drawn: &[f64],
    intruders: &[(f64, f64, f64, Place)],
    mut pick: impl FnMut(&mut Dropping, f64) -> (f64, f64),
    progress: &mut impl FnMut(usize),
) -> Result<(), SettleError> {
    for &(x, y, r, place) in intruders {
        if place == Place::Base {
            drop_sized(bed, x, y, r, Some(r))?;
        }
    }
    let mut waiting: Vec<(f64, f64, f64, f64)> = intruders
        .iter()
        .filter_map(|&(x, y, r, place)| match place {
            Place::Height(h) => Some((x, y, r, h)),
            Place::Base => None,
        })
        .collect();
    for (k, &r) in drawn.iter().enumerate() {
        while let Some(&(x, y, ri, h)) = waiting.first() {
            if bed.0.max_height() < h {
                break;
            }
            drop_sized(bed, x, y, ri, None)?;
            waiting.remove(0);
        }
        let (x, y) = pick(bed, r);
        drop_sized(bed, x, y, r, None)?;
        if (k + 1) % 1024 == 0 {
            progress(k + 1);
        }
    }
    // An intruder higher than the bed grew: dropped on top.
    for (x, y, ri, _) in waiting {
        drop_sized(bed, x, y, ri, None)?;
    }
    Ok(())
}

/// Drops a sphere of radius `r` at `(x, y)`, from height `z` or (None) from
/// above everything it could touch with half a diameter to spare, and
/// settles it with the deposit's stream as the tie-break source.
fn drop_sized(
    (packing, grid, settler, rng): &mut Dropping,
    x: f64,
    y: f64,
    r: f64,
    z: Option<f64>,
) -> Result<(), SettleError> {
    let z = z.unwrap_or_else(|| drop_height(grid, x, y, r));
    let id = packing.push_sized(Vec3::new(x, y, z), r, Support::None);
    let mut tie = || rng::uniform(rng);
    settler.settle(packing, grid, id.index(), &mut tie)?;
    Ok(())
}

/// Deposits `params.n` spheres, as [`deposit_sized`] does, into the
/// container `kind` (whose period replaces `params.box_length`). Each drawn
/// sphere is dropped at a uniformly random point of the container's
/// cross-section at its drop height (drawn in the bounding square and drawn
/// again until inside); intruders without x and y go on the container's
/// axis. The periodic kind is [`deposit_sized`] itself.
pub fn deposit_in(
    params: &DepositParams,
    sizes: &Sizes,
    kind: &ContainerKind,
    mut progress: impl FnMut(usize),
) -> Result<Packing, DepositError> {
    if *kind == ContainerKind::Periodic {
        return deposit_sized(params, sizes, progress);
    }
    if params.n == 0 {
        return Err(DepositError::NoSpheres);
    }
    let largest = sizes.range().1;
    let container = Container::new(*kind, largest)?;
    let mut packing = Packing::in_container(container)?;
    let bbox = packing.bbox;
    sizes.check(bbox.length())?;
    if sizes.intruders.len() >= params.n {
        return Err(DepositError::Sizes(SizeError::Intruders {
            intruders: sizes.intruders.len(),
            n: params.n,
        }));
    }
    let l = bbox.length();
    let drawn = sizes.drawn_radii(params.n - sizes.intruders.len(), params.seed);
    let mut intruders: Vec<(f64, f64, f64, Place)> = Vec::new();
    for i in &sizes.intruders {
        let (x, y) = (i.x.unwrap_or(0.5 * l), i.y.unwrap_or(0.5 * l));
        let r = radius_of(i.diameter);
        let z = match i.place {
            Place::Base => r,
            Place::Height(h) => h.max(r),
        };
        if !packing.container.admits(&Vec3::new(x, y, z), r) {
            return Err(DepositError::IntruderOutside {
                x,
                y,
                diameter: i.diameter,
            });
        }
        intruders.push((x, y, r, i.place));
    }
    let radii = drawn.iter().copied().chain(intruders.iter().map(|i| i.2));
    let grid = CellGrid::for_radii(bbox, radii);
    packing.pos.reserve(params.n);
    let mut bed = (packing, grid, Settler::new(), rng::stream(params.seed, 0));
    let pick = |bed: &mut Dropping, r: f64| loop {
        let x = l * rng::uniform(&mut bed.3);
        let y = l * rng::uniform(&mut bed.3);
        let z = drop_height(&bed.1, x, y, r);
        if bed.0.container.admits(&Vec3::new(x, y, z), r) {
            break (x, y);
        }
    };
    drop_all(&mut bed, &drawn, &intruders, pick, &mut progress)?;
    progress(params.n);
    Ok(bed.0)
}

/// The height a sphere of radius `r` is dropped from at `(x, y)`: above
/// everything it could touch, with half a diameter to spare.
fn drop_height(grid: &CellGrid, x: f64, y: f64, r: f64) -> f64 {
    grid.clear_height(x, y, r).max(r) + DROP_CLEARANCE - 1.0
}

/// The paper's deposit of unit spheres.
fn unit_deposit(
    params: &DepositParams,
    bbox: PeriodicBox,
    mut progress: impl FnMut(usize),
) -> Result<Packing, DepositError> {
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
