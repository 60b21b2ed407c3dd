//! Reading our Parquet files back, trusting nothing in them: the footer,
//! the schema and every value are checked before a configuration is built
//! (docs/data-format.md says what a reader guarantees), and a panic of the
//! parquet crate on a corrupt file becomes an error naming the file.

use super::format::{
    MAX_PER_UNIT_CUBE, SCHEMA_VERSION, SIZED_SCHEMA_VERSION, keys, max_box_length, max_rows,
    one_line,
};
use anyhow::{Context, Result, anyhow, bail};
use arrow::array::{Array, RecordBatch};
use packing_core::{Packing, PeriodicBox};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::metadata::KeyValue;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::Path;

mod frame_rows;
use frame_rows::FrameColumns;

/// A frame file read back.
#[derive(Debug, Clone)]
pub struct StoredFrames {
    /// The file's key-value metadata.
    pub metadata: BTreeMap<String, String>,
    /// The frames, in file order: (run id, cycle, packing).
    pub frames: Vec<(String, u64, Packing)>,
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
pub(super) fn decode<T>(path: &Path, f: impl FnOnce() -> T) -> Result<T> {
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
pub(super) fn open(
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

pub(super) fn metadata_of(
    path: &Path,
    kv: Option<&Vec<KeyValue>>,
) -> Result<BTreeMap<String, String>> {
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
        Some(v)
            if !matches!(
                v.parse::<u32>().ok(),
                Some(SCHEMA_VERSION | SIZED_SCHEMA_VERSION)
            ) =>
        {
            bail!(
                "{}: metadata field {} = {v:?} is not a supported version ({SCHEMA_VERSION} or {SIZED_SCHEMA_VERSION})",
                path.display(),
                keys::SCHEMA_VERSION
            )
        }
        Some(_) => Ok(md),
    }
}

/// A column of a batch read from `path`, by name and arrow type: the one
/// way every reader of a stored table gets at its columns, so that a
/// missing or mistyped column is one error that names file and column.
pub fn column<'a, T: 'static>(path: &Path, b: &'a RecordBatch, name: &str) -> Result<&'a T> {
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

/// The values of a numeric column (float or unsigned integer) as floats,
/// nulls as NaN.
pub fn numeric_values(path: &Path, b: &RecordBatch, name: &str) -> Result<Vec<f64>> {
    use arrow::array::{Array, Float64Array, UInt32Array, UInt64Array};
    let c = b
        .column_by_name(name)
        .ok_or_else(|| anyhow!("{}: column `{name}` is missing", path.display()))?;
    let any = c.as_any();
    let get = |r: usize, v: f64| if c.is_valid(r) { v } else { f64::NAN };
    if let Some(a) = any.downcast_ref::<Float64Array>() {
        Ok((0..a.len()).map(|r| get(r, a.value(r))).collect())
    } else if let Some(a) = any.downcast_ref::<UInt64Array>() {
        Ok((0..a.len()).map(|r| get(r, a.value(r) as f64)).collect())
    } else if let Some(a) = any.downcast_ref::<UInt32Array>() {
        Ok((0..a.len()).map(|r| get(r, a.value(r) as f64)).collect())
    } else {
        bail!(
            "{}: column `{name}` is not numeric ({})",
            path.display(),
            c.data_type()
        )
    }
}

/// Reads a frame file: every frame, as packings. Checks that the file is
/// ours, of kind `frames`, with the expected columns and sane values: a box
/// length from 3 to [`max_box_length`]; one run; frames in increasing cycle
/// order, each with the same number of spheres; ids 0..n in order within
/// each frame; finite positions with x and y in [0, L) and z >= 0 (no
/// centre below the base); supports that are three other spheres of the
/// frame, distinct; image counters within [`MAX_IMAGE`](super::MAX_IMAGE); no more centres in a unit cube than non-overlapping
/// spheres allow; a cell grid within [`crate::limits::memory_budget`]. Overlaps and
/// stability are the checks' business (`packing_core::check`), not the
/// reader's.
pub fn read_frames(path: &Path) -> Result<StoredFrames> {
    let f = path.display();
    let (builder, metadata) = open(path)?;
    let bbox = frame_box(path, &metadata)?;
    let container = frame_container(path, &metadata, bbox, None)?;
    let mut reader =
        decode(path, || builder.build())?.map_err(|e| anyhow!("{f}: {}", one_line(e)))?;
    let mut frames: Vec<(String, u64, Packing)> = Vec::new();
    while let Some(batch) = decode(path, || reader.next())? {
        let b = batch.map_err(|e| anyhow!("{f}: corrupt data ({})", one_line(e)))?;
        let cols = FrameColumns::of(path, &b)?;
        for r in 0..b.num_rows() {
            cols.append_row(path, r, bbox, &container, &mut frames)?;
        }
    }
    check_frames(path, &frames)?;
    if container.is_walled() {
        // The container again, now checked against the largest sphere.
        let largest = frames
            .iter()
            .map(|(_, _, p)| 2.0 * p.largest_radius())
            .fold(0.0, f64::max);
        frame_container(path, &metadata, bbox, Some(largest))?;
    }
    Ok(StoredFrames { metadata, frames })
}

/// The container of a frame file, from its metadata (periodic when the
/// file names none), in the file's box; checked against the largest
/// sphere's diameter when it is known.
fn frame_container(
    path: &Path,
    metadata: &BTreeMap<String, String>,
    bbox: PeriodicBox,
    largest: Option<f64>,
) -> Result<packing_core::Container> {
    let f = path.display();
    let Some(raw) = metadata.get(keys::CONTAINER) else {
        return Ok(packing_core::Container::periodic());
    };
    let spec: crate::scene::ContainerSpec = serde_json::from_str(raw).map_err(|e| {
        anyhow!(
            "{f}: metadata field {} = {raw:?}: {}",
            keys::CONTAINER,
            one_line(e)
        )
    })?;
    // Before the frames are read, the smallest sphere the keys admit.
    let largest = largest.unwrap_or(f64::MIN_POSITIVE);
    packing_core::Container::in_period(spec.kind(bbox.length()), bbox.length(), largest)
        .map_err(|e| anyhow!("{f}: metadata field {}: {e}", keys::CONTAINER))
}

/// The box of a frame file, from its metadata (after checking it is a frame
/// table).
fn frame_box(path: &Path, metadata: &BTreeMap<String, String>) -> Result<PeriodicBox> {
    let f = path.display();
    let kind = metadata.get(keys::KIND).map(String::as_str).unwrap_or("");
    if kind != "frames" {
        bail!(
            "{f}: metadata field {} = {kind:?}: not a frame table",
            keys::KIND
        );
    }
    let raw = metadata.get(keys::BOX_LENGTH).map_or("", String::as_str);
    let max_box = max_box_length();
    raw.parse::<f64>()
        .ok()
        .filter(|l| *l <= max_box)
        .and_then(|l| PeriodicBox::new(l).ok())
        .ok_or_else(|| {
            anyhow!(
                "{f}: metadata field {} = {raw:?}: must be a number from 3 to {max_box:.0} (the largest box whose cell grids fit in this machine's memory)",
                keys::BOX_LENGTH
            )
        })
}

/// Checks the frames of a file together: at least one, each with the same
/// spheres, supports within the frame, a density a packing can have.
fn check_frames(path: &Path, frames: &[(String, u64, Packing)]) -> Result<()> {
    let f = path.display();
    let Some(first) = frames.first() else {
        bail!("{f}: holds no frames");
    };
    let n = first.2.len();
    for (_, cyc, p) in frames {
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
    Ok(())
}

/// An estimate of the bytes of `packing_core`'s cell grid for this frame:
/// [`packing_core::GridSize`] for its box and height, plus what a column more
/// crowded than the two centres per layer the grid gives each costs (the
/// grid then doubles every column's room until it fits).
pub fn grid_bytes(p: &Packing) -> f64 {
    let top = p.pos.iter().map(|r| r.z).fold(0.0, f64::max);
    let g = packing_core::GridSize::of(p.bbox.length(), 1.0, top);
    let mut per_column: std::collections::HashMap<(i64, i64), usize> = Default::default();
    for r in &p.pos {
        *per_column
            .entry((r.x.floor() as i64, r.y.floor() as i64))
            .or_default() += 1;
    }
    let crowded = per_column.values().copied().max().unwrap_or(0) as f64;
    let room = 2.0 * g.layers;
    let mut cap = room;
    while cap < crowded {
        cap *= 2.0;
    }
    g.bytes + g.columns * (cap - room) * 32.0
}

/// Refuses a frame that no packing can be: more centres in a cube as wide
/// as the smallest sphere (a unit cube for unit spheres) than
/// non-overlapping spheres allow, or a cell grid too large to build.
pub(super) fn check_density(path: &Path, cycle: u64, p: &Packing) -> Result<()> {
    let side = 2.0 * p.radius.iter().copied().fold(0.5, f64::min);
    let mut cubes: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    for (i, r) in p.pos.iter().enumerate() {
        let key = [r.x, r.y, r.z].map(|c| (c / side).floor() as i64);
        let cube = cubes.entry(key).or_default();
        cube.push(i);
        if cube.len() > MAX_PER_UNIT_CUBE {
            bail!(
                "{}: cycle {cycle}: spheres {:?} have their centres in one cube as wide as the smallest sphere: they overlap (not a packing)",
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
