//! Contact autocorrelation z(t) (docs/model.md section 7.3).
//!
//! For each bulk sphere i at a starting cycle t', b_i is the vector of which
//! other spheres it touches (1 for a contact, 0 otherwise; the base is not a
//! sphere and does not count). z(t) is the mean over those spheres and over
//! the starting cycles of the cosine between b_i(t') and b_i(t' + t):
//! |N_i(t') ∩ N_i(t' + t)| / sqrt(|N_i(t')| |N_i(t' + t)|), so z(0) = 1.
//! A sphere without sphere contacts at either time has no direction and is
//! left out of that term. Sphere identities are stable across cycles, which
//! is what makes the vectors comparable.
//!
//! The frames need not be consecutive: a run that stores every k-th cycle
//! (and the one before it, `output.store_pairs`) gives z(t) at the lags
//! between two stored cycles, each over the pairs of stored frames that far
//! apart; the other lags are NaN with no terms.

use crate::slab::{Slab, SlabError};
use packing_core::{CellGrid, Packing};

/// Which spheres each sphere touches in one frame, and which are in the bulk.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactFrame {
    /// Cycle the frame belongs to.
    pub cycle: u64,
    /// The bulk slab of the frame.
    pub slab: Slab,
    /// `ids[offsets[i]..offsets[i + 1]]`: the spheres i touches, ascending.
    pub offsets: Vec<u32>,
    /// Contact partners, sphere by sphere.
    pub ids: Vec<u32>,
    /// Whether each sphere's centre is in the bulk slab.
    pub bulk: Vec<bool>,
}

impl ContactFrame {
    /// The contacts of one frame ([`CellGrid::for_each_contact`]).
    pub fn of(cycle: u64, packing: &Packing, margin: f64) -> Result<Self, SlabError> {
        let slab = Slab::bulk(packing, margin)?;
        let grid = CellGrid::from_packing(packing);
        let mut offsets = Vec::with_capacity(packing.len() + 1);
        let mut ids = Vec::with_capacity(6 * packing.len());
        offsets.push(0);
        for (i, r) in packing.pos.iter().enumerate() {
            let start = ids.len();
            grid.for_each_contact(*r, packing.radius[i], i as u32, |j, _, _, _| ids.push(j));
            ids[start..].sort_unstable();
            offsets.push(ids.len() as u32);
        }
        let bulk = packing.pos.iter().map(|r| slab.contains(r.z)).collect();
        Ok(Self {
            cycle,
            slab,
            offsets,
            ids,
            bulk,
        })
    }

    /// The spheres sphere `i` touches.
    pub fn of_sphere(&self, i: usize) -> &[u32] {
        &self.ids[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }
}

/// Size of the intersection of two ascending lists.
fn common(a: &[u32], b: &[u32]) -> usize {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Less => i += 1,
            std::cmp::Ordering::Greater => j += 1,
            std::cmp::Ordering::Equal => {
                n += 1;
                i += 1;
                j += 1;
            }
        }
    }
    n
}

/// Parameters of z(t).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ContactParams {
    /// Largest lag t, in cycles.
    pub max_lag: usize,
    /// Margin of the bulk slab.
    pub margin: f64,
}

impl Default for ContactParams {
    /// Lags up to 20 cycles (z(20) is the longest lag the steady-state figures
    /// quote), the usual bulk.
    fn default() -> Self {
        Self {
            max_lag: 20,
            margin: crate::BULK_MARGIN,
        }
    }
}

/// z(t) with the number of (sphere, start) terms behind each lag.
#[derive(Debug, Clone, PartialEq)]
pub struct Autocorrelation {
    /// The parameters used.
    pub params: ContactParams,
    /// z(t) for t = 0, 1, ..., `max_lag` (NaN where no term exists).
    pub z: Vec<f64>,
    /// Terms averaged at each lag.
    pub terms: Vec<u64>,
}

/// The z(t) pass: frames come in increasing cycles, with or without gaps.
#[derive(Debug, Clone)]
pub struct ContactAutocorrelation {
    params: ContactParams,
    frames: Vec<ContactFrame>,
}

/// A frame out of order.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("z(t) needs frames in increasing cycles: cycle {got} after {previous}")]
pub struct OutOfOrder {
    /// The cycle before.
    pub previous: u64,
    /// The cycle given.
    pub got: u64,
}

impl ContactAutocorrelation {
    /// A new pass.
    pub fn new(params: ContactParams) -> Self {
        Self {
            params,
            frames: Vec::new(),
        }
    }

    /// Adds the next frame's contacts.
    pub fn accumulate(&mut self, frame: ContactFrame) -> Result<(), OutOfOrder> {
        if let Some(last) = self.frames.last()
            && frame.cycle <= last.cycle
        {
            return Err(OutOfOrder {
                previous: last.cycle,
                got: frame.cycle,
            });
        }
        self.frames.push(frame);
        Ok(())
    }

    /// z(t), the lags in parallel.
    pub fn finish(self) -> Autocorrelation {
        use rayon::prelude::*;
        let f = &self.frames;
        let rows: Vec<(f64, u64)> = (0..=self.params.max_lag)
            .into_par_iter()
            .map(|t| {
                let (mut sum, mut terms) = (0.0, 0u64);
                // Every pair of frames t cycles apart, in order of the
                // first (so the sum has the same bits on any threads).
                let pairs = f.iter().filter_map(|a| {
                    let at = a.cycle + t as u64;
                    f.binary_search_by_key(&at, |b| b.cycle)
                        .ok()
                        .map(|k| (a, &f[k]))
                });
                for (a, b) in pairs {
                    for i in 0..a.bulk.len().min(b.bulk.len()) {
                        if !a.bulk[i] {
                            continue;
                        }
                        let (na, nb) = (a.of_sphere(i), b.of_sphere(i));
                        if na.is_empty() || nb.is_empty() {
                            continue;
                        }
                        sum += common(na, nb) as f64 / ((na.len() * nb.len()) as f64).sqrt();
                        terms += 1;
                    }
                }
                (
                    if terms > 0 {
                        sum / terms as f64
                    } else {
                        f64::NAN
                    },
                    terms,
                )
            })
            .collect();
        Autocorrelation {
            params: self.params,
            z: rows.iter().map(|r| r.0).collect(),
            terms: rows.iter().map(|r| r.1).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(cycle: u64, lists: &[&[u32]]) -> ContactFrame {
        let mut offsets = vec![0u32];
        let mut ids = Vec::new();
        for l in lists {
            ids.extend_from_slice(l);
            offsets.push(ids.len() as u32);
        }
        ContactFrame {
            cycle,
            slab: Slab { lo: 0.0, hi: 1.0 },
            offsets,
            ids,
            bulk: vec![true; lists.len()],
        }
    }

    /// A constructed trajectory: sphere 0 keeps 4 contacts then swaps one
    /// of them each cycle; sphere 1 keeps its contacts. Exact cosines.
    #[test]
    fn constructed_trajectory_gives_exact_cosines() {
        let mut p = ContactAutocorrelation::new(ContactParams {
            max_lag: 2,
            margin: 0.0,
        });
        p.accumulate(frame(5, &[&[1, 2, 3, 4], &[0, 7, 8]]))
            .unwrap();
        p.accumulate(frame(6, &[&[1, 2, 3, 5], &[0, 7, 8]]))
            .unwrap();
        p.accumulate(frame(7, &[&[1, 2, 6, 9, 10], &[0, 7, 8]]))
            .unwrap();
        let z = p.finish();
        assert_eq!(z.z[0], 1.0);
        assert_eq!(z.terms, vec![6, 4, 2]);
        // Lag 1: sphere 0 gives 3/4 then 2/sqrt(20); sphere 1 gives 1 twice.
        let lag1 = (0.75 + 2.0 / 20f64.sqrt() + 2.0) / 4.0;
        assert!((z.z[1] - lag1).abs() < 1e-15, "{:?}", z.z);
        // Lag 2: sphere 0 gives 2/sqrt(20), sphere 1 gives 1.
        let lag2 = (2.0 / 20f64.sqrt() + 1.0) / 2.0;
        assert!((z.z[2] - lag2).abs() < 1e-15, "{:?}", z.z);
    }

    #[test]
    fn frames_out_of_order_are_an_error() {
        let mut p = ContactAutocorrelation::new(ContactParams::default());
        p.accumulate(frame(3, &[&[]])).unwrap();
        for got in [3, 2] {
            assert_eq!(
                p.accumulate(frame(got, &[&[]])),
                Err(OutOfOrder { previous: 3, got })
            );
        }
    }

    /// Frames of cycles 9, 10, 19, 20 (every 10th and the one before it):
    /// z(t) at lags 1, 9, 10 and 11 from the pairs that far apart, the
    /// other lags NaN with no terms; each lag is the mean of exact cosines.
    #[test]
    fn sparse_frames_give_the_lags_between_stored_cycles() {
        let mut p = ContactAutocorrelation::new(ContactParams {
            max_lag: 12,
            margin: 0.0,
        });
        let lists: [&[u32]; 4] = [&[1, 2, 3, 4], &[1, 2, 3, 5], &[1, 2, 6, 7], &[1, 8, 9, 10]];
        for (c, l) in [9, 10, 19, 20].into_iter().zip(lists) {
            p.accumulate(frame(c, &[l])).unwrap();
        }
        let z = p.finish();
        let mut terms = vec![0u64; 13];
        for (t, n) in [(0, 4), (1, 2), (9, 1), (10, 2), (11, 1)] {
            terms[t] = n;
        }
        assert_eq!(z.terms, terms);
        // Contacts in common, of 4: lag 1 (9,10) 3 and (19,20) 1; lag 9
        // (10,19) 2; lag 10 (9,19) 2 and (10,20) 1; lag 11 (9,20) 1.
        let want = [(0, 1.0), (1, 0.5), (9, 0.5), (10, 0.375), (11, 0.25)];
        for (t, v) in want {
            assert_eq!(z.z[t], v, "lag {t}: {:?}", z.z);
        }
        assert!(z.z[2..9].iter().all(|v| v.is_nan()), "{:?}", z.z);
    }

    /// The contacts of a simple cubic lattice across the periodic boundary:
    /// every sphere above the first layer touches its 4 in-plane neighbours
    /// (through the boundary at the edges) and the layers above and below.
    #[test]
    fn simple_cubic_contacts_across_the_boundary() {
        use packing_core::geometry::Vec3;
        use packing_core::{PeriodicBox, Support};
        let mut p = Packing::new(PeriodicBox::new(3.0).unwrap());
        for iz in 0..4 {
            for ix in 0..3 {
                for iy in 0..3 {
                    p.push(
                        Vec3::new(ix as f64, iy as f64, 0.5 + iz as f64),
                        Support::None,
                    );
                }
            }
        }
        let f = ContactFrame::of(0, &p, 0.0).unwrap();
        for i in 0..p.len() {
            let layer = i / 9;
            let expect = 4 + usize::from(layer > 0) + usize::from(layer < 3);
            assert_eq!(f.of_sphere(i).len(), expect, "sphere {i}");
        }
        // With a margin of 1 the bulk is the slab's, some layers in and
        // some out.
        let f = ContactFrame::of(0, &p, 1.0).unwrap();
        assert_eq!(f.slab, Slab::bulk(&p, 1.0).unwrap());
        for (i, r) in p.pos.iter().enumerate() {
            assert_eq!(f.bulk[i], f.slab.contains(r.z), "sphere {i}");
        }
        let inside = f.bulk.iter().filter(|&&b| b).count();
        assert!(inside > 0 && inside < p.len(), "{inside} in the bulk");
        // The base layer (z = 0.5) is below a margin of 1 whatever the top.
        assert!(f.bulk[..9].iter().all(|&b| !b) && f.bulk[9..18].iter().all(|&b| b));
    }

    /// Only bulk spheres with contacts in both frames count: a sphere
    /// outside the slab (whose contacts all change) and one with no
    /// contacts leave z(1) at sphere 0's 3/4, over one term.
    #[test]
    fn spheres_outside_the_bulk_or_without_contacts_do_not_count() {
        let mut p = ContactAutocorrelation::new(ContactParams {
            max_lag: 1,
            margin: 0.0,
        });
        for (c, l) in [
            (5, [&[1u32, 2, 3, 4][..], &[0, 7, 8], &[]]),
            (6, [&[1, 2, 3, 5], &[9], &[]]),
        ] {
            let mut f = frame(c, &l);
            f.bulk[1] = false;
            p.accumulate(f).unwrap();
        }
        let z = p.finish();
        assert_eq!(z.terms, vec![2, 1]);
        assert_eq!(z.z, vec![1.0, 0.75]);
    }
}
