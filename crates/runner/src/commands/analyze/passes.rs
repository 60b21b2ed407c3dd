//! One pass computed and written: the frames (or, for `steady`, the other
//! passes' tables) go to `analysis`, which says what the tables hold; each
//! table that comes back is written with the pass's key.

use super::inputs::*;
use super::steady::steady;
use super::tables::{Bar, write};
use analysis::{Pass, Source};
use anyhow::{Result, bail};

/// Computes a pass and writes its tables; returns a one-line summary.
pub(super) fn compute(pass: &Pass, ctx: &RunInputs, key: &Key) -> Result<String> {
    let out = match pass.source {
        Source::Summary(_) => steady(ctx)?,
        Source::Frames(compute) => {
            let frames = ctx.frames.as_ref().expect("frames are loaded");
            compute(frames, ctx.from_cycle, &Bar::default())?
        }
    };
    let names: Vec<&str> = out.tables.iter().map(|t| t.name).collect();
    if names != pass.tables {
        bail!(
            "pass {} made the tables {names:?}, not {:?} (a bug)",
            pass.name,
            pass.tables
        );
    }
    for table in &out.tables {
        write(ctx, pass, table, key)?;
    }
    Ok(out.summary)
}
