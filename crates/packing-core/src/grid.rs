//! A cell grid for neighbour queries in the periodic box.
//!
//! Cells are boxes of side `L / floor(L / min_cell)` in x and y (so they tile
//! the period exactly) and `min_cell` in z. With `min_cell = 1` every sphere
//! that can touch a point lies in the 3 x 3 x 3 block of cells around it.
//! Layers are added as the bed grows; centres below z = 0 go to layer 0.
//!
//! Queries take boxes in *unwrapped* coordinates: a cell index outside
//! `[0, nx)` is wrapped, and the centres found in it are shifted by the
//! matching multiple of L. So a query reports every periodic image that lies
//! in the box, each with its own shifted centre, even when the box is wider
//! than the period.

use crate::geometry::{PeriodicBox, Vec3};

/// Spheres binned into cells. It stores ids only; positions are passed to each
/// call, so the grid never holds a stale copy of them.
#[derive(Debug, Clone)]
pub struct CellGrid {
    l: f64,
    nx: usize,
    hx: f64,
    hz: f64,
    nz: usize,
    cells: Vec<Vec<u32>>,
    /// Cell of each id, or `u32::MAX` when the id is not in the grid.
    cell_of: Vec<u32>,
    /// An upper bound on the highest centre in each (x, y) column.
    column_top: Vec<f64>,
}

const ABSENT: u32 = u32::MAX;

impl CellGrid {
    /// An empty grid over `bbox` whose cells are at least `min_cell` wide.
    pub fn new(bbox: PeriodicBox, min_cell: f64) -> Self {
        let l = bbox.length();
        let nx = ((l / min_cell).floor() as usize).max(1);
        Self {
            l,
            nx,
            hx: l / nx as f64,
            hz: min_cell,
            nz: 0,
            cells: Vec::new(),
            cell_of: Vec::new(),
            column_top: vec![f64::NEG_INFINITY; nx * nx],
        }
    }

    /// A grid holding every sphere of `pos` (wrapped positions).
    pub fn from_positions(bbox: PeriodicBox, min_cell: f64, pos: &[Vec3]) -> Self {
        let mut g = Self::new(bbox, min_cell);
        for (i, p) in pos.iter().enumerate() {
            g.insert(i as u32, p);
        }
        g
    }

    /// Cells per side in x and y.
    pub fn cells_per_side(&self) -> usize {
        self.nx
    }

    #[inline]
    fn layer_of(&self, z: f64) -> usize {
        if z > 0.0 { (z / self.hz) as usize } else { 0 }
    }

    #[inline]
    fn column_of(&self, p: &Vec3) -> usize {
        // Wrapped positions are in [0, L); clamp guards the last ulp.
        let ix = ((p.x / self.hx) as usize).min(self.nx - 1);
        let iy = ((p.y / self.hx) as usize).min(self.nx - 1);
        iy * self.nx + ix
    }

    fn ensure_layer(&mut self, iz: usize) {
        if iz >= self.nz {
            let per_layer = self.nx * self.nx;
            self.cells.resize_with((iz + 1) * per_layer, Vec::new);
            self.nz = iz + 1;
        }
    }

    /// Adds sphere `id` at wrapped position `p`.
    pub fn insert(&mut self, id: u32, p: &Vec3) {
        let iz = self.layer_of(p.z);
        self.ensure_layer(iz);
        let col = self.column_of(p);
        let c = iz * self.nx * self.nx + col;
        self.cells[c].push(id);
        let i = id as usize;
        if self.cell_of.len() <= i {
            self.cell_of.resize(i + 1, ABSENT);
        }
        self.cell_of[i] = c as u32;
        if p.z > self.column_top[col] {
            self.column_top[col] = p.z;
        }
    }

    /// Removes sphere `id`, if present.
    pub fn remove(&mut self, id: u32) {
        let i = id as usize;
        if let Some(&c) = self.cell_of.get(i) {
            if c != ABSENT {
                let cell = &mut self.cells[c as usize];
                if let Some(k) = cell.iter().position(|&x| x == id) {
                    cell.swap_remove(k);
                }
                self.cell_of[i] = ABSENT;
            }
        }
    }

    /// Moves sphere `id` to wrapped position `p`.
    pub fn update(&mut self, id: u32, p: &Vec3) {
        let iz = self.layer_of(p.z);
        let same = iz < self.nz
            && self.cell_of.get(id as usize).copied() == Some((iz * self.nx * self.nx + self.column_of(p)) as u32);
        if same {
            let col = self.column_of(p);
            if p.z > self.column_top[col] {
                self.column_top[col] = p.z;
            }
        } else {
            self.remove(id);
            self.insert(id, p);
        }
    }

    /// An upper bound on the highest centre whose column overlaps the
    /// horizontal square `[x - r, x + r] x [y - r, y + r]` (unwrapped), or
    /// negative infinity if those columns are empty.
    pub fn top_near(&self, x: f64, y: f64, r: f64) -> f64 {
        let mut top = f64::NEG_INFINITY;
        let (x0, x1) = (((x - r) / self.hx).floor() as i64, ((x + r) / self.hx).floor() as i64);
        let (y0, y1) = (((y - r) / self.hx).floor() as i64, ((y + r) / self.hx).floor() as i64);
        let n = self.nx as i64;
        for iy in y0..=y1 {
            for ix in x0..=x1 {
                let col = (iy.rem_euclid(n) * n + ix.rem_euclid(n)) as usize;
                top = top.max(self.column_top[col]);
            }
        }
        top
    }

    /// Calls `f(id, centre)` for every sphere image whose cell meets the box
    /// `[lo, hi]` (unwrapped coordinates); `centre` is the image's centre in
    /// the frame of the box. Candidates only: filter by distance.
    #[inline]
    pub fn for_each_in_box(&self, lo: Vec3, hi: Vec3, pos: &[Vec3], mut f: impl FnMut(u32, Vec3)) {
        if self.nz == 0 || hi.z < 0.0 {
            return;
        }
        let z0 = self.layer_of(lo.z);
        let z1 = self.layer_of(hi.z).min(self.nz - 1);
        if z0 > z1 {
            return;
        }
        let n = self.nx as i64;
        let (x0, x1) = ((lo.x / self.hx).floor() as i64, (hi.x / self.hx).floor() as i64);
        let (y0, y1) = ((lo.y / self.hx).floor() as i64, (hi.y / self.hx).floor() as i64);
        let per_layer = self.nx * self.nx;
        for iy in y0..=y1 {
            let wy = iy.rem_euclid(n);
            let sy = ((iy - wy) / n) as f64 * self.l;
            for ix in x0..=x1 {
                let wx = ix.rem_euclid(n);
                let sx = ((ix - wx) / n) as f64 * self.l;
                let col = (wy * n + wx) as usize;
                for iz in z0..=z1 {
                    for &id in &self.cells[iz * per_layer + col] {
                        let p = pos[id as usize];
                        f(id, Vec3::new(p.x + sx, p.y + sy, p.z));
                    }
                }
            }
        }
    }

    /// Calls `f(id, centre, distance)` for every sphere image within distance
    /// `r` of `c` (unwrapped), with the image's centre in the frame of `c`.
    #[inline]
    pub fn for_each_within(&self, c: Vec3, r: f64, pos: &[Vec3], mut f: impl FnMut(u32, Vec3, f64)) {
        let d = Vec3::new(r, r, r);
        let r2 = r * r;
        self.for_each_in_box(c - d, c + d, pos, |id, q| {
            let s2 = (q - c).norm_squared();
            if s2 <= r2 {
                f(id, q, s2.sqrt());
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every pair within `r` found by the grid, against all pairs with the
    /// minimum image, including across the periodic boundary.
    #[test]
    fn grid_matches_brute_force_across_boundary() {
        for &l in &[3.0, 3.7, 8.0] {
            let bbox = PeriodicBox::new(l).unwrap();
            // A deterministic scatter that puts many points near the edges.
            let mut pos = Vec::new();
            let mut s: u64 = 12345;
            let mut next = || {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            for _ in 0..300 {
                let edge = |u: f64| if u < 0.5 { u * 0.2 } else { l - (1.0 - u) * 0.2 };
                let x = if next() < 0.5 { edge(next()) } else { next() * l };
                let y = if next() < 0.5 { edge(next()) } else { next() * l };
                pos.push(Vec3::new(x.min(l * (1.0 - 1e-16)), y.min(l * (1.0 - 1e-16)), next() * 6.0));
            }
            let grid = CellGrid::from_positions(bbox, 1.0, &pos);
            let r = 1.0;
            for i in 0..pos.len() {
                let mut got: Vec<(u32, i64)> = Vec::new();
                grid.for_each_within(pos[i], r, &pos, |j, q, d| {
                    if j as usize != i {
                        assert!((d - (q - pos[i]).norm()).abs() < 1e-12);
                        got.push((j, (d * 1e9) as i64));
                    }
                });
                got.sort();
                let mut want: Vec<(u32, i64)> = (0..pos.len())
                    .filter(|&j| j != i)
                    .filter_map(|j| {
                        let d = bbox.separation(&pos[i], &pos[j]).norm();
                        (d <= r).then_some((j as u32, (d * 1e9) as i64))
                    })
                    .collect();
                want.sort();
                assert_eq!(got, want, "L = {l}, sphere {i} at {:?}", pos[i]);
            }
        }
    }

    #[test]
    fn update_and_remove_keep_the_grid_consistent() {
        let bbox = PeriodicBox::new(4.0).unwrap();
        let mut pos = vec![Vec3::new(0.5, 0.5, 0.5), Vec3::new(3.9, 3.9, 0.5)];
        let mut g = CellGrid::from_positions(bbox, 1.0, &pos);
        let mut found = Vec::new();
        g.for_each_within(pos[0], 1.0, &pos, |j, _, _| found.push(j));
        found.sort();
        assert_eq!(found, vec![0, 1], "image across the corner");
        pos[1] = Vec3::new(2.0, 2.0, 5.5);
        g.update(1, &pos[1]);
        found.clear();
        g.for_each_within(pos[0], 1.0, &pos, |j, _, _| found.push(j));
        assert_eq!(found, vec![0]);
        g.remove(0);
        found.clear();
        g.for_each_within(pos[0], 1.0, &pos, |j, _, _| found.push(j));
        assert!(found.is_empty());
        assert!(g.top_near(2.0, 2.0, 0.1) >= 5.5);
    }
}
