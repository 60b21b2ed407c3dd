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
//! - `frames.parquet`, `cycles.parquet`, `timings.parquet`: the joined
//!   tables, written once the last cycle is done, then the parts are removed.
//!
//! Each cycle draws from its own stream (seed, cycle), so a resumed run is
//! bit-identical to an uninterrupted one. Wall-clock timings live in their
//! own table because they are the one thing that differs between two runs.

use crate::progress::Progress;
use crate::scene::{self, Scene};
use crate::store;
use analysis::{block_average, transient_cut};
use anyhow::{Context, Result, anyhow, bail};
use packing_core::Packing;
use packing_core::check::check_packing;
use shake_sim::{Bed, CycleFailed, CycleReport};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod cycles;
mod folder;
mod start;
use cycles::*;
pub use cycles::{CycleRow, cycles_batch};
use folder::*;
pub use folder::{Manifest, RunStatus, read_manifest};
use start::*;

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
    if let Some(rows) = complete_rows(scene, dir, total, show_progress)? {
        return Ok(rows);
    }
    std::fs::create_dir_all(store::RunDir(dir).parts())
        .with_context(|| format!("cannot create {}", dir.display()))?;
    // A killed run leaves temporary files: never under a final name, but litter.
    store::remove_stale_temps(dir)?;
    store::remove_stale_temps(&store::RunDir(dir).parts())?;
    let params_json = serde_json::to_string(scene)?;
    let md = |kind: &str| -> Vec<(String, String)> {
        let sized = !scene.sizes.is_unit();
        let mut m = store::frame_metadata(run_id, scene.box_length, &params_json, sized);
        for kv in m.iter_mut() {
            if kv.0 == store::keys::KIND {
                kv.1 = kind.to_string();
            }
        }
        if !scene.container.is_periodic() {
            let spec = serde_json::to_string(&scene.container).expect("a container spec is JSON");
            m.push((store::keys::CONTAINER.into(), spec));
        }
        m
    };
    let mut manifest = Manifest::running(run_id, scene, total);
    let checkpoint = store::RunDir(dir).checkpoint();
    let files = RunFiles {
        scene,
        run_id,
        dir,
        checkpoint: &checkpoint,
        total,
        md: &md,
    };

    // Where to start: the checkpoint if there is one, else the initial state.
    let (start, packing) = if checkpoint.exists() {
        resume_from_checkpoint(&checkpoint, scene, total, dir)?
    } else {
        files.fresh_start(&manifest, on_cycle.is_none())?
    };
    discard_parts_beyond(dir, start)?;
    let mut rows = read_part_rows(dir, scene, total)?;

    let mut bed = Bed::new(packing);
    let mut bar = show_progress.then(|| Progress::new("cycles", total));
    let schedule = scene.schedule();
    let shaken = schedule.run(&mut bed, start, |done| -> Result<()> {
        let (cyc, k, report) = (done.cycle, done.stage, done.report);
        let packing = &done.bed.packing;
        let row = measure_checked(dir, scene, cyc, k, packing, report)?;
        files.write_cycle(cyc, packing, &row, report, &mut manifest)?;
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
    join_parts(dir, &md)?;
    manifest.cycles_done = total;
    manifest.status = RunStatus::Complete;
    write_manifest(dir, &manifest, true)?;
    remove_leftovers(dir)?;
    Ok(rows)
}

/// The row of cycle `cyc` (of stage `k`) done, measured while the
/// configuration is checked; refused if it broke the invariants.
fn measure_checked(
    dir: &Path,
    scene: &Scene,
    cyc: u64,
    k: usize,
    packing: &Packing,
    report: &CycleReport,
) -> Result<CycleRow> {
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
    refuse_broken_cycle(dir, cyc, &check)?;
    Ok(row)
}

/// Refuses a cycle whose configuration broke the invariants (`check`),
/// before its frame is written.
fn refuse_broken_cycle(
    dir: &Path,
    cyc: u64,
    check: &packing_core::check::CheckReport,
) -> Result<()> {
    if !check.is_ok() {
        let mut faults: Vec<String> = check
            .overlaps
            .iter()
            .take(5)
            .map(|o| o.to_string())
            .collect();
        faults.extend(
            check
                .outside
                .iter()
                .take(5)
                .map(|(i, d)| format!("sphere {i} lies {d:.2e} outside the container")),
        );
        let u: Vec<u32> = check.unstable.iter().take(5).map(|x| x.0).collect();
        bail!(
            "{}: cycle {cyc} broke the invariants (frame not written): {}; unstable spheres {u:?}",
            dir.display(),
            if faults.is_empty() {
                "no overlap".to_string()
            } else {
                faults.join(", ")
            }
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
