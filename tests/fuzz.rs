//! A fuzzing campaign over everything powder reads: scene
//! files, every Parquet table (frames, checkpoint, a run's per-cycle parts,
//! cycles, analysis tables, the initial configuration of a scene),
//! `manifest.json` and the command line.
//!
//! Each target starts from real files written by the code (a deposit and a
//! small run with its analysis, made once per test process) and spoils
//! them with proptest strategies (`fuzz/hostile.rs`): mutated or truncated
//! bytes, valid Parquet with wrong columns, types and values (NaN, inf,
//! negative, duplicate or missing ids, positions outside the box or below
//! the base), absurd counts and tampered metadata in the footer, and
//! configurations with overlapping or floating spheres. The outcome of
//! every input must be: it works, or one line naming the file (and the
//! field where there is one), with no file left under a final name, within
//! 10 s. A panic or a hang fails the case; proptest then shrinks it.
//!
//! The default suite runs a few dozen cases per target with a fixed seed.
//! The long campaign is `just fuzz` (PROPTEST_CASES=100000); another seed
//! is `POWDER_PROPTEST_SEED=S`. The binary itself (exit codes, one-line
//! stderr, memory bounded with `ulimit -v`) is driven by `binary_*`.

#[path = "fuzz/harness.rs"]
mod harness;
#[path = "fuzz/hostile.rs"]
mod hostile;

use harness::*;
use hostile::*;
use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{TestCaseError, TestRunner};
use runner::commands::{analyze, export, run, verify};
use runner::store;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Runs `test` on `cases` inputs from `strategy` (the fixed configuration
/// of [`harness::config`]), failing with the shrunk input.
fn campaign<S: Strategy>(
    default_cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    campaign_share(default_cases, 1, strategy, test)
}

/// [`campaign`] for a target that gets only `1/share` of `PROPTEST_CASES`.
fn campaign_share<S: Strategy>(
    default_cases: u32,
    share: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    fixtures();
    let mut runner = TestRunner::new(config(default_cases, share));
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{e}");
    }
}

// ---------------------------------------------------------------- scenes

/// A TOML value: plausible ones, every edge of the numbers, wrong types.
fn toml_value() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(vec![
            "nan", "+nan", "-nan", "inf", "+inf", "-inf", "1e300", "-1e300", "5e-324",
            "1e-400", "1e400", "2.9999999999999996", "3.0", "3", "0", "-0.0", "0.0", "100.0",
            "100.00000000000001", "1.0", "0.9999999999999999", "0.01", "0.3", "5.0", "8",
            "0x10", "0o7", "0b1", "1_000", "true", "false", "\"\"", "\"file\"", "\"deposit\"",
            "\"/dev/zero\"", "\"/nonexistent.parquet\"", "[]", "[1, 2]", "{}", "{ a = 1 }",
            "1979-05-27T07:32:00Z", "'''x'''", "18446744073709551616",
            "-9223372036854775809", "9223372036854775807", "-9223372036854775808",
            "4294967295", "4294967296", "1300", "150", "1e6", "1e5", "\"serial\"",
            "\"checkerboard\"", "\"floored\"", "\"passes\"", "\"queue\"",
            "\"discrete\"", "\"lognormal\"", "\"uniform\"", "\"number\"", "\"volume\"",
            "\"base\"", "[1.0, 1.5]", "[0.5, 0.5]", "[0.5, 0.4]", "[1.0, 6.0]", "[0.0, 1.0]",
            "[nan, 1.0]", "1.5", "2.5", "0.05", "-1.5", "\"up-down\"", "\"log\"",
            "{ from = 0.05, to = 3.0, steps = 20, spacing = \"log\" }",
            "{ from = 0.5, to = 0.5, steps = 3 }", "{ from = 0.1, to = 1, steps = 0 }",
            "{ from = -1, to = 1, steps = 4 }", "{ from = 0.1, to = 1e9, steps = 10000 }",
            "[0.05, 0.5, 0.05]", "[0.1]",
        ])
        .prop_map(String::from),
        2 => hostile_i64().prop_map(|v| v.to_string()),
        2 => hostile_f64().prop_map(|v| {
            if v.is_nan() {
                "nan".to_string()
            } else if v.is_infinite() {
                if v > 0.0 { "inf".into() } else { "-inf".into() }
            } else {
                format!("{v:?}")
            }
        }),
        1 => "\"[a-z0-9/._ -]{0,12}\"",
    ]
}

const SCENE_KEYS: [(&str, &str); 20] = [
    ("stage", "ramp"),
    ("system", "n"),
    ("system", "box"),
    ("system", "seed"),
    ("initial", "kind"),
    ("initial", "path"),
    ("initial", "cycle"),
    ("stage", "name"),
    ("stage", "eps"),
    ("stage", "cycles"),
    ("stage", "d"),
    ("stage", "e"),
    ("stage", "batch"),
    ("stage", "lateral"),
    ("stage", "monte_carlo"),
    ("stage", "mc"),
    ("stage", "stabilization"),
    ("output", "store_every"),
    ("output", "store_pairs"),
    ("system", "colour"),
];

/// The keys of a bed's sizes, over a base scene that has them.
const SIZE_KEYS: [(&str, &str); 14] = [
    ("system", "diameter"),
    ("system.sizes", "kind"),
    ("system.sizes", "by"),
    ("system.sizes", "diameters"),
    ("system.sizes", "fractions"),
    ("system.sizes", "median"),
    ("system.sizes", "width"),
    ("system.sizes", "min"),
    ("system.sizes", "max"),
    ("system.intruder", "diameter"),
    ("system.intruder", "at"),
    ("system.intruder", "height"),
    ("system.intruder", "x"),
    ("system.sizes", "colour"),
];

/// The keys of a container, over a base scene in a tube.
const CONTAINER_KEYS: [(&str, &str); 9] = [
    ("system.container", "kind"),
    ("system.container", "walls"),
    ("system.container", "width"),
    ("system.container", "diameter"),
    ("system.container", "sides"),
    ("system.container", "angle"),
    ("system.container", "height"),
    ("system", "box"),
    ("system.container", "colour"),
];

/// A scene of sections (header, keys) with `edits` made: each key of a
/// section named `sec` (the `which`-th such) overridden, or removed.
fn edited_scene(
    mut sections: Vec<(String, Vec<(String, String)>)>,
    edits: Vec<((&str, &str), Option<String>, usize)>,
) -> String {
    for ((sec, key), value, which) in edits {
        let idx: Vec<usize> = sections
            .iter()
            .enumerate()
            .filter(|(_, s)| s.0.trim_matches(['[', ']']) == sec)
            .map(|(i, _)| i)
            .collect();
        let s = &mut sections[idx[which % idx.len()]].1;
        s.retain(|(k, _)| k != key);
        if let Some(v) = value {
            s.push((key.to_string(), v));
        }
    }
    sections
        .iter()
        .map(|(h, kv)| {
            let body: String = kv.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
            format!("{h}\n{body}")
        })
        .collect::<String>()
}

fn section(header: &str, kv: &[(&str, &str)]) -> (String, Vec<(String, String)>) {
    (
        header.into(),
        kv.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect(),
    )
}

/// A scene text: a valid scene (of unit spheres, or with sizes) with some
/// keys overridden, removed or added; or random sections and keys over the
/// scene's vocabulary; or the bytes of a shipped scene mutated.
fn scene_text() -> impl Strategy<Value = String> {
    let edits = |keys: Vec<(&'static str, &'static str)>| {
        prop::collection::vec(
            (
                prop::sample::select(keys),
                prop::option::weighted(0.85, toml_value()),
                0usize..3,
            ),
            1..5,
        )
    };
    let unit_base = || {
        vec![
            section("[system]", &[("n", "100"), ("box", "5.0")]),
            section("[initial]", &[("kind", "\"deposit\"")]),
            section("[[stage]]", &[("eps", "0.3"), ("cycles", "3")]),
            section("[[stage]]", &[("eps", "0.05"), ("cycles", "2")]),
            section("[output]", &[("store_every", "1")]),
        ]
    };
    let overrides = edits(SCENE_KEYS.to_vec()).prop_map(move |e| edited_scene(unit_base(), e));
    let sized_base = || {
        vec![
            section("[system]", &[("n", "100"), ("box", "8.0")]),
            section(
                "[system.sizes]",
                &[
                    ("kind", "\"discrete\""),
                    ("diameters", "[1.0, 1.5]"),
                    ("fractions", "[0.5, 0.5]"),
                    ("by", "\"volume\""),
                ],
            ),
            section(
                "[[system.intruder]]",
                &[("diameter", "2.0"), ("at", "\"base\"")],
            ),
            section("[[stage]]", &[("eps", "0.3"), ("cycles", "3")]),
        ]
    };
    let sized = edits(SIZE_KEYS.to_vec()).prop_map(move |e| edited_scene(sized_base(), e));
    let walled_base = || {
        vec![
            section("[system]", &[("n", "100")]),
            section(
                "[system.container]",
                &[("kind", "\"tube\""), ("diameter", "6.0"), ("sides", "24")],
            ),
            section("[[stage]]", &[("eps", "0.3"), ("cycles", "3")]),
        ]
    };
    let walled = edits(CONTAINER_KEYS.to_vec()).prop_map(move |e| edited_scene(walled_base(), e));
    let header = prop::sample::select(vec![
        "[system]",
        "[initial]",
        "[[stage]]",
        "[output]",
        "[stage]",
        "[[system]]",
        "[extra]",
        "",
        "[system.n]",
    ]);
    let key = prop::sample::select(
        SCENE_KEYS
            .iter()
            .map(|k| k.1)
            .chain(["\"box\"", "n.x", "kind.kind"])
            .collect::<Vec<_>>(),
    );
    let random = prop::collection::vec(
        (header, prop::collection::vec((key, toml_value()), 0..6)),
        0..6,
    )
    .prop_map(|secs| {
        secs.iter()
            .map(|(h, kv)| {
                let body: String = kv.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
                format!("{h}\n{body}")
            })
            .collect::<String>()
    });
    let shipped = (any::<Index>(), byte_edits()).prop_map(|(i, e)| {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines");
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        let text = std::fs::read(&files[i.index(files.len())]).unwrap();
        String::from_utf8_lossy(&apply_bytes(text, &e)).into_owned()
    });
    prop_oneof![5 => overrides, 3 => sized, 3 => walled, 3 => random, 2 => shipped]
}

/// Scene files: parsed and validated, or refused in one line naming the
/// file; a scene that validates keeps every documented range.
#[test]
fn scene_toml() {
    campaign(256, scene_text(), |text| {
        let path = PathBuf::from("fuzz/scene.toml");
        let p = path.clone();
        match guarded(move || {
            let s = runner::scene::parse(&text, &p)?;
            // What a run does first with a scene: its cycles and manifest.
            let total = s.total_cycles();
            let _ = s.schedule().stage_of(total);
            serde_json::to_string(&s)?;
            Ok(s)
        })? {
            Ok(s) => {
                prop_assert!(s.n >= 1 && s.n <= u32::MAX as usize);
                prop_assert!(s.box_length.is_finite() && s.box_length >= 3.0);
                if !s.container.is_periodic() {
                    let c = s.container.build(s.sizes.sizes().range().1, s.box_length);
                    prop_assert!(c.is_ok_and(|c| c.period() == s.box_length));
                }
                prop_assert!(!s.stages.is_empty() && s.store_every >= 1);
                for st in &s.stages {
                    prop_assert!(st.eps.is_finite() && st.eps > 0.0 && st.eps <= 100.0);
                    prop_assert!(st.d >= runner::scene::MIN_STEP && st.d <= 1.0);
                    prop_assert!(st.e > 0.0 && st.e < 1.0);
                    let most = s.n as u64 * runner::scene::MAX_BATCH_SWEEPS as u64;
                    prop_assert!(st.cycles >= 1 && st.batch >= 1 && st.batch <= most);
                }
            }
            Err(e) => one_line_naming(&e, &[&path])?,
        }
        Ok(())
    });
}

/// Sweep files (the shipped ones spoilt byte by byte, or with an axis line
/// replaced): resolved into points that are all valid scenes, or refused in
/// one line naming the file.
#[test]
fn sweep_toml() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines/sweeps");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let texts: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let axis_line = prop_oneof![
        Just("eps = []".to_string()),
        Just("eps = [-1.0]".to_string()),
        Just("seed = [1, 1]".to_string()),
        Just("colour = [1]".to_string()),
        Just("n = [0, 5]".to_string()),
        Just("box = [2.0]".to_string()),
        Just("cycles = [1, 2]".to_string()),
        Just("stabilization = [\"heap\"]".to_string()),
        "[a-z_]{1,12} = \\[[-0-9., \"a-z]{0,16}\\]",
    ];
    let text = (any::<Index>(), byte_edits(), axis_line, any::<bool>()).prop_map(
        move |(i, e, line, spoil_bytes)| {
            let t = &texts[i.index(texts.len())];
            if spoil_bytes {
                String::from_utf8_lossy(&apply_bytes(t.clone(), &e)).into_owned()
            } else {
                let t = String::from_utf8_lossy(t).into_owned();
                t.replacen("[axes]\n", &format!("[axes]\n{line}\n"), 1)
            }
        },
    );
    campaign(256, text, |text| {
        let path = PathBuf::from("fuzz/sweep.toml");
        let p = path.clone();
        match guarded(move || runner::commands::sweep::spec::parse(&text, &p))? {
            Ok(s) => {
                for pt in &s.points {
                    let sc = &pt.scene;
                    prop_assert!(sc.n >= 1 && sc.box_length >= 3.0 && !sc.stages.is_empty());
                    prop_assert_eq!(&sc.name, &pt.run_id());
                }
            }
            Err(e) => one_line_naming(&e, &[&path])?,
        }
        Ok(())
    });
}

// ------------------------------------------------------------ frame files

/// The promises of `store::read_frames` on a file it accepts.
fn reader_promises(st: &store::StoredFrames) -> Result<(), TestCaseError> {
    prop_assert!(!st.frames.is_empty());
    let n = st.frames[0].2.len();
    let mut last = None;
    for (_, c, p) in &st.frames {
        let l = p.bbox.length();
        prop_assert!(l.is_finite() && (3.0..=store::max_box_length()).contains(&l));
        prop_assert_eq!(p.len(), n, "every frame holds the same spheres");
        prop_assert!(last.is_none_or(|lc| lc < *c), "cycles increase");
        last = Some(*c);
        for r in &p.pos {
            prop_assert!((0.0..l).contains(&r.x) && (0.0..l).contains(&r.y));
            prop_assert!(r.z.is_finite() && r.z >= 0.0);
        }
        for m in p.image.iter().flatten() {
            prop_assert!(m.unsigned_abs() <= store::MAX_IMAGE as u32);
        }
        for s in p.support.iter().flat_map(|s| s.spheres()) {
            prop_assert!((s.0 as usize) < n);
        }
    }
    Ok(())
}

/// Which real frame file to spoil.
fn frame_base(deposit: bool) -> PathBuf {
    let f = fixtures();
    if deposit {
        f.deposit.clone()
    } else {
        f.run.join("frames.parquet")
    }
}

/// `verify` and `export` of spoilt frame files.
#[test]
fn frames_file() {
    campaign(
        192,
        (any::<bool>(), hostile_parquet(true)),
        |(deposit, h)| {
            let dir = scratch();
            let file = dir.path().join("frames.parquet");
            spoil(&frame_base(deposit), &h, &file);
            let out = dir.path().join("frames.extxyz");
            let vtk = dir.path().join("vtk");
            let (f, o, v) = (file.clone(), out.clone(), vtk.clone());
            let r = guarded(move || {
                let st = store::read_frames(&f)?;
                verify::run(&f)?;
                export::run(&export::Args {
                    file: f.clone(),
                    format: export::Format::Extxyz,
                    cycles: None,
                    out: Some(o),
                })?;
                export::run(&export::Args {
                    file: f.clone(),
                    format: export::Format::Vtk,
                    cycles: None,
                    out: Some(v),
                })?;
                Ok(st)
            })?;
            match r {
                Ok(st) => reader_promises(&st)?,
                Err(e) => {
                    one_line_naming(&e, &[&file])?;
                    prop_assert!(
                        !out.exists() && !vtk.exists(),
                        "export left {} or {} after an error",
                        out.display(),
                        vtk.display()
                    );
                }
            }
            no_temp_files(dir.path())
        },
    );
}

/// The scene of a run that starts from `file`.
fn scene_from(file: &Path) -> String {
    format!(
        "[system]\nn = 220\nbox = 4.0\nseed = 3\n[initial]\nkind = \"file\"\npath = \"{}\"\n\
         [[stage]]\neps = 0.3\ncycles = 1\n",
        file.display()
    )
}

/// Checks the refusal of an initial configuration: a physical defect
/// (overlap, instability) names the spheres.
fn names_spheres(e: &str) -> Result<(), TestCaseError> {
    if (e.contains("overlap") || e.contains("stable")) && !e.contains("sphere") {
        return Err(TestCaseError::fail(format!(
            "refusal does not name the spheres: {e}"
        )));
    }
    Ok(())
}

/// `initial.kind = "file"` with a spoilt configuration: a run from it, or
/// a one-line refusal naming the file (and the spheres, for overlaps and
/// instabilities) that leaves no file in the run folder.
#[test]
fn initial_file() {
    campaign(
        128,
        (any::<bool>(), hostile_parquet(true)),
        |(deposit, h)| {
            let dir = scratch();
            let file = dir.path().join("start.parquet");
            spoil(&frame_base(deposit), &h, &file);
            let scene = dir.path().join("from-file.toml");
            std::fs::write(&scene, scene_from(&file)).unwrap();
            let out = dir.path().join("run");
            let o = out.clone();
            let r = guarded(move || {
                run::run(&run::Args {
                    scene,
                    out: Some(o),
                    threads: None,
                })
            })?;
            match r {
                // A run started: from a configuration with no overlap and
                // every sphere stable (never one stabilized silently).
                Ok(_) => {
                    let st = store::read_frames(&out.join("frames.parquet")).unwrap();
                    let rep = packing_core::check::check_packing(&st.frames[0].2);
                    prop_assert!(rep.is_ok(), "a run started from {rep:?}");
                }
                Err(e) => {
                    one_line_naming(&e, &[&file])?;
                    names_spheres(&e)?;
                    let left = files_under(&out);
                    prop_assert!(left.is_empty(), "files left after a refusal: {left:?}");
                }
            }
            no_temp_files(dir.path())
        },
    );
}

/// A run resumed from a spoilt checkpoint.
#[test]
fn checkpoint() {
    campaign(96, hostile_parquet(true), |h| {
        let dir = scratch();
        let rundir = dir.path().join("running");
        copy_dir(&fixtures().running, &rundir);
        let ck = rundir.join("checkpoint.parquet");
        spoil(&fixtures().running.join("checkpoint.parquet"), &h, &ck);
        let o = rundir.clone();
        let r = guarded(move || {
            run::run(&run::Args {
                scene: fixtures().scene.clone(),
                out: Some(o),
                threads: None,
            })
        })?;
        if let Err(e) = r {
            one_line_naming(&e, &[&ck, &rundir])?;
            names_spheres(&e)?;
            prop_assert!(!rundir.join("frames.parquet").exists());
        }
        no_temp_files(dir.path())
    });
}

/// The parts of an interrupted run, one spoilt: `powder run` resumes,
/// reads the cycle rows back and joins every part into the tables.
#[test]
fn run_part() {
    fixtures();
    let mut parts: Vec<String> = std::fs::read_dir(fixtures().running.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    parts.sort();
    campaign(
        96,
        (prop::sample::select(parts), hostile_parquet(false)),
        |(part, h)| {
            let dir = scratch();
            let rundir = dir.path().join("running");
            copy_dir(&fixtures().running, &rundir);
            let file = rundir.join("parts").join(&part);
            spoil(&fixtures().running.join("parts").join(&part), &h, &file);
            let o = rundir.clone();
            let r = guarded(move || {
                run::run(&run::Args {
                    scene: fixtures().scene.clone(),
                    out: Some(o),
                    threads: None,
                })
            })?;
            if let Err(e) = r {
                one_line_naming(&e, &[&file])?;
            }
            no_temp_files(dir.path())
        },
    );
}

/// A complete run whose `cycles.parquet` is spoilt: `powder run` reads it
/// back and prints its table.
#[test]
fn cycles_table() {
    campaign(128, hostile_parquet(false), |h| {
        let dir = scratch();
        let rundir = dir.path().join("run");
        copy_dir(&fixtures().run, &rundir);
        let file = rundir.join("cycles.parquet");
        spoil(&fixtures().run.join("cycles.parquet"), &h, &file);
        let o = rundir.clone();
        let r = guarded(move || {
            run::run(&run::Args {
                scene: fixtures().scene.clone(),
                out: Some(o),
                threads: None,
            })
        })?;
        if let Err(e) = r {
            one_line_naming(&e, &[&file])?;
        }
        no_temp_files(dir.path())
    });
}

/// The analysis tables of the fixture run, by file name.
fn analysis_tables() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(fixtures().run.join("analysis"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A spoilt analysis table under `powder analyze --pass steady`, which
/// trusts a table whose metadata matches and reads it back.
#[test]
fn analysis_table() {
    fixtures();
    let names = analysis_tables();
    campaign(
        128,
        (prop::sample::select(names), hostile_parquet(false)),
        |(table, h)| {
            let dir = scratch();
            let rundir = dir.path().join("run");
            copy_dir(&fixtures().run, &rundir);
            let file = rundir.join("analysis").join(&table);
            spoil(&fixtures().run.join("analysis").join(&table), &h, &file);
            let o = rundir.clone();
            let r = guarded(move || {
                analyze::run(&analyze::Args {
                    run_dir: o,
                    passes: vec![&analysis::steady::PASS],
                    force: false,
                    from_cycle: None,
                    threads: None,
                })
            })?;
            if let Err(e) = r {
                one_line_naming(&e, &[&file])?;
            }
            no_temp_files(dir.path())
        },
    );
}

/// Every analysis pass over a spoilt `frames.parquet`.
#[test]
fn frames_in_analyze() {
    campaign(96, hostile_parquet(true), |h| {
        let dir = scratch();
        let rundir = dir.path().join("run");
        copy_dir(&fixtures().run, &rundir);
        let file = rundir.join("frames.parquet");
        spoil(&fixtures().run.join("frames.parquet"), &h, &file);
        let o = rundir.clone();
        let r = guarded(move || {
            analyze::run(&analyze::Args {
                run_dir: o,
                passes: vec![],
                force: false,
                from_cycle: None,
                threads: None,
            })
        })?;
        if let Err(e) = r {
            one_line_naming(&e, &[&file])?;
        }
        no_temp_files(dir.path())
    });
}

// --------------------------------------------------------------- manifest

/// A JSON value of any type, numbers at their edges.
fn json_value() -> impl Strategy<Value = serde_json::Value> {
    use serde_json::Value;
    prop_oneof![
        3 => hostile_i64().prop_map(Value::from),
        2 => hostile_f64().prop_map(Value::from),
        1 => prop::sample::select(vec![u64::MAX, u32::MAX as u64 + 1, 0]).prop_map(Value::from),
        2 => hostile_string().prop_map(Value::from),
        1 => Just(Value::Null),
        1 => any::<bool>().prop_map(Value::from),
        1 => Just(serde_json::json!([])),
        1 => Just(serde_json::json!({})),
        1 => Just(serde_json::json!({"kind": "file", "path": "/nonexistent.parquet"})),
        1 => Just(serde_json::json!({"kind": "file", "path": "/dev/zero"})),
    ]
}

/// An edit of a JSON document.
#[derive(Debug, Clone)]
enum JsonEdit {
    Set(Index, serde_json::Value),
    Remove(Index),
    Add(Index, String, serde_json::Value),
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        5 => (any::<Index>(), json_value()).prop_map(|(i, v)| JsonEdit::Set(i, v)),
        2 => any::<Index>().prop_map(JsonEdit::Remove),
        1 => (any::<Index>(), "[a-z_]{1,8}", json_value()).prop_map(|(i, k, v)| JsonEdit::Add(i, k, v)),
    ]
}

/// JSON pointers of every value below the root.
fn pointers(v: &serde_json::Value, at: String, out: &mut Vec<String>) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = format!("{at}/{k}");
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        serde_json::Value::Array(a) => {
            for (k, x) in a.iter().enumerate() {
                let p = format!("{at}/{k}");
                out.push(p.clone());
                pointers(x, p, out);
            }
        }
        _ => {}
    }
}

fn edit_json(text: &str, edits: &[JsonEdit]) -> String {
    let mut v: serde_json::Value = serde_json::from_str(text).unwrap();
    for e in edits {
        let mut ps = Vec::new();
        pointers(&v, String::new(), &mut ps);
        if ps.is_empty() {
            break;
        }
        match e {
            JsonEdit::Set(i, x) => {
                if let Some(slot) = v.pointer_mut(&ps[i.index(ps.len())]) {
                    *slot = x.clone();
                }
            }
            JsonEdit::Remove(i) => {
                let p = &ps[i.index(ps.len())];
                let (parent, key) = p.rsplit_once('/').unwrap();
                match v.pointer_mut(parent) {
                    Some(serde_json::Value::Object(m)) => {
                        m.remove(key);
                    }
                    Some(serde_json::Value::Array(a)) => {
                        if let Ok(k) = key.parse::<usize>() {
                            a.remove(k);
                        }
                    }
                    _ => {}
                }
            }
            JsonEdit::Add(i, k, x) => {
                if let Some(serde_json::Value::Object(m)) = v.pointer_mut(&ps[i.index(ps.len())]) {
                    m.insert(k.clone(), x.clone());
                }
            }
        }
    }
    v.to_string()
}

/// A spoilt `manifest.json` in a complete and in an interrupted run
/// folder, under `powder analyze` and `powder run`.
#[test]
fn manifest() {
    let edits = prop_oneof![
        2 => byte_edits().prop_map(Err::<Vec<JsonEdit>, Vec<ByteEdit>>),
        3 => prop::collection::vec(json_edit(), 1..4).prop_map(Ok::<Vec<JsonEdit>, Vec<ByteEdit>>),
    ];
    campaign(128, (any::<bool>(), edits), |(complete, edits)| {
        let dir = scratch();
        let rundir = dir.path().join("run");
        let src = if complete {
            &fixtures().run
        } else {
            &fixtures().running
        };
        copy_dir(src, &rundir);
        let file = rundir.join("manifest.json");
        let text = std::fs::read_to_string(src.join("manifest.json")).unwrap();
        let spoilt = match &edits {
            Err(b) => apply_bytes(text.into_bytes(), b),
            Ok(j) => edit_json(&text, j).into_bytes(),
        };
        std::fs::write(&file, spoilt).unwrap();
        let o = rundir.clone();
        let r = guarded(move || {
            analyze::run(&analyze::Args {
                run_dir: o,
                passes: vec![],
                force: false,
                from_cycle: None,
                threads: None,
            })
        })?;
        if let Err(e) = r {
            one_line_naming(&e, &[&file, &rundir])?;
        }
        let o = rundir.clone();
        let r = guarded(move || {
            run::run(&run::Args {
                scene: fixtures().scene.clone(),
                out: Some(o),
                threads: None,
            })
        })?;
        if let Err(e) = r {
            one_line_naming(&e, &[&file, &rundir])?;
        }
        no_temp_files(dir.path())
    });
}

// ------------------------------------------------------------ command line

/// Tokens of a command line: the subcommands and flags, hostile numbers,
/// any text, bytes that are not UTF-8.
fn arg() -> impl Strategy<Value = OsString> {
    use std::os::unix::ffi::OsStringExt;
    prop_oneof![
        4 => prop::sample::select(vec![
            "deposit", "verify", "export", "run", "analyze", "plot", "png", "svg", "help", "--help", "-h",
            "--version", "-V", "--n", "--box", "--seed", "--out", "--format", "--threads",
            "--pass", "--force", "--from-cycle", "extxyz", "xyz", "volume", "steady",
            "nonsense", "--", "-", "--n=", "--box=nan", "--n=0", "--threads=0", "--box=1e300",
            "--box=2.9999999999999996", "--n=-1", "--seed=18446744073709551616",
        ])
        .prop_map(OsString::from),
        2 => hostile_i64().prop_map(|v| OsString::from(v.to_string())),
        2 => hostile_f64().prop_map(|v| OsString::from(v.to_string())),
        1 => ".{0,16}".prop_map(OsString::from),
        1 => prop::collection::vec(any::<u8>(), 0..8).prop_map(OsString::from_vec),
    ]
}

/// Random argument vectors through clap, as the binary parses them: a
/// parse that succeeds holds values in their documented ranges; a refusal
/// renders as one line.
#[test]
fn cli_arguments() {
    use clap::Parser;
    use runner::cli::{Cli, Command};
    campaign(2048, prop::collection::vec(arg(), 0..8), |args| {
        let argv: Vec<OsString> = std::iter::once(OsString::from("powder"))
            .chain(args)
            .collect();
        let r = guarded(move || Ok(Cli::try_parse_from(argv)))?;
        match r.expect("parsing returns no anyhow error") {
            Ok(cli) => match cli.command {
                Command::Deposit(a) => {
                    prop_assert!(a.n >= 1);
                    prop_assert!(a.box_length.is_finite() && a.box_length >= 3.0);
                }
                Command::Run(a) => prop_assert!(a.threads.is_none_or(|t| t >= 1)),
                Command::Analyze(a) => prop_assert!(a.threads.is_none_or(|t| t >= 1)),
                Command::Sweep(a) => prop_assert!(a.jobs.is_none_or(|t| t >= 1)),
                Command::Plot(_) | Command::Report(_) => {}
                Command::Verify { .. } | Command::Export(_) => {}
            },
            Err(e) => {
                use clap::error::ErrorKind::*;
                if !matches!(
                    e.kind(),
                    DisplayHelp | DisplayVersion | DisplayHelpOnMissingArgumentOrSubcommand
                ) {
                    let line = runner::cli::error_line(&e);
                    prop_assert!(line.starts_with("error:"), "{line:?}");
                    prop_assert!(!line.contains('\n'));
                }
            }
        }
        Ok(())
    });
}

/// clap's own consistency checks of the command definitions.
#[test]
fn cli_definition_is_consistent() {
    use clap::CommandFactory;
    runner::cli::Cli::command().debug_assert();
}

// ------------------------------------------------------------- the binary

/// What the binary is asked to do with a spoilt file.
#[derive(Debug, Clone)]
enum Job {
    Verify(bool, Hostile),
    Export(bool, Hostile),
    RunFrom(bool, Hostile),
    Analyze(Hostile),
    Manifest(Vec<ByteEdit>),
    Args(Vec<OsString>),
}

fn job() -> impl Strategy<Value = Job> {
    prop_oneof![
        (any::<bool>(), hostile_parquet(true)).prop_map(|(d, h)| Job::Verify(d, h)),
        (any::<bool>(), hostile_parquet(true)).prop_map(|(d, h)| Job::Export(d, h)),
        (any::<bool>(), hostile_parquet(true)).prop_map(|(d, h)| Job::RunFrom(d, h)),
        hostile_parquet(true).prop_map(Job::Analyze),
        byte_edits().prop_map(Job::Manifest),
        prop::collection::vec(arg(), 0..6).prop_map(Job::Args),
    ]
}

/// Address space of the binary under test: a hostile file must not make
/// powder ask for more.
const MEMORY_KIB: u64 = 4 << 20;

/// Runs the binary in `cwd` with bounded memory; kills it past [`HANG`].
fn powder_bounded(cwd: &Path, args: &[OsString]) -> Result<std::process::Output, TestCaseError> {
    use std::process::{Command, Stdio};
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {MEMORY_KIB} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("sh runs");
    let t0 = std::time::Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return Ok(child.wait_with_output().expect("output"));
        }
        if t0.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            return Err(TestCaseError::fail(format!("hang: powder {args:?}")));
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

/// The real binary on spoilt files and random command lines: exit code 0,
/// 1 or 2 (never a panic's 101 or a signal), a failure's stderr ends with
/// its one `error:` line naming the file, outputs absent after a failure.
#[test]
fn binary() {
    // A subprocess per case: a fiftieth of the long campaign's count.
    campaign_share(24, 50, job(), |job| {
        let dir = scratch();
        let d = dir.path();
        let s = |p: &Path| OsString::from(p);
        let (args, names, absent): (Vec<OsString>, Vec<PathBuf>, Vec<PathBuf>) = match &job {
            Job::Verify(dep, h) | Job::Export(dep, h) | Job::RunFrom(dep, h) => {
                let file = d.join("in.parquet");
                spoil(&frame_base(*dep), h, &file);
                match &job {
                    Job::Verify(..) => (vec!["verify".into(), s(&file)], vec![file], vec![]),
                    Job::Export(..) => {
                        let out = d.join("out.extxyz");
                        (
                            vec!["export".into(), s(&file), "--out".into(), s(&out)],
                            vec![file],
                            vec![out],
                        )
                    }
                    _ => {
                        let scene = d.join("from-file.toml");
                        std::fs::write(&scene, scene_from(&file)).unwrap();
                        let out = d.join("run");
                        (
                            vec!["run".into(), s(&scene), "--out".into(), s(&out)],
                            vec![file],
                            vec![out.join("manifest.json"), out.join("frames.parquet")],
                        )
                    }
                }
            }
            Job::Analyze(h) => {
                let rundir = d.join("run");
                copy_dir(&fixtures().run, &rundir);
                let file = rundir.join("frames.parquet");
                spoil(&fixtures().run.join("frames.parquet"), h, &file);
                (vec!["analyze".into(), s(&rundir)], vec![file], vec![])
            }
            Job::Manifest(e) => {
                let rundir = d.join("run");
                copy_dir(&fixtures().run, &rundir);
                let file = rundir.join("manifest.json");
                let b = std::fs::read(&file).unwrap();
                std::fs::write(&file, apply_bytes(b, e)).unwrap();
                (
                    vec!["analyze".into(), s(&rundir)],
                    vec![file, rundir],
                    vec![],
                )
            }
            Job::Args(a) => {
                // Deposits and runs of any size are `tests/issue_sizes.rs`'s
                // part (the memory bounds); here the parser and the readers.
                // (A NUL byte cannot be passed to a process at all.)
                if a.iter()
                    .any(|x| x == "deposit" || x == "run" || x.as_encoded_bytes().contains(&0))
                {
                    return Ok(());
                }
                (a.clone(), vec![], vec![])
            }
        };
        let o = powder_bounded(d, &args)?;
        let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
        let code = o.status.code();
        prop_assert!(
            matches!(code, Some(0..=2)),
            "exit {:?} (101: panic; none: a signal, such as an abort on memory): {stderr}",
            o.status
        );
        if code != Some(0) {
            let lines: Vec<&str> = stderr.lines().filter(|l| !l.trim().is_empty()).collect();
            let errors: Vec<&&str> = lines.iter().filter(|l| l.starts_with("error")).collect();
            // A missing subcommand prints the help (exit 2), not an error.
            let is_usage = errors.is_empty() && stderr.contains("Usage:");
            if !is_usage {
                prop_assert_eq!(errors.len(), 1, "one error line: {}", stderr);
                prop_assert!(
                    lines.last() == errors.first().copied(),
                    "error last: {}",
                    stderr
                );
                if !names.is_empty() {
                    let line = errors[0];
                    prop_assert!(
                        names
                            .iter()
                            .any(|n| line.contains(&n.display().to_string())),
                        "names none of {:?}: {}",
                        names,
                        line
                    );
                }
                for a in &absent {
                    prop_assert!(!a.exists(), "{} left after a failure", a.display());
                }
            }
        }
        no_temp_files(d)
    });
}
