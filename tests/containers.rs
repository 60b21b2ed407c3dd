//! Beds in containers end to end: a tube run whose frames say so, carry
//! wall supports and pass `powder verify` (with parry3d's check that no
//! sphere lies outside); its analysis has the walls tables and skips the
//! holes pass with the reason; its figures include the wall profile; the
//! same bits on one and two threads; an initial file with a sphere outside
//! the container refused in one line.

use runner::store;
use std::path::Path;
use std::process::{Command, Output};

fn powder(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("powder runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn ok(o: &Output) -> String {
    let s = text(&o.stdout);
    assert!(o.status.success(), "{s}{}", text(&o.stderr));
    s
}

const TUBE: &str = r#"
[system]
n = 300
seed = 2

[system.container]
kind = "tube"
diameter = 5.0
sides = 24

[[stage]]
eps = 0.5
cycles = 6
"#;

#[test]
fn a_tube_run_is_verified_analyzed_and_plotted() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("tube.toml"), TUBE).unwrap();
    ok(&powder(
        &["run", "tube.toml", "--out", "t", "--threads", "1"],
        d,
    ));
    let v = ok(&powder(&["verify", "t/frames.parquet"], d));
    assert!(v.contains("ok: 7 frames"), "{v}");
    let stored = store::read_frames(&d.join("t/frames.parquet")).unwrap();
    assert_eq!(
        stored.metadata["powder.container"],
        r#"{"kind":"tube","diameter":5.0,"sides":24}"#
    );
    let mut on_walls = 0;
    for (_, _, p) in &stored.frames {
        assert_eq!(p.container.walls().len(), 24);
        assert!(p.image.iter().all(|i| *i == [0, 0]), "nothing wraps");
        for (i, c) in p.pos.iter().enumerate() {
            let inside = p.container.boundary_distance(c) - p.radius[i];
            assert!(inside > -1e-9, "sphere {i} outside by {}", -inside);
        }
        on_walls += p.support.iter().filter(|s| !s.walls().is_empty()).count();
    }
    assert!(on_walls > 0, "no sphere rests on a wall");
    // The same bits on two threads.
    ok(&powder(
        &["run", "tube.toml", "--out", "t2", "--threads", "2"],
        d,
    ));
    for f in ["frames.parquet", "cycles.parquet"] {
        let (a, b) = (
            std::fs::read(d.join("t").join(f)).unwrap(),
            std::fs::read(d.join("t2").join(f)).unwrap(),
        );
        assert!(a == b, "{f} differs between 1 and 2 threads");
    }
    let a = ok(&powder(&["analyze", "t"], d));
    assert!(
        a.contains("holes         skipped: holes are computed in the periodic box"),
        "{a}"
    );
    for t in ["wall_contacts", "wall_profile", "volume", "coordination"] {
        assert!(
            d.join(format!("t/analysis/{t}.parquet")).exists(),
            "{t}: {a}"
        );
    }
    assert!(!d.join("t/analysis/holes.parquet").exists());
    // The first shells hold the layer against the wall: denser than the
    // middle of the tube.
    let prof = store::Tab::load(&d.join("t/analysis/wall_profile.parquet"))
        .unwrap()
        .unwrap();
    let (lo, centres) = (prof.num("s_lo").unwrap(), prof.num("centres").unwrap());
    let at = |s: f64| -> f64 {
        let v: Vec<f64> = lo
            .iter()
            .zip(&centres)
            .filter(|(l, _)| (**l - s).abs() < 1e-9)
            .map(|(_, c)| *c)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    assert!(
        at(0.5) > 3.0 * at(0.8),
        "no layer at the wall: {} vs {}",
        at(0.5),
        at(0.8)
    );
    // The export says the tube's sides are not periodic.
    ok(&powder(
        &["export", "t/frames.parquet", "--out", "t.extxyz"],
        d,
    ));
    let xyz = std::fs::read_to_string(d.join("t.extxyz")).unwrap();
    assert!(xyz.lines().nth(1).unwrap().contains("pbc=\"F F F\""));
    let p = ok(&powder(&["plot", "t"], d));
    assert!(d.join("t/figures/wall_profile.svg").exists(), "{p}");
    assert!(d.join("t/figures/wall_centres.svg").exists(), "{p}");
}

/// A periodic frame file with a sphere moved outside the tube starts no run
/// in it: one line naming the sphere.
#[test]
fn an_initial_file_with_a_sphere_outside_the_container_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("tube.toml"),
        TUBE.replace("cycles = 6", "cycles = 1"),
    )
    .unwrap();
    ok(&powder(&["run", "tube.toml", "--out", "t"], d));
    let st = store::read_frames(&d.join("t/frames.parquet")).unwrap();
    let (run, cycle, mut p) = st.frames.into_iter().next().unwrap();
    let [x0, y0] = p.container.origin();
    // Sphere 7 moved to beyond the wall at the tube's side, on the base.
    p.pos[7] = packing_core::geometry::Vec3::new(x0 + 2.6, y0, 0.5);
    let md: Vec<(String, String)> = st
        .metadata
        .into_iter()
        .filter(|(k, _)| k.starts_with("powder."))
        .collect();
    store::write_table_atomic(
        &d.join("bad.parquet"),
        store::frame_schema(false),
        &[store::frame_batch(&run, cycle, &p)],
        &md,
    )
    .unwrap();
    let scene = TUBE.replace(
        "[[stage]]",
        "[initial]\nkind = \"file\"\npath = \"bad.parquet\"\n[[stage]]",
    );
    std::fs::write(d.join("from.toml"), scene).unwrap();
    let o = powder(&["run", "from.toml", "--out", "f"], d);
    let e = text(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(e.trim().lines().count(), 1, "{e}");
    assert!(
        e.contains("bad.parquet") && e.contains("sphere 7") && e.contains("outside the container"),
        "{e}"
    );
}
