//! What our files are: the schema version, the metadata keys, and the
//! bounds a stored file must keep to be read. A leaf of `store`: the
//! writers and the readers both depend on it, it on neither.

/// Version of the table schemas written by this program. Bumped on any
/// change of columns or of their meaning.
pub const SCHEMA_VERSION: u32 = 1;

/// The version of the files of a bed with sizes: its frames have a
/// `radius` column. Files of unit spheres stay at [`SCHEMA_VERSION`], with
/// the columns and bytes they had before sizes; a reader takes both, and a
/// frame without `radius` as spheres of diameter 1.
pub const SIZED_SCHEMA_VERSION: u32 = 2;

/// How a support column names a wall: wall `k` of the container is the id
/// `WALL_SUPPORT + k`, above every sphere id a frame can hold (a frame
/// holds at most `WALL_SUPPORT` spheres), so a sphere's supports stay in
/// increasing order: its spheres, then its walls.
pub const WALL_SUPPORT: u32 = u32::MAX - u16::MAX as u32;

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
pub(super) const MAX_PER_UNIT_CUBE: usize = 8;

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
    /// The container, JSON (only in the frames of a bed with walls).
    pub const CONTAINER: &str = "powder.container";
    /// Analysis tables: the pass that wrote the table.
    pub const PASS: &str = "powder.pass";
    /// Analysis tables: the version of that pass.
    pub const PASS_VERSION: &str = "powder.pass_version";
    /// Analysis tables: what the table was computed from (content hash of
    /// the frames, or the keys of the tables summarized).
    pub const INPUT: &str = "powder.input";
}

/// Text from a file or a library error on one line: errors are one line.
pub fn one_line(s: impl std::fmt::Display) -> String {
    s.to_string().replace(['\n', '\r'], " ")
}
