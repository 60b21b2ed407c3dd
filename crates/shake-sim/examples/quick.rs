use shake_sim::*;
fn main() {
    let n: usize = std::env::args().nth(1).map(|s| s.parse().unwrap()).unwrap_or(1300);
    let l: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(8.0);
    let seed: u64 = std::env::args().nth(3).map(|s| s.parse().unwrap()).unwrap_or(1);
    let t = std::time::Instant::now();
    let p = deposit(&DepositParams { n, box_length: l, seed }, |_| {}).unwrap();
    let dt = t.elapsed().as_secs_f64();
    let rep = packing_core::check::check_packing(&p);
    println!("n={n} time={dt:.3}s rate={:.0}/s top={:.2} contacts={} on_base={} overlaps={} unstable={} maxdepth={:e}",
      n as f64/dt, p.max_height(), rep.contacts, rep.on_base, rep.overlaps.len(), rep.unstable.len(), rep.max_depth);

    let mut v = analysis::VolumeFraction::new(5.0); v.accumulate(0,&p).unwrap(); let mut c = analysis::Coordination::new(5.0); c.accumulate(0,&p).unwrap(); let s = analysis::surface::surface_of(&p);
    let (v,c)=(v.finish()[0], c.finish()[0].clone()); println!("phi={:.4} c={:.4} sigma2={:.4} z0={:.3} slab={:?} hist={:?}", v.phi, c.mean, s.sigma2, s.z0, v.slab, c.histogram);
    if !rep.unstable.is_empty() { println!("unstable: {:?}", &rep.unstable[..rep.unstable.len().min(10)]); }
}
#[allow(dead_code)]
fn stats() {}
