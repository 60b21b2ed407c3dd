//! Test hook: deterministic crash points on the write side.
//!
//! The crash tests (`tests/crash_points.rs`) need to stop the program at
//! exact moments of its writes (a temporary file created but empty, written
//! but not renamed, renamed but its folder not synced, ...), which random
//! kills rarely hit. Every such moment calls [`point`] with a label of the
//! form `<file>.<step>`, e.g. `part/frames.temp-written`, `checkpoint.renamed`,
//! `analysis/holes.synced`, `run.parts-removed`.
//!
//! Environment variables, read once:
//!
//! - `POWDER_CRASH_AT=<label>:<k>` aborts the process (`std::process::abort`,
//!   as abrupt as SIGKILL for the files: no destructor, no flush) at the k-th
//!   hit (from 1) of that label.
//! - `POWDER_FAIL_AT=<label>:<k>` makes that step of a write fail instead
//!   (an I/O error, as a full disk would give), to check that every write
//!   that fails is reported and leaves the run resumable.
//! - `POWDER_CRASH_LOG=<file>` appends every label hit, one per line, so a
//!   test can list the crash points of an uninterrupted run.
//!
//! With neither set, a point costs one load of a `OnceLock`; nothing of this
//! changes what is written.

use std::collections::HashMap;
use std::io::Write;
use std::path::Path;
use std::sync::{Mutex, OnceLock};

struct Hook {
    target: Option<(String, u64)>,
    fail: Option<(String, u64)>,
    log: Option<std::fs::File>,
    hits: HashMap<String, u64>,
}

fn hook() -> Option<&'static Mutex<Hook>> {
    static HOOK: OnceLock<Option<Mutex<Hook>>> = OnceLock::new();
    HOOK.get_or_init(|| {
        let target = label_count("POWDER_CRASH_AT");
        let fail = label_count("POWDER_FAIL_AT");
        let log = std::env::var_os("POWDER_CRASH_LOG").map(|p| {
            std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p)
                .unwrap_or_else(|e| {
                    eprintln!("error: POWDER_CRASH_LOG: cannot open {p:?}: {e}");
                    std::process::exit(2)
                })
        });
        (target.is_some() || fail.is_some() || log.is_some()).then(|| {
            Mutex::new(Hook {
                target,
                fail,
                log,
                hits: HashMap::new(),
            })
        })
    })
    .as_ref()
}

/// `<label>:<k>` from the environment variable `var`.
fn label_count(var: &str) -> Option<(String, u64)> {
    let s = std::env::var(var).ok()?;
    // A malformed value is a mistake in a test: say so, do not ignore it.
    let parsed = s
        .rsplit_once(':')
        .and_then(|(l, k)| Some((l.to_string(), k.parse::<u64>().ok()?)));
    if parsed.is_none() {
        eprintln!("error: {var}=`{s}` is not <label>:<k>");
        std::process::exit(2)
    }
    parsed
}

/// Whether any crash point is armed (tests only; false in normal use).
pub fn armed() -> bool {
    hook().is_some()
}

/// A named crash point: logs it, aborts if it is the `POWDER_CRASH_AT`
/// hit, fails if it is the `POWDER_FAIL_AT` hit.
pub fn point(label: &str) -> std::io::Result<()> {
    let Some(h) = hook() else { return Ok(()) };
    let mut h = h.lock().unwrap_or_else(|e| e.into_inner());
    let n = {
        let n = h.hits.entry(label.to_string()).or_insert(0);
        *n += 1;
        *n
    };
    if let Some(f) = &mut h.log {
        // Written before aborting, so the log also shows where a crash was.
        let _ = writeln!(f, "{label}");
    }
    let is = |t: &Option<(String, u64)>| t.as_ref().is_some_and(|(l, k)| l == label && *k == n);
    if is(&h.target) {
        std::process::abort();
    }
    if is(&h.fail) {
        return Err(std::io::Error::other(format!(
            "injected failure at {label}:{n} (POWDER_FAIL_AT)"
        )));
    }
    Ok(())
}

/// A crash point of a write to `path`: the label is the file's class
/// ([`file_class`]) and `step`.
pub fn file_point(path: &Path, step: &str) -> std::io::Result<()> {
    if !armed() {
        return Ok(());
    }
    point(&format!("{}.{step}", file_class(path)))
}

/// The class of a file for crash labels: its name without extension and
/// cycle number, prefixed by its folder when that is `parts` or `analysis`
/// (`parts/frames-000003.parquet` -> `part/frames`,
/// `analysis/holes.parquet` -> `analysis/holes`, `manifest.json` ->
/// `manifest`).
pub fn file_class(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = stem.trim_end_matches(|c: char| c.is_ascii_digit() || c == '-');
    match path
        .parent()
        .and_then(|p| p.file_name())
        .and_then(|s| s.to_str())
    {
        Some("parts") => format!("part/{stem}"),
        Some("analysis") => format!("analysis/{stem}"),
        _ => stem.to_string(),
    }
}
