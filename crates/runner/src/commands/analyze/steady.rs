//! The steady-state summary: the per-frame columns of the other passes'
//! tables, read back, handed to `analysis::steady` for the long-table series
//! and the block averages, and written as `steady.parquet`.

use super::inputs::*;
use super::tables::*;
use crate::store;
use anyhow::{Context, Result, anyhow};
use arrow::array::{Float64Array, UInt32Array, UInt64Array};

/// The steady-state means of the per-frame tables: one row per quantity.
pub(super) fn steady(ctx: &RunInputs, key: &Key) -> Result<String> {
    let mut series: Vec<(String, Vec<(u64, f64)>)> = Vec::new();
    // Per-frame columns, each table read once: (column, quantity) pairs.
    let mut read = |table: &str, columns: &[(&str, &str)]| -> Result<()> {
        let path = table_path(&ctx.dir, table);
        let (_, batches) = store::read_table(&path)
            .with_context(|| format!("steady needs the {table} table (run its pass)"))?;
        for &(column, name) in columns {
            let mut v = Vec::new();
            for b in &batches {
                let c = col::<UInt64Array>(&path, b, "cycle")?;
                let x = b
                    .column_by_name(column)
                    .ok_or_else(|| anyhow!("{}: column `{column}` is missing", path.display()))?;
                let value = |r: usize| -> Option<f64> {
                    if let Some(a) = x.as_any().downcast_ref::<Float64Array>() {
                        Some(a.value(r))
                    } else {
                        x.as_any()
                            .downcast_ref::<UInt64Array>()
                            .map(|a| a.value(r) as f64)
                    }
                };
                for r in 0..b.num_rows() {
                    v.push((
                        c.value(r),
                        value(r).ok_or_else(|| {
                            anyhow!("{}: `{column}` is not numeric", path.display())
                        })?,
                    ));
                }
            }
            series.push((name.into(), v));
        }
        Ok(())
    };
    read("volume", &[("phi", "phi")])?;
    read("coordination", &[("mean", "c")])?;
    read("surface", &[("sigma2", "sigma2"), ("z0", "z0")])?;
    read("bridges", &[("pairs", "bridge_pairs")])?;
    // Per-frame P(n) and hole statistics, from their long tables.
    let cycles: Vec<u64> = series[0].1.iter().map(|r| r.0).collect();
    let mut pn = Vec::new();
    let path = table_path(&ctx.dir, "coordination_pn");
    for b in &store::read_table(&path)?.1 {
        let (c, n, f) = (
            col::<UInt64Array>(&path, b, "cycle")?,
            col::<UInt32Array>(&path, b, "n")?,
            col::<Float64Array>(&path, b, "fraction")?,
        );
        pn.extend((0..b.num_rows()).map(|r| (c.value(r), n.value(r), f.value(r))));
    }
    let mut radii = Vec::new();
    let path = table_path(&ctx.dir, "holes");
    for b in &store::read_table(&path)?.1 {
        let (c, r) = (
            col::<UInt64Array>(&path, b, "cycle")?,
            col::<Float64Array>(&path, b, "radius")?,
        );
        radii.extend((0..b.num_rows()).map(|k| (c.value(k), r.value(k))));
    }
    series.extend(analysis::steady::long_table_series(&cycles, &pn, &radii));
    let rows = analysis::steady::summarize(&series, ctx.from_cycle);
    let mut line = String::new();
    for r in rows
        .iter()
        .filter(|r| r.quantity == "phi" || r.quantity == "c")
    {
        line.push_str(&format!(
            "{} = {:.4} +/- {:.4}  ",
            r.quantity, r.value.mean, r.value.error
        ));
    }
    let q: Vec<&str> = rows.iter().map(|r| r.quantity.as_str()).collect();
    let mean = rows.iter().map(|r| r.value.mean).collect();
    let err = rows.iter().map(|r| r.value.error).collect();
    let n = rows.iter().map(|r| r.value.count as u64).collect();
    let first = rows.iter().map(|r| r.first_cycle).collect();
    let last = rows.iter().map(|r| r.last_cycle).collect();
    let l = ctx.box_length;
    write(
        ctx,
        PassName::Steady,
        "steady",
        key,
        l,
        vec![
            ("quantity", strs(q)),
            ("mean", f64s(mean)),
            ("error", f64s(err)),
            ("frames", u64s(n)),
            ("first_cycle", u64s(first)),
            ("last_cycle", u64s(last)),
        ],
    )?;
    Ok(format!("{}from cycle {}", line, ctx.from_cycle))
}
