//! What each pass computes from the frames, and the tables it writes: one
//! arm per pass of [`compute`], over the frames in parallel where a pass
//! sums per frame (partial results are added in frame order, so the tables
//! have the same bits on any number of threads), with the helpers that
//! write a table with its key.

use super::inputs::*;
use super::steady::steady;
use super::tables::*;
use super::windowed::compute_windowed;
use analysis::{Slab, bridges_of, surface::surface_of, volume::volume_fraction_in, volume_profile};
use anyhow::Result;
use packing_core::Packing;

/// Computes a pass and writes its tables; returns a one-line summary.
pub(super) fn compute(pass: PassName, ctx: &RunInputs, key: &Key) -> Result<String> {
    if pass == PassName::Steady {
        return steady(ctx, key);
    }
    let frames = ctx.frames.as_ref().expect("frames are loaded");
    let l = ctx.box_length;
    let params = &ctx.params;
    let bulk = |p: &Packing| Slab::bulk(p, params.bulk.margin);
    match pass {
        PassName::Volume => {
            let rows = per_frame("volume", frames, |c, p| {
                let slab = bulk(p)?;
                Ok((
                    c,
                    slab,
                    volume_fraction_in(p, slab),
                    volume_profile(p, params.volume.profile_width),
                ))
            })?;
            write(
                ctx,
                pass,
                "volume",
                key,
                l,
                vec![
                    ("cycle", u64s(rows.iter().map(|r| r.0).collect())),
                    ("slab_lo", f64s(rows.iter().map(|r| r.1.lo).collect())),
                    ("slab_hi", f64s(rows.iter().map(|r| r.1.hi).collect())),
                    ("phi", f64s(rows.iter().map(|r| r.2).collect())),
                ],
            )?;
            let (mut cyc, mut lo, mut hi, mut phi) = (vec![], vec![], vec![], vec![]);
            for r in &rows {
                for &(z, v) in &r.3 {
                    cyc.push(r.0);
                    lo.push(z);
                    hi.push(z + params.volume.profile_width);
                    phi.push(v);
                }
            }
            write(
                ctx,
                pass,
                "volume_profile",
                key,
                l,
                vec![
                    ("cycle", u64s(cyc)),
                    ("z_lo", f64s(lo)),
                    ("z_hi", f64s(hi)),
                    ("phi", f64s(phi)),
                ],
            )?;
            let vals: Vec<f64> = rows
                .iter()
                .filter(|r| r.0 >= ctx.from_cycle)
                .map(|r| r.2)
                .collect();
            Ok(mean_line("phi", &vals))
        }
        PassName::Coordination => {
            let rows = per_frame("coordination", frames, |c, p| {
                let mut pass = analysis::Coordination::new(params.bulk.margin);
                pass.accumulate(c, p)?;
                Ok(pass.finish().remove(0))
            })?;
            write(
                ctx,
                pass,
                "coordination",
                key,
                l,
                vec![
                    ("cycle", u64s(rows.iter().map(|r| r.cycle).collect())),
                    ("slab_lo", f64s(rows.iter().map(|r| r.slab.lo).collect())),
                    ("slab_hi", f64s(rows.iter().map(|r| r.slab.hi).collect())),
                    (
                        "spheres",
                        u64s(rows.iter().map(|r| r.spheres as u64).collect()),
                    ),
                    ("mean", f64s(rows.iter().map(|r| r.mean).collect())),
                ],
            )?;
            let (mut cyc, mut n, mut count, mut frac) = (vec![], vec![], vec![], vec![]);
            for r in &rows {
                for (k, &h) in r.histogram.iter().enumerate() {
                    if h > 0 {
                        cyc.push(r.cycle);
                        n.push(k as u32);
                        count.push(h as u64);
                        frac.push(r.p(k));
                    }
                }
            }
            write(
                ctx,
                pass,
                "coordination_pn",
                key,
                l,
                vec![
                    ("cycle", u64s(cyc)),
                    ("n", u32s(n)),
                    ("count", u64s(count)),
                    ("fraction", f64s(frac)),
                ],
            )?;
            let vals: Vec<f64> = rows
                .iter()
                .filter(|r| r.cycle >= ctx.from_cycle)
                .map(|r| r.mean)
                .collect();
            Ok(mean_line("c", &vals))
        }
        PassName::Contacts | PassName::Pairs | PassName::Displacement | PassName::Holes => {
            compute_windowed(pass, ctx, key)
        }
        PassName::Surface => {
            let rows = per_frame("surface", frames, |c, p| Ok((c, surface_of(p))))?;
            write(
                ctx,
                pass,
                "surface",
                key,
                l,
                vec![
                    ("cycle", u64s(rows.iter().map(|r| r.0).collect())),
                    ("z0", f64s(rows.iter().map(|r| r.1.z0).collect())),
                    ("sigma2", f64s(rows.iter().map(|r| r.1.sigma2).collect())),
                    (
                        "squares",
                        u64s(rows.iter().map(|r| r.1.squares as u64).collect()),
                    ),
                    (
                        "empty_squares",
                        u64s(rows.iter().map(|r| r.1.empty_squares as u64).collect()),
                    ),
                ],
            )?;
            let vals: Vec<f64> = rows
                .iter()
                .filter(|r| r.0 >= ctx.from_cycle)
                .map(|r| r.1.sigma2)
                .collect();
            Ok(mean_line("sigma2", &vals))
        }
        PassName::Bridges => {
            let rows = per_frame("bridges", frames, |c, p| Ok(bridges_of(c, p)))?;
            write(
                ctx,
                pass,
                "bridges",
                key,
                l,
                vec![
                    ("cycle", u64s(rows.iter().map(|r| r.cycle).collect())),
                    (
                        "pairs",
                        u64s(rows.iter().map(|r| r.pairs.len() as u64).collect()),
                    ),
                    (
                        "bridges",
                        u64s(rows.iter().map(|r| r.sizes.len() as u64).collect()),
                    ),
                    (
                        "spheres",
                        u64s(
                            rows.iter()
                                .map(|r| r.sizes.iter().sum::<usize>() as u64)
                                .collect(),
                        ),
                    ),
                    (
                        "largest",
                        u64s(
                            rows.iter()
                                .map(|r| r.sizes.first().copied().unwrap_or(0) as u64)
                                .collect(),
                        ),
                    ),
                ],
            )?;
            let (cyc, size, count) =
                size_histograms(rows.iter().map(|r| (r.cycle, r.sizes.clone())));
            write(
                ctx,
                pass,
                "bridge_sizes",
                key,
                l,
                vec![
                    ("cycle", u64s(cyc)),
                    ("size", u64s(size)),
                    ("bridges", u64s(count)),
                ],
            )?;
            let vals: Vec<f64> = rows
                .iter()
                .filter(|r| r.cycle >= ctx.from_cycle)
                .map(|r| r.pairs.len() as f64)
                .collect();
            Ok(mean_line("bridge pairs", &vals))
        }
        PassName::Steady => unreachable!("handled above"),
    }
}
