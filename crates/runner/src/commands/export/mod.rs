//! `powder export FILE --format extxyz`: extended XYZ for OVITO.

use crate::store;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

/// Export formats.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Format {
    /// Extended XYZ: one block per frame, periodic cell in x and y.
    Extxyz,
}

/// Arguments of `powder export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A frame file written by powder.
    pub file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value = "extxyz")]
    pub format: Format,
    /// Output file (default: the input with the format's extension).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the export command.
pub fn run(a: &Args) -> Result<ExitCode> {
    let stored = store::read_frames(&a.file)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| a.file.with_extension("extxyz"));
    let mut text = String::new();
    for (run, cycle, p) in &stored.frames {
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
    store::write_bytes(&out, text.as_bytes(), true)?;
    println!("wrote {} ({} frames)", out.display(), stored.frames.len());
    Ok(ExitCode::SUCCESS)
}
