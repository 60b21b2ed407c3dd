//! Configurations in Parquet: the frame table (docs/data-format.md).
//!
//! One row per sphere per stored cycle. The file's key-value metadata says
//! that the file is ours (`powder.schema_version`), which kind of table it
//! holds, the box, the run's parameters and the program version. Files are
//! written to a temporary name beside the target, then renamed, so an
//! interrupted write never leaves a file that looks complete; the final
//! tables are also synced to disk, with their folder, before and after the
//! rename (`durable`), while the per-cycle parts, the checkpoint and the
//! manifest of a running run are not (a power cut may cost a run its resume
//! point, never a complete-looking file).

use crate::crash;
use anyhow::{Context, Result, anyhow};
use arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int32Array, RecordBatch, StringArray, UInt32Array,
    UInt64Array,
};
use arrow::datatypes::{DataType, Field, Schema, SchemaRef};
use packing_core::{Packing, Support};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod format;
mod layout;
mod read;
mod tab;
pub use format::*;
pub use layout::{DatasetDir, FIGURES, RunDir, default_dataset, default_deposit, default_run_dir};
pub use read::*;
pub use tab::Tab;

/// The program string stored in every file.
pub fn program() -> String {
    let scaled = packing_core::tolerance::SCALED;
    if scaled.is_empty() {
        format!("powder {}", env!("CARGO_PKG_VERSION"))
    } else {
        // A build of the accuracy study (packing-core's build.rs): every
        // file it writes says which tolerances it scaled.
        format!(
            "powder {} (tolerances: {scaled})",
            env!("CARGO_PKG_VERSION")
        )
    }
}

/// The frame table's schema; `sized` adds the `radius` column of a bed
/// with sizes (schema version [`SIZED_SCHEMA_VERSION`]).
pub fn frame_schema(sized: bool) -> SchemaRef {
    let mut fields = vec![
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
    ];
    if sized {
        fields.push(Field::new("radius", DataType::Float64, false));
    }
    Arc::new(Schema::new(fields))
}

/// One frame as a record batch of the frame schema: with the `radius`
/// column unless every sphere has the unit diameter (whose frames keep the
/// columns, and the bytes, they had before sizes).
pub fn frame_batch(run_id: &str, cycle: u64, p: &Packing) -> RecordBatch {
    let n = p.len();
    // Spheres first, then walls (see WALL_SUPPORT).
    let sup = |k: usize| -> UInt32Array {
        p.support
            .iter()
            .map(|s| {
                let spheres = s.spheres();
                match spheres.get(k) {
                    Some(id) => Some(id.0),
                    None => s
                        .walls()
                        .get(k - spheres.len())
                        .map(|&w| WALL_SUPPORT + w as u32),
                }
            })
            .collect()
    };
    let mut cols: Vec<ArrayRef> = vec![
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
    let sized = !p.all_unit();
    if sized {
        cols.push(Arc::new(Float64Array::from(p.radius.clone())));
    }
    RecordBatch::try_new(frame_schema(sized), cols).expect("frame columns match the frame schema")
}

/// The metadata every frame file carries; `sized` for the files of a bed
/// with sizes, whose frames have the `radius` column.
pub fn frame_metadata(
    run_id: &str,
    box_length: f64,
    params_json: &str,
    sized: bool,
) -> Vec<(String, String)> {
    let version = if sized {
        SIZED_SCHEMA_VERSION
    } else {
        SCHEMA_VERSION
    };
    vec![
        (keys::SCHEMA_VERSION.into(), version.to_string()),
        (keys::KIND.into(), "frames".into()),
        (keys::PROGRAM.into(), program()),
        (keys::BOX_LENGTH.into(), format!("{box_length:?}")),
        (keys::PARAMS.into(), params_json.into()),
        (keys::RUN_ID.into(), run_id.into()),
    ]
}

/// The content hash of a file (xxHash64 with seed 0, streamed), as 16 hex
/// digits: what the analysis keys and the sweep's dataset copies record as
/// their input.
pub fn fingerprint(path: &Path) -> Result<String> {
    use std::hash::Hasher;
    use std::io::Read;
    let mut f = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let mut h = twox_hash::XxHash64::with_seed(0);
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = f
            .read(&mut buf)
            .with_context(|| format!("{}: cannot read", path.display()))?;
        if n == 0 {
            break;
        }
        h.write(&buf[..n]);
    }
    Ok(format!("{:016x}", h.finish()))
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
pub fn write_atomic(
    path: &Path,
    durable: bool,
    fill: impl FnOnce(File) -> Result<File>,
) -> Result<()> {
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
