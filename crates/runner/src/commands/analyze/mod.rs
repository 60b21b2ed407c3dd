//! `powder analyze RUN_DIR`: the measurement passes of docs/model.md section 7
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
use crate::store::{self, keys};
use analysis::{FrameNeed, Pass, Source, registry::summarized};
use anyhow::{Context, Result, anyhow, bail};
use packing_core::Packing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

mod inputs;
mod passes;
mod steady;
mod tables;
pub use inputs::pass_parser;
use inputs::*;
use passes::*;

/// Arguments of `powder analyze`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run folder written by `powder run` (with its frames.parquet).
    pub run_dir: PathBuf,
    /// Passes to run (default: all). Repeat the flag for several.
    #[arg(long = "pass", value_parser = pass_parser())]
    pub passes: Vec<&'static Pass>,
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

/// Runs the analyze command.
pub fn run(a: &Args) -> Result<ExitCode> {
    super::set_threads(a.threads);
    let options = Options {
        passes: a.passes.clone(),
        force: a.force,
        from_cycle: a.from_cycle,
    };
    analyze_dir(&a.run_dir, &options, &mut |line| println!("{line}"))?;
    Ok(ExitCode::SUCCESS)
}

/// What to analyze in a run folder.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// Passes to run (empty: all).
    pub passes: Vec<&'static Pass>,
    /// Recompute even the passes that are up to date.
    pub force: bool,
    /// First cycle of the steady state (default: `analysis::default_window`).
    pub from_cycle: Option<u64>,
}

/// What a pass would do on a run, and why.
#[derive(Debug, Clone, PartialEq)]
pub enum PassPlan {
    /// Its tables match their key.
    UpToDate,
    /// It must run: the reason.
    Stale(String),
    /// It cannot run on this run: the reason.
    Skipped(String),
}

/// A complete run folder, ready for its passes.
struct Opened {
    manifest: Manifest,
    frames_path: PathBuf,
    ctx: RunInputs,
    chosen: Vec<&'static Pass>,
}

fn open(dir: &Path, o: &Options) -> Result<Opened> {
    let manifest = read_manifest(dir)?
        .ok_or_else(|| anyhow!("{}: not a run folder (no manifest.json)", dir.display()))?;
    let frames_path = store::RunDir(dir).frames();
    if manifest.status != RunStatus::Complete || !frames_path.exists() {
        bail!(
            "{}: the run is not complete ({} of {} cycles; `powder run` resumes it)",
            dir.display(),
            manifest.cycles_done,
            manifest.total_cycles
        );
    }
    let stage_cycles: Vec<u64> = manifest.scene.stages.iter().map(|s| s.cycles).collect();
    let from_cycle = o
        .from_cycle
        .unwrap_or_else(|| analysis::default_window(&stage_cycles));
    if from_cycle > manifest.total_cycles {
        bail!(
            "--from-cycle {from_cycle}: the run has {} cycles",
            manifest.total_cycles
        );
    }
    let ctx = RunInputs {
        dir: dir.to_path_buf(),
        run_id: manifest.run_id.clone(),
        fingerprint: store::fingerprint(&frames_path)?,
        from_cycle,
        box_length: manifest.scene.box_length,
        unit_spheres: manifest.scene.sizes.is_unit(),
        walled: !manifest.scene.container.is_periodic(),
        frames: None,
    };
    let mut chosen: Vec<&'static Pass> = if o.passes.is_empty() {
        analysis::PASSES.to_vec()
    } else {
        o.passes.clone()
    };
    if chosen
        .iter()
        .any(|p| matches!(p.source, Source::Summary(_)))
    {
        // A summary reads these tables: bring them up to date first.
        chosen.extend(summarized());
    }
    chosen.sort_by_key(|p| analysis::registry::rank(p));
    chosen.dedup();
    Ok(Opened {
        manifest,
        frames_path,
        ctx,
        chosen,
    })
}

/// The plan of one pass (its key and what it would do).
fn plan_of(op: &Opened, pass: &Pass, force: bool) -> Result<(Key, PassPlan)> {
    let key = Key {
        version: pass.version,
        params: pass.params_key(op.ctx.from_cycle),
        input: input_of(pass, &op.ctx)?,
    };
    let scene = &op.manifest.scene;
    // Sparse frames: the cycles stored from the window's start on, by the
    // rule the run wrote them with, and the gaps between them.
    let sparse = scene.store_every > 1;
    let gaps: Vec<u64> = if sparse {
        let stored: Vec<u64> = (op.ctx.from_cycle..=op.manifest.cycles_done)
            .filter(|&c| scene.stores(c, scene.total_cycles()))
            .collect();
        stored.windows(2).map(|w| w[1] - w[0]).collect()
    } else {
        Vec::new()
    };
    let stores = || {
        format!(
            "the scene stores every {}{}",
            scene.store_every,
            if scene.store_pairs {
                " and the cycle before it"
            } else {
                " without output.store_pairs"
            }
        )
    };
    let within = match pass.frames {
        FrameNeed::PairsWithin(within) => Some(within()),
        FrameNeed::Any | FrameNeed::EveryCycle => None,
    };
    let plan = match stale_reason(&op.ctx.dir, pass, &key) {
        _ if pass
            .beds
            .skips(op.ctx.unit_spheres, op.ctx.walled)
            .is_some() =>
        {
            PassPlan::Skipped(
                pass.beds
                    .skips(op.ctx.unit_spheres, op.ctx.walled)
                    .unwrap_or_default()
                    .into(),
            )
        }
        None if !force => PassPlan::UpToDate,
        _ if sparse && matches!(pass.frames, FrameNeed::EveryCycle) => PassPlan::Skipped(format!(
            "it follows bridges from each cycle to the next, which needs every cycle stored ({})",
            stores()
        )),
        _ if sparse && within.is_some_and(|w| !gaps.iter().any(|&g| g <= w)) => {
            let what = match within {
                Some(1) => "no two consecutive cycles".to_string(),
                Some(w) => format!("no two stored cycles within {w} of each other"),
                None => unreachable!("only a pass that needs pairs is skipped"),
            };
            PassPlan::Skipped(format!(
                "{what} stored from cycle {} on ({})",
                op.ctx.from_cycle,
                stores()
            ))
        }
        _ if force => PassPlan::Stale("forced".into()),
        reason => PassPlan::Stale(reason.unwrap_or_default()),
    };
    Ok((key, plan))
}

/// What each pass would do on the run in `dir`, without doing it. The plan
/// of `steady` assumes the passes before it have run (their new keys are
/// what it would be keyed on), so after a stale pass it says so.
pub fn plan(dir: &Path, o: &Options) -> Result<Vec<(&'static Pass, PassPlan)>> {
    let op = open(dir, o)?;
    let mut out = Vec::new();
    let mut any_stale = false;
    for &pass in &op.chosen {
        let (_, mut p) = plan_of(&op, pass, o.force)?;
        let summary = matches!(pass.source, Source::Summary(_));
        if summary && any_stale && p == PassPlan::UpToDate {
            p = PassPlan::Stale("a table it summarizes will change".into());
        }
        any_stale |= matches!(p, PassPlan::Stale(_)) && summarized().contains(&pass);
        out.push((pass, p));
    }
    Ok(out)
}

/// Brings the tables of the run in `dir` up to date (every stale pass, in
/// order), writing one line per pass to `say`; returns how many ran.
pub fn analyze_dir(dir: &Path, o: &Options, say: &mut dyn FnMut(String)) -> Result<usize> {
    // An analysis that was killed leaves temporary files: litter, never
    // under a final name.
    store::remove_stale_temps(&store::RunDir(dir).analysis())?;
    let mut op = open(dir, o)?;
    let started = Instant::now();
    let mut ran = 0;
    for pass in op.chosen.clone() {
        let (key, plan) = plan_of(&op, pass, o.force)?;
        let why = match plan {
            PassPlan::UpToDate => {
                say(format!("{:<13} up to date", pass.name));
                continue;
            }
            PassPlan::Skipped(why) => {
                say(format!("{:<13} skipped: {why}", pass.name));
                continue;
            }
            PassPlan::Stale(why) => why,
        };
        let t = Instant::now();
        let from_frames = matches!(pass.source, Source::Frames(_));
        if from_frames && op.ctx.frames.is_none() {
            op.ctx.frames = Some(load_frames(&op.frames_path, &op.manifest)?);
        }
        // A pass that fails on the frames says which file it read.
        let summary = if from_frames {
            compute(pass, &op.ctx, &key)
                .with_context(|| format!("{}: pass {}", op.frames_path.display(), pass.name))?
        } else {
            compute(pass, &op.ctx, &key)?
        };
        ran += 1;
        say(format!(
            "{:<13} {why}: recomputed in {:.2} s{}",
            pass.name,
            t.elapsed().as_secs_f64(),
            if summary.is_empty() {
                String::new()
            } else {
                format!("; {summary}")
            }
        ));
    }
    if ran == 0 {
        say("nothing to do: every table is up to date (--force recomputes)".into());
    } else {
        say(format!(
            "{ran} pass(es) in {:.2} s; tables in {}",
            started.elapsed().as_secs_f64(),
            store::RunDir(&op.ctx.dir).analysis().display()
        ));
    }
    Ok(ran)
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

/// The input a pass's tables must have been made from.
fn input_of(pass: &Pass, ctx: &RunInputs) -> Result<String> {
    let Source::Summary(of) = pass.source else {
        return Ok(format!("frames:{}", ctx.fingerprint));
    };
    // The keys of the tables it summarizes: fresh ones are computed first.
    // A pass this bed skips is no input (so that the keys of runs made
    // before the pass existed stay what they were).
    let mut parts = Vec::new();
    for p in of
        .iter()
        .filter_map(|name| analysis::registry::by_name(name))
        .filter(|p| p.beds.skips(ctx.unit_spheres, ctx.walled).is_none())
    {
        let md = store::read_metadata(&table_path(&ctx.dir, p.tables[0])).ok();
        let get = |k: &str| {
            md.as_ref()
                .and_then(|m| m.get(k).cloned())
                .unwrap_or_default()
        };
        parts.push(format!(
            "{}:{}:{}:{}",
            p.name,
            get(keys::PASS_VERSION),
            get(keys::PARAMS),
            get(keys::INPUT)
        ));
    }
    Ok(parts.join(";"))
}

/// Why a pass must run, or None if all its tables match `key`.
fn stale_reason(dir: &Path, pass: &Pass, key: &Key) -> Option<String> {
    for table in pass.tables {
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
