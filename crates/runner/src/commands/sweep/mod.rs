//! `powder sweep SWEEP.toml`: every point of a sweep run, analyzed and
//! gathered into one dataset under `data/sweeps/<name>/` (docs/data-format.md,
//! "Sweeps"). Complete runs are skipped and partial ones resumed; only stale
//! passes are recomputed; only changed tables are copied into the dataset.
//! Points run in parallel over workers, each point on one thread, so the
//! bytes do not depend on the number of workers. A point that fails is
//! recorded with its error and the others go on.

use crate::commands::analyze::{self, PassPlan};
use crate::commands::run::{RunStatus, execute, read_manifest};
use anyhow::{Context, Result, anyhow};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

pub mod dataset;
mod slurm;
pub mod spec;

use dataset::PointStatus;
use spec::{Point, Sweep};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ProgressMode {
    /// Bars on a terminal, lines otherwise.
    Auto,
    /// Bars: the sweep's, and a line per worker.
    Bar,
    /// One line per finished point (for logs).
    Plain,
}

/// What to emit instead of running.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// An sbatch job array (a task per point) and a final job that gathers.
    Slurm,
}

/// Arguments of `powder sweep`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A sweep file (TOML), e.g. pipelines/sweeps/quick.toml.
    pub sweep: PathBuf,
    /// Points run at once (default: every core). Results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// Print, per point and per pass, what would run and why; run nothing.
    #[arg(long)]
    pub explain: bool,
    /// List the points; run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run, analyze and copy only this point (its index): what a Slurm
    /// array task does. The points and summary tables are left to a sweep
    /// without --point.
    #[arg(long)]
    pub point: Option<usize>,
    /// How progress is shown.
    #[arg(long, value_enum, default_value = "auto")]
    pub progress: ProgressMode,
    /// The sweep's folder (default: data/sweeps/<name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a Slurm job array for the sweep instead of running it.
    #[arg(long, value_enum)]
    pub emit: Option<Emit>,
    /// Slurm partition (with --emit slurm).
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm time limit per point, e.g. 01:00:00 (with --emit slurm).
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per Slurm task (with --emit slurm; default 1).
    #[arg(long, default_value_t = 1)]
    pub cpus_per_task: u32,
}

/// Runs the sweep command.
pub fn run(a: &Args) -> Result<ExitCode> {
    let sweep = spec::load(&a.sweep)?;
    let root = a
        .out
        .clone()
        .unwrap_or_else(|| crate::store::default_dataset(&sweep.name));
    if run_nothing(a, &root, &sweep)? {
        return Ok(ExitCode::SUCCESS);
    }
    for p in &sweep.points {
        crate::limits::check_scene(
            &format!("{}: point {}", a.sweep.display(), p.index),
            &p.scene,
        )?;
    }
    prepare_root(&root, &sweep, a.point.is_none())?;
    let started = Instant::now();
    let chosen = choose_points(&sweep, a.point)?;
    let jobs = a
        .jobs
        .map(|j| j as usize)
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .min(chosen.len().max(1));
    let bars = match a.progress {
        ProgressMode::Bar => true,
        ProgressMode::Plain => false,
        ProgressMode::Auto => std::io::stderr().is_terminal(),
    };
    // The longest points first, so that no worker is left with a long one
    // at the end while the others idle (the order changes no byte).
    let mut queue = chosen.clone();
    queue.sort_by(|a, b| cost(b).total_cmp(&cost(a)).then(a.index.cmp(&b.index)));
    let outcomes = run_points(&root, &queue, jobs, bars)?;
    let idle = outcomes.iter().all(Outcome::did_nothing);
    let failed: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.status.status == "failed")
        .collect();
    if a.point.is_none() {
        gather(&root, &sweep, &outcomes, idle && failed.is_empty())?;
    }
    let secs = started.elapsed().as_secs_f64();
    if idle && failed.is_empty() {
        println!(
            "{}: nothing to do: {} point(s) complete and up to date ({secs:.2} s)",
            root.display(),
            chosen.len()
        );
    } else {
        let simulated = outcomes.iter().filter(|o| o.simulated).count();
        let passes: usize = outcomes.iter().map(|o| o.passes).sum();
        println!(
            "{}: {} point(s): {simulated} simulated, {passes} pass(es) recomputed, {} failed; {secs:.1} s with {jobs} worker(s)",
            root.display(),
            chosen.len(),
            failed.len()
        );
    }
    Ok(finish(&root, a.point.is_none() && !idle, &failed))
}

/// The modes that run no point (`--dry-run`, `--explain`, `--emit`): does
/// what the one asked for does and says whether one was.
fn run_nothing(a: &Args, root: &Path, sweep: &Sweep) -> Result<bool> {
    if a.dry_run {
        for p in &sweep.points {
            println!("{:>4} {}  {}", p.index, p.run_id(), p.label());
        }
        println!("{} points", sweep.points.len());
        return Ok(true);
    }
    if a.explain {
        explain(root, sweep)?;
        return Ok(true);
    }
    if let Some(Emit::Slurm) = a.emit {
        let written = slurm::emit(root, sweep, a)?;
        for f in written {
            println!("wrote {}", f.display());
        }
        return Ok(true);
    }
    Ok(false)
}

/// The points to run: the one `--point` names, else all.
fn choose_points(sweep: &Sweep, point: Option<usize>) -> Result<Vec<&Point>> {
    Ok(match point {
        Some(i) => vec![sweep.points.get(i).ok_or_else(|| {
            anyhow!(
                "--point {i}: the sweep has {} points (0 to {})",
                sweep.points.len(),
                sweep.points.len().saturating_sub(1)
            )
        })?],
        None => sweep.points.iter().collect(),
    })
}

/// Prunes the dataset of runs no longer in the sweep and writes its tables,
/// unless nothing changed (`unchanged`: no point did anything or failed).
fn gather(root: &Path, sweep: &Sweep, outcomes: &[Outcome], unchanged: bool) -> Result<()> {
    let status: Vec<PointStatus> = sweep
        .points
        .iter()
        .map(|p| {
            outcomes
                .iter()
                .find(|o| o.index == p.index)
                .map(|o| o.status.clone())
                .expect("every point ran")
        })
        .collect();
    let removed = dataset::prune(root, sweep)?;
    if !(unchanged && removed == 0 && crate::store::DatasetDir(root).points().exists()) {
        dataset::write_tables(root, sweep, &status)?;
    }
    Ok(())
}

/// The sweep's last words: where the dataset is (`show_dataset`, when all
/// went well), or each failed point's error; and the exit code.
fn finish(root: &Path, show_dataset: bool, failed: &[&Outcome]) -> ExitCode {
    if failed.is_empty() {
        // (A sweep with nothing to do stays one line.)
        if show_dataset {
            // Where the dataset is and the one line that loads it: what a
            // user of the sweep does next (docs/data-format.md, "Sweeps").
            println!(
                "dataset: {root}/ (one folder per table in tables/, with points.parquet and summary.parquet)\n\
                 load it: import polars as pl; pl.scan_parquet(\"{root}/tables/steady/*.parquet\").collect()",
                root = root.display()
            );
        }
        ExitCode::SUCCESS
    } else {
        for o in failed {
            eprintln!(
                "point {} failed: {}",
                o.index,
                o.status.error.as_deref().unwrap_or("")
            );
        }
        ExitCode::FAILURE
    }
}

/// The root's folders, and the sweep file's copy. `alone`: no other process
/// works in the root (a sweep without `--point`; the tasks of a Slurm array
/// share it), so temporary files found there are a dead one's and go.
fn prepare_root(root: &Path, sweep: &Sweep, alone: bool) -> Result<()> {
    std::fs::create_dir_all(crate::store::DatasetDir(root).runs())
        .with_context(|| format!("cannot create {}", root.display()))?;
    if alone {
        crate::store::remove_stale_temps(root)?;
    }
    let copy = crate::store::DatasetDir(root).sweep_copy();
    let same = std::fs::read_to_string(&copy).ok().as_deref() == Some(sweep.text.as_str());
    if !same {
        crate::store::write_atomic(&copy, true, |mut f| {
            use std::io::Write;
            f.write_all(sweep.text.as_bytes())?;
            Ok(f)
        })?;
    }
    Ok(())
}

/// A point's expected cost, to order the work: spheres times cycles, times
/// the Monte Carlo's growth with the intensity (a consolidation undoes a
/// dilation by eps; measured on the paper's bed, seconds per cycle grow
/// about linearly, 0.06 s at eps 0.025 to 1.3 s at eps 3).
fn cost(p: &Point) -> f64 {
    p.scene
        .stages
        .iter()
        .map(|s| s.cycles as f64 * (if s.monte_carlo { 0.15 + s.eps } else { 0.02 }))
        .sum::<f64>()
        * p.scene.n as f64
}

/// What one point did.
#[derive(Debug, Clone)]
struct Outcome {
    index: usize,
    simulated: bool,
    passes: usize,
    copied: usize,
    status: PointStatus,
}

impl Outcome {
    /// Whether the point needed nothing: no cycle, no pass, no copy.
    fn did_nothing(&self) -> bool {
        !self.simulated && self.passes == 0 && self.copied == 0
    }
}

/// Runs, analyzes and copies the points over `jobs` workers, each on a
/// rayon pool of one thread.
fn run_points(root: &Path, points: &[&Point], jobs: usize, bars: bool) -> Result<Vec<Outcome>> {
    let next = AtomicUsize::new(0);
    let outcomes: Mutex<Vec<Outcome>> = Mutex::new(Vec::new());
    let total_cycles: u64 = points.iter().map(|p| p.scene.total_cycles()).sum();
    let multi = MultiProgress::new();
    let main = bars.then(|| {
        let b = multi.add(ProgressBar::new(points.len() as u64));
        b.set_style(
            ProgressStyle::with_template("points {pos}/{len} [{bar:30}] {msg} eta {eta}")
                .expect("a valid template")
                .progress_chars("=> "),
        );
        b
    });
    let cycles_done = AtomicUsize::new(0);
    std::thread::scope(|s| {
        for w in 0..jobs {
            let (next, outcomes, multi, main, cycles_done) =
                (&next, &outcomes, &multi, &main, &cycles_done);
            s.spawn(move || {
                let line = main.as_ref().map(|_| {
                    let b = multi.add(ProgressBar::new_spinner());
                    b.set_style(
                        ProgressStyle::with_template("  worker {prefix}: {msg}")
                            .expect("a valid template"),
                    );
                    b.set_prefix(w.to_string());
                    b
                });
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .expect("a one-thread pool");
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(p) = points.get(k) else { break };
                    let on_cycle = |c: u64| {
                        cycles_done.fetch_add(1, Ordering::Relaxed);
                        if let Some(l) = &line {
                            l.set_message(format!(
                                "point {} {}: cycle {c}/{}",
                                p.index,
                                p.run_id(),
                                p.scene.total_cycles()
                            ));
                        }
                        if let Some(m) = main {
                            m.set_message(format!(
                                "cycles {}/{total_cycles}",
                                cycles_done.load(Ordering::Relaxed)
                            ));
                        }
                    };
                    let o = pool.install(|| one_point(root, p, &on_cycle));
                    if main.is_none() && (o.status.status == "failed" || !o.did_nothing()) {
                        let what = match o.status.status {
                            "failed" => {
                                format!("FAILED: {}", o.status.error.as_deref().unwrap_or(""))
                            }
                            _ if !o.simulated && o.passes == 0 && o.copied == 0 => {
                                "up to date".into()
                            }
                            _ => format!(
                                "{}{} pass(es), {} table(s) copied",
                                if o.simulated { "simulated, " } else { "" },
                                o.passes,
                                o.copied
                            ),
                        };
                        eprintln!("point {} {} ({}): {what}", p.index, p.run_id(), p.label());
                    }
                    if let Some(m) = main {
                        m.inc(1);
                    }
                    outcomes.lock().expect("outcomes lock").push(o);
                }
                if let Some(l) = line {
                    l.finish_and_clear();
                }
            });
        }
    });
    if let Some(m) = main {
        m.finish_and_clear();
    }
    let mut out = outcomes.into_inner().expect("outcomes lock");
    out.sort_by_key(|o| o.index);
    Ok(out)
}

/// One point: its run (skipped when complete, resumed when partial), its
/// stale passes, its changed tables copied into the dataset.
fn one_point(root: &Path, p: &Point, on_cycle: &dyn Fn(u64)) -> Outcome {
    let dir = crate::store::DatasetDir(root).run(&p.run_id());
    let mut o = Outcome {
        index: p.index,
        simulated: false,
        passes: 0,
        copied: 0,
        status: PointStatus {
            status: "complete",
            cycles_done: 0,
            error: None,
        },
    };
    let result = (|| -> Result<()> {
        let complete = read_manifest(&dir)
            .ok()
            .flatten()
            .is_some_and(|m| m.status == RunStatus::Complete);
        o.simulated = !complete;
        // Called for a complete run too: it then only removes what a
        // process killed right after completing the run left behind (its
        // checkpoint, parts, temporary files), and checks its cycle rows.
        execute(&p.scene, &p.run_id(), &dir, Some(on_cycle))?;
        o.passes = analyze::analyze_dir(&dir, &analyze::Options::default(), &mut |_| {})?;
        o.copied = dataset::copy_point(root, p)?;
        Ok(())
    })();
    o.status.cycles_done = read_manifest(&dir)
        .ok()
        .flatten()
        .map_or(0, |m| m.cycles_done);
    if let Err(e) = result {
        o.status.status = "failed";
        o.status.error = Some(crate::store::one_line(format!("{e:#}")));
    }
    o
}

/// `--explain`: per point, what its run and each pass would do and why.
fn explain(root: &Path, sweep: &Sweep) -> Result<()> {
    for p in &sweep.points {
        let dir = crate::store::DatasetDir(root).run(&p.run_id());
        let total = p.scene.total_cycles();
        println!("point {} {} ({})", p.index, p.run_id(), p.label());
        let m = read_manifest(&dir).ok().flatten();
        match m {
            None => {
                println!("  run: missing: {total} cycles to simulate");
                println!("  passes: all, after the run");
                continue;
            }
            Some(m) if m.status != RunStatus::Complete => {
                println!(
                    "  run: interrupted at cycle {} of {total}: resumes from there",
                    m.cycles_done
                );
                println!("  passes: all, after the run");
                continue;
            }
            Some(_) => println!("  run: complete"),
        }
        for (pass, plan) in analyze::plan(&dir, &analyze::Options::default())? {
            let what = match plan {
                PassPlan::UpToDate => "up to date".to_string(),
                PassPlan::Stale(why) => format!("runs: {why}"),
                PassPlan::Skipped(why) => format!("skipped: {why}"),
            };
            println!("  {:<13} {what}", pass.name);
        }
    }
    Ok(())
}
