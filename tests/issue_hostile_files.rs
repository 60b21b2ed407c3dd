//! Regression tests for what the fuzzing campaign (`tests/fuzz.rs`) and the
//! review of the readers found: one test per defect, named for what broke,
//! each with a doc line on the cause.

#[allow(dead_code)]
#[path = "fuzz/harness.rs"]
mod harness;
#[allow(dead_code)]
#[path = "fuzz/hostile.rs"]
mod hostile;

use arrow::array::{ArrayRef, RecordBatch, UInt32Array};
use harness::{copy_dir, fixtures, scratch};
use packing_core::Packing;
use packing_core::geometry::Vec3;
use runner::commands::{analyze, run};
use runner::store;
use std::path::Path;
use std::sync::Arc;

type Frames = Vec<(String, u64, Packing)>;

/// The error of `r`, as the binary prints it.
fn err_of<T: std::fmt::Debug>(r: anyhow::Result<T>) -> String {
    let e = format!("{:#}", r.expect_err("an error"));
    assert!(!e.contains('\n'), "one line: {e}");
    e
}

/// The powder metadata of a file.
fn powder_md(path: &Path) -> Vec<(String, String)> {
    store::read_metadata(path)
        .unwrap()
        .into_iter()
        .filter(|(k, _)| k.starts_with("powder."))
        .collect()
}

/// Writes `dst`: the frames of `src` after `edit`.
fn edit_frames(src: &Path, dst: &Path, edit: impl FnOnce(&mut Frames)) {
    let md = powder_md(src);
    let mut frames = store::read_frames(src).unwrap().frames;
    edit(&mut frames);
    let batches: Vec<RecordBatch> = frames
        .iter()
        .map(|(r, c, p)| store::frame_batch(r, *c, p))
        .collect();
    store::write_table_atomic(dst, store::frame_schema(false), &batches, &md).unwrap();
}

/// Rewrites the table at `path` with column `name` replaced by `column`,
/// its powder metadata kept.
fn set_column(path: &Path, name: &str, column: impl FnOnce(usize) -> ArrayRef) {
    let md = powder_md(path);
    let (_, batches) = store::read_table(path).unwrap();
    let b = arrow::compute::concat_batches(&batches[0].schema(), &batches).unwrap();
    let k = b.schema().index_of(name).unwrap();
    let mut cols: Vec<ArrayRef> = b.columns().to_vec();
    cols[k] = column(b.num_rows());
    let b = RecordBatch::try_new(b.schema(), cols).unwrap();
    store::write_table_atomic(path, b.schema(), &[b], &md).unwrap();
}

fn run_scene(scene: &Path, out: &Path) -> anyhow::Result<std::process::ExitCode> {
    run::run(&run::Args {
        scene: scene.to_path_buf(),
        out: Some(out.to_path_buf()),
        threads: None,
    })
}

fn analyze_all(dir: &Path) -> anyhow::Result<std::process::ExitCode> {
    analyze::run(&analyze::Args {
        run_dir: dir.to_path_buf(),
        passes: vec![],
        force: false,
        from_cycle: None,
        threads: None,
    })
}

/// A copy of the fixture run (complete, analysed) in a scratch folder.
fn run_copy(d: &tempfile::TempDir) -> std::path::PathBuf {
    let dir = d.path().join("run");
    copy_dir(&fixtures().run, &dir);
    dir
}

/// A scene that starts from `file` (220 spheres in L = 4, one cycle).
fn scene_from(d: &Path, file: &Path) -> std::path::PathBuf {
    let scene = d.join("from-file.toml");
    std::fs::write(
        &scene,
        format!(
            "[system]\nn = 220\nbox = 4.0\nseed = 3\n[initial]\nkind = \"file\"\npath = \"{}\"\n\
             [[stage]]\neps = 0.3\ncycles = 1\n",
            file.display()
        ),
    )
    .unwrap();
    scene
}

/// An image counter of i32::MAX in a checkpoint made the Monte Carlo's i16
/// period shifts between neighbours overflow (a panic in
/// shake-sim's consolidate); the reader now bounds the counters.
#[test]
fn checkpoint_image_counter_at_i32_max_overflowed_the_monte_carlo() {
    let d = scratch();
    let dir = d.path().join("running");
    copy_dir(&fixtures().running, &dir);
    let ck = dir.join("checkpoint.parquet");
    edit_frames(&fixtures().running.join("checkpoint.parquet"), &ck, |f| {
        f[0].2.image[0] = [0, i32::MAX]
    });
    let e = err_of(run_scene(&fixtures().scene, &dir));
    assert!(
        e.contains(&ck.display().to_string()) && e.contains("image_y"),
        "{e}"
    );
}

/// A stage index past the scene's stages in a complete run's cycles.parquet
/// indexed past the stages when `powder run` printed its summary.
#[test]
fn cycles_table_stage_past_the_scenes_stages_panicked_in_the_summary() {
    let d = scratch();
    let dir = run_copy(&d);
    let path = dir.join("cycles.parquet");
    set_column(&path, "stage", |_| {
        Arc::new(UInt32Array::from(vec![0, 18, 0, 0]))
    });
    let e = err_of(run_scene(&fixtures().scene, &dir));
    assert!(
        e.contains("cycles.parquet") && e.contains("stage 18"),
        "{e}"
    );
}

/// The same stage index in a part of an interrupted run: the parts' rows
/// were not checked, and the run resumed with a row of no stage of its
/// scene (which its summary indexes the stages with).
#[test]
fn cycles_part_stage_past_the_scenes_stages_was_taken_on_resume() {
    let d = scratch();
    let dir = d.path().join("running");
    copy_dir(&fixtures().running, &dir);
    let path = std::fs::read_dir(dir.join("parts"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("cycles")
        })
        .min()
        .expect("a cycles part");
    set_column(&path, "stage", |rows| {
        Arc::new(UInt32Array::from(vec![18; rows]))
    });
    let e = err_of(run_scene(&fixtures().scene, &dir));
    assert!(
        e.contains(&path.display().to_string()) && e.contains("stage 18"),
        "{e}"
    );
}

/// A part holding another cycle's row (still within the scene's cycles)
/// was taken as it came, and its row stood beside the real one.
#[test]
fn cycles_part_of_another_cycle_was_taken_on_resume() {
    let d = scratch();
    let dir = d.path().join("running");
    copy_dir(&fixtures().running, &dir);
    let path = dir.join("parts").join("cycles-000000.parquet");
    set_column(&path, "cycle", |rows| {
        Arc::new(arrow::array::UInt64Array::from(vec![1u64; rows]))
    });
    let e = err_of(run_scene(&fixtures().scene, &dir));
    assert!(
        e.contains("cycles-000000.parquet") && e.contains("cycles [1]"),
        "{e}"
    );
}

/// Frames out of cycle order (or a cycle twice) were read as they came,
/// though analyze takes the steady window as a tail and pairs consecutive
/// cycles.
#[test]
fn frames_out_of_cycle_order_were_accepted() {
    let d = scratch();
    let src = fixtures().run.join("frames.parquet");
    for (name, edit) in [
        (
            "swapped",
            Box::new(|f: &mut Frames| f.swap(1, 2)) as Box<dyn FnOnce(&mut Frames)>,
        ),
        ("twice", Box::new(|f: &mut Frames| f[3].1 = 1)),
    ] {
        let file = d.path().join(format!("{name}.parquet"));
        edit_frames(&src, &file, edit);
        let e = err_of(store::read_frames(&file));
        assert!(e.contains("increasing cycle order"), "{name}: {e}");
    }
}

/// A frame of cycle u64::MAX before another made analyze overflow on
/// `cycle + 1` when it paired consecutive cycles for the displacements.
#[test]
fn frame_of_cycle_u64_max_overflowed_analyze() {
    let d = scratch();
    let dir = run_copy(&d);
    let file = dir.join("frames.parquet");
    edit_frames(&fixtures().run.join("frames.parquet"), &file, |f| {
        f[1].1 = u64::MAX
    });
    let e = err_of(analyze_all(&dir));
    assert!(
        e.contains(&file.display().to_string()) && e.contains("cycle"),
        "{e}"
    );
}

/// Two coincident centres made the holes pass fail with `cycle 0: Delaunay
/// triangulation failed`, an error that named no file.
#[test]
fn analyze_error_on_coincident_centres_named_no_file() {
    let d = scratch();
    let dir = run_copy(&d);
    let file = dir.join("frames.parquet");
    edit_frames(&fixtures().run.join("frames.parquet"), &file, |f| {
        // Two spheres of the bulk, where the holes pass triangulates.
        let p = &mut f[0].2;
        let near = |z: f64| {
            (0..p.len())
                .min_by(|&a, &b| (p.pos[a].z - z).abs().total_cmp(&(p.pos[b].z - z).abs()))
                .unwrap()
        };
        let (i, j) = (near(6.5), near(7.5));
        p.pos[j] = p.pos[i];
    });
    let e = err_of(analyze_all(&dir));
    assert!(
        e.contains(&file.display().to_string()) && e.contains("pass holes"),
        "{e}"
    );
}

/// An initial configuration with overlaps was refused with a count only
/// (`cycle 0 has 5 overlaps`), naming no sphere.
#[test]
fn overlapping_initial_configuration_was_refused_without_naming_spheres() {
    let d = scratch();
    let file = d.path().join("start.parquet");
    edit_frames(&fixtures().deposit, &file, |f| {
        let p = &mut f[0].2;
        p.pos[5] = p.pos[6] + Vec3::new(0.0, 0.0, 0.3);
    });
    let e = err_of(run_scene(
        &scene_from(d.path(), &file),
        &d.path().join("run"),
    ));
    assert!(e.contains(&file.display().to_string()), "{e}");
    assert!(e.contains("spheres 5 and 6 overlap by"), "{e}");
    assert!(harness::files_under(&d.path().join("run")).is_empty());
}

/// An initial configuration with a sphere floating above its supports was
/// accepted (only overlaps were checked), and the first cycle settled it
/// silently; a run never stabilizes its input (docs/data-format.md).
#[test]
fn unstable_initial_configuration_was_accepted() {
    let d = scratch();
    let file = d.path().join("start.parquet");
    let mut top = 0;
    edit_frames(&fixtures().deposit, &file, |f| {
        let p = &mut f[0].2;
        top = (0..p.len())
            .max_by(|&a, &b| p.pos[a].z.total_cmp(&p.pos[b].z))
            .unwrap();
        p.pos[top].z += 0.5;
    });
    let e = err_of(run_scene(
        &scene_from(d.path(), &file),
        &d.path().join("run"),
    ));
    assert!(e.contains(&format!("sphere {top} is not stable")), "{e}");
}

/// A negative compressed size in a column chunk of the footer hit an assert
/// in the parquet crate (`column start and length should not be negative`).
#[test]
fn negative_column_chunk_size_panicked_in_the_parquet_reader() {
    let d = scratch();
    let file = d.path().join("frames.parquet");
    let bytes = std::fs::read(&fixtures().deposit).unwrap();
    for size in [i32::MIN as i64, -1, 1 << 40] {
        std::fs::write(&file, hostile::with_chunk_size(&bytes, size)).unwrap();
        let e = err_of(store::read_frames(&file));
        assert!(e.contains("footer: column chunk `run_id`"), "{e}");
    }
}

/// A manifest whose scene has no stages made analyze slice its stages at
/// `len - 1` (a panic); manifests are now checked like scenes.
#[test]
fn manifest_without_stages_panicked_in_analyze() {
    let d = scratch();
    let dir = run_copy(&d);
    let path = dir.join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    m["scene"]["stages"] = serde_json::json!([]);
    std::fs::write(&path, m.to_string()).unwrap();
    let e = err_of(analyze_all(&dir));
    assert!(
        e.contains("manifest.json") && e.contains("scene.stages"),
        "{e}"
    );
}

/// Stages whose cycles add up past 2^64 passed the scene parser and
/// overflowed `Scene::total_cycles`.
#[test]
fn scene_cycles_adding_past_u64_overflowed() {
    let text = "[system]\nn = 10\nbox = 4.0\n\
        [[stage]]\neps = 0.1\ncycles = 9223372036854775807\n\
        [[stage]]\neps = 0.1\ncycles = 9223372036854775807\n\
        [[stage]]\neps = 0.1\ncycles = 9223372036854775807\n";
    let e = err_of(runner::scene::parse(text, Path::new("big.toml")));
    assert!(e.contains("big.toml") && e.contains("cycles"), "{e}");
}

/// A box length of 1e300 in a frame file's footer was trusted: the check's
/// cell grid then asked for an impossible allocation (an abort, not an
/// error). Run through the binary, since an abort ends the process.
#[test]
fn box_length_1e300_in_a_footer_aborted_verify() {
    let d = scratch();
    let file = d.path().join("frames.parquet");
    let bytes = std::fs::read(&fixtures().deposit).unwrap();
    let spoilt = hostile::with_metadata(&bytes, "powder.box_length", "1e300");
    std::fs::write(&file, spoilt).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_powder"))
        .arg("verify")
        .arg(&file)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("powder.box_length = \"1e300\": must be a number from 3 to "),
        "{stderr}"
    );
}

/// A corrupt page header (one byte of cycles.parquet set to 161) made the
/// parquet crate panic with "Decoder for dict should have been set" instead
/// of returning an error. Every offset of the file is tried with that byte:
/// no read may panic, and every error names the file.
#[test]
fn corrupt_page_panicked_in_the_parquet_decoder() {
    let d = scratch();
    let file = d.path().join("cycles.parquet");
    let bytes = std::fs::read(fixtures().run.join("cycles.parquet")).unwrap();
    let mut decoder_failures = 0;
    for at in 0..bytes.len() {
        let mut b = bytes.clone();
        b[at] = 161;
        std::fs::write(&file, &b).unwrap();
        let r = std::panic::catch_unwind(|| store::read_table(&file));
        let r = r.unwrap_or_else(|_| panic!("byte {at} = 161: the read panicked"));
        if let Err(e) = r {
            let e = format!("{e:#}");
            assert!(
                e.contains(&file.display().to_string()) && !e.contains('\n'),
                "{e}"
            );
            decoder_failures += e.contains("the Parquet decoder failed") as usize;
        }
    }
    eprintln!("{decoder_failures} offsets made the parquet decoder panic");
}

/// Every x set to a subnormal number (3.15e-309, found by the campaign at
/// 20,000 cases) defeated the exact predicates of the holes pass's
/// Delaunay triangulation, which then panicked on an internal invariant
/// ("adjacency is symmetric") instead of returning an error.
#[test]
fn subnormal_x_everywhere_panicked_in_the_delaunay_triangulation() {
    let d = scratch();
    let dir = run_copy(&d);
    let file = dir.join("frames.parquet");
    for x in [3.15122436084218e-309, 0.0] {
        edit_frames(&fixtures().run.join("frames.parquet"), &file, |f| {
            for (_, _, p) in f.iter_mut() {
                p.pos.iter_mut().for_each(|r| r.x = x);
            }
        });
        let r = std::panic::catch_unwind(|| analyze_all(&dir));
        let r = r.unwrap_or_else(|_| panic!("x = {x:e}: analyze panicked"));
        if let Err(e) = r {
            let e = format!("{e:#}");
            assert!(
                e.contains(&file.display().to_string()) && !e.contains('\n'),
                "{e}"
            );
            eprintln!("x = {x:e}: {e}");
        }
    }
}

/// A per-cycle part with a column of another type made the consolidation
/// fail inside arrow ("It is not possible to concatenate arrays of
/// different data types"), an error that named no file.
#[test]
fn mistyped_part_failed_consolidation_naming_no_file() {
    let d = scratch();
    let dir = d.path().join("running");
    copy_dir(&fixtures().running, &dir);
    let path = dir.join("parts/timings-000001.parquet");
    let md = powder_md(&path);
    let (_, batches) = store::read_table(&path).unwrap();
    let b = &batches[0];
    let k = b.schema().index_of("seconds_total").unwrap();
    let mut fields: Vec<arrow::datatypes::Field> = b
        .schema()
        .fields()
        .iter()
        .map(|f| f.as_ref().clone())
        .collect();
    fields[k] =
        arrow::datatypes::Field::new("seconds_total", arrow::datatypes::DataType::UInt32, true);
    let mut cols: Vec<ArrayRef> = b.columns().to_vec();
    cols[k] = Arc::new(UInt32Array::from(vec![7]));
    let schema = Arc::new(arrow::datatypes::Schema::new(fields));
    let b = RecordBatch::try_new(schema.clone(), cols).unwrap();
    store::write_table_atomic(&path, schema, &[b], &md).unwrap();
    let e = err_of(run_scene(&fixtures().scene, &dir));
    assert!(
        e.contains("timings-000001.parquet") && e.contains("seconds_total"),
        "{e}"
    );
    assert!(!dir.join("timings.parquet").exists());
}
