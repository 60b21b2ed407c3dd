//! The run folder: its manifest (what the run is and how far it got), the
//! per-cycle parts and the checkpoint a killed run resumes from, and the
//! consolidation of the parts into the run's tables once the last cycle is
//! done. Every file is written through `store::write_atomic`.

use crate::crash;
use crate::scene::Scene;
use crate::store;
use anyhow::{Context, Result, anyhow, bail};
use arrow::array::RecordBatch;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// How far a run got.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RunStatus {
    /// Cycles remain (or the run was killed): `powder run` resumes it.
    Running,
    /// Every cycle is done and the tables are joined from their parts.
    Complete,
}

/// The run's manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    /// Table schema version.
    pub schema_version: u32,
    /// Program that wrote the run.
    pub program: String,
    /// The run id: `<scene>-seed<seed>`.
    pub run_id: String,
    /// Whether the run is going or done.
    pub status: RunStatus,
    /// Cycles completed.
    pub cycles_done: u64,
    /// Cycles the scene asks for.
    pub total_cycles: u64,
    /// The resolved scene.
    pub scene: Scene,
}

pub(super) fn manifest_path(dir: &Path) -> PathBuf {
    store::RunDir(dir).manifest()
}

/// Replaces the manifest (atomic). `durable` for the last one, which
/// declares the run complete: it must not reach the disk before the tables.
pub(super) fn write_manifest(dir: &Path, m: &Manifest, durable: bool) -> Result<()> {
    let text = serde_json::to_string_pretty(m)?;
    store::write_bytes(&manifest_path(dir), text.as_bytes(), durable)
}

/// Reads a run folder's manifest, if there is one.
pub fn read_manifest(dir: &Path) -> Result<Option<Manifest>> {
    let path = manifest_path(dir);
    if !path.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| {
        anyhow!(
            "{}: not a powder manifest ({})",
            path.display(),
            store::one_line(e)
        )
    })?;
    check_manifest(&m).map_err(|e| anyhow!("{}: field {e}", path.display()))?;
    Ok(Some(m))
}

/// What a manifest must hold for a run or an analysis to trust it: the
/// fields `powder run` writes, in their ranges.
pub(super) fn check_manifest(m: &Manifest) -> std::result::Result<(), String> {
    if m.schema_version != store::SCHEMA_VERSION {
        return Err(format!(
            "schema_version = {}: this powder reads version {}",
            m.schema_version,
            store::SCHEMA_VERSION
        ));
    }
    m.scene.check().map_err(|e| format!("scene.{e}"))?;
    if m.total_cycles != m.scene.total_cycles() {
        return Err(format!(
            "total_cycles = {}: the scene's stages hold {}",
            m.total_cycles,
            m.scene.total_cycles()
        ));
    }
    if m.cycles_done > m.total_cycles {
        return Err(format!(
            "cycles_done = {}: more than total_cycles = {}",
            m.cycles_done, m.total_cycles
        ));
    }
    Ok(())
}

pub(super) fn part(dir: &Path, table: &str, cycle: u64) -> PathBuf {
    store::RunDir(dir).part(table, cycle)
}

/// Writes one cycle's part of a table (atomic; not synced: a killed process
/// leaves it either whole or absent, which is all resuming needs).
pub(super) fn write_part(
    dir: &Path,
    table: &str,
    cycle: u64,
    batch: RecordBatch,
    md: &[(String, String)],
) -> Result<()> {
    store::write_table(
        &part(dir, table, cycle),
        batch.schema(),
        &[batch],
        md,
        false,
    )
}

/// Replaces the checkpoint with the configuration just completed (atomic,
/// like the parts).
pub(super) fn write_checkpoint(
    path: &Path,
    frame: RecordBatch,
    md: &[(String, String)],
) -> Result<()> {
    store::write_table(path, frame.schema(), &[frame], md, false)
}

/// Cycles of the parts of `table` present in the run folder, sorted.
pub(super) fn part_cycles(dir: &Path, table: &str) -> Result<Vec<u64>> {
    let pdir = store::RunDir(dir).parts();
    let mut out = Vec::new();
    if !pdir.exists() {
        return Ok(out);
    }
    for e in std::fs::read_dir(&pdir).with_context(|| format!("cannot list {}", pdir.display()))? {
        let name = e?.file_name().to_string_lossy().into_owned();
        if let Some(c) = name
            .strip_prefix(&format!("{table}-"))
            .and_then(|s| s.strip_suffix(".parquet"))
            && let Ok(c) = c.parse()
        {
            out.push(c);
        }
    }
    out.sort();
    Ok(out)
}

/// Removes what a complete run no longer needs: the parts, the checkpoint
/// and any temporary file. Also called when a run is found complete, in
/// case the process that completed it was killed before it got here.
pub(super) fn remove_leftovers(dir: &Path) -> Result<()> {
    let parts = store::RunDir(dir).parts();
    if parts.exists() {
        std::fs::remove_dir_all(&parts)
            .with_context(|| format!("cannot remove {}", parts.display()))?;
    }
    crash::point("run.parts-removed")?;
    let checkpoint = store::RunDir(dir).checkpoint();
    if checkpoint.exists() {
        std::fs::remove_file(&checkpoint)
            .with_context(|| format!("cannot remove {}", checkpoint.display()))?;
    }
    crash::point("run.checkpoint-removed")?;
    store::remove_stale_temps(dir)
}

/// Joins the parts of each table into one file, in cycle order.
pub(super) fn join_parts(dir: &Path, md: &dyn Fn(&str) -> Vec<(String, String)>) -> Result<()> {
    for table in ["frames", "cycles", "timings"] {
        let mut batches: Vec<RecordBatch> = Vec::new();
        let mut first_part: Option<PathBuf> = None;
        for c in part_cycles(dir, table)? {
            let path = part(dir, table, c);
            if table == "frames" {
                // A part becomes frames.parquet: it gets a frame file's checks.
                store::read_frames(&path)?;
            }
            let (_, mut b) = store::read_table(&path)?;
            if table == "cycles" {
                // A part of an earlier version gets the columns added since.
                b = b
                    .iter()
                    .map(|x| super::cycles::in_current_schema(&path, x))
                    .collect::<Result<_>>()?;
            }
            // Parts of one table are joined: their columns must agree.
            if let (Some(f), Some(fp)) = (batches.first(), &first_part)
                && let Some(x) = b.iter().find(|x| x.schema() != f.schema())
            {
                bail!(
                    "{}: columns {} differ from those of {}",
                    path.display(),
                    first_difference(&x.schema(), &f.schema()),
                    fp.display()
                );
            }
            first_part.get_or_insert(path);
            batches.extend(b);
        }
        let Some(first) = batches.first() else {
            continue;
        };
        let schema = first.schema();
        // Few large row groups: one batch per table.
        let all = arrow::compute::concat_batches(&schema, &batches)?;
        store::write_table(
            &store::RunDir(dir).run_table(table),
            schema,
            &[all],
            &md(table),
            true,
        )?;
    }
    Ok(())
}

/// The first column where two schemas differ, for errors.
pub(super) fn first_difference(
    a: &arrow::datatypes::Schema,
    b: &arrow::datatypes::Schema,
) -> String {
    let show = |f: Option<&Arc<arrow::datatypes::Field>>| {
        f.map_or("none".to_string(), |f| {
            format!("`{}` {}", f.name(), f.data_type())
        })
    };
    let k = (0..a.fields().len().max(b.fields().len()))
        .find(|&k| a.fields().get(k) != b.fields().get(k))
        .unwrap_or(0);
    format!(
        "(column {k}: {} where the other has {})",
        show(a.fields().get(k)),
        show(b.fields().get(k))
    )
}
