//! `powder export --format vtk` and `powder report compaction` from the
//! command line: the files they write, and one-line errors for hostile
//! input. (The VTK files' arrays are compared with the Parquet tables by
//! VTK's own reader in tests/vtk_check.sh, which CI runs.)

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn powder(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .output()
        .unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn assert_one_line_error(o: &Output, needle: &str) {
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    assert!(e.contains(needle), "`{needle}` not named in: {e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// A small run of `cycles` cycles (`n` spheres, L = 4, eps = 0.3, the
/// literal Monte Carlo) in `dir`, with `stages` stages.
fn small_run(dir: &Path, n: u32, cycles: u32, stages: u32) -> PathBuf {
    let mut scene =
        format!("[system]\nn = {n}\nbox = 4.0\nseed = 3\n\n[initial]\nkind = \"deposit\"\n");
    for s in 0..stages {
        scene.push_str(&format!(
            "\n[[stage]]\nname = \"s{s}\"\neps = 0.3\ncycles = {cycles}\nd = 0.01\ne = 0.01\n"
        ));
    }
    let path = dir.join("small.toml");
    std::fs::write(&path, scene).unwrap();
    let run = dir.join("run");
    let o = powder(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    run
}

#[test]
fn vtk_export_writes_a_file_set_per_frame_and_the_collections() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), 100, 6, 1);
    let out = dir.path().join("vtk");
    let o = powder(&[
        "export",
        run.to_str().unwrap(),
        "--format",
        "vtk",
        "--cycles",
        "2..4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want = vec!["box.vtp".to_string()];
    for kind in ["contacts", "spheres", "supports"] {
        want.push(format!("{kind}.pvd"));
        for c in 2..=4 {
            want.push(format!("{kind}_{c:06}.vtp"));
        }
    }
    want.sort();
    assert_eq!(names, want);
    let spheres = std::fs::read_to_string(out.join("spheres_000003.vtp")).unwrap();
    assert!(
        spheres.starts_with("<VTKFile type=\"PolyData\""),
        "{}",
        &spheres[..80]
    );
    assert!(spheres.contains("NumberOfPoints=\"100\""));
    for array in [
        "radius",
        "id",
        "image",
        "coordination",
        "bulk",
        "size_class",
        "displacement",
        "bridge_id",
        "bridge_age",
        "bridge_age_known",
        "bridge_base",
    ] {
        assert!(spheres.contains(&format!("Name=\"{array}\"")), "{array}");
    }
    let pvd = std::fs::read_to_string(out.join("spheres.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet ").count(), 3);
    assert!(pvd.contains("timestep=\"2\"") && pvd.contains("file=\"spheres_000004.vtp\""));
}

#[test]
fn exports_refuse_a_cycle_range_outside_the_run_and_an_unknown_format() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), 100, 3, 1);
    let r = run.to_str().unwrap();
    assert_one_line_error(
        &powder(&["export", r, "--format", "vtk", "--cycles", "50..60"]),
        "outside the stored frames",
    );
    assert_one_line_error(
        &powder(&["export", r, "--format", "vtk", "--cycles", "5..2"]),
        "--cycles 5..2",
    );
    assert_one_line_error(
        &powder(&["export", r, "--format", "vtk", "--cycles", "two"]),
        "--cycles two",
    );
    let o = powder(&["export", r, "--format", "obj"]);
    assert!(!o.status.success());
    assert!(text(&o.stderr).contains("obj"), "{}", text(&o.stderr));
    // extxyz takes the range too.
    let out = dir.path().join("two.extxyz");
    let o = powder(&[
        "export",
        r,
        "--cycles",
        "..1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let t = std::fs::read_to_string(&out).unwrap();
    assert_eq!(t.matches("Lattice=").count(), 2);
}

#[test]
fn the_compaction_report_fits_a_run_and_refuses_a_short_one() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), 300, 25, 1);
    let r = run.to_str().unwrap();
    let o = powder(&["report", "compaction", r]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(
        out.contains("knight") && out.contains("stretched_exponential"),
        "{out}"
    );
    for f in [
        "compaction.parquet",
        "compaction_series.parquet",
        "compaction_decades.parquet",
        "figures/compaction.svg",
    ] {
        assert!(run.join(f).is_file(), "{f}");
    }
    // A bed of 300 spheres in L = 4 has a bulk; 25 cycles from t = 10 are
    // 16 points, too few for four parameters.
    assert_one_line_error(
        &powder(&["report", "compaction", r, "--from", "10"]),
        "too short",
    );
    assert_one_line_error(
        &powder(&["report", "compaction", r, "--stage", "nope"]),
        "no stage `nope`",
    );
    // 100 spheres have no bulk slab, so no phi.
    let shallow = tempfile::tempdir().unwrap();
    let run1 = small_run(shallow.path(), 100, 3, 1);
    assert_one_line_error(
        &powder(&["report", "compaction", run1.to_str().unwrap()]),
        "no cycle of the stage has a bulk phi",
    );
    let two = tempfile::tempdir().unwrap();
    let run2 = small_run(two.path(), 100, 3, 2);
    assert_one_line_error(
        &powder(&["report", "compaction", run2.to_str().unwrap()]),
        "choose the one to fit with --stage",
    );
    assert_one_line_error(
        &powder(&["report", "compaction", dir.path().to_str().unwrap()]),
        "neither a run folder",
    );
}

#[test]
fn plot_beside_needs_a_sweep_over_eps() {
    let dir = tempfile::tempdir().unwrap();
    let run = small_run(dir.path(), 100, 3, 2);
    let r = run.to_str().unwrap();
    // A run is not a dataset, and a dataset is not what gets the curve.
    assert_one_line_error(
        &powder(&["plot", r, "--beside", r]),
        "not a sweep's dataset",
    );
    let fake = dir.path().join("dataset");
    std::fs::create_dir_all(&fake).unwrap();
    std::fs::write(fake.join("sweep.toml"), "name = \"x\"\n").unwrap();
    assert_one_line_error(
        &powder(&["plot", fake.to_str().unwrap(), "--beside", r]),
        "is a dataset",
    );
}
