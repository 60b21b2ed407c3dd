//! Crash points: `powder run` and `powder analyze` stopped at many moments,
//! then given the same command again, must end with the same bytes as runs
//! that were never interrupted; and a write that fails (a full disk, a file
//! size limit) must end with a one-line error naming the file and leave the
//! run resumable.
//!
//! Two ways to stop a process:
//!
//! - labelled crash points (`POWDER_CRASH_AT=<label>:<k>`, see
//!   `runner::crash`): the process aborts at the k-th time it reaches a
//!   named step of a write (temporary file created, written, synced,
//!   renamed, folder synced) or of the end of a run. An uninterrupted run
//!   with `POWDER_CRASH_LOG` lists every (label, k) there is, so the long
//!   test can try them all;
//! - SIGKILL after a random delay (seeded, reproducible), drawn over the
//!   whole length of an uninterrupted run, measured first.
//!
//! After each stop, before the rerun, the folder must be consistent: every
//! file under a final name is readable, every consolidated or analysis
//! table present is already byte-identical to the reference, a manifest
//! that says `complete` is true, and `analyze` refuses a run that is not
//! complete. After the rerun: the same bytes as the reference for
//! frames.parquet, cycles.parquet and every analysis table; timings.parquet
//! holds wall-clock seconds, so only its columns and cycles are compared;
//! and no part, checkpoint or temporary file is left.
//!
//! The default suite runs a sample; `just crash-test` runs every labelled
//! point and more random kills (`--ignored`).

use runner::store;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Short but complete: a deposit, two stages (the second without Monte
/// Carlo, so a resume can cross the change of stage), every cycle stored so
/// that every analysis pass runs, and deep enough for a bulk slab.
const SCENE: &str = r#"
[system]
n = 400
box = 5.0
seed = 3

[[stage]]
name = "a"
eps = 0.3
cycles = 4

[[stage]]
name = "b"
eps = 0.1
cycles = 4
monte_carlo = false
"#;
const CYCLES: u64 = 8;

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_powder")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn run_args<'a>(scene: &'a Path, dir: &'a Path) -> Vec<&'a str> {
    vec![
        "run",
        scene.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
    ]
}

fn analyze_args(dir: &Path) -> Vec<&str> {
    vec!["analyze", dir.to_str().unwrap()]
}

/// Runs powder to its end; panics with its output if it fails.
fn complete(args: &[&str], env: &[(&str, &Path)]) -> Output {
    let mut c = Command::new(bin());
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().expect("powder runs");
    assert!(
        o.status.success(),
        "powder {args:?} failed: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    o
}

/// Runs powder armed to abort at `label:k`; requires that it did abort
/// there (a point the reference listed must be reached again). Through
/// `sh` only to switch core dumps off, then `exec`: the status is powder's.
fn crash_at(args: &[&str], label: &str, k: u64) {
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -c 0; exec \"$0\" \"$@\"")
        .arg(bin())
        .args(args)
        .env("POWDER_CRASH_AT", format!("{label}:{k}"))
        .output()
        .expect("sh runs");
    assert_eq!(
        o.status.signal(),
        Some(6),
        "POWDER_CRASH_AT={label}:{k} did not abort powder {args:?}: {:?} {}{}",
        o.status,
        text(&o.stdout),
        text(&o.stderr)
    );
}

/// Runs powder with the write step `label:k` made to fail (an injected
/// I/O error); returns its output (the caller checks the error).
fn fail_at(args: &[&str], label: &str, k: u64) -> Output {
    Command::new(bin())
        .args(args)
        .env("POWDER_FAIL_AT", format!("{label}:{k}"))
        .output()
        .expect("powder runs")
}

/// The steps of a write (`runner::store`), where a failure can be injected.
const WRITE_STEPS: [&str; 6] = [
    "begin",
    "temp-created",
    "temp-written",
    "synced",
    "renamed",
    "dir-synced",
];

/// The file class and step of a write's crash label, if it is one.
fn write_step(label: &str) -> Option<(&str, &str)> {
    label
        .rsplit_once('.')
        .filter(|(_, step)| WRITE_STEPS.contains(step))
}

/// Starts powder, SIGKILLs it after `delay`; returns whether the kill
/// landed (false: it had already ended, successfully).
fn kill_after(args: &[&str], delay: Duration) -> bool {
    let mut child = Command::new(bin())
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("powder starts");
    let t0 = Instant::now();
    while t0.elapsed() < delay {
        if let Some(st) = child.try_wait().unwrap() {
            assert!(st.success(), "powder {args:?} failed on its own: {st:?}");
            return false;
        }
        std::thread::sleep(Duration::from_micros(200).min(delay));
    }
    child.kill().unwrap(); // SIGKILL on Unix
    let st = child.wait().unwrap();
    st.signal() == Some(9)
}

/// A small reproducible generator (splitmix64): the delays and samples of
/// a test are the same on every machine.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

fn is_temp(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Every file under `dir`, recursively, relative to it, sorted.
fn files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, d: &Path, out: &mut Vec<PathBuf>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                out.push(p.strip_prefix(root).unwrap().to_path_buf());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

fn copy_dir(from: &Path, to: &Path) {
    for f in files(from) {
        let dst = to.join(&f);
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::copy(from.join(&f), dst).unwrap();
    }
}

/// The analysis tables of a run folder: (file name, bytes), sorted.
fn analysis_tables(run: &Path) -> Vec<(String, Vec<u8>)> {
    files(&run.join("analysis"))
        .into_iter()
        .map(|f| {
            let bytes = std::fs::read(run.join("analysis").join(&f)).unwrap();
            (f.to_string_lossy().into_owned(), bytes)
        })
        .collect()
}

/// Columns and cycles of timings.parquet (its values are wall-clock times).
fn timings_shape(path: &Path) -> (Vec<String>, Vec<u64>) {
    let (md, batches) = store::read_table(path).unwrap();
    assert_eq!(md["powder.kind"], "timings");
    let cols = batches[0]
        .schema()
        .fields()
        .iter()
        .map(|f| f.name().clone())
        .collect();
    let mut cycles = Vec::new();
    for b in &batches {
        let c = b
            .column_by_name("cycle")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow::array::UInt64Array>()
            .unwrap();
        cycles.extend(c.values().iter().copied());
    }
    (cols, cycles)
}

/// The crash points an uninterrupted command passed, in order: (label, k).
fn points_of(log: &Path) -> Vec<(String, u64)> {
    let mut seen = std::collections::HashMap::<String, u64>::new();
    std::fs::read_to_string(log)
        .unwrap()
        .lines()
        .map(|l| {
            let k = seen.entry(l.to_string()).or_insert(0);
            *k += 1;
            (l.to_string(), *k)
        })
        .collect()
}

/// An uninterrupted run and analysis of SCENE, and what they passed.
struct Reference {
    root: tempfile::TempDir,
    scene: PathBuf,
    /// The complete run folder, without analysis (to copy for analyze).
    run: PathBuf,
    frames: Vec<u8>,
    cycles: Vec<u8>,
    timings: (Vec<String>, Vec<u64>),
    analysis: Vec<(String, Vec<u8>)>,
    run_points: Vec<(String, u64)>,
    analyze_points: Vec<(String, u64)>,
    run_seconds: f64,
    analyze_seconds: f64,
}

impl Reference {
    fn new() -> Reference {
        let root = tempfile::tempdir().unwrap();
        let scene = root.path().join("crash.toml");
        std::fs::write(&scene, SCENE).unwrap();
        // With the log armed, then without: the hook must not change a bit.
        let logged = root.path().join("logged");
        let log = root.path().join("run.log");
        complete(&run_args(&scene, &logged), &[("POWDER_CRASH_LOG", &log)]);
        let run = root.path().join("run");
        let t = Instant::now();
        complete(&run_args(&scene, &run), &[]);
        let run_seconds = t.elapsed().as_secs_f64();
        let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
        assert!(read(&logged, "frames.parquet") == read(&run, "frames.parquet"));
        assert!(read(&logged, "cycles.parquet") == read(&run, "cycles.parquet"));

        let analyzed = root.path().join("analyzed");
        copy_dir(&run, &analyzed);
        let alog = root.path().join("analyze.log");
        let t = Instant::now();
        complete(&analyze_args(&analyzed), &[("POWDER_CRASH_LOG", &alog)]);
        let analyze_seconds = t.elapsed().as_secs_f64();
        let plain = root.path().join("plain");
        copy_dir(&run, &plain);
        complete(&analyze_args(&plain), &[]);
        let analysis = analysis_tables(&analyzed);
        assert!(
            analysis == analysis_tables(&plain),
            "the hook changed a table"
        );
        // The passes that measure its bed of unit spheres.
        let tables: usize = analysis::PASSES
            .iter()
            .filter(|p| p.beds.skips(true, false).is_none())
            .map(|p| p.tables.len())
            .sum();
        assert_eq!(analysis.len(), tables, "every table of every pass");

        let timings = timings_shape(&run.join("timings.parquet"));
        assert_eq!(timings.1, (1..=CYCLES).collect::<Vec<_>>());
        Reference {
            scene,
            frames: read(&run, "frames.parquet"),
            cycles: read(&run, "cycles.parquet"),
            timings,
            analysis,
            run_points: points_of(&log),
            analyze_points: points_of(&alog),
            run,
            run_seconds,
            analyze_seconds,
            root,
        }
    }

    fn trial_dir(&self, name: &str) -> PathBuf {
        let d = self.root.path().join(name);
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// A run folder after a stop, before the rerun. `context` says which
    /// stop, for the messages.
    fn check_stopped_run(&self, dir: &Path, context: &str) {
        let mut complete = false;
        for f in files(dir) {
            let name = f.file_name().unwrap().to_string_lossy().into_owned();
            let path = dir.join(&f);
            if is_temp(&name) {
                continue; // litter the rerun removes; never a final name
            }
            if name == "manifest.json" {
                let m: serde_json::Value =
                    serde_json::from_str(&std::fs::read_to_string(&path).unwrap())
                        .unwrap_or_else(|e| panic!("{context}: manifest.json unreadable: {e}"));
                complete = m["status"] == "complete";
                continue;
            }
            assert!(name.ends_with(".parquet"), "{context}: stray file {f:?}");
            if let Err(e) = store::read_table(&path) {
                panic!("{context}: {f:?} is under its final name but unreadable: {e:#}");
            }
        }
        // A consolidated table under its final name is already the final one.
        for (t, want) in [
            ("frames.parquet", &self.frames),
            ("cycles.parquet", &self.cycles),
        ] {
            let p = dir.join(t);
            if p.exists() {
                assert!(
                    std::fs::read(&p).unwrap() == *want,
                    "{context}: {t} is present but not the reference's"
                );
            } else {
                assert!(!complete, "{context}: complete without {t}");
            }
        }
        if dir.join("timings.parquet").exists() {
            assert!(timings_shape(&dir.join("timings.parquet")) == self.timings);
        } else {
            assert!(!complete, "{context}: complete without timings.parquet");
        }
        if !complete {
            // An incomplete folder is never taken for a finished run.
            let o = Command::new(bin())
                .args(analyze_args(dir))
                .output()
                .unwrap();
            let e = text(&o.stderr);
            assert!(
                !o.status.success() && e.trim_end().lines().count() == 1,
                "{context}: analyze accepted an incomplete run: {e}"
            );
            assert!(
                e.contains("not complete") || e.contains("not a run folder"),
                "{context}: {e}"
            );
        }
    }

    /// A run folder after the rerun: the reference's bytes, nothing else.
    fn check_finished_run(&self, dir: &Path, context: &str) {
        let names: Vec<String> = files(dir)
            .iter()
            .map(|f| f.to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            [
                "cycles.parquet",
                "frames.parquet",
                "manifest.json",
                "timings.parquet"
            ],
            "{context}: leftovers after the rerun"
        );
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(m["status"], "complete", "{context}");
        assert_eq!(m["cycles_done"], CYCLES, "{context}");
        assert!(
            std::fs::read(dir.join("frames.parquet")).unwrap() == self.frames,
            "{context}: frames.parquet differs from the uninterrupted run's"
        );
        assert!(
            std::fs::read(dir.join("cycles.parquet")).unwrap() == self.cycles,
            "{context}: cycles.parquet differs from the uninterrupted run's"
        );
        assert!(
            timings_shape(&dir.join("timings.parquet")) == self.timings,
            "{context}: timings.parquet has other columns or cycles"
        );
    }

    /// An analysis after a stop: every table present is the reference's.
    fn check_stopped_analysis(&self, run: &Path, context: &str) {
        for (name, bytes) in analysis_tables(run) {
            if is_temp(&name) {
                continue;
            }
            let want = self.analysis.iter().find(|t| t.0 == name);
            assert!(
                want.is_some_and(|w| w.1 == bytes),
                "{context}: analysis/{name} is under its final name but is not the reference's"
            );
        }
        assert!(std::fs::read(run.join("frames.parquet")).unwrap() == self.frames);
    }

    fn check_finished_analysis(&self, run: &Path, context: &str) {
        let got = analysis_tables(run);
        let names = |t: &[(String, Vec<u8>)]| t.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
        assert_eq!(names(&got), names(&self.analysis), "{context}");
        for (g, w) in got.iter().zip(&self.analysis) {
            assert!(
                g.1 == w.1,
                "{context}: analysis/{} differs from the reference",
                g.0
            );
        }
    }

    /// Stops `powder run` at a labelled point, checks, reruns, checks.
    fn run_point(&self, i: usize, label: &str, k: u64) {
        let dir = self.trial_dir(&format!("run-point-{i}"));
        let context = format!("run stopped at {label}:{k}");
        crash_at(&run_args(&self.scene, &dir), label, k);
        self.check_stopped_run(&dir, &context);
        complete(&run_args(&self.scene, &dir), &[]);
        self.check_finished_run(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Kills `powder run` after `delay`; returns whether the kill landed.
    fn run_kill(&self, i: usize, delay: Duration) -> bool {
        let dir = self.trial_dir(&format!("run-kill-{i}"));
        let context = format!("run killed after {delay:?}");
        let landed = kill_after(&run_args(&self.scene, &dir), delay);
        self.check_stopped_run(&dir, &context);
        complete(&run_args(&self.scene, &dir), &[]);
        self.check_finished_run(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
        landed
    }

    /// Makes the write step `label:k` of `powder run` fail: a one-line
    /// error naming that file, a consistent folder, and the same command
    /// then finishes with the reference's bytes.
    fn run_failure(&self, i: usize, label: &str, k: u64) {
        let dir = self.trial_dir(&format!("run-fail-{i}"));
        let context = format!("run failing at {label}:{k}");
        let o = fail_at(&run_args(&self.scene, &dir), label, k);
        let named = named_file(&o, &dir, "injected failure", &context);
        let class = write_step(label).unwrap().0;
        assert_eq!(
            runner::crash::file_class(&dir.join(&named)),
            class,
            "{context}"
        );
        self.check_stopped_run(&dir, &context);
        complete(&run_args(&self.scene, &dir), &[]);
        self.check_finished_run(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn analyze_failure(&self, i: usize, label: &str, k: u64) {
        let dir = self.trial_dir(&format!("analyze-fail-{i}"));
        copy_dir(&self.run, &dir);
        let context = format!("analyze failing at {label}:{k}");
        let o = fail_at(&analyze_args(&dir), label, k);
        let named = named_file(&o, &dir, "injected failure", &context);
        let class = write_step(label).unwrap().0;
        assert_eq!(
            runner::crash::file_class(&dir.join(&named)),
            class,
            "{context}"
        );
        self.check_stopped_analysis(&dir, &context);
        complete(&analyze_args(&dir), &[]);
        self.check_finished_analysis(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn analyze_point(&self, i: usize, label: &str, k: u64) {
        let dir = self.trial_dir(&format!("analyze-point-{i}"));
        copy_dir(&self.run, &dir);
        let context = format!("analyze stopped at {label}:{k}");
        crash_at(&analyze_args(&dir), label, k);
        self.check_stopped_analysis(&dir, &context);
        complete(&analyze_args(&dir), &[]);
        self.check_finished_analysis(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn analyze_kill(&self, i: usize, delay: Duration) -> bool {
        let dir = self.trial_dir(&format!("analyze-kill-{i}"));
        copy_dir(&self.run, &dir);
        let context = format!("analyze killed after {delay:?}");
        let landed = kill_after(&analyze_args(&dir), delay);
        self.check_stopped_analysis(&dir, &context);
        complete(&analyze_args(&dir), &[]);
        self.check_finished_analysis(&dir, &context);
        std::fs::remove_dir_all(&dir).unwrap();
        landed
    }
}

/// Which labelled points to try: all, or a seeded sample of `n` plus the
/// ones whose label contains one of `always`.
enum Points {
    All,
    Sample(usize, &'static [&'static str]),
}

fn choose(points: &[(String, u64)], which: &Points, rng: &mut Rng) -> Vec<(String, u64)> {
    match which {
        Points::All => points.to_vec(),
        Points::Sample(n, always) => {
            let mut pick: Vec<usize> = Vec::new();
            for a in *always {
                // The last hit of such a label: the end of the run.
                let i = points
                    .iter()
                    .rposition(|p| p.0 == *a)
                    .unwrap_or_else(|| panic!("no crash point `{a}` any more"));
                pick.push(i);
            }
            while pick.len() < always.len() + n {
                let i = rng.below(points.len());
                if !pick.contains(&i) {
                    pick.push(i);
                }
            }
            pick.sort();
            pick.into_iter().map(|i| points[i].clone()).collect()
        }
    }
}

struct Campaign {
    seed: u64,
    run_points: Points,
    run_kills: usize,
    run_failures: Points,
    analyze_points: Points,
    analyze_kills: usize,
    analyze_failures: Points,
}

fn campaign(c: Campaign) {
    let t0 = Instant::now();
    let r = Reference::new();
    let mut rng = Rng(c.seed);
    let labels = |p: &[(String, u64)]| {
        let mut l: Vec<&str> = p.iter().map(|x| x.0.as_str()).collect();
        l.dedup();
        l.sort();
        l.dedup();
        l.len()
    };
    eprintln!(
        "reference: run {:.2} s with {} crash points ({} labels), analyze {:.2} s with {} ({} labels)",
        r.run_seconds,
        r.run_points.len(),
        labels(&r.run_points),
        r.analyze_seconds,
        r.analyze_points.len(),
        labels(&r.analyze_points),
    );
    let run_points = choose(&r.run_points, &c.run_points, &mut rng);
    for (i, (label, k)) in run_points.iter().enumerate() {
        r.run_point(i, label, *k);
    }
    let analyze_points = choose(&r.analyze_points, &c.analyze_points, &mut rng);
    for (i, (label, k)) in analyze_points.iter().enumerate() {
        r.analyze_point(i, label, *k);
    }
    let writes = |p: &[(String, u64)]| -> Vec<(String, u64)> {
        p.iter()
            .filter(|x| write_step(&x.0).is_some())
            .cloned()
            .collect()
    };
    let run_failures = choose(&writes(&r.run_points), &c.run_failures, &mut rng);
    for (i, (label, k)) in run_failures.iter().enumerate() {
        r.run_failure(i, label, *k);
    }
    let analyze_failures = choose(&writes(&r.analyze_points), &c.analyze_failures, &mut rng);
    for (i, (label, k)) in analyze_failures.iter().enumerate() {
        r.analyze_failure(i, label, *k);
    }
    // Random delays over the whole length of an uninterrupted command, and
    // a little past it (the end is where consolidation happens).
    let mut landed = (0, 0);
    for i in 0..c.run_kills {
        let d = Duration::from_secs_f64(rng.unit() * 1.1 * r.run_seconds);
        landed.0 += r.run_kill(i, d) as usize;
    }
    for i in 0..c.analyze_kills {
        let d = Duration::from_secs_f64(rng.unit() * 1.1 * r.analyze_seconds);
        landed.1 += r.analyze_kill(i, d) as usize;
    }
    eprintln!(
        "crash points: run {} labelled of {}, {} random kills ({} landed before the end), \
         {} failed writes of {}; analyze {} labelled of {}, {} random kills ({} landed), \
         {} failed writes of {}; {:.1} s",
        run_points.len(),
        r.run_points.len(),
        c.run_kills,
        landed.0,
        run_failures.len(),
        writes(&r.run_points).len(),
        analyze_points.len(),
        r.analyze_points.len(),
        c.analyze_kills,
        landed.1,
        analyze_failures.len(),
        writes(&r.analyze_points).len(),
        t0.elapsed().as_secs_f64()
    );
}

/// The default suite's sample: the end of the run always, a few others.
#[test]
fn a_sample_of_crash_points_resumes_to_the_same_bytes() {
    campaign(Campaign {
        seed: 1,
        run_points: Points::Sample(
            6,
            &[
                "frames.temp-written",
                "timings.renamed",
                "manifest.synced",
                "run.parts-removed",
            ],
        ),
        run_kills: 3,
        run_failures: Points::Sample(3, &["manifest.temp-written", "frames.synced"]),
        analyze_points: Points::Sample(4, &["analysis/steady.renamed"]),
        analyze_kills: 2,
        analyze_failures: Points::Sample(2, &[]),
    });
}

/// Every labelled point of run and analyze, and many random kills
/// (`just crash-test`).
#[test]
#[ignore = "long: every crash point (just crash-test)"]
fn every_crash_point_resumes_to_the_same_bytes() {
    campaign(Campaign {
        seed: 2,
        run_points: Points::All,
        run_kills: 60,
        run_failures: Points::All,
        analyze_points: Points::All,
        analyze_kills: 40,
        analyze_failures: Points::All,
    });
}

/// Regression: a run killed after its manifest said `complete` but before
/// it removed its parts and checkpoint kept them for ever (a rerun found
/// the run complete and stopped there). A complete run now removes them.
#[test]
fn issue_a_run_killed_as_it_completed_kept_its_parts_and_checkpoint() {
    let r = Reference::new();
    // The last manifest is the one durable manifest write: one dir-synced.
    for (i, label) in ["manifest.dir-synced", "run.parts-removed"]
        .iter()
        .enumerate()
    {
        let dir = r.trial_dir(&format!("completed-{i}"));
        crash_at(&run_args(&r.scene, &dir), label, 1);
        assert!(
            dir.join("checkpoint.parquet").exists(),
            "{label}: no leftover to remove"
        );
        let o = complete(&run_args(&r.scene, &dir), &[]);
        assert!(text(&o.stderr).contains("already complete"), "{label}");
        r.check_finished_run(&dir, label);
    }
}

/// Regression: a write killed between its temporary file and the rename
/// left `.<name>.tmp-<pid>` in the run folder or in `analysis/` for ever
/// (the parts folder alone was removed at the end). A rerun now removes
/// them.
#[test]
fn issue_killed_writes_left_temporary_files() {
    let r = Reference::new();
    let temps = |d: &Path| {
        files(d)
            .iter()
            .filter(|f| is_temp(&f.file_name().unwrap().to_string_lossy()))
            .count()
    };
    let dir = r.trial_dir("temp-run");
    crash_at(&run_args(&r.scene, &dir), "checkpoint.temp-written", 3);
    assert_eq!(temps(&dir), 1, "the killed write left its temporary file");
    complete(&run_args(&r.scene, &dir), &[]);
    r.check_finished_run(&dir, "run killed with a temporary checkpoint");
    let dir = r.trial_dir("temp-analyze");
    copy_dir(&r.run, &dir);
    crash_at(&analyze_args(&dir), "analysis/holes.temp-written", 1);
    assert_eq!(temps(&dir.join("analysis")), 1);
    complete(&analyze_args(&dir), &[]);
    r.check_finished_analysis(&dir, "analyze killed with a temporary table");
}

/// Regression: the manifest was written with a plain `fs::write` to a
/// fixed temporary name: a failed write (a full disk) named
/// `.manifest.json.tmp` instead of the manifest and left it behind,
/// partial. It is now written like every table.
#[test]
fn issue_a_failed_manifest_write_named_its_temporary_file() {
    let r = Reference::new();
    for k in [1, 4] {
        let dir = r.trial_dir(&format!("manifest-{k}"));
        let context = format!("manifest write {k} failing");
        let o = fail_at(&run_args(&r.scene, &dir), "manifest.temp-written", k);
        let named = named_file(&o, &dir, "injected failure", &context);
        assert_eq!(named, Path::new("manifest.json"), "{context}");
        assert!(
            files(&dir)
                .iter()
                .all(|f| !f.to_string_lossy().contains(".tmp")),
            "{context}: a temporary file is left: {:?}",
            files(&dir)
        );
        r.check_stopped_run(&dir, &context);
        complete(&run_args(&r.scene, &dir), &[]);
        r.check_finished_run(&dir, &context);
    }
}

/// One line on stderr, naming a file under `dir` as the one that could not
/// be written, with `reason`; returns that file, relative to `dir`.
fn named_file(o: &Output, dir: &Path, reason: &str, context: &str) -> PathBuf {
    let e = text(&o.stderr);
    assert!(!o.status.success(), "{context}: succeeded");
    assert_eq!(o.status.code(), Some(1), "{context}: {:?} {e}", o.status);
    assert_eq!(
        e.trim_end().lines().count(),
        1,
        "{context}: not one line: {e}"
    );
    assert!(e.contains(reason), "{context}: no `{reason}` in: {e}");
    assert!(!e.contains("panicked"), "{context}: {e}");
    assert_eq!(e.matches(reason).count(), 1, "{context}: said twice: {e}");
    let at = e
        .find("cannot write ")
        .unwrap_or_else(|| panic!("{context}: names no file: {e}"));
    let rest = &e[at + "cannot write ".len()..];
    let file = PathBuf::from(&rest[..rest.find(": ").unwrap_or(rest.len())]);
    let rel = file
        .strip_prefix(dir)
        .unwrap_or_else(|_| panic!("{context}: {file:?} is not in {dir:?}: {e}"));
    let name = rel.file_name().unwrap().to_string_lossy();
    assert!(
        !name.starts_with('.'),
        "{context}: names a temporary file: {e}"
    );
    rel.to_path_buf()
}

/// Runs powder with a file size limit of `blocks` (sh's unit, 512 bytes):
/// a write past it fails with EFBIG (SIGXFSZ ignored, and the ignoring is
/// inherited through exec). Needs no privilege, unlike a full disk.
fn with_size_limit(args: &[&str], blocks: usize) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f {blocks}; exec \"$0\" \"$@\""
        ))
        .arg(bin())
        .args(args)
        .output()
        .expect("sh runs")
}

/// A write that fails (here: past a file size limit) ends with a one-line
/// error naming the file, leaves the folder consistent, and the same
/// command without the limit resumes to the same bytes: at the first part,
/// and at the consolidation (frames.parquet is the one file larger than a
/// frame), and in analyze.
#[test]
fn a_failed_write_names_the_file_and_resumes_to_the_same_bytes() {
    let r = Reference::new();
    let frame = r.frames.len() / (CYCLES as usize + 1);
    for (blocks, expect) in [
        (1, "parts/frames-000000.parquet"),
        (3 * frame / 512, "frames.parquet"),
    ] {
        let dir = r.trial_dir(&format!("limit-{blocks}"));
        let context = format!("run with a file size limit of {blocks} blocks");
        let o = with_size_limit(&run_args(&r.scene, &dir), blocks);
        let named = named_file(&o, &dir, "File too large", &context);
        assert_eq!(named, Path::new(expect), "{context}: {}", text(&o.stderr));
        r.check_stopped_run(&dir, &context);
        complete(&run_args(&r.scene, &dir), &[]);
        r.check_finished_run(&dir, &context);
    }
    let dir = r.trial_dir("limit-analyze");
    copy_dir(&r.run, &dir);
    let o = with_size_limit(&analyze_args(&dir), 1);
    let named = named_file(&o, &dir, "File too large", "analyze with a size limit");
    assert_eq!(named, Path::new("analysis/volume.parquet"));
    r.check_stopped_analysis(&dir, "analyze with a size limit");
    complete(&analyze_args(&dir), &[]);
    r.check_finished_analysis(&dir, "analyze with a size limit");
}

/// A tmpfs of a given size, unmounted when dropped (also when a check
/// panics).
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path, kib: u64) -> Result<Tmpfs, String> {
        std::fs::create_dir_all(dir).unwrap();
        let o = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "tmpfs"])
            .arg(dir)
            .output()
            .map_err(|e| format!("mount: {e}"))?;
        if o.status.success() {
            Ok(Tmpfs(dir.to_path_buf()))
        } else {
            Err(text(&o.stderr).trim().to_string())
        }
    }

    fn resize(&self, kib: u64) {
        let o = Command::new("mount")
            .args(["-o", &format!("remount,size={kib}k")])
            .arg(&self.0)
            .output()
            .unwrap();
        assert!(o.status.success(), "remount: {}", text(&o.stderr));
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

/// Mounts a tmpfs, or says loudly why not. Mounting needs root, which CI
/// has on this kind of machine: there (CI set) a refusal is a failure; on
/// a developer's machine without root the test is skipped, loudly, and
/// `a_failed_write_names_the_file_and_resumes_to_the_same_bytes` still
/// covers failing writes.
fn mount_or_skip(dir: &Path, kib: u64) -> Option<Tmpfs> {
    match Tmpfs::mount(dir, kib) {
        Ok(t) => Some(t),
        Err(e) => {
            eprintln!(
                "\n*** FULL-DISK TEST SKIPPED: cannot mount a tmpfs ({e}); it needs root. ***\n"
            );
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set, so the full-disk test must run, but a tmpfs cannot be mounted: {e}"
            );
            None
        }
    }
}

/// Space a folder takes on a tmpfs: whole pages per file.
fn tmpfs_kib(dir: &Path) -> u64 {
    files(dir)
        .iter()
        .map(|f| std::fs::metadata(dir.join(f)).unwrap().len().div_ceil(4096) * 4)
        .sum()
}

/// `powder run` into tmpfs of step, 2 step, ... KiB until it fits; then
/// `powder analyze` with step, 2 step, ... KiB free. Each failure must be a
/// one-line error naming the file, leave the folder consistent, and after
/// the tmpfs is enlarged the same command must finish with the same bytes.
fn full_disk(run_step: u64, analyze_step: u64) {
    let r = Reference::new();
    let mounts = tempfile::tempdir().unwrap(); // dropped (and emptied) before r
    let big = 256 * 1024;
    let mut failed = Vec::new();
    let mut kib = run_step;
    loop {
        let m = mounts.path().join(format!("run-{kib}k"));
        let Some(fs) = mount_or_skip(&m, kib) else {
            return;
        };
        let dir = m.join("run");
        let context = format!("run on a full {kib} KiB disk");
        let o = Command::new(bin())
            .args(run_args(&r.scene, &dir))
            .output()
            .unwrap();
        if o.status.success() {
            r.check_finished_run(&dir, &context);
            break;
        }
        let named = named_file(&o, &dir, "No space left on device", &context);
        r.check_stopped_run(&dir, &context);
        fs.resize(big);
        complete(&run_args(&r.scene, &dir), &[]);
        r.check_finished_run(&dir, &context);
        failed.push(format!("{kib}k:{}", named.display()));
        kib += run_step;
        assert!(kib < big, "the run never fitted");
    }
    let base = tmpfs_kib(&r.run) + 8;
    let mut extra = analyze_step;
    loop {
        let m = mounts.path().join(format!("analyze-{extra}k"));
        let Some(fs) = mount_or_skip(&m, base + extra) else {
            return;
        };
        let dir = m.join("run");
        copy_dir(&r.run, &dir);
        let context = format!("analyze with {extra} KiB free");
        let o = Command::new(bin())
            .args(analyze_args(&dir))
            .output()
            .unwrap();
        if o.status.success() {
            r.check_finished_analysis(&dir, &context);
            break;
        }
        let named = named_file(&o, &dir, "No space left on device", &context);
        r.check_stopped_analysis(&dir, &context);
        fs.resize(big);
        complete(&analyze_args(&dir), &[]);
        r.check_finished_analysis(&dir, &context);
        failed.push(format!("+{extra}k:{}", named.display()));
        extra += analyze_step;
        assert!(extra < big, "the analysis never fitted");
    }
    eprintln!(
        "full disk: {} failed writes, each resumed to the same bytes: {}",
        failed.len(),
        failed.join(" ")
    );
    assert!(
        failed.iter().any(|f| !f.starts_with('+')) && failed.iter().any(|f| f.starts_with('+')),
        "the smallest disks must fail both commands"
    );
}

#[test]
fn a_full_disk_names_the_file_and_resumes_to_the_same_bytes() {
    full_disk(64, 48);
}

#[test]
#[ignore = "long: a finer sweep of disk sizes (just crash-test)"]
fn a_full_disk_at_every_size_resumes_to_the_same_bytes() {
    full_disk(8, 8);
}
