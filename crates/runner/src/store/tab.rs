//! A stored table read whole, for the code that only reads a few columns
//! of small tables (the figures, the reports): numbers as floats, text as
//! strings, any column as display text.

use super::{column, numeric_values};
use anyhow::{Result, anyhow};
use arrow::array::{Array, StringArray};
use arrow::record_batch::RecordBatch;
use arrow::util::display::array_value_to_string;
use std::path::{Path, PathBuf};

/// A stored table's columns, read once.
pub struct Tab {
    path: PathBuf,
    batches: Vec<RecordBatch>,
}

impl Tab {
    /// The table at `path`, or `None` when there is no such file.
    pub fn load(path: &Path) -> Result<Option<Tab>> {
        if !path.exists() {
            return Ok(None);
        }
        let (_, batches) = super::read_table(path)?;
        Ok(Some(Tab {
            path: path.to_path_buf(),
            batches,
        }))
    }

    /// A numeric column, as floats.
    pub fn num(&self, name: &str) -> Result<Vec<f64>> {
        let mut v = Vec::new();
        for b in &self.batches {
            v.extend(numeric_values(&self.path, b, name)?);
        }
        Ok(v)
    }

    /// A text column.
    pub fn text(&self, name: &str) -> Result<Vec<String>> {
        let mut v = Vec::new();
        for b in &self.batches {
            let c = column::<StringArray>(&self.path, b, name)?;
            v.extend((0..c.len()).map(|r| c.value(r).to_string()));
        }
        Ok(v)
    }

    /// The column names, in the table's order.
    pub fn columns(&self) -> Vec<String> {
        self.batches.first().map_or(Vec::new(), |b| {
            b.schema()
                .fields()
                .iter()
                .map(|f| f.name().clone())
                .collect()
        })
    }

    /// Any column, each value as text (nulls empty): for grouping by values
    /// of any type.
    pub fn display(&self, name: &str) -> Result<Vec<String>> {
        let mut v = Vec::new();
        for b in &self.batches {
            let c = b
                .column_by_name(name)
                .ok_or_else(|| anyhow!("{}: column `{name}` is missing", self.path.display()))?;
            for r in 0..c.len() {
                v.push(array_value_to_string(c, r).unwrap_or_default());
            }
        }
        Ok(v)
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.batches.iter().map(|b| b.num_rows()).sum()
    }
}
