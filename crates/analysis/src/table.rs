//! What a pass's result looks like as a table: named, typed columns, in
//! the order they are stored. The passes say what their columns are; the
//! runner only turns them into a file format (docs/data-format.md), so a
//! new column or table is written in one place, beside the pass.

/// One column's values.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// Unsigned 64-bit integers (cycles, counts).
    U64(Vec<u64>),
    /// Unsigned 32-bit integers (small indices and counts).
    U32(Vec<u32>),
    /// Booleans.
    Bool(Vec<bool>),
    /// Short labels (which distribution a row belongs to, say).
    Str(Vec<String>),
}

impl Column {
    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::U64(v) => v.len(),
            Column::U32(v) => v.len(),
            Column::Bool(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }

    /// Whether the column has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One table of a pass: its name (the file's stem) and its columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The table's name, one of the pass's [`crate::pass::Pass::tables`].
    pub name: &'static str,
    /// Its columns, in stored order; all of one length.
    pub columns: Vec<(&'static str, Column)>,
}

impl Table {
    /// A table of the given columns.
    ///
    /// # Panics
    /// If the columns have different lengths (a bug in the pass).
    pub fn new(name: &'static str, columns: Vec<(&'static str, Column)>) -> Self {
        if let Some((_, first)) = columns.first() {
            for (c, v) in &columns {
                assert_eq!(
                    v.len(),
                    first.len(),
                    "table {name}: column {c} has another length"
                );
            }
        }
        Self { name, columns }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.1.len())
    }
}

/// What a pass computed: its tables, in the order of
/// [`crate::pass::Pass::tables`], and one line that sums it up for people.
#[derive(Debug, Clone, PartialEq)]
pub struct PassOutput {
    /// The tables.
    pub tables: Vec<Table>,
    /// A one-line summary (may be empty).
    pub summary: String,
}
