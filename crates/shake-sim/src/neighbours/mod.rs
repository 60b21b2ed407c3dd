//! Verlet neighbour lists in line-sized records, with a grid of reference
//! positions: what the serial consolidation decides its trials with
//! ([`crate::consolidate`]), exactly, at every step d.

use packing_core::geometry::{UNIT_SIGMA, Vec3};
use packing_core::tolerance::SEARCH_MARGIN;
use pair::{nearest_period, overlaps_at, pack_shift, reversed_shift, unpack_shift};

mod pair;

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
pub(crate) struct Neighbours {
    pub(crate) bbox: packing_core::PeriodicBox,
    /// The skin of these lists (see [`skin_for`]).
    pub(crate) skin: f64,
    /// Whether entries carry their shifts (two slots an entry, see the
    /// layout above).
    pub(crate) wide: bool,
    /// The records: sphere i's starts at `base + i * stride`, on a line.
    pub(crate) slots: Vec<u32>,
    pub(crate) base: usize,
    /// Slots per record, a multiple of [`LINE`]; grown when a list outgrows it.
    pub(crate) stride: usize,
    pub(crate) grid: packing_core::CellGrid,
    /// A list being made (kept to save an allocation per refresh).
    pub(crate) scratch: Vec<u32>,
    /// Each sphere's radius, or empty for a bed of unit spheres (whose
    /// pairs are all at contact distance 1).
    pub(crate) radius: Vec<f64>,
    /// The largest radius (1/2 for unit spheres).
    pub(crate) largest: f64,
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

impl Neighbours {
    /// Whether a box of side `l` is too narrow for entries without shifts
    /// under skin `s`: a listed neighbour of a sphere within `s / 2` of its
    /// reference is within `1 + 2 s` of it, so where that is below half the
    /// box (with 0.01 to spare for round-off) there is one image in reach and
    /// the nearest period is its shift.
    #[cfg(test)]
    pub(crate) fn narrow(l: f64, s: f64) -> bool {
        Self::narrow_for(l, s, UNIT_SIGMA)
    }

    /// [`Neighbours::narrow`] for a bed whose largest contact distance is
    /// `sigma` (1 for unit spheres).
    #[inline]
    pub(crate) fn narrow_for(l: f64, s: f64, sigma: f64) -> bool {
        2.0 * (sigma + 2.0 * s + SEARCH_MARGIN) + 0.02 >= l
    }

    /// The contact distance of spheres i and j: 1 when `UNIT`.
    #[inline(always)]
    pub(crate) fn sigma<const UNIT: bool>(&self, i: usize, j: usize) -> f64 {
        if UNIT {
            UNIT_SIGMA
        } else {
            self.radius[i] + self.radius[j]
        }
    }

    #[inline]
    pub(crate) fn wrapped(&self, u: &Vec3) -> Vec3 {
        Vec3::new(
            self.bbox.wrap_coord(u.x).0,
            self.bbox.wrap_coord(u.y).0,
            u.z,
        )
    }

    /// The reference that stands for a sphere at `u` (see the layout):
    /// within `sqrt(3) 2^-24 |u|` of it, so within half of any skin
    /// ([`SKIN`] at least) wherever the coordinates are below [`REF_LIMIT`].
    #[inline]
    pub(crate) fn reference_at(u: &Vec3) -> Vec3 {
        assert!(
            u.x.abs() < REF_LIMIT && u.y.abs() < REF_LIMIT && u.z.abs() < REF_LIMIT,
            "a sphere's unwrapped centre {u:?} is beyond {REF_LIMIT}, where an f32 reference \
             is too coarse for the neighbour lists"
        );
        Vec3::new(u.x as f32 as f64, u.y as f32 as f64, u.z as f32 as f64)
    }

    /// The lists of spheres at unwrapped `upos` under skin `skin`; `radius`
    /// holds each sphere's radius, or is empty for unit spheres.
    pub(crate) fn build(
        bbox: packing_core::PeriodicBox,
        upos: &[Vec3],
        radius: &[f64],
        skin: f64,
    ) -> Self {
        let refs: Vec<Vec3> = upos.iter().map(Self::reference_at).collect();
        let wrapped: Vec<Vec3> = refs
            .iter()
            .map(|u| Vec3::new(bbox.wrap_coord(u.x).0, bbox.wrap_coord(u.y).0, u.z))
            .collect();
        let (grid, largest) = if radius.is_empty() {
            let grid = packing_core::CellGrid::from_positions(bbox, 1.0, &wrapped);
            (grid, 0.5 * UNIT_SIGMA)
        } else {
            let mut grid = packing_core::CellGrid::for_radii(bbox, radius.iter().copied());
            grid.reserve_height(wrapped.iter().map(|p| p.z).fold(0.0, f64::max));
            for (i, p) in wrapped.iter().enumerate() {
                grid.insert(i as u32, p, radius[i] as f32);
            }
            let largest = radius.iter().copied().fold(0.0, f64::max);
            (grid, largest)
        };
        let mut nb = Self {
            bbox,
            skin,
            wide: Self::narrow_for(bbox.length(), skin, 2.0 * largest),
            slots: Vec::new(),
            base: 0,
            stride: 0,
            grid,
            scratch: Vec::new(),
            radius: radius.to_vec(),
            largest,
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
    pub(crate) fn lay_out(&mut self, n: usize, slots: usize) {
        self.stride = (HEAD + slots + slots / 4).div_ceil(LINE).max(1) * LINE;
        self.slots = vec![0; n * self.stride + LINE];
        self.base = self.slots.as_ptr().align_offset(64).min(LINE - 1);
    }

    /// Lays the records out again with room for at least `slots` entry slots.
    pub(crate) fn grow(&mut self, slots: usize) {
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
    pub(crate) fn width(&self) -> usize {
        if self.wide { 2 } else { 1 }
    }

    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.slots
            .len()
            .saturating_sub(LINE)
            .checked_div(self.stride)
            .unwrap_or(0)
    }

    #[inline]
    pub(crate) fn start(&self, i: usize) -> usize {
        self.base + i * self.stride
    }

    #[inline]
    pub(crate) fn reference(&self, i: usize) -> Vec3 {
        let s = &self.slots[self.start(i)..];
        Vec3::new(
            f32::from_bits(s[1]) as f64,
            f32::from_bits(s[2]) as f64,
            f32::from_bits(s[3]) as f64,
        )
    }

    /// Sets sphere i's reference to `r`, which must be one of
    /// [`Self::reference_at`] (exactly an `f32` in each coordinate).
    #[inline]
    pub(crate) fn set_reference(&mut self, i: usize, r: &Vec3) {
        let s = self.start(i);
        self.slots[s + 1] = (r.x as f32).to_bits();
        self.slots[s + 2] = (r.y as f32).to_bits();
        self.slots[s + 3] = (r.z as f32).to_bits();
    }

    /// Sphere i's list: neighbours, or (neighbour, shift) pairs where `wide`.
    #[inline]
    pub(crate) fn entries(&self, i: usize) -> &[u32] {
        let s = self.start(i);
        &self.slots[s + HEAD..s + HEAD + self.slots[s] as usize]
    }

    pub(crate) fn set_list(&mut self, i: usize, e: &[u32]) {
        if HEAD + e.len() > self.stride {
            self.grow(e.len());
        }
        let s = self.start(i);
        self.slots[s] = e.len() as u32;
        self.slots[s + HEAD..s + HEAD + e.len()].copy_from_slice(e);
    }

    /// Adds the entry `e` (one slot, or two where `wide`) to sphere i's list.
    pub(crate) fn push(&mut self, i: usize, e: &[u32]) {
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
    pub(crate) fn remove(&mut self, i: usize, j: u32) {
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
    pub(crate) fn shift_of(&self, rj: Vec3, q: Vec3, wc: Vec3, c: Vec3) -> [i16; 2] {
        let l = self.bbox.length();
        let s = (q - wc) + c - rj;
        [(s.x / l).round() as i16, (s.y / l).round() as i16]
    }

    /// Appends to `out` the entries of the spheres whose references (`refs`
    /// while building, else the records') are within their contact distance
    /// plus `skin` of sphere i's reference `ri` (`1 + skin` for unit spheres).
    #[inline]
    pub(crate) fn query(&self, i: usize, ri: &Vec3, refs: &[Vec3], out: &mut Vec<u32>) {
        let wi = self.wrapped(ri);
        let mut push = |j: u32, q: Vec3| {
            out.push(j);
            if self.wide {
                let rj = refs
                    .get(j as usize)
                    .copied()
                    .unwrap_or_else(|| self.reference(j as usize));
                out.push(pack_shift(self.shift_of(rj, q, wi, *ri)));
            }
        };
        if self.radius.is_empty() {
            self.grid
                .for_each_within(wi, 1.0 + self.skin + SEARCH_MARGIN, |j, q, _| {
                    if j as usize != i {
                        push(j, q);
                    }
                });
        } else {
            // Out to the largest contact distance, then each pair's own.
            let reach = |rj: f64| self.radius[i] + rj + self.skin + SEARCH_MARGIN;
            self.grid
                .for_each_within(wi, reach(self.largest), |j, q, dist| {
                    if j as usize != i && dist <= reach(self.radius[j as usize]) {
                        push(j, q);
                    }
                });
        }
    }

    /// Moves sphere i's reference to stand for `u` and recomputes its
    /// neighbours.
    #[inline]
    pub(crate) fn refresh(&mut self, i: usize, u: Vec3) {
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
    #[inline]
    pub(crate) fn move_reference(&mut self, i: usize, r: &Vec3) {
        self.set_reference(i, r);
        let wr = self.wrapped(r);
        self.grid.update(i as u32, &wr);
    }

    /// Reads what the trials `ahead` will read (each sphere's position and
    /// record, then its neighbours' positions), level by level, so that the
    /// loads of one level are in flight together. Changes nothing; only
    /// warms the cache.
    pub(crate) fn touch(&self, ahead: &[(u64, usize, Vec3)], upos: &[Vec3]) {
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
    pub(crate) fn overlapped_listed<const UNIT: bool>(
        &self,
        i: usize,
        r: &Vec3,
        upos: &[Vec3],
    ) -> Option<u32> {
        let l = self.bbox.length();
        let e = self.entries(i);
        if self.wide {
            e.chunks_exact(2)
                .find(|e| {
                    let j = e[0] as usize;
                    overlaps_at(r, &upos[j], unpack_shift(e[1]), l, self.sigma::<UNIT>(i, j))
                })
                .map(|e| e[0])
        } else {
            e.iter().copied().find(|&j| {
                let j = j as usize;
                self.overlaps_nearest(r, &upos[j], self.sigma::<UNIT>(i, j))
            })
        }
    }

    /// Whether a sphere at `r` overlaps the nearest image of the sphere at
    /// unwrapped `q` (in a box where entries carry no shifts, see
    /// [`Neighbours::narrow`]): the list's own test of an entry.
    #[inline(always)]
    pub(crate) fn overlaps_nearest(&self, r: &Vec3, q: &Vec3, sigma: f64) -> bool {
        let l = self.bbox.length();
        let inv_l = 1.0 / l;
        let shift = [
            nearest_period((r.x - q.x) * inv_l),
            nearest_period((r.y - q.y) * inv_l),
        ];
        overlaps_at(r, q, shift, l, sigma)
    }

    /// The spheres on sphere i's list (where `wide`, one listed at two
    /// images comes twice).
    #[inline]
    pub(crate) fn listed(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        self.entries(i)
            .iter()
            .step_by(self.width())
            .map(|&j| j as usize)
    }

    /// The offsets from `p` (sphere i's unwrapped centre) to its listed
    /// neighbours, each at the image a trial near `p` is tested against:
    /// every sphere a trial within half the skin of i's reference could
    /// overlap.
    pub(crate) fn offsets(&self, i: usize, p: &Vec3, upos: &[Vec3], out: &mut Vec<Vec3>) {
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
    /// so a box of half-width `sigma + skin / 2` around `r` holds every
    /// sphere that can overlap it (sigma = 1 for unit spheres; with sizes
    /// the grid grows the box for its larger bands).
    #[inline]
    pub(crate) fn overlaps_any<const UNIT: bool>(&self, i: usize, r: &Vec3, upos: &[Vec3]) -> bool {
        let l = self.bbox.length();
        let wr = self.wrapped(r);
        let sigma = if UNIT {
            1.0
        } else {
            self.radius[i] + self.grid.base_radius()
        };
        let reach = sigma + 0.5 * self.skin + SEARCH_MARGIN;
        let half = Vec3::new(reach, reach, reach);
        self.grid.find_in_box(wr - half, wr + half, |j, q, _| {
            let j = j as usize;
            j != i && {
                let s = self.shift_of(self.reference(j), q, wr, *r);
                overlaps_at(
                    r,
                    &upos[j],
                    [s[0] as f64, s[1] as f64],
                    l,
                    self.sigma::<UNIT>(i, j),
                )
            }
        })
    }
}

#[cfg(test)]
mod tests;
