//! Coordination of bulk spheres (docs/model.md section 7.2): contacts per sphere,
//! recomputed from positions with `packing_core`'s contact finder, the
//! mean c and the fractions P(n).

use crate::slab::{Slab, SlabError};
use packing_core::geometry::on_base;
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
    let grid = CellGrid::from_packing(packing);
    (0..packing.len())
        .map(|i| {
            let (p, r) = (packing.pos[i], packing.radius[i]);
            let mut n = usize::from(on_base(p.z, r));
            grid.for_each_contact(p, r, i as u32, |_, _, _, _| n += 1);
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

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{PeriodicBox, Support};

    fn packing(l: f64, pts: impl IntoIterator<Item = Vec3>) -> Packing {
        let mut p = Packing::new(PeriodicBox::new(l).unwrap());
        for r in pts {
            p.push(r, Support::None);
        }
        p
    }

    /// FCC of touching spheres (cube a = sqrt 2) and simple cubic, both
    /// periodic in x and y: every bulk sphere has 12 and 6 contacts, through
    /// the periodic boundary at the box's edges.
    #[test]
    fn lattices_have_their_coordination_numbers() {
        let a = 2f64.sqrt();
        let mut fcc = Vec::new();
        for iz in 0..8 {
            for ix in 0..3 {
                for iy in 0..3 {
                    for (bx, by, bz) in [
                        (0.0, 0.0, 0.0),
                        (0.5, 0.5, 0.0),
                        (0.5, 0.0, 0.5),
                        (0.0, 0.5, 0.5),
                    ] {
                        fcc.push(Vec3::new(
                            (ix as f64 + bx) * a,
                            (iy as f64 + by) * a,
                            0.5 + (iz as f64 + bz) * a,
                        ));
                    }
                }
            }
        }
        let sc = (0..10).flat_map(|iz| {
            (0..4).flat_map(move |ix| {
                (0..4).map(move |iy| Vec3::new(ix as f64, iy as f64, 0.5 + iz as f64))
            })
        });
        for (name, p, expect) in [
            ("FCC", packing(3.0 * a, fcc), 12),
            ("simple cubic", packing(4.0, sc), 6),
        ] {
            let mut pass = Coordination::new(2.0);
            pass.accumulate(7, &p).unwrap();
            let f = pass.finish().remove(0);
            assert!(f.spheres > 20, "{name}: {} bulk spheres", f.spheres);
            assert_eq!(f.mean, expect as f64, "{name}");
            assert_eq!(f.p(expect), 1.0, "{name}: {:?}", f.histogram);
            assert_eq!(f.cycle, 7);
        }
    }

    /// HCP (ABAB triangular layers sqrt(2/3) apart) is not periodic in a
    /// square box: built finite, its interior spheres have 12 contacts and
    /// the spheres of a side face fewer.
    #[test]
    fn hcp_interior_spheres_touch_twelve() {
        let (h, s3) = ((2.0f64 / 3.0).sqrt(), 3f64.sqrt());
        let mut pts = Vec::new();
        for iz in 0..6 {
            let (sx, sy) = if iz % 2 == 0 {
                (0.0, 0.0)
            } else {
                (0.5, s3 / 6.0)
            };
            for j in 0..10 {
                for i in 0..10 {
                    pts.push(Vec3::new(
                        5.0 + i as f64 + 0.5 * (j % 2) as f64 + sx,
                        5.0 + j as f64 * s3 / 2.0 + sy,
                        0.5 + iz as f64 * h,
                    ));
                }
            }
        }
        let p = packing(40.0, pts.clone());
        let n = contact_numbers(&p);
        let mut interior = 0;
        for (r, &c) in pts.iter().zip(&n) {
            let inside =
                r.x > 7.5 && r.x < 12.5 && r.y > 7.0 && r.y < 11.5 && r.z > 1.0 && r.z < 3.5;
            if inside {
                assert_eq!(c, 12, "sphere at {r:?}");
                interior += 1;
            }
        }
        assert!(interior >= 40, "{interior} interior spheres");
        assert!(n.iter().any(|&c| c < 12));
    }
}
