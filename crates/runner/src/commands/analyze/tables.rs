//! Writing a pass's table with its key, and the small helpers the passes
//! share: columns from vectors, a parallel map over frames in frame order,
//! size histograms, one line of means, a typed column of a stored table.

use super::inputs::*;
use crate::progress::Progress;
use crate::store::{self, batch_of, keys};
use analysis::block_average;
use anyhow::{Context, Result, anyhow};
use arrow::array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array};
use packing_core::Packing;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::{Arc, Mutex};

pub(super) fn metadata(
    ctx: &RunInputs,
    pass: PassName,
    table: &str,
    key: &Key,
    l: f64,
) -> Vec<(String, String)> {
    vec![
        (
            keys::SCHEMA_VERSION.into(),
            store::SCHEMA_VERSION.to_string(),
        ),
        (keys::KIND.into(), table.into()),
        (keys::PROGRAM.into(), store::program()),
        (keys::RUN_ID.into(), ctx.run_id.clone()),
        (keys::BOX_LENGTH.into(), format!("{l:?}")),
        (keys::PASS.into(), pass.name().into()),
        (keys::PASS_VERSION.into(), key.version.to_string()),
        (keys::PARAMS.into(), key.params.clone()),
        (keys::INPUT.into(), key.input.clone()),
    ]
}

/// Writes one table of a pass.
pub(super) fn write(
    ctx: &RunInputs,
    pass: PassName,
    table: &str,
    key: &Key,
    l: f64,
    columns: Vec<(&str, ArrayRef)>,
) -> Result<()> {
    let mut all = vec![(
        "run_id",
        Arc::new(StringArray::from(vec![
            ctx.run_id.as_str();
            columns
                .first()
                .map_or(0, |c| c.1.len())
        ])) as ArrayRef,
    )];
    all.extend(columns);
    let batch: RecordBatch = batch_of(all, &[]);
    store::write_table_atomic(
        &table_path(&ctx.dir, table),
        batch.schema(),
        &[batch],
        &metadata(ctx, pass, table, key, l),
    )
}

pub(super) fn f64s(v: Vec<f64>) -> ArrayRef {
    Arc::new(Float64Array::from(v))
}

pub(super) fn u64s(v: Vec<u64>) -> ArrayRef {
    Arc::new(UInt64Array::from(v))
}

pub(super) fn u32s(v: Vec<u32>) -> ArrayRef {
    Arc::new(UInt32Array::from(v))
}

pub(super) fn strs(v: Vec<&str>) -> ArrayRef {
    Arc::new(StringArray::from(v))
}

/// Runs `f` on every frame in parallel, in frame order, with progress.
pub(super) fn per_frame<T: Send>(
    label: &str,
    frames: &[(u64, Packing)],
    f: impl Fn(u64, &Packing) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let progress = Mutex::new((Progress::new(label, frames.len() as u64), 0u64));
    let out = frames
        .par_iter()
        .map(|(c, p)| {
            let r = f(*c, p).with_context(|| format!("cycle {c}"));
            let mut g = progress.lock().expect("progress lock");
            g.1 += 1;
            let done = g.1;
            g.0.update(done, None);
            r
        })
        .collect::<Result<Vec<T>>>();
    progress.into_inner().expect("progress lock").0.finish();
    out
}

/// Long-format histograms of sizes per frame: (cycle, size, how many) rows,
/// sizes ascending within a frame.
pub(super) fn size_histograms(
    frames: impl Iterator<Item = (u64, Vec<usize>)>,
) -> (Vec<u64>, Vec<u64>, Vec<u64>) {
    let (mut cyc, mut size, mut count) = (vec![], vec![], vec![]);
    for (cycle, sizes) in frames {
        let mut hist: BTreeMap<usize, u64> = BTreeMap::new();
        for s in sizes {
            *hist.entry(s).or_default() += 1;
        }
        for (s, c) in hist {
            cyc.push(cycle);
            size.push(s as u64);
            count.push(c);
        }
    }
    (cyc, size, count)
}

pub(super) fn mean_line(name: &str, vals: &[f64]) -> String {
    if vals.len() < 2 {
        return String::new();
    }
    let s = block_average(vals);
    format!(
        "{name} = {:.4} +/- {:.4} (steady, {} frames)",
        s.mean, s.error, s.count
    )
}

/// A column of a table read back, by name.
pub(super) fn col<'a, T: 'static>(path: &Path, b: &'a RecordBatch, name: &str) -> Result<&'a T> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| {
            anyhow!(
                "{}: column `{name}` is missing or has the wrong type",
                path.display()
            )
        })
}
