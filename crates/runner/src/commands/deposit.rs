//! `powder deposit`: a sequential deposit, written, verified and measured.

use crate::progress::Progress;
use crate::store;
use anyhow::{Context, Result, bail};
use packing_core::check::check_packing;
use shake_sim::{DepositParams, deposit};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `powder deposit`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of spheres (the paper's bed: 1300).
    #[arg(long, default_value_t = 1300, value_parser = clap::value_parser!(u32).range(1..), allow_negative_numbers = true)]
    pub n: u32,
    /// Box repeat length L in x and y, in diameters (>= 3; the paper's: 8).
    #[arg(long = "box", value_name = "L", default_value = "8", value_parser = super::parse_box, allow_negative_numbers = true)]
    pub box_length: f64,
    /// Seed of the random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output Parquet file (default: data/deposits/deposit-n<N>-L<L>-seed<S>.parquet).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the deposit command.
pub fn run(a: &Args) -> Result<ExitCode> {
    let params = DepositParams {
        n: a.n as usize,
        box_length: a.box_length,
        seed: a.seed,
    };
    crate::limits::check_bed(
        "powder deposit: --n and --box",
        params.n,
        params.box_length,
        0.0,
        false,
        crate::limits::available_memory(),
    )?;
    let run_id = format!("deposit-n{}-L{}-seed{}", a.n, a.box_length, a.seed);
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| crate::store::default_deposit(&run_id));
    let mut bar = Progress::new("deposit", params.n as u64);
    let t0 = Instant::now();
    let packing = deposit(&params, |k| bar.update(k as u64, None)).context("deposit failed")?;
    let secs = t0.elapsed().as_secs_f64();
    bar.finish();

    let params_json = format!(
        r#"{{"kind":"deposit","n":{},"box_length":{:?},"seed":{}}}"#,
        params.n, params.box_length, params.seed
    );
    // Checked before it is written: a deposit that fails its check must not
    // be left as a file that looks like a good one.
    let rep = check_packing(&packing);
    if !rep.is_ok() {
        bail!(
            "{}: not written: the deposit fails its check ({} overlaps beyond tolerance, {} unstable spheres, deepest overlap {:.2e})",
            out.display(),
            rep.overlaps.len(),
            rep.unstable.len(),
            rep.max_depth
        );
    }
    let batch = store::frame_batch(&run_id, 0, &packing);
    let md = store::frame_metadata(&run_id, params.box_length, &params_json, false);
    store::write_table_atomic(&out, batch.schema(), &[batch], &md)?;

    println!(
        "deposited {} spheres in L = {} (seed {}) in {secs:.3} s ({:.0} spheres/s)",
        params.n,
        params.box_length,
        params.seed,
        params.n as f64 / secs
    );
    println!("wrote {}", out.display());
    println!(
        "verify: {} overlaps beyond tolerance, {} unstable spheres, deepest overlap {:.2e}, {} contacts, {} on the base",
        rep.overlaps.len(),
        rep.unstable.len(),
        rep.max_depth,
        rep.contacts,
        rep.on_base
    );
    let m = analysis::measure_frame(0, &packing);
    let surf = m.surface;
    println!(
        "surface: bed height z0 = {:.4}, width sigma^2 = {:.4} ({} squares)",
        surf.z0, surf.sigma2, surf.squares
    );
    match m.volume.and_then(|v| m.coordination.map(|c| (v, c))) {
        Ok((v, c)) => {
            println!("bulk slab: {:.4} <= z < {:.4}", v.slab.lo, v.slab.hi);
            println!("bulk volume fraction phi = {:.4}", v.phi);
            let pn: Vec<String> = (0..c.histogram.len())
                .filter(|&k| c.histogram[k] > 0)
                .map(|k| format!("P({k}) = {:.3}", c.p(k)))
                .collect();
            println!(
                "bulk coordination c = {:.4} over {} spheres; {}",
                c.mean,
                c.spheres,
                pn.join(", ")
            );
        }
        Err(e) => println!("bulk: not measured ({e})"),
    }
    Ok(ExitCode::SUCCESS)
}
