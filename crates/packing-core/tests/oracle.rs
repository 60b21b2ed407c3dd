//! The kernel's contact events against an independent computation: parry3d's
//! shape casting (f64 build), linear for the fall, nonlinear (a rigid
//! rotation about the kept contacts) for the two kinds of roll.

mod common;
use common::*;
use packing_core::Settler;
use packing_core::geometry::Vec3;
use packing_core::test_util::lcg;
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::query::{
    NonlinearRigidMotion, ShapeCastOptions, cast_shapes, cast_shapes_nonlinear,
};
use parry3d_f64::shape::Ball;

fn v(p: Vec3) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

/// Random obstacles in a box around `c`, none overlapping `keep` (and each
/// other), none touching the moving sphere's start `p`.
fn obstacles(
    rng: &mut impl FnMut() -> f64,
    c: Vec3,
    keep: &[Vec3],
    p: Vec3,
    count: usize,
) -> Vec<Vec3> {
    let mut out: Vec<Vec3> = Vec::new();
    let mut tries = 0;
    while out.len() < count && tries < 2000 {
        tries += 1;
        let q = c + Vec3::new(4.0 * rng() - 2.0, 4.0 * rng() - 2.0, 3.0 * rng() - 2.5);
        if q.z < 0.5 || (q - p).norm() < 1.05 {
            continue;
        }
        if keep.iter().chain(out.iter()).all(|k| (q - k).norm() >= 1.0) {
            out.push(q);
        }
    }
    out
}

/// Time of impact of a unit-rate motion of a ball at `p` against fixed balls.
fn parry_first_hit(motion: &NonlinearRigidMotion, obstacles: &[Vec3], end: f64) -> Option<f64> {
    let ball = Ball::new(0.5);
    obstacles
        .iter()
        .filter_map(|q| {
            let still = NonlinearRigidMotion::constant_position(Pose::from_translation(v(*q)));
            cast_shapes_nonlinear(motion, &ball, &still, &ball, 0.0, end, true)
                .unwrap()
                .map(|h| h.time_of_impact)
        })
        .reduce(f64::min)
}

#[test]
fn fall_events_match_parry_linear_cast() {
    let mut rng = lcg(11);
    let mut compared = 0;
    for _ in 0..300 {
        let p = Vec3::new(5.0, 5.0, 4.0 + 2.0 * rng());
        let obs = obstacles(&mut rng, Vec3::new(5.0, 5.0, 2.5), &[], p, 12);
        let ball = Ball::new(0.5);
        let hit = obs
            .iter()
            .filter_map(|q| {
                cast_shapes(
                    &Pose::from_translation(v(p)),
                    Vector::new(0.0, 0.0, -1.0),
                    &ball,
                    &Pose::from_translation(v(*q)),
                    Vector::ZERO,
                    &ball,
                    ShapeCastOptions::with_max_time_of_impact(10.0),
                )
                .unwrap()
                .map(|h| h.time_of_impact)
            })
            .reduce(f64::min);
        let Some(toi) = hit else { continue };
        let fixed: Vec<[f64; 3]> = obs.iter().map(|q| [q.x, q.y, q.z]).collect();
        let (mut pk, mut g) = scene(10.0, &fixed);
        let mut s = Settler::new().with_trace();
        let mut tie = || 0.5;
        drop_at(&mut pk, &mut g, [p.x, p.y, p.z], &mut tie, &mut s).unwrap();
        let kernel = p.z - s.trace()[0].z;
        assert!(
            (kernel - toi).abs() < 1e-6,
            "fall from {p:?}: kernel {kernel}, parry {toi}; obstacles {obs:?}"
        );
        compared += 1;
    }
    assert!(compared > 100, "only {compared} falls compared");
}

#[test]
fn one_sphere_roll_events_match_parry_nonlinear_cast() {
    let mut rng = lcg(23);
    let mut compared = 0;
    for _ in 0..400 {
        let a = Vec3::new(5.0, 5.0, 3.0);
        let (th, az) = (0.15 + 1.2 * rng(), std::f64::consts::TAU * rng());
        let h = Vec3::new(az.cos(), az.sin(), 0.0);
        let p = a + h * th.sin() + Vec3::z() * th.cos();
        let obs = obstacles(&mut rng, a, &[a], p, 10);
        // Skip configurations where an obstacle blocks the fall that follows
        // the roll in a way the comparison does not cover: only the roll matters.
        let axis = Vec3::z().cross(&h);
        let motion = NonlinearRigidMotion::new(
            Pose::from_translation(v(p)),
            v(a - p),
            Vector::ZERO,
            v(axis),
        );
        let end = std::f64::consts::FRAC_PI_2 - th;
        let Some(toi) = parry_first_hit(&motion, &obs, end) else {
            continue;
        };
        let mut fixed = vec![[a.x, a.y, a.z]];
        fixed.extend(obs.iter().map(|q| [q.x, q.y, q.z]));
        let (mut pk, mut g) = scene(10.0, &fixed);
        let mut s = Settler::new().with_trace();
        let mut tie = || 0.5;
        drop_at(&mut pk, &mut g, [p.x, p.y, p.z], &mut tie, &mut s).unwrap();
        let q = s.trace()[0] - a;
        let kernel = (p - a).angle(&q);
        assert!(
            (q.norm() - 1.0).abs() < 1e-12,
            "first segment rolls on the sphere"
        );
        assert!(
            (kernel - toi).abs() < 1e-6,
            "roll from {p:?}: kernel {kernel}, parry {toi}"
        );
        compared += 1;
    }
    assert!(compared > 100, "only {compared} rolls compared");
}

#[test]
fn two_sphere_roll_events_match_parry_nonlinear_cast() {
    let mut rng = lcg(37);
    let mut compared = 0;
    for _ in 0..600 {
        // Two fixed spheres a, b; the moving sphere starts near the top of
        // their circle, where both reactions are positive.
        let a = Vec3::new(5.0, 5.0, 3.0);
        let dl = 1.05 + 0.8 * rng();
        let tilt = 0.3 * (rng() - 0.5);
        let b = a + Vec3::new(dl * tilt.cos(), 0.0, dl * tilt.sin());
        let m = (a + b) * 0.5;
        let ax = (b - a).normalize();
        let rho = (1.0 - dl * dl / 4.0).sqrt();
        let e1 = (Vec3::new(0.0, 0.0, -1.0) + ax * ax.z).normalize();
        let e2 = ax.cross(&e1);
        let phi0 = std::f64::consts::PI - (0.1 + 0.6 * rng());
        let p = m + (e1 * phi0.cos() + e2 * phi0.sin()) * rho;
        let obs = obstacles(&mut rng, m, &[a, b], p, 10);
        let mut fixed = vec![[a.x, a.y, a.z], [b.x, b.y, b.z]];
        fixed.extend(obs.iter().map(|q| [q.x, q.y, q.z]));
        let (mut pk, mut g) = scene(10.0, &fixed);
        let mut s = Settler::new().with_trace();
        let mut tie = || 0.5;
        drop_at(&mut pk, &mut g, [p.x, p.y, p.z], &mut tie, &mut s).unwrap();
        let q = s.trace()[0];
        if ((q - a).norm() - 1.0).abs() > 1e-12
            || ((q - b).norm() - 1.0).abs() > 1e-12
            || (q - p).norm() < 1e-9
        {
            continue; // the first segment was not a roll on both
        }
        // Rolling towards the lowest point: phi decreases from phi0 > 0, a
        // rotation by -1 about the axis through m (right-handed in (e1, e2)).
        let axis = e1.cross(&e2) * -1.0;
        let motion = NonlinearRigidMotion::new(
            Pose::from_translation(v(p)),
            v(m - p),
            Vector::ZERO,
            v(axis),
        );
        let end = phi0; // to the lowest point at most
        let toi = parry_first_hit(&motion, &obs, end);
        let kernel = (p - m).angle(&(q - m));
        match toi {
            Some(t) if t < kernel + 1e-6 => {
                assert!(
                    (kernel - t).abs() < 1e-6,
                    "circle roll from {p:?}: kernel {kernel}, parry {t}"
                );
                compared += 1;
            }
            // The kernel stopped earlier: a reaction vanished or the base was
            // met; then no obstacle may be met before.
            Some(t) => assert!(
                t > kernel,
                "kernel passed through an obstacle at {t} < {kernel}"
            ),
            None => {}
        }
    }
    assert!(compared > 50, "only {compared} circle rolls compared");
}
