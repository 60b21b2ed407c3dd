//! `powder run SCENE [--out DIR]`: deposit (or load) a bed and shake it
//! cycle after cycle, storing configurations and per-cycle diagnostics in
//! a run folder (docs/data-format.md); a run that was killed resumes from
//! its last completed cycle when the same command is given again.
//!
//! Run folder:
//!
//! - `manifest.json`: the resolved scene, seed, program version, status and
//!   cycles done; written last at every checkpoint.
//! - `checkpoint.parquet`: the configuration after the last completed cycle
//!   (authoritative for resuming).
//! - `parts/`: one small file per cycle while the run is going
//!   (`frames-<cycle>.parquet`, `cycles-<cycle>.parquet`,
//!   `timings-<cycle>.parquet`); parts beyond the checkpoint are discarded on
//!   resume.
//! - `frames.parquet`, `cycles.parquet`, `timings.parquet`: the consolidated
//!   tables, written once the last cycle is done, then the parts are removed.
//!
//! Each cycle draws from its own stream (seed, cycle), so a resumed run is
//! bit-identical to an uninterrupted one. Wall-clock timings live in their
//! own table because they are the one thing that differs between two runs.

use crate::crash;
use crate::progress::Progress;
use crate::scene::{self, Initial, Scene, Stage};
use crate::store::{self, batch_of};
use analysis::{
    BULK_MARGIN, Coordination, VolumeFraction, block_average, surface::surface_of, transient_cut,
};
use anyhow::{Context, Result, anyhow, bail};
use arrow::array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use packing_core::Packing;
use packing_core::check::check_packing;
use serde::{Deserialize, Serialize};
use shake_sim::{
    Bed, ConsolidationReport, CycleFailed, CycleReport, DepositParams, DilationReport, PhaseKind,
    Schedule, StabilizationReport, StageParams, deposit,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

/// Arguments of `powder run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scene file (TOML), e.g. pipelines/quickstart.toml.
    pub scene: PathBuf,
    /// Run folder (default: data/runs/<scene>-seed<seed>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Worker threads for the per-cycle checks and measures (default: all
    /// cores). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub threads: Option<u32>,
}

/// The run's manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Table schema version.
    pub schema_version: u32,
    /// Program that wrote the run.
    pub program: String,
    /// The run id: `<scene>-seed<seed>`.
    pub run_id: String,
    /// `running` or `complete`.
    pub status: String,
    /// Cycles completed.
    pub cycles_done: u64,
    /// Cycles the scene asks for.
    pub total_cycles: u64,
    /// The resolved scene.
    pub scene: Scene,
}

/// One row of `cycles.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleRow {
    /// Cycle number (0 = the initial configuration).
    pub cycle: u64,
    /// Stage index (0 for the initial configuration too).
    pub stage: u32,
    /// Intensity of the stage (NaN for cycle 0).
    pub eps: f64,
    /// Bulk volume fraction after the cycle.
    pub phi_bulk: Option<f64>,
    /// Bulk mean coordination after the cycle.
    pub coordination_bulk: Option<f64>,
    /// Bulk slab bounds.
    pub slab: Option<(f64, f64)>,
    /// Pairs of spheres that support each other (0 for a deposit).
    pub mutual_supports: u64,
    /// Bed height z0.
    pub z0: f64,
    /// Surface width.
    pub sigma2: f64,
    /// The cycle's own diagnostics (None for cycle 0).
    pub report: Option<CycleReport>,
}

/// Runs the run command.
pub fn run(a: &Args) -> Result<ExitCode> {
    super::set_threads(a.threads);
    let scene = scene::load(&a.scene)?;
    let max_eps = scene.stages.iter().map(|s| s.eps).fold(0.0, f64::max);
    crate::limits::check_bed(
        &format!("{}: system", a.scene.display()),
        scene.n,
        scene.box_length,
        max_eps,
        crate::limits::available_memory(),
    )?;
    let run_id = format!("{}-seed{}", scene.name, scene.seed);
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("data/runs").join(&run_id));
    let rows = execute(&scene, &run_id, &dir, true)?;
    print_summary(&scene, &dir, &rows);
    Ok(ExitCode::SUCCESS)
}

fn manifest_path(dir: &Path) -> PathBuf {
    dir.join("manifest.json")
}

/// Replaces the manifest (atomic). `durable` for the last one, which
/// declares the run complete: it must not reach the disk before the tables.
fn write_manifest(dir: &Path, m: &Manifest, durable: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(m)?;
    store::write_bytes(&manifest_path(dir), text.as_bytes(), durable)
}

/// Reads a run folder's manifest, if there is one.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let path = manifest_path(dir);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| {
        anyhow!(
            "{}: not a powder manifest ({})",
            path.display(),
            store::one_line(e)
        )
    })?;
    check_manifest(&m).map_err(|e| anyhow!("{}: field {e}", path.display()))?;
    Ok(Some(m))
}

/// What a manifest must hold for a run or an analysis to trust it: the
/// fields `powder run` writes, in their ranges.
fn check_manifest(m: &Manifest) -> std::result::Result<(), String> {
    if m.schema_version != store::SCHEMA_VERSION {
        return Err(format!(
            "schema_version = {}: this powder reads version {}",
            m.schema_version,
            store::SCHEMA_VERSION
        ));
    }
    if m.status != "running" && m.status != "complete" {
        return Err(format!(
            "status = {:?}: must be \"running\" or \"complete\"",
            m.status
        ));
    }
    m.scene.check().map_err(|e| format!("scene.{e}"))?;
    if m.total_cycles != m.scene.total_cycles() {
        return Err(format!(
            "total_cycles = {}: the scene's stages hold {}",
            m.total_cycles,
            m.scene.total_cycles()
        ));
    }
    if m.cycles_done > m.total_cycles {
        return Err(format!(
            "cycles_done = {}: more than total_cycles = {}",
            m.cycles_done, m.total_cycles
        ));
    }
    Ok(())
}

fn part(dir: &Path, table: &str, cycle: u64) -> PathBuf {
    dir.join("parts")
        .join(format!("{table}-{cycle:06}.parquet"))
}

/// Writes one cycle's part of a table (atomic; not synced: a killed process
/// leaves it either whole or absent, which is all resuming needs).
fn write_part(
    dir: &Path,
    table: &str,
    cycle: u64,
    batch: RecordBatch,
    md: &[(String, String)],
) -> Result<()> {
    store::write_table(
        &part(dir, table, cycle),
        batch.schema(),
        &[batch],
        md,
        false,
    )
}

/// Replaces the checkpoint with the configuration just completed (atomic,
/// like the parts).
fn write_checkpoint(path: &Path, frame: RecordBatch, md: &[(String, String)]) -> Result<()> {
    store::write_table(path, store::frame_schema(), &[frame], md, false)
}

/// Cycles of the parts of `table` present in the run folder, sorted.
fn part_cycles(dir: &Path, table: &str) -> Result<Vec<u64>> {
    let pdir = dir.join("parts");
    let mut out = Vec::new();
    if !pdir.exists() {
        return Ok(out);
    }
    for e in std::fs::read_dir(&pdir).with_context(|| format!("cannot list {}", pdir.display()))? {
        let name = e?.file_name().to_string_lossy().into_owned();
        if let Some(c) = name
            .strip_prefix(&format!("{table}-"))
            .and_then(|s| s.strip_suffix(".parquet"))
            && let Ok(c) = c.parse()
        {
            out.push(c);
        }
    }
    out.sort();
    Ok(out)
}

/// The stage parameters of a scene stage.
fn stage_params(s: &Stage) -> StageParams {
    StageParams {
        eps: s.eps,
        d: s.d,
        e: s.e,
        batch: Some(s.batch),
        lateral: s.lateral,
        monte_carlo: s.monte_carlo,
    }
}

/// The first configuration of a run.
fn initial_packing(scene: &Scene) -> Result<Packing> {
    match &scene.initial {
        Initial::Deposit => {
            let params = DepositParams {
                n: scene.n,
                box_length: scene.box_length,
                seed: scene.seed,
            };
            let mut bar = Progress::new("deposit", scene.n as u64);
            let p = deposit(&params, |k| bar.update(k as u64, None))
                .context("initial deposit failed")?;
            bar.finish();
            Ok(p)
        }
        Initial::File { path, cycle } => {
            let st = store::read_frames(path)?;
            let (_, c, p) = match cycle {
                Some(c) => st.frames.into_iter().find(|f| f.1 == *c).ok_or_else(|| {
                    anyhow!(
                        "{}: has no frame of cycle {c} (initial.cycle)",
                        path.display()
                    )
                })?,
                None => st
                    .frames
                    .into_iter()
                    .last()
                    .expect("read_frames never returns no frames"),
            };
            if p.len() != scene.n {
                bail!(
                    "{}: cycle {c} has {} spheres but system.n = {}",
                    path.display(),
                    p.len(),
                    scene.n
                );
            }
            if p.bbox.length() != scene.box_length {
                bail!(
                    "{}: box length {} differs from system.box = {}",
                    path.display(),
                    p.bbox.length(),
                    scene.box_length
                );
            }
            refuse_unless_settled(path, c, &p, "it cannot start a run")?;
            Ok(p)
        }
    }
}

/// Refuses a configuration read as input that overlaps or is not stable,
/// naming the first spheres at fault. A run never stabilizes an input
/// itself: the shake cycle assumes a settled bed, and a scene has no key
/// that asks for it (docs/data-format.md).
fn refuse_unless_settled(path: &Path, cycle: u64, p: &Packing, why: &str) -> Result<()> {
    let rep = check_packing(p);
    if rep.is_ok() {
        return Ok(());
    }
    let mut faults: Vec<String> = rep
        .overlaps
        .iter()
        .take(3)
        .map(|o| match o.j {
            Some(j) => format!("spheres {} and {j} overlap by {:.2e}", o.i, o.depth),
            None => format!("sphere {} overlaps the base by {:.2e}", o.i, o.depth),
        })
        .collect();
    faults.extend(
        rep.unstable
            .iter()
            .take(3)
            .map(|(i, k)| format!("sphere {i} is not stable ({k} contacts)")),
    );
    faults.extend(
        rep.non_finite
            .iter()
            .take(3)
            .map(|i| format!("sphere {i} has a non-finite position")),
    );
    bail!(
        "{}: cycle {cycle}: {} overlaps, {} unstable spheres ({}); {why}",
        path.display(),
        rep.overlaps.len(),
        rep.unstable.len(),
        faults.join(", ")
    )
}

/// Bulk and surface measures of a configuration (parallel where it helps;
/// the values do not depend on the number of threads).
fn measure(cycle: u64, stage: u32, eps: f64, p: &Packing, report: Option<CycleReport>) -> CycleRow {
    let surf = surface_of(p);
    let (v, c) = rayon::join(
        || {
            let mut v = VolumeFraction::new(BULK_MARGIN);
            v.accumulate(cycle, p).ok().map(|_| v.finish()[0])
        },
        || {
            let mut c = Coordination::new(BULK_MARGIN);
            c.accumulate(cycle, p).ok().map(|_| c.finish().remove(0))
        },
    );
    CycleRow {
        cycle,
        stage,
        eps,
        phi_bulk: v.map(|v| v.phi),
        coordination_bulk: c.map(|c| c.mean),
        slab: v.map(|v| (v.slab.lo, v.slab.hi)),
        mutual_supports: p.mutual_support_pairs() as u64,
        z0: surf.z0,
        sigma2: surf.sigma2,
        report,
    }
}

fn opt(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

/// N_MC of a cycle: 0 for a cycle without Monte Carlo, as the table has
/// always said (its other Monte Carlo columns are null there).
fn mc_trials(c: &CycleReport) -> u64 {
    c.consolidation.map_or(0, |m| m.trials)
}

/// `cycles.parquet` rows as a record batch.
pub fn cycles_batch(run_id: &str, n: usize, rows: &[CycleRow]) -> RecordBatch {
    let f = |g: &dyn Fn(&CycleRow) -> Option<f64>| -> ArrayRef {
        Arc::new(rows.iter().map(g).collect::<Float64Array>())
    };
    let u = |g: &dyn Fn(&CycleReport) -> u64| -> ArrayRef {
        Arc::new(
            rows.iter()
                .map(|r| r.report.as_ref().map(g))
                .collect::<UInt64Array>(),
        )
    };
    let cols: Vec<(&str, ArrayRef)> = vec![
        (
            "run_id",
            Arc::new(StringArray::from(vec![run_id; rows.len()])),
        ),
        (
            "cycle",
            Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.cycle))),
        ),
        (
            "stage",
            Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.stage))),
        ),
        ("eps", f(&|r| opt(r.eps))),
        ("phi_bulk", f(&|r| r.phi_bulk)),
        ("coordination_bulk", f(&|r| r.coordination_bulk)),
        ("slab_lo", f(&|r| r.slab.map(|s| s.0))),
        ("slab_hi", f(&|r| r.slab.map(|s| s.1))),
        ("z0", f(&|r| opt(r.z0))),
        ("sigma2", f(&|r| opt(r.sigma2))),
        (
            "phi_bed_dilated",
            f(&|r| {
                r.report
                    .as_ref()
                    .and_then(|c| c.dilation)
                    .map(|d| d.phi_bed)
            }),
        ),
        (
            "phi_bed_consolidated",
            f(&|r| {
                r.report
                    .as_ref()
                    .and_then(|c| c.consolidation)
                    .map(|m| m.phi_bed)
            }),
        ),
        (
            "lateral_kept",
            u(&|c| c.dilation.map_or(0, |d| d.lateral_kept)),
        ),
        ("mc_trials", u(&mc_trials)),
        (
            "mc_trials_per_sphere",
            f(&|r| r.report.as_ref().map(|c| mc_trials(c) as f64 / n as f64)),
        ),
        (
            "mc_accepted",
            u(&|c| c.consolidation.map_or(0, |m| m.accepted)),
        ),
        (
            "mc_last_acceptance",
            f(&|r| {
                r.report
                    .as_ref()
                    .and_then(|c| c.consolidation)
                    .map(|m| m.last_acceptance)
            }),
        ),
        ("settles", u(&|c| c.stabilization.map_or(0, |s| s.settles))),
        (
            "resettles",
            u(&|c| c.stabilization.map_or(0, |s| s.resettles)),
        ),
        (
            "mutual_supports",
            Arc::new(UInt64Array::from_iter_values(
                rows.iter().map(|r| r.mutual_supports),
            )),
        ),
    ];
    let nullable = [
        "eps",
        "phi_bulk",
        "coordination_bulk",
        "slab_lo",
        "slab_hi",
        "z0",
        "sigma2",
        "phi_bed_dilated",
        "phi_bed_consolidated",
        "lateral_kept",
        "mc_trials",
        "mc_trials_per_sphere",
        "mc_accepted",
        "mc_last_acceptance",
        "settles",
        "resettles",
    ];
    batch_of(cols, &nullable)
}

fn timings_batch(run_id: &str, cycle: u64, r: &CycleReport) -> RecordBatch {
    let total: f64 = r.seconds.iter().map(|(_, s)| s).sum();
    let col = |v: Option<f64>| -> ArrayRef { Arc::new(Float64Array::from(vec![v])) };
    batch_of(
        vec![
            ("run_id", Arc::new(StringArray::from(vec![run_id]))),
            ("cycle", Arc::new(UInt64Array::from(vec![cycle]))),
            ("seconds_dilation", col(r.seconds_of(PhaseKind::Dilation))),
            (
                "seconds_consolidation",
                col(r.seconds_of(PhaseKind::Consolidation)),
            ),
            (
                "seconds_stabilization",
                col(r.seconds_of(PhaseKind::Stabilization)),
            ),
            ("seconds_total", col(Some(total))),
        ],
        &[
            "seconds_dilation",
            "seconds_consolidation",
            "seconds_stabilization",
        ],
    )
}

/// Reads the cycle rows back from `cycles` parts or the consolidated table.
fn read_cycle_rows(path: &Path) -> Result<Vec<CycleRow>> {
    let (_, batches) = store::read_table(path)?;
    let mut rows = Vec::new();
    for b in &batches {
        let get = |name: &str| -> Result<&Float64Array> {
            b.column_by_name(name)
                .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
                .ok_or_else(|| {
                    anyhow!("{}: column `{name}` is missing or mistyped", path.display())
                })
        };
        let getu = |name: &str| -> Result<&UInt64Array> {
            b.column_by_name(name)
                .and_then(|c| c.as_any().downcast_ref::<UInt64Array>())
                .ok_or_else(|| {
                    anyhow!("{}: column `{name}` is missing or mistyped", path.display())
                })
        };
        let stage = b
            .column_by_name("stage")
            .and_then(|c| c.as_any().downcast_ref::<UInt32Array>())
            .ok_or_else(|| anyhow!("{}: column `stage` is missing or mistyped", path.display()))?;
        let val = |a: &Float64Array, r: usize| {
            if a.is_valid(r) {
                Some(a.value(r))
            } else {
                None
            }
        };
        use arrow::array::Array;
        let (cycle, eps, phi, co, lo, hi, z0, s2) = (
            getu("cycle")?,
            get("eps")?,
            get("phi_bulk")?,
            get("coordination_bulk")?,
            get("slab_lo")?,
            get("slab_hi")?,
            get("z0")?,
            get("sigma2")?,
        );
        let (pd, pc, acc) = (
            get("phi_bed_dilated")?,
            get("phi_bed_consolidated")?,
            get("mc_last_acceptance")?,
        );
        let (lat, tr, ta, se, rs, ms) = (
            getu("lateral_kept")?,
            getu("mc_trials")?,
            getu("mc_accepted")?,
            getu("settles")?,
            getu("resettles")?,
            getu("mutual_supports")?,
        );
        for r in 0..b.num_rows() {
            // A shaken cycle's row; the Monte Carlo's columns are null when
            // the cycle had none.
            let report = lat.is_valid(r).then(|| CycleReport {
                dilation: val(pd, r).map(|phi_bed| DilationReport {
                    phi_bed,
                    lateral_kept: lat.value(r),
                }),
                consolidation: val(pc, r).map(|phi_bed| ConsolidationReport {
                    trials: tr.value(r),
                    accepted: ta.value(r),
                    last_acceptance: val(acc, r).unwrap_or(f64::NAN),
                    phi_bed,
                }),
                stabilization: Some(StabilizationReport {
                    settles: se.value(r),
                    resettles: rs.value(r),
                }),
                mutual_supports: ms.value(r),
                seconds: Vec::new(),
            });
            rows.push(CycleRow {
                cycle: cycle.value(r),
                stage: stage.value(r),
                eps: val(eps, r).unwrap_or(f64::NAN),
                phi_bulk: val(phi, r),
                coordination_bulk: val(co, r),
                slab: val(lo, r).zip(val(hi, r)),
                mutual_supports: ms.value(r),
                z0: val(z0, r).unwrap_or(f64::NAN),
                sigma2: val(s2, r).unwrap_or(f64::NAN),
                report,
            });
        }
    }
    Ok(rows)
}

/// Runs (or resumes, or finds complete) the scene in `dir`; returns the
/// cycle rows. `show_progress` draws the progress bar.
pub fn execute(
    scene: &Scene,
    run_id: &str,
    dir: &Path,
    show_progress: bool,
) -> Result<Vec<CycleRow>> {
    let total = scene.total_cycles();
    if let Some(m) = read_manifest(dir)? {
        if m.scene != *scene {
            bail!(
                "{}: holds run {:?} of a different scene; give another --out, or remove the folder",
                dir.display(),
                m.run_id
            );
        }
        if m.status == "complete" {
            eprintln!(
                "{}: run already complete ({} cycles); nothing to do",
                dir.display(),
                m.cycles_done
            );
            remove_leftovers(dir)?;
            let path = dir.join("cycles.parquet");
            let rows = read_cycle_rows(&path)?;
            if let Some(r) = rows
                .iter()
                .find(|r| r.stage as usize >= scene.stages.len() || r.cycle > total)
            {
                bail!(
                    "{}: row of cycle {} (stage {}): the scene has {} stages and {total} cycles",
                    path.display(),
                    r.cycle,
                    r.stage,
                    scene.stages.len()
                );
            }
            return Ok(rows);
        }
    }
    std::fs::create_dir_all(dir.join("parts"))
        .with_context(|| format!("cannot create {}", dir.display()))?;
    // A killed run leaves temporary files: never under a final name, but litter.
    store::remove_stale_temps(dir)?;
    store::remove_stale_temps(&dir.join("parts"))?;
    let params_json = serde_json::to_string(scene)?;
    let md = |kind: &str| -> Vec<(String, String)> {
        let mut m = store::frame_metadata(run_id, scene.box_length, &params_json);
        for kv in m.iter_mut() {
            if kv.0 == store::keys::KIND {
                kv.1 = kind.to_string();
            }
        }
        m
    };
    let mut manifest = Manifest {
        schema_version: store::SCHEMA_VERSION,
        program: store::program(),
        run_id: run_id.to_string(),
        status: "running".into(),
        cycles_done: 0,
        total_cycles: total,
        scene: scene.clone(),
    };
    let checkpoint = dir.join("checkpoint.parquet");

    // Where to start: the checkpoint if there is one, else the initial state.
    let (start, packing) = if checkpoint.exists() {
        let st = store::read_frames(&checkpoint)?;
        let (_, c, p) = st
            .frames
            .into_iter()
            .last()
            .expect("read_frames never returns no frames");
        let ck = checkpoint.display();
        if c > total {
            bail!("{ck}: holds cycle {c}, but the scene has {total} cycles");
        }
        if p.len() != scene.n || p.bbox.length() != scene.box_length {
            bail!(
                "{ck}: {} spheres in L = {}, but the scene has n = {} and box = {}",
                p.len(),
                p.bbox.length(),
                scene.n,
                scene.box_length
            );
        }
        // The run checked it when it wrote it: a checkpoint that fails now
        // was not written by this run.
        refuse_unless_settled(&checkpoint, c, &p, "it cannot resume the run")?;
        eprintln!("{}: resuming after cycle {c} of {total}", dir.display());
        (c, p)
    } else {
        let p = initial_packing(scene)?;
        let row = measure(0, 0, f64::NAN, &p, None);
        let frame = store::frame_batch(run_id, 0, &p);
        write_part(dir, "frames", 0, frame.clone(), &md("frames"))?;
        let cb = cycles_batch(run_id, scene.n, &[row]);
        write_part(dir, "cycles", 0, cb, &md("cycles"))?;
        write_checkpoint(&checkpoint, frame, &md("frames"))?;
        write_manifest(dir, &manifest, false)?;
        (0, p)
    };
    // Parts beyond the checkpoint belong to a cycle that did not complete.
    for table in ["frames", "cycles", "timings"] {
        for c in part_cycles(dir, table)? {
            if c > start {
                let p = part(dir, table, c);
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
    }
    let mut rows = Vec::new();
    for c in part_cycles(dir, "cycles")? {
        rows.extend(read_cycle_rows(&part(dir, "cycles", c))?);
    }

    let mut bed = Bed::new(packing);
    let mut bar = show_progress.then(|| Progress::new("cycles", total));
    let schedule = Schedule {
        seed: scene.seed,
        stages: scene
            .stages
            .iter()
            .map(|s| shake_sim::schedule::Stage {
                params: stage_params(s),
                cycles: s.cycles,
            })
            .collect(),
    };
    let shaken = schedule.run(&mut bed, start, |done| -> Result<()> {
        let (cyc, k, report) = (done.cycle, done.stage, done.report);
        let packing = &done.bed.packing;
        let (check, row) = rayon::join(
            || check_packing(packing),
            || {
                measure(
                    cyc,
                    k as u32,
                    scene.stages[k].eps,
                    packing,
                    Some(report.clone()),
                )
            },
        );
        if !check.is_ok() {
            let o: Vec<String> = check
                .overlaps
                .iter()
                .take(5)
                .map(|o| format!("{}-{:?} by {:.2e}", o.i, o.j, o.depth))
                .collect();
            let u: Vec<u32> = check.unstable.iter().take(5).map(|x| x.0).collect();
            bail!(
                "{}: cycle {cyc} broke the invariants (frame not written): overlaps {o:?}, unstable spheres {u:?}",
                dir.display()
            );
        }
        let last = cyc == total;
        let frame = store::frame_batch(run_id, cyc, packing);
        if cyc % scene.store_every == 0 || last {
            write_part(dir, "frames", cyc, frame.clone(), &md("frames"))?;
        }
        let cb = cycles_batch(run_id, scene.n, std::slice::from_ref(&row));
        write_part(dir, "cycles", cyc, cb, &md("cycles"))?;
        let tb = timings_batch(run_id, cyc, report);
        write_part(dir, "timings", cyc, tb, &md("timings"))?;
        write_checkpoint(&checkpoint, frame, &md("frames"))?;
        manifest.cycles_done = cyc;
        write_manifest(dir, &manifest, false)?;
        if let Some(b) = &mut bar {
            let msg = row.phi_bulk.map(|p| format!("phi {p:.4}"));
            b.update(cyc, msg.as_deref());
        }
        rows.push(row);
        Ok(())
    });
    if let Err(e) = shaken {
        // A failed cycle is named with its run folder, as every error is.
        return Err(match e.downcast::<CycleFailed>() {
            Ok(failed) => anyhow!("{}: {failed}", dir.display()),
            Err(e) => e,
        });
    }
    if let Some(b) = bar {
        b.finish();
    }
    consolidate(dir, &md)?;
    manifest.cycles_done = total;
    manifest.status = "complete".into();
    write_manifest(dir, &manifest, true)?;
    remove_leftovers(dir)?;
    Ok(rows)
}

/// Removes what a complete run no longer needs: the parts, the checkpoint
/// and any temporary file. Also called when a run is found complete, in
/// case the process that completed it was killed before it got here.
fn remove_leftovers(dir: &Path) -> Result<()> {
    let parts = dir.join("parts");
    if parts.exists() {
        std::fs::remove_dir_all(&parts)
            .with_context(|| format!("cannot remove {}", parts.display()))?;
    }
    crash::point("run.parts-removed")?;
    let checkpoint = dir.join("checkpoint.parquet");
    if checkpoint.exists() {
        std::fs::remove_file(&checkpoint)
            .with_context(|| format!("cannot remove {}", checkpoint.display()))?;
    }
    crash::point("run.checkpoint-removed")?;
    store::remove_stale_temps(dir)
}

/// Joins the parts of each table into one file, in cycle order.
fn consolidate(dir: &Path, md: &dyn Fn(&str) -> Vec<(String, String)>) -> Result<()> {
    for table in ["frames", "cycles", "timings"] {
        let mut batches: Vec<RecordBatch> = Vec::new();
        let mut first_part: Option<PathBuf> = None;
        for c in part_cycles(dir, table)? {
            let path = part(dir, table, c);
            if table == "frames" {
                // A part becomes frames.parquet: it gets a frame file's checks.
                store::read_frames(&path)?;
            }
            let (_, b) = store::read_table(&path)?;
            // Parts of one table are joined: their columns must agree.
            if let (Some(f), Some(fp)) = (batches.first(), &first_part)
                && let Some(x) = b.iter().find(|x| x.schema() != f.schema())
            {
                bail!(
                    "{}: columns {} differ from those of {}",
                    path.display(),
                    first_difference(&x.schema(), &f.schema()),
                    fp.display()
                );
            }
            first_part.get_or_insert(path);
            batches.extend(b);
        }
        let Some(first) = batches.first() else {
            continue;
        };
        let schema = first.schema();
        // Few large row groups: one batch per table.
        let all = arrow::compute::concat_batches(&schema, &batches)?;
        store::write_table(
            &dir.join(format!("{table}.parquet")),
            schema,
            &[all],
            &md(table),
            true,
        )?;
    }
    Ok(())
}

/// The first column where two schemas differ, for errors.
fn first_difference(a: &arrow::datatypes::Schema, b: &arrow::datatypes::Schema) -> String {
    let show = |f: Option<&Arc<arrow::datatypes::Field>>| {
        f.map_or("none".to_string(), |f| {
            format!("`{}` {}", f.name(), f.data_type())
        })
    };
    let k = (0..a.fields().len().max(b.fields().len()))
        .find(|&k| a.fields().get(k) != b.fields().get(k))
        .unwrap_or(0);
    format!(
        "(column {k}: {} where the other has {})",
        show(a.fields().get(k)),
        show(b.fields().get(k))
    )
}

/// The short table the run prints: volume fraction and coordination against
/// cycles, then the steady values of each stage.
fn print_summary(scene: &Scene, dir: &Path, rows: &[CycleRow]) {
    println!("run folder: {}", dir.display());
    println!(
        "{:>6} {:>10} {:>6} {:>9} {:>9} {:>9} {:>8}",
        "cycle", "stage", "eps", "phi_bulk", "c_bulk", "N_MC/N", "bridges"
    );
    let total = rows.len().saturating_sub(1).max(1);
    let step = (total / 15).max(1);
    for r in rows
        .iter()
        .filter(|r| (r.cycle as usize).is_multiple_of(step) || r.cycle as usize == total)
    {
        let f = |v: Option<f64>| v.map(|x| format!("{x:.4}")).unwrap_or_else(|| "-".into());
        let stage = if r.report.is_none() {
            "initial".to_string()
        } else {
            scene.stages[r.stage as usize].name.clone()
        };
        let eps = if r.eps.is_nan() {
            "-".into()
        } else {
            format!("{}", r.eps)
        };
        let (mc, br) = match &r.report {
            Some(c) => (
                format!("{:.1}", mc_trials(c) as f64 / scene.n as f64),
                c.mutual_supports.to_string(),
            ),
            None => ("-".into(), r.mutual_supports.to_string()),
        };
        println!(
            "{:>6} {:>10} {:>6} {:>9} {:>9} {:>9} {:>8}",
            r.cycle,
            stage,
            eps,
            f(r.phi_bulk),
            f(r.coordination_bulk),
            mc,
            br
        );
    }
    let mut first = 1u64;
    for (k, st) in scene.stages.iter().enumerate() {
        let cut = transient_cut(st.cycles as usize) as u64;
        let sel: Vec<&CycleRow> = rows
            .iter()
            .filter(|r| r.report.is_some() && r.stage as usize == k && r.cycle >= first + cut)
            .collect();
        first += st.cycles;
        let phi: Vec<f64> = sel.iter().filter_map(|r| r.phi_bulk).collect();
        let co: Vec<f64> = sel.iter().filter_map(|r| r.coordination_bulk).collect();
        if phi.len() < 2 {
            continue;
        }
        let (p, c) = (block_average(&phi), block_average(&co));
        println!(
            "stage {} (eps = {}): steady over {} cycles after a transient of {cut}: phi_bulk = {:.4} +/- {:.4}, c_bulk = {:.3} +/- {:.3}",
            st.name, st.eps, p.count, p.mean, p.error, c.mean, c.error
        );
    }
}
