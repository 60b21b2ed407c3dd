//! `powder analyze RUN_DIR`: the measurement passes of model.md section 7
//! over a run's stored frames, one or more Parquet tables per pass in
//! `RUN_DIR/analysis/` (docs/data-format.md).
//!
//! Never re-simulates. A pass is recomputed only when its tables are
//! missing, or were made by another version of the pass, with other
//! parameters or from other input (the frames' content hash; for `steady`,
//! the keys of the tables it summarizes); `--force` recomputes anyway. Each
//! table records its pass, version, parameters, input and run in its
//! metadata, which is what the next call compares.
//!
//! Per-frame passes run in parallel over frames (rayon); passes that sum
//! over frames sum per-frame partial results in frame order, so the tables
//! have the same bits for any number of threads.

use crate::commands::run::{Manifest, RunStatus, read_manifest};
use crate::progress::Progress;
use crate::store::{self, batch_of, keys};
use analysis::contacts::{ContactAutocorrelation, ContactFrame};
use analysis::displacement::Displacements;
use analysis::holes::slice;
use analysis::pairs::Pairs;
use analysis::{
    PassKind, PassParams, Slab, block_average, bridges_of, surface::surface_of,
    volume::volume_fraction_in, volume_profile,
};
use anyhow::{Context, Result, anyhow, bail};
use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use packing_core::Packing;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::hash::Hasher;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Arguments of `powder analyze`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run folder written by `powder run` (with its frames.parquet).
    pub run_dir: PathBuf,
    /// Passes to run (default: all). Repeat the flag for several.
    #[arg(long = "pass", value_enum)]
    pub passes: Vec<PassName>,
    /// Recompute even the passes that are up to date.
    #[arg(long)]
    pub force: bool,
    /// First cycle of the steady state for the passes that average over
    /// cycles (contacts, pairs, displacement, steady). Default: the start of
    /// the last stage plus a third of its cycles (`analysis::transient_cut`).
    #[arg(long)]
    pub from_cycle: Option<u64>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub threads: Option<u32>,
}

/// The passes, in the order they run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, clap::ValueEnum)]
pub enum PassName {
    /// Bulk volume fraction per frame, and its height profile.
    Volume,
    /// Bulk coordination: mean c and P(n) per frame.
    Coordination,
    /// Contact autocorrelation z(t).
    Contacts,
    /// Pair distributions h(r) and g(z).
    Pairs,
    /// Displacement correlations H(r) and G(z) over one cycle.
    Displacement,
    /// Delaunay holes, their clusters, and a slice for pictures.
    Holes,
    /// Surface width sigma^2 and bed height z0 per frame.
    Surface,
    /// Bridges (spheres that support each other) per frame.
    Bridges,
    /// Steady-state means with block-averaging error bars.
    Steady,
}

impl PassName {
    /// The pass in the analysis crate, which owns its identity.
    pub fn kind(self) -> PassKind {
        match self {
            PassName::Volume => PassKind::Volume,
            PassName::Coordination => PassKind::Coordination,
            PassName::Contacts => PassKind::Contacts,
            PassName::Pairs => PassKind::Pairs,
            PassName::Displacement => PassKind::Displacement,
            PassName::Holes => PassKind::Holes,
            PassName::Surface => PassKind::Surface,
            PassName::Bridges => PassKind::Bridges,
            PassName::Steady => PassKind::Steady,
        }
    }

    /// The command-line name of an analysis pass.
    pub fn of(kind: PassKind) -> Self {
        match kind {
            PassKind::Volume => PassName::Volume,
            PassKind::Coordination => PassName::Coordination,
            PassKind::Contacts => PassName::Contacts,
            PassKind::Pairs => PassName::Pairs,
            PassKind::Displacement => PassName::Displacement,
            PassKind::Holes => PassName::Holes,
            PassKind::Surface => PassName::Surface,
            PassKind::Bridges => PassName::Bridges,
            PassKind::Steady => PassName::Steady,
        }
    }

    /// Every pass, in running order.
    pub fn all() -> [PassName; 9] {
        PassKind::ALL.map(PassName::of)
    }

    /// The name used in file names and metadata.
    pub fn name(self) -> &'static str {
        self.kind().name()
    }

    /// The pass's version: bumped whenever what it computes changes, which
    /// makes every table it wrote stale.
    pub fn version(self) -> u32 {
        self.kind().version()
    }

    /// The tables the pass writes.
    pub fn tables(self) -> &'static [&'static str] {
        self.kind().tables()
    }
}

/// The passes whose per-frame tables `steady` summarizes.
fn summarized() -> [PassName; 5] {
    PassKind::SUMMARIZED.map(PassName::of)
}

/// Everything a pass needs: the run, its frames (read once, when a pass
/// needs them) and the steady-state window.
struct RunInputs {
    dir: PathBuf,
    run_id: String,
    fingerprint: String,
    from_cycle: u64,
    box_length: f64,
    frames: Option<Vec<(u64, Packing)>>,
    /// Every pass's parameters: what the passes compute with and what
    /// their tables are keyed on.
    params: PassParams,
}

/// Runs the analyze command.
pub fn run(a: &Args) -> Result<ExitCode> {
    super::set_threads(a.threads);
    let dir = &a.run_dir;
    let manifest = read_manifest(dir)?
        .ok_or_else(|| anyhow!("{}: not a run folder (no manifest.json)", dir.display()))?;
    let frames_path = dir.join("frames.parquet");
    if manifest.status != RunStatus::Complete || !frames_path.exists() {
        bail!(
            "{}: the run is not complete ({} of {} cycles; `powder run` resumes it)",
            dir.display(),
            manifest.cycles_done,
            manifest.total_cycles
        );
    }
    // An analysis that was killed leaves temporary files: litter, never
    // under a final name.
    store::remove_stale_temps(&dir.join("analysis"))?;
    let stage_cycles: Vec<u64> = manifest.scene.stages.iter().map(|s| s.cycles).collect();
    let default_from = analysis::default_window(&stage_cycles);
    let from_cycle = a.from_cycle.unwrap_or(default_from);
    if from_cycle > manifest.total_cycles {
        bail!(
            "--from-cycle {from_cycle}: the run has {} cycles",
            manifest.total_cycles
        );
    }
    let started = Instant::now();
    let mut ctx = RunInputs {
        dir: dir.clone(),
        run_id: manifest.run_id.clone(),
        fingerprint: fingerprint(&frames_path)?,
        from_cycle,
        box_length: manifest.scene.box_length,
        frames: None,
        params: PassParams::default(),
    };
    let mut chosen: Vec<PassName> = if a.passes.is_empty() {
        PassName::all().to_vec()
    } else {
        a.passes.clone()
    };
    if chosen.contains(&PassName::Steady) {
        // steady summarizes these tables: bring them up to date first.
        chosen.extend(summarized());
    }
    chosen.sort();
    chosen.dedup();
    let every_cycle = manifest.scene.store_every == 1;
    let mut ran = 0;
    for pass in chosen {
        let params = params_of(pass, &ctx)?;
        let key = Key {
            version: pass.version(),
            params: params.clone(),
            input: input_of(pass, &ctx)?,
        };
        match stale_reason(&ctx.dir, pass, &key) {
            None if !a.force => {
                println!("{:<13} up to date", pass.name());
                continue;
            }
            reason => {
                let why = if a.force {
                    "forced".to_string()
                } else {
                    reason.unwrap_or_default()
                };
                if matches!(pass, PassName::Contacts | PassName::Displacement) && !every_cycle {
                    println!(
                        "{:<13} skipped: needs every cycle stored (the scene stores every {})",
                        pass.name(),
                        manifest.scene.store_every
                    );
                    continue;
                }
                let t = Instant::now();
                if pass != PassName::Steady && ctx.frames.is_none() {
                    ctx.frames = Some(load_frames(&frames_path, &manifest)?);
                }
                // A pass that fails on the frames says which file it read.
                let summary = if pass == PassName::Steady {
                    compute(pass, &ctx, &key)?
                } else {
                    compute(pass, &ctx, &key).with_context(|| {
                        format!("{}: pass {}", frames_path.display(), pass.name())
                    })?
                };
                ran += 1;
                println!(
                    "{:<13} {why}: recomputed in {:.2} s{}",
                    pass.name(),
                    t.elapsed().as_secs_f64(),
                    if summary.is_empty() {
                        String::new()
                    } else {
                        format!("; {summary}")
                    }
                );
            }
        }
    }
    if ran == 0 {
        println!("nothing to do: every table is up to date (--force recomputes)");
    } else {
        println!(
            "{ran} pass(es) in {:.2} s; tables in {}",
            started.elapsed().as_secs_f64(),
            ctx.dir.join("analysis").display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// The content hash of a file (xxHash64, streamed), as 16 hex digits.
fn fingerprint(path: &Path) -> Result<String> {
    let mut f =
        std::fs::File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let mut h = twox_hash::XxHash64::with_seed(0);
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f
            .read(&mut buf)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        if n == 0 {
            break;
        }
        h.write(&buf[..n]);
    }
    Ok(format!("{:016x}", h.finish()))
}

/// The run's frames, which must be the system its manifest describes.
fn load_frames(path: &Path, m: &Manifest) -> Result<Vec<(u64, Packing)>> {
    let stored = store::read_frames(path)?;
    let (_, c, p) = &stored.frames[0];
    if p.len() != m.scene.n || p.bbox.length() != m.scene.box_length {
        bail!(
            "{}: cycle {c} has {} spheres in L = {}, but the run's manifest says n = {} and box = {}",
            path.display(),
            p.len(),
            p.bbox.length(),
            m.scene.n,
            m.scene.box_length
        );
    }
    Ok(stored.frames.into_iter().map(|(_, c, p)| (c, p)).collect())
}

/// What a table must match to be up to date.
#[derive(Debug, Clone, PartialEq)]
struct Key {
    version: u32,
    params: String,
    input: String,
}

fn table_path(dir: &Path, table: &str) -> PathBuf {
    dir.join("analysis").join(format!("{table}.parquet"))
}

/// The parameters of a pass as canonical JSON: the pass's parameter struct
/// serialized field by field (so a field added to it changes the key), and
/// what the runner adds (the steady window, the slice's place).
fn params_of(pass: PassName, ctx: &RunInputs) -> Result<String> {
    let p = &ctx.params;
    let from_cycle = serde_json::json!({ "from_cycle": ctx.from_cycle });
    let v = match pass {
        PassName::Volume => key_json(&p.volume, None)?,
        PassName::Coordination | PassName::Surface | PassName::Bridges => key_json(&p.bulk, None)?,
        PassName::Contacts => key_json(&p.contacts, Some(from_cycle))?,
        PassName::Pairs => key_json(&p.pairs, Some(from_cycle))?,
        PassName::Displacement => key_json(&p.displacement, Some(from_cycle))?,
        PassName::Holes => key_json(
            &p.holes,
            Some(serde_json::json!({ "slice_y": "L/2 of the last frame" })),
        )?,
        PassName::Steady => serde_json::json!({
            "from_cycle": ctx.from_cycle,
            "error": "block averaging, blocks doubled while at least 8 remain",
        }),
    };
    Ok(serde_json::to_string(&v)?)
}

/// A parameter struct as a JSON object, with the fields of `extra` added.
fn key_json<T: serde::Serialize>(
    params: &T,
    extra: Option<serde_json::Value>,
) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(params)?;
    if let (Some(obj), Some(serde_json::Value::Object(more))) = (v.as_object_mut(), extra) {
        obj.extend(more);
    }
    Ok(v)
}

/// The input a pass's tables must have been made from.
fn input_of(pass: PassName, ctx: &RunInputs) -> Result<String> {
    if pass != PassName::Steady {
        return Ok(format!("frames:{}", ctx.fingerprint));
    }
    // The keys of the tables it summarizes: fresh ones are computed first.
    let mut parts = Vec::new();
    for p in summarized() {
        let md = store::read_metadata(&table_path(&ctx.dir, p.tables()[0])).ok();
        let get = |k: &str| {
            md.as_ref()
                .and_then(|m| m.get(k).cloned())
                .unwrap_or_default()
        };
        parts.push(format!(
            "{}:{}:{}:{}",
            p.name(),
            get(keys::PASS_VERSION),
            get(keys::PARAMS),
            get(keys::INPUT)
        ));
    }
    Ok(parts.join(";"))
}

/// Why a pass must run, or None if all its tables match `key`.
fn stale_reason(dir: &Path, pass: PassName, key: &Key) -> Option<String> {
    for table in pass.tables() {
        let path = table_path(dir, table);
        if !path.exists() {
            return Some(format!("no {table} table yet"));
        }
        let md = match store::read_metadata(&path) {
            Ok(m) => m,
            Err(_) => return Some(format!("{table} table unreadable")),
        };
        let get = |k: &str| md.get(k).map(String::as_str).unwrap_or("");
        if get(keys::PASS_VERSION) != key.version.to_string() {
            return Some(format!(
                "pass version {} -> {}",
                get(keys::PASS_VERSION),
                key.version
            ));
        }
        if get(keys::PARAMS) != key.params {
            return Some("parameters changed".into());
        }
        if get(keys::INPUT) != key.input {
            return Some("input changed".into());
        }
    }
    None
}

fn metadata(
    ctx: &RunInputs,
    pass: PassName,
    table: &str,
    key: &Key,
    l: f64,
) -> Vec<(String, String)> {
    vec![
        (
            keys::SCHEMA_VERSION.into(),
            store::SCHEMA_VERSION.to_string(),
        ),
        (keys::KIND.into(), table.into()),
        (keys::PROGRAM.into(), store::program()),
        (keys::RUN_ID.into(), ctx.run_id.clone()),
        (keys::BOX_LENGTH.into(), format!("{l:?}")),
        (keys::PASS.into(), pass.name().into()),
        (keys::PASS_VERSION.into(), key.version.to_string()),
        (keys::PARAMS.into(), key.params.clone()),
        (keys::INPUT.into(), key.input.clone()),
    ]
}

/// Writes one table of a pass.
fn write(
    ctx: &RunInputs,
    pass: PassName,
    table: &str,
    key: &Key,
    l: f64,
    columns: Vec<(&str, ArrayRef)>,
) -> Result<()> {
    let mut all = vec![(
        "run_id",
        Arc::new(StringArray::from(vec![
            ctx.run_id.as_str();
            columns
                .first()
                .map_or(0, |c| c.1.len())
        ])) as ArrayRef,
    )];
    all.extend(columns);
    let batch: RecordBatch = batch_of(all, &[]);
    store::write_table_atomic(
        &table_path(&ctx.dir, table),
        batch.schema(),
        &[batch],
        &metadata(ctx, pass, table, key, l),
    )
}

fn f64s(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}
fn u64s(v: Vec<u64>) -> ArrayRef {
    Arc::new(UInt64Array::from(v))
}
fn u32s(v: Vec<u32>) -> ArrayRef {
    Arc::new(UInt32Array::from(v))
}
fn strs(v: Vec<&str>) -> ArrayRef {
    Arc::new(StringArray::from(v))
}

/// Runs `f` on every frame in parallel, in frame order, with progress.
fn per_frame<T: Send>(
    label: &str,
    frames: &[(u64, Packing)],
    f: impl Fn(u64, &Packing) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let progress = Mutex::new((Progress::new(label, frames.len() as u64), 0u64));
    let out = frames
        .par_iter()
        .map(|(c, p)| {
            let r = f(*c, p).with_context(|| format!("cycle {c}"));
            let mut g = progress.lock().expect("progress lock");
            g.1 += 1;
            let done = g.1;
            g.0.update(done, None);
            r
        })
        .collect::<Result<Vec<T>>>();
    progress.into_inner().expect("progress lock").0.finish();
    out
}

/// Computes a pass and writes its tables; returns a one-line summary.
fn compute(pass: PassName, ctx: &RunInputs, key: &Key) -> Result<String> {
    if pass == PassName::Steady {
        return steady(ctx, key);
    }
    let frames = ctx.frames.as_ref().expect("frames are loaded");
    let l = ctx.box_length;
    // Frames are stored in cycle order: the steady window is a tail.
    let steady_frames = &frames[frames.partition_point(|(c, _)| *c < ctx.from_cycle)..];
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

/// Long-format histograms of sizes per frame: (cycle, size, how many) rows,
/// sizes ascending within a frame.
fn size_histograms(
    frames: impl Iterator<Item = (u64, Vec<usize>)>,
) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let (mut cyc, mut size, mut count) = (vec![], vec![], vec![]);
    for (cycle, sizes) in frames {
        let mut hist: BTreeMap<usize, u64> = BTreeMap::new();
        for s in sizes {
            *hist.entry(s).or_default() += 1;
        }
        for (s, c) in hist {
            cyc.push(cycle);
            size.push(s as u64);
            count.push(c);
        }
    }
    (cyc, size, count)
}

fn mean_line(name: &str, vals: &[f64]) -> String {
    if vals.len() < 2 {
        return String::new();
    }
    let s = block_average(vals);
    format!(
        "{name} = {:.4} +/- {:.4} (steady, {} frames)",
        s.mean, s.error, s.count
    )
}

/// A column of a table read back, by name.
fn col<'a, T: 'static>(path: &Path, b: &'a RecordBatch, name: &str) -> Result<&'a T> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            anyhow!(
                "{}: column `{name}` is missing or has the wrong type",
                path.display()
            )
        })
}

/// The steady-state means of the per-frame tables: one row per quantity.
fn steady(ctx: &RunInputs, key: &Key) -> Result<String> {
    let mut series: Vec<(String, Vec<(u64, f64)>)> = Vec::new();
    // Per-frame columns, each table read once: (column, quantity) pairs.
    let mut read = |table: &str, columns: &[(&str, &str)]| -> Result<()> {
        let path = table_path(&ctx.dir, table);
        let (_, batches) = store::read_table(&path)
            .with_context(|| format!("steady needs the {table} table (run its pass)"))?;
        for &(column, name) in columns {
            let mut v = Vec::new();
            for b in &batches {
                let c = col::<UInt64Array>(&path, b, "cycle")?;
                let x = b
                    .column_by_name(column)
                    .ok_or_else(|| anyhow!("{}: column `{column}` is missing", path.display()))?;
                let value = |r: usize| -> Option<f64> {
                    if let Some(a) = x.as_any().downcast_ref::<Float64Array>() {
                        Some(a.value(r))
                    } else {
                        x.as_any()
                            .downcast_ref::<UInt64Array>()
                            .map(|a| a.value(r) as f64)
                    }
                };
                for r in 0..b.num_rows() {
                    v.push((
                        c.value(r),
                        value(r).ok_or_else(|| {
                            anyhow!("{}: `{column}` is not numeric", path.display())
                        })?,
                    ));
                }
            }
            series.push((name.into(), v));
        }
        Ok(())
    };
    read("volume", &[("phi", "phi")])?;
    read("coordination", &[("mean", "c")])?;
    read("surface", &[("sigma2", "sigma2"), ("z0", "z0")])?;
    read("bridges", &[("pairs", "bridge_pairs")])?;
    // Per-frame P(n) and hole statistics, from their long tables.
    let cycles: Vec<u64> = series[0].1.iter().map(|r| r.0).collect();
    let mut pn = Vec::new();
    let path = table_path(&ctx.dir, "coordination_pn");
    for b in &store::read_table(&path)?.1 {
        let (c, n, f) = (
            col::<UInt64Array>(&path, b, "cycle")?,
            col::<UInt32Array>(&path, b, "n")?,
            col::<Float64Array>(&path, b, "fraction")?,
        );
        pn.extend((0..b.num_rows()).map(|r| (c.value(r), n.value(r), f.value(r))));
    }
    let mut radii = Vec::new();
    let path = table_path(&ctx.dir, "holes");
    for b in &store::read_table(&path)?.1 {
        let (c, r) = (
            col::<UInt64Array>(&path, b, "cycle")?,
            col::<Float64Array>(&path, b, "radius")?,
        );
        radii.extend((0..b.num_rows()).map(|k| (c.value(k), r.value(k))));
    }
    series.extend(analysis::steady::long_table_series(&cycles, &pn, &radii));
    let rows = analysis::steady::summarize(&series, ctx.from_cycle);
    let mut line = String::new();
    for r in rows
        .iter()
        .filter(|r| r.quantity == "phi" || r.quantity == "c")
    {
        line.push_str(&format!(
            "{} = {:.4} +/- {:.4}  ",
            r.quantity, r.value.mean, r.value.error
        ));
    }
    let q: Vec<&str> = rows.iter().map(|r| r.quantity.as_str()).collect();
    let mean = rows.iter().map(|r| r.value.mean).collect();
    let err = rows.iter().map(|r| r.value.error).collect();
    let n = rows.iter().map(|r| r.value.count as u64).collect();
    let first = rows.iter().map(|r| r.first_cycle).collect();
    let last = rows.iter().map(|r| r.last_cycle).collect();
    let l = ctx.box_length;
    write(
        ctx,
        PassName::Steady,
        "steady",
        key,
        l,
        vec![
            ("quantity", strs(q)),
            ("mean", f64s(mean)),
            ("error", f64s(err)),
            ("frames", u64s(n)),
            ("first_cycle", u64s(first)),
            ("last_cycle", u64s(last)),
        ],
    )?;
    Ok(format!("{}from cycle {}", line, ctx.from_cycle))
}

#[cfg(test)]
mod tests {
    use super::*;
    use analysis::PairParams;

    /// The key of a pass's tables is its parameter struct serialized field
    /// by field: a field added to the struct changes the key by itself.
    #[test]
    fn a_field_added_to_a_pass_parameters_changes_its_key() {
        #[derive(serde::Serialize)]
        struct PairParamsWithMore {
            bin: f64,
            z_max: f64,
            margin: f64,
            smoothing: f64,
        }
        let p = PairParams::default();
        let now = key_json(&p, None).unwrap();
        let keys: Vec<&String> = now.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["bin", "margin", "z_max"]);
        let more = key_json(
            &PairParamsWithMore {
                bin: p.bin,
                z_max: p.z_max,
                margin: p.margin,
                smoothing: 0.0,
            },
            None,
        )
        .unwrap();
        assert_ne!(now.to_string(), more.to_string());
        // A changed value changes it too.
        let wider = key_json(&PairParams { bin: 0.05, ..p }, None).unwrap();
        assert_ne!(now.to_string(), wider.to_string());
    }
}
