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

/// The largest box a stored file may claim: the largest a run accepts on
/// this machine (see [`crate::limits`]), whose two cell grids cover the box's
/// L x L columns even when they are empty (1.1 kB a column). A footer that
/// claims more is refused rather than trusted; on a machine of 24 GB this is
/// about L = 4000.
pub fn max_box_length() -> f64 {
    let per_column = packing_core::GridSize::of(1.0, 1.0, 0.0).bytes;
    (crate::limits::memory_budget() / (2.0 * per_column)).sqrt()
}

/// The most rows a table may declare in its footer: a frame row takes about
/// 110 bytes once read (arrow's columns and the packing), so a read stays
/// within the memory a run may use ([`crate::limits::memory_budget`]); on a
/// machine of 24 GB, 1.7e8 rows (N = 10^6 over 170 stored frames).
pub fn max_rows() -> i64 {
    (crate::limits::memory_budget() / 110.0) as i64
}

/// The largest image counter a stored sphere may have. A sphere drifts a
/// few periods over thousands of cycles; the Monte Carlo keeps the periods
/// between two neighbours' unwrapped positions in an `i16`
/// (`shake_sim::consolidate`), so counters of at most 2^14 - 1 in magnitude
/// keep every difference inside it.
pub const MAX_IMAGE: i32 = (1 << 14) - 1;

/// The most sphere centres one unit cube can hold when no two spheres
/// overlap (four can, at alternate corners; eight leaves room for the
/// tolerance). More is not a packing, and would make every neighbour search
/// of a check quadratic.
const MAX_PER_UNIT_CUBE: usize = 8;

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

/// Text from a file or a library error on one line: errors are one line.
pub fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string().replace(['\n', '\r'], " ")
}

thread_local! {
    static DECODING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether this thread is inside the parquet crate under `decode`. The
/// binary's panic hook stays quiet then: the panic becomes an error.
pub fn decoding_parquet() -> bool {
    DECODING.with(|d| d.get())
}

/// Runs a call into the parquet crate, turning its panics into an error
/// naming the file. The crate panics on some corrupt pages (a dictionary
/// encoding with no dictionary page: "Decoder for dict should have been
/// set") instead of returning an error; only the crate's own calls are
/// guarded, so a panic of ours still surfaces as the bug it is.
fn decode<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
    let was = DECODING.with(|d| d.replace(true));
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    DECODING.with(|d| d.set(was));
    r.map_err(|payload| {
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or("a panic");
        anyhow!(
            "{}: corrupt data (the Parquet decoder failed: {})",
            path.display(),
            one_line(msg)
        )
    })
}

/// Opens a Parquet file of ours: readable footer, our metadata, a row count
/// within [`max_rows`].
fn open(
    path: &Path,
) -> Result<(
    ParquetRecordBatchReaderBuilder<File>,
    BTreeMap<String, String>,
)> {
    let file = File::open(path).with_context(|| format!("{}: cannot open", path.display()))?;
    let len = file
        .metadata()
        .with_context(|| format!("{}: cannot read", path.display()))?
        .len();
    let builder =
        decode(path, || ParquetRecordBatchReaderBuilder::try_new(file))?.map_err(|e| {
            anyhow!(
                "{}: not a readable Parquet file ({})",
                path.display(),
                one_line(e)
            )
        })?;
    let md = metadata_of(
        path,
        builder.metadata().file_metadata().key_value_metadata(),
    )?;
    let declared = builder.metadata().file_metadata().num_rows();
    let groups: Option<i64> = builder
        .metadata()
        .row_groups()
        .iter()
        .try_fold(0i64, |acc, g| {
            (g.num_rows() >= 0).then_some(())?;
            acc.checked_add(g.num_rows())
        });
    match groups {
        Some(rows) if rows == declared && (0..=max_rows()).contains(&rows) => {}
        _ => bail!(
            "{}: footer field num_rows = {declared} (row groups: {}): must be the row groups' sum, from 0 to {} (what this machine's memory can read)",
            path.display(),
            groups.map_or("out of range".to_string(), |g| g.to_string()),
            max_rows()
        ),
    }
    // The parquet crate trusts the footer's byte ranges (and panics on a
    // negative one): every column chunk must lie inside the file.
    for (g, group) in builder.metadata().row_groups().iter().enumerate() {
        for c in group.columns() {
            let start = c.dictionary_page_offset().unwrap_or(c.data_page_offset());
            let end = start.checked_add(c.compressed_size());
            let inside = start >= 0
                && c.data_page_offset() >= 0
                && c.compressed_size() >= 0
                && end.is_some_and(|e| e as u64 <= len);
            if !inside {
                bail!(
                    "{}: footer: column chunk `{}` of row group {g} claims bytes {start}..{} of a {len}-byte file",
                    path.display(),
                    c.column_path().string(),
                    end.map_or("overflow".to_string(), |e| e.to_string())
                );
            }
        }
    }
    Ok((builder, md))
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
                "{}: metadata field {} = {v:?} is not the supported version {SCHEMA_VERSION}",
                path.display(),
                keys::SCHEMA_VERSION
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
        .ok_or_else(|| {
            let found = b.column_by_name(name).map(|c| c.data_type().to_string());
            anyhow!(
                "{}: column `{name}` has the wrong type ({})",
                path.display(),
                found.unwrap_or_default()
            )
        })
}

/// Reads a frame file: every frame, as packings. Checks that the file is
/// ours, of kind `frames`, with the expected columns and sane values: a box
/// length from 3 to [`max_box_length`]; one run; frames in increasing cycle
/// order, each with the same number of spheres; ids 0..n in order within
/// each frame; finite positions with x and y in [0, L) and z >= 0 (no
/// centre below the base); supports that are three other spheres of the
/// frame, distinct; image counters within [`MAX_IMAGE`]; no more centres in a unit cube than non-overlapping
/// spheres allow; a cell grid within [`crate::limits::memory_budget`]. Overlaps and
/// stability are the checks' business (`packing_core::check`), not the
/// reader's.
pub fn read_frames(path: &Path) -> Result<StoredFrames> {
    let f = path.display();
    let (builder, metadata) = open(path)?;
    let kind = metadata.get(keys::KIND).map(String::as_str).unwrap_or("");
    if kind != "frames" {
        bail!(
            "{f}: metadata field {} = {kind:?}: not a frame table",
            keys::KIND
        );
    }
    let raw = metadata.get(keys::BOX_LENGTH).map_or("", String::as_str);
    let max_box = max_box_length();
    let bbox = raw
        .parse::<f64>()
        .ok()
        .filter(|l| *l <= max_box)
        .and_then(|l| PeriodicBox::new(l).ok())
        .ok_or_else(|| {
            anyhow!(
                "{f}: metadata field {} = {raw:?}: must be a number from 3 to {max_box:.0} (the largest box whose cell grids fit in this machine's memory)",
                keys::BOX_LENGTH
            )
        })?;
    let l = bbox.length();
    let mut reader =
        decode(path, || builder.build())?.map_err(|e| anyhow!("{f}: {}", one_line(e)))?;
    let mut frames: Vec<(String, u64, Packing)> = Vec::new();
    while let Some(batch) = decode(path, || reader.next())? {
        let b = batch.map_err(|e| anyhow!("{f}: corrupt data ({})", one_line(e)))?;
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
        // Only the support columns may hold nulls.
        let required: [(&str, &dyn Array); 9] = [
            ("run_id", run),
            ("cycle", cycle),
            ("id", id),
            ("x", x),
            ("y", y),
            ("z", z),
            ("image_x", ix),
            ("image_y", iy),
            ("on_base", on_base),
        ];
        if let Some((name, a)) = required.iter().find(|(_, a)| a.null_count() > 0) {
            let r = (0..a.len()).find(|&r| a.is_null(r)).unwrap_or(0);
            bail!("{f}: row {r}: column `{name}` is null");
        }
        for r in 0..b.num_rows() {
            let (rid, cyc) = (run.value(r), cycle.value(r));
            let start_new = frames
                .last()
                .is_none_or(|(fr, fc, _)| *fc != cyc || fr != rid);
            if start_new {
                if let Some((fr, fc, _)) = frames.last() {
                    if fr != rid {
                        bail!(
                            "{f}: row {r}: column `run_id` = {rid:?} after {fr:?}: a frame file holds one run"
                        );
                    }
                    if cyc <= *fc {
                        bail!(
                            "{f}: row {r}: column `cycle` = {cyc} after {fc}: frames must be in increasing cycle order"
                        );
                    }
                }
                frames.push((rid.to_string(), cyc, Packing::new(bbox)));
            }
            let p = &mut frames.last_mut().expect("a frame was just pushed").2;
            let i = id.value(r);
            if i as usize != p.len() {
                bail!(
                    "{f}: row {r}: column `id` = {i} out of order in cycle {cyc} (expected {})",
                    p.len()
                );
            }
            let pos = Vec3::new(x.value(r), y.value(r), z.value(r));
            for (name, v) in [("x", pos.x), ("y", pos.y), ("z", pos.z)] {
                if !v.is_finite() {
                    bail!("{f}: row {r}: sphere {i}: column `{name}` = {v} is not finite");
                }
            }
            for (name, v) in [("x", pos.x), ("y", pos.y)] {
                if !(0.0..l).contains(&v) {
                    bail!(
                        "{f}: row {r}: sphere {i}: column `{name}` = {v} is outside [0, L = {l})"
                    );
                }
            }
            if pos.z < 0.0 {
                bail!(
                    "{f}: row {r}: sphere {i}: column `z` = {} is below the base",
                    pos.z
                );
            }
            let image = [ix.value(r), iy.value(r)];
            for (name, m) in [("image_x", image[0]), ("image_y", image[1])] {
                if m.unsigned_abs() > MAX_IMAGE as u32 {
                    bail!(
                        "{f}: row {r}: sphere {i}: column `{name}` = {m}: must be within +/-{MAX_IMAGE}"
                    );
                }
            }
            let support = if on_base.value(r) {
                Support::Base
            } else if sups.iter().all(|s| s.is_valid(r)) {
                let t = [0, 1, 2].map(|k| sups[k].value(r));
                if !(t[0] < t[1] && t[1] < t[2]) || t.contains(&i) {
                    bail!(
                        "{f}: row {r}: sphere {i}: supports {t:?} must be three other spheres in increasing id"
                    );
                }
                Support::Spheres(t.map(SphereId))
            } else {
                Support::None
            };
            p.pos.push(pos);
            p.image.push(image);
            p.support.push(support);
        }
    }
    let Some(first) = frames.first() else {
        bail!("{f}: holds no frames");
    };
    let n = first.2.len();
    for (_, cyc, p) in &frames {
        if p.len() != n {
            bail!(
                "{f}: cycle {cyc} has {} spheres, cycle {} has {n}: every frame holds the same spheres",
                p.len(),
                first.1
            );
        }
        if let Some(bad) = p
            .support
            .iter()
            .flat_map(|s| s.spheres())
            .find(|s| s.index() >= n)
        {
            bail!(
                "{f}: cycle {cyc}: support id {} is not a sphere of the frame",
                bad.0
            );
        }
        check_density(path, *cyc, p)?;
    }
    Ok(StoredFrames { metadata, frames })
}

/// An estimate of the bytes of `packing_core`'s cell grid (unit cells: a
/// layer table per column, and room for twice as many centres per column as
/// layers, doubled while the most crowded column does not fit).
pub fn grid_bytes(p: &Packing) -> f64 {
    let nx = p.bbox.length().floor().max(1.0);
    let top = p.pos.iter().map(|r| r.z).fold(0.0, f64::max);
    let layers = (top.floor() + 1.0).max(8.0);
    let mut per_column: std::collections::HashMap<(i64, i64), usize> = Default::default();
    for r in &p.pos {
        *per_column
            .entry((r.x.floor() as i64, r.y.floor() as i64))
            .or_default() += 1;
    }
    let crowded = per_column.values().copied().max().unwrap_or(0) as f64;
    let mut cap = 2.0 * layers;
    while cap < crowded {
        cap *= 2.0;
    }
    nx * nx * ((layers + 1.0) * 4.0 + cap * 32.0)
}

/// Refuses a frame that no packing can be: more centres in a unit cube
/// than non-overlapping spheres allow, or a cell grid too large to build.
fn check_density(path: &Path, cycle: u64, p: &Packing) -> Result<()> {
    let mut cubes: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    for (i, r) in p.pos.iter().enumerate() {
        let key = [r.x, r.y, r.z].map(|c| c.floor() as i64);
        let cube = cubes.entry(key).or_default();
        cube.push(i);
        if cube.len() > MAX_PER_UNIT_CUBE {
            bail!(
                "{}: cycle {cycle}: spheres {:?} have their centres in one unit cube: they overlap (not a packing)",
                path.display(),
                cube
            );
        }
    }
    let bytes = grid_bytes(p);
    let budget = crate::limits::memory_budget();
    if bytes > budget {
        bail!(
            "{}: cycle {cycle}: its cell grid would need {:.1} GB (box {}, centres up to z = {}), more than the {:.1} GB this machine allows a bed",
            path.display(),
            bytes / 1e9,
            p.bbox.length(),
            p.max_height(),
            budget / 1e9
        );
    }
    Ok(())
}

/// Reads only the key-value metadata of a Parquet file of ours (the footer).
pub fn read_metadata(path: &Path) -> Result<BTreeMap<String, String>> {
    Ok(open(path)?.1)
}

/// Reads every record batch of a Parquet file of ours, with its metadata.
pub fn read_table(path: &Path) -> Result<(BTreeMap<String, String>, Vec<RecordBatch>)> {
    let (builder, md) = open(path)?;
    let reader = decode(path, || builder.build())?
        .map_err(|e| anyhow!("{}: {}", path.display(), one_line(e)))?;
    let batches = decode(path, || reader.collect::<std::result::Result<Vec<_>, _>>())?
        .map_err(|e| anyhow!("{}: corrupt data ({})", path.display(), one_line(e)))?;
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
