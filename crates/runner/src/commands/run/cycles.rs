//! The per-cycle tables: one row of `cycles.parquet` per cycle (the bulk
//! and surface measures and what each phase did), its writing and its
//! reading back on resume, and the row of `timings.parquet`. The columns of
//! `cycles.parquet` are defined once, in [`CYCLE_COLUMNS`], for both.

use crate::store::{self, batch_of, column};
use analysis::Homogeneity;
use anyhow::{Result, bail};
use arrow::array::{
    Array, ArrayRef, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema};
use packing_core::Packing;
use shake_sim::{ConsolidationReport, CycleReport, DilationReport, PhaseKind, StabilizationReport};
use std::path::Path;
use std::sync::Arc;

/// One row of `cycles.parquet`.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleRow {
    /// Cycle number (0 = the initial configuration).
    pub cycle: u64,
    /// Stage index (0 for the initial configuration too).
    pub stage: u32,
    /// Intensity of the stage (NaN for cycle 0).
    pub eps: f64,
    /// Bulk volume fraction after the cycle.
    pub phi_bulk: Option<f64>,
    /// Bulk mean coordination after the cycle.
    pub coordination_bulk: Option<f64>,
    /// Bulk slab bounds.
    pub slab: Option<(f64, f64)>,
    /// How phi varies with height in the bulk slab.
    pub homogeneity: Option<Homogeneity>,
    /// Pairs of spheres that support each other (0 for a deposit).
    pub mutual_supports: u64,
    /// Bed height z0.
    pub z0: f64,
    /// Surface width.
    pub sigma2: f64,
    /// The cycle's own diagnostics (None for cycle 0).
    pub report: Option<CycleReport>,
}

/// Bulk and surface measures of a configuration (parallel where it helps;
/// the values do not depend on the number of threads).
pub(super) fn measure(
    cycle: u64,
    stage: u32,
    eps: f64,
    p: &Packing,
    report: Option<CycleReport>,
) -> CycleRow {
    let m = analysis::measure_frame(cycle, p);
    let (v, c) = (m.volume.ok(), m.coordination.ok());
    CycleRow {
        cycle,
        stage,
        eps,
        phi_bulk: v.map(|v| v.phi),
        coordination_bulk: c.map(|c| c.mean),
        slab: v.map(|v| (v.slab.lo, v.slab.hi)),
        homogeneity: v.map(|v| v.homogeneity),
        mutual_supports: m.mutual_supports,
        z0: m.surface.z0,
        sigma2: m.surface.sigma2,
        report,
    }
}

pub(super) fn opt(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

/// N_MC of a cycle: 0 for a cycle without Monte Carlo, as the table has
/// always said (its other Monte Carlo columns are null there).
pub(super) fn mc_trials(c: &CycleReport) -> u64 {
    c.consolidation.map_or(0, |m| m.trials)
}

/// The columns of `cycles.parquet`, in stored order: name, type, and
/// whether it may be null. The one definition of the table: the writer
/// fills exactly these, the reader checks a file against them.
const CYCLE_COLUMNS: [(&str, DataType, bool); 25] = [
    ("run_id", DataType::Utf8, false),
    ("cycle", DataType::UInt64, false),
    ("stage", DataType::UInt32, false),
    ("eps", DataType::Float64, true),
    ("phi_bulk", DataType::Float64, true),
    ("coordination_bulk", DataType::Float64, true),
    ("slab_lo", DataType::Float64, true),
    ("slab_hi", DataType::Float64, true),
    ("phi_lower", DataType::Float64, true),
    ("phi_upper", DataType::Float64, true),
    ("phi_slope", DataType::Float64, true),
    ("z0", DataType::Float64, true),
    ("sigma2", DataType::Float64, true),
    ("phi_bed_dilated", DataType::Float64, true),
    ("phi_bed_consolidated", DataType::Float64, true),
    ("lateral_kept", DataType::UInt64, true),
    ("mc_trials", DataType::UInt64, true),
    ("mc_trials_per_sphere", DataType::Float64, true),
    ("mc_accepted", DataType::UInt64, true),
    ("mc_last_acceptance", DataType::Float64, true),
    ("settles", DataType::UInt64, true),
    ("resettles", DataType::UInt64, true),
    ("stabilization_passes", DataType::UInt64, true),
    ("settles_skipped", DataType::UInt64, true),
    ("mutual_supports", DataType::UInt64, false),
];

/// The columns of [`CYCLE_COLUMNS`] that runs made by earlier versions of
/// powder lack; a reader takes them as absent (their values null or 0).
const ADDED_LATER: [&str; 5] = [
    "phi_lower",
    "phi_upper",
    "phi_slope",
    "stabilization_passes",
    "settles_skipped",
];

/// A `cycles` batch in the current schema: a part written by an earlier
/// version of powder (a run started before an upgrade and resumed after
/// it) lacks the [`ADDED_LATER`] columns, which it gets as nulls, so that
/// its parts and the new ones join into one table. Any other difference is
/// an error naming the file and column.
pub(super) fn in_current_schema(path: &Path, b: &RecordBatch) -> Result<RecordBatch> {
    let schema = Arc::new(cycles_schema());
    if b.schema().fields() == schema.fields() {
        return Ok(b.clone());
    }
    let mut columns = Vec::new();
    for f in schema.fields() {
        match b.column_by_name(f.name()) {
            Some(c) if c.data_type() == f.data_type() => columns.push(c.clone()),
            None if ADDED_LATER.contains(&f.name().as_str()) => {
                columns.push(arrow::array::new_null_array(f.data_type(), b.num_rows()))
            }
            _ => bail!(
                "{}: column `{}` is missing or is not {}",
                path.display(),
                f.name(),
                f.data_type()
            ),
        }
    }
    Ok(RecordBatch::try_new(schema, columns)?)
}

/// The schema of `cycles.parquet`.
pub fn cycles_schema() -> Schema {
    Schema::new(
        CYCLE_COLUMNS
            .iter()
            .map(|(n, t, null)| Field::new(*n, t.clone(), *null))
            .collect::<Vec<_>>(),
    )
}

fn report(r: &CycleRow) -> Option<&CycleReport> {
    r.report.as_ref()
}

/// One column of `cycles.parquet` for `rows` (of a bed of `n` spheres).
fn cycle_column(name: &str, run_id: &str, n: usize, rows: &[CycleRow]) -> ArrayRef {
    let f = |g: &dyn Fn(&CycleRow) -> Option<f64>| -> ArrayRef {
        Arc::new(rows.iter().map(g).collect::<Float64Array>())
    };
    // A shaken cycle's count; null for cycle 0.
    let u = |g: &dyn Fn(&CycleReport) -> u64| -> ArrayRef {
        Arc::new(
            rows.iter()
                .map(|r| r.report.as_ref().map(g))
                .collect::<UInt64Array>(),
        )
    };
    match name {
        "run_id" => Arc::new(StringArray::from(vec![run_id; rows.len()])),
        "cycle" => Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.cycle))),
        "stage" => Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.stage))),
        "eps" => f(&|r| opt(r.eps)),
        "phi_bulk" => f(&|r| r.phi_bulk),
        "coordination_bulk" => f(&|r| r.coordination_bulk),
        "slab_lo" => f(&|r| r.slab.map(|s| s.0)),
        "slab_hi" => f(&|r| r.slab.map(|s| s.1)),
        "phi_lower" => f(&|r| r.homogeneity.map(|h| h.phi_lower)),
        "phi_upper" => f(&|r| r.homogeneity.map(|h| h.phi_upper)),
        "phi_slope" => f(&|r| r.homogeneity.map(|h| h.slope)),
        "z0" => f(&|r| opt(r.z0)),
        "sigma2" => f(&|r| opt(r.sigma2)),
        "phi_bed_dilated" => f(&|r| report(r).and_then(|c| c.dilation).map(|d| d.phi_bed)),
        "phi_bed_consolidated" => {
            f(&|r| report(r).and_then(|c| c.consolidation).map(|m| m.phi_bed))
        }
        "lateral_kept" => u(&|c| c.dilation.map_or(0, |d| d.lateral_kept)),
        "mc_trials" => u(&mc_trials),
        "mc_trials_per_sphere" => f(&|r| report(r).map(|c| mc_trials(c) as f64 / n as f64)),
        "mc_accepted" => u(&|c| c.consolidation.map_or(0, |m| m.accepted)),
        "mc_last_acceptance" => f(&|r| {
            report(r)
                .and_then(|c| c.consolidation)
                .map(|m| m.last_acceptance)
        }),
        "settles" => u(&|c| c.stabilization.map_or(0, |s| s.settles)),
        "resettles" => u(&|c| c.stabilization.map_or(0, |s| s.resettles)),
        "stabilization_passes" => u(&|c| c.stabilization.map_or(0, |s| s.passes)),
        "settles_skipped" => u(&|c| c.stabilization.map_or(0, |s| s.skipped)),
        "mutual_supports" => Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| r.mutual_supports),
        )),
        other => unreachable!("cycles.parquet has no column {other}"),
    }
}

/// `cycles.parquet` rows as a record batch.
pub fn cycles_batch(run_id: &str, n: usize, rows: &[CycleRow]) -> RecordBatch {
    let columns = CYCLE_COLUMNS
        .iter()
        .map(|(name, _, _)| cycle_column(name, run_id, n, rows))
        .collect();
    RecordBatch::try_new(Arc::new(cycles_schema()), columns)
        .expect("every column of the cycles schema, of its type and length")
}

pub(super) fn timings_batch(run_id: &str, cycle: u64, r: &CycleReport) -> RecordBatch {
    let total: f64 = r.seconds.iter().map(|(_, s)| s).sum();
    let col = |v: Option<f64>| -> ArrayRef { Arc::new(Float64Array::from(vec![v])) };
    batch_of(
        vec![
            ("run_id", Arc::new(StringArray::from(vec![run_id]))),
            ("cycle", Arc::new(UInt64Array::from(vec![cycle]))),
            ("seconds_dilation", col(r.seconds_of(PhaseKind::Dilation))),
            (
                "seconds_consolidation",
                col(r.seconds_of(PhaseKind::Consolidation)),
            ),
            (
                "seconds_stabilization",
                col(r.seconds_of(PhaseKind::Stabilization)),
            ),
            ("seconds_total", col(Some(total))),
        ],
        &[
            "seconds_dilation",
            "seconds_consolidation",
            "seconds_stabilization",
        ],
    )
}

/// Reads the cycle rows back from `cycles` parts or the consolidated table,
/// which must have the columns of [`CYCLE_COLUMNS`] with their types.
pub(super) fn read_cycle_rows(path: &Path) -> Result<Vec<CycleRow>> {
    let (_, batches) = store::read_table(path)?;
    let mut rows = Vec::new();
    for b in &batches {
        for (name, ty, _) in &CYCLE_COLUMNS {
            let found = b
                .schema()
                .field_with_name(name)
                .map(|f| f.data_type().clone());
            if found.is_err() && ADDED_LATER.contains(name) {
                continue;
            }
            if found.as_ref().ok() != Some(ty) {
                bail!(
                    "{}: column `{name}` is missing or is not {ty}",
                    path.display()
                );
            }
        }
        let get = |name: &str| column::<Float64Array>(path, b, name);
        let getu = |name: &str| column::<UInt64Array>(path, b, name);
        let stage = column::<UInt32Array>(path, b, "stage")?;
        let val = |a: &Float64Array, r: usize| a.is_valid(r).then(|| a.value(r));
        let (cycle, eps, phi, co, lo, hi, z0, s2) = (
            getu("cycle")?,
            get("eps")?,
            get("phi_bulk")?,
            get("coordination_bulk")?,
            get("slab_lo")?,
            get("slab_hi")?,
            get("z0")?,
            get("sigma2")?,
        );
        // Columns a run made before they existed does not have: read as
        // absent (null), so that such a run still resumes and reports.
        let opt_f = |name: &str| get(name).ok();
        let opt_u = |name: &str| getu(name).ok();
        let (hl, hu, hs) = (opt_f("phi_lower"), opt_f("phi_upper"), opt_f("phi_slope"));
        let (pd, pc, acc) = (
            get("phi_bed_dilated")?,
            get("phi_bed_consolidated")?,
            get("mc_last_acceptance")?,
        );
        let (lat, tr, ta, se, rs, ms) = (
            getu("lateral_kept")?,
            getu("mc_trials")?,
            getu("mc_accepted")?,
            getu("settles")?,
            getu("resettles")?,
            getu("mutual_supports")?,
        );
        let (passes, skipped) = (opt_u("stabilization_passes"), opt_u("settles_skipped"));
        for r in 0..b.num_rows() {
            // A shaken cycle's row; the Monte Carlo's columns are null when
            // the cycle had none.
            let report = lat.is_valid(r).then(|| CycleReport {
                dilation: val(pd, r).map(|phi_bed| DilationReport {
                    phi_bed,
                    lateral_kept: lat.value(r),
                }),
                consolidation: val(pc, r).map(|phi_bed| ConsolidationReport {
                    trials: tr.value(r),
                    accepted: ta.value(r),
                    last_acceptance: val(acc, r).unwrap_or(f64::NAN),
                    phi_bed,
                }),
                stabilization: Some(StabilizationReport {
                    settles: se.value(r),
                    resettles: rs.value(r),
                    passes: passes.map_or(0, |a| a.value(r)),
                    skipped: skipped.map_or(0, |a| a.value(r)),
                }),
                mutual_supports: ms.value(r),
                seconds: Vec::new(),
            });
            rows.push(CycleRow {
                cycle: cycle.value(r),
                stage: stage.value(r),
                eps: val(eps, r).unwrap_or(f64::NAN),
                phi_bulk: val(phi, r),
                coordination_bulk: val(co, r),
                slab: val(lo, r).zip(val(hi, r)),
                homogeneity: hl.and_then(|a| val(a, r)).map(|phi_lower| Homogeneity {
                    phi_lower,
                    phi_upper: hu.and_then(|a| val(a, r)).unwrap_or(f64::NAN),
                    slope: hs.and_then(|a| val(a, r)).unwrap_or(f64::NAN),
                }),
                mutual_supports: ms.value(r),
                z0: val(z0, r).unwrap_or(f64::NAN),
                sigma2: val(s2, r).unwrap_or(f64::NAN),
                report,
            });
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::datatypes::Schema;

    fn row(cycle: u64) -> CycleRow {
        CycleRow {
            cycle,
            stage: 0,
            eps: 0.5,
            phi_bulk: Some(0.55),
            coordination_bulk: Some(4.5),
            slab: Some((5.0, 13.0)),
            homogeneity: Some(Homogeneity {
                phi_lower: 0.56,
                phi_upper: 0.54,
                slope: -0.002,
            }),
            mutual_supports: 7,
            z0: 18.0,
            sigma2: 0.3,
            report: None,
        }
    }

    /// The table reads back what was written; and a table of a run made
    /// before the later columns existed reads too, with those absent.
    #[test]
    fn cycle_rows_read_back_with_or_without_the_later_columns() {
        let dir = tempfile::tempdir().unwrap();
        let rows = vec![row(0), row(1)];
        let b = cycles_batch("r", 100, &rows);
        let md = vec![
            (
                store::keys::SCHEMA_VERSION.to_string(),
                store::SCHEMA_VERSION.to_string(),
            ),
            (store::keys::KIND.to_string(), "cycles".to_string()),
        ];
        let now = dir.path().join("now.parquet");
        store::write_table_atomic(&now, b.schema(), std::slice::from_ref(&b), &md).unwrap();
        assert_eq!(read_cycle_rows(&now).unwrap(), rows);
        let keep: Vec<usize> = (0..b.num_columns())
            .filter(|&k| !ADDED_LATER.contains(&b.schema().field(k).name().as_str()))
            .collect();
        let old = b.project(&keep).unwrap();
        assert_eq!(old.num_columns(), b.num_columns() - ADDED_LATER.len());
        let before = dir.path().join("before.parquet");
        let schema: Arc<Schema> = old.schema();
        store::write_table_atomic(&before, schema, &[old], &md).unwrap();
        let back = read_cycle_rows(&before).unwrap();
        assert!(back.iter().all(|r| r.homogeneity.is_none()));
        assert_eq!(back[1].phi_bulk, Some(0.55));
        // A column that is required still is.
        let no_phi: Vec<usize> = (0..b.num_columns())
            .filter(|&k| b.schema().field(k).name() != "phi_bulk")
            .collect();
        let broken = dir.path().join("broken.parquet");
        let nb = b.project(&no_phi).unwrap();
        store::write_table_atomic(&broken, nb.schema(), &[nb], &md).unwrap();
        let e = read_cycle_rows(&broken).unwrap_err().to_string();
        assert!(e.contains("phi_bulk"), "{e}");
    }
}
