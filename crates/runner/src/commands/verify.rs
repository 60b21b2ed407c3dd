//! `powder verify FILE`: invariants from the stored positions alone.

use crate::store;
use anyhow::Result;
use packing_core::check::check_packing;
use packing_core::tolerance::{CONTACT_TOL, OVERLAP_TOL};
use std::path::Path;
use std::process::ExitCode;

/// Runs the verify command.
pub fn run(file: &Path) -> Result<ExitCode> {
    let stored = store::read_frames(file)?;
    let mut bad = 0;
    for (run, cycle, p) in &stored.frames {
        let rep = check_packing(p);
        println!(
            "{run} cycle {cycle}: {} spheres, {} contacts, {} on the base, {} overlaps beyond {OVERLAP_TOL:e}, {} unstable (contact tolerance {CONTACT_TOL:e}), deepest overlap {:.2e}",
            rep.spheres,
            rep.contacts,
            rep.on_base,
            rep.overlaps.len(),
            rep.unstable.len(),
            rep.max_depth
        );
        for o in rep.overlaps.iter().take(5) {
            println!("  overlap: {o}");
        }
        for (i, d) in rep.outside.iter().take(5) {
            println!("  outside: sphere {i} is {d:.3e} outside the container (parry3d)");
        }
        for (i, k) in rep.unstable.iter().take(5) {
            println!("  unstable: sphere {i} with {k} contacts");
        }
        if !rep.is_ok() {
            bad += 1;
        }
    }
    if bad > 0 {
        eprintln!(
            "error: {}: {bad} of {} frames violate the invariants",
            file.display(),
            stored.frames.len()
        );
        Ok(ExitCode::FAILURE)
    } else {
        println!("ok: {} frames", stored.frames.len());
        Ok(ExitCode::SUCCESS)
    }
}
