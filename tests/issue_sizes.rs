//! Sizes that validation accepts must run or be refused before any work.
//! Before the fix, `box = 1e300` panicked in the cell grid, a box of 1e5
//! aborted on a 40 GB allocation (the grid is L^2 columns), and
//! `deposit --n 4000000000` aborted on a 96 GB one. Each now ends with one
//! line that says what the bed would need, exit status 1, and no output.

use std::process::{Command, Output};

fn powder(args: &[&str], dir: &std::path::Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("powder runs")
}

/// One line on stderr, starting `error: `, exit status 1, nothing written.
fn refused(out: &Output, dir: &std::path::Path, must_say: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "stderr: {err}");
    assert!(err.starts_with("error: "), "{err}");
    for w in must_say {
        assert!(err.contains(w), "missing `{w}` in: {err}");
    }
    assert!(
        !err.contains("internal error") && !err.contains("panicked"),
        "{err}"
    );
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| !n.ends_with(".toml"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn huge_boxes_in_a_scene_are_refused_with_what_they_need() {
    for (bx, says) in [
        ("1e300", vec!["big.toml: system", "box = 1.000e300"]),
        (
            "100000",
            vec!["big.toml: system", "box = 100000", "columns"],
        ),
        ("5000", vec!["big.toml: system", "box = 5000", "GiB"]),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let scene = format!("[system]\nn = 100\nbox = {bx}\n[[stage]]\neps = 0.5\ncycles = 3\n");
        std::fs::write(dir.path().join("big.toml"), scene).unwrap();
        let out = powder(&["run", "big.toml", "--out", "run"], dir.path());
        refused(&out, dir.path(), &says);
    }
}

#[test]
fn four_billion_spheres_are_refused_before_the_deposit() {
    let dir = tempfile::tempdir().unwrap();
    let out = powder(
        &[
            "deposit",
            "--n",
            "4000000000",
            "--box",
            "8",
            "--out",
            "d.parquet",
        ],
        dir.path(),
    );
    refused(&out, dir.path(), &["--n and --box", "n = 4000000000"]);
}

/// A thin bed in a wide box is legitimate: 200 spheres in L = 300 (90,000
/// columns, one layer of spheres) deposits and verifies.
#[test]
fn a_thin_bed_in_a_wide_box_runs() {
    let dir = tempfile::tempdir().unwrap();
    let out = powder(
        &[
            "deposit",
            "--n",
            "200",
            "--box",
            "300",
            "--out",
            "d.parquet",
        ],
        dir.path(),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = powder(&["verify", "d.parquet"], dir.path());
    assert!(v.status.success(), "{}", String::from_utf8_lossy(&v.stderr));
}
