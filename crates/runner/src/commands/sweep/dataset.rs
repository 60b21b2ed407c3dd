//! The sweep's dataset (docs/data-format.md, "Sweeps"): under the sweep's
//! root, `tables/<table>/<run_id>.parquet` holds each point's copy of one
//! per-run table with the point's parameters as leading typed columns, so
//! that one glob reads a table across every point (and every sweep) with
//! polars, pyarrow or duckdb; `points.parquet` has a row per point and
//! `summary.parquet` the steady state of every point.

use super::spec::{Point, Sweep};
use crate::store::{self, keys};
use anyhow::{Context, Result, anyhow};
use arrow::array::{ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow::datatypes::{Field, Schema};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The per-run tables a dataset holds: the run's per-cycle tables, then
/// every analysis table.
pub fn tables() -> Vec<&'static str> {
    let mut t = vec!["cycles", "timings"];
    for p in analysis::PASSES {
        t.extend_from_slice(p.tables);
    }
    t
}

/// Where a run's table is.
fn source(run_dir: &Path, table: &str) -> PathBuf {
    store::RunDir(run_dir).table(table)
}

/// The folder of a table in the dataset.
pub fn table_dir(root: &Path, table: &str) -> PathBuf {
    store::DatasetDir(root).table(table)
}

/// The parameter columns every dataset file leads with: the point's index,
/// then the system's and the last stage's parameters (the stage the steady
/// state is measured in) and the total cycles, each `param_` and its scene
/// key (so that no table's own column, such as the `n` of P(n) or the
/// `eps` of the cycles table, is shadowed); `rows` copies of each.
fn parameter_columns(p: &Point, rows: usize) -> Vec<(&'static str, ArrayRef)> {
    let s = &p.scene;
    let st = s.stages.last().expect("a scene has stages");
    let f = |v: f64| -> ArrayRef { Arc::new(Float64Array::from(vec![v; rows])) };
    let u = |v: u64| -> ArrayRef { Arc::new(UInt64Array::from(vec![v; rows])) };
    let b = |v: bool| -> ArrayRef { Arc::new(BooleanArray::from(vec![v; rows])) };
    let mut columns = vec![
        ("point", u(p.index as u64)),
        ("param_n", u(s.n as u64)),
        ("param_box", f(s.box_length)),
        ("param_seed", u(s.seed)),
        ("param_eps", f(st.eps)),
        ("param_d", f(st.d)),
        ("param_e", f(st.e)),
        ("param_batch", u(st.batch)),
        ("param_lateral", b(st.lateral)),
        ("param_monte_carlo", b(st.monte_carlo)),
        (
            "param_stabilization",
            Arc::new(StringArray::from(vec![st.stabilization.name(); rows])),
        ),
        ("param_cycles", u(s.total_cycles())),
    ];
    // A bed with sizes: the keys of its sizes an axis can vary (NaN where
    // the scene has none). Left out for unit spheres, whose datasets keep
    // their columns.
    if !s.sizes.is_unit() {
        let width = match &s.sizes.distribution {
            Some(crate::scene::DistributionSpec::Lognormal { width, .. }) => *width,
            _ => f64::NAN,
        };
        let intruder = s.sizes.intruders.first().map_or(f64::NAN, |i| i.diameter);
        columns.push(("param_intruder_diameter", f(intruder)));
        columns.push(("param_sizes_width", f(width)));
    }
    columns
}

/// A batch with the point's parameters in front of `b`'s columns.
fn with_parameters(p: &Point, b: &RecordBatch) -> RecordBatch {
    let mut fields: Vec<Field> = Vec::new();
    let mut cols: Vec<ArrayRef> = Vec::new();
    for (name, a) in parameter_columns(p, b.num_rows()) {
        fields.push(Field::new(name, a.data_type().clone(), false));
        cols.push(a);
    }
    for (f, c) in b.schema().fields().iter().zip(b.columns()) {
        fields.push(Field::new(f.name(), f.data_type().clone(), f.is_nullable()));
        cols.push(c.clone());
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), cols).expect("columns of equal length")
}

fn metadata(table: &str, run_id: &str, input: &str) -> Vec<(String, String)> {
    vec![
        (
            keys::SCHEMA_VERSION.into(),
            store::SCHEMA_VERSION.to_string(),
        ),
        (keys::KIND.into(), format!("dataset:{table}")),
        (keys::PROGRAM.into(), store::program()),
        (keys::RUN_ID.into(), run_id.into()),
        (keys::INPUT.into(), input.into()),
    ]
}

/// Copies the point's tables into the dataset where the copy is missing or
/// was made from another version of the run's table; returns how many.
pub fn copy_point(root: &Path, p: &Point) -> Result<usize> {
    let run_dir = store::DatasetDir(root).run(&p.run_id());
    let mut copied = 0;
    for table in tables() {
        let src = source(&run_dir, table);
        if !src.exists() {
            continue; // a pass the run cannot give (sparse frames)
        }
        let input = format!("source:{}", store::fingerprint(&src)?);
        let dir = table_dir(root, table);
        let dst = store::DatasetDir(root).point_table(table, &p.run_id());
        if dst.exists()
            && store::read_metadata(&dst)
                .ok()
                .and_then(|m| m.get(keys::INPUT).cloned())
                .as_deref()
                == Some(input.as_str())
        {
            continue;
        }
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let (_, batches) = store::read_table(&src)?;
        let out: Vec<RecordBatch> = batches.iter().map(|b| with_parameters(p, b)).collect();
        let schema = match out.first() {
            Some(b) => b.schema(),
            None => continue,
        };
        store::write_table_atomic(&dst, schema, &out, &metadata(table, &p.run_id(), &input))?;
        copied += 1;
    }
    Ok(copied)
}

/// Removes the dataset files of runs that are no longer points of the
/// sweep (their run folders stay: a point that changes is a new run).
pub fn prune(root: &Path, sweep: &Sweep) -> Result<usize> {
    let keep: Vec<String> = sweep
        .points
        .iter()
        .map(|p| format!("{}.parquet", p.run_id()))
        .collect();
    let mut removed = 0;
    for table in tables() {
        let dir = table_dir(root, table);
        store::remove_stale_temps(&dir)?;
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let e = e.with_context(|| format!("cannot list {}", dir.display()))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if name.ends_with(".parquet") && !keep.contains(&name) {
                std::fs::remove_file(e.path())
                    .with_context(|| format!("cannot remove {}", e.path().display()))?;
                removed += 1;
            }
        }
    }
    Ok(removed)
}

/// What became of a point.
#[derive(Debug, Clone, PartialEq)]
pub struct PointStatus {
    /// "complete", "failed" or "pending" (not run: `--point` ran another).
    pub status: &'static str,
    /// Cycles stored.
    pub cycles_done: u64,
    /// The error of a failed point.
    pub error: Option<String>,
}

/// Writes `points.parquet` and `summary.parquet`.
pub fn write_tables(root: &Path, sweep: &Sweep, status: &[PointStatus]) -> Result<()> {
    let n = sweep.points.len();
    let run_ids: Vec<String> = sweep.points.iter().map(|p| p.run_id()).collect();
    let mut cols: Vec<(&str, ArrayRef)> = Vec::new();
    let params: Vec<Vec<(&'static str, ArrayRef)>> = sweep
        .points
        .iter()
        .map(|p| parameter_columns(p, 1))
        .collect();
    for k in 0..params.first().map_or(0, |c| c.len()) {
        let name = params[0][k].0;
        let parts: Vec<&dyn arrow::array::Array> = params.iter().map(|c| c[k].1.as_ref()).collect();
        cols.push((name, arrow::compute::concat(&parts)?));
    }
    cols.push(("run_id", Arc::new(StringArray::from(run_ids.clone()))));
    cols.push((
        "hash",
        Arc::new(StringArray::from(
            sweep
                .points
                .iter()
                .map(|p| p.hash.clone())
                .collect::<Vec<_>>(),
        )),
    ));
    cols.push((
        "status",
        Arc::new(StringArray::from(
            status.iter().map(|s| s.status).collect::<Vec<_>>(),
        )),
    ));
    cols.push((
        "cycles_done",
        Arc::new(UInt64Array::from(
            status.iter().map(|s| s.cycles_done).collect::<Vec<_>>(),
        )),
    ));
    // Wall seconds the run's cycles took (its timings table), the one
    // column that differs between two sweeps of the same points.
    let mut seconds = Vec::with_capacity(n);
    for p in &sweep.points {
        let path = store::RunDir(&store::DatasetDir(root).run(&p.run_id())).timings();
        let total = if path.exists() {
            let mut t = 0.0;
            for b in &store::read_table(&path)?.1 {
                t += store::numeric_values(&path, b, "seconds_total")?
                    .iter()
                    .sum::<f64>();
            }
            Some(t)
        } else {
            None
        };
        seconds.push(total);
    }
    cols.push(("seconds", Arc::new(Float64Array::from(seconds))));
    cols.push((
        "error",
        Arc::new(StringArray::from(
            status.iter().map(|s| s.error.clone()).collect::<Vec<_>>(),
        )),
    ));
    debug_assert_eq!(status.len(), n);
    let batch = store::batch_of(cols, &["seconds", "error"]);
    store::write_table_atomic(
        &store::DatasetDir(root).points(),
        batch.schema(),
        &[batch],
        &metadata("points", &sweep.name, "sweep"),
    )?;
    // The summary: every point's steady table, in point order.
    let mut batches = Vec::new();
    for p in &sweep.points {
        let path = store::DatasetDir(root).point_table("steady", &p.run_id());
        if path.exists() {
            batches.extend(store::read_table(&path)?.1);
        }
    }
    let summary = store::DatasetDir(root).summary();
    if let Some(first) = batches.first() {
        let schema = first.schema();
        let all = arrow::compute::concat_batches(&schema, &batches)?;
        store::write_table_atomic(
            &summary,
            schema,
            &[all],
            &metadata("summary", &sweep.name, "sweep"),
        )?;
    } else {
        // No point has a steady table now: an older summary would stand
        // beside this points table looking like its summary.
        match std::fs::remove_file(&summary) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(anyhow!("{}: cannot remove ({e})", summary.display()));
            }
            _ => {}
        }
    }
    Ok(())
}
