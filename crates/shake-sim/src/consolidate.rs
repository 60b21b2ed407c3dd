//! Phase 2, Monte Carlo consolidation: downhill-only hard-sphere moves.
//!
//! A trial picks a sphere uniformly at random and proposes `r + d a`, each
//! component of `a` uniform in [-1, 1]; it is accepted if it lowers the
//! sphere and overlaps nothing (spheres or base). A trial with `a_z >= 0`
//! cannot lower the sphere and is rejected without an overlap check (the same
//! algorithm, cheaper). Trials are counted in batches; after the first batch
//! whose acceptance falls below e the phase stops. N_MC counts every trial.
//!
//! Overlaps are checked against Verlet neighbour lists ([`SKIN`]) over
//! unwrapped positions, with an exact fallback for the trials the lists
//! cannot vouch for (see the private `Neighbours`): the accept/reject decisions are
//! exactly those of a check against every sphere, for every step d, without
//! a grid lookup for most trials at the paper's steps.

use crate::bed::Bed;
use crate::floor::{Floors, floor_of_pairs};
use crate::neighbours::Neighbours;
pub use crate::neighbours::{SKIN, skin_for};
use crate::phase::{ConsolidationReport, CycleError, Phase, PhaseKind, PhaseReport};
use crate::rng::Stream;
use crate::trial::{Trials, draw_trial};
use crate::wall_lists::WallLists;
use packing_core::geometry::Vec3;
use rand::{Rng, RngExt};

/// The Monte Carlo consolidation phase.
#[derive(Debug, Clone, Copy)]
pub struct Consolidation {
    /// Step size d.
    pub d: f64,
    /// Efficiency threshold e.
    pub e: f64,
    /// Trials per batch; `None` is one sweep (N trials), the default: the
    /// natural unit in which every sphere gets one trial on average.
    pub batch: Option<u64>,
    /// How the trials are made: one stream over the bed, or domains on
    /// several cores.
    pub scheme: Scheme,
}

/// How the consolidation makes its trials.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Scheme {
    /// One stream of trials over the whole bed, each picking a sphere of
    /// the bed uniformly (docs/model.md section 5): the paper's, the default.
    #[default]
    Serial,
    /// The checkerboard of domains consolidated in parallel
    /// ([`crate::checkerboard`]): the batch is rounded up to whole sweeps,
    /// and needs a box of at least [`crate::checkerboard::MIN_BOX`].
    Checkerboard,
    /// The serial scheme's chain, its trials drawn only as far as they can
    /// go: a trial whose downward component lies below its sphere's floor
    /// ([`crate::floor`]) is counted as rejected without drawing its
    /// horizontal components. The same trials in law, accepted with the
    /// same probabilities and moves, from another sequence of draws
    /// (docs/model.md section 5.2).
    Floored,
}

impl Scheme {
    /// The scene's name of the scheme.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Serial => "serial",
            Scheme::Checkerboard => "checkerboard",
            Scheme::Floored => "floored",
        }
    }
}

/// Trials drawn ahead of their decisions, whose memory is touched together
/// (see the phase's loop): enough to keep a core's misses in flight at
/// once, few enough that what they touch is still cached when they run.
const AHEAD: u64 = 32;

/// Spheres above which the trials' memory is touched ahead: below, the
/// lists and positions (some 200 bytes a sphere) stay in a core's 1 MiB
/// cache and the touching is pure overhead (1.55e7 against 1.78e7 trials/s
/// at N = 1300, this machine).
const TOUCH_ABOVE: usize = 5000;

/// One Monte Carlo trial that reached the overlap check or a floor (trials
/// with `a_z >= 0` are rejected before, and so are the floored scheme's
/// trials that do not land): the trial's number in the phase (from 0, over
/// every trial), the sphere, where it would go (unwrapped), and whether it
/// went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// Number of the trial among all trials of the phase, from 0.
    pub index: u64,
    /// The sphere moved.
    pub sphere: u32,
    /// The proposed centre, unwrapped.
    pub to: Vec3,
    /// Accepted: lower, and overlapping neither a sphere nor the base.
    pub accepted: bool,
    /// Rejected by the sphere's floor ([`crate::floor`]) without an overlap
    /// check (the serial scheme).
    pub by_floor: bool,
}

impl Consolidation {
    /// The phase by the serial scheme, or the floored one where `scheme`
    /// says so (the checkerboard's is [`crate::checkerboard`]), calling
    /// `observe` with every trial that reached the overlap check or a
    /// floor, in order: what tests compare against a check against every
    /// sphere. [`Phase::apply`] of these schemes is this with an observer
    /// that does nothing (compiled away).
    pub fn apply_observed(
        &self,
        bed: &mut Bed,
        rng: &mut Stream,
        observe: impl FnMut(Trial),
    ) -> Result<ConsolidationReport, CycleError> {
        // Unit spheres take the arithmetic of unit spheres (contact distance
        // 1, no radius read); a bed with sizes the same chain with each
        // pair's contact distance.
        if bed.packing.all_unit() {
            self.run::<true>(bed, rng, observe)
        } else {
            self.run::<false>(bed, rng, observe)
        }
    }

    fn run<const UNIT: bool>(
        &self,
        bed: &mut Bed,
        rng: &mut Stream,
        mut observe: impl FnMut(Trial),
    ) -> Result<ConsolidationReport, CycleError> {
        let n = bed.packing.len();
        let batch = self.batch.unwrap_or(n as u64).max(1);
        // Moves are made on unwrapped positions, checked against neighbour
        // lists; the packing and its grid are brought up to date at the end.
        let mut walk = Walk::<UNIT>::new(bed, self.d);
        let floored = self.scheme == Scheme::Floored;
        let (mut trials, mut accepted_total) = (0u64, 0u64);
        let mut ahead: Vec<(u64, usize, Vec3)> = Vec::with_capacity(AHEAD as usize);
        let last_acceptance = loop {
            let mut accepted = 0u64;
            if floored {
                // Each trial drawn as far as its sphere's floor lets it go,
                // and decided before the next is drawn (a decision can
                // forget a floor). The stream's state in a local, which the
                // compiler keeps in registers.
                let mut stream = rng.clone();
                for t in 0..batch {
                    // One draw: the sphere from its high half, whether the
                    // trial lands from its low half.
                    let draw = stream.next_u64();
                    let i = crate::rng::index_of_draw(&mut stream, draw, n);
                    if !walk.floors.lands(i, draw as u32) {
                        continue;
                    }
                    let dz = walk.floors.drawn_floor(i) * (1.0 - stream.random::<f64>());
                    let (dx, dy) = (
                        self.d * (2.0 * stream.random::<f64>() - 1.0),
                        self.d * (2.0 * stream.random::<f64>() - 1.0),
                    );
                    let step = Vec3::new(dx, dy, dz);
                    accepted += u64::from(walk.decide(trials + t, i, step, &mut observe));
                }
                *rng = stream;
            } else {
                let mut start = 0u64;
                while start < batch {
                    // The next trials of the batch are drawn first (the draws
                    // do not depend on the decisions, and never reach past
                    // the batch, after which the phase may stop) and the
                    // memory they will read is touched all at once, so that
                    // its cache misses overlap instead of coming one trial
                    // after another.
                    ahead.clear();
                    let end = batch.min(start + AHEAD);
                    // The stream's state in a local for the draws, which the
                    // compiler then keeps in registers (through `rng` it went
                    // to memory and back at every draw); the same draws.
                    let mut stream = rng.clone();
                    for t in start..end {
                        if let Some((i, step)) = draw_trial(&mut stream, n, self.d) {
                            ahead.push((t, i, step));
                        }
                    }
                    *rng = stream;
                    start = end;
                    if n > TOUCH_ABOVE {
                        walk.nb.touch(&ahead, &walk.upos);
                    }
                    for &(t, i, step) in &ahead {
                        if !walk.floors.at_or_above(i, step.z) {
                            // Below the floor: the overlap check would reject
                            // it, and the serial scheme's draws are made.
                            observe(Trial {
                                index: trials + t,
                                sphere: i as u32,
                                to: walk.upos[i] + step,
                                accepted: false,
                                by_floor: true,
                            });
                            continue;
                        }
                        accepted += u64::from(walk.decide(trials + t, i, step, &mut observe));
                    }
                }
            }
            trials += batch;
            accepted_total += accepted;
            let acceptance = accepted as f64 / batch as f64;
            walk.floors.set_tail(acceptance);
            if acceptance < self.e {
                break acceptance;
            }
        };
        write_back(bed, &walk.upos);
        bed.rebuild_grid();
        Ok(ConsolidationReport {
            trials,
            accepted: accepted_total,
            last_acceptance,
            phi_bed: bed.bed_volume_fraction(),
        })
    }
}

/// No sphere has rejected a trial of this one yet.
const NO_BLOCKER: u32 = u32::MAX;

/// What the serial and floored schemes' trials read and change: the
/// unwrapped centres, their neighbour lists and their floors.
struct Walk<const UNIT: bool> {
    upos: Vec<Vec3>,
    /// Each sphere's radius (empty when `UNIT`): the height of its centre
    /// on the base.
    radius: Vec<f64>,
    nb: Neighbours,
    floors: Floors,
    /// The walls near each sphere, in a container (none in a periodic
    /// bed): a trial through a wall is rejected. In a container nothing
    /// wraps, so unwrapped centres are the walls' coordinates.
    walls: Option<WallLists>,
    /// The sphere that rejected each sphere's last rejected trial (a list
    /// test), or [`NO_BLOCKER`]: tested first.
    blocker: Vec<u32>,
    d: f64,
    half_skin2: f64,
    /// Whether every step, up to sqrt(3) d long, stays within half a skin
    /// of where it starts (every d up to 0.5, see [`skin_for`]).
    short_steps: bool,
}

impl<const UNIT: bool> Walk<UNIT> {
    fn new(bed: &Bed, d: f64) -> Self {
        let n = bed.packing.len();
        let upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
        let skin = skin_for(d);
        let radius = if UNIT {
            Vec::new()
        } else {
            bed.packing.radius.clone()
        };
        let nb = Neighbours::build(bed.packing.bbox, &upos, &radius, skin);
        let half_skin2 = 0.25 * skin * skin;
        let short_steps = 3.0 * d * d <= half_skin2;
        let walls = WallLists::new(
            &bed.packing.container,
            &upos,
            if UNIT { &[0.5] } else { &bed.packing.radius },
        );
        Self {
            upos,
            radius,
            nb,
            // A floor needs a list that vouches for the sphere's whole cube
            // of trials (see `floor_due`).
            floors: Floors::new(n, d, short_steps),
            blocker: vec![NO_BLOCKER; n],
            walls,
            d,
            half_skin2,
            short_steps,
        }
    }

    /// Decides trial number `t`, sphere i moved by `step` (lower), against
    /// the base and every sphere, makes the move if it is accepted, and
    /// keeps the lists and floors up to date; true if accepted.
    /// (Inlined into each scheme's loop: outlined, its call and the spills
    /// around it cost the literal setting 12 % of its Monte Carlo time.)
    #[inline(always)]
    fn decide(&mut self, t: u64, i: usize, step: Vec3, observe: &mut impl FnMut(Trial)) -> bool {
        let nb = &mut self.nb;
        let r = self.upos[i] + step;
        // The base first: a trial below it needs no neighbour work.
        let mut within_skin = true;
        let on_base = if UNIT { 0.5 } else { self.radius[i] };
        let from = self.upos[i];
        let ok = r.z >= on_base
            && self
                .walls
                .as_mut()
                .is_none_or(|w| w.admits(i, &from, &r, on_base))
            && {
                within_skin = (r - nb.reference(i)).norm_squared() <= self.half_skin2;
                if !within_skin && self.short_steps {
                    // The list cannot vouch for this trial, but a list made
                    // where the sphere is can (moving a reference changes no
                    // decision). Cheaper than asking the grid: a sphere jammed
                    // at the edge of its skin would send every outward trial
                    // there (15 % of the phase at d = 0.01).
                    nb.refresh(i, self.upos[i]);
                    within_skin = (r - nb.reference(i)).norm_squared() <= self.half_skin2;
                }
                !if within_skin {
                    // The sphere that rejected this sphere's last trial first:
                    // near the end of a consolidation it is nearly always the
                    // one in the way again. An overlap with it is an overlap, so
                    // this orders the tests and decides nothing (where entries
                    // carry shifts, its image would have to be looked up: no hint).
                    // Only in the tail: before it the sphere in the way changes
                    // from trial to trial and the extra test costs more than it
                    // saves.
                    if !self.floors.tail() {
                        nb.overlapped_listed::<UNIT>(i, &r, &self.upos).is_some()
                    } else {
                        let hint = self.blocker[i];
                        if hint != NO_BLOCKER
                            && !nb.wide
                            && nb.overlaps_nearest(
                                &r,
                                &self.upos[hint as usize],
                                nb.sigma::<UNIT>(i, hint as usize),
                            )
                        {
                            true
                        } else {
                            let found = nb.overlapped_listed::<UNIT>(i, &r, &self.upos);
                            if let Some(j) = found {
                                self.blocker[i] = j;
                            }
                            found.is_some()
                        }
                    }
                } else {
                    nb.overlaps_any::<UNIT>(i, &r, &self.upos)
                }
            };
        observe(Trial {
            index: t,
            sphere: i as u32,
            to: r,
            accepted: ok,
            by_floor: false,
        });
        if !ok {
            if self.floors.missed(i) {
                self.floor_due(i);
            }
            return false;
        }
        if let Some(w) = &mut self.walls {
            w.moved(i, (r - from).norm());
        }
        self.upos[i] = r;
        // The move can open room for the sphere, and for the spheres whose
        // floors rest on it, which are on its list before the move and,
        // after a refresh, after (no list is read while no floor exists).
        let floors = &mut self.floors;
        floors.forget(i);
        let any = floors.any();
        if any {
            self.nb.listed(i).for_each(|j| floors.moved_near(j, i));
        }
        if !within_skin {
            self.nb.refresh(i, r);
            if any {
                self.nb.listed(i).for_each(|j| floors.moved_near(j, i));
            }
        }
        true
    }

    /// Computes sphere i's floor ([`crate::floor`]) from its listed
    /// neighbours, once its list vouches for every trial of its cube: each
    /// within half the skin of its reference, where the list is exact
    /// (refreshed at the sphere first if need be; a refresh changes no
    /// decision).
    fn floor_due(&mut self, i: usize) {
        let p = self.upos[i];
        if p.x.abs().max(p.y.abs()).max(p.z.abs()) > crate::floor::COORDINATE_LIMIT {
            return;
        }
        let (d, half_skin2) = (self.d, self.half_skin2);
        let vouches = |nb: &Neighbours| {
            let reach = (p - nb.reference(i)).norm() + 3f64.sqrt() * d * (1.0 + 1e-9);
            reach * reach <= half_skin2
        };
        if !vouches(&self.nb) {
            self.nb.refresh(i, p);
            if !vouches(&self.nb) {
                return;
            }
        }
        self.nb.offsets(i, &p, &self.upos, &mut self.floors.scratch);
        let (nb, w) = (&self.nb, self.nb.width());
        // Each listed neighbour at its own contact distance (1 when UNIT).
        let sigma2 = |k: usize| {
            let s = nb.sigma::<UNIT>(i, nb.entries(i)[k * w] as usize);
            s * s
        };
        let base = if UNIT { 0.5 } else { self.radius[i] };
        let floor = floor_of_pairs(&self.floors.scratch, sigma2, p.z - base, d);
        self.floors.set(i, &floor, d, |k| nb.entries(i)[k * w]);
    }
}

impl Phase for Consolidation {
    fn kind(&self) -> PhaseKind {
        PhaseKind::Consolidation
    }

    fn apply(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<PhaseReport, CycleError> {
        match self.scheme {
            Scheme::Serial | Scheme::Floored => self.apply_observed(bed, rng, |_| {}),
            Scheme::Checkerboard => {
                let trials = Trials {
                    d: self.d,
                    e: self.e,
                    batch: self.batch,
                };
                crate::checkerboard::consolidate(&trials, bed, rng)
            }
        }
        .map(PhaseReport::Consolidation)
    }
}

/// Puts unwrapped positions back into the packing (wrapped, with images).
pub(crate) fn write_back(bed: &mut Bed, upos: &[Vec3]) {
    for (i, u) in upos.iter().enumerate() {
        let (x, ix) = bed.packing.bbox.wrap_coord(u.x);
        let (y, iy) = bed.packing.bbox.wrap_coord(u.y);
        bed.packing.pos[i] = Vec3::new(x, y, u.z);
        bed.packing.image[i] = [ix, iy];
    }
}
