//! A cell grid for neighbour queries in the periodic box.
//!
//! Cells are boxes of side `L / floor(L / min_cell)` in x and y (so they tile
//! the period exactly) and `min_cell` in z. With `min_cell = 1` every sphere
//! that can touch a point lies in the 3 x 3 x 3 block of cells around it.
//! Centres below z = 0 go to layer 0; layers are added as the bed grows.
//!
//! Queries take boxes in *unwrapped* coordinates: a cell index outside
//! `[0, nx)` is wrapped, and the centres found in it are shifted by the
//! matching multiple of L. So a query reports every periodic image that lies
//! in the box, each with its own shifted centre, even when the box is wider
//! than the period.
//!
//! **Layout.** The grid keeps its own copy of each centre next to its id, in
//! fixed-size slots, column by column (z fastest), so that a query reads a
//! few contiguous runs of memory instead of chasing an id into the position
//! array. A cell holds [`SLOTS`] entries inline; more (only in dense or
//! overlapping input) spill into a side table. Every move of a sphere must go
//! through [`CellGrid::update`] to keep the copy exact.

use crate::geometry::{PeriodicBox, Vec3};
use std::collections::HashMap;

/// Entries a cell holds inline. A unit cube holds at most four centres at
/// mutual distances of at least 1, so only overlapping input spills.
pub const SLOTS: usize = 4;

#[derive(Debug, Clone, Copy)]
struct Entry {
    p: [f64; 3],
    /// The sphere, or [`EMPTY`] for an unused slot.
    id: u32,
}

/// Marks an unused slot, so that a query can run through a column's slots
/// without looking up how many each cell holds.
const EMPTY: u32 = u32::MAX - 1;

impl Default for Entry {
    fn default() -> Self {
        Entry {
            p: [0.0; 3],
            id: EMPTY,
        }
    }
}

/// Spheres binned into cells, with a copy of their centres.
#[derive(Debug, Clone)]
pub struct CellGrid {
    l: f64,
    nx: usize,
    hx: f64,
    hz: f64,
    /// Layers allocated per column.
    nz_cap: usize,
    /// Layers in use (highest occupied layer + 1, at least).
    nz: usize,
    /// `slots[(col * nz_cap + iz) * SLOTS + k]`.
    slots: Vec<Entry>,
    /// Entries per cell, inline and spilled.
    count: Vec<u32>,
    /// Entries beyond [`SLOTS`], by cell.
    spill: HashMap<u32, Vec<Entry>>,
    /// Cell of each id, or `u32::MAX` when the id is not in the grid.
    cell_of: Vec<u32>,
    /// An upper bound on the highest centre in each (x, y) column.
    column_top: Vec<f64>,
}

const ABSENT: u32 = u32::MAX;

/// `floor(x)` as an integer. The baseline x86-64 target has no rounding
/// instruction, so `f64::floor` is a library call; cell indices need only
/// this truncation and its correction for negative values.
#[inline]
fn floor_index(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x { t - 1 } else { t }
}

/// A cell index wrapped into `[0, n)`, with the number of periods removed.
/// Query boxes reach at most a few cells past the period, so the common case
/// needs no division.
#[inline]
fn wrap_index(i: i64, n: i64) -> (usize, f64) {
    if (0..n).contains(&i) {
        (i as usize, 0.0)
    } else if (n..2 * n).contains(&i) {
        ((i - n) as usize, 1.0)
    } else if (-n..0).contains(&i) {
        ((i + n) as usize, -1.0)
    } else {
        let w = i.rem_euclid(n);
        (w as usize, ((i - w) / n) as f64)
    }
}

impl CellGrid {
    /// An empty grid over `bbox` whose cells are at least `min_cell` wide.
    pub fn new(bbox: PeriodicBox, min_cell: f64) -> Self {
        let l = bbox.length();
        let nx = ((l / min_cell).floor() as usize).max(1);
        let mut g = Self {
            l,
            nx,
            hx: l / nx as f64,
            hz: min_cell,
            nz_cap: 0,
            nz: 0,
            slots: Vec::new(),
            count: Vec::new(),
            spill: HashMap::new(),
            cell_of: Vec::new(),
            column_top: vec![f64::NEG_INFINITY; nx * nx],
        };
        g.grow(8);
        g
    }

    /// A grid holding every sphere of `pos` (wrapped positions).
    pub fn from_positions(bbox: PeriodicBox, min_cell: f64, pos: &[Vec3]) -> Self {
        let mut g = Self::new(bbox, min_cell);
        let top = pos.iter().map(|p| p.z).fold(0.0, f64::max);
        g.grow(g.layer_of(top) + 1);
        for (i, p) in pos.iter().enumerate() {
            g.insert(i as u32, p);
        }
        g
    }

    #[inline]
    fn layer_of(&self, z: f64) -> usize {
        if z > 0.0 { (z / self.hz) as usize } else { 0 }
    }

    #[inline]
    fn column_of(&self, p: &Vec3) -> usize {
        // Wrapped positions are in [0, L); the clamp guards the last ulp.
        let ix = ((p.x / self.hx) as usize).min(self.nx - 1);
        let iy = ((p.y / self.hx) as usize).min(self.nx - 1);
        iy * self.nx + ix
    }

    /// Makes room for at least `layers` layers, re-laying the columns out.
    fn grow(&mut self, layers: usize) {
        if layers <= self.nz_cap {
            return;
        }
        // Grow by a quarter at least: re-layouts stay rare and few layers idle.
        let new_cap = layers.max(self.nz_cap + self.nz_cap / 4).max(8);
        let ncol = self.nx * self.nx;
        let mut slots = vec![Entry::default(); ncol * new_cap * SLOTS];
        let mut count = vec![0u32; ncol * new_cap];
        let mut spill = HashMap::new();
        for col in 0..ncol {
            for iz in 0..self.nz_cap {
                let old = col * self.nz_cap + iz;
                let new = col * new_cap + iz;
                count[new] = self.count[old];
                let k = (self.count[old] as usize).min(SLOTS);
                slots[new * SLOTS..new * SLOTS + k]
                    .copy_from_slice(&self.slots[old * SLOTS..old * SLOTS + k]);
                if let Some(v) = self.spill.remove(&(old as u32)) {
                    spill.insert(new as u32, v);
                }
            }
        }
        for c in self.cell_of.iter_mut().filter(|c| **c != ABSENT) {
            let (col, iz) = (*c as usize / self.nz_cap, *c as usize % self.nz_cap);
            *c = (col * new_cap + iz) as u32;
        }
        self.slots = slots;
        self.count = count;
        self.spill = spill;
        self.nz_cap = new_cap;
    }

    /// Adds sphere `id` at wrapped position `p`.
    pub fn insert(&mut self, id: u32, p: &Vec3) {
        let iz = self.layer_of(p.z);
        self.grow(iz + 1);
        self.nz = self.nz.max(iz + 1);
        let col = self.column_of(p);
        let c = col * self.nz_cap + iz;
        let e = Entry {
            p: [p.x, p.y, p.z],
            id,
        };
        let k = self.count[c] as usize;
        if k < SLOTS {
            self.slots[c * SLOTS + k] = e;
        } else {
            self.spill.entry(c as u32).or_default().push(e);
        }
        self.count[c] += 1;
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
        let Some(&c) = self.cell_of.get(i) else {
            return;
        };
        if c == ABSENT {
            return;
        }
        self.cell_of[i] = ABSENT;
        let c = c as usize;
        let n = self.count[c] as usize;
        let inline = &mut self.slots[c * SLOTS..c * SLOTS + n.min(SLOTS)];
        if let Some(k) = inline.iter().position(|e| e.id == id) {
            // Fill the hole with the last entry: from the spill if any.
            if n > SLOTS {
                let v = self
                    .spill
                    .get_mut(&(c as u32))
                    .expect("spilled entries exist");
                let e = v.pop().expect("spill is not empty");
                if v.is_empty() {
                    self.spill.remove(&(c as u32));
                }
                self.slots[c * SLOTS + k] = e;
            } else {
                let last = c * SLOTS + n - 1;
                self.slots[c * SLOTS + k] = self.slots[last];
                self.slots[last] = Entry::default();
            }
        } else if let Some(v) = self.spill.get_mut(&(c as u32)) {
            if let Some(k) = v.iter().position(|e| e.id == id) {
                v.swap_remove(k);
            }
            if v.is_empty() {
                self.spill.remove(&(c as u32));
            }
        }
        self.count[c] -= 1;
    }

    /// Moves sphere `id` to wrapped position `p`.
    pub fn update(&mut self, id: u32, p: &Vec3) {
        let iz = self.layer_of(p.z);
        let col = self.column_of(p);
        let c = col * self.nz_cap + iz;
        if iz < self.nz_cap && self.cell_of.get(id as usize).copied() == Some(c as u32) {
            let n = self.count[c] as usize;
            let e = Entry {
                p: [p.x, p.y, p.z],
                id,
            };
            if let Some(k) = self.slots[c * SLOTS..c * SLOTS + n.min(SLOTS)]
                .iter()
                .position(|e| e.id == id)
            {
                self.slots[c * SLOTS + k] = e;
            } else if let Some(x) = self
                .spill
                .get_mut(&(c as u32))
                .and_then(|v| v.iter_mut().find(|e| e.id == id))
            {
                *x = e;
            }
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
        let (x0, x1) = (
            floor_index((x - r) / self.hx),
            floor_index((x + r) / self.hx),
        );
        let (y0, y1) = (
            floor_index((y - r) / self.hx),
            floor_index((y + r) / self.hx),
        );
        let n = self.nx as i64;
        for iy in y0..=y1 {
            let wy = wrap_index(iy, n).0;
            for ix in x0..=x1 {
                top = top.max(self.column_top[wy * self.nx + wrap_index(ix, n).0]);
            }
        }
        top
    }

    /// Calls `f(id, centre)` for every sphere image whose cell meets the box
    /// `[lo, hi]` (unwrapped coordinates); `centre` is the image's centre in
    /// the frame of the box. Candidates only: filter by distance.
    #[inline]
    pub fn for_each_in_box(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32, Vec3)) {
        self.find_in_box(lo, hi, |id, q| {
            f(id, q);
            false
        });
    }

    /// Like [`CellGrid::for_each_in_box`], but stops at the first image for
    /// which `f` returns true, and says whether there was one.
    #[inline]
    pub fn find_in_box(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32, Vec3) -> bool) -> bool {
        if self.nz == 0 || hi.z < 0.0 {
            return false;
        }
        let z0 = self.layer_of(lo.z);
        let z1 = self.layer_of(hi.z).min(self.nz - 1);
        if z0 > z1 {
            return false;
        }
        let n = self.nx as i64;
        let (x0, x1) = (floor_index(lo.x / self.hx), floor_index(hi.x / self.hx));
        let (y0, y1) = (floor_index(lo.y / self.hx), floor_index(hi.y / self.hx));
        for iy in y0..=y1 {
            let (wy, py) = wrap_index(iy, n);
            let sy = py * self.l;
            for ix in x0..=x1 {
                let (wx, px) = wrap_index(ix, n);
                let sx = px * self.l;
                let base = (wy * self.nx + wx) * self.nz_cap;
                // The column's cells from z0 to z1 are contiguous.
                for e in &self.slots[(base + z0) * SLOTS..(base + z1 + 1) * SLOTS] {
                    if e.id != EMPTY && f(e.id, Vec3::new(e.p[0] + sx, e.p[1] + sy, e.p[2])) {
                        return true;
                    }
                }
                if !self.spill.is_empty() {
                    for c in base + z0..=base + z1 {
                        if let Some(v) = self.spill.get(&(c as u32)) {
                            for e in v {
                                if f(e.id, Vec3::new(e.p[0] + sx, e.p[1] + sy, e.p[2])) {
                                    return true;
                                }
                            }
                        }
                    }
                }
            }
        }
        false
    }

    /// Whether any sphere image other than `skip` has its centre closer than
    /// `r` to `c` (strictly): the overlap test of trial moves.
    #[inline]
    pub fn any_closer_than(&self, c: Vec3, r: f64, skip: u32) -> bool {
        let d = Vec3::new(r, r, r);
        let r2 = r * r;
        self.find_in_box(c - d, c + d, |id, q| {
            id != skip && (q - c).norm_squared() < r2
        })
    }

    /// Calls `f(id, centre, distance)` for every sphere image within distance
    /// `r` of `c` (unwrapped), with the image's centre in the frame of `c`.
    #[inline]
    pub fn for_each_within(&self, c: Vec3, r: f64, mut f: impl FnMut(u32, Vec3, f64)) {
        let d = Vec3::new(r, r, r);
        let r2 = r * r;
        self.for_each_in_box(c - d, c + d, |id, q| {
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
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            };
            for _ in 0..300 {
                let edge = |u: f64| {
                    if u < 0.5 {
                        u * 0.2
                    } else {
                        l - (1.0 - u) * 0.2
                    }
                };
                let x = if next() < 0.5 {
                    edge(next())
                } else {
                    next() * l
                };
                let y = if next() < 0.5 {
                    edge(next())
                } else {
                    next() * l
                };
                pos.push(Vec3::new(
                    x.min(l * (1.0 - 1e-16)),
                    y.min(l * (1.0 - 1e-16)),
                    next() * 6.0,
                ));
            }
            let grid = CellGrid::from_positions(bbox, 1.0, &pos);
            let r = 1.0;
            for i in 0..pos.len() {
                let mut got: Vec<(u32, i64)> = Vec::new();
                grid.for_each_within(pos[i], r, |j, q, d| {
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

    /// Crowded (overlapping) input spills past the inline slots and is
    /// still found, moved and removed correctly, also across a re-layout.
    #[test]
    fn crowded_cells_spill_and_stay_consistent() {
        let bbox = PeriodicBox::new(3.0).unwrap();
        let mut pos: Vec<Vec3> = (0..10)
            .map(|k| Vec3::new(0.5 + 0.01 * k as f64, 0.5, 0.5))
            .collect();
        let mut g = CellGrid::from_positions(bbox, 1.0, &pos);
        let count = |g: &CellGrid, c: Vec3| {
            let mut v = Vec::new();
            g.for_each_within(c, 0.3, |j, _, _| v.push(j));
            v.sort();
            v
        };
        assert_eq!(count(&g, pos[0]), (0..10).collect::<Vec<_>>());
        g.remove(1);
        g.remove(8);
        pos[3] = Vec3::new(0.52, 0.5, 40.5); // forces a re-layout to more layers
        g.update(3, &pos[3]);
        assert_eq!(
            count(&g, Vec3::new(0.5, 0.5, 0.5)),
            vec![0, 2, 4, 5, 6, 7, 9]
        );
        assert_eq!(count(&g, pos[3]), vec![3]);
        pos[5].z = 0.55;
        g.update(5, &pos[5]);
        let mut z5 = 0.0;
        g.for_each_within(pos[5], 0.01, |j, q, _| {
            if j == 5 {
                z5 = q.z
            }
        });
        assert_eq!(z5, 0.55, "the grid's copy follows the update");
    }

    #[test]
    fn update_and_remove_keep_the_grid_consistent() {
        let bbox = PeriodicBox::new(4.0).unwrap();
        let mut pos = vec![Vec3::new(0.5, 0.5, 0.5), Vec3::new(3.9, 3.9, 0.5)];
        let mut g = CellGrid::from_positions(bbox, 1.0, &pos);
        let mut found = Vec::new();
        g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
        found.sort();
        assert_eq!(found, vec![0, 1], "image across the corner");
        pos[1] = Vec3::new(2.0, 2.0, 5.5);
        g.update(1, &pos[1]);
        found.clear();
        g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
        assert_eq!(found, vec![0]);
        g.remove(0);
        found.clear();
        g.for_each_within(pos[0], 1.0, |j, _, _| found.push(j));
        assert!(found.is_empty());
        assert!(g.top_near(2.0, 2.0, 0.1) >= 5.5);
    }
}
