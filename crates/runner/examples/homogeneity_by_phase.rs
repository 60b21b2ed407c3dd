//! Where the bulk's gradient of phi comes from: the paper's bed shaken at
//! one intensity, the slope of phi against height over the bulk slab
//! measured after the dilation, after the Monte Carlo and after the
//! stabilization of every cycle, averaged over the cycles after the first
//! third (docs/model.md section 7.1 reports what it gives).
//!
//!     cargo run --release -p runner --example homogeneity_by_phase -- EPS D E CYCLES [N]

use analysis::{BULK_MARGIN, Slab, block_average, homogeneity, volume::LAYER};
use shake_sim::consolidate::Consolidation;
use shake_sim::dilate::Dilation;
use shake_sim::rng::cycle_stream;
use shake_sim::stabilize::{Stabilization, StabilizationRule};
use shake_sim::{Bed, DepositParams, Phase, deposit};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let arg = |k: usize, d: f64| a.get(k).and_then(|s| s.parse().ok()).unwrap_or(d);
    let (eps, d, e, cycles) = (arg(1, 0.5), arg(2, 0.01), arg(3, 0.01), arg(4, 60.0) as u64);
    let n = arg(5, 1300.0) as usize;
    let p = deposit(
        &DepositParams {
            n,
            box_length: 8.0,
            seed: 1,
        },
        |_| {},
    )
    .expect("a deposit");
    let mut bed = Bed::new(p);
    // The slab is the bulk of the settled bed, kept for the three readings
    // of a cycle so that they measure the same heights.
    let slope = |bed: &Bed, slab: Slab| homogeneity(&bed.packing, slab, LAYER).slope;
    let (mut dil, mut mc, mut st) = (vec![], vec![], vec![]);
    for c in 1..=cycles {
        let Ok(slab) = Slab::bulk(&bed.packing, BULK_MARGIN) else {
            eprintln!("N {n} in L = 8 is too shallow for a bulk slab");
            std::process::exit(1);
        };
        let mut rng = cycle_stream(1, c);
        Dilation { eps, lateral: true }
            .apply(&mut bed, &mut rng)
            .unwrap();
        // The dilated bed, squeezed back to the slab's heights.
        let squeeze = |z: f64| 0.5 + (z - 0.5) / (1.0 + eps);
        let mut back = bed.clone();
        for q in back.packing.pos.iter_mut() {
            q.z = squeeze(q.z);
        }
        let after_dil = slope(&back, slab);
        Consolidation {
            d,
            e,
            batch: None,
            scheme: shake_sim::consolidate::Scheme::Serial,
        }
        .apply(&mut bed, &mut rng)
        .unwrap();
        let after_mc = slope(&bed, Slab::bulk(&bed.packing, BULK_MARGIN).unwrap_or(slab));
        Stabilization {
            rule: StabilizationRule::Passes,
        }
        .apply(&mut bed, &mut rng)
        .unwrap();
        let after_st = slope(&bed, Slab::bulk(&bed.packing, BULK_MARGIN).unwrap_or(slab));
        if c > cycles / 3 {
            dil.push(after_dil);
            mc.push(after_mc);
            st.push(after_st);
        }
    }
    let f = |v: &[f64]| {
        let b = block_average(v);
        format!("{:+.5} +/- {:.5}", b.mean, b.error)
    };
    println!(
        "N {n}, eps {eps}, d {d}, e {e}, cycles {}-{cycles}: slope of phi per diameter after the dilation (rescaled) {}, after the Monte Carlo {}, after the stabilization {}",
        cycles / 3 + 1,
        f(&dil),
        f(&mc),
        f(&st)
    );
}
