//! Hostile inputs: proptest strategies that say how to spoil a real file,
//! and the code that applies them. A spoilt file is made from the real one
//! in one of five ways: bytes mutated, the file truncated, the table
//! rewritten as valid Parquet with wrong columns, types or values, the
//! footer rewritten with absurd counts and offsets or tampered metadata, or
//! (frame files) the configuration itself edited into overlaps, floating
//! spheres, spheres outside the box or below the base.

use arrow::array::{
    Array, ArrayRef, BooleanArray, Float64Array, Int64Array, RecordBatch, StringArray, UInt32Array,
};
use arrow::datatypes::{DataType, Field, Schema};
use packing_core::geometry::Vec3;
use packing_core::{SphereId, Support};
use parquet::arrow::ArrowWriter;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::file::metadata::{
    ColumnChunkMetaDataBuilder, FileMetaData, KeyValue, ParquetMetaData, ParquetMetaDataReader,
    ParquetMetaDataWriter, RowGroupMetaData,
};
use parquet::file::properties::WriterProperties;
use proptest::prelude::*;
use proptest::sample::Index;
use std::path::Path;
use std::sync::Arc;

type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// Numbers that break careless readers.
pub fn hostile_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        3 => prop::sample::select(vec![
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, -0.0, 0.0, 0.5, 0.4999, 1.0,
            1e300, -1e300, f64::MAX, f64::MIN_POSITIVE, 5e-324, 2.9999999999999996, 3.0,
            4.0, 1e6, 1e6 + 1.0, 1e7, 1e15, 4294967296.0,
        ]),
        1 => any::<f64>(),
        2 => -10.0f64..30.0,
    ]
}

/// Integers at the edges of every width powder stores.
pub fn hostile_i64() -> impl Strategy<Value = i64> {
    prop_oneof![
        3 => prop::sample::select(vec![
            0, 1, -1, 2, 3, 219, 220, 221, i64::MAX, i64::MIN, u32::MAX as i64,
            u32::MAX as i64 + 1, i32::MAX as i64, i32::MIN as i64, 1 << 40,
        ]),
        1 => any::<i64>(),
        2 => -5i64..300,
    ]
}

/// Strings: table kinds, numbers as text, JSON scraps, line breaks.
pub fn hostile_string() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => prop::sample::select(vec![
            "", "frames", "cycles", "timings", "volume", "steady", "holes", "1", "0", "2",
            "NaN", "nan", "-1", "1e300", "inf", "-inf", "3", "2.9", "1e6", "1000001", "4",
            "4.0", "{}", "null", "[]", "{\"kind\":\"deposit\"}", "\n", "a\nb", "frames:0",
        ])
        .prop_map(String::from),
        1 => ".{0,24}",
        1 => hostile_f64().prop_map(|v| format!("{v:?}")),
    ]
}

/// A cell value, coerced to the column's type when written.
#[derive(Debug, Clone)]
pub enum Val {
    /// A float.
    F(f64),
    /// An integer (wraps or saturates into narrower columns).
    I(i64),
    /// Text.
    S(String),
    /// A boolean.
    B(bool),
    /// Null.
    Null,
}

fn val() -> impl Strategy<Value = Val> {
    prop_oneof![
        3 => hostile_f64().prop_map(Val::F),
        3 => hostile_i64().prop_map(Val::I),
        1 => hostile_string().prop_map(Val::S),
        1 => any::<bool>().prop_map(Val::B),
        1 => Just(Val::Null),
    ]
}

/// One byte-level mutation.
#[derive(Debug, Clone)]
pub enum ByteEdit {
    /// Flip one bit.
    Flip(Index, u8),
    /// Overwrite one byte.
    Set(Index, u8),
    /// Overwrite with a little-endian integer of interest (lengths, counts).
    Word(Index, i64, u8),
    /// Insert bytes.
    Insert(Index, Vec<u8>),
    /// Delete a run of bytes.
    Delete(Index, usize),
    /// Copy a run of bytes over another place.
    Copy(Index, Index, usize),
}

fn byte_edit() -> impl Strategy<Value = ByteEdit> {
    prop_oneof![
        3 => (any::<Index>(), 0u8..8).prop_map(|(i, b)| ByteEdit::Flip(i, b)),
        2 => (any::<Index>(), any::<u8>()).prop_map(|(i, b)| ByteEdit::Set(i, b)),
        2 => (any::<Index>(), hostile_i64(), prop::sample::select(vec![1u8, 2, 4, 8]))
            .prop_map(|(i, v, w)| ByteEdit::Word(i, v, w)),
        1 => (any::<Index>(), prop::collection::vec(any::<u8>(), 1..32))
            .prop_map(|(i, b)| ByteEdit::Insert(i, b)),
        1 => (any::<Index>(), 1usize..64).prop_map(|(i, n)| ByteEdit::Delete(i, n)),
        1 => (any::<Index>(), any::<Index>(), 1usize..64).prop_map(|(a, b, n)| ByteEdit::Copy(a, b, n)),
    ]
}

/// Byte mutations, weighted towards the footer where the metadata lives.
pub fn byte_edits() -> impl Strategy<Value = Vec<ByteEdit>> {
    prop::collection::vec(byte_edit(), 1..8)
}

/// Applies byte mutations.
pub fn apply_bytes(mut b: Vec<u8>, edits: &[ByteEdit]) -> Vec<u8> {
    for e in edits {
        if b.is_empty() {
            break;
        }
        let n = b.len();
        match e {
            ByteEdit::Flip(i, bit) => b[i.index(n)] ^= 1 << bit,
            ByteEdit::Set(i, v) => b[i.index(n)] = *v,
            ByteEdit::Word(i, v, w) => {
                let at = i.index(n);
                for (k, byte) in v.to_le_bytes().iter().take(*w as usize).enumerate() {
                    if at + k < n {
                        b[at + k] = *byte;
                    }
                }
            }
            ByteEdit::Insert(i, bytes) => {
                let at = i.index(n + 1);
                b.splice(at..at, bytes.iter().copied());
            }
            ByteEdit::Delete(i, len) => {
                let at = i.index(n);
                b.drain(at..(at + len).min(n));
            }
            ByteEdit::Copy(from, to, len) => {
                let (f, t) = (from.index(n), to.index(n));
                let len = (*len).min(n - f).min(n - t);
                b.copy_within(f..f + len, t);
            }
        }
    }
    b
}

/// A metadata edit.
#[derive(Debug, Clone)]
pub enum MetaEdit {
    /// Set a key (added if absent).
    Set(String, String),
    /// Remove a key.
    Remove(String),
    /// Mutate the bytes of a key's value.
    Mutate(String, Vec<ByteEdit>),
}

/// The keys powder writes, and arrow's own.
const KEYS: [&str; 10] = [
    "powder.schema_version",
    "powder.kind",
    "powder.box_length",
    "powder.params",
    "powder.run_id",
    "powder.pass",
    "powder.pass_version",
    "powder.input",
    "powder.program",
    "ARROW:schema",
];

fn meta_edit(arrow_too: bool) -> impl Strategy<Value = MetaEdit> {
    let keys: Vec<String> = KEYS
        .iter()
        .filter(|k| arrow_too || k.starts_with("powder."))
        .map(|k| k.to_string())
        .collect();
    let key = prop::sample::select(keys);
    prop_oneof![
        4 => (key.clone(), hostile_string()).prop_map(|(k, v)| MetaEdit::Set(k, v)),
        1 => key.clone().prop_map(MetaEdit::Remove),
        2 => (key, byte_edits()).prop_map(|(k, e)| MetaEdit::Mutate(k, e)),
    ]
}

fn apply_meta(kv: &mut Vec<(String, String)>, e: &MetaEdit) {
    match e {
        MetaEdit::Set(k, v) => match kv.iter_mut().find(|(key, _)| key == k) {
            Some(slot) => slot.1 = v.clone(),
            None => kv.push((k.clone(), v.clone())),
        },
        MetaEdit::Remove(k) => kv.retain(|(key, _)| key != k),
        MetaEdit::Mutate(k, edits) => {
            if let Some(slot) = kv.iter_mut().find(|(key, _)| key == k) {
                let b = apply_bytes(slot.1.clone().into_bytes(), edits);
                slot.1 = String::from_utf8_lossy(&b).into_owned();
            }
        }
    }
}

/// A column type to cast to.
#[derive(Debug, Clone, Copy)]
pub enum Ty {
    /// float64
    F64,
    /// float32
    F32,
    /// int64
    I64,
    /// int32
    I32,
    /// uint32
    U32,
    /// uint64
    U64,
    /// utf8
    Utf8,
    /// boolean
    Bool,
}

impl Ty {
    fn data_type(self) -> DataType {
        match self {
            Ty::F64 => DataType::Float64,
            Ty::F32 => DataType::Float32,
            Ty::I64 => DataType::Int64,
            Ty::I32 => DataType::Int32,
            Ty::U32 => DataType::UInt32,
            Ty::U64 => DataType::UInt64,
            Ty::Utf8 => DataType::Utf8,
            Ty::Bool => DataType::Boolean,
        }
    }
}

fn ty() -> impl Strategy<Value = Ty> {
    prop::sample::select(vec![
        Ty::F64,
        Ty::F32,
        Ty::I64,
        Ty::I32,
        Ty::U32,
        Ty::U64,
        Ty::Utf8,
        Ty::Bool,
    ])
}

/// A rewrite of the table as valid Parquet.
#[derive(Debug, Clone)]
pub enum TableEdit {
    /// Remove a column.
    Drop(Index),
    /// Cast a column to another type (values that do not cast become null).
    Retype(Index, Ty),
    /// Set one cell.
    Cell(Index, Index, Val),
    /// Set a whole column to one value.
    Fill(Index, Val),
    /// Duplicate a row (duplicate ids, cycles).
    DupRow(Index),
    /// Remove a row (missing ids).
    DelRow(Index),
    /// Swap two rows (ids or cycles out of order).
    Swap(Index, Index),
    /// Keep only the first rows (0 keeps none).
    Keep(Index),
    /// Rename a column.
    Rename(Index, String),
    /// Edit the footer's powder metadata.
    Meta(MetaEdit),
}

fn table_edit() -> impl Strategy<Value = TableEdit> {
    let i = any::<Index>;
    prop_oneof![
        1 => i().prop_map(TableEdit::Drop),
        2 => (i(), ty()).prop_map(|(c, t)| TableEdit::Retype(c, t)),
        6 => (i(), i(), val()).prop_map(|(c, r, v)| TableEdit::Cell(c, r, v)),
        2 => (i(), val()).prop_map(|(c, v)| TableEdit::Fill(c, v)),
        1 => i().prop_map(TableEdit::DupRow),
        1 => i().prop_map(TableEdit::DelRow),
        1 => (i(), i()).prop_map(|(a, b)| TableEdit::Swap(a, b)),
        1 => i().prop_map(TableEdit::Keep),
        1 => (i(), prop::sample::select(vec!["id", "x", "z", "cycle", "stage", "phi", "", "X"]))
            .prop_map(|(c, n)| TableEdit::Rename(c, n.to_string())),
        3 => meta_edit(false).prop_map(TableEdit::Meta),
    ]
}

/// An edit of the footer alone: the data pages stay as they are.
#[derive(Debug, Clone)]
pub enum FooterEdit {
    /// The row group's row count.
    NumRows(i64),
    /// A column chunk's value count.
    NumValues(Index, i64),
    /// Where a column chunk's data starts.
    DataOffset(Index, i64),
    /// A column chunk's compressed size.
    Compressed(Index, i64),
    /// A column chunk's uncompressed size.
    Uncompressed(Index, i64),
    /// The row group's byte size.
    ByteSize(i64),
    /// Metadata, arrow's embedded schema included.
    Meta(MetaEdit),
}

fn footer_edit() -> impl Strategy<Value = FooterEdit> {
    let i = any::<Index>;
    prop_oneof![
        3 => hostile_i64().prop_map(FooterEdit::NumRows),
        2 => (i(), hostile_i64()).prop_map(|(c, v)| FooterEdit::NumValues(c, v)),
        1 => (i(), hostile_i64()).prop_map(|(c, v)| FooterEdit::DataOffset(c, v)),
        1 => (i(), hostile_i64()).prop_map(|(c, v)| FooterEdit::Compressed(c, v)),
        1 => (i(), hostile_i64()).prop_map(|(c, v)| FooterEdit::Uncompressed(c, v)),
        1 => hostile_i64().prop_map(FooterEdit::ByteSize),
        3 => meta_edit(true).prop_map(FooterEdit::Meta),
    ]
}

/// An edit of a stored configuration, written back as a valid frame file.
#[derive(Debug, Clone)]
pub enum ConfigEdit {
    /// Move a sphere by a small step (overlaps, spheres left floating).
    Nudge(Index, Index, (f64, f64, f64)),
    /// Put a sphere's centre anywhere, the box and the base notwithstanding.
    Place(Index, Index, (f64, f64, f64)),
    /// Put a sphere on another's centre (a duplicate position).
    Copy(Index, Index, Index),
    /// Lift a sphere off its supports.
    Lift(Index, Index, f64),
    /// Remove a sphere.
    Remove(Index, Index),
    /// Set a sphere's image counters.
    Image(Index, Index, (i32, i32)),
    /// Set a sphere's stored supports.
    Supports(Index, Index, Option<[u32; 3]>, bool),
    /// Give a frame another cycle number.
    Cycle(Index, u64),
    /// Remove a frame.
    DropFrame(Index),
    /// Repeat a frame.
    DupFrame(Index),
}

fn config_edit() -> impl Strategy<Value = ConfigEdit> {
    let i = any::<Index>;
    let small = (-0.3f64..0.3, -0.3f64..0.3, -0.3f64..0.3);
    let anywhere = (hostile_f64(), hostile_f64(), hostile_f64());
    let sup = prop::option::of(prop::array::uniform3(prop_oneof![
        0u32..230,
        Just(u32::MAX)
    ]));
    prop_oneof![
        4 => (i(), i(), small).prop_map(|(f, s, d)| ConfigEdit::Nudge(f, s, d)),
        2 => (i(), i(), anywhere).prop_map(|(f, s, p)| ConfigEdit::Place(f, s, p)),
        2 => (i(), i(), i()).prop_map(|(f, a, b)| ConfigEdit::Copy(f, a, b)),
        2 => (i(), i(), 0.001f64..3.0).prop_map(|(f, s, dz)| ConfigEdit::Lift(f, s, dz)),
        1 => (i(), i()).prop_map(|(f, s)| ConfigEdit::Remove(f, s)),
        1 => (i(), i(), (any::<i32>(), prop_oneof![Just(i32::MAX), Just(i32::MIN), -3i32..3]))
            .prop_map(|(f, s, m)| ConfigEdit::Image(f, s, m)),
        1 => (i(), i(), sup, any::<bool>()).prop_map(|(f, s, t, b)| ConfigEdit::Supports(f, s, t, b)),
        1 => (i(), prop_oneof![Just(u64::MAX), Just(u64::MAX - 1), 0u64..10])
            .prop_map(|(f, c)| ConfigEdit::Cycle(f, c)),
        1 => i().prop_map(ConfigEdit::DropFrame),
        1 => i().prop_map(ConfigEdit::DupFrame),
    ]
}

/// How a file is spoilt.
#[derive(Debug, Clone)]
pub enum Hostile {
    /// Bytes mutated.
    Bytes(Vec<ByteEdit>),
    /// Cut short.
    Truncate(Index),
    /// Rewritten as valid Parquet with edited columns, values or metadata.
    Table(Vec<TableEdit>),
    /// The footer rewritten: counts, offsets, sizes, metadata.
    Footer(Vec<FooterEdit>),
    /// The configuration edited (frame files only).
    Config(Vec<ConfigEdit>),
}

/// Spoilt Parquet files; `frames` adds configuration edits.
pub fn hostile_parquet(frames: bool) -> BoxedStrategy<Hostile> {
    let common = prop_oneof![
        3 => byte_edits().prop_map(Hostile::Bytes),
        1 => any::<Index>().prop_map(Hostile::Truncate),
        4 => prop::collection::vec(table_edit(), 1..5).prop_map(Hostile::Table),
        3 => prop::collection::vec(footer_edit(), 1..4).prop_map(Hostile::Footer),
    ];
    if frames {
        prop_oneof![
            11 => common,
            5 => prop::collection::vec(config_edit(), 1..5).prop_map(Hostile::Config),
        ]
        .boxed()
    } else {
        common.boxed()
    }
}

/// Writes the spoilt version of `base` to `out`. An edit that cannot be
/// applied (a cast arrow refuses) is skipped: the harness never fails.
pub fn spoil(base: &Path, h: &Hostile, out: &Path) {
    let bytes = std::fs::read(base).expect("fixture readable");
    let spoilt = match h {
        Hostile::Bytes(e) => apply_bytes(bytes, e),
        Hostile::Truncate(i) => bytes[..i.index(bytes.len())].to_vec(),
        Hostile::Table(e) => rewrite_table(&bytes, e).unwrap_or(bytes),
        Hostile::Footer(e) => rewrite_footer(&bytes, e).unwrap_or(bytes),
        Hostile::Config(e) => rewrite_config(base, e).unwrap_or(bytes),
    };
    std::fs::write(out, spoilt).expect("scratch writable");
}

fn read_raw(bytes: &[u8]) -> Res<(Vec<(String, String)>, RecordBatch)> {
    let b = ParquetRecordBatchReaderBuilder::try_new(bytes::Bytes::copy_from_slice(bytes))?;
    let kv: Vec<(String, String)> = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter(|k| k.key.starts_with("powder."))
        .filter_map(|k| k.value.clone().map(|v| (k.key.clone(), v)))
        .collect();
    let schema = b.schema().clone();
    let batches = b.build()?.collect::<Result<Vec<_>, _>>()?;
    Ok((kv, arrow::compute::concat_batches(&schema, &batches)?))
}

fn write_raw(kv: &[(String, String)], cols: Vec<(String, ArrayRef)>) -> Res<Vec<u8>> {
    // Every field nullable, so that nulls can be written anywhere.
    let fields: Vec<Field> = cols
        .iter()
        .map(|(n, a)| Field::new(n, a.data_type().clone(), true))
        .collect();
    let schema = Arc::new(Schema::new(fields));
    let batch = if cols.is_empty() {
        RecordBatch::new_empty(schema.clone())
    } else {
        RecordBatch::try_new(schema.clone(), cols.into_iter().map(|c| c.1).collect())?
    };
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(
            kv.iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ))
        .build();
    let mut out = Vec::new();
    let mut w = ArrowWriter::try_new(&mut out, schema, Some(props))?;
    w.write(&batch)?;
    w.close()?;
    Ok(out)
}

/// An array of `len` copies of `v`, in the type of `like`.
fn filled(v: &Val, len: usize, like: &DataType) -> Res<ArrayRef> {
    let a: ArrayRef = match v {
        Val::F(x) => Arc::new(Float64Array::from(vec![*x; len])),
        Val::I(x) => Arc::new(Int64Array::from(vec![*x; len])),
        Val::S(s) => Arc::new(StringArray::from(vec![s.as_str(); len])),
        Val::B(b) => Arc::new(BooleanArray::from(vec![*b; len])),
        Val::Null => return Ok(arrow::array::new_null_array(like, len)),
    };
    Ok(cast_or_null(&a, like))
}

/// A cast, or nulls where arrow cannot cast.
fn cast_or_null(a: &ArrayRef, to: &DataType) -> ArrayRef {
    arrow::compute::cast(a, to).unwrap_or_else(|_| arrow::array::new_null_array(to, a.len()))
}

fn take_rows(cols: &mut [(String, ArrayRef)], rows: &[u32]) -> Res<()> {
    let idx = UInt32Array::from(rows.to_vec());
    for c in cols.iter_mut() {
        c.1 = arrow::compute::take(&c.1, &idx, None)?;
    }
    Ok(())
}

fn rewrite_table(bytes: &[u8], edits: &[TableEdit]) -> Res<Vec<u8>> {
    let (mut kv, batch) = read_raw(bytes)?;
    let schema = batch.schema();
    let mut cols: Vec<(String, ArrayRef)> = schema
        .fields()
        .iter()
        .zip(batch.columns())
        .map(|(f, a)| (f.name().clone(), a.clone()))
        .collect();
    for e in edits {
        let rows = cols.first().map_or(0, |c| c.1.len());
        let nc = cols.len();
        match e {
            TableEdit::Meta(m) => apply_meta(&mut kv, m),
            _ if nc == 0 => {}
            TableEdit::Drop(c) => {
                cols.remove(c.index(nc));
            }
            TableEdit::Retype(c, t) => {
                let k = c.index(nc);
                cols[k].1 = cast_or_null(&cols[k].1, &t.data_type());
            }
            TableEdit::Cell(c, r, v) if rows > 0 => {
                let (k, r) = (c.index(nc), r.index(rows));
                let a = &cols[k].1;
                let cell = filled(v, 1, a.data_type())?;
                cols[k].1 = arrow::compute::concat(&[
                    a.slice(0, r).as_ref(),
                    cell.as_ref(),
                    a.slice(r + 1, rows - r - 1).as_ref(),
                ])?;
            }
            TableEdit::Fill(c, v) => {
                let k = c.index(nc);
                cols[k].1 = filled(v, rows, &cols[k].1.data_type().clone())?;
            }
            TableEdit::DupRow(r) if rows > 0 => {
                let r = r.index(rows) as u32;
                let mut idx: Vec<u32> = (0..rows as u32).collect();
                idx.insert(r as usize, r);
                take_rows(&mut cols, &idx)?;
            }
            TableEdit::DelRow(r) if rows > 0 => {
                let r = r.index(rows) as u32;
                let idx: Vec<u32> = (0..rows as u32).filter(|&k| k != r).collect();
                take_rows(&mut cols, &idx)?;
            }
            TableEdit::Swap(a, b) if rows > 0 => {
                let mut idx: Vec<u32> = (0..rows as u32).collect();
                idx.swap(a.index(rows), b.index(rows));
                take_rows(&mut cols, &idx)?;
            }
            TableEdit::Keep(r) => {
                let keep = r.index(rows + 1) as u32;
                take_rows(&mut cols, &(0..keep).collect::<Vec<_>>())?;
            }
            TableEdit::Rename(c, name) => {
                let k = c.index(nc);
                cols[k].0 = name.clone();
            }
            _ => {}
        }
    }
    // Two columns of one name are refused by arrow itself: keep the first.
    let mut seen = std::collections::HashSet::new();
    cols.retain(|c| seen.insert(c.0.clone()));
    write_raw(&kv, cols)
}

fn rewrite_footer(bytes: &[u8], edits: &[FooterEdit]) -> Res<Vec<u8>> {
    reencode_footer(bytes, |groups, kv| {
        for e in edits {
            if let FooterEdit::Meta(m) = e {
                apply_meta(kv, m);
                continue;
            }
            let Some(g) = groups.first_mut() else {
                continue;
            };
            let nc = g.columns().len();
            let col = |c: &Index| c.index(nc.max(1));
            match e {
                FooterEdit::NumRows(v) => *g = g.clone().into_builder().set_num_rows(*v).build()?,
                FooterEdit::ByteSize(v) => {
                    *g = g.clone().into_builder().set_total_byte_size(*v).build()?
                }
                FooterEdit::NumValues(c, v) if nc > 0 => {
                    edit_chunk(g, col(c), |b| b.set_num_values(*v))?
                }
                FooterEdit::DataOffset(c, v) if nc > 0 => {
                    edit_chunk(g, col(c), |b| b.set_data_page_offset(*v))?
                }
                FooterEdit::Compressed(c, v) if nc > 0 => {
                    edit_chunk(g, col(c), |b| b.set_total_compressed_size(*v))?
                }
                FooterEdit::Uncompressed(c, v) if nc > 0 => {
                    edit_chunk(g, col(c), |b| b.set_total_uncompressed_size(*v))?
                }
                _ => {}
            }
        }
        Ok(())
    })
}

/// Edits column chunk `k` of a row group.
fn edit_chunk(
    g: &mut RowGroupMetaData,
    k: usize,
    f: impl FnOnce(ColumnChunkMetaDataBuilder) -> ColumnChunkMetaDataBuilder,
) -> Res<()> {
    let mut cols = g.columns().to_vec();
    cols[k] = f(cols[k].clone().into_builder()).build()?;
    *g = g.clone().into_builder().set_column_metadata(cols).build()?;
    Ok(())
}

/// Sets the compressed size of the first column chunk in the footer: a
/// regression input (a negative size panicked in the parquet crate).
#[allow(dead_code)] // tests/issue_hostile_files.rs
pub fn with_chunk_size(bytes: &[u8], size: i64) -> Vec<u8> {
    reencode_footer(bytes, |groups, _| {
        edit_chunk(&mut groups[0], 0, |b| b.set_total_compressed_size(size))
    })
    .expect("a footer to edit")
}

/// Sets one key of the footer's metadata.
#[allow(dead_code)] // tests/issue_hostile_files.rs
pub fn with_metadata(bytes: &[u8], key: &str, value: &str) -> Vec<u8> {
    reencode_footer(bytes, |_, kv| {
        apply_meta(kv, &MetaEdit::Set(key.into(), value.into()));
        Ok(())
    })
    .expect("a footer to edit")
}

/// Decodes the footer, lets `edit` change the row groups and the metadata,
/// and writes the footer back behind the untouched data pages.
fn reencode_footer(
    bytes: &[u8],
    edit: impl FnOnce(&mut Vec<RowGroupMetaData>, &mut Vec<(String, String)>) -> Res<()>,
) -> Res<Vec<u8>> {
    let n = bytes.len();
    if n < 12 {
        return Err("too short".into());
    }
    let mlen = u32::from_le_bytes(bytes[n - 8..n - 4].try_into()?) as usize;
    let start = n.checked_sub(8 + mlen).ok_or("bad footer length")?;
    let md = ParquetMetaDataReader::decode_metadata(&bytes[start..n - 8])?;
    let fm = md.file_metadata();
    let mut kv: Vec<(String, String)> = fm
        .key_value_metadata()
        .into_iter()
        .flatten()
        .filter_map(|k| k.value.clone().map(|v| (k.key.clone(), v)))
        .collect();
    let mut groups: Vec<RowGroupMetaData> = md.row_groups().to_vec();
    edit(&mut groups, &mut kv)?;
    let fm = FileMetaData::new(
        fm.version(),
        fm.num_rows(),
        fm.created_by().map(str::to_string),
        Some(
            kv.iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ),
        fm.schema_descr_ptr(),
        fm.column_orders().cloned(),
    );
    let md = ParquetMetaData::new(fm, groups);
    let mut out = bytes[..start].to_vec();
    // The writer sums sizes and can overflow on absurd ones: then this
    // edit is skipped.
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        ParquetMetaDataWriter::new(&mut out, &md).finish()
    }))
    .map_err(|_| "the footer writer refused the edit")??;
    Ok(out)
}

fn rewrite_config(base: &Path, edits: &[ConfigEdit]) -> Res<Vec<u8>> {
    let st = runner::store::read_frames(base)?;
    let kv: Vec<(String, String)> = st
        .metadata
        .iter()
        .filter(|(k, _)| k.starts_with("powder."))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut frames = st.frames;
    for e in edits {
        let nf = frames.len();
        if nf == 0 {
            break;
        }
        let frame = |i: &Index| i.index(nf);
        match e {
            ConfigEdit::DropFrame(f) => {
                frames.remove(frame(f));
                continue;
            }
            ConfigEdit::DupFrame(f) => {
                let k = frame(f);
                let copy = frames[k].clone();
                frames.insert(k, copy);
                continue;
            }
            ConfigEdit::Cycle(f, c) => {
                let k = frame(f);
                frames[k].1 = *c;
                continue;
            }
            _ => {}
        }
        let (f, s) = match e {
            ConfigEdit::Nudge(f, s, _)
            | ConfigEdit::Place(f, s, _)
            | ConfigEdit::Copy(f, s, _)
            | ConfigEdit::Lift(f, s, _)
            | ConfigEdit::Remove(f, s)
            | ConfigEdit::Image(f, s, _)
            | ConfigEdit::Supports(f, s, _, _) => (f, s),
            _ => unreachable!("frame-level edits handled above"),
        };
        let p = &mut frames[frame(f)].2;
        if p.is_empty() {
            continue;
        }
        let i = s.index(p.len());
        match e {
            ConfigEdit::Nudge(_, _, (dx, dy, dz)) => {
                // Wrapped as the simulation wraps, so the file stays readable
                // and the physics checks are what is tested.
                // (Only a sphere still inside the box: a wrap of 1e300
                // would overflow the image counter.)
                let r = p.pos[i] + Vec3::new(*dx, *dy, *dz);
                let l = p.bbox.length();
                let inside = |c: f64| c.abs() < 2.0 * l;
                let room = p.image[i]
                    .iter()
                    .all(|m| m.unsigned_abs() < i32::MAX as u32 - 2);
                if inside(r.x) && inside(r.y) && r.z.is_finite() && room {
                    p.set_position(i, r);
                }
            }
            ConfigEdit::Place(_, _, (x, y, z)) => p.pos[i] = Vec3::new(*x, *y, *z),
            ConfigEdit::Copy(_, _, to) => {
                let j = to.index(p.len());
                p.pos[j] = p.pos[i];
            }
            ConfigEdit::Lift(_, _, dz) => p.pos[i].z += dz,
            ConfigEdit::Remove(_, _) => {
                p.pos.remove(i);
                p.image.remove(i);
                p.support.remove(i);
            }
            ConfigEdit::Image(_, _, (ix, iy)) => p.image[i] = [*ix, *iy],
            ConfigEdit::Supports(_, _, t, base) => {
                p.support[i] = match (t, base) {
                    (_, true) => Support::Base,
                    (Some(t), false) => Support::Spheres(t.map(SphereId)),
                    (None, false) => Support::None,
                }
            }
            _ => {}
        }
    }
    let batches: Vec<RecordBatch> = frames
        .iter()
        .map(|(r, c, p)| runner::store::frame_batch(r, *c, p))
        .collect();
    let schema = runner::store::frame_schema(false);
    let props = WriterProperties::builder()
        .set_key_value_metadata(Some(
            kv.iter()
                .map(|(k, v)| KeyValue::new(k.clone(), v.clone()))
                .collect(),
        ))
        .build();
    let mut out = Vec::new();
    let mut w = ArrowWriter::try_new(&mut out, schema, Some(props))?;
    for b in &batches {
        w.write(b)?;
    }
    w.close()?;
    Ok(out)
}
