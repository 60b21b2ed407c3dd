//! What the analysis stage works on: the passes by their command-line names,
//! the run's inputs, and the key every table is checked against. A leaf of
//! `analyze`: the modules that compute and write the tables depend on it.

use analysis::Pass;
use packing_core::Packing;
use std::path::{Path, PathBuf};

/// A pass, as the command line names it (`--pass NAME`): the names and
/// helps of [`analysis::PASSES`].
pub fn pass_parser() -> impl clap::builder::TypedValueParser<Value = &'static Pass> {
    use clap::builder::TypedValueParser;
    let names = analysis::PASSES
        .iter()
        .map(|p| clap::builder::PossibleValue::new(p.name).help(p.about));
    clap::builder::PossibleValuesParser::new(names).map(|name: String| {
        analysis::registry::by_name(&name).expect("a possible value names a pass")
    })
}

/// Everything a pass needs: the run, its frames (read once, when a pass
/// needs them) and the steady-state window.
pub(super) struct RunInputs {
    pub(super) dir: PathBuf,
    pub(super) run_id: String,
    pub(super) fingerprint: String,
    pub(super) from_cycle: u64,
    pub(super) box_length: f64,
    /// Whether the bed is of unit spheres (some passes take one kind only).
    pub(super) unit_spheres: bool,
    /// Whether the bed has side walls.
    pub(super) walled: bool,
    pub(super) frames: Option<Vec<(u64, Packing)>>,
}

/// What a table must match to be up to date.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Key {
    pub(super) version: u32,
    pub(super) params: String,
    pub(super) input: String,
}

pub(super) fn table_path(dir: &Path, table: &str) -> PathBuf {
    crate::store::RunDir(dir).analysis_table(table)
}
