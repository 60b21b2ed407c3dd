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
use crate::trial::{Trials, draw_trial};
use packing_core::geometry::{Vec3, overlapping};
use packing_core::grid::counting_order;
use packing_core::tolerance::SEARCH_MARGIN;
use rand::RngExt;
use rayon::prelude::*;
use std::sync::atomic::{AtomicI32, AtomicU32, AtomicU64, Ordering::Relaxed};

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

/// A domain: the columns `x0 .. x0 + wx` by `y0 .. y0 + wy` of cells
/// (modulo the board's side), every layer.
struct Domain {
    x0: usize,
    wx: usize,
    y0: usize,
    wy: usize,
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
struct Board {
    l: f64,
    /// Cells per side in x and y, and layers.
    n: usize,
    nz: usize,
    /// The columns' side and its inverse, and the layers' inverse height.
    a: f64,
    inv_a: f64,
    inv_h: f64,
    /// Slots per column ([`column_capacity`]).
    col_cap: usize,
    /// Where each layer of each column starts, and (last) its length:
    /// `nz + 1` entries a column, relative to its first slot.
    layer: Vec<AtomicU32>,
    /// Each slot's position (x and y wrapped into `[0, L)`), as `f64` bits.
    pos: Vec<[AtomicU64; 3]>,
    /// Each slot's sphere.
    id: Vec<AtomicU32>,
    /// Each slot's place in its domain's list of spheres, while the domain
    /// runs, and its [`Hint`]: side by side, since a domain writes every
    /// place of its slots before its trials, and so brings their hints
    /// into the cache.
    local: Vec<[AtomicU32; 2]>,
    /// Each sphere's image counters.
    image: Vec<[AtomicI32; 2]>,
    /// Whether trials test their hints first: false only in a test, to
    /// show that the hints change no decision.
    hints: bool,
    /// Trials their hint rejected (counted in tests only).
    #[cfg(test)]
    hint_hits: AtomicU64,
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
struct Hint(u32);

/// What a trial reads of one axis, x or y ([`Board::axis`]).
type Axis = [(usize, f64, f64); 3];

impl Hint {
    const NONE: Hint = Hint(u32::MAX);

    /// Places in a column a hint can name.
    const PLACES: usize = 1 << 28;

    fn new(dx: usize, dy: usize, q: usize) -> Self {
        Self((dx | dy << 2 | q << 4) as u32)
    }
}

impl Board {
    fn new(bed: &Bed) -> Result<Self, CycleError> {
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
    fn column(&self, v: f64) -> usize {
        ((v * self.inv_a) as usize).min(self.n - 1)
    }

    #[inline]
    fn layer_of(&self, z: f64) -> usize {
        ((z * self.inv_h) as usize).min(self.nz - 1)
    }

    /// Where layer `cz` of column `col` starts (`cz = nz`: the column's
    /// length), relative to the column's first slot.
    #[inline]
    fn layer_start(&self, col: usize, cz: usize) -> usize {
        self.layer[col * (self.nz + 1) + cz].load(Relaxed) as usize
    }

    #[inline]
    fn bump_layer(&self, col: usize, cz: usize, up: bool) {
        let e = &self.layer[col * (self.nz + 1) + cz];
        if up {
            e.fetch_add(1, Relaxed);
        } else {
            e.fetch_sub(1, Relaxed);
        }
    }

    #[inline]
    fn get(&self, s: usize) -> Vec3 {
        let p = &self.pos[s];
        Vec3::new(
            f64::from_bits(p[0].load(Relaxed)),
            f64::from_bits(p[1].load(Relaxed)),
            f64::from_bits(p[2].load(Relaxed)),
        )
    }

    #[inline]
    fn set(&self, s: usize, r: &Vec3) {
        let p = &self.pos[s];
        p[0].store(r.x.to_bits(), Relaxed);
        p[1].store(r.y.to_bits(), Relaxed);
        p[2].store(r.z.to_bits(), Relaxed);
    }

    /// A coordinate moved by a step of less than `L`, wrapped back into
    /// `[0, L)`, and the periods it crossed (as `wrap_coord` counts them).
    #[inline]
    fn wrap(&self, v: f64) -> (f64, i32) {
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
    fn run_domain(&self, dom: &Domain, d: f64, sweeps: u64, rng: &mut Stream) -> u64 {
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
    fn warm(&self, dom: &Domain) {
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
    fn shift(&self, from: usize, to: usize, members: &mut [u32]) {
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
    fn remove(&self, col: usize, q: usize, k: usize, members: &mut [u32]) {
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
    fn insert(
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
    fn axis(&self, c: usize, v: f64) -> Axis {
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
    fn blocks(&self, hint: Hint, me: usize, r: &Vec3, xs: &Axis, ys: &Axis) -> bool {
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
        overlapping(dx * dx + dy * dy + dz * dz)
    }

    /// A sphere that a sphere (slot `me`) at `r` would overlap, if any, as a
    /// hint; `xs` and `ys` are the columns around `r` ([`Self::axis`]). Only the columns that come within 1 of `r` are read
    /// (each axis's gap from `r` to the next column, squared and summed,
    /// with a margin far above round-off), and of each the layers within 1
    /// of `r.z`.
    #[inline]
    fn overlaps(&self, me: usize, r: &Vec3, xs: &Axis, ys: &Axis) -> Option<Hint> {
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
                    if overlapping(dx * dx + dy * dy + dz * dz) {
                        return Some(Hint::new(kx, ky, t - base));
                    }
                }
            }
        }
        None
    }

    /// Puts the board's positions and images back into the bed.
    fn write_back(&self, bed: &mut Bed) {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dilate::Dilation;
    use crate::phase::Phase;
    use crate::rng::cycle_stream;
    use crate::{DepositParams, deposit};

    fn dilated(n: usize, box_length: f64, eps: f64) -> Bed {
        let p = deposit(
            &DepositParams {
                n,
                box_length,
                seed: 7,
            },
            |_| {},
        )
        .unwrap();
        let mut bed = Bed::new(p);
        Dilation { eps, lateral: true }
            .apply(&mut bed, &mut cycle_stream(7, 1))
            .unwrap();
        bed
    }

    /// Every sphere once, in the column and layer of its position, the
    /// layers in order, and a domain's list of spheres pointing at them.
    fn check_layout(board: &Board, n_spheres: usize) {
        let mut seen = vec![false; n_spheres];
        for col in 0..board.n * board.n {
            let base = col * board.col_cap;
            for cz in 0..board.nz {
                let (a, b) = (board.layer_start(col, cz), board.layer_start(col, cz + 1));
                assert!(
                    a <= b && b <= board.col_cap,
                    "column {col} layer {cz}: {a}..{b}"
                );
                for s in base + a..base + b {
                    let r = board.get(s);
                    let at = board.column(r.y) * board.n + board.column(r.x);
                    assert_eq!((at, board.layer_of(r.z)), (col, cz), "slot {s} at {r:?}");
                    let i = board.id[s].load(Relaxed) as usize;
                    assert!(!seen[i], "sphere {i} twice");
                    seen[i] = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a sphere is missing");
    }

    /// The board's overlap test against every sphere's nearest image, at
    /// points near the spheres, in a box of three cells a side (27 slots a
    /// cell, a neighbour column on both sides the same across the edge),
    /// the paper's and one whose cells are just over a diameter.
    #[test]
    fn the_board_finds_the_overlaps_a_brute_force_finds() {
        for (n, l) in [(150, 4.0), (1300, 8.0), (2500, 12.01)] {
            let bed = dilated(n, l, 0.5);
            let board = Board::new(&bed).unwrap();
            check_layout(&board, n);
            let pos = &bed.packing.pos;
            let mut rng = crate::rng::stream(3, 3);
            let (mut hits, mut misses) = (0, 0);
            for q in 0..board.n * board.n * board.col_cap {
                let (col, k) = (q / board.col_cap, q % board.col_cap);
                if k >= board.layer_start(col, board.nz) {
                    continue;
                }
                for _ in 0..4 {
                    let step = Vec3::new(
                        rng.random::<f64>() * 2.0 - 1.0,
                        rng.random::<f64>() * 2.0 - 1.0,
                        rng.random::<f64>() * 2.0 - 1.0,
                    ) * 0.35;
                    let r = board.get(q) + step;
                    let (x, y) = (board.wrap(r.x).0, board.wrap(r.y).0);
                    let r = Vec3::new(x, y, r.z.max(0.5));
                    let me = board.id[q].load(Relaxed) as usize;
                    let brute = (0..n).any(|j| {
                        j != me && bed.packing.bbox.separation(&r, &pos[j]).norm_squared() < 1.0
                    });
                    let (xs, ys) = (
                        board.axis(board.column(x), x),
                        board.axis(board.column(y), y),
                    );
                    assert_eq!(
                        board.overlaps(q, &r, &xs, &ys).is_some(),
                        brute,
                        "L = {l}: sphere {me} at {r:?}"
                    );
                    if brute { hits += 1 } else { misses += 1 }
                }
            }
            assert!(
                hits > 50 && misses > 50,
                "L = {l}: {hits} overlaps, {misses} free"
            );
        }
    }

    /// Long steps move spheres across layers, columns and the box's edge
    /// every few trials: the board's layout holds after every domain, and
    /// what it writes back has no overlap.
    #[test]
    fn the_board_keeps_its_layout_through_long_steps() {
        for (n, l) in [(600, 6.0), (2000, 16.5)] {
            let mut bed = dilated(n, l, 0.5);
            let board = Board::new(&bed).unwrap();
            let m = domains_per_side(l);
            let edges: Vec<usize> = (0..=m).map(|j| j * board.n / m).collect();
            let mut accepted = 0;
            for batch in 0..6u64 {
                let shift = [
                    (batch as usize * 5) % board.n,
                    (batch as usize * 3) % board.n,
                ];
                for k in 0..m * m {
                    let (jx, jy) = (k % m, k / m);
                    let dom = Domain {
                        x0: (edges[jx] + shift[0]) % board.n,
                        wx: edges[jx + 1] - edges[jx],
                        y0: (edges[jy] + shift[1]) % board.n,
                        wy: edges[jy + 1] - edges[jy],
                    };
                    accepted +=
                        board.run_domain(&dom, 0.25, 2, &mut crate::rng::stream(batch, k as u64));
                    check_layout(&board, n);
                }
            }
            assert!(accepted > n as u64 / 2, "L = {l}: {accepted} accepted");
            let before: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
            board.write_back(&mut bed);
            let check = packing_core::check::check_overlaps(&bed.packing);
            assert!(
                check.overlaps.is_empty(),
                "L = {l}: {:?}",
                &check.overlaps[..1]
            );
            // The images follow the crossings: no sphere jumps by a period
            // (12 trials a sphere on average, 48 bounding any: a bound below
            // L = 16.5, where a crossing counted the wrong way shows).
            for (i, b) in before.iter().enumerate() {
                let u = bed.packing.unwrapped(i);
                assert!(
                    (u.x - b.x).abs() < 0.25 * 12.0 * 4.0 && (u.y - b.y).abs() < 0.25 * 12.0 * 4.0
                );
            }
        }
    }

    /// The hints change no decision: domains run with their hints, and
    /// the same domains on a board that never tests them, from the same
    /// streams, leave the same bits, while the hints rejected many trials.
    /// (Seen to fail with the check that a hint's slot holds a sphere
    /// removed: a slot past its column's end keeps a stale copy of a sphere
    /// that has moved.)
    #[test]
    fn hints_change_no_decision() {
        let bed = dilated(1300, 8.0, 0.5);
        let with = Board::new(&bed).unwrap();
        let without = Board {
            hints: false,
            ..Board::new(&bed).unwrap()
        };
        let m = domains_per_side(8.0);
        let edges: Vec<usize> = (0..=m).map(|j| j * with.n / m).collect();
        for batch in 0..8u64 {
            for k in 0..m * m {
                let (jx, jy) = (k % m, k / m);
                let dom = Domain {
                    x0: (edges[jx] + batch as usize) % with.n,
                    wx: edges[jx + 1] - edges[jx],
                    y0: (edges[jy] + 2 * batch as usize) % with.n,
                    wy: edges[jy + 1] - edges[jy],
                };
                let a = with.run_domain(&dom, 0.05, 3, &mut crate::rng::stream(batch, k as u64));
                let b = without.run_domain(&dom, 0.05, 3, &mut crate::rng::stream(batch, k as u64));
                assert_eq!(a, b, "batch {batch}, domain {k}: accepted");
            }
        }
        let hits = with.hint_hits.load(Relaxed);
        assert!(hits > 1000, "the hints rejected {hits} trials");
        assert_eq!(without.hint_hits.load(Relaxed), 0);
        for s in 0..with.pos.len() {
            assert_eq!(with.get(s), without.get(s), "slot {s}");
            assert_eq!(
                with.id[s].load(Relaxed),
                without.id[s].load(Relaxed),
                "slot {s}"
            );
        }
    }

    #[test]
    fn a_column_holds_every_sphere_that_fits_and_an_overfull_one_is_refused() {
        // k^2 prisms a slab, k = 2 for sides near a diameter: slabs of
        // sqrt(0.999^2 - 1/2) = 0.7054 for a = 1.
        assert_eq!(column_capacity(1.0, 30.0), 4 * 43);
        assert_eq!(column_capacity(1.0, 0.0), 4);
        // Wider columns, thinner slabs; at 4/3 (L = 4) k = 3 is fewer.
        assert!(column_capacity(8.0 / 7.0, 30.0) > column_capacity(1.0, 30.0));
        assert_eq!(column_capacity(4.0 / 3.0, 0.0), 9);
        let mut bed = dilated(1300, 8.0, 0.5);
        let cap = Board::new(&bed).unwrap().col_cap;
        let top = bed.packing.max_height();
        for i in 0..=cap {
            let z = 0.5 + (top - 0.5) * i as f64 / cap as f64;
            bed.packing.pos[i] = Vec3::new(3.0, 3.0, z);
        }
        assert!(
            matches!(Board::new(&bed), Err(CycleError::Crowded { capacity, .. }) if capacity == cap)
        );
    }
}
