//! Coordination of bulk spheres (model.md section 7.2): contacts per sphere,
//! recomputed from positions with `packing_core`'s contact tolerance, the
//! mean c and the fractions P(n).

use crate::slab::{Slab, SlabError};
use packing_core::tolerance::CONTACT_TOL;
use packing_core::{CellGrid, Packing};

/// Coordination of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinationFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// The slab whose centres were counted.
    pub slab: Slab,
    /// Spheres whose centres are in the slab.
    pub spheres: usize,
    /// Mean number of contacts of those spheres (sphere-sphere and base).
    pub mean: f64,
    /// `histogram[n]`: how many of them have n contacts.
    pub histogram: Vec<usize>,
}

impl CoordinationFrame {
    /// The fraction P(n) of bulk spheres with n contacts.
    pub fn p(&self, n: usize) -> f64 {
        self.histogram.get(n).copied().unwrap_or(0) as f64 / self.spheres.max(1) as f64
    }
}

/// The number of contacts of every sphere, base included, from positions.
pub fn contact_numbers(packing: &Packing) -> Vec<usize> {
    let grid = CellGrid::from_positions(packing.bbox, 1.0, &packing.pos);
    (0..packing.len())
        .map(|i| {
            let mut n = usize::from(packing.pos[i].z <= 0.5 + CONTACT_TOL);
            grid.for_each_within(packing.pos[i], 1.0 + CONTACT_TOL, |j, _, _| {
                if j as usize != i {
                    n += 1;
                }
            });
            n
        })
        .collect()
}

/// The coordination pass over the bulk slab.
#[derive(Debug, Clone)]
pub struct Coordination {
    margin: f64,
    rows: Vec<CoordinationFrame>,
}

impl Coordination {
    /// A pass over the bulk slab with the given margin.
    pub fn new(margin: f64) -> Self {
        Self {
            margin,
            rows: Vec::new(),
        }
    }

    /// Measures one frame.
    pub fn accumulate(&mut self, cycle: u64, packing: &Packing) -> Result<(), SlabError> {
        let slab = Slab::bulk(packing, self.margin)?;
        let numbers = contact_numbers(packing);
        let mut histogram = Vec::new();
        let (mut count, mut total) = (0usize, 0usize);
        for (p, &n) in packing.pos.iter().zip(&numbers) {
            if slab.contains(p.z) {
                if histogram.len() <= n {
                    histogram.resize(n + 1, 0);
                }
                histogram[n] += 1;
                count += 1;
                total += n;
            }
        }
        let mean = total as f64 / count.max(1) as f64;
        self.rows.push(CoordinationFrame {
            cycle,
            slab,
            spheres: count,
            mean,
            histogram,
        });
        Ok(())
    }

    /// The per-frame results, in the order accumulated.
    pub fn finish(self) -> Vec<CoordinationFrame> {
        self.rows
    }
}
