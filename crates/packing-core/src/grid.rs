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
//! **Layout.** The grid keeps its own copy of each centre next to its id,
//! column by column: each (x, y) column owns a fixed-capacity run of entries,
//! packed from its start and ordered by layer, with a small table of where
//! each layer begins. A query over layers `z0..=z1` of a column reads one
//! contiguous run holding exactly the spheres of those cells: no empty slots,
//! no id chasing into the position array. (Fixed slots per cell, the layout
//! before, read six empty slots for every full one and spent a third of a
//! deposit waiting on those loads.) Within a cell, entries keep the order of
//! insertion, and a removal moves the cell's last entry into the gap, so
//! queries see every cell's spheres in a fixed order that depends only on
//! the sequence of inserts and removals. Every move of a sphere must go
//! through [`CellGrid::update`] to keep the copy exact.

use crate::geometry::{PeriodicBox, UNIT_SIGMA, Vec3, in_contact, overlapping};
use level::Level;

mod level;

/// The radius of the sphere the grid's callers reach for when they have
/// no other: a sphere of the unit diameter, the spheres of every scene
/// without sizes.
const UNIT_RADIUS: f32 = 0.5;

/// Spheres binned into cells by bands of radii, with a copy of their centres
/// and radii.
///
/// **Levels.** Each level holds one band of radii in cells at least twice
/// its largest radius wide: a bed of equal spheres has one level, a bed
/// whose radii span more than a factor of two has one level per factor of
/// two. A query box is the region where the centre of a sphere of the
/// smallest band ([`CellGrid::base_radius`]) may lie to matter; a larger
/// band's spheres are looked for in it grown by how much larger they are.
/// So a small sphere's query reads 3 x 3 x 3 cells of small spheres and a
/// few cells of large ones, where a single grid sized for the largest
/// sphere would read its whole neighbourhood in cells a large sphere wide.
#[derive(Debug, Clone)]
pub struct CellGrid {
    levels: Vec<Level>,
    /// The largest radius of each level's band.
    radius: Vec<f64>,
    /// How much larger each level's largest radius is than level 0's: by
    /// how much its query boxes grow.
    growth: Vec<f64>,
    /// Level of each id inserted (`u8::MAX` for an id never inserted).
    level_of: Vec<u8>,
    /// Whether every sphere ever inserted has the unit diameter.
    all_unit: bool,
}

/// Each level's band of radii: the largest radius of each factor-of-two
/// band above the smallest radius that `radii` hold.
fn bands(radii: impl Iterator<Item = f64>) -> Vec<f64> {
    let radii: Vec<f64> = radii.collect();
    let smallest = radii.iter().copied().fold(f64::INFINITY, f64::min);
    if !smallest.is_finite() {
        return vec![UNIT_RADIUS as f64];
    }
    let mut largest: Vec<f64> = Vec::new();
    for &r in &radii {
        let k = band_of(r, smallest);
        if largest.len() <= k {
            largest.resize(k + 1, 0.0);
        }
        largest[k] = largest[k].max(r);
    }
    largest.retain(|&r| r > 0.0);
    largest
}

/// The factor-of-two band of `r` above `smallest`.
fn band_of(r: f64, smallest: f64) -> usize {
    let mut k = 0;
    let mut edge = 2.0 * smallest;
    while r > edge {
        k += 1;
        edge *= 2.0;
    }
    k
}

impl CellGrid {
    /// An empty grid over `bbox` whose cells are at least `min_cell` wide,
    /// for spheres of diameter up to `min_cell` (one level).
    pub fn new(bbox: PeriodicBox, min_cell: f64) -> Self {
        Self::with_bands(bbox, &[0.5 * min_cell])
    }

    /// An empty grid over `bbox` for spheres of the radii `radii` holds
    /// (others up to the largest of them fit too).
    pub fn for_radii(bbox: PeriodicBox, radii: impl Iterator<Item = f64>) -> Self {
        Self::with_bands(bbox, &bands(radii))
    }

    fn with_bands(bbox: PeriodicBox, radius: &[f64]) -> Self {
        Self {
            levels: radius.iter().map(|&r| Level::new(bbox, 2.0 * r)).collect(),
            radius: radius.to_vec(),
            growth: radius.iter().map(|&r| r - radius[0]).collect(),
            level_of: Vec::new(),
            all_unit: true,
        }
    }

    /// A grid holding every sphere of `pos` (wrapped positions), as spheres
    /// of diameter `min_cell`: the grid of the passes that ask for distances
    /// between centres, not for contacts.
    pub fn from_positions(bbox: PeriodicBox, min_cell: f64, pos: &[Vec3]) -> Self {
        let mut g = Self::new(bbox, min_cell);
        let r = (0.5 * min_cell) as f32;
        g.reserve_height(pos.iter().map(|p| p.z).fold(0.0, f64::max));
        for (i, p) in pos.iter().enumerate() {
            g.insert(i as u32, p, r);
        }
        g
    }

    /// A grid holding every sphere of `packing` with its radius (for unit
    /// spheres, [`CellGrid::from_positions`] at cells of 1: the same grid).
    pub fn from_packing(packing: &crate::Packing) -> Self {
        if packing.all_unit() {
            return Self::from_positions(packing.bbox, 1.0, &packing.pos);
        }
        let mut g = Self::for_radii(packing.bbox, packing.radius.iter().copied());
        g.reserve_height(packing.max_height());
        for (i, p) in packing.pos.iter().enumerate() {
            g.insert(i as u32, p, packing.radius[i] as f32);
        }
        g
    }

    /// The largest radius of the smallest band: query boxes are grown by
    /// a moving sphere's radius plus this.
    #[inline]
    pub fn base_radius(&self) -> f64 {
        self.radius[0]
    }

    /// Whether every sphere the grid was given has the unit diameter (the
    /// settle kernel and the contact finder then take the arithmetic of
    /// unit spheres).
    #[inline]
    pub fn all_unit(&self) -> bool {
        self.all_unit
    }

    /// The largest radius the grid holds spheres of.
    pub fn largest_radius(&self) -> f64 {
        *self.radius.last().expect("a grid has a level")
    }

    /// Makes room for centres up to height `z` at once, so that a grid
    /// filled from the bottom up (a deposit) is not laid out again and again
    /// as it grows.
    pub fn reserve_height(&mut self, z: f64) {
        for level in &mut self.levels {
            level.reserve_height(z);
        }
    }

    /// The height of a layer of cells of the smallest band.
    pub fn layer_height(&self) -> f64 {
        self.levels[0].layer_height()
    }

    /// The bottom of the layer of cells of the smallest band holding height
    /// `z` (0 for the lowest layer, which also holds every centre below 0).
    pub fn layer_floor(&self, z: f64) -> f64 {
        self.levels[0].layer_floor(z)
    }

    fn level_for(&self, r: f32) -> usize {
        let r = r as f64;
        self.radius.iter().position(|&b| r <= b).unwrap_or_else(|| {
            panic!(
                "a sphere of radius {r} in a grid built for radii up to {}",
                self.largest_radius()
            )
        })
    }

    /// Adds sphere `id` of radius `r` at wrapped position `p`. The radius
    /// must be at most [`CellGrid::largest_radius`].
    pub fn insert(&mut self, id: u32, p: &Vec3, r: f32) {
        self.all_unit &= r == UNIT_RADIUS;
        let k = self.level_for(r);
        let i = id as usize;
        if self.level_of.len() <= i {
            self.level_of.resize(i + 1, u8::MAX);
        }
        self.level_of[i] = k as u8;
        self.levels[k].insert(id, p, r);
    }

    /// Removes sphere `id`, if present.
    pub fn remove(&mut self, id: u32) {
        if let Some(&k) = self.level_of.get(id as usize)
            && k != u8::MAX
        {
            self.levels[k as usize].remove(id);
        }
    }

    /// Puts sphere `id` of radius `r` at wrapped position `p`, whether it is
    /// in the grid or not. Every move of a sphere must go through here or
    /// [`CellGrid::update`] to keep the grid's copy exact.
    #[inline]
    pub fn put(&mut self, id: u32, p: &Vec3, r: f32) {
        self.all_unit &= r == UNIT_RADIUS;
        let k = self.level_for(r);
        let i = id as usize;
        if self.level_of.len() <= i {
            self.level_of.resize(i + 1, u8::MAX);
        }
        let old = self.level_of[i];
        if old != u8::MAX && old as usize != k {
            self.levels[old as usize].remove(id);
        }
        self.level_of[i] = k as u8;
        self.levels[k].update(id, p, Some(r));
    }

    /// Moves sphere `id`, which is in the grid, to wrapped position `p`.
    #[inline]
    pub fn update(&mut self, id: u32, p: &Vec3) {
        let k = self.level_of[id as usize] as usize;
        self.levels[k].update(id, p, None);
    }

    /// An upper bound on the highest centre of the smallest band whose
    /// column overlaps the horizontal square `[x - r, x + r] x [y - r, y + r]`
    /// (unwrapped), or negative infinity if those columns are empty.
    pub fn top_near(&self, x: f64, y: f64, r: f64) -> f64 {
        self.levels[0].top_near(x, y, r)
    }

    /// A height above which a sphere of radius `r` at `(x, y)` touches
    /// nothing in the grid (to within the contact tolerance, which the
    /// caller adds): over each level, the top of its centres within reach
    /// horizontally, plus `r` and the level's largest radius.
    #[inline]
    pub fn clear_height(&self, x: f64, y: f64, r: f64) -> f64 {
        let mut top = f64::NEG_INFINITY;
        for (level, &rk) in self.levels.iter().zip(&self.radius) {
            let reach = r + rk;
            top = top.max(level.top_near(x, y, reach) + reach);
        }
        top
    }

    /// Calls `f(id, centre, radius)` for every sphere image whose cell meets
    /// the box `[lo, hi]` (unwrapped coordinates), a larger band's in the box
    /// grown by how much larger its spheres are (see [`CellGrid`]); `centre`
    /// is the image's centre in the frame of the box. Candidates only:
    /// filter by distance.
    #[inline(always)]
    pub fn for_each_in_box(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32, Vec3, f64)) {
        self.find_in_box(lo, hi, |id, q, r| {
            f(id, q, r);
            false
        });
    }

    /// Like [`CellGrid::for_each_in_box`], but stops at the first image for
    /// which `f` returns true, and says whether there was one.
    #[inline(always)]
    pub fn find_in_box(
        &self,
        lo: Vec3,
        hi: Vec3,
        mut f: impl FnMut(u32, Vec3, f64) -> bool,
    ) -> bool {
        self.levels[0].find_in_box(lo, hi, &mut f)
            || (self.levels.len() > 1 && self.find_in_larger(lo, hi, &mut f))
    }

    /// [`CellGrid::find_in_box`] over the larger bands: out of line and
    /// through a dynamic call, so that the hot loop over the smallest band
    /// is inlined once per query, and the larger bands (few spheres) cost
    /// a call per sphere.
    #[inline(never)]
    fn find_in_larger(
        &self,
        lo: Vec3,
        hi: Vec3,
        f: &mut dyn FnMut(u32, Vec3, f64) -> bool,
    ) -> bool {
        for (level, &g) in self.levels.iter().zip(&self.growth).skip(1) {
            let grow = Vec3::repeat(g);
            if level.find_in_box(lo - grow, hi + grow, &mut *f) {
                return true;
            }
        }
        false
    }

    /// The number of levels (bands of radii).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Like [`CellGrid::for_each_in_box`] over the smallest band alone.
    #[inline(always)]
    pub fn for_each_in_base_box(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32, Vec3, f64)) {
        self.levels[0].find_in_box(lo, hi, |id, q, r| {
            f(id, q, r);
            false
        });
    }

    /// Like [`CellGrid::for_each_in_box`] over the larger bands alone (each
    /// in the box grown for it).
    #[inline]
    pub fn for_each_in_larger_boxes(&self, lo: Vec3, hi: Vec3, mut f: impl FnMut(u32, Vec3, f64)) {
        if self.levels.len() > 1 {
            self.find_in_larger(lo, hi, &mut |id, q, r| {
                f(id, q, r);
                false
            });
        }
    }

    /// Whether a sphere of radius `r` at `c` would overlap any sphere image
    /// other than `skip` ([`overlapping`]): the overlap test of the
    /// dilation's shifts.
    #[inline]
    pub fn overlaps_any(&self, c: Vec3, r: f64, skip: u32) -> bool {
        let d = Vec3::repeat(r + self.base_radius());
        self.find_in_box(c - d, c + d, |id, q, rq| {
            id != skip && overlapping((q - c).norm_squared(), r + rq)
        })
    }

    /// The contact finder: calls `f(id, centre, distance, sigma)` for every
    /// sphere image other than `skip` in contact with a sphere of radius `r`
    /// at `c` (unwrapped; [`in_contact`] at `sigma`, the sum of the radii),
    /// with the image's centre in the frame of `c`. Every contact of the
    /// workspace is found here or decided by `in_contact` on candidates the
    /// kernel already holds.
    #[inline]
    pub fn for_each_contact(
        &self,
        c: Vec3,
        r: f64,
        skip: u32,
        mut f: impl FnMut(u32, Vec3, f64, f64),
    ) {
        if r == UNIT_RADIUS as f64 && self.all_unit {
            // Unit spheres: one contact distance, 1.
            let d = Vec3::repeat(crate::geometry::contact_range(UNIT_SIGMA));
            self.for_each_in_base_box(c - d, c + d, |id, q, _| {
                let s2 = (q - c).norm_squared();
                if in_contact(s2, UNIT_SIGMA) && id != skip {
                    f(id, q, s2.sqrt(), UNIT_SIGMA);
                }
            });
        } else {
            let d = Vec3::repeat(crate::geometry::contact_range(r + self.base_radius()));
            self.for_each_in_box(c - d, c + d, |id, q, rq| {
                let s2 = (q - c).norm_squared();
                let sigma = r + rq;
                if in_contact(s2, sigma) && id != skip {
                    f(id, q, s2.sqrt(), sigma);
                }
            });
        }
    }

    /// Calls `f(id, centre, distance)` for every sphere image whose centre
    /// is within distance `r` of `c` (unwrapped), with the image's centre in
    /// the frame of `c`.
    #[inline]
    pub fn for_each_within(&self, c: Vec3, r: f64, mut f: impl FnMut(u32, Vec3, f64)) {
        let r2 = r * r;
        let d = Vec3::new(r, r, r);
        self.levels[0].find_in_box(c - d, c + d, |id, q, _| {
            let s2 = (q - c).norm_squared();
            if s2 <= r2 {
                f(id, q, s2.sqrt());
            }
            false
        });
        if self.levels.len() > 1 {
            self.within_larger(c, r, &mut f);
        }
    }

    /// [`CellGrid::for_each_within`] over the larger bands, out of line.
    #[inline(never)]
    fn within_larger(&self, c: Vec3, r: f64, f: &mut dyn FnMut(u32, Vec3, f64)) {
        let (r2, d) = (r * r, Vec3::new(r, r, r));
        for level in self.levels.iter().skip(1) {
            level.find_in_box(c - d, c + d, |id, q, _| {
                let s2 = (q - c).norm_squared();
                if s2 <= r2 {
                    f(id, q, s2.sqrt());
                }
                false
            });
        }
    }
}

/// What a [`CellGrid`] over a box of side `l`, with cells at least
/// `min_cell` wide, takes to hold centres up to height `top`: computed in
/// f64, so that an absurd size gives a large number, never an overflow.
/// Runners check it before building a grid (a box of 1e5 once asked for
/// 40 GB at once, one of 1e300 overflowed the cell count).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridSize {
    /// (x, y) columns: `floor(l / min_cell)^2`, the box's L^2 cells.
    pub columns: f64,
    /// Layers of cells the grid's tables cover (at least 8, as built).
    pub layers: f64,
    /// Bytes of the grid's arrays, with room for two centres per cell (the
    /// capacity the grid gives each column; a dense packing has 1.1).
    pub bytes: f64,
}

impl GridSize {
    /// The size of a grid for `l`, `min_cell` and `top`.
    pub fn of(l: f64, min_cell: f64, top: f64) -> Self {
        let side = (l / min_cell).floor().max(1.0);
        let layers = ((top.max(0.0) / min_cell).floor() + 1.0).max(8.0);
        let columns = side * side;
        // Per column: a layer table of u32 (layers + 1), two entries of
        // (3 f64 + id, padded to 32 bytes) per layer, the column's top and
        // its block top.
        let per_column = 4.0 * (layers + 1.0) + 2.0 * 32.0 * layers + 16.0;
        Self {
            columns,
            layers,
            bytes: columns * per_column,
        }
    }

    /// Whether every cell has a code the grid can store (a u32 per sphere
    /// holds `column * layers + layer`; a growing grid's tables may cover a
    /// quarter more layers than it uses).
    pub fn codes_fit(&self) -> bool {
        self.columns * self.layers * 1.25 < u32::MAX as f64
    }
}

/// A counting sort: the indices of `keys` (each below `bins`) ordered by
/// key, ties in index order, and where each key's run starts in that order
/// (`bins + 1` entries). How spheres are binned into columns, domains,
/// bands or cells by the passes and schemes that lay them out afresh.
pub fn counting_order(keys: &[usize], bins: usize) -> (Vec<u32>, Vec<usize>) {
    let mut start = vec![0usize; bins + 1];
    for &k in keys {
        start[k + 1] += 1;
    }
    for b in 0..bins {
        start[b + 1] += start[b];
    }
    let mut fill = start.clone();
    let mut order = vec![0u32; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        order[fill[k]] = i as u32;
        fill[k] += 1;
    }
    (order, start)
}

#[cfg(test)]
mod tests;
