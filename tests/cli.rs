//! End-to-end tests of the `powder` binary and of the files it writes.

use runner::store;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn powder(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).output().expect("powder runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn deposit_file(dir: &Path, name: &str, n: &str, l: &str, seed: &str) -> PathBuf {
    let out = dir.join(name);
    let o = powder(&["deposit", "--n", n, "--box", l, "--seed", seed, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "deposit failed: {}{}", text(&o.stdout), text(&o.stderr));
    out
}

#[test]
fn deposit_writes_a_verified_measured_file() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("d.parquet");
    let o = powder(&["deposit", "--n", "600", "--box", "6", "--seed", "4", "--out", out.to_str().unwrap()]);
    let s = text(&o.stdout);
    assert!(o.status.success(), "{s}{}", text(&o.stderr));
    for needle in ["0 overlaps", "0 unstable", "bulk volume fraction phi", "bulk coordination c", "width sigma^2"] {
        assert!(s.contains(needle), "missing `{needle}` in:\n{s}");
    }
    let v = powder(&["verify", out.to_str().unwrap()]);
    assert!(v.status.success(), "{}", text(&v.stdout));
    // Nothing but the output is left in the folder (no temporary files).
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names, vec![std::ffi::OsString::from("d.parquet")]);
    let st = store::read_frames(&out).unwrap();
    assert_eq!(st.metadata.get("powder.schema_version").map(String::as_str), Some("1"));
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
        s.frames[0].2.pos.iter().flat_map(|r| [r.x.to_bits(), r.y.to_bits(), r.z.to_bits()]).collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.frames[0].2, b.frames[0].2, "supports and images too");
    assert_ne!(bits(&a), bits(&c));
}

#[test]
fn parquet_round_trip_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let params = shake_sim::DepositParams { n: 400, box_length: 4.5, seed: 2 };
    let p = shake_sim::deposit(&params, |_| {}).unwrap();
    let path = dir.path().join("rt.parquet");
    let md = store::frame_metadata("rt", 4.5, "{}");
    store::write_table_atomic(&path, store::frame_schema(), &[store::frame_batch("rt", 7, &p)], &md).unwrap();
    let back = store::read_frames(&path).unwrap();
    assert_eq!(back.frames.len(), 1);
    assert_eq!(back.frames[0].1, 7);
    assert_eq!(back.frames[0].2, p, "positions, images and supports come back bit for bit");
}

/// Rewrites a stored deposit after `edit`, keeping its metadata.
fn tamper(src: &Path, dst: &Path, edit: impl FnOnce(&mut packing_core::Packing)) {
    let st = store::read_frames(src).unwrap();
    let (run, cycle, mut p) = st.frames.into_iter().next().unwrap();
    edit(&mut p);
    let md: Vec<(String, String)> = st.metadata.into_iter().filter(|(k, _)| k.starts_with("powder.")).collect();
    store::write_table_atomic(dst, store::frame_schema(), &[store::frame_batch(&run, cycle, &p)], &md).unwrap();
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
    assert!(text(&o.stdout).contains("overlap: spheres"), "{}", text(&o.stdout));
    assert!(text(&o.stderr).contains("overlap.parquet"), "{}", text(&o.stderr));
}

#[test]
fn verify_catches_a_sphere_lifted_by_a_tenth() {
    let dir = tempfile::tempdir().unwrap();
    let src = deposit_file(dir.path(), "ok.parquet", "400", "5", "1");
    let bad = dir.path().join("lifted.parquet");
    // The top sphere: nothing rests on it, so lifting it only unsupports it.
    tamper(&src, &bad, |p| {
        let top = (0..p.len()).max_by(|&a, &b| p.pos[a].z.total_cmp(&p.pos[b].z)).unwrap();
        p.pos[top].z += 0.1;
    });
    let o = powder(&["verify", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stdout));
    assert!(text(&o.stdout).contains("unstable: sphere"), "{}", text(&o.stdout));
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
    assert_one_line_error(&powder(&["verify", missing.to_str().unwrap()]), "missing.parquet");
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
    store::write_table_atomic(&foreign, store::frame_schema(), &[b], &[]).unwrap();
    assert_one_line_error(&powder(&["verify", foreign.to_str().unwrap()]), "not a powder file");
    assert_one_line_error(&powder(&["export", foreign.to_str().unwrap()]), "foreign.parquet");
}

#[test]
fn export_writes_extended_xyz_for_ovito() {
    let dir = tempfile::tempdir().unwrap();
    let f = deposit_file(dir.path(), "e.parquet", "100", "4", "1");
    let out = dir.path().join("e.xyz");
    let o = powder(&["export", f.to_str().unwrap(), "--format", "extxyz", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let t = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = t.lines().collect();
    assert_eq!(lines.len(), 102);
    assert_eq!(lines[0], "100");
    assert!(lines[1].starts_with("Lattice=\"4.0 0.0 0.0 0.0 4.0 0.0 0.0 0.0 "), "{}", lines[1]);
    assert!(lines[1].contains("pbc=\"T T F\"") && lines[1].contains("radius:R:1") && lines[1].contains("id:I:1"));
    let cols: Vec<&str> = lines[2].split_whitespace().collect();
    assert_eq!((cols.len(), cols[4], cols[5]), (6, "0.5", "0"));
}
