//! `powder export RUN_DIR|FILE --format extxyz|vtk [--cycles A..B]`: the
//! stored frames for viewers. Extended XYZ for OVITO (one file, a block per
//! frame); VTK for ParaView (`vtk.rs`: a folder of `.vtp` files per frame
//! and `.pvd` collections that play them as a time series).

mod vtk;

use crate::store::{self, RunDir};
use anyhow::{Result, bail};
use packing_core::Packing;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Extended XYZ: one block per frame, periodic cell in x and y.
    Extxyz,
    /// VTK XML PolyData: spheres, contacts and mutual supports per frame,
    /// the box's outline, and `.pvd` collections (ParaView).
    Vtk,
}

/// Arguments of `powder export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run folder (its frames.parquet) or a frame file written by powder.
    pub file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "extxyz")]
    pub format: Format,
    /// Only the frames of cycles A to B, both included (`A..B`; `A..` or
    /// `..B` leave an end open).
    #[arg(long)]
    pub cycles: Option<String>,
    /// Output: a file for extxyz (default: the input with the extension
    /// .extxyz), a folder for vtk (default: `vtk/` beside the frames).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the export command.
pub fn run(a: &Args) -> Result<ExitCode> {
    let frames_path = if RunDir(&a.file).is_run() {
        RunDir(&a.file).frames()
    } else if a.file.is_dir() {
        bail!(
            "{}: a folder without manifest.json: not a run folder",
            a.file.display()
        );
    } else {
        a.file.clone()
    };
    let stored = store::read_frames(&frames_path)?;
    let range = match &a.cycles {
        Some(text) => Some(parse_cycles(text)?),
        None => None,
    };
    let frames = select(&stored.frames, range, &frames_path)?;
    match a.format {
        Format::Extxyz => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| frames_path.with_extension("extxyz"));
            extxyz(&frames, &out)
        }
        Format::Vtk => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| frames_path.parent().unwrap_or(Path::new(".")).join("vtk"));
            vtk::export(&stored.frames, &frames, &out)
        }
    }
}

/// A stored frame: run id, cycle, configuration.
pub(super) type Frame = (String, u64, Packing);

/// Parses `A..B`, `A..` or `..B` (cycles, both ends included).
fn parse_cycles(text: &str) -> Result<(u64, u64)> {
    let bad =
        || anyhow::anyhow!("--cycles {text}: expected A..B (cycles, both included), A.. or ..B");
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let end = |s: &str, open: u64| -> Result<u64> {
        if s.trim().is_empty() {
            Ok(open)
        } else {
            s.trim().parse::<u64>().map_err(|_| bad())
        }
    };
    let (lo, hi) = (end(a, 0)?, end(b, u64::MAX)?);
    if lo > hi {
        bail!("--cycles {text}: the first cycle is after the last");
    }
    Ok((lo, hi))
}

/// The frames in `range` (all without one); an error when the range holds
/// none of the stored frames, naming what is stored.
fn select<'a>(
    frames: &'a [Frame],
    range: Option<(u64, u64)>,
    path: &Path,
) -> Result<Vec<&'a Frame>> {
    if frames.is_empty() {
        bail!("{}: no frames stored", path.display());
    }
    let picked: Vec<&Frame> = frames
        .iter()
        .filter(|f| range.is_none_or(|(lo, hi)| f.1 >= lo && f.1 <= hi))
        .collect();
    if picked.is_empty() {
        let (lo, hi) = range.expect("a range picked nothing");
        let first = frames.iter().map(|f| f.1).min().unwrap_or(0);
        let last = frames.iter().map(|f| f.1).max().unwrap_or(0);
        let shown = |c: u64| {
            if c == u64::MAX {
                String::new()
            } else {
                c.to_string()
            }
        };
        bail!(
            "--cycles {}..{}: outside the stored frames of {} (cycles {first} to {last})",
            shown(lo),
            shown(hi),
            path.display()
        );
    }
    Ok(picked)
}

/// Extended XYZ: one block per frame.
fn extxyz(frames: &[&Frame], out: &Path) -> Result<ExitCode> {
    let mut text = String::new();
    for (run, cycle, p) in frames.iter().map(|f| (&f.0, f.1, &f.2)) {
        let l = p.bbox.length();
        // The cell's height only frames the picture: pbc is off along z.
        let h = (p.max_height() + 2.0 * p.largest_radius()).ceil();
        // A walled axis is not periodic for the viewer either.
        let pbc = match p.container.kind() {
            packing_core::ContainerKind::Periodic => "T T F",
            packing_core::ContainerKind::Slab { .. } => "F T F",
            _ => "F F F",
        };
        text.push_str(&format!("{}\n", p.len()));
        text.push_str(&format!(
            "Lattice=\"{l:?} 0.0 0.0 0.0 {l:?} 0.0 0.0 0.0 {h:?}\" Properties=species:S:1:pos:R:3:radius:R:1:id:I:1 pbc=\"{pbc}\" run=\"{run}\" cycle={cycle}\n"
        ));
        // Each sphere's own radius (OVITO's `radius` property): 0.5 for a
        // unit sphere, as before sizes.
        for (i, (r, radius)) in p.pos.iter().zip(&p.radius).enumerate() {
            text.push_str(&format!("S {:?} {:?} {:?} {radius:?} {i}\n", r.x, r.y, r.z));
        }
    }
    // The one atomic writer: a failed write removes its temporary file and
    // names the output, not the temporary.
    store::write_bytes(out, text.as_bytes(), true)?;
    println!("wrote {} ({} frames)", out.display(), frames.len());
    Ok(ExitCode::SUCCESS)
}
