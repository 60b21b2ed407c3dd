//! Configurations in Parquet: the frame table (docs/data-format.md).
//!
//! One row per sphere per stored cycle. The file's key-value metadata says
//! that the file is ours (`powder.schema_version`), which kind of table it
//! holds, the box, the run's parameters and the program version. Files are
//! written to a temporary name beside the target, synced, then renamed, so an
//! interrupted write never leaves a file that looks complete.

use crate::crash;
use anyhow::{Context, Result, anyhow, bail};
use arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int32Array, RecordBatch, StringArray, UInt32Array,
    UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use packing_core::geometry::Vec3;
use packing_core::{Packing, PeriodicBox, SphereId, Support};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Version of the table schemas written by this program. Bumped on any
/// change of columns or of their meaning.
pub const SCHEMA_VERSION: u32 = 1;

/// Metadata keys.
pub mod keys {
    /// Schema version; its presence marks the file as ours.
    pub const SCHEMA_VERSION: &str = "powder.schema_version";
    /// Table kind: `frames`, `cycles`, or an analysis pass name.
    pub const KIND: &str = "powder.kind";
    /// `powder <version>`.
    pub const PROGRAM: &str = "powder.program";
    /// Box repeat length L.
    pub const BOX_LENGTH: &str = "powder.box_length";
    /// The run's parameters, JSON.
    pub const PARAMS: &str = "powder.params";
    /// The run id.
    pub const RUN_ID: &str = "powder.run_id";
    /// Analysis tables: the pass that wrote the table.
    pub const PASS: &str = "powder.pass";
    /// Analysis tables: the version of that pass.
    pub const PASS_VERSION: &str = "powder.pass_version";
    /// Analysis tables: what the table was computed from (content hash of
    /// the frames, or the keys of the tables summarized).
    pub const INPUT: &str = "powder.input";
}

/// The program string stored in every file.
pub fn program() -> String {
    format!("powder {}", env!("CARGO_PKG_VERSION"))
}

/// The frame table's schema.
pub fn frame_schema() -> SchemaRef {
    Arc::new(Schema::new(vec![
        Field::new("run_id", DataType::Utf8, false),
        Field::new("cycle", DataType::UInt64, false),
        Field::new("id", DataType::UInt32, false),
        Field::new("x", DataType::Float64, false),
        Field::new("y", DataType::Float64, false),
        Field::new("z", DataType::Float64, false),
        Field::new("image_x", DataType::Int32, false),
        Field::new("image_y", DataType::Int32, false),
        Field::new("on_base", DataType::Boolean, false),
        Field::new("support_a", DataType::UInt32, true),
        Field::new("support_b", DataType::UInt32, true),
        Field::new("support_c", DataType::UInt32, true),
    ]))
}

/// One frame as a record batch of the frame schema.
pub fn frame_batch(run_id: &str, cycle: u64, p: &Packing) -> RecordBatch {
    let n = p.len();
    let sup = |k: usize| -> UInt32Array {
        p.support
            .iter()
            .map(|s| s.spheres().get(k).map(|id| id.0))
            .collect()
    };
    let cols: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(vec![run_id; n])),
        Arc::new(UInt64Array::from(vec![cycle; n])),
        Arc::new(UInt32Array::from_iter_values(0..n as u32)),
        Arc::new(Float64Array::from_iter_values(p.pos.iter().map(|r| r.x))),
        Arc::new(Float64Array::from_iter_values(p.pos.iter().map(|r| r.y))),
        Arc::new(Float64Array::from_iter_values(p.pos.iter().map(|r| r.z))),
        Arc::new(Int32Array::from_iter_values(p.image.iter().map(|m| m[0]))),
        Arc::new(Int32Array::from_iter_values(p.image.iter().map(|m| m[1]))),
        Arc::new(BooleanArray::from_iter(
            p.support.iter().map(|s| Some(*s == Support::Base)),
        )),
        Arc::new(sup(0)),
        Arc::new(sup(1)),
        Arc::new(sup(2)),
    ];
    RecordBatch::try_new(frame_schema(), cols).expect("frame columns match the frame schema")
}

/// The metadata every frame file carries.
pub fn frame_metadata(run_id: &str, box_length: f64, params_json: &str) -> Vec<(String, String)> {
    vec![
        (keys::SCHEMA_VERSION.into(), SCHEMA_VERSION.to_string()),
        (keys::KIND.into(), "frames".into()),
        (keys::PROGRAM.into(), program()),
        (keys::BOX_LENGTH.into(), format!("{box_length:?}")),
        (keys::PARAMS.into(), params_json.into()),
        (keys::RUN_ID.into(), run_id.into()),
    ]
}

/// A temporary path beside `path`, unique to this process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Whether `name` is one of our temporary names (`.<name>.tmp-<pid>`).
fn is_temp_name(name: &str) -> bool {
    name.starts_with('.') && name.contains(".tmp-")
}

/// Removes the temporary files that a killed process left in `dir` (they
/// are never under a final name, so they are only litter). A folder takes
/// one writer at a time, so any temporary file found is a dead one's.
pub fn remove_stale_temps(dir: &Path) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(()); // no folder, nothing left over
    };
    for e in entries {
        let e = e.with_context(|| format!("cannot list {}", dir.display()))?;
        if is_temp_name(&e.file_name().to_string_lossy()) {
            std::fs::remove_file(e.path())
                .with_context(|| format!("cannot remove {}", e.path().display()))?;
        }
    }
    Ok(())
}

/// Syncs a folder, so that the renames into it survive a power loss.
pub fn sync_dir(dir: &Path) -> Result<()> {
    File::open(dir)
        .and_then(|d| d.sync_all())
        .with_context(|| format!("cannot sync folder {}", dir.display()))
}

/// Writes record batches of `schema` to `path` atomically (temporary file,
/// fsync, rename), with zstd compression and the given key-value metadata.
pub fn write_table_atomic(
    path: &Path,
    schema: SchemaRef,
    batches: &[RecordBatch],
    metadata: &[(String, String)],
) -> Result<()> {
    write_table(path, schema, batches, metadata, true)
}

/// Writes a table atomically (temporary file, rename). With `durable` the
/// data is synced to disk before the rename and the folder after it, so it
/// also survives a power loss; without, it survives the process being
/// killed at any instant, which is all the run's per-cycle parts need.
pub fn write_table(
    path: &Path,
    schema: SchemaRef,
    batches: &[RecordBatch],
    metadata: &[(String, String)],
    durable: bool,
) -> Result<()> {
    write_atomic(path, durable, |file| {
        let kv = metadata
            .iter()
            .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
            .collect();
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(3)?))
            .set_key_value_metadata(Some(kv))
            .build();
        let mut w = ArrowWriter::try_new(file, schema, Some(props)).map_err(parquet_error)?;
        for b in batches {
            w.write(b).map_err(parquet_error)?;
        }
        w.into_inner().map_err(parquet_error)
    })
}

/// A Parquet writer's error as the binary prints it. An I/O error (a full
/// disk) comes wrapped as `External: <error>` whose source is the same
/// error again, which would print twice: unwrap it.
fn parquet_error(e: parquet::errors::ParquetError) -> anyhow::Error {
    match e {
        parquet::errors::ParquetError::External(inner) => anyhow!("{inner}"),
        other => anyhow::Error::new(other),
    }
}

/// Writes `bytes` to `path` atomically, like [`write_table`].
pub fn write_bytes(path: &Path, bytes: &[u8], durable: bool) -> Result<()> {
    write_atomic(path, durable, |mut file| {
        std::io::Write::write_all(&mut file, bytes)?;
        Ok(file)
    })
}

/// The one way files are written: `fill` writes the temporary file (and
/// hands it back), which is then synced if `durable`, renamed into place,
/// and its folder synced if `durable`. On an error the temporary file is
/// removed and the error names `path` (one line, as the binary prints it).
/// Each step is a crash point for the tests ([`crate::crash`]).
fn write_atomic(path: &Path, durable: bool, fill: impl FnOnce(File) -> Result<File>) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create folder {}", dir.display()))?;
    let cannot_write = || format!("cannot write {}", path.display());
    crash::file_point(path, "begin").with_context(cannot_write)?;
    let tmp = temp_path(path);
    let result = (|| -> Result<()> {
        let file =
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?;
        crash::file_point(path, "temp-created")?;
        let file = fill(file)?;
        crash::file_point(path, "temp-written")?;
        if durable {
            file.sync_all()?;
            crash::file_point(path, "synced")?;
        }
        Ok(())
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(e.context(cannot_write()));
    }
    if let Err(e) = std::fs::rename(&tmp, path) {
        let _ = std::fs::remove_file(&tmp);
        return Err(anyhow!(e).context(format!("cannot move {} into place", path.display())));
    }
    crash::file_point(path, "renamed").with_context(cannot_write)?;
    if durable {
        sync_dir(dir)?;
        crash::file_point(path, "dir-synced").with_context(cannot_write)?;
    }
    Ok(())
}

/// A frame file read back.
#[derive(Debug, Clone)]
pub struct StoredFrames {
    /// The file's key-value metadata.
    pub metadata: BTreeMap<String, String>,
    /// The frames, in file order: (run id, cycle, packing).
    pub frames: Vec<(String, u64, Packing)>,
}

fn metadata_of(path: &Path, kv: Option<&Vec<KeyValue>>) -> Result<BTreeMap<String, String>> {
    let md: BTreeMap<String, String> = kv
        .into_iter()
        .flatten()
        .filter_map(|k| k.value.clone().map(|v| (k.key.clone(), v)))
        .collect();
    match md.get(keys::SCHEMA_VERSION) {
        None => bail!(
            "{}: not a powder file (no {} in its metadata)",
            path.display(),
            keys::SCHEMA_VERSION
        ),
        Some(v) if v.parse::<u32>().ok() != Some(SCHEMA_VERSION) => {
            bail!(
                "{}: schema version {v} is not the supported version {SCHEMA_VERSION}",
                path.display()
            )
        }
        Some(_) => Ok(md),
    }
}

fn column<'a, T: 'static>(path: &Path, b: &'a RecordBatch, name: &str) -> Result<&'a T> {
    b.column_by_name(name)
        .ok_or_else(|| anyhow!("{}: column `{name}` is missing", path.display()))?
        .as_any()
        .downcast_ref::<T>()
        .ok_or_else(|| anyhow!("{}: column `{name}` has the wrong type", path.display()))
}

/// Reads a frame file: every frame, as packings. Checks that the file is
/// ours, of kind `frames`, with the expected columns and sane values (finite
/// positions, ids 0..n in order within each frame, supports among the ids).
pub fn read_frames(path: &Path) -> Result<StoredFrames> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| anyhow!("{}: not a readable Parquet file ({e})", path.display()))?;
    let metadata = metadata_of(
        path,
        builder.metadata().file_metadata().key_value_metadata(),
    )?;
    let kind = metadata.get(keys::KIND).map(String::as_str).unwrap_or("");
    if kind != "frames" {
        bail!("{}: holds a `{kind}` table, not frames", path.display());
    }
    let l: f64 = metadata
        .get(keys::BOX_LENGTH)
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            anyhow!(
                "{}: metadata field {} is missing or not a number",
                path.display(),
                keys::BOX_LENGTH
            )
        })?;
    let bbox = PeriodicBox::new(l).map_err(|e| {
        anyhow!(
            "{}: metadata field {}: {e}",
            path.display(),
            keys::BOX_LENGTH
        )
    })?;
    let reader = builder
        .build()
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let mut frames: Vec<(String, u64, Packing)> = Vec::new();
    for batch in reader {
        let b = batch.map_err(|e| anyhow!("{}: corrupt data ({e})", path.display()))?;
        let run = column::<StringArray>(path, &b, "run_id")?;
        let cycle = column::<UInt64Array>(path, &b, "cycle")?;
        let id = column::<UInt32Array>(path, &b, "id")?;
        let (x, y, z) = (
            column::<Float64Array>(path, &b, "x")?,
            column::<Float64Array>(path, &b, "y")?,
            column::<Float64Array>(path, &b, "z")?,
        );
        let (ix, iy) = (
            column::<Int32Array>(path, &b, "image_x")?,
            column::<Int32Array>(path, &b, "image_y")?,
        );
        let on_base = column::<BooleanArray>(path, &b, "on_base")?;
        let sups = [
            column::<UInt32Array>(path, &b, "support_a")?,
            column::<UInt32Array>(path, &b, "support_b")?,
            column::<UInt32Array>(path, &b, "support_c")?,
        ];
        for r in 0..b.num_rows() {
            let (rid, cyc) = (run.value(r), cycle.value(r));
            let start_new = frames
                .last()
                .is_none_or(|(fr, fc, _)| *fc != cyc || fr != rid);
            if start_new {
                frames.push((rid.to_string(), cyc, Packing::new(bbox)));
            }
            let p = &mut frames.last_mut().expect("a frame was just pushed").2;
            if id.value(r) as usize != p.len() {
                bail!(
                    "{}: row {r}: sphere id {} out of order in cycle {cyc} (expected {})",
                    path.display(),
                    id.value(r),
                    p.len()
                );
            }
            let pos = Vec3::new(x.value(r), y.value(r), z.value(r));
            if !(pos.x.is_finite() && pos.y.is_finite() && pos.z.is_finite()) {
                bail!(
                    "{}: row {r}: sphere {} has a non-finite position",
                    path.display(),
                    id.value(r)
                );
            }
            if !(0.0..l).contains(&pos.x) || !(0.0..l).contains(&pos.y) {
                bail!(
                    "{}: row {r}: sphere {} has x or y outside [0, L)",
                    path.display(),
                    id.value(r)
                );
            }
            let support = if on_base.value(r) {
                Support::Base
            } else if sups.iter().all(|s| s.is_valid(r)) {
                let mut t = [0u32; 3];
                for k in 0..3 {
                    t[k] = sups[k].value(r);
                }
                Support::Spheres(t.map(SphereId))
            } else {
                Support::None
            };
            p.pos.push(pos);
            p.image.push([ix.value(r), iy.value(r)]);
            p.support.push(support);
        }
    }
    for (_, cyc, p) in &frames {
        let n = p.len() as u32;
        if let Some(bad) = p
            .support
            .iter()
            .flat_map(|s| s.spheres())
            .find(|s| s.0 >= n)
        {
            bail!(
                "{}: cycle {cyc}: support id {} is not a sphere of the frame",
                path.display(),
                bad.0
            );
        }
    }
    if frames.is_empty() {
        bail!("{}: holds no frames", path.display());
    }
    Ok(StoredFrames { metadata, frames })
}

/// Reads only the key-value metadata of a Parquet file of ours (the footer).
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, String>> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| anyhow!("{}: not a readable Parquet file ({e})", path.display()))?;
    metadata_of(
        path,
        builder.metadata().file_metadata().key_value_metadata(),
    )
}

/// Reads every record batch of a Parquet file of ours, with its metadata.
pub fn read_table(path: &Path) -> Result<(BTreeMap<String, String>, Vec<RecordBatch>)> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file)
        .map_err(|e| anyhow!("{}: not a readable Parquet file ({e})", path.display()))?;
    let md = metadata_of(
        path,
        builder.metadata().file_metadata().key_value_metadata(),
    )?;
    let reader = builder
        .build()
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    let batches = reader
        .collect::<std::result::Result<Vec<_>, _>>()
        .map_err(|e| anyhow!("{}: corrupt data ({e})", path.display()))?;
    Ok((md, batches))
}

/// A record batch from named columns; `nullable` lists the columns that may
/// hold nulls (the others must not).
pub fn batch_of(columns: Vec<(&str, ArrayRef)>, nullable: &[&str]) -> RecordBatch {
    let fields: Vec<Field> = columns
        .iter()
        .map(|(n, a)| Field::new(*n, a.data_type().clone(), nullable.contains(n)))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    RecordBatch::try_new(schema, columns.into_iter().map(|(_, a)| a).collect())
        .expect("columns of equal length")
}
