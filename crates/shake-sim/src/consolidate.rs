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
use crate::floor::{Floors, floor_of_moves};
use crate::phase::{ConsolidationReport, CycleError, Phase, PhaseKind, PhaseReport};
use crate::rng::Stream;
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

/// Skin of the neighbour lists at small steps (see `Neighbours` and
/// [`skin_for`]). 0.3 keeps about ten neighbours per sphere in a dilated bed
/// and lets a sphere take some 30 accepted steps of size 0.01 before its
/// list is refreshed.
pub const SKIN: f64 = 0.3;

/// The skin of the lists for step `d`. [`SKIN`] where a whole step fits in
/// half of it (d <= 0.086); up to d = 0.5, one that holds a whole step,
/// `2 sqrt(3) d` plus 0.1 of drift, so that every trial is still decided by
/// a list; beyond, the lists such a skin needs hold hundreds of spheres
/// each, and the grid decides the long trials faster. Measured on the
/// paper's bed after a dilation at eps = 0.5 (trials per second, fixed skin
/// with the grid against this skin): d = 0.1 5.3e6 / 1.24e7, d = 0.2
/// 3.7e6 / 1.25e7, d = 0.5 3.8e6 / 5.5e6, d = 1 4.2e6 / 2.1e6. The skin
/// changes no decision, only what they cost.
pub fn skin_for(d: f64) -> f64 {
    if d <= 0.5 {
        SKIN.max(2.0 * 3f64.sqrt() * d + 0.1)
    } else {
        SKIN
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

/// Widening of every neighbour search radius beyond what the exactness
/// argument of [`Neighbours`] needs, so that the round-off of the squared
/// distances it compares (1e-15) can never make a listed-or-found sphere
/// missing. Not a tolerance of the physics: a wider search finds more
/// candidates, and every candidate is then tested at distance exactly 1.
const SEARCH_MARGIN: f64 = 1e-9;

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

/// Verlet neighbour lists with a reference position per sphere: spheres i
/// and j are listed as neighbours exactly when their reference positions are
/// closer than `1 + s`, s the skin ([`skin_for`]). Every sphere stays within
/// `s / 2` of its reference (a sphere whose accepted move takes it further
/// has its reference moved to where it is and its list recomputed, in both
/// directions).
///
/// **Why the decisions are exact.** A trial position `r` of sphere i within
/// `s / 2` of i's reference is at least `1 + s - s/2 - s/2 = 1` from every
/// sphere not on i's list, so the list decides it exactly. A trial further
/// out (a step is up to `sqrt(3) d` long, from a sphere that may already be
/// `s / 2` from its reference) could touch a sphere that is not listed.
/// Where a whole step fits in half the skin (every d up to 0.5), such a
/// trial first moves the sphere's reference to where the sphere is, and the
/// fresh list decides it. Where it does not (d > 0.5), the trial is decided
/// against the grid of references, which finds every sphere whose reference
/// is within `1 + s / 2` of `r`, and so every sphere within 1 of it. Both
/// ways test a pair with the same arithmetic ([`overlaps_at`]); lists,
/// references and skins change no decision, only what it costs. (Deciding such
/// a trial by the old list, as this phase once did, can miss a sphere as
/// close as `1 - sqrt(3) d`: at d = 0.2 the paper's bed broke at cycle 28.)
///
/// **Layout.** At large N every trial picks a sphere the cache does not
/// hold, so what a trial reads is laid out to cost as few misses as
/// possible (issue #14): one record per sphere of whole 64-byte lines in one
/// flat array, holding the list's length, the reference (as `f32`: any
/// point within half a skin of the sphere serves as a reference so long as
/// the lists and the grid are made from that same point, which rounding to
/// `f32` keeps below [`REF_LIMIT`]; and the record stays one line) and the
/// list, symmetric (j on i's list exactly when i is on j's). A
/// list entry is the neighbour's number alone where the box is more than
/// twice as wide as the reach of a list (`1 + 2 s`, see [`Neighbours::narrow`]):
/// the periodic shift (a multiple of L in x and y) that brings the
/// neighbour's unwrapped position next to the sphere's is then the one that
/// rounds their separation to the nearest period, computed when it is
/// needed. In a narrower box a neighbour can be listed at two images, and an
/// entry carries its shift in a second slot.
struct Neighbours {
    bbox: packing_core::PeriodicBox,
    /// The skin of these lists (see [`skin_for`]).
    skin: f64,
    /// Whether entries carry their shifts (two slots an entry, see the
    /// layout above).
    wide: bool,
    /// The records: sphere i's starts at `base + i * stride`, on a line.
    slots: Vec<u32>,
    base: usize,
    /// Slots per record, a multiple of [`LINE`]; grown when a list outgrows it.
    stride: usize,
    grid: packing_core::CellGrid,
    /// A list being made (kept to save an allocation per refresh).
    scratch: Vec<u32>,
}

/// The largest unwrapped coordinate an `f32` reference stands for: 2^20,
/// where its rounding is at most 0.11 (a sphere would have to cross 5,000
/// boxes of side 200 to get there).
const REF_LIMIT: f64 = 1_048_576.0;

/// `u32` slots in a 64-byte cache line.
const LINE: usize = 16;

/// Slots of a record before its entries: the list's length in slots, then
/// the reference's x, y and z as `f32` bits.
const HEAD: usize = 4;

/// Whether a sphere at `r` overlaps the sphere at unwrapped `q` shifted by
/// `shift` periods in x and y: the one pair test of the phase, so that the
/// list and the grid decide a pair with the same bits.
#[inline]
fn overlaps_at(r: &Vec3, q: &Vec3, shift: [f64; 2], l: f64) -> bool {
    let (dx, dy, dz) = (
        r.x - q.x - l * shift[0],
        r.y - q.y - l * shift[1],
        r.z - q.z,
    );
    dx * dx + dy * dy + dz * dz < 1.0
}

/// The nearest whole number to `t`, for `t` at least `0.01 / L` from a half
/// (where it is used, see [`Neighbours::narrow`]) and below 2^51 in size:
/// two additions, where `f64::round` is a library call on the baseline
/// x86-64 and a conversion to an integer and back is slower in the hot loop
/// (1.2-1.3e7 against 1.45-1.5e7 trials/s at N = 1300, this machine). (A
/// zero may come out as +0 where `round` gives -0: the pair test squares
/// what it subtracts from, so its decision is the same.)
#[inline]
fn nearest_period(t: f64) -> f64 {
    // 1.5 * 2^52: adding it leaves no fraction bits, so the sum is rounded
    // to a whole number (to nearest), and taking it away again is exact.
    const WHOLE: f64 = 6_755_399_441_055_744.0;
    (t + WHOLE) - WHOLE
}

/// A shift of whole periods in x and y in one slot.
#[inline]
fn pack_shift(s: [i16; 2]) -> u32 {
    (s[0] as u16 as u32) | ((s[1] as u16 as u32) << 16)
}

#[inline]
fn unpack_shift(v: u32) -> [f64; 2] {
    [(v as u16 as i16) as f64, ((v >> 16) as u16 as i16) as f64]
}

/// The packed shift of the other sphere of a pair: the opposite periods.
#[inline]
fn reversed_shift(v: u32) -> u32 {
    let [sx, sy] = unpack_shift(v);
    pack_shift([-(sx as i16), -(sy as i16)])
}

impl Neighbours {
    /// Whether a box of side `l` is too narrow for entries without shifts
    /// under skin `s`: a listed neighbour of a sphere within `s / 2` of its
    /// reference is within `1 + 2 s` of it, so where that is below half the
    /// box (with 0.01 to spare for round-off) there is one image in reach and
    /// the nearest period is its shift.
    fn narrow(l: f64, s: f64) -> bool {
        2.0 * (1.0 + 2.0 * s + SEARCH_MARGIN) + 0.02 >= l
    }

    fn wrapped(&self, u: &Vec3) -> Vec3 {
        Vec3::new(
            self.bbox.wrap_coord(u.x).0,
            self.bbox.wrap_coord(u.y).0,
            u.z,
        )
    }

    /// The reference that stands for a sphere at `u` (see the layout):
    /// within `sqrt(3) 2^-24 |u|` of it, so within half of any skin
    /// ([`SKIN`] at least) wherever the coordinates are below [`REF_LIMIT`].
    fn reference_at(u: &Vec3) -> Vec3 {
        assert!(
            u.x.abs() < REF_LIMIT && u.y.abs() < REF_LIMIT && u.z.abs() < REF_LIMIT,
            "a sphere's unwrapped centre {u:?} is beyond {REF_LIMIT}, where an f32 reference \
             is too coarse for the neighbour lists"
        );
        Vec3::new(u.x as f32 as f64, u.y as f32 as f64, u.z as f32 as f64)
    }

    fn build(bbox: packing_core::PeriodicBox, upos: &[Vec3], skin: f64) -> Self {
        let refs: Vec<Vec3> = upos.iter().map(Self::reference_at).collect();
        let wrapped: Vec<Vec3> = refs
            .iter()
            .map(|u| Vec3::new(bbox.wrap_coord(u.x).0, bbox.wrap_coord(u.y).0, u.z))
            .collect();
        let grid = packing_core::CellGrid::from_positions(bbox, 1.0, &wrapped);
        let mut nb = Self {
            bbox,
            skin,
            wide: Self::narrow(bbox.length(), skin),
            slots: Vec::new(),
            base: 0,
            stride: 0,
            grid,
            scratch: Vec::new(),
        };
        // Every sphere's query first (flat, with their ends). A pair is then
        // taken from the query of its lower-numbered sphere and entered
        // both ways, so that the lists are symmetric, which the refresh
        // relies on: across the periodic boundary a query's distance test
        // can differ in its last bit between the two directions.
        let n = upos.len();
        let w = nb.width();
        let (mut flat, mut ends) = (Vec::new(), Vec::with_capacity(n));
        for (i, r) in refs.iter().enumerate() {
            nb.query(i, r, &refs, &mut flat);
            ends.push(flat.len());
        }
        let found = |i: usize| &flat[if i == 0 { 0 } else { ends[i - 1] }..ends[i]];
        let mut start = vec![0usize; n + 1];
        for i in 0..n {
            for e in found(i).chunks_exact(w).filter(|e| e[0] as usize > i) {
                start[i + 1] += w;
                start[e[0] as usize + 1] += w;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let longest = (0..n).map(|i| start[i + 1] - start[i]).max().unwrap_or(0);
        let mut fill = start.clone();
        let mut lists = vec![0u32; start[n]];
        for i in 0..n {
            for e in found(i).chunks_exact(w).filter(|e| e[0] as usize > i) {
                let j = e[0] as usize;
                lists[fill[i]] = e[0];
                lists[fill[j]] = i as u32;
                if nb.wide {
                    lists[fill[i] + 1] = e[1];
                    lists[fill[j] + 1] = reversed_shift(e[1]);
                }
                fill[i] += w;
                fill[j] += w;
            }
        }
        nb.lay_out(n, longest);
        for (i, r) in refs.iter().enumerate() {
            nb.set_reference(i, r);
            nb.set_list(i, &lists[start[i]..start[i + 1]]);
        }
        nb
    }

    /// Allocates empty records for `n` spheres with room for `slots` entry
    /// slots each and a little more (a list grows as the bed compacts).
    fn lay_out(&mut self, n: usize, slots: usize) {
        self.stride = (HEAD + slots + slots / 4).div_ceil(LINE).max(1) * LINE;
        self.slots = vec![0; n * self.stride + LINE];
        self.base = self.slots.as_ptr().align_offset(64).min(LINE - 1);
    }

    /// Lays the records out again with room for at least `slots` entry slots.
    fn grow(&mut self, slots: usize) {
        let n = self.len();
        let (old, old_base, old_stride) = (std::mem::take(&mut self.slots), self.base, self.stride);
        self.lay_out(n, slots.max(old_stride - HEAD));
        for i in 0..n {
            let from = old_base + i * old_stride;
            let used = HEAD + old[from] as usize;
            let to = self.start(i);
            self.slots[to..to + used].copy_from_slice(&old[from..from + used]);
        }
    }

    /// Slots an entry takes: the neighbour, and its shift where `wide`.
    #[inline]
    fn width(&self) -> usize {
        if self.wide { 2 } else { 1 }
    }

    fn len(&self) -> usize {
        self.slots
            .len()
            .saturating_sub(LINE)
            .checked_div(self.stride)
            .unwrap_or(0)
    }

    #[inline]
    fn start(&self, i: usize) -> usize {
        self.base + i * self.stride
    }

    #[inline]
    fn reference(&self, i: usize) -> Vec3 {
        let s = &self.slots[self.start(i)..];
        Vec3::new(
            f32::from_bits(s[1]) as f64,
            f32::from_bits(s[2]) as f64,
            f32::from_bits(s[3]) as f64,
        )
    }

    /// Sets sphere i's reference to `r`, which must be one of
    /// [`Self::reference_at`] (exactly an `f32` in each coordinate).
    fn set_reference(&mut self, i: usize, r: &Vec3) {
        let s = self.start(i);
        self.slots[s + 1] = (r.x as f32).to_bits();
        self.slots[s + 2] = (r.y as f32).to_bits();
        self.slots[s + 3] = (r.z as f32).to_bits();
    }

    /// Sphere i's list: neighbours, or (neighbour, shift) pairs where `wide`.
    #[inline]
    fn entries(&self, i: usize) -> &[u32] {
        let s = self.start(i);
        &self.slots[s + HEAD..s + HEAD + self.slots[s] as usize]
    }

    fn set_list(&mut self, i: usize, e: &[u32]) {
        if HEAD + e.len() > self.stride {
            self.grow(e.len());
        }
        let s = self.start(i);
        self.slots[s] = e.len() as u32;
        self.slots[s + HEAD..s + HEAD + e.len()].copy_from_slice(e);
    }

    /// Adds the entry `e` (one slot, or two where `wide`) to sphere i's list.
    fn push(&mut self, i: usize, e: &[u32]) {
        let s = self.start(i);
        let len = self.slots[s] as usize;
        if HEAD + len + e.len() > self.stride {
            self.grow(len + e.len());
            return self.push(i, e);
        }
        self.slots[s + HEAD + len..s + HEAD + len + e.len()].copy_from_slice(e);
        self.slots[s] = (len + e.len()) as u32;
    }

    /// Takes every entry of sphere j out of sphere i's list (where `wide`,
    /// j may be listed at two images).
    fn remove(&mut self, i: usize, j: u32) {
        let w = self.width();
        let s = self.start(i) + HEAD;
        let mut len = self.slots[s - HEAD] as usize;
        let mut k = 0;
        while k < len {
            if self.slots[s + k] == j {
                // The last entry takes its place (the order of a list
                // changes no decision).
                len -= w;
                self.slots.copy_within(s + len..s + len + w, s + k);
            } else {
                k += w;
            }
        }
        self.slots[s - HEAD] = len as u32;
    }

    /// The periods to add to sphere j's unwrapped position to bring it next
    /// to the image of its reference found at `q`, relative to the point `c`
    /// (unwrapped) whose wrapped copy `wc` the query was centred on.
    #[inline]
    fn shift_of(&self, rj: Vec3, q: Vec3, wc: Vec3, c: Vec3) -> [i16; 2] {
        let l = self.bbox.length();
        let s = (q - wc) + c - rj;
        [(s.x / l).round() as i16, (s.y / l).round() as i16]
    }

    /// Appends to `out` the entries of the spheres whose references (`refs`
    /// while building, else the records') are within `1 + skin` of sphere
    /// i's reference `ri`.
    fn query(&self, i: usize, ri: &Vec3, refs: &[Vec3], out: &mut Vec<u32>) {
        let wi = self.wrapped(ri);
        self.grid
            .for_each_within(wi, 1.0 + self.skin + SEARCH_MARGIN, |j, q, _| {
                if j as usize != i {
                    out.push(j);
                    if self.wide {
                        let rj = refs
                            .get(j as usize)
                            .copied()
                            .unwrap_or_else(|| self.reference(j as usize));
                        out.push(pack_shift(self.shift_of(rj, q, wi, *ri)));
                    }
                }
            });
    }

    /// Moves sphere i's reference to stand for `u` and recomputes its
    /// neighbours.
    fn refresh(&mut self, i: usize, u: Vec3) {
        let mut list = std::mem::take(&mut self.scratch);
        list.clear();
        let r = Self::reference_at(&u);
        if self.wide {
            // Every entry out, every entry in (a neighbour may be listed at
            // two images, each with its shift).
            list.extend_from_slice(self.entries(i));
            for e in list.chunks_exact(2) {
                self.remove(e[0] as usize, i as u32);
            }
            self.move_reference(i, &r);
            list.clear();
            self.query(i, &r, &[], &mut list);
            for e in list.chunks_exact(2) {
                self.push(e[0] as usize, &[i as u32, reversed_shift(e[1])]);
            }
        } else {
            // Only the neighbours that come or go have their lists touched:
            // most of a refreshed list is the list it replaces, and each
            // list touched is a cache miss at large N.
            self.move_reference(i, &r);
            self.query(i, &r, &[], &mut list);
            let s = self.start(i);
            let old_len = self.slots[s] as usize;
            for k in 0..old_len {
                let j = self.slots[s + HEAD + k];
                if !list.contains(&j) {
                    self.remove(j as usize, i as u32);
                }
            }
            for &j in &list {
                if !self.entries(i).contains(&j) {
                    self.push(j as usize, &[i as u32]);
                }
            }
        }
        self.set_list(i, &list);
        self.scratch = list;
    }

    /// Sets sphere i's reference to `r` (one of [`Self::reference_at`]) in
    /// its record and in the grid of references.
    fn move_reference(&mut self, i: usize, r: &Vec3) {
        self.set_reference(i, r);
        let wr = self.wrapped(r);
        self.grid.update(i as u32, &wr);
    }

    /// Reads what the trials `ahead` will read (each sphere's position and
    /// record, then its neighbours' positions), level by level, so that the
    /// loads of one level are in flight together. Changes nothing; only
    /// warms the cache.
    fn touch(&self, ahead: &[(u64, usize, Vec3)], upos: &[Vec3]) {
        let mut sum = 0.0;
        let mut len = 0u32;
        for &(_, i, _) in ahead {
            sum += upos[i].z;
            len = len.wrapping_add(self.slots[self.start(i)]);
        }
        std::hint::black_box((sum, len));
        let w = self.width();
        for &(_, i, _) in ahead {
            for e in self.entries(i).chunks_exact(w) {
                sum += upos[e[0] as usize].z;
            }
        }
        std::hint::black_box(sum);
    }

    /// The sphere on sphere i's list that sphere i at `r` overlaps, if any:
    /// exact when `r` is within half the skin of i's reference.
    #[inline(always)]
    fn overlapped_listed(&self, i: usize, r: &Vec3, upos: &[Vec3]) -> Option<u32> {
        let l = self.bbox.length();
        let e = self.entries(i);
        if self.wide {
            e.chunks_exact(2)
                .find(|e| overlaps_at(r, &upos[e[0] as usize], unpack_shift(e[1]), l))
                .map(|e| e[0])
        } else {
            e.iter()
                .copied()
                .find(|&j| self.overlaps_nearest(r, &upos[j as usize]))
        }
    }

    /// Whether a sphere at `r` overlaps the nearest image of the sphere at
    /// unwrapped `q` (in a box where entries carry no shifts, see
    /// [`Neighbours::narrow`]): the list's own test of an entry.
    #[inline(always)]
    fn overlaps_nearest(&self, r: &Vec3, q: &Vec3) -> bool {
        let l = self.bbox.length();
        let inv_l = 1.0 / l;
        let shift = [
            nearest_period((r.x - q.x) * inv_l),
            nearest_period((r.y - q.y) * inv_l),
        ];
        overlaps_at(r, q, shift, l)
    }

    /// The spheres on sphere i's list (where `wide`, one listed at two
    /// images comes twice).
    fn listed(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.entries(i)
            .iter()
            .step_by(self.width())
            .map(|&j| j as usize)
    }

    /// The offsets from `p` (sphere i's unwrapped centre) to its listed
    /// neighbours, each at the image a trial near `p` is tested against:
    /// every sphere a trial within half the skin of i's reference could
    /// overlap.
    fn offsets(&self, i: usize, p: &Vec3, upos: &[Vec3], out: &mut Vec<Vec3>) {
        out.clear();
        let l = self.bbox.length();
        let e = self.entries(i);
        if self.wide {
            out.extend(e.chunks_exact(2).map(|e| {
                let [sx, sy] = unpack_shift(e[1]);
                upos[e[0] as usize] + Vec3::new(l * sx, l * sy, 0.0) - p
            }));
        } else {
            let inv_l = 1.0 / l;
            out.extend(e.iter().map(|&j| {
                let q = &upos[j as usize];
                let shift = [
                    nearest_period((p.x - q.x) * inv_l),
                    nearest_period((p.y - q.y) * inv_l),
                ];
                q + Vec3::new(l * shift[0], l * shift[1], 0.0) - p
            }));
        }
    }

    /// Whether sphere i at `r` overlaps any other sphere: the grid of
    /// references holds every sphere within half the skin of its reference,
    /// so a box of half-width `1 + skin / 2` around `r` holds every sphere that
    /// can overlap it.
    fn overlaps_any(&self, i: usize, r: &Vec3, upos: &[Vec3]) -> bool {
        let l = self.bbox.length();
        let wr = self.wrapped(r);
        let reach = 1.0 + 0.5 * self.skin + SEARCH_MARGIN;
        let half = Vec3::new(reach, reach, reach);
        self.grid.find_in_box(wr - half, wr + half, |j, q| {
            let j = j as usize;
            j != i && {
                let s = self.shift_of(self.reference(j), q, wr, *r);
                overlaps_at(r, &upos[j], [s[0] as f64, s[1] as f64], l)
            }
        })
    }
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
        mut observe: impl FnMut(Trial),
    ) -> Result<ConsolidationReport, CycleError> {
        let n = bed.packing.len();
        let batch = self.batch.unwrap_or(n as u64).max(1);
        // Moves are made on unwrapped positions, checked against neighbour
        // lists; the packing and its grid are brought up to date at the end.
        let mut walk = Walk::new(bed, self.d);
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
struct Walk {
    upos: Vec<Vec3>,
    nb: Neighbours,
    floors: Floors,
    /// The sphere that rejected each sphere's last rejected trial (a list
    /// test), or [`NO_BLOCKER`]: tested first.
    blocker: Vec<u32>,
    d: f64,
    half_skin2: f64,
    /// Whether every step, up to sqrt(3) d long, stays within half a skin
    /// of where it starts (every d up to 0.5, see [`skin_for`]).
    short_steps: bool,
}

impl Walk {
    fn new(bed: &Bed, d: f64) -> Self {
        let n = bed.packing.len();
        let upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
        let skin = skin_for(d);
        let nb = Neighbours::build(bed.packing.bbox, &upos, skin);
        let half_skin2 = 0.25 * skin * skin;
        let short_steps = 3.0 * d * d <= half_skin2;
        Self {
            upos,
            nb,
            // A floor needs a list that vouches for the sphere's whole cube
            // of trials (see `floor_due`).
            floors: Floors::new(n, d, short_steps),
            blocker: vec![NO_BLOCKER; n],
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
        let ok = r.z >= 0.5 && {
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
                    nb.overlapped_listed(i, &r, &self.upos).is_some()
                } else {
                    let hint = self.blocker[i];
                    if hint != NO_BLOCKER
                        && !nb.wide
                        && nb.overlaps_nearest(&r, &self.upos[hint as usize])
                    {
                        true
                    } else {
                        let found = nb.overlapped_listed(i, &r, &self.upos);
                        if let Some(j) = found {
                            self.blocker[i] = j;
                        }
                        found.is_some()
                    }
                }
            } else {
                nb.overlaps_any(i, &r, &self.upos)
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
        let floor = floor_of_moves(&self.floors.scratch, p.z - 0.5, d);
        let (nb, w) = (&self.nb, self.nb.width());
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
            Scheme::Checkerboard => crate::checkerboard::consolidate(self, bed, rng),
        }
        .map(PhaseReport::Consolidation)
    }
}

/// One trial's draws (docs/model.md section 5, phase 2): a sphere among
/// `n`, then a_z, and a_x and a_y only if a_z < 0; `None` for a trial that
/// cannot go down (rejected before the other two are drawn), else the sphere
/// and its step `d a`. Both schemes draw their trials with it.
#[inline]
pub(crate) fn draw_trial(rng: &mut Stream, n: usize, d: f64) -> Option<(usize, Vec3)> {
    let i = crate::rng::index(rng, n);
    let az = 2.0 * rng.random::<f64>() - 1.0;
    if az >= 0.0 {
        return None;
    }
    let (ax, ay) = (
        2.0 * rng.random::<f64>() - 1.0,
        2.0 * rng.random::<f64>() - 1.0,
    );
    Some((i, Vec3::new(ax * d, ay * d, az * d)))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_period_is_round_away_from_halves() {
        for t in [
            0.0, 0.3, 0.49, 0.51, 1.2, 1.7, -0.3, -0.49, -0.51, -1.2, -2.7, 12.4,
        ] {
            assert_eq!(nearest_period(t), f64::round(t), "t = {t}");
        }
        // Only the sign of a zero may differ from `round`'s, which the
        // squares of the pair test cannot see.
    }

    #[test]
    fn a_shift_survives_its_slot() {
        for s in [[0, 0], [1, -1], [-1, 1], [-3, 2], [i16::MIN, i16::MAX]] {
            assert_eq!(unpack_shift(pack_shift(s)), [s[0] as f64, s[1] as f64]);
        }
    }

    /// Sphere i's list as a set of (neighbour, shift), the shift computed
    /// from the positions where the entries carry none.
    fn listed(nb: &Neighbours, i: usize) -> Vec<(u32, [i64; 2])> {
        let l = nb.bbox.length();
        let ri = nb.reference(i);
        let mut out: Vec<(u32, [i64; 2])> = if nb.wide {
            nb.entries(i)
                .chunks_exact(2)
                .map(|e| {
                    let [sx, sy] = unpack_shift(e[1]);
                    (e[0], [sx as i64, sy as i64])
                })
                .collect()
        } else {
            nb.entries(i)
                .iter()
                .map(|&j| {
                    let rj = nb.reference(j as usize);
                    let k = |d: f64| nearest_period(d / l) as i64;
                    (j, [k(ri.x - rj.x), k(ri.y - rj.y)])
                })
                .collect()
        };
        out.sort_unstable();
        out
    }

    /// The same set by brute force: every other sphere at every image
    /// within two periods of the nearest whose reference is within
    /// `1 + skin` of i's.
    fn every_neighbour(nb: &Neighbours, i: usize) -> Vec<(u32, [i64; 2])> {
        let l = nb.bbox.length();
        let ri = nb.reference(i);
        let mut out = Vec::new();
        for j in (0..nb.len()).filter(|&j| j != i) {
            let rj = nb.reference(j);
            let near = |d: f64| (d / l).round() as i64;
            let (kx, ky) = (near(ri.x - rj.x), near(ri.y - rj.y));
            for sx in kx - 2..=kx + 2 {
                for sy in ky - 2..=ky + 2 {
                    let d = ri - rj - Vec3::new(l * sx as f64, l * sy as f64, 0.0);
                    if d.norm_squared() <= (1.0 + nb.skin + SEARCH_MARGIN).powi(2) {
                        out.push((j as u32, [sx, sy]));
                    }
                }
            }
        }
        out.sort_unstable();
        out
    }

    /// The records hold exactly the lists their definition gives, after
    /// building and after many refreshes (which remove and add entries in
    /// both directions and grow the records), in a box where entries carry
    /// their shifts and a neighbour is listed at two images, and in one
    /// where they do not; unwrapped positions several periods out included.
    #[test]
    fn the_records_hold_every_neighbour_within_the_skin_and_no_other() {
        use rand::{RngExt, SeedableRng};
        // L = 9.9: a box where a query's distance test across the boundary
        // can differ in its last bit between the two directions.
        for (l, skin, n) in [
            (3.0, 0.8, 60),
            (8.0, SKIN, 400),
            (8.0, 1.2, 300),
            (9.9, SKIN, 600),
        ] {
            let bbox = packing_core::PeriodicBox::new(l).unwrap();
            let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(l as u64);
            let height = n as f64 / (l * l);
            let mut pos: Vec<Vec3> = (0..n)
                .map(|_| {
                    // Unwrapped: up to three periods out either way.
                    let k = |r: &mut rand_xoshiro::Xoshiro256PlusPlus| {
                        l * (r.random_range(-3..=3) as f64) + r.random::<f64>() * l
                    };
                    let (x, y) = (k(&mut rng), k(&mut rng));
                    Vec3::new(x, y, 0.5 + rng.random::<f64>() * height)
                })
                .collect();
            let mut nb = Neighbours::build(bbox, &pos, skin);
            assert_eq!(nb.wide, Neighbours::narrow(l, skin));
            let stride = nb.stride;
            for step in 0..3000 {
                let i = rng.random_range(0..n);
                // Crowd the bed's bottom so that lists outgrow their records.
                let u = Vec3::new(
                    pos[i].x + rng.random::<f64>() - 0.5,
                    pos[i].y + rng.random::<f64>() - 0.5,
                    0.5 + (pos[i].z - 0.5) * 0.8,
                );
                pos[i] = u;
                nb.refresh(i, u);
                if step % 500 == 0 || step == 2999 {
                    for (k, p) in pos.iter().enumerate() {
                        let r = nb.reference(k);
                        let q = Neighbours::reference_at(p);
                        assert!(
                            [r.x, r.y, r.z].map(f64::to_bits) == [q.x, q.y, q.z].map(f64::to_bits),
                            "L {l}, sphere {k}: reference {r:?} for {p:?}"
                        );
                        let mine = listed(&nb, k);
                        assert_eq!(mine, every_neighbour(&nb, k), "L {l}, sphere {k}");
                        // Symmetric: k on each neighbour's list at the
                        // opposite shift.
                        for &(j, [sx, sy]) in &mine {
                            assert!(
                                listed(&nb, j as usize).contains(&(k as u32, [-sx, -sy])),
                                "L {l}: {j} on {k}'s list, not {k} on {j}'s"
                            );
                        }
                    }
                    if nb.wide && l < 3.5 {
                        let twice = (0..n).any(|k| {
                            let m = listed(&nb, k);
                            m.windows(2).any(|w| w[0].0 == w[1].0)
                        });
                        assert!(twice, "L {l}: no neighbour listed at two images");
                    }
                }
            }
            assert!(nb.stride > stride, "L {l}: the records never grew");
        }
    }

    #[test]
    fn a_box_is_narrow_where_a_list_could_reach_half_of_it() {
        assert!(!Neighbours::narrow(8.0, SKIN));
        assert!(Neighbours::narrow(8.0, skin_for(0.5)));
        assert!(Neighbours::narrow(5.0, skin_for(0.2)));
        assert!(Neighbours::narrow(3.0, SKIN));
        assert!(!Neighbours::narrow(3.3, SKIN));
    }
}
