//! The registry: every pass in the order they run. Adding a pass is its
//! computation with its [`Pass`] and one line in [`PASSES`].

use crate::pass::{Pass, Source};

/// Every pass, in the order they run (the steady-state summary last, since
/// it reads the others' tables).
pub static PASSES: [&Pass; 14] = [
    &crate::compute::VOLUME,
    &crate::compute::COORDINATION,
    &crate::compute::CONTACTS,
    &crate::compute::PAIRS,
    &crate::compute::DISPLACEMENT,
    &crate::compute::HOLES,
    &crate::compute::SURFACE,
    &crate::compute::BRIDGES,
    &crate::compute::BRIDGE_TRACKS,
    &crate::compute::SEGREGATION,
    &crate::compute::CLASS_MOTION,
    &crate::compute::CLASS_PAIRS,
    &crate::compute::WALLS,
    &crate::steady::PASS,
];

/// The pass of that name.
pub fn by_name(name: &str) -> Option<&'static Pass> {
    PASSES.iter().copied().find(|p| p.name == name)
}

/// A pass's place in the running order.
pub fn rank(pass: &Pass) -> usize {
    PASSES
        .iter()
        .position(|p| p.name == pass.name)
        .unwrap_or(PASSES.len())
}

/// The passes whose tables the steady-state summary reads.
pub fn summarized() -> Vec<&'static Pass> {
    PASSES
        .iter()
        .flat_map(|p| match p.source {
            Source::Summary(of) => of.to_vec(),
            Source::Frames(_) => Vec::new(),
        })
        .filter_map(by_name)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Names are unique, every pass has tables, no two passes write the
    /// same table, and the summary reads passes that run before it.
    #[test]
    fn the_registry_is_consistent() {
        let mut names: Vec<&str> = PASSES.iter().map(|p| p.name).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), PASSES.len());
        let mut tables: Vec<&str> = PASSES.iter().flat_map(|p| p.tables.to_vec()).collect();
        let all = tables.len();
        tables.sort();
        tables.dedup();
        assert_eq!(tables.len(), all);
        let steady = by_name("steady").unwrap();
        for p in summarized() {
            assert!(rank(p) < rank(steady), "{}", p.name);
        }
        assert_eq!(summarized().len(), 7);
    }
}
