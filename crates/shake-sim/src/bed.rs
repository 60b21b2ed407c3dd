//! The packing being shaken, with what every phase needs beside it.

use packing_core::{CellGrid, Packing, Settler};
use std::f64::consts::PI;

/// The packing being shaken, with its neighbour grid and kernel buffers.
#[derive(Debug, Clone)]
pub struct Bed {
    /// The spheres.
    pub packing: Packing,
    /// The neighbour grid, always in step with `packing`.
    pub grid: CellGrid,
    /// The settle kernel's scratch buffers.
    pub settler: Settler,
}

impl Bed {
    /// A bed over an existing packing.
    pub fn new(packing: Packing) -> Self {
        let grid = CellGrid::from_packing(&packing);
        Self {
            packing,
            grid,
            settler: Settler::new(),
        }
    }

    /// Rebuilds the grid after every position changed.
    pub fn rebuild_grid(&mut self) {
        self.grid = CellGrid::from_packing(&self.packing);
    }

    /// Whole-bed volume fraction: sphere volume over the box (or the inside
    /// of the container) up to the top of the highest sphere, `N (pi/6) /
    /// (L^2 (z_max + 1/2))` for unit spheres in the periodic box.
    pub fn bed_volume_fraction(&self) -> f64 {
        let l = self.packing.bbox.length();
        let p = &self.packing;
        let walled = p.container.is_walled();
        if p.all_unit() && !walled {
            return p.len() as f64 * PI / 6.0 / (l * l * (p.max_height() + 0.5));
        }
        let volume: f64 = p.radius.iter().map(|r| 4.0 / 3.0 * PI * r * r * r).sum();
        let top = p
            .pos
            .iter()
            .zip(&p.radius)
            .map(|(c, r)| c.z + r)
            .fold(0.0, f64::max);
        if walled {
            volume / p.layer_volume(0.0, top)
        } else {
            volume / (l * l * top)
        }
    }
}
