//! End-to-end tests of the `powder` binary and of the files it writes.

use runner::store;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn powder(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .output()
        .expect("powder runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn deposit_file(dir: &Path, name: &str, n: &str, l: &str, seed: &str) -> PathBuf {
    let out = dir.join(name);
    let o = powder(&[
        "deposit",
        "--n",
        n,
        "--box",
        l,
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "deposit failed: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    out
}

#[test]
fn deposit_writes_a_verified_measured_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.parquet");
    let o = powder(&[
        "deposit",
        "--n",
        "600",
        "--box",
        "6",
        "--seed",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    let s = text(&o.stdout);
    assert!(o.status.success(), "{s}{}", text(&o.stderr));
    for needle in [
        "0 overlaps",
        "0 unstable",
        "bulk volume fraction phi",
        "bulk coordination c",
        "width sigma^2",
    ] {
        assert!(s.contains(needle), "missing `{needle}` in:\n{s}");
    }
    let v = powder(&["verify", out.to_str().unwrap()]);
    assert!(v.status.success(), "{}", text(&v.stdout));
    // Nothing but the output is left in the folder (no temporary files).
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("d.parquet")]);
    let st = store::read_frames(&out).unwrap();
    assert_eq!(
        st.metadata.get("powder.schema_version").map(String::as_str),
        Some("1")
    );
    assert!(st.metadata["powder.params"].contains("\"seed\":4"));
    let (_, cycle, p) = &st.frames[0];
    assert_eq!((*cycle, p.len(), p.bbox.length()), (0, 600, 6.0));
}

#[test]
fn same_seed_gives_identical_bits_and_another_seed_does_not() {
    let dir = tempfile::tempdir().unwrap();
    let a = store::read_frames(&deposit_file(dir.path(), "a.parquet", "500", "5", "9")).unwrap();
    let b = store::read_frames(&deposit_file(dir.path(), "b.parquet", "500", "5", "9")).unwrap();
    let c = store::read_frames(&deposit_file(dir.path(), "c.parquet", "500", "5", "10")).unwrap();
    let bits = |s: &store::StoredFrames| -> Vec<u64> {
        s.frames[0]
            .2
            .pos
            .iter()
            .flat_map(|r| [r.x.to_bits(), r.y.to_bits(), r.z.to_bits()])
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.frames[0].2, b.frames[0].2, "supports and images too");
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn parquet_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let params = shake_sim::DepositParams {
        n: 400,
        box_length: 4.5,
        seed: 2,
    };
    let p = shake_sim::deposit(&params, |_| {}).unwrap();
    let path = dir.path().join("rt.parquet");
    let md = store::frame_metadata("rt", 4.5, "{}", false);
    store::write_table_atomic(
        &path,
        store::frame_schema(false),
        &[store::frame_batch("rt", 7, &p)],
        &md,
    )
    .unwrap();
    let back = store::read_frames(&path).unwrap();
    assert_eq!(back.frames.len(), 1);
    assert_eq!(back.frames[0].1, 7);
    assert_eq!(
        back.frames[0].2, p,
        "positions, images and supports come back bit for bit"
    );
}

/// Rewrites a stored deposit after `edit`, keeping its metadata.
fn tamper(src: &Path, dst: &Path, edit: impl FnOnce(&mut packing_core::Packing)) {
    let st = store::read_frames(src).unwrap();
    let (run, cycle, mut p) = st.frames.into_iter().next().unwrap();
    edit(&mut p);
    let md: Vec<(String, String)> = st
        .metadata
        .into_iter()
        .filter(|(k, _)| k.starts_with("powder."))
        .collect();
    store::write_table_atomic(
        dst,
        store::frame_schema(false),
        &[store::frame_batch(&run, cycle, &p)],
        &md,
    )
    .unwrap();
}

#[test]
fn verify_catches_a_sphere_moved_into_an_overlap() {
    let dir = tempfile::tempdir().unwrap();
    let src = deposit_file(dir.path(), "ok.parquet", "400", "5", "1");
    let bad = dir.path().join("overlap.parquet");
    tamper(&src, &bad, |p| {
        // Move sphere 200 halfway towards one of its supports.
        let j = p.support[200].spheres()[0].index();
        let d = p.bbox.separation(&p.pos[200], &p.pos[j]);
        let r = p.pos[200] + d * 0.3;
        p.pos[200] = r;
    });
    let o = powder(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    assert!(
        text(&o.stdout).contains("overlap: spheres"),
        "{}",
        text(&o.stdout)
    );
    assert!(
        text(&o.stderr).contains("overlap.parquet"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn verify_catches_a_sphere_lifted_by_a_tenth() {
    let dir = tempfile::tempdir().unwrap();
    let src = deposit_file(dir.path(), "ok.parquet", "400", "5", "1");
    let bad = dir.path().join("lifted.parquet");
    // The top sphere: nothing rests on it, so lifting it only unsupports it.
    tamper(&src, &bad, |p| {
        let top = (0..p.len())
            .max_by(|&a, &b| p.pos[a].z.total_cmp(&p.pos[b].z))
            .unwrap();
        p.pos[top].z += 0.1;
    });
    let o = powder(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    assert!(
        text(&o.stdout).contains("unstable: sphere"),
        "{}",
        text(&o.stdout)
    );
}

/// Bad input: one line on stderr naming the field or file, non-zero exit.
fn assert_one_line_error(o: &Output, needle: &str) {
    assert!(!o.status.success());
    let e = text(&o.stderr);
    assert_eq!(e.trim_end().lines().count(), 1, "not one line: {e}");
    assert!(e.contains(needle), "`{needle}` not named in: {e}");
    assert!(!e.contains("panicked") && !e.contains("backtrace"), "{e}");
}

#[test]
fn bad_arguments_get_one_line_errors() {
    assert_one_line_error(&powder(&["deposit", "--n", "0"]), "--n");
    assert_one_line_error(&powder(&["deposit", "--n", "-5"]), "--n");
    assert_one_line_error(&powder(&["deposit", "--n", "many"]), "--n");
    assert_one_line_error(&powder(&["deposit", "--box", "2.5"]), "--box");
    assert_one_line_error(&powder(&["deposit", "--box", "-8"]), "--box");
    assert_one_line_error(&powder(&["deposit", "--box", "nan"]), "--box");
    assert_one_line_error(&powder(&["deposit", "--seed", "x"]), "--seed");
}

#[test]
fn bad_files_get_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.parquet");
    assert_one_line_error(
        &powder(&["verify", missing.to_str().unwrap()]),
        "missing.parquet",
    );
    let junk = dir.path().join("junk.parquet");
    std::fs::write(&junk, b"PAR1 this is not parquet").unwrap();
    assert_one_line_error(&powder(&["verify", junk.to_str().unwrap()]), "junk.parquet");
    // A truncated file of ours.
    let good = deposit_file(dir.path(), "good.parquet", "200", "4", "1");
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.path().join("cut.parquet");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert_one_line_error(&powder(&["verify", cut.to_str().unwrap()]), "cut.parquet");
    // A valid Parquet file that is not ours.
    let foreign = dir.path().join("foreign.parquet");
    let st = store::read_frames(&good).unwrap();
    let b = store::frame_batch("x", 0, &st.frames[0].2);
    store::write_table_atomic(&foreign, store::frame_schema(false), &[b], &[]).unwrap();
    assert_one_line_error(
        &powder(&["verify", foreign.to_str().unwrap()]),
        "not a powder file",
    );
    assert_one_line_error(
        &powder(&["export", foreign.to_str().unwrap()]),
        "foreign.parquet",
    );
}

#[test]
fn export_writes_extended_xyz_for_ovito() {
    let dir = tempfile::tempdir().unwrap();
    let f = deposit_file(dir.path(), "e.parquet", "100", "4", "1");
    let out = dir.path().join("e.xyz");
    let o = powder(&[
        "export",
        f.to_str().unwrap(),
        "--format",
        "extxyz",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let t = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(lines.len(), 102);
    assert_eq!(lines[0], "100");
    assert!(
        lines[1].starts_with("Lattice=\"4.0 0.0 0.0 0.0 4.0 0.0 0.0 0.0 "),
        "{}",
        lines[1]
    );
    assert!(
        lines[1].contains("pbc=\"T T F\"")
            && lines[1].contains("radius:R:1")
            && lines[1].contains("id:I:1")
    );
    let cols: Vec<&str> = lines[2].split_whitespace().collect();
    assert_eq!((cols.len(), cols[4], cols[5]), (6, "0.5", "0"));
    // A write that fails (as on a full disk) names the output, leaves no
    // temporary file and keeps the file that was there.
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args([
            "export",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("POWDER_FAIL_AT", "e.temp-written:1")
        .output()
        .unwrap();
    assert_one_line_error(&o, &format!("cannot write {}", out.display()));
    let left: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    assert_eq!(std::fs::read_to_string(&out).unwrap(), t);
}

const SMALL_SCENE: &str = r#"
[system]
n = 300
box = 5.0
seed = 4

[[stage]]
name = "a"
eps = 0.3
cycles = 8

[[stage]]
name = "b"
eps = 0.1
cycles = 8
monte_carlo = false

[output]
store_every = 2
store_pairs = false
"#;

fn scene_in(dir: &Path) -> PathBuf {
    let p = dir.join("small.toml");
    std::fs::write(&p, SMALL_SCENE).unwrap();
    p
}

fn run_to_end(scene: &Path, out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = powder(&args);
    assert!(
        o.status.success(),
        "run failed: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    o
}

fn tables(dir: &Path) -> Vec<Vec<u8>> {
    ["frames.parquet", "cycles.parquet"]
        .iter()
        .map(|t| std::fs::read(dir.join(t)).unwrap())
        .collect()
}

#[test]
fn a_run_stores_frames_and_cycles_and_prints_its_table() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    let out = dir.path().join("run");
    let o = run_to_end(&scene, &out, &[]);
    let s = text(&o.stdout);
    assert!(
        s.contains("phi_bulk") && s.contains("c_bulk") && s.contains("steady over"),
        "{s}"
    );
    let frames = store::read_frames(&out.join("frames.parquet")).unwrap();
    let cycles: Vec<u64> = frames.frames.iter().map(|f| f.1).collect();
    assert_eq!(
        cycles,
        vec![0, 2, 4, 6, 8, 10, 12, 14, 16],
        "every 2nd cycle and the initial one (store_pairs = false)"
    );
    for (_, c, p) in &frames.frames {
        let rep = packing_core::check::check_packing(p);
        assert!(rep.is_ok(), "cycle {c}: {rep:?}");
        if *c > 0 {
            assert!(p.mutual_support_pairs() > 0, "cycle {c} has bridges");
        } else {
            assert_eq!(p.mutual_support_pairs(), 0, "the deposit has no bridges");
        }
    }
    let (md, batches) = store::read_table(&out.join("cycles.parquet")).unwrap();
    assert_eq!(md["powder.kind"], "cycles");
    assert_eq!(batches.iter().map(|b| b.num_rows()).sum::<usize>(), 17);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["status"], "complete");
    assert_eq!(manifest["cycles_done"], 16);
    assert!(!out.join("parts").exists() && !out.join("checkpoint.parquet").exists());
    // Again: nothing to do, same table.
    let again = run_to_end(&scene, &out, &[]);
    assert!(text(&again.stderr).contains("already complete"));
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    let (a, b) = (dir.path().join("t1"), dir.path().join("t2"));
    run_to_end(&scene, &a, &["--threads", "1"]);
    run_to_end(&scene, &b, &["--threads", "2"]);
    assert!(
        tables(&a) == tables(&b),
        "frames.parquet and cycles.parquet differ between 1 and 2 threads"
    );
}

#[test]
fn kill_and_resume_is_bit_identical_to_an_uninterrupted_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    let whole = dir.path().join("whole");
    run_to_end(&scene, &whole, &[]);
    let cut = dir.path().join("cut");
    let mut child = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            cut.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    loop {
        let done = std::fs::read_to_string(cut.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|m| m["cycles_done"].as_u64())
            .unwrap_or(0);
        if done >= 3 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(t0.elapsed().as_secs() < 120, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(cut.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "running", "killed mid-run");
    assert!(
        !cut.join("frames.parquet").exists(),
        "no complete-looking table before the end"
    );
    let o = run_to_end(&scene, &cut, &[]);
    assert!(
        text(&o.stderr).contains("resuming after cycle"),
        "{}",
        text(&o.stderr)
    );
    assert!(
        tables(&whole) == tables(&cut),
        "the resumed run differs from the uninterrupted one"
    );
}

#[test]
fn bad_scenes_get_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, body: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, body).unwrap();
        p
    };
    let unknown = write(
        "unknown.toml",
        &SMALL_SCENE.replace("seed = 4", "seed = 4\nspeed = 3"),
    );
    assert_one_line_error(&powder(&["run", unknown.to_str().unwrap()]), "speed");
    let neg = write("neg.toml", &SMALL_SCENE.replace("eps = 0.3", "eps = -0.3"));
    assert_one_line_error(&powder(&["run", neg.to_str().unwrap()]), "stage[0].eps");
    let missing = dir.path().join("nope.toml");
    assert_one_line_error(&powder(&["run", missing.to_str().unwrap()]), "nope.toml");
    let absent = dir.path().join("absent.parquet");
    let from = write(
        "from.toml",
        &SMALL_SCENE.replace(
            "seed = 4\n",
            &format!(
                "seed = 4\n[initial]\nkind = \"file\"\npath = {:?}\n",
                absent.display().to_string()
            ),
        ),
    );
    assert_one_line_error(
        &powder(&["run", from.to_str().unwrap()]),
        &format!("initial.path: {}", absent.display()),
    );
    // A run folder holding another scene is not overwritten.
    let scene = scene_in(dir.path());
    let out = dir.path().join("r");
    run_to_end(&scene, &out, &[]);
    let other = write(
        "small.toml",
        &SMALL_SCENE.replace("cycles = 8\n\n[[stage]]", "cycles = 9\n\n[[stage]]"),
    );
    assert_one_line_error(
        &powder(&[
            "run",
            other.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]),
        "different scene",
    );
}

#[test]
fn a_scene_can_start_from_a_stored_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let start = deposit_file(dir.path(), "start.parquet", "300", "5", "4");
    let body = |n: u32| {
        format!(
            "[system]\nn = {n}\nbox = 5.0\nseed = 4\n[initial]\nkind = \"file\"\npath = \"{}\"\n[[stage]]\neps = 0.2\ncycles = 2\n",
            start.display()
        )
    };
    let scene = dir.path().join("from-file.toml");
    std::fs::write(&scene, body(300)).unwrap();
    let out = dir.path().join("run");
    run_to_end(&scene, &out, &[]);
    let frames = store::read_frames(&out.join("frames.parquet")).unwrap();
    let first = store::read_frames(&start).unwrap();
    assert_eq!(
        frames.frames[0].2, first.frames[0].2,
        "cycle 0 is the stored configuration"
    );
    // The same scene from a deposit of the same seed gives the same run.
    let dep = dir.path().join("from-deposit.toml");
    std::fs::write(
        &dep,
        "[system]\nn = 300\nbox = 5.0\nseed = 4\n[[stage]]\neps = 0.2\ncycles = 2\n",
    )
    .unwrap();
    let out2 = dir.path().join("run2");
    run_to_end(&dep, &out2, &[]);
    let f2 = store::read_frames(&out2.join("frames.parquet")).unwrap();
    assert_eq!(frames.frames.last().unwrap().2, f2.frames.last().unwrap().2);
    // A file that does not match the system is refused, naming the field.
    std::fs::write(&scene, body(301)).unwrap();
    assert_one_line_error(
        &powder(&[
            "run",
            scene.to_str().unwrap(),
            "--out",
            dir.path().join("bad").to_str().unwrap(),
        ]),
        "system.n",
    );
}

/// Every scene shipped in pipelines/ parses and validates.
#[test]
fn shipped_scenes_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines");
    let mut names = Vec::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let s = runner::scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
            names.push((s.name.clone(), s.n, s.total_cycles()));
        }
    }
    names.sort();
    assert!(names.contains(&("quickstart".into(), 400, 30)), "{names:?}");
    for (paper, cycles) in [
        ("paper-eps0.05", 300),
        ("paper-eps0.5", 150),
        ("paper-literal-eps0.05", 150),
        ("paper-literal-eps0.5", 150),
        ("no-mc-eps0.5", 150),
    ] {
        assert!(
            names.contains(&(paper.into(), 1300, cycles)),
            "{paper} missing: {names:?}"
        );
    }
}

/// A scene that stores every cycle and is deep enough for a bulk slab.
const ANALYSIS_SCENE: &str = "[system]\nn = 400\nbox = 5.0\nseed = 2\n[initial]\nkind = \"deposit\"\n\
    [[stage]]\nname = \"shake\"\neps = 0.3\ncycles = 9\n";

fn analysis_run(dir: &Path, name: &str) -> PathBuf {
    let scene = dir.join(format!("{name}.toml"));
    std::fs::write(&scene, ANALYSIS_SCENE).unwrap();
    let out = dir.join(name);
    run_to_end(&scene, &out, &[]);
    out
}

fn analyze(run: &Path, extra: &[&str]) -> String {
    let mut args = vec!["analyze", run.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = powder(&args);
    assert!(
        o.status.success(),
        "analyze failed: {}{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    text(&o.stdout)
}

/// Every pass that measures a bed of unit spheres (the beds these tests
/// run), in running order, as the analysis crate lists them.
fn unit_passes() -> impl Iterator<Item = &'static analysis::Pass> {
    analysis::PASSES
        .iter()
        .copied()
        .filter(|p| p.beds.skips(true, false).is_none())
}

/// The names of [`unit_passes`].
fn passes() -> Vec<&'static str> {
    unit_passes().map(|p| p.name).collect()
}

/// Every table and the version of the pass that writes it.
fn table_versions() -> Vec<(String, u32)> {
    unit_passes()
        .flat_map(|p| {
            p.tables
                .iter()
                .map(move |t| (format!("{t}.parquet"), p.version))
        })
        .collect()
}

fn analysis_tables(run: &Path) -> Vec<(String, Vec<u8>)> {
    let mut t: Vec<(String, Vec<u8>)> = std::fs::read_dir(run.join("analysis"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    t.sort();
    t
}

#[test]
fn analyze_recomputes_only_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let run = analysis_run(dir.path(), "a");
    let first = analyze(&run, &[]);
    for p in passes() {
        assert!(
            first.contains(&format!("{p:<13} no {p}")) || first.contains(&format!("{p:<13} no ")),
            "{p} not computed: {first}"
        );
    }
    let tables = analysis_tables(&run);
    let mut expected = table_versions();
    expected.sort();
    assert_eq!(
        tables.iter().map(|t| t.0.clone()).collect::<Vec<_>>(),
        expected.iter().map(|t| t.0.clone()).collect::<Vec<_>>()
    );
    for ((name, _), (_, version)) in tables.iter().zip(&expected) {
        let (md, _) = store::read_table(&run.join("analysis").join(name)).unwrap();
        assert_eq!(md["powder.run_id"], "a-seed2", "{name}");
        assert_eq!(md["powder.pass_version"], version.to_string(), "{name}");
        assert!(md.contains_key("powder.params") && md.contains_key("powder.input"));
    }
    // Nothing changed: nothing done, and the files are untouched.
    let again = analyze(&run, &[]);
    assert!(again.contains("nothing to do"), "{again}");
    assert!(!again.contains("recomputed"), "{again}");
    assert!(analysis_tables(&run) == tables);
    // One pass forced: only it runs.
    let forced = analyze(&run, &["--pass", "holes", "--force"]);
    assert!(
        forced.contains("holes         forced: recomputed"),
        "{forced}"
    );
    assert_eq!(forced.matches("recomputed").count(), 1, "{forced}");
    // Another steady window: the passes that depend on it rerun, the
    // per-frame ones do not.
    let window = analyze(&run, &["--from-cycle", "2"]);
    for p in ["contacts", "pairs", "displacement", "steady"] {
        assert!(
            window.contains(&format!("{p:<13} parameters changed")),
            "{p}: {window}"
        );
    }
    for p in ["volume", "holes", "surface"] {
        assert!(
            window.contains(&format!("{p:<13} up to date")),
            "{p}: {window}"
        );
    }
    // Other input frames (another run's): everything reruns.
    let other = analysis_run(dir.path(), "b");
    std::fs::copy(other.join("frames.parquet"), run.join("frames.parquet")).unwrap();
    let changed = analyze(&run, &["--from-cycle", "2"]);
    for p in passes().iter().filter(|p| **p != "steady") {
        assert!(
            changed.contains(&format!("{p:<13} input changed")),
            "{p}: {changed}"
        );
    }
    assert!(changed.contains("steady        input changed"), "{changed}");
}

/// The numbers of a column of an analysis table of `run`.
fn analysis_column(run: &Path, table: &str, name: &str) -> Vec<f64> {
    let path = run.join("analysis").join(format!("{table}.parquet"));
    let (_, batches) = store::read_table(&path).unwrap();
    batches
        .iter()
        .flat_map(|b| store::numeric_values(&path, b, name).unwrap())
        .collect()
}

/// A run that stores every 3rd cycle of 9 and, by default, the cycle
/// before each: frames 0, 2, 3, 5, 6, 8, 9. Every pass runs: the
/// displacements over the consecutive pairs in the steady window, z(t) at
/// every lag between two stored cycles. Without the pairs, frames 0, 3, 6,
/// 9: the displacements say why they are skipped, z(t) has lags 3 and 6
/// only.
#[test]
fn analyze_uses_the_pairs_that_sparse_frames_store() {
    let dir = tempfile::tempdir().unwrap();
    let cycles_of = |run: &Path| -> Vec<u64> {
        let f = store::read_frames(&run.join("frames.parquet")).unwrap();
        f.frames.iter().map(|(_, c, _)| *c).collect()
    };
    // The analysis scene run with these output keys, in its own folder.
    let run_with = |name: &str, output: &str| -> PathBuf {
        let scene = dir.path().join(format!("{name}.toml"));
        std::fs::write(&scene, format!("{ANALYSIS_SCENE}[output]\n{output}")).unwrap();
        let run = dir.path().join(name);
        run_to_end(&scene, &run, &[]);
        run
    };
    let run = run_with("sparse", "store_every = 3\n");
    assert_eq!(cycles_of(&run), [0, 2, 3, 5, 6, 8, 9]);
    let s = analyze(&run, &["--from-cycle", "2"]);
    // No pass skipped for want of pairs (those of beds with sizes are
    // skipped for this bed of unit spheres, and those that follow every
    // cycle for these sparse frames, saying why).
    let of_sizes: Vec<&str> = analysis::PASSES
        .iter()
        .filter(|p| {
            p.beds.skips(true, false).is_some()
                || matches!(p.frames, analysis::FrameNeed::EveryCycle)
        })
        .map(|p| p.name)
        .collect();
    assert!(
        s.contains("bridge_tracks skipped: it follows bridges from each cycle to the next, which needs every cycle stored (the scene stores every 3 and the cycle before it)"),
        "{s}"
    );
    assert!(
        !s.lines()
            .any(|l| l.contains("skipped") && !of_sizes.iter().any(|n| l.starts_with(n))),
        "{s}"
    );
    assert!(
        s.contains("displacement") && s.contains(" 3 cycles;"),
        "{s}"
    );
    let terms = analysis_column(&run, "contacts", "terms");
    let z = analysis_column(&run, "contacts", "z");
    // Lags between stored cycles from 2 on: 1 (2-3, 5-6, 8-9), 2 (3-5,
    // 6-8), 3, 4, 5, 6, 7: all of them up to 7, none beyond.
    for t in 1..=7 {
        assert!(terms[t] > 0.0 && z[t] > 0.0 && z[t] < 1.0, "lag {t}: {z:?}");
    }
    assert!(terms[8..].iter().all(|&n| n == 0.0), "{terms:?}");
    // A window of one stored frame: both passes say why they are skipped,
    // and analyze does not fail.
    let s = analyze(
        &run,
        &[
            "--from-cycle",
            "9",
            "--pass",
            "contacts",
            "--pass",
            "displacement",
        ],
    );
    for p in ["contacts", "displacement"] {
        assert!(s.contains(&format!("{p:<13} skipped: no two")), "{p}: {s}");
    }

    let run = run_with("bare", "store_every = 3\nstore_pairs = false\n");
    assert_eq!(cycles_of(&run), [0, 3, 6, 9]);
    let s = analyze(&run, &[]);
    assert!(
        s.contains("displacement  skipped: no two consecutive cycles stored"),
        "{s}"
    );
    assert!(!run.join("analysis/displacement.parquet").exists());
    let terms = analysis_column(&run, "contacts", "terms");
    let with_terms: Vec<usize> = (1..terms.len()).filter(|&t| terms[t] > 0.0).collect();
    assert!(
        !with_terms.is_empty() && with_terms.iter().all(|t| t % 3 == 0),
        "{terms:?}"
    );
    assert!(run.join("analysis/holes.parquet").exists(), "{s}");
}

#[test]
fn analyze_gives_identical_tables_on_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let a = analysis_run(dir.path(), "a");
    let b = dir.path().join("b");
    std::fs::create_dir(&b).unwrap();
    for f in ["manifest.json", "frames.parquet"] {
        std::fs::copy(a.join(f), b.join(f)).unwrap();
    }
    analyze(&a, &["--threads", "1"]);
    analyze(&b, &["--threads", "2"]);
    let (ta, tb) = (analysis_tables(&a), analysis_tables(&b));
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        assert!(x == y, "{} differs between 1 and 2 threads", x.0);
    }
}

#[test]
fn analyze_bad_input_gets_one_line_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing");
    assert_one_line_error(
        &powder(&["analyze", missing.to_str().unwrap()]),
        "not a run folder",
    );
    let run = analysis_run(dir.path(), "a");
    assert_one_line_error(
        &powder(&["analyze", run.to_str().unwrap(), "--pass", "nonsense"]),
        "--pass",
    );
    assert_one_line_error(
        &powder(&["analyze", run.to_str().unwrap(), "--from-cycle", "99"]),
        "--from-cycle",
    );
    // A run folder without its consolidated frames (as while running).
    std::fs::remove_file(run.join("frames.parquet")).unwrap();
    assert_one_line_error(&powder(&["analyze", run.to_str().unwrap()]), "not complete");
    // A corrupt frames file.
    std::fs::write(run.join("frames.parquet"), b"not parquet").unwrap();
    assert_one_line_error(
        &powder(&["analyze", run.to_str().unwrap()]),
        "frames.parquet",
    );
}

/// Regression: a run started by an earlier version of powder, whose
/// `cycles` parts lack the columns added since (`phi_lower`, `phi_upper`,
/// `phi_slope`, `stabilization_passes`, `settles_skipped`), and resumed by
/// this one, failed after its last cycle: "columns ... differ from those
/// of parts/cycles-000000.parquet". The old parts now get those columns
/// as nulls, and the new cycles have them.
#[test]
fn issue_a_run_resumed_after_an_upgrade_joins_its_old_parts() {
    use arrow::array::Array;
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_in(dir.path());
    let out = dir.path().join("old");
    // Killed as the manifest of cycle 3 is renamed into place.
    let o = Command::new("sh")
        .arg("-c")
        .arg("ulimit -c 0; exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_powder"))
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .env("POWDER_CRASH_AT", "manifest.renamed:4")
        .output()
        .unwrap();
    assert!(!o.status.success(), "the run was not cut short");
    // The parts as an earlier powder wrote them: without the later columns.
    let later = [
        "phi_lower",
        "phi_upper",
        "phi_slope",
        "stabilization_passes",
        "settles_skipped",
    ];
    let mut old = 0;
    for e in std::fs::read_dir(out.join("parts")).unwrap() {
        let p = e.unwrap().path();
        if !p
            .file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("cycles-")
        {
            continue;
        }
        let (md, batches) = store::read_table(&p).unwrap();
        let b = &batches[0];
        let keep: Vec<usize> = (0..b.num_columns())
            .filter(|&k| !later.contains(&b.schema().field(k).name().as_str()))
            .collect();
        let b = b.project(&keep).unwrap();
        let md: Vec<(String, String)> = md.into_iter().collect();
        store::write_table(&p, b.schema(), &[b], &md, false).unwrap();
        old += 1;
    }
    assert!(old >= 3, "only {old} cycles parts");
    let o = run_to_end(&scene, &out, &[]);
    assert!(
        text(&o.stderr).contains("resuming after cycle"),
        "{}",
        text(&o.stderr)
    );
    let (_, batches) = store::read_table(&out.join("cycles.parquet")).unwrap();
    let b = &batches[0];
    let slope = b.column_by_name("phi_slope").unwrap();
    let cycle = store::numeric_values(&out.join("cycles.parquet"), b, "cycle").unwrap();
    for (r, c) in cycle.iter().enumerate() {
        // The old parts' cycles have no slope; the resumed cycles have one
        // (the small scene's bed has a bulk slab).
        let resumed = *c as usize >= old;
        assert_eq!(slope.is_valid(r), resumed, "cycle {c}");
    }
}
