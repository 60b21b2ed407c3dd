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

use crate::progress::Progress;
use crate::scene::{self, Initial, Scene};
use crate::store;
use analysis::{block_average, transient_cut};
use anyhow::{Context, Result, anyhow, bail};
use packing_core::Packing;
use packing_core::check::check_packing;
use shake_sim::{Bed, CycleFailed, DepositParams, deposit};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod cycles;
mod folder;
use cycles::*;
pub use cycles::{CycleRow, cycles_batch};
use folder::*;
pub use folder::{Manifest, RunStatus, read_manifest};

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

/// Runs the run command.
pub fn run(a: &Args) -> Result<ExitCode> {
    super::set_threads(a.threads);
    let scene = scene::load(&a.scene)?;
    crate::limits::check_scene(&format!("{}: system", a.scene.display()), &scene)?;
    let run_id = format!("{}-seed{}", scene.name, scene.seed);
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| store::default_run_dir(&run_id));
    let rows = execute(&scene, &run_id, &dir, None)?;
    print_summary(&scene, &dir, &rows);
    Ok(ExitCode::SUCCESS)
}

/// The first configuration of a run.
fn initial_packing(scene: &Scene, show_progress: bool) -> Result<Packing> {
    match &scene.initial {
        Initial::Deposit => {
            let params = DepositParams {
                n: scene.n,
                box_length: scene.box_length,
                seed: scene.seed,
            };
            let mut bar = show_progress.then(|| Progress::new("deposit", scene.n as u64));
            let p = deposit(&params, |k| {
                if let Some(b) = &mut bar {
                    b.update(k as u64, None)
                }
            })
            .context("initial deposit failed")?;
            if let Some(b) = bar {
                b.finish();
            }
            Ok(p)
        }
        Initial::File { path, cycle } => {
            // The reader names the file; the key says where it came from.
            let st = store::read_frames(path).map_err(|e| anyhow!("initial.path: {e:#}"))?;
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

/// Runs (or resumes, or finds complete) the scene in `dir`; returns the
/// cycle rows. Without `on_cycle` it draws progress bars and says when a run
/// was complete already; with it, it is silent and calls `on_cycle` with
/// each cycle done (a sweep's workers).
pub fn execute(
    scene: &Scene,
    run_id: &str,
    dir: &Path,
    on_cycle: Option<&dyn Fn(u64)>,
) -> Result<Vec<CycleRow>> {
    let show_progress = on_cycle.is_none();
    let total = scene.total_cycles();
    if let Some(m) = read_manifest(dir)? {
        if m.scene != *scene {
            bail!(
                "{}: holds run {:?} of a different scene; give another --out, or remove the folder",
                dir.display(),
                m.run_id
            );
        }
        if m.status == RunStatus::Complete && show_progress {
            eprintln!(
                "{}: run already complete ({} cycles); nothing to do",
                dir.display(),
                m.cycles_done
            );
        }
        if m.status == RunStatus::Complete {
            remove_leftovers(dir)?;
            let path = store::RunDir(dir).cycles();
            let rows = read_cycle_rows(&path)?;
            check_cycle_rows(&path, &rows, scene, total)?;
            return Ok(rows);
        }
    }
    std::fs::create_dir_all(store::RunDir(dir).parts())
        .with_context(|| format!("cannot create {}", dir.display()))?;
    // A killed run leaves temporary files: never under a final name, but litter.
    store::remove_stale_temps(dir)?;
    store::remove_stale_temps(&store::RunDir(dir).parts())?;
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
        status: RunStatus::Running,
        cycles_done: 0,
        total_cycles: total,
        scene: scene.clone(),
    };
    let checkpoint = store::RunDir(dir).checkpoint();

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
        let p = initial_packing(scene, on_cycle.is_none())?;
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
        let path = part(dir, "cycles", c);
        let read = read_cycle_rows(&path)?;
        check_cycle_rows(&path, &read, scene, total)?;
        // A cycle's part holds that cycle's row and no other.
        if read.len() != 1 || read[0].cycle != c {
            bail!(
                "{}: holds the rows of cycles {:?}; the part of cycle {c} holds its row alone",
                path.display(),
                read.iter().map(|r| r.cycle).collect::<Vec<_>>()
            );
        }
        rows.extend(read);
    }

    let mut bed = Bed::new(packing);
    let mut bar = show_progress.then(|| Progress::new("cycles", total));
    let schedule = scene.schedule();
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
        let frame = store::frame_batch(run_id, cyc, packing);
        if scene.stores(cyc, total) {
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
        if let Some(f) = on_cycle {
            f(cyc);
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
    manifest.status = RunStatus::Complete;
    write_manifest(dir, &manifest, true)?;
    remove_leftovers(dir)?;
    Ok(rows)
}

/// Refuses cycle rows (of `path`) that the scene cannot have made: a stage
/// it does not have, or a cycle beyond its last, which a tampered or
/// foreign file could hold and the summary would index with.
fn check_cycle_rows(path: &Path, rows: &[CycleRow], scene: &Scene, total: u64) -> Result<()> {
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
    Ok(())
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
    let stage_cycles: Vec<u64> = scene.stages.iter().map(|s| s.cycles).collect();
    let windows = analysis::stage_windows(&stage_cycles);
    for (k, (st, window)) in scene.stages.iter().zip(&windows).enumerate() {
        let cut = transient_cut(st.cycles as usize);
        let sel: Vec<&CycleRow> = rows
            .iter()
            .filter(|r| r.report.is_some() && r.stage as usize == k && window.contains(&r.cycle))
            .collect();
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
        let h: Vec<_> = sel.iter().filter_map(|r| r.homogeneity).collect();
        if h.len() < 2 {
            // A run made before the halves and the slope were recorded.
            println!(
                "  bulk homogeneity: not in this run's cycles table; `powder analyze` measures it from the frames"
            );
            continue;
        }
        let avg = |f: fn(&analysis::Homogeneity) -> f64| {
            block_average(&h.iter().map(f).collect::<Vec<_>>())
        };
        let (lower, upper, slope) = (avg(|h| h.phi_lower), avg(|h| h.phi_upper), avg(|h| h.slope));
        println!(
            "  bulk homogeneity: phi of the lower half {:.4} +/- {:.4}, upper half {:.4} +/- {:.4}; slope d phi / dz = {:+.5} +/- {:.5} per diameter",
            lower.mean, lower.error, upper.mean, upper.error, slope.mean, slope.error
        );
        if analysis::inhomogeneous(slope) {
            println!("  {}", homogeneity_warning(slope.mean, slope.error));
        }
    }
    println!(
        "figures: `powder analyze {0}` then `powder plot {0}` (SVG in {0}/figures)",
        dir.display()
    );
}

/// The warning of a bulk that is not homogeneous ([`analysis::inhomogeneous`]).
fn homogeneity_warning(slope: f64, error: f64) -> String {
    format!(
        "warning: the bulk is not homogeneous: phi {} by {:.4} per diameter of height ({:.1} error bars from flat), so its mean depends on where the bulk slab is (docs/model.md section 7.1)",
        if slope < 0.0 { "falls" } else { "rises" },
        slope.abs(),
        slope.abs() / error
    )
}
