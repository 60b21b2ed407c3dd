//! The board of the checkerboard scheme: the bed's spheres in columns of
//! cells and layers, a sphere's slot in its column, and the domains whose
//! trials one thread runs (see [`super`]).

use crate::bed::Bed;
use crate::phase::CycleError;
use crate::rng::Stream;
use crate::trial::draw_trial;
use packing_core::geometry::{UNIT_SIGMA, Vec3, overlapping};
use packing_core::grid::counting_order;
use packing_core::tolerance::SEARCH_MARGIN;
use std::sync::atomic::{AtomicI32, AtomicU32, AtomicU64, Ordering::Relaxed};

/// How much wider than a diameter a cell is at least: every sphere within
/// 1 of a point must lie in the cells next to the point's, even with a
/// coordinate rounded to the cell beside its own.
const CELL_SLACK: f64 = 1e-3;

/// The least centre distance the capacity of a column relies on: a hair
/// under a diameter, for beds whose contacts are within round-off of it.
const MIN_DISTANCE: f64 = 1.0 - 1e-3;

/// The height of a layer of a column: the run of layers a trial reads
/// reaches at most this beyond the diameter above and below it.
const LAYER: f64 = 0.5;

/// Slots a column of side `a` needs for centres from 0 up to `top`: cut
/// into `k x k` prisms of height `t` whose diagonal `sqrt(2 (a / k)^2 +
/// t^2)` is below `MIN_DISTANCE` (0.999), each prism holds at most one centre, so
/// `k^2 (floor(top / t) + 1)` slots always suffice (the `k` of fewest; about
/// 5.7 slots per unit of height for `a` near 1).
pub fn column_capacity(a: f64, top: f64) -> usize {
    let (per_slab, t) = slab(a);
    per_slab * ((top.max(0.0) / t).floor() as usize + 1)
}

/// The prisms of a slab of a column of side `a` (see [`column_capacity`]),
/// and the slab's height.
fn slab(a: f64) -> (usize, f64) {
    (2..=6)
        .filter_map(|k: usize| {
            let rest = MIN_DISTANCE * MIN_DISTANCE - 2.0 * (a / k as f64).powi(2);
            (rest > 0.0).then(|| (k * k, rest.sqrt()))
        })
        .min_by(|x, y| (x.0 as f64 / x.1).total_cmp(&(y.0 as f64 / y.1)))
        .expect("a column side below 2")
}

/// The bytes of the scheme's board for a box of side `l` and centres up to
/// height `top`: per column, a table of its layers' starts and 36 bytes
/// (a position, a sphere, a place in its domain and a hint) for each of its
/// [`column_capacity`] slots; the spheres' images beside, 8 bytes a
/// sphere, are not counted here. Computed in f64, so that an absurd size
/// gives a large number, never an overflow.
pub fn board_bytes(l: f64, top: f64) -> f64 {
    let n = (l / (1.0 + CELL_SLACK)).floor().max(1.0);
    let a = (l / n).min(1.9);
    let layers = (top.max(0.0) / LAYER).floor() + 1.0;
    let (per_slab, t) = slab(a);
    let slots = per_slab as f64 * ((top.max(0.0) / t).floor() + 1.0);
    n * n * (4.0 * (layers + 1.0) + 36.0 * slots)
}

/// A domain: the columns `x0 .. x0 + wx` by `y0 .. y0 + wy` of cells
/// (modulo the board's side), every layer.
pub(super) struct Domain {
    pub(super) x0: usize,
    pub(super) wx: usize,
    pub(super) y0: usize,
    pub(super) wy: usize,
}

/// Whether column `c` lies in the run of `w` columns from `c0` on a ring of
/// `n`.
#[inline]
fn within(c: usize, c0: usize, w: usize, n: usize) -> bool {
    (if c >= c0 { c - c0 } else { c + n - c0 }) < w
}

/// The spheres in cells (see the module), column by column: column
/// `(cx, cy)` is `cy n + cx`, its slots `col_cap` entries from `col
/// col_cap`, its spheres sorted by layer, layer `cz` holding the slots
/// `layer[col][cz] .. layer[col][cz + 1]`, so that the three layers of a
/// column that a trial reads are one run.
pub(super) struct Board {
    pub(super) l: f64,
    /// Cells per side in x and y, and layers.
    pub(super) n: usize,
    pub(super) nz: usize,
    /// The columns' side and its inverse, and the layers' inverse height.
    pub(super) a: f64,
    pub(super) inv_a: f64,
    pub(super) inv_h: f64,
    /// Slots per column ([`column_capacity`]).
    pub(super) col_cap: usize,
    /// Where each layer of each column starts, and (last) its length:
    /// `nz + 1` entries a column, relative to its first slot.
    pub(super) layer: Vec<AtomicU32>,
    /// Each slot's position (x and y wrapped into `[0, L)`), as `f64` bits.
    pub(super) pos: Vec<[AtomicU64; 3]>,
    /// Each slot's sphere.
    pub(super) id: Vec<AtomicU32>,
    /// Each slot's place in its domain's list of spheres, while the domain
    /// runs, and its [`Hint`]: side by side, since a domain writes every
    /// place of its slots before its trials, and so brings their hints
    /// into the cache.
    pub(super) local: Vec<[AtomicU32; 2]>,
    /// Each sphere's image counters.
    pub(super) image: Vec<[AtomicI32; 2]>,
    /// Whether trials test their hints first: false only in a test, to
    /// show that the hints change no decision.
    pub(super) hints: bool,
    /// Trials their hint rejected (counted in tests only).
    #[cfg(test)]
    pub(super) hint_hits: AtomicU64,
}

/// A hint: where the sphere was that rejected a slot's sphere's last
/// trial, tested first at its next (see [`Board::blocks`]; it is most
/// often one of the few its sphere rests on). Packed in a word: the column
/// of x and of y (0, 1, 2 for below, at and above the trial's column) and
/// the place in that column's slots; [`Hint::NONE`] before any rejection.
/// Relative to the trial's column, so that a hint always names a slot of
/// the columns a trial reads; the slot may since hold another sphere or
/// none, so a hint only orders the tests, never decides.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) struct Hint(u32);

/// What a trial reads of one axis, x or y ([`Board::axis`]).
pub(super) type Axis = [(usize, f64, f64); 3];

impl Hint {
    const NONE: Hint = Hint(u32::MAX);

    /// Places in a column a hint can name.
    const PLACES: usize = 1 << 28;

    fn new(dx: usize, dy: usize, q: usize) -> Self {
        Self((dx | dy << 2 | q << 4) as u32)
    }
}

impl Board {
    #[inline]
    pub(super) fn new(bed: &Bed) -> Result<Self, CycleError> {
        let p = &bed.packing;
        let l = p.bbox.length();
        let n = (l / (1.0 + CELL_SLACK)).floor() as usize;
        assert!(n >= 3, "a board of {n} cells a side");
        let a = l / n as f64;
        let inv_a = n as f64 / l;
        let top = p.max_height();
        let nz = (top / LAYER) as usize + 1;
        let col_cap = column_capacity(a, top);
        // What a hint packs; far beyond any bed memory holds.
        assert!(col_cap < Hint::PLACES, "a column of {col_cap} slots");
        let mut board = Self {
            l,
            n,
            nz,
            a,
            inv_a,
            inv_h: 1.0 / LAYER,
            col_cap,
            layer: Vec::new(),
            pos: (0..n * n * col_cap).map(|_| Default::default()).collect(),
            id: (0..n * n * col_cap).map(|_| AtomicU32::new(0)).collect(),
            local: (0..n * n * col_cap)
                .map(|_| [AtomicU32::new(0), AtomicU32::new(Hint::NONE.0)])
                .collect(),
            image: p
                .image
                .iter()
                .map(|&[ix, iy]| [AtomicI32::new(ix), AtomicI32::new(iy)])
                .collect(),
            hints: true,
            #[cfg(test)]
            hint_hits: AtomicU64::new(0),
        };
        // Counted into cells, then laid out column by column.
        let cell: Vec<usize> = p
            .pos
            .iter()
            .map(|r| (board.column(r.y) * n + board.column(r.x)) * nz + board.layer_of(r.z))
            .collect();
        let (order, start) = counting_order(&cell, n * n * nz);
        for col in 0..n * n {
            let (a, b) = (start[col * nz], start[col * nz + nz]);
            if b - a > col_cap {
                return Err(CycleError::Crowded {
                    sphere: order[a],
                    capacity: col_cap,
                });
            }
        }
        let mut layer = Vec::with_capacity(n * n * (nz + 1));
        for col in 0..n * n {
            let first = start[col * nz];
            for cz in 0..=nz {
                layer.push(AtomicU32::new((start[col * nz + cz] - first) as u32));
            }
            for (q, &i) in order[first..start[col * nz + nz]].iter().enumerate() {
                let s = col * col_cap + q;
                board.set(s, &p.pos[i as usize]);
                board.id[s].store(i, Relaxed);
            }
        }
        board.layer = layer;
        Ok(board)
    }

    /// The column (in x or y) of a wrapped coordinate.
    #[inline]
    pub(super) fn column(&self, v: f64) -> usize {
        ((v * self.inv_a) as usize).min(self.n - 1)
    }

    #[inline]
    pub(super) fn layer_of(&self, z: f64) -> usize {
        ((z * self.inv_h) as usize).min(self.nz - 1)
    }

    /// Where layer `cz` of column `col` starts (`cz = nz`: the column's
    /// length), relative to the column's first slot.
    #[inline]
    pub(super) fn layer_start(&self, col: usize, cz: usize) -> usize {
        self.layer[col * (self.nz + 1) + cz].load(Relaxed) as usize
    }

    #[inline]
    pub(super) fn bump_layer(&self, col: usize, cz: usize, up: bool) {
        let e = &self.layer[col * (self.nz + 1) + cz];
        if up {
            e.fetch_add(1, Relaxed);
        } else {
            e.fetch_sub(1, Relaxed);
        }
    }

    #[inline]
    pub(super) fn get(&self, s: usize) -> Vec3 {
        let p = &self.pos[s];
        Vec3::new(
            f64::from_bits(p[0].load(Relaxed)),
            f64::from_bits(p[1].load(Relaxed)),
            f64::from_bits(p[2].load(Relaxed)),
        )
    }

    #[inline]
    pub(super) fn set(&self, s: usize, r: &Vec3) {
        let p = &self.pos[s];
        p[0].store(r.x.to_bits(), Relaxed);
        p[1].store(r.y.to_bits(), Relaxed);
        p[2].store(r.z.to_bits(), Relaxed);
    }

    /// A coordinate moved by a step of less than `L`, wrapped back into
    /// `[0, L)`, and the periods it crossed (as `wrap_coord` counts them).
    #[inline]
    pub(super) fn wrap(&self, v: f64) -> (f64, i32) {
        if v < 0.0 {
            let w = v + self.l;
            // A tiny negative v rounds to exactly L.
            if w >= self.l { (0.0, 0) } else { (w, -1) }
        } else if v >= self.l {
            (v - self.l, 1)
        } else {
            (v, 0)
        }
    }

    /// The Monte Carlo of one domain: `sweeps` trials per sphere of the
    /// domain, against the frozen cells around it. Returns the accepted.
    #[inline]
    pub(super) fn run_domain(&self, dom: &Domain, d: f64, sweeps: u64, rng: &mut Stream) -> u64 {
        let n = self.n;
        // The domain's spheres, as slots, column by column.
        let mut members: Vec<u32> = Vec::new();
        for ty in 0..dom.wy {
            let cy = (dom.y0 + ty) % n;
            for tx in 0..dom.wx {
                let col = cy * n + (dom.x0 + tx) % n;
                let first = col * self.col_cap;
                for s in first..first + self.layer_start(col, self.nz) {
                    self.local[s][0].store(members.len() as u32, Relaxed);
                    members.push(s as u32);
                }
            }
        }
        self.warm(dom);
        let n_own = members.len();
        let mut accepted = 0u64;
        for _ in 0..sweeps * n_own as u64 {
            let Some((i, step)) = draw_trial(rng, n_own, d) else {
                continue;
            };
            let s = members[i] as usize;
            let old = self.get(s);
            let r = old + step;
            if r.z < 0.5 {
                continue;
            }
            let ((x, ix), (y, iy)) = (self.wrap(r.x), self.wrap(r.y));
            let r = Vec3::new(x, y, r.z);
            let (cx, cy) = (self.column(x), self.column(y));
            if !within(cx, dom.x0, dom.wx, n) || !within(cy, dom.y0, dom.wy, n) {
                continue;
            }
            // The sphere that rejected this one's last trial rejects most
            // of its next (it is one of the few it rests on): tested first.
            let (xs, ys) = (self.axis(cx, r.x), self.axis(cy, r.y));
            let hint = Hint(self.local[s][1].load(Relaxed));
            if self.hints && hint != Hint::NONE && self.blocks(hint, s, &r, &xs, &ys) {
                #[cfg(test)]
                self.hint_hits.fetch_add(1, Relaxed);
                continue;
            }
            if let Some(h) = self.overlaps(s, &r, &xs, &ys) {
                self.local[s][1].store(h.0, Relaxed);
                continue;
            }
            accepted += 1;
            if ix != 0 || iy != 0 {
                let im = &self.image[self.id[s].load(Relaxed) as usize];
                im[0].fetch_add(ix, Relaxed);
                im[1].fetch_add(iy, Relaxed);
            }
            let (col, q) = (s / self.col_cap, s % self.col_cap);
            let to = cy * n + cx;
            // Stored in the layer of its height, by the same function.
            let (old_layer, cz) = (self.layer_of(old.z), self.layer_of(r.z));
            if to == col && old_layer == cz {
                self.set(s, &r);
            } else {
                let held = (
                    self.id[s].load(Relaxed),
                    self.local[s][0].load(Relaxed),
                    self.local[s][1].load(Relaxed),
                );
                self.remove(col, q, old_layer, &mut members);
                let t = self.insert(to, cz, &r, held, &mut members);
                members[held.1 as usize] = t as u32;
            }
        }
        accepted
    }

    /// Reads one word of every cache line a domain's trials will read (its
    /// columns and the ring around them: their layer tables and their
    /// spheres' positions) in one loop of independent loads, so that the
    /// misses of a domain's first trials are in flight together rather than
    /// one after another: with batches of one sweep a domain's lines are
    /// cold each batch at large N.
    #[inline]
    pub(super) fn warm(&self, dom: &Domain) {
        let n = self.n;
        let mut sum = 0u64;
        for ty in 0..dom.wy + 2 {
            let cy = (dom.y0 + n - 1 + ty) % n;
            for tx in 0..dom.wx + 2 {
                let col = cy * n + (dom.x0 + n - 1 + tx) % n;
                let table = col * (self.nz + 1);
                // 16 table entries (u32) and at least two positions (24
                // bytes each) to a 64-byte line.
                for e in (table..table + self.nz + 1).step_by(16) {
                    sum = sum.wrapping_add(self.layer[e].load(Relaxed) as u64);
                }
                let first = col * self.col_cap;
                let len = self.layer_start(col, self.nz);
                for s in (first..first + len).step_by(2) {
                    sum = sum.wrapping_add(self.pos[s][0].load(Relaxed));
                }
            }
        }
        std::hint::black_box(sum);
    }

    /// Moves what slot `from` holds to slot `to` (of one column), and its
    /// place in the domain's list with it.
    #[inline]
    pub(super) fn shift(&self, from: usize, to: usize, members: &mut [u32]) {
        self.set(to, &self.get(from));
        let (tag, hint) = (
            self.local[from][0].load(Relaxed),
            self.local[from][1].load(Relaxed),
        );
        self.id[to].store(self.id[from].load(Relaxed), Relaxed);
        self.local[to][0].store(tag, Relaxed);
        self.local[to][1].store(hint, Relaxed);
        members[tag as usize] = to as u32;
    }

    /// Takes slot `q` (in layer `k`) out of column `col`: the hole is
    /// filled from the end of its layer, and moved up layer by layer to the
    /// column's end.
    #[inline]
    pub(super) fn remove(&self, col: usize, q: usize, k: usize, members: &mut [u32]) {
        let base = col * self.col_cap;
        let mut hole = q;
        for b in k..self.nz {
            let last = self.layer_start(col, b + 1) - 1;
            if last != hole {
                self.shift(base + last, base + hole, members);
            }
            hole = last;
            self.bump_layer(col, b + 1, false);
        }
    }

    /// Puts a sphere (`id`, domain place `tag`, `hint`) at `r` into layer `k` of
    /// column `col`: the first slot of each layer above moves to that
    /// layer's end, opening a slot at the end of layer `k`. Returns the
    /// slot.
    #[inline]
    pub(super) fn insert(
        &self,
        col: usize,
        k: usize,
        r: &Vec3,
        (id, tag, hint): (u32, u32, u32),
        members: &mut [u32],
    ) -> usize {
        let base = col * self.col_cap;
        let mut hole = self.layer_start(col, self.nz);
        assert!(
            hole < self.col_cap,
            "a column of {} slots overfull: spheres overlap",
            self.col_cap
        );
        self.bump_layer(col, self.nz, true);
        for b in (k + 1..self.nz).rev() {
            let first = self.layer_start(col, b);
            if first != hole {
                self.shift(base + first, base + hole, members);
            }
            hole = first;
            self.bump_layer(col, b, true);
        }
        let s = base + hole;
        self.set(s, r);
        self.id[s].store(id, Relaxed);
        self.local[s][0].store(tag, Relaxed);
        self.local[s][1].store(hint, Relaxed);
        s
    }

    /// Per axis, for the columns below, at and above a trial's column `c`
    /// (of x or y) at coordinate `v`: the column, `v` against that column's
    /// spheres (shifted by a period across the box's edge) and the squared
    /// gap from `v` to the column.
    #[inline]
    pub(super) fn axis(&self, c: usize, v: f64) -> Axis {
        let (n, l) = (self.n, self.l);
        let f = v - c as f64 * self.a;
        let g = self.a - f;
        [
            if c == 0 {
                (n - 1, v + l, f * f)
            } else {
                (c - 1, v, f * f)
            },
            (c, v, 0.0),
            if c == n - 1 {
                (0, v - l, g * g)
            } else {
                (c + 1, v, g * g)
            },
        ]
    }

    /// Whether the sphere in the slot `hint` names overlaps a sphere (slot
    /// `me`) at `r` (`xs`, `ys`: [`Self::axis`]): the pair test of
    /// [`Self::overlaps`], with the same arithmetic, for a slot of the 3 x 3
    /// columns it reads that holds a sphere (else false: a hint whose
    /// sphere has moved on decides nothing). So a true answer is one
    /// `overlaps` would give, and a false one leaves the decision to it.
    #[inline]
    pub(super) fn blocks(&self, hint: Hint, me: usize, r: &Vec3, xs: &Axis, ys: &Axis) -> bool {
        let (kx, ky, q) = (
            hint.0 as usize & 3,
            hint.0 as usize >> 2 & 3,
            hint.0 as usize >> 4,
        );
        let (Some(&(jx, rx, _)), Some(&(jy, ry, _))) = (xs.get(kx), ys.get(ky)) else {
            return false;
        };
        let col = jy * self.n + jx;
        let h = col * self.col_cap + q;
        if h == me || q >= self.layer_start(col, self.nz) {
            return false;
        }
        let p = self.get(h);
        let (dx, dy, dz) = (rx - p.x, ry - p.y, r.z - p.z);
        overlapping(dx * dx + dy * dy + dz * dz, UNIT_SIGMA)
    }

    /// A sphere that a sphere (slot `me`) at `r` would overlap, if any, as a
    /// hint; `xs` and `ys` are the columns around `r` ([`Self::axis`]). Only the columns that come within 1 of `r` are read
    /// (each axis's gap from `r` to the next column, squared and summed,
    /// with a margin far above round-off), and of each the layers within 1
    /// of `r.z`.
    #[inline]
    pub(super) fn overlaps(&self, me: usize, r: &Vec3, xs: &Axis, ys: &Axis) -> Option<Hint> {
        const REACH: f64 = 1.0 + SEARCH_MARGIN;
        let n = self.n;
        // `layer_of` of a negative height is 0 (the cast saturates).
        let (z0, z1) = (self.layer_of(r.z - REACH), self.layer_of(r.z + REACH) + 1);
        for (ky, &(jy, ry, gy)) in ys.iter().enumerate() {
            for (kx, &(jx, rx, gx)) in xs.iter().enumerate() {
                if gx + gy >= REACH {
                    continue;
                }
                let col = jy * n + jx;
                let base = col * self.col_cap;
                for t in base + self.layer_start(col, z0)..base + self.layer_start(col, z1) {
                    if t == me {
                        continue;
                    }
                    let p = self.get(t);
                    let (dx, dy, dz) = (rx - p.x, ry - p.y, r.z - p.z);
                    if overlapping(dx * dx + dy * dy + dz * dz, UNIT_SIGMA) {
                        return Some(Hint::new(kx, ky, t - base));
                    }
                }
            }
        }
        None
    }

    /// Puts the board's positions and images back into the bed.
    #[inline]
    pub(super) fn write_back(&self, bed: &mut Bed) {
        let p = &mut bed.packing;
        for col in 0..self.n * self.n {
            let first = col * self.col_cap;
            for s in first..first + self.layer_start(col, self.nz) {
                let i = self.id[s].load(Relaxed) as usize;
                p.pos[i] = self.get(s);
                let im = &self.image[i];
                p.image[i] = [im[0].load(Relaxed), im[1].load(Relaxed)];
            }
        }
    }
}
