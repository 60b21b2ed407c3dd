//! Writing a pass's table with its key: the typed columns `analysis` hands
//! back become arrow arrays, behind a `run_id` column, in a Parquet file
//! whose metadata holds the key; and the progress bar the passes report to.

use super::inputs::*;
use crate::progress::Progress;
use crate::store::{self, batch_of, keys};
use analysis::{Column, Pass, Table};
use anyhow::Result;
use arrow::array::{
    ArrayRef, BooleanArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use std::sync::{Arc, Mutex};

fn metadata(ctx: &RunInputs, pass: &Pass, table: &str, key: &Key) -> Vec<(String, String)> {
    vec![
        (
            keys::SCHEMA_VERSION.into(),
            store::SCHEMA_VERSION.to_string(),
        ),
        (keys::KIND.into(), table.into()),
        (keys::PROGRAM.into(), store::program()),
        (keys::RUN_ID.into(), ctx.run_id.clone()),
        (keys::BOX_LENGTH.into(), format!("{:?}", ctx.box_length)),
        (keys::PASS.into(), pass.name.into()),
        (keys::PASS_VERSION.into(), key.version.to_string()),
        (keys::PARAMS.into(), key.params.clone()),
        (keys::INPUT.into(), key.input.clone()),
    ]
}

/// A column as an arrow array.
fn array(c: &Column) -> ArrayRef {
    match c {
        Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
        Column::U64(v) => Arc::new(UInt64Array::from(v.clone())),
        Column::U32(v) => Arc::new(UInt32Array::from(v.clone())),
        Column::Bool(v) => Arc::new(BooleanArray::from(v.clone())),
        Column::Str(v) => Arc::new(StringArray::from_iter_values(v)),
    }
}

/// Writes one table of a pass, atomically, with the pass's key.
pub(super) fn write(ctx: &RunInputs, pass: &Pass, table: &Table, key: &Key) -> Result<()> {
    let mut all: Vec<(&str, ArrayRef)> = vec![(
        "run_id",
        Arc::new(StringArray::from(vec![ctx.run_id.as_str(); table.rows()])),
    )];
    all.extend(table.columns.iter().map(|(n, c)| (*n, array(c))));
    let batch: RecordBatch = batch_of(all, &[]);
    store::write_table_atomic(
        &table_path(&ctx.dir, table.name),
        batch.schema(),
        &[batch],
        &metadata(ctx, pass, table.name, key),
    )
}

/// The passes' progress, drawn by [`Progress`]: started by a pass, advanced
/// from its worker threads.
#[derive(Default)]
pub(super) struct Bar(Mutex<Option<(Progress, u64)>>);

impl analysis::compute::Progress for Bar {
    fn start(&self, label: &str, total: u64) {
        *self.0.lock().expect("progress lock") = Some((Progress::new(label, total), 0));
    }

    fn advance(&self) {
        if let Some((bar, done)) = self.0.lock().expect("progress lock").as_mut() {
            *done += 1;
            bar.update(*done, None);
        }
    }

    fn finish(&self) {
        if let Some((bar, _)) = self.0.lock().expect("progress lock").take() {
            bar.finish();
        }
    }
}
