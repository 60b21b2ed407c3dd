//! The clusters of overlapping holes: a cell grid of the holes, the pairs
//! of neighbouring cells, and the few holes larger than the cells.

use super::Hole;
use crate::delaunay::NONE;
use crate::union_find::UnionFind;
use packing_core::Packing;

/// Numbers the clusters of overlapping holes (periodic in x and y), with a
/// cell grid of its own: cells at least 2 r_max wide, so overlapping holes
/// are in the same or adjacent cells.
pub(super) fn label_clusters(packing: &Packing, holes: &mut [Hole]) {
    if holes.is_empty() {
        return;
    }
    let l = packing.bbox.length();
    let r_max = holes.iter().map(|h| h.radius).fold(0.0, f64::max);
    // Cells twice the radius of all but the largest 1 % of holes: pairs of
    // the others lie in neighbouring cells; each of the large ones is then
    // looked at against a wider block. (Cells sized for the single largest
    // hole would hold three times as many holes each.)
    let r_cut = {
        let mut r: Vec<f64> = holes.iter().map(|h| h.radius).collect();
        let k = (r.len() * 99 / 100).min(r.len() - 1);
        *r.select_nth_unstable_by(k, f64::total_cmp).1
    };
    let cell = (2.0 * r_cut).max(0.05);
    let n = (l / cell).floor() as usize;
    let mut sets = UnionFind::new(holes.len());
    if n < 3 {
        // Too few cells for distinct neighbours: all pairs.
        for i in 0..holes.len() {
            for j in i + 1..holes.len() {
                if overlap(packing, &holes[i], &holes[j]) {
                    sets.union(i as u32, j as u32);
                }
            }
        }
    } else {
        let grid = HoleGrid::new(holes, l, n, cell);
        grid.join_neighbour_cells(&mut sets);
        grid.join_large_holes(packing, r_cut, r_max, &mut sets);
    }
    number_clusters(holes, &mut sets);
}

/// Whether holes `a` and `b` overlap (periodic in x and y).
fn overlap(packing: &Packing, a: &Hole, b: &Hole) -> bool {
    let d = packing.bbox.separation(&a.centre, &b.centre);
    d.norm() < a.radius + b.radius
}

/// Whether the holes `a` and `b` (centre and radius), `b` shifted by `wx`
/// and `wy`, overlap.
fn close(a: &[f64; 4], b: &[f64; 4], wx: f64, wy: f64) -> bool {
    let (dx, dy, dz) = (b[0] + wx - a[0], b[1] + wy - a[1], b[2] - a[2]);
    let reach = a[3] + b[3];
    dx * dx + dy * dy + dz * dz < reach * reach
}

/// Numbers the sets of `sets` from 0 in the order of their first holes.
fn number_clusters(holes: &mut [Hole], sets: &mut UnionFind) {
    let mut label = vec![NONE; holes.len()];
    let mut next = 0;
    for (i, h) in holes.iter_mut().enumerate() {
        let root = sets.find(i as u32) as usize;
        if label[root] == NONE {
            label[root] = next;
            next += 1;
        }
        h.cluster = label[root];
    }
}

/// The cell grid of the holes: `n` x `n` columns of side `side`, `nz`
/// layers of height `cell` from `z_lo`, holes sorted by cell.
struct HoleGrid<'a> {
    /// The holes.
    holes: &'a [Hole],
    /// The box length.
    l: f64,
    /// Cells per side in x and y.
    n: usize,
    /// The cells' side in x and y.
    side: f64,
    /// The cells' height.
    cell: f64,
    /// The lowest hole centre.
    z_lo: f64,
    /// Layers of cells.
    nz: usize,
    /// The holes in cell order: index, centre and radius.
    sorted: Vec<(u32, [f64; 4])>,
    /// Where each cell's holes start in `sorted`.
    start: Vec<usize>,
}

impl<'a> HoleGrid<'a> {
    /// The grid of `holes` in a box of length `l`, `n` cells a side, cells
    /// `cell` high.
    fn new(holes: &'a [Hole], l: f64, n: usize, cell: f64) -> Self {
        let side = l / n as f64;
        let z_lo = holes
            .iter()
            .map(|h| h.centre.z)
            .fold(f64::INFINITY, f64::min);
        let z_hi = holes
            .iter()
            .map(|h| h.centre.z)
            .fold(f64::NEG_INFINITY, f64::max);
        let nz = ((z_hi - z_lo) / cell).floor() as usize + 1;
        let mut grid = HoleGrid {
            holes,
            l,
            n,
            side,
            cell,
            z_lo,
            nz,
            sorted: Vec::new(),
            start: Vec::new(),
        };
        // The holes in cell order (a counting sort, stable), centre and
        // radius side by side, so a cell's candidates are read contiguously.
        let cells: Vec<usize> = holes.iter().map(|h| grid.flat(grid.cell_of(h))).collect();
        let (order, start) = packing_core::grid::counting_order(&cells, n * n * nz);
        grid.sorted = order
            .iter()
            .map(|&i| {
                let h = &holes[i as usize];
                (i, [h.centre.x, h.centre.y, h.centre.z, h.radius])
            })
            .collect();
        grid.start = start;
        grid
    }

    /// The cell of hole `h`.
    fn cell_of(&self, h: &Hole) -> (usize, usize, usize) {
        let n = self.n;
        let ix = ((h.centre.x / self.side) as usize).min(n - 1);
        let iy = ((h.centre.y / self.side) as usize).min(n - 1);
        let iz = (((h.centre.z - self.z_lo) / self.cell) as usize).min(self.nz - 1);
        (ix, iy, iz)
    }

    /// The index of a cell in the flat order.
    fn flat(&self, (ix, iy, iz): (usize, usize, usize)) -> usize {
        (iz * self.n + iy) * self.n + ix
    }

    /// Cell i + d, |d| < n, wrapped once, with the shift of its holes.
    fn wrap(&self, i: usize, d: i64) -> (usize, f64) {
        let (n, l) = (self.n, self.l);
        let j = i as i64 + d;
        if j < 0 {
            ((j + n as i64) as usize, -l)
        } else if j as usize >= n {
            (j as usize - n, l)
        } else {
            (j as usize, 0.0)
        }
    }

    /// The holes of flat cell `c`.
    fn members(&self, c: usize) -> &[(u32, [f64; 4])] {
        &self.sorted[self.start[c]..self.start[c + 1]]
    }

    /// Joins the overlapping holes of each pair of neighbouring cells,
    /// once: the cell itself and the 13 neighbours of a half shell, with
    /// the periodic shift of the neighbour's holes in x and y.
    fn join_neighbour_cells(&self, sets: &mut UnionFind) {
        let (n, nz) = (self.n, self.nz);
        let mut half = Vec::with_capacity(13);
        for dz in -1i64..=1 {
            for dy in -1i64..=1 {
                for dx in -1i64..=1 {
                    if (dz, dy, dx) > (0, 0, 0) {
                        half.push((dx, dy, dz));
                    }
                }
            }
        }
        for iz in 0..nz {
            for iy in 0..n {
                for ix in 0..n {
                    let here = self.members(self.flat((ix, iy, iz)));
                    for (k, (i, p)) in here.iter().enumerate() {
                        for (j, q) in &here[k + 1..] {
                            if close(p, q, 0.0, 0.0) {
                                sets.union(*i, *j);
                            }
                        }
                    }
                    for &(dx, dy, dz) in &half {
                        let z = iz as i64 + dz;
                        if z < 0 || z >= nz as i64 {
                            continue;
                        }
                        let ((jx, wx), (jy, wy)) = (self.wrap(ix, dx), self.wrap(iy, dy));
                        let there = self.members(self.flat((jx, jy, z as usize)));
                        for (i, p) in here {
                            for (j, q) in there {
                                if close(p, q, wx, wy) {
                                    sets.union(*i, *j);
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// The holes larger than the cells (radius above `r_cut`): against every
    /// hole that could reach them, in a block of cells wide enough for
    /// r_i + `r_max`.
    fn join_large_holes(&self, packing: &Packing, r_cut: f64, r_max: f64, sets: &mut UnionFind) {
        let holes = self.holes;
        for (i, h) in holes.iter().enumerate() {
            if h.radius <= r_cut {
                continue;
            }
            let (ix, iy, iz) = self.cell_of(h);
            let k = ((h.radius + r_max) / self.side.min(self.cell)).ceil() as i64;
            if 2 * k + 1 > self.n as i64 {
                for (j, other) in holes.iter().enumerate() {
                    if j != i && overlap(packing, h, other) {
                        sets.union(i as u32, j as u32);
                    }
                }
                continue;
            }
            let p = [h.centre.x, h.centre.y, h.centre.z, h.radius];
            for dz in -k..=k {
                let z = iz as i64 + dz;
                if z < 0 || z >= self.nz as i64 {
                    continue;
                }
                for dy in -k..=k {
                    let (jy, wy) = self.wrap(iy, dy);
                    for dx in -k..=k {
                        let (jx, wx) = self.wrap(ix, dx);
                        for (j, q) in self.members(self.flat((jx, jy, z as usize))) {
                            if *j as usize != i && close(&p, q, wx, wy) {
                                sets.union(i as u32, *j);
                            }
                        }
                    }
                }
            }
        }
    }
}
