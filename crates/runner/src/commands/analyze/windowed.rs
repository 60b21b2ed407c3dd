//! The passes over the steady window that correlate frames or pairs:
//! the contact autocorrelation, h(r) and g(z), H(r) and G(z), and the
//! holes. Split from [`super::passes`] only to keep each file readable.

use super::inputs::*;
use super::tables::*;
use analysis::contacts::{ContactAutocorrelation, ContactFrame};
use analysis::displacement::Displacements;
use analysis::holes::slice;
use analysis::pairs::Pairs;
use anyhow::{Context, Result, anyhow};
use arrow::array::{ArrayRef, BooleanArray};
use rayon::prelude::*;
use std::sync::Arc;

/// The tables of the contacts, pairs, displacement and holes passes.
pub(super) fn compute_windowed(pass: PassName, ctx: &RunInputs, key: &Key) -> Result<String> {
    let frames = ctx.frames.as_ref().expect("frames are loaded");
    let l = ctx.box_length;
    // Frames are stored in cycle order: the steady window is a tail.
    let steady_frames = &frames[frames.partition_point(|(c, _)| *c < ctx.from_cycle)..];
    let params = &ctx.params;
    match pass {
        PassName::Contacts => {
            let params = params.contacts;
            let cf = per_frame("contacts", steady_frames, |c, p| {
                Ok(ContactFrame::of(c, p, params.margin)?)
            })?;
            let mut z = ContactAutocorrelation::new(params);
            for f in cf {
                z.accumulate(f)?;
            }
            let z = z.finish();
            write(
                ctx,
                pass,
                "contacts",
                key,
                l,
                vec![
                    ("lag", u64s((0..z.z.len() as u64).collect())),
                    ("z", f64s(z.z.clone())),
                    ("terms", u64s(z.terms.clone())),
                ],
            )?;
            Ok(format!(
                "z(1) = {:.4}, z(10) = {:.4}, z(20) = {:.4}",
                z.z.get(1).copied().unwrap_or(f64::NAN),
                z.z.get(10).copied().unwrap_or(f64::NAN),
                z.z.get(20).copied().unwrap_or(f64::NAN)
            ))
        }
        PassName::Pairs => {
            let params = params.pairs;
            let parts = per_frame("pairs", steady_frames, |_, p| {
                let mut pass = Pairs::new(params);
                pass.accumulate(p)?;
                Ok(pass)
            })?;
            let mut it = parts.into_iter();
            let mut total = it
                .next()
                .ok_or_else(|| anyhow!("no frame from cycle {} on", ctx.from_cycle))?;
            it.for_each(|p| total.merge(p));
            let d = total.finish();
            let (h1, g1) = d.contact_peaks();
            let (mut kind, mut x, mut v, mut peak) = (vec![], vec![], vec![], vec![]);
            // The contact bin [1 - bin, 1), where contact_peaks reads h(1), g(1).
            let contact = ((1.0 / params.bin).round() as usize).saturating_sub(1);
            for (k, (r, h)) in d.r.iter().zip(&d.h).enumerate() {
                kind.push("h");
                x.push(*r);
                v.push(*h);
                peak.push(k == contact);
            }
            for (k, (z, g)) in d.z.iter().zip(&d.g).enumerate() {
                kind.push("g");
                x.push(*z);
                v.push(*g);
                peak.push(k == contact);
            }
            let half = params.bin / 2.0;
            write(
                ctx,
                pass,
                "pairs",
                key,
                l,
                vec![
                    ("distribution", strs(kind)),
                    ("bin_lo", f64s(x.iter().map(|c| c - half).collect())),
                    ("bin_hi", f64s(x.iter().map(|c| c + half).collect())),
                    ("separation", f64s(x)),
                    ("value", f64s(v)),
                    (
                        "contact_bin",
                        Arc::new(BooleanArray::from(peak)) as ArrayRef,
                    ),
                ],
            )?;
            Ok(format!(
                "bin {}: h(1) = {h1:.3}, g(1) = {g1:.3}",
                params.bin
            ))
        }
        PassName::Displacement => {
            let params = params.displacement;
            let windows: Vec<usize> = (0..frames.len().saturating_sub(1))
                .filter(|&k| frames[k].0 >= ctx.from_cycle && frames[k + 1].0 == frames[k].0 + 1)
                .collect();
            let parts = windows
                .par_iter()
                .map(|&k| {
                    let mut pass = Displacements::new(params);
                    pass.accumulate(&frames[k].1, &frames[k + 1].1)
                        .with_context(|| format!("cycle {}", frames[k + 1].0))?;
                    Ok(pass)
                })
                .collect::<Result<Vec<_>>>()?;
            let mut it = parts.into_iter();
            let mut total = it
                .next()
                .ok_or_else(|| anyhow!("no cycle from {} on", ctx.from_cycle))?;
            it.for_each(|p| total.merge(p));
            let d = total.finish();
            let minimum = d.first_minimum_of_g();
            let (mut kind, mut x, mut v, mut n) = (vec![], vec![], vec![], vec![]);
            for ((r, h), c) in d.r.iter().zip(&d.h).zip(&d.h_pairs) {
                kind.push("H");
                x.push(*r);
                v.push(*h);
                n.push(*c);
            }
            for ((z, g), c) in d.z.iter().zip(&d.g).zip(&d.g_pairs) {
                kind.push("G");
                x.push(*z);
                v.push(*g);
                n.push(*c);
            }
            let half = params.bin / 2.0;
            write(
                ctx,
                pass,
                "displacement",
                key,
                l,
                vec![
                    ("correlation", strs(kind)),
                    ("bin_lo", f64s(x.iter().map(|c| c - half).collect())),
                    ("bin_hi", f64s(x.iter().map(|c| c + half).collect())),
                    ("separation", f64s(x)),
                    ("value", f64s(v)),
                    ("pairs", u64s(n)),
                ],
            )?;
            Ok(match minimum {
                Some((z, g)) => format!(
                    "{} cycles; first minimum of G at z = {z:.3}: {g:.4}",
                    d.cycles
                ),
                None => format!("{} cycles; G has no minimum", d.cycles),
            })
        }
        PassName::Holes => {
            let params = params.holes;
            let rows = per_frame("holes", frames, |c, p| {
                let mut pass = analysis::Holes::new(params);
                pass.accumulate(c, p)?;
                Ok(pass.finish().remove(0))
            })?;
            let mut t = (
                vec![],
                vec![],
                vec![],
                vec![],
                vec![],
                vec![],
                vec![],
                vec![],
            );
            for f in &rows {
                for (k, h) in f.holes.iter().enumerate() {
                    t.0.push(f.cycle);
                    t.1.push(k as u32);
                    t.2.push(h.centre.x);
                    t.3.push(h.centre.y);
                    t.4.push(h.centre.z);
                    t.5.push(h.radius);
                    t.6.push(h.tetrahedra);
                    t.7.push(h.cluster);
                }
            }
            let smallest = t.5.iter().copied().fold(f64::INFINITY, f64::min);
            let sel: Vec<f64> = rows
                .iter()
                .filter(|f| f.cycle >= ctx.from_cycle)
                .flat_map(|f| f.holes.iter().map(|h| h.radius))
                .collect();
            let mean = sel.iter().sum::<f64>() / sel.len().max(1) as f64;
            write(
                ctx,
                pass,
                "holes",
                key,
                l,
                vec![
                    ("cycle", u64s(t.0)),
                    ("hole", u32s(t.1)),
                    ("x", f64s(t.2)),
                    ("y", f64s(t.3)),
                    ("z", f64s(t.4)),
                    ("radius", f64s(t.5)),
                    ("tetrahedra", u32s(t.6)),
                    ("cluster", u32s(t.7)),
                ],
            )?;
            let (cyc, size, count) =
                size_histograms(rows.iter().map(|f| (f.cycle, f.cluster_sizes())));
            write(
                ctx,
                pass,
                "hole_clusters",
                key,
                l,
                vec![
                    ("cycle", u64s(cyc)),
                    ("size", u64s(size)),
                    ("clusters", u64s(count)),
                ],
            )?;
            let (last_cycle, last) = frames.last().expect("frames");
            let discs = slice(last, &rows.last().expect("rows").holes, 0.5 * l);
            write(
                ctx,
                pass,
                "hole_slice",
                key,
                l,
                vec![
                    ("cycle", u64s(vec![*last_cycle; discs.len()])),
                    (
                        "kind",
                        strs(
                            discs
                                .iter()
                                .map(|d| if d.hole { "hole" } else { "sphere" })
                                .collect(),
                        ),
                    ),
                    ("id", u32s(discs.iter().map(|d| d.id).collect())),
                    ("x", f64s(discs.iter().map(|d| d.x).collect())),
                    ("z", f64s(discs.iter().map(|d| d.z).collect())),
                    ("radius", f64s(discs.iter().map(|d| d.radius).collect())),
                ],
            )?;
            let tets: usize = rows.iter().map(|f| f.tetrahedra).sum();
            Ok(format!(
                "{tets} tetrahedra; smallest hole radius {smallest:.7} ({:+.1e} from sqrt(6)/4 - 1/2); mean radius {mean:.4} from cycle {}",
                smallest - analysis::SMALLEST_HOLE,
                ctx.from_cycle
            ))
        }
        _ => unreachable!("the other passes are computed in passes.rs"),
    }
}
