//! One module per subcommand.

pub mod analyze;
pub mod deposit;
pub mod export;
pub mod plot;
pub mod report;
pub mod run;
pub mod sweep;
pub mod verify;

/// Parses a box length, rejecting values the geometry does not support.
pub fn parse_box(s: &str) -> Result<f64, String> {
    let l: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
    packing_core::PeriodicBox::new(l)
        .map(|b| b.length())
        .map_err(|e| e.to_string())
}

/// Sizes rayon's global pool (default: all cores). The physics and the
/// tables do not depend on it; only the wall time does.
pub fn set_threads(threads: Option<u32>) {
    if let Some(t) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t as usize)
            .build_global()
            .ok();
    }
}
