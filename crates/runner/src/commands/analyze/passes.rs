//! One pass computed and written: the frames (or, for `steady`, the other
//! passes' tables) go to `analysis`, which says what the tables hold; each
//! table that comes back is written with the pass's key.

use super::inputs::*;
use super::steady::steady;
use super::tables::{Bar, write};
use anyhow::{Result, bail};

/// Computes a pass and writes its tables; returns a one-line summary.
pub(super) fn compute(pass: PassName, ctx: &RunInputs, key: &Key) -> Result<String> {
    let out = if pass == PassName::Steady {
        steady(ctx)?
    } else {
        let frames = ctx.frames.as_ref().expect("frames are loaded");
        analysis::compute::run(
            pass.kind(),
            frames,
            &ctx.params,
            ctx.from_cycle,
            &Bar::default(),
        )?
    };
    let names: Vec<&str> = out.tables.iter().map(|t| t.name).collect();
    if names != pass.tables() {
        bail!(
            "pass {} made the tables {names:?}, not {:?} (a bug)",
            pass.name(),
            pass.tables()
        );
    }
    for table in &out.tables {
        write(ctx, pass, table, key)?;
    }
    Ok(out.summary)
}
