//! The campaign's harness: the real files every target starts from, the
//! proptest configuration, and the guard that turns a panic, a hang or a
//! malformed error into a failed case.

use proptest::test_runner::{Config, RngSeed, TestCaseError};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Duration;

/// The seed of the case generator in the default run, so that CI runs the
/// same cases every time (`POWDER_PROPTEST_SEED` explores others).
const SEED: u64 = 1;

/// No input may keep powder busy for longer than this.
pub const HANG: Duration = Duration::from_secs(10);

/// Cases per target: `PROPTEST_CASES`, or `default` (small, for the default
/// test suite; `just fuzz` sets 100000).
pub fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The proptest configuration of a target: fixed seed, no persistence
/// files, a bounded shrink (a hanging case must not shrink for hours).
/// `share` divides `PROPTEST_CASES` for the slow targets (subprocesses).
pub fn config(default_cases: u32, share: u32) -> Config {
    let cases = match std::env::var("PROPTEST_CASES") {
        Ok(_) => (cases(default_cases) / share).max(1),
        Err(_) => default_cases,
    };
    Config {
        cases,
        rng_seed: RngSeed::Fixed(
            std::env::var("POWDER_PROPTEST_SEED")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(SEED),
        ),
        failure_persistence: None,
        max_shrink_iters: 256,
        max_shrink_time: 120_000,
        ..Config::default()
    }
}

/// The scene of the fixture run: deep enough for a bulk slab (z0 about 12),
/// every cycle stored, so that every analysis pass has something to do.
pub const SCENE: &str = "[system]\nn = 220\nbox = 4.0\nseed = 3\n\
    [[stage]]\nname = \"shake\"\neps = 0.3\ncycles = 3\n";

/// Real files written by the code, which the targets spoil.
pub struct Fixtures {
    /// A deposit's frame file (one frame, 220 spheres, L = 4).
    pub deposit: PathBuf,
    /// The scene file of the fixture run.
    pub scene: PathBuf,
    /// A complete run folder with every analysis table.
    pub run: PathBuf,
    /// A run folder interrupted after cycle 2 of 3: manifest (running),
    /// checkpoint and the per-cycle parts.
    pub running: PathBuf,
}

/// Where the campaign keeps files: the target folder's scratch space.
pub fn tmp_root() -> PathBuf {
    PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
}

/// A fresh scratch folder for one case, removed when dropped.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir_in(tmp_root()).expect("a scratch folder")
}

/// The fixtures, made once per test process.
pub fn fixtures() -> &'static Fixtures {
    static F: OnceLock<Fixtures> = OnceLock::new();
    F.get_or_init(make_fixtures)
}

fn make_fixtures() -> Fixtures {
    use runner::store;
    let root = tmp_root().join(format!("fuzz-fixtures-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    // A deposit, written as `powder deposit` writes it.
    let params = shake_sim::DepositParams {
        n: 220,
        box_length: 4.0,
        seed: 5,
    };
    let p = shake_sim::deposit(&params, |_| {}).unwrap();
    let deposit = root.join("deposit.parquet");
    let md = store::frame_metadata(
        "deposit-n220-L4-seed5",
        4.0,
        r#"{"kind":"deposit","n":220,"box_length":4.0,"seed":5}"#,
        false,
    );
    store::write_table_atomic(
        &deposit,
        store::frame_schema(false),
        &[store::frame_batch("deposit-n220-L4-seed5", 0, &p)],
        &md,
    )
    .unwrap();
    // A complete run and its analysis.
    let scene = root.join("fuzz.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let run = root.join("run");
    runner::commands::run::run(&runner::commands::run::Args {
        scene: scene.clone(),
        out: Some(run.clone()),
        threads: None,
    })
    .unwrap();
    runner::commands::analyze::run(&runner::commands::analyze::Args {
        run_dir: run.clone(),
        passes: vec![],
        force: false,
        from_cycle: None,
        threads: None,
    })
    .unwrap();
    // The same run as if killed after cycle 2: its manifest says running,
    // its checkpoint holds cycle 2.
    let running = root.join("running");
    std::fs::create_dir_all(running.join("parts")).unwrap();
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("manifest.json")).unwrap()).unwrap();
    m["status"] = "running".into();
    m["cycles_done"] = 2.into();
    std::fs::write(running.join("manifest.json"), m.to_string()).unwrap();
    let frames = store::read_frames(&run.join("frames.parquet")).unwrap();
    let (rid, c, p) = frames.frames.iter().find(|f| f.1 == 2).unwrap();
    let md: Vec<(String, String)> = frames
        .metadata
        .iter()
        .filter(|(k, _)| k.starts_with("powder."))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    store::write_table_atomic(
        &running.join("checkpoint.parquet"),
        store::frame_schema(false),
        &[store::frame_batch(rid, *c, p)],
        &md,
    )
    .unwrap();
    // Its per-cycle parts up to cycle 2, as the run left them.
    let kind = |k: &str| -> Vec<(String, String)> {
        md.iter()
            .map(|(key, v)| match key.as_str() {
                "powder.kind" => (key.clone(), k.to_string()),
                _ => (key.clone(), v.clone()),
            })
            .collect()
    };
    for (rid, c, p) in frames.frames.iter().filter(|f| f.1 <= 2) {
        let path = running.join(format!("parts/frames-{c:06}.parquet"));
        let b = store::frame_batch(rid, *c, p);
        store::write_table(&path, b.schema(), &[b], &kind("frames"), false).unwrap();
    }
    for table in ["cycles", "timings"] {
        let (_, batches) = store::read_table(&run.join(format!("{table}.parquet"))).unwrap();
        let all = arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap();
        let cycles = all
            .column_by_name("cycle")
            .unwrap()
            .as_any()
            .downcast_ref::<arrow::array::UInt64Array>()
            .unwrap()
            .clone();
        for (row, c) in cycles.values().iter().enumerate().filter(|r| *r.1 <= 2) {
            let path = running.join(format!("parts/{table}-{c:06}.parquet"));
            let b = all.slice(row, 1);
            store::write_table(&path, b.schema(), &[b], &kind(table), false).unwrap();
        }
    }
    Fixtures {
        deposit,
        scene,
        run,
        running,
    }
}

/// Copies a folder tree (the fixtures are small).
pub fn copy_dir(src: &Path, dst: &Path) {
    std::fs::create_dir_all(dst).unwrap();
    for e in std::fs::read_dir(src).unwrap() {
        let e = e.unwrap();
        let to = dst.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to);
        } else {
            std::fs::copy(e.path(), &to).unwrap();
        }
    }
}

/// Runs `f` on its own thread: a panic or a run past [`HANG`] fails the
/// case; otherwise its result, with an error as the one line the binary
/// would print (the context chain joined by ": ").
pub fn guarded<T: Send + 'static>(
    f: impl FnOnce() -> anyhow::Result<T> + Send + 'static,
) -> Result<Result<T, String>, TestCaseError> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(HANG) {
        Ok(Ok(r)) => Ok(r.map_err(|e| format!("{e:#}"))),
        Ok(Err(payload)) => {
            let msg = payload
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_default();
            Err(TestCaseError::fail(format!("panic: {msg}")))
        }
        Err(_) => Err(TestCaseError::fail(format!(
            "hang: still running after {HANG:?}"
        ))),
    }
}

/// An error is one line that names one of `names` (the file read, or its
/// folder).
pub fn one_line_naming(err: &str, names: &[&Path]) -> Result<(), TestCaseError> {
    if err.contains('\n') || err.contains('\r') {
        return Err(TestCaseError::fail(format!(
            "error of several lines: {err:?}"
        )));
    }
    if !names.iter().any(|n| err.contains(&n.display().to_string())) {
        return Err(TestCaseError::fail(format!(
            "error names none of {names:?}: {err}"
        )));
    }
    Ok(())
}

/// Every file under `dir`, recursively, relative to it.
pub fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// No temporary file is left behind.
pub fn no_temp_files(dir: &Path) -> Result<(), TestCaseError> {
    let left: Vec<PathBuf> = files_under(dir)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp"))
        .collect();
    if left.is_empty() {
        Ok(())
    } else {
        Err(TestCaseError::fail(format!(
            "temporary files left: {left:?}"
        )))
    }
}
