//! The periodic boundary in every pass: a packing shifted sideways by whole
//! diameters (and wrapped back into the box) is the same packing, so every
//! pass must give the same result, whichever spheres the shift carries
//! across the boundary. A pass that mishandled the images would see
//! different neighbours near the edges and fail.

use analysis::contacts::ContactFrame;
use analysis::displacement::{DisplacementParams, Displacements};
use analysis::holes::{HoleParams, holes_in};
use analysis::pairs::{PairParams, Pairs};
use analysis::{BULK_MARGIN, Coordination, Slab, bridges_of, surface, volume};
use packing_core::Packing;
use packing_core::geometry::Vec3;
use shake_sim::{DepositParams, deposit};

fn shifted(p: &Packing, dx: f64, dy: f64) -> Packing {
    let mut q = p.clone();
    let l = p.bbox.length();
    for r in &mut q.pos {
        *r = Vec3::new((r.x + dx).rem_euclid(l), (r.y + dy).rem_euclid(l), r.z);
    }
    q
}

fn close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= 1e-9 * x.abs().max(1.0) || (x.is_nan() && y.is_nan()),
            "{what}[{k}]: {x} vs {y}"
        );
    }
}

#[test]
fn every_pass_is_blind_to_a_shift_across_the_boundary() {
    let p = deposit(
        &DepositParams {
            n: 700,
            box_length: 6.0,
            seed: 11,
        },
        |_| {},
    )
    .unwrap();
    let q = shifted(&p, 2.0, 5.0);
    // Another configuration of the same spheres for the displacement pass.
    let p2 = {
        let mut t = p.clone();
        for (k, r) in t.pos.iter_mut().enumerate() {
            r.z += 0.01 * ((k % 7) as f64 - 3.0);
        }
        t
    };
    let q2 = shifted(&p2, 2.0, 5.0);

    let slab = Slab::bulk(&p, BULK_MARGIN).unwrap();
    let slab_q = Slab::bulk(&q, BULK_MARGIN).unwrap();
    close(&[slab.lo, slab.hi], &[slab_q.lo, slab_q.hi], "slab");
    assert_eq!(
        volume::volume_fraction_in(&p, slab),
        volume::volume_fraction_in(&q, slab)
    );
    // The unit squares are permuted: the same heights, summed in another
    // order.
    let (sp, sq) = (surface::surface_of(&p), surface::surface_of(&q));
    close(&[sp.z0, sp.sigma2], &[sq.z0, sq.sigma2], "surface");
    assert_eq!(
        (sp.squares, sp.empty_squares),
        (sq.squares, sq.empty_squares)
    );

    let coord = |x: &Packing| {
        let mut c = Coordination::new(BULK_MARGIN);
        c.accumulate(0, x).unwrap();
        c.finish().remove(0)
    };
    // The slab's top is the mean surface height, summed in another order:
    // equal to round-off, the counts exactly.
    let (cp, cq) = (coord(&p), coord(&q));
    close(
        &[cp.slab.lo, cp.slab.hi],
        &[cq.slab.lo, cq.slab.hi],
        "coordination slab",
    );
    assert_eq!(
        (cp.spheres, cp.mean, &cp.histogram),
        (cq.spheres, cq.mean, &cq.histogram)
    );

    let (a, b) = (
        ContactFrame::of(0, &p, BULK_MARGIN).unwrap(),
        ContactFrame::of(0, &q, BULK_MARGIN).unwrap(),
    );
    for i in 0..p.len() {
        assert_eq!(a.of_sphere(i), b.of_sphere(i), "contacts of sphere {i}");
    }
    assert_eq!(bridges_of(0, &p), bridges_of(0, &q));

    let pairs = |x: &Packing| {
        let mut s = Pairs::new(PairParams::default());
        s.accumulate(x).unwrap();
        s.finish()
    };
    let (hp, hq) = (pairs(&p), pairs(&q));
    close(&hp.h, &hq.h, "h");
    close(&hp.g, &hq.g, "g");

    let disp = |x: &Packing, y: &Packing| {
        let mut s = Displacements::new(DisplacementParams::default());
        s.accumulate(x, y).unwrap();
        s.finish()
    };
    let (dp, dq) = (disp(&p, &p2), disp(&q, &q2));
    close(&dp.h, &dq.h, "H");
    close(&dp.g, &dq.g, "G");

    let radii = |x: &Packing| {
        let (h, _, _) = holes_in(x, slab, &HoleParams::default()).unwrap();
        let mut r: Vec<f64> = h.iter().map(|h| h.radius).collect();
        r.sort_by(f64::total_cmp);
        let mut sizes: Vec<usize> = {
            let mut s = vec![0usize; h.iter().map(|h| h.cluster as usize + 1).max().unwrap_or(0)];
            h.iter().for_each(|h| s[h.cluster as usize] += 1);
            s
        };
        sizes.sort_unstable();
        (r, sizes)
    };
    let ((rp, sp), (rq, sq)) = (radii(&p), radii(&q));
    assert!(rp.len() > 500, "{} holes", rp.len());
    close(&rp, &rq, "hole radii");
    assert_eq!(sp, sq, "hole cluster sizes");
}
