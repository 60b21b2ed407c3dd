//! The Monte Carlo consolidation on several cores: the checkerboard scheme
//! of massively parallel hard-particle Monte Carlo (Anderson, Jankowski,
//! Grubb, Engel and Glotzer, J. Comput. Phys. 254, 27 (2013)), with the
//! downhill rule of docs/model.md section 5, phase 2.
//!
//! **The scheme.** Each batch, the box is cut into `m x m` square domains
//! in x and y (`m` even, [`domains_per_side`]), the grid shifted by an
//! offset drawn uniformly in `[0, w)^2` (w = L / m), so that no sphere sits
//! at a domain edge for long. The domains are coloured by the parities of
//! their column and row; the four colours are taken in turn, and the
//! domains of one colour are consolidated at once, each by its own Monte
//! Carlo: `K n_D` trials (n_D its spheres, K the batch in sweeps), each
//! picking one of its spheres uniformly and proposing `r + d a` as the
//! serial phase does; accepted if lower, above the base, overlapping
//! nothing, **and still inside the domain**. Two domains of one colour are
//! a whole domain apart (w >= 2), so spheres kept inside them can never
//! touch, and every sphere they can touch outside lies in the frozen
//! domains around them: each domain's decisions are exact, and independent
//! of the others'.
//!
//! **Determinism.** A batch draws its offset and a key from the cycle's
//! stream; domain k of colour c draws from `rng::stream(key, 4 k + c)`. The
//! domains' results are applied in domain order after each colour, so the
//! result depends on the scene (through `m`, derived from L) and the seed,
//! never on the number of threads.
//!
//! **What differs from the serial phase**: the order of trials (domain by
//! domain, colour by colour, rather than one stream over the bed), and the
//! trials rejected for leaving their domain (a fraction about `2 d / w` of
//! the lateral steps near an edge; the stop counts them as rejections).
//! Measured against the serial scheme on the paper's bed in docs/scale.md.

use crate::bed::Bed;
use crate::consolidate::{Consolidation, draw_trial};
use crate::phase::ConsolidationReport;
use crate::rng::{Stream, stream};
use packing_core::geometry::Vec3;
use packing_core::grid::counting_order;
use rand::RngExt;
use rayon::prelude::*;

/// The domain width the scheme aims at: wide enough that the frozen band
/// around a domain (one diameter) is not most of what it reads, narrow
/// enough that a bed of 1e4 spheres has tens of domains per colour to share
/// between threads.
pub const TARGET_WIDTH: f64 = 4.0;

/// Domains per side for a box of side `l`: the even number whose width is
/// nearest [`TARGET_WIDTH`] from above, at least 2 (so one domain per colour
/// below L = 16). The scheme needs `l >= 4` (domains at least 2 wide).
pub fn domains_per_side(l: f64) -> usize {
    (2 * (l / (2.0 * TARGET_WIDTH)).floor() as usize).max(2)
}

/// The smallest box the scheme takes: two domains of width 2 per side.
pub const MIN_BOX: f64 = 4.0;

/// A coordinate wrapped into `[0, l)`. (Truncation and its correction for
/// negative values: `f64::floor` is a library call on the baseline x86-64
/// target, and this runs for every sphere of every batch.)
#[inline]
fn wrap(x: f64, l: f64) -> f64 {
    let q = x / l;
    let mut k = q as i64 as f64;
    if k > q {
        k -= 1.0;
    }
    let w = x - k * l;
    if w >= l {
        w - l
    } else if w < 0.0 {
        w + l
    } else {
        w
    }
}

/// The consolidation by the checkerboard scheme (see the module).
pub(crate) fn consolidate(
    c: &Consolidation,
    bed: &mut Bed,
    rng: &mut Stream,
) -> ConsolidationReport {
    let n = bed.packing.len();
    let l = bed.packing.bbox.length();
    assert!(
        l >= MIN_BOX,
        "the checkerboard scheme needs a box of at least {MIN_BOX}"
    );
    let m = domains_per_side(l);
    let w = l / m as f64;
    let sweeps = c.batch.unwrap_or(n as u64).max(1).div_ceil(n.max(1) as u64);
    let mut upos: Vec<Vec3> = (0..n).map(|i| bed.packing.unwrapped(i)).collect();
    let (mut trials, mut accepted_total) = (0u64, 0u64);
    let last_acceptance = loop {
        let key = rng.random::<u64>();
        let offset = [rng.random::<f64>() * w, rng.random::<f64>() * w];
        let mut board = Board::new(&upos, l, m, offset);
        let mut accepted = 0u64;
        for colour in 0..4 {
            let active: Vec<usize> = (0..m * m)
                .filter(|&k| (k % m) % 2 + 2 * ((k / m) % 2) == colour)
                .collect();
            let moved: Vec<(usize, Moved)> = active
                .par_iter()
                .map(|&k| {
                    let mut s = stream(key, 4 * k as u64 + colour as u64);
                    (k, board.run_domain(k, c.d, sweeps, &mut s))
                })
                .collect();
            for (k, mv) in moved {
                board.apply(k, &mv);
                accepted += mv.accepted;
            }
        }
        for (&i, p) in board.ids.iter().zip(&board.pos) {
            upos[i as usize] = *p;
        }
        let batch = sweeps * n as u64;
        trials += batch;
        accepted_total += accepted;
        let acceptance = accepted as f64 / batch as f64;
        if acceptance < c.e {
            break acceptance;
        }
    };
    crate::consolidate::write_back(bed, &upos);
    bed.rebuild_grid();
    ConsolidationReport {
        trials,
        accepted: accepted_total,
        last_acceptance,
        phi_bed: bed.bed_volume_fraction(),
    }
}

/// One batch's domains: which spheres each holds, sorted by the band of
/// the domain they lie in (within 1 of its low edge, in the middle, within 1
/// of its high edge, in x and in y: nine bands), so that a domain reads of
/// its neighbours only the bands that face it.
struct Board {
    l: f64,
    m: usize,
    w: f64,
    offset: [f64; 2],
    /// Sphere ids, domain by domain, band by band.
    ids: Vec<u32>,
    /// Their unwrapped positions, in the same order: a domain reads its
    /// own spheres and its neighbours' bands as contiguous runs (read
    /// through the ids, at N = 1e5, they cost more than the trials).
    pos: Vec<Vec3>,
    /// Where each (domain, band) run starts in `ids` and `pos`:
    /// `start[9 k + b]` (9 m^2 + 1 entries).
    start: Vec<usize>,
}

/// The band of a coordinate `t` of a domain's frame (in `[0, w)`): 0 within
/// 1 of the low edge, 2 within 1 of the high edge, 1 between. (A domain of
/// width 2 has no middle; its spheres are in 0 or 2.)
#[inline]
fn band(t: f64, w: f64) -> usize {
    if t < 1.0 {
        0
    } else if t >= w - 1.0 {
        2
    } else {
        1
    }
}

impl Board {
    fn new(upos: &[Vec3], l: f64, m: usize, offset: [f64; 2]) -> Self {
        let w = l / m as f64;
        let mut board = Self {
            l,
            m,
            w,
            offset,
            ids: Vec::new(),
            pos: Vec::new(),
            start: Vec::new(),
        };
        let run: Vec<usize> = upos
            .par_iter()
            .map(|u| {
                let (k, p) = board.locate(u);
                9 * k + 3 * band(p.y, w) + band(p.x, w)
            })
            .collect();
        (board.ids, board.start) = counting_order(&run, 9 * m * m);
        board.pos = board.ids.iter().map(|&i| upos[i as usize]).collect();
        board
    }

    /// The domain of a sphere at unwrapped `u`, and its coordinates in the
    /// domain's frame (x and y in `[0, w)`, up to round-off).
    #[inline]
    fn locate(&self, u: &Vec3) -> (usize, Vec3) {
        let (x, y) = (
            wrap(u.x - self.offset[0], self.l),
            wrap(u.y - self.offset[1], self.l),
        );
        let cx = ((x / self.w) as usize).min(self.m - 1);
        let cy = ((y / self.w) as usize).min(self.m - 1);
        (
            cy * self.m + cx,
            Vec3::new(x - cx as f64 * self.w, y - cy as f64 * self.w, u.z),
        )
    }

    /// A position in the frame of domain `k`: x and y within `[-1, w + 1)`
    /// if it can touch a sphere of the domain, the periodic image chosen.
    #[inline]
    fn in_frame(&self, k: usize, u: &Vec3) -> Vec3 {
        let (cx, cy) = (k % self.m, k / self.m);
        let frame = |v: f64, off: f64, c: usize| {
            let mut t = wrap(v - off, self.l) - c as f64 * self.w;
            if t >= self.w + 1.0 {
                t -= self.l;
            }
            if t < -1.0 {
                t += self.l;
            }
            t
        };
        Vec3::new(
            frame(u.x, self.offset[0], cx),
            frame(u.y, self.offset[1], cy),
            u.z,
        )
    }

    /// The positions of the spheres of domain `k`.
    fn own(&self, k: usize) -> &[Vec3] {
        &self.pos[self.start[9 * k]..self.start[9 * k + 9]]
    }

    /// The positions of the spheres of band (bx, by) of domain `k`.
    fn band_of(&self, k: usize, bx: usize, by: usize) -> &[Vec3] {
        let r = 9 * k + 3 * by + bx;
        &self.pos[self.start[r]..self.start[r + 1]]
    }

    /// The Monte Carlo of domain `k`: `sweeps` trials per sphere of the
    /// domain, against the frozen spheres around it.
    fn run_domain(&self, k: usize, d: f64, sweeps: u64, rng: &mut Stream) -> Moved {
        let own = self.own(k);
        let m = self.m;
        let (cx, cy) = (k % m, k / m);
        let mut local: Vec<Vec3> = own.iter().map(|u| self.locate(u).1).collect();
        let start: Vec<Vec3> = local.clone();
        // The frozen spheres that can touch the domain: the bands of the
        // domains around it that face it, each band once (with m = 2 the
        // neighbours on either side are one domain, which faces the domain
        // with both its edges). Of a neighbour `s` domains over (-1, 0, 1),
        // the bands within 1 of its high edge, all, within 1 of its low edge.
        let facing = |s: isize| -> &'static [usize] {
            match s {
                -1 => &[2],
                0 => &[0, 1, 2],
                _ => &[0],
            }
        };
        let mut seen: Vec<(usize, usize, usize)> = Vec::with_capacity(24);
        for sy in [-1isize, 0, 1] {
            for sx in [-1isize, 0, 1] {
                let jx = (cx + m).wrapping_add_signed(sx) % m;
                let jy = (cy + m).wrapping_add_signed(sy) % m;
                let j = jy * m + jx;
                if j == k {
                    continue;
                }
                for &by in facing(sy) {
                    for &bx in facing(sx) {
                        if seen.contains(&(j, bx, by)) {
                            continue;
                        }
                        seen.push((j, bx, by));
                        for u in self.band_of(j, bx, by) {
                            let p = self.in_frame(k, u);
                            if p.x >= -1.0
                                && p.x < self.w + 1.0
                                && p.y >= -1.0
                                && p.y < self.w + 1.0
                            {
                                local.push(p);
                            }
                        }
                    }
                }
            }
        }
        let mut cells = Cells::new(self.w, &local, own.len());
        let n_own = own.len();
        let mut accepted = 0u64;
        for _ in 0..sweeps * n_own as u64 {
            let Some((s, step)) = draw_trial(rng, n_own, d) else {
                continue;
            };
            let r = local[s] + step;
            let inside = r.z >= 0.5 && r.x >= 0.0 && r.x < self.w && r.y >= 0.0 && r.y < self.w;
            if inside && !cells.overlaps(s, &r) {
                local[s] = r;
                cells.moved(s, &r, &local);
                accepted += 1;
            }
        }
        // The domain's spheres by band again, where they are now: the next
        // colours read the bands of this domain that face them.
        let bands: Vec<usize> = local[..n_own]
            .iter()
            .map(|p| 3 * band(p.y, self.w) + band(p.x, self.w))
            .collect();
        let (order, band_start) = counting_order(&bands, 9);
        Moved {
            displacement: local[..n_own]
                .iter()
                .zip(&start)
                .map(|(a, b)| a - b)
                .collect(),
            accepted,
            order,
            band_start,
        }
    }

    /// Applies what domain `k` did: its spheres' displacements, and their
    /// new order by band.
    fn apply(&mut self, k: usize, mv: &Moved) {
        let base = self.start[9 * k];
        let n_own = mv.order.len();
        let (ids, pos): (Vec<u32>, Vec<Vec3>) = mv
            .order
            .iter()
            .map(|&q| {
                let q = q as usize;
                (self.ids[base + q], self.pos[base + q] + mv.displacement[q])
            })
            .unzip();
        self.ids[base..base + n_own].copy_from_slice(&ids);
        self.pos[base..base + n_own].copy_from_slice(&pos);
        for b in 1..9 {
            self.start[9 * k + b] = base + mv.band_start[b];
        }
    }
}

/// What a domain's Monte Carlo did: each own sphere's displacement (in the
/// order of `Board::own`), the trials accepted, and the new order of the
/// domain's spheres (indices into `Board::own`) by band where they ended,
/// with where each band starts in it (10 entries).
struct Moved {
    displacement: Vec<Vec3>,
    accepted: u64,
    order: Vec<u32>,
    band_start: Vec<usize>,
}

/// A domain's spheres binned into cells over its frame (x and y in
/// `[-1, w + 1)`, z from 0), each cell's positions contiguous. The cells are
/// wider than 1 by a slack, so that every sphere within 1 of a point lies in
/// the 3 x 3 x 3 cells around the point's while no sphere has moved more
/// than the slack from where it was binned: a move is written in place, and
/// the cells are binned again when one would exceed it.
struct Cells {
    n: usize,
    nz: usize,
    side: f64,
    slack: f64,
    /// `start[c]..start[c + 1]`: cell c's entries in `pos`.
    start: Vec<usize>,
    pos: Vec<Vec3>,
    /// Where each own sphere's entry is, and where it was binned.
    slot: Vec<u32>,
    binned: Vec<Vec3>,
}

/// The least slack of the cells beyond a width of 1.
const MIN_SLACK: f64 = 0.1;

impl Cells {
    /// Cells over `pos` (own spheres first, `n_own` of them).
    fn new(w: f64, pos: &[Vec3], n_own: usize) -> Self {
        let n = (((w + 2.0) / (1.0 + MIN_SLACK)).floor() as usize).max(1);
        let side = (w + 2.0) / n as f64;
        let top = pos.iter().fold(0.0f64, |t, p| t.max(p.z));
        let nz = (top / side) as usize + 2;
        let mut cells = Self {
            n,
            nz,
            side,
            slack: side - 1.0,
            start: Vec::new(),
            pos: Vec::new(),
            slot: vec![0; n_own],
            binned: Vec::new(),
        };
        cells.bin(pos);
        cells
    }

    fn bin(&mut self, pos: &[Vec3]) {
        let cell: Vec<usize> = pos.iter().map(|p| self.cell(p)).collect();
        let (order, start) = counting_order(&cell, self.n * self.n * self.nz);
        self.start = start;
        self.pos = order.iter().map(|&i| pos[i as usize]).collect();
        for (q, &i) in order.iter().enumerate() {
            if let Some(slot) = self.slot.get_mut(i as usize) {
                *slot = q as u32;
            }
        }
        self.binned = pos[..self.slot.len()].to_vec();
    }

    #[inline]
    fn coords(&self, p: &Vec3) -> [usize; 3] {
        let f = |v: f64, n: usize| ((v / self.side) as usize).min(n - 1);
        [
            f(p.x + 1.0, self.n),
            f(p.y + 1.0, self.n),
            f(p.z.max(0.0), self.nz),
        ]
    }

    #[inline]
    fn cell(&self, p: &Vec3) -> usize {
        let [x, y, z] = self.coords(p);
        (z * self.n + y) * self.n + x
    }

    /// Own sphere `s` moved to `r`; `pos` are every sphere's positions.
    fn moved(&mut self, s: usize, r: &Vec3, pos: &[Vec3]) {
        if (r - self.binned[s]).norm_squared() < self.slack * self.slack {
            self.pos[self.slot[s] as usize] = *r;
        } else {
            self.bin(pos);
        }
    }

    /// Whether own sphere `s` at `r` overlaps another sphere.
    fn overlaps(&self, s: usize, r: &Vec3) -> bool {
        let [x, y, z] = self.coords(r);
        let (x0, x1) = (x.saturating_sub(1), (x + 2).min(self.n));
        let me = self.slot[s] as usize;
        for cz in z.saturating_sub(1)..(z + 2).min(self.nz) {
            for cy in y.saturating_sub(1)..(y + 2).min(self.n) {
                let row = (cz * self.n + cy) * self.n;
                for q in self.start[row + x0]..self.start[row + x1] {
                    if q != me && (r - self.pos[q]).norm_squared() < 1.0 {
                        return true;
                    }
                }
            }
        }
        false
    }
}
