//! The floor of a sphere's Monte Carlo moves: a depth below which no trial of
//! that sphere can be accepted, proven from where its neighbours are, so
//! that the consolidation rejects the trials below it without an overlap
//! check (docs/model.md section 5.2). A floor changes no decision and draws
//! no random number: a trial below it would be rejected by the overlap check
//! too, so a run's bits are those of the check alone. Near the end of a
//! consolidation almost every trial is rejected, most of them by a
//! neighbour under the sphere, and a floor rejects them at the cost of one
//! comparison.
//!
//! **Why a floor is true.** A trial moves sphere i by `δ` in the cube
//! `[-d, d]^3` and is accepted only if `δ_z < 0`, the centre stays at or
//! above the base, and `|δ - c_j| >= 1` for every neighbour j at offset
//! `c_j` (from i's centre to j's; with sizes, `|δ - c_j| >= s_j`, the
//! pair's contact distance, in place of 1 throughout). Over a box B of
//! moves in which `|δ|^2 <= M`, the last condition implies the half-space
//! `c_j·δ <= b_j = (M + |c_j|^2 - 1) / 2`, since
//! `|δ - c_j|^2 = |δ|^2 - 2 c_j·δ + |c_j|^2`. For any weights `λ_j >= 0`, an
//! accepted `δ` in B then has
//! `δ_z >= δ_z + Σ λ_j (c_j·δ - b_j) = w·δ - Σ λ_j b_j >= min_B w·δ - Σ λ_j b_j`
//! with `w = e_z + Σ λ_j c_j` (weak duality of the linear program "lowest
//! `δ_z` over B and the half-spaces"). Any weights give a true floor;
//! good ones make `w` vanish, as the three neighbours a sphere rests on do
//! (`Σ λ_j c_j = -e_z` with every `λ_j >= 0` is what a stable support
//! triple is). The weights are searched among single neighbours, pairs and
//! triples; the search only decides how tight the floor is, never whether
//! it holds.

use packing_core::geometry::Vec3;

/// Added to every half-space's bound and taken off the floor, so that the
/// round-off of the overlap test and of the floor's own sums can never put
/// an accepted trial below the floor. Both round at the size of the
/// coordinates: a squared distance near 1 from centres at coordinates up
/// to [`COORDINATE_LIMIT`] is off by some 5e-13 at most, and the floor's
/// sums (terms below 1e-2) by far less. Not a tolerance of the physics: a
/// lower floor rejects fewer trials, and changes no decision.
const MARGIN: f64 = 1e-12;

/// The largest unwrapped coordinate of a sphere that gets a floor: beyond
/// it the round-off of the overlap test could exceed the floors' margin, and the
/// sphere's trials are all checked. A sphere would have to drift a hundred
/// boxes of side 8 to get there.
pub const COORDINATE_LIMIT: f64 = 1000.0;

/// Neighbours a floor considers at most: those whose half-space cuts the
/// box of moves, in the order given (leaving one out only lowers the floor).
const MOST: usize = 12;

/// A floor and the neighbours it rests on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Floor {
    /// Every accepted trial move `δ` has `δ_z >= depth`; between `-d`
    /// (nothing proven) and 0 (no move can be accepted).
    pub depth: f64,
    /// The neighbours whose weights are not zero (indices into the offsets
    /// given), in the first `witnesses` slots: the floor holds wherever the
    /// other neighbours go, so long as these and the sphere stay put.
    pub witness: [usize; 3],
    /// How many of `witness` are used (0: the floor is the cube's or the
    /// base's, and rests on no neighbour).
    pub witnesses: usize,
}

/// The floor of the moves of a unit sphere whose unit neighbours sit at
/// `offsets` (from its centre to theirs, every neighbour that a move of the
/// sphere within the cube could overlap) and whose centre is `above_base`
/// above the lowest height a centre may take.
pub fn floor_of_moves(offsets: &[Vec3], above_base: f64, d: f64) -> Floor {
    floor_of_pairs(offsets, |_| 1.0, above_base, d)
}

/// [`floor_of_moves`] with each neighbour `k` at its own squared contact
/// distance `sigma2(k)` (1 for unit spheres, the same arithmetic).
#[inline]
pub fn floor_of_pairs(
    offsets: &[Vec3],
    sigma2: impl Fn(usize) -> f64,
    above_base: f64,
    d: f64,
) -> Floor {
    // The box of moves that could be accepted: lower, and not through the base.
    // (Never above 0: a centre a tolerance below the base can go nowhere.)
    let lo_z = (-d).max(-above_base - MARGIN).min(0.0);
    let m = 2.0 * d * d + lo_z * lo_z;
    let mut cut: [(Vec3, f64); MOST] = [(Vec3::zeros(), 0.0); MOST];
    let mut from = [0usize; MOST];
    let mut k = 0;
    for (at, c) in offsets.iter().enumerate() {
        let b = 0.5 * (m + c.norm_squared() - sigma2(at)) + MARGIN;
        // The half-space's largest c·δ over the box: if it is within b, the
        // neighbour cannot be reached from the box, and its weight is 0.
        let reach = d * (c.x.abs() + c.y.abs()) + (c.z * lo_z).max(0.0);
        if reach > b && k < MOST {
            cut[k] = (*c, b);
            from[k] = at;
            k += 1;
        }
    }
    let cut = &cut[..k];
    // The floor of weights `lam` on the neighbours `idx`: min over the box of
    // w·δ, less the weighted bounds.
    let floor_of = |idx: &[usize], lam: &[f64]| -> f64 {
        let mut w = Vec3::new(0.0, 0.0, 1.0);
        let mut bound = 0.0;
        for (&j, &l) in idx.iter().zip(lam) {
            w += l * cut[j].0;
            bound += l * cut[j].1;
        }
        -d * (w.x.abs() + w.y.abs()) + (w.z * lo_z).min(0.0) - bound
    };
    let mut best = Floor {
        depth: lo_z,
        witness: [0; 3],
        witnesses: 0,
    };
    let mut take = |idx: &[usize], lam: &[f64]| {
        let depth = floor_of(idx, lam);
        if depth > best.depth {
            best.depth = depth;
            best.witnesses = idx.len();
            for (w, &j) in best.witness.iter_mut().zip(idx) {
                *w = from[j];
            }
        }
    };
    for (a, &(ca, _)) in cut.iter().enumerate() {
        if ca.z < 0.0 {
            take(&[a], &[-1.0 / ca.z]);
        }
        for (b, &(cb, _)) in cut.iter().enumerate().skip(a + 1) {
            // w_z = 0 and one horizontal component of w zero, the other
            // left to the box.
            for (pa, pb) in [(ca.x, cb.x), (ca.y, cb.y)] {
                let det = ca.z * pb - cb.z * pa;
                if det != 0.0 {
                    let lam = [-pb / det, pa / det];
                    if lam[0] >= 0.0 && lam[1] >= 0.0 {
                        take(&[a, b], &lam);
                    }
                }
            }
            for (c, &(cc, _)) in cut.iter().enumerate().skip(b + 1) {
                // Σ λ c = -e_z by Cramer's rule.
                let det = ca.dot(&cb.cross(&cc));
                if det != 0.0 {
                    let minus_z = Vec3::new(0.0, 0.0, -1.0);
                    let lam = [
                        minus_z.dot(&cb.cross(&cc)) / det,
                        ca.dot(&minus_z.cross(&cc)) / det,
                        ca.dot(&cb.cross(&minus_z)) / det,
                    ];
                    if lam.iter().all(|&l| l >= 0.0) {
                        take(&[a, b, c], &lam);
                    }
                }
            }
        }
    }
    // The box's own bound needs no margin: a step is never below -d, and
    // the base's bound has its margin.
    if best.witnesses > 0 {
        best.depth = (best.depth - MARGIN).max(lo_z).min(0.0);
    }
    best
}

/// Rejections of a sphere's trials (since its neighbourhood last changed)
/// after which its floor is computed: a floor costs about as much as some
/// tens of trials, and pays only for a sphere that goes on being rejected,
/// as nearly every sphere does near the end of a consolidation. A choice of
/// cost alone: floors change no decision.
pub const MISSES_BEFORE_FLOOR: u8 = 4;

/// The acceptance below which a consolidation is in its tail and floors are
/// computed: the paper's own threshold e. Before it most spheres move
/// again within a few trials, and a floor would be forgotten before it pays.
pub const TAIL_ACCEPTANCE: f64 = 0.01;

/// Half the range of a 32-bit draw: the floored scheme's trial goes down
/// when the low half of its draw is below this (see [`Floors::lands`]).
pub(crate) const HALF_LOW: u32 = 1 << 31;

/// The least low-half draw that lands at or above `depth`, and the floor it
/// stands for: a trial lands when its draw is from the least up to
/// [`HALF_LOW`], with the probability `depth / (-2 d)` or a little more
/// (never less, so that every trial below is rejected by the floor).
fn least_low(depth: f64, d: f64) -> (u32, f64) {
    let scale = HALF_LOW as f64;
    // One draw of slack for the rounding of this product.
    let least = ((scale * (1.0 + depth / d)).floor() as u32).saturating_sub(1);
    (least, drawn_floor(least, d))
}

/// The floor a least draw stands for: `-d (2^31 - least) / 2^31`.
fn drawn_floor(least: u32, d: f64) -> f64 {
    -d * f64::from(HALF_LOW - least) / HALF_LOW as f64
}

/// An unused witness slot.
const NONE: u32 = u32::MAX;

/// The witness of a floor that rests on no neighbour.
const ANY: u32 = u32::MAX - 1;

/// Every sphere's floor during one consolidation, each forgotten when the
/// sphere or a neighbour moves (a move can only open room for the sphere
/// when it is its own or that of a sphere that could be in its way).
pub(crate) struct Floors {
    /// The floor of each sphere's moves, or minus infinity where none is known.
    floor: Vec<f64>,
    /// For the floored scheme: the least low-half draw that lands
    /// ([`least_low`]), 0 where no floor is known (every trial that goes
    /// down lands), and the floor it stands for, whose depth the landing
    /// trials' downward components are drawn in.
    least_low: Vec<u32>,
    drawn: Vec<f64>,
    /// Whether floors are computed: only in a consolidation's tail (see
    /// [`Floors::set_tail`]).
    tail: bool,
    /// `-d`, the drawn floor where none is known.
    no_floor: f64,
    /// Whether any floor has been set in this consolidation (before, no
    /// move needs to forget any).
    any: bool,
    /// The spheres each floor rests on ([`Floor::witness`]), [`NONE`] in
    /// the slots not used; [`ANY`] in every slot for a floor that rests on
    /// none, which is forgotten when any neighbour moves (one may come
    /// close enough to prove a better floor).
    witness: Vec<[u32; 3]>,
    /// Rejections since the floor was forgotten, up to [`MISSES_BEFORE_FLOOR`].
    misses: Vec<u8>,
    /// The neighbours' offsets of the floor being computed.
    pub(crate) scratch: Vec<Vec3>,
    enabled: bool,
}

impl Floors {
    /// No floor known for any of `n` spheres; `enabled` false makes every
    /// call a no-op (steps too long for the lists to vouch for a whole cube).
    pub(crate) fn new(n: usize, d: f64, enabled: bool) -> Self {
        Self {
            floor: vec![f64::NEG_INFINITY; n],
            least_low: vec![0; n],
            drawn: vec![drawn_floor(0, d); n],
            no_floor: drawn_floor(0, d),
            any: false,
            tail: false,
            witness: vec![[NONE; 3]; n],
            misses: vec![0; n],
            scratch: Vec::new(),
            enabled,
        }
    }

    /// Whether a trial lowering sphere i by `-dz` stays at or above its
    /// floor (below it, it would be rejected).
    #[inline]
    pub(crate) fn at_or_above(&self, i: usize, dz: f64) -> bool {
        dz >= self.floor[i]
    }

    /// Whether the low half `low` of a floored trial's draw makes it land:
    /// go down, at or above sphere i's floor (one comparison, one branch).
    /// Where it lands, its downward component is drawn afresh, uniform in
    /// `[Floors::drawn_floor(i), 0)`: the trials that land, and where they
    /// go, are then those of the serial scheme in law.
    #[inline]
    pub(crate) fn lands(&self, i: usize, low: u32) -> bool {
        let least = self.least_low[i];
        low.wrapping_sub(least) < HALF_LOW - least
    }

    /// The depth that sphere i's landing trials are drawn in (`-d` where
    /// no floor is known, given at the start).
    #[inline]
    pub(crate) fn drawn_floor(&self, i: usize) -> f64 {
        self.drawn[i]
    }

    /// Says whether the consolidation is in its tail, where floors are
    /// computed: the last batch's acceptance below [`TAIL_ACCEPTANCE`].
    /// Before it most spheres move again within a few trials and a floor
    /// would be forgotten before it pays. A choice of cost alone.
    pub(crate) fn set_tail(&mut self, last_acceptance: f64) {
        self.tail = self.enabled && last_acceptance < TAIL_ACCEPTANCE;
    }

    /// Whether the consolidation is in its tail ([`Floors::set_tail`]).
    #[inline]
    pub(crate) fn tail(&self) -> bool {
        self.tail
    }

    /// Whether any floor has been set in this consolidation.
    #[inline]
    pub(crate) fn any(&self) -> bool {
        self.any
    }

    /// Counts a rejection of sphere i's trial; true when its floor is due.
    #[inline]
    pub(crate) fn missed(&mut self, i: usize) -> bool {
        let m = &mut self.misses[i];
        if !self.tail || *m >= MISSES_BEFORE_FLOOR {
            return false;
        }
        *m += 1;
        *m == MISSES_BEFORE_FLOOR
    }

    /// Sets sphere i's floor, its witnesses named by `sphere` (from the
    /// indices of the offsets the floor was computed from).
    pub(crate) fn set(&mut self, i: usize, floor: &Floor, d: f64, sphere: impl Fn(usize) -> u32) {
        self.any = true;
        self.floor[i] = floor.depth;
        (self.least_low[i], self.drawn[i]) = least_low(floor.depth, d);
        let mut w = [NONE; 3];
        if floor.witnesses == 0 {
            w = [ANY; 3];
        }
        for (slot, &k) in w.iter_mut().zip(&floor.witness[..floor.witnesses]) {
            *slot = sphere(k);
        }
        self.witness[i] = w;
    }

    /// Forgets sphere i's floor.
    #[inline]
    pub(crate) fn forget(&mut self, i: usize) {
        self.floor[i] = f64::NEG_INFINITY;
        self.least_low[i] = 0;
        self.drawn[i] = self.no_floor;
        self.witness[i] = [NONE; 3];
        self.misses[i] = 0;
    }

    /// Forgets sphere j's floor if it rests on sphere k, which has moved.
    #[inline]
    pub(crate) fn moved_near(&mut self, j: usize, k: usize) {
        let w = self.witness[j];
        if w[0] == ANY || w.contains(&(k as u32)) {
            self.forget(j);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The trial's decision as the consolidation's pair test makes it.
    fn accepted(offsets: &[Vec3], above_base: f64, step: Vec3) -> bool {
        step.z < 0.0
            && above_base + step.z >= 0.0
            && offsets.iter().all(|c| (step - c).norm_squared() >= 1.0)
    }

    /// A sphere resting on three neighbours below it (at gap `gap` each)
    /// and crowded by `extra` more around it, directions drawn at random.
    fn nest(rng: &mut rand_xoshiro::Xoshiro256PlusPlus, gap: f64, extra: usize) -> Vec<Vec3> {
        let mut out = Vec::new();
        let phase: f64 = rng.random::<f64>() * std::f64::consts::TAU;
        let tilt = 0.4 + 0.6 * rng.random::<f64>();
        for k in 0..3 {
            let phi = phase + k as f64 * std::f64::consts::TAU / 3.0 + 0.3 * rng.random::<f64>();
            let n = Vec3::new(tilt.sin() * phi.cos(), tilt.sin() * phi.sin(), -tilt.cos());
            out.push(n * (1.0 + gap * rng.random::<f64>()));
        }
        for _ in 0..extra {
            let n = Vec3::new(
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
                rng.random::<f64>() - 0.5,
            )
            .normalize();
            out.push(n * (1.0 + 3.0 * gap * rng.random::<f64>()));
        }
        out
    }

    /// No accepted move lies below the floor: in nests of every tightness,
    /// at every step d, near the base and far from it, with steps drawn
    /// everywhere in the cube and then crowded at the floor itself, where a
    /// wrong floor would show first.
    #[test]
    fn no_accepted_move_lies_below_the_floor() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut proven = 0;
        for case in 0..3000 {
            let d = [0.004, 0.01, 0.05, 0.2][case % 4];
            let gap = d * [0.0, 0.01, 0.1, 0.5, 2.0][case % 5];
            let offsets = nest(&mut rng, gap, case % 7);
            let above_base = if case % 11 == 0 { 0.3 * d } else { 10.0 };
            let found = floor_of_moves(&offsets, above_base, d);
            let floor = found.depth;
            // The floor holds with the witnesses alone, wherever the others go.
            let witnesses: Vec<Vec3> = found.witness[..found.witnesses]
                .iter()
                .map(|&k| offsets[k])
                .collect();
            assert!((-d..=0.0).contains(&floor), "floor {floor} outside [-d, 0]");
            if floor > -d {
                proven += 1;
            }
            for t in 0..2000 {
                let mut step = Vec3::new(
                    d * (2.0 * rng.random::<f64>() - 1.0),
                    d * (2.0 * rng.random::<f64>() - 1.0),
                    d * (2.0 * rng.random::<f64>() - 1.0),
                );
                if t % 2 == 1 {
                    // Just below the floor.
                    step.z = floor - (floor + d) * rng.random::<f64>().powi(8);
                }
                if step.z < floor {
                    assert!(
                        !accepted(&witnesses, above_base, step),
                        "case {case}: move {step:?} accepted below the floor {floor} (d {d}, \
                         witnesses {witnesses:?} of {offsets:?})"
                    );
                }
            }
        }
        assert!(
            proven > 2000,
            "a floor was proven in {proven} of 3000 nests"
        );
    }

    /// With each neighbour at its own contact distance (sizes from 1 : 5 to
    /// 5 : 1 against the moving sphere), no accepted move lies below the
    /// floor either.
    #[test]
    fn with_sizes_no_accepted_move_lies_below_the_floor() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(8);
        let mut proven = 0;
        for case in 0..2000 {
            let d = [0.004, 0.01, 0.05, 0.2][case % 4];
            let gap = d * [0.0, 0.01, 0.1, 0.5, 2.0][case % 5];
            let unit = nest(&mut rng, gap, case % 7);
            let sigma: Vec<f64> = unit
                .iter()
                .map(|_| 0.6 + 2.4 * rng.random::<f64>())
                .collect();
            let offsets: Vec<Vec3> = unit.iter().zip(&sigma).map(|(c, s)| c * *s).collect();
            let above_base = if case % 11 == 0 { 0.3 * d } else { 10.0 };
            let found = floor_of_pairs(&offsets, |k| sigma[k] * sigma[k], above_base, d);
            let floor = found.depth;
            assert!((-d..=0.0).contains(&floor), "floor {floor} outside [-d, 0]");
            proven += usize::from(floor > -d);
            let witnesses: Vec<usize> = found.witness[..found.witnesses].to_vec();
            for t in 0..2000 {
                let mut step = Vec3::new(
                    d * (2.0 * rng.random::<f64>() - 1.0),
                    d * (2.0 * rng.random::<f64>() - 1.0),
                    d * (2.0 * rng.random::<f64>() - 1.0),
                );
                if t % 2 == 1 {
                    step.z = floor - (floor + d) * rng.random::<f64>().powi(8);
                }
                let accepted = step.z < 0.0
                    && above_base + step.z >= 0.0
                    && witnesses
                        .iter()
                        .all(|&k| (step - offsets[k]).norm_squared() >= sigma[k] * sigma[k]);
                assert!(
                    step.z >= floor || !accepted,
                    "case {case}: move {step:?} accepted below the floor {floor}"
                );
            }
        }
        assert!(
            proven > 1300,
            "a floor was proven in {proven} of 2000 nests"
        );
    }

    /// A floor is tight where it matters: a sphere resting on three
    /// touching supports can go down by second-order amounts only, and its
    /// floor is within a few d^2 of its centre, so that almost every
    /// downward trial is rejected by it.
    #[test]
    fn a_resting_sphere_has_a_floor_of_order_d_squared() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        for d in [0.004, 0.01, 0.05] {
            let offsets = nest(&mut rng, 0.0, 0);
            let floor = floor_of_moves(&offsets, 10.0, d).depth;
            assert!(
                floor > -10.0 * d * d,
                "d {d}: floor {floor}, neighbours {offsets:?}"
            );
        }
        // Nothing below: only the cube and the base bound the moves.
        assert_eq!(floor_of_moves(&[], 10.0, 0.01).depth, -0.01);
        assert!((floor_of_moves(&[], 0.004, 0.01).depth + 0.004).abs() < 1e-11);
        assert_eq!(floor_of_moves(&[], 10.0, 0.01).witnesses, 0);
        // A centre a tolerance below the base can go nowhere, and its floor
        // still stands for a landing range (no overflow).
        let below = floor_of_moves(&[], -1e-9, 0.01).depth;
        assert_eq!(below, 0.0);
        let (least, drawn) = least_low(below, 0.01);
        assert!(
            least < HALF_LOW && drawn < 0.0 && drawn > -1e-9,
            "{least} {drawn}"
        );
        // Conservative everywhere: the drawn floor is never above the proven one.
        for k in 0..=1000 {
            let depth = -0.01 * f64::from(k) / 1000.0;
            let (least, drawn) = least_low(depth, 0.01);
            assert!(
                drawn <= depth && least <= HALF_LOW,
                "depth {depth}: {least} {drawn}"
            );
        }
    }
}
