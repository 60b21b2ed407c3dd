//! The kernel inside containers: random deposits into a box, a tube and a
//! hopper keep every invariant after every sphere (no overlap with a sphere
//! or a wall, every sphere stable with walls among its contacts, and no
//! sphere outside the container by parry3d's distance); hand-made cases of
//! each wall path (a roll on a sphere and a wall, a slide down a slanted
//! wall, a rest in a corner).

mod common;
use common::env_or;
use packing_core::check::check_packing;
use packing_core::geometry::Vec3;
use packing_core::{CellGrid, Container, ContainerKind, Packing, Settler, Support};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn tube(diameter: f64) -> ContainerKind {
    ContainerKind::Tube {
        diameter,
        sides: 48,
    }
}

fn hopper() -> ContainerKind {
    ContainerKind::Hopper {
        diameter: 4.0,
        sides: 12,
        angle: 30.0,
        height: 3.0,
    }
}

fn empty(kind: ContainerKind, largest_diameter: f64) -> (Packing, CellGrid) {
    let c = Container::new(kind, largest_diameter).unwrap();
    let p = Packing::in_container(c).unwrap();
    let g = CellGrid::for_radii(p.bbox, [0.5 * largest_diameter].into_iter());
    (p, g)
}

/// A drop point inside the container's top cross-section for a sphere of
/// radius `r`, from fractions `(fx, fy)` of the bounding square (rejected
/// and retried along a fixed sequence until inside).
fn drop_point(p: &Packing, fx: f64, fy: f64, r: f64, z: f64) -> Vec3 {
    let l = p.bbox.length();
    let (mut a, mut b) = (fx, fy);
    for _ in 0..1000 {
        let q = Vec3::new(a * l, b * l, z);
        if p.container.admits(&q, r) {
            return q;
        }
        a = (a + 0.618_033_988_75).fract();
        b = (b + 0.414_213_562_37).fract();
    }
    panic!("no drop point inside the container");
}

fn deposit(
    kind: ContainerKind,
    drops: &[(f64, f64, f64)],
    ties: &[f64],
    sizes: bool,
) -> Result<Packing, String> {
    let largest = if sizes { 1.5 } else { 1.0 };
    let (mut p, mut g) = empty(kind, largest);
    if sizes {
        g = CellGrid::for_radii(p.bbox, [0.375, 0.75].into_iter());
    }
    let mut s = Settler::new();
    let mut t = 0usize;
    let mut tie = || {
        t += 1;
        ties[t % ties.len()]
    };
    for (n, &(fx, fy, u)) in drops.iter().enumerate() {
        let r = if !sizes {
            0.5
        } else if u < 0.3 {
            0.75
        } else {
            0.375
        };
        let z = p.max_height() + 2.0 + r;
        let q = drop_point(&p, fx, fy, r, z);
        let id = p.push_sized(q, r, Support::None);
        let out = s
            .settle(&mut p, &mut g, id.index(), &mut tie)
            .map_err(|e| format!("sphere {n}: {e}"))?;
        if out.drop < 0.0 {
            return Err(format!("sphere {n} rose"));
        }
        let rep = check_packing(&p);
        if !(rep.is_ok() && rep.max_depth < 1e-9) {
            return Err(format!(
                "after sphere {n} (r = {r}) in {kind:?}: overlaps {:?}, unstable {:?}, outside {:?}, deepest {}",
                rep.overlaps, rep.unstable, rep.outside, rep.max_depth
            ));
        }
    }
    Ok(p)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: env_or("POWDER_CONTAINER_CASES", 16) as u32,
        rng_seed: RngSeed::Fixed(env_or("POWDER_PROPTEST_SEED", 31)),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random deposits into each kind of container, of unit spheres or of
    /// two sizes: after every sphere, the invariants hold by the packing's
    /// check, whose last test is parry3d's distance to the container.
    #[test]
    fn deposits_into_containers_keep_the_invariants(
        kind in 0u8..5,
        sizes in any::<bool>(),
        drops in prop::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 1..80),
        ties in prop::collection::vec(0.0f64..1.0, 1..8),
    ) {
        let kind = match kind {
            0 => ContainerKind::Box { width: 5.0 },
            1 => tube(4.0),
            2 => tube(6.5),
            3 => hopper(),
            _ => ContainerKind::Slab { width: 4.0, period: 14.0 },
        };
        deposit(kind, &drops, &ties, sizes).map_err(TestCaseError::fail)?;
    }
}

/// A tube fills: its walls carry spheres (some rest on a wall), the
/// spheres touching a wall sit at the wall's plane, and the supports name
/// walls by index.
#[test]
fn a_tube_fills_and_its_walls_carry_spheres() {
    let drops: Vec<(f64, f64, f64)> = (0..300)
        .map(|k| {
            let a = (k as f64 * 0.754_877_666).fract();
            let b = (k as f64 * 0.569_840_291).fract();
            (a, b, 0.5)
        })
        .collect();
    let p = deposit(tube(5.0), &drops, &[0.3, 0.7, 0.1], false).unwrap();
    let on_walls = p.support.iter().filter(|s| !s.walls().is_empty()).count();
    assert!(on_walls > 20, "only {on_walls} of 300 rest on a wall");
    let rep = check_packing(&p);
    assert!(
        rep.wall_contacts > 50,
        "{} wall contacts",
        rep.wall_contacts
    );
    for (i, s) in p.support.iter().enumerate() {
        for &w in s.walls() {
            let gap = p.container.walls()[w as usize].gap(&p.pos[i], p.radius[i]);
            assert!(gap.abs() < 1e-12, "sphere {i} on wall {w} at gap {gap:e}");
        }
    }
    // Nothing wraps across the periodic box in a container.
    assert!(p.image.iter().all(|im| *im == [0, 0]));
}

/// A sphere dropped onto a sphere that touches a vertical wall rolls off
/// it into the wall, then down the circle about the wall's normal, and
/// comes to rest on the base against the wall: the roll on a sphere and a
/// wall ends where the sphere's reaction vanishes (level with its centre),
/// the fall then reaches the base.
#[test]
fn a_sphere_rolls_between_a_sphere_and_a_wall_to_the_base() {
    let (mut p, mut g) = empty(ContainerKind::Box { width: 6.0 }, 1.0);
    // The wall x = 5 (the box of width 6 centred in the period 16); the
    // sphere below is half a diameter from it, the drop between the two.
    let below = p.push(Vec3::new(6.0, 8.0, 0.5), Support::Base);
    g.insert(below.0, &p.pos[0], 0.5);
    let id = p.push(Vec3::new(5.6, 8.1, 3.0), Support::None);
    let mut tie = || 0.5;
    let out = Settler::new()
        .settle(&mut p, &mut g, id.index(), &mut tie)
        .unwrap();
    assert_eq!(out.support, Support::Base, "{out:?} at {:?}", p.pos[1]);
    let q = p.pos[1];
    assert!((q.z - 0.5).abs() < 1e-12);
    assert!((q.x - 5.5).abs() < 1e-9, "against the wall: {q:?}");
    assert!(
        ((q - p.pos[0]).norm() - 1.0).abs() < 1e-9,
        "touching: {q:?}"
    );
}

/// A sphere dropped into a hopper slides down a slanted wall to the base
/// and rests on the base, against the wall.
#[test]
fn a_sphere_slides_down_a_hopper_wall() {
    let (mut p, mut g) = empty(hopper(), 1.0);
    let l = p.bbox.length();
    // Off the axis towards a face, high enough to meet the slanted wall.
    let start = drop_point(&p, 0.5, 0.5, 0.5, 2.5) + Vec3::new(2.4, 0.0, 0.0);
    assert!(p.container.admits(&start, 0.5), "{start:?} in L = {l}");
    let id = p.push(start, Support::None);
    let mut tie = || 0.5;
    let out = Settler::new()
        .settle(&mut p, &mut g, id.index(), &mut tie)
        .unwrap();
    let q = p.pos[0];
    assert_eq!(out.support, Support::Base, "{q:?}");
    assert!((q.z - 0.5).abs() < 1e-12);
    let gap = p.container.min_gap(&q, 0.5);
    assert!(
        gap.abs() < 1e-9,
        "against the wall at the base: gap {gap:e}"
    );
    assert!(out.segments >= 2, "fell, then slid: {out:?}");
}

fn v(p: Vec3) -> parry3d_f64::math::Vector {
    parry3d_f64::math::Vector::new(p.x, p.y, p.z)
}

/// A fall inside a hopper ends where parry3d's linear cast of the ball
/// first meets a side face (or on the base): the kernel's event against a
/// slanted plane, solved analytically, against an independent shape cast.
#[test]
fn falls_meet_hopper_walls_where_parry_casts_say() {
    use parry3d_f64::math::Pose;
    use parry3d_f64::query::{ShapeCastOptions, cast_shapes};
    use parry3d_f64::shape::Ball;
    let mut rng = packing_core::test_util::lcg(5);
    let mut on_walls = 0;
    for _ in 0..300 {
        let (mut p, mut g) = empty(hopper(), 1.0);
        let [x0, y0] = p.container.origin();
        let (a, s, z) = (
            std::f64::consts::TAU * rng(),
            3.3 * rng(),
            1.0 + 2.5 * rng(),
        );
        let start = Vec3::new(x0 + s * a.cos(), y0 + s * a.sin(), z);
        if !p.container.admits(&start, 0.5) {
            continue;
        }
        let ball = Ball::new(0.5);
        let toi = p
            .container
            .side_faces()
            .iter()
            .filter_map(|t| {
                cast_shapes(
                    &Pose::from_translation(v(start)),
                    parry3d_f64::math::Vector::new(0.0, 0.0, -1.0),
                    &ball,
                    &Pose::IDENTITY,
                    parry3d_f64::math::Vector::ZERO,
                    t,
                    ShapeCastOptions::with_max_time_of_impact(10.0),
                )
                .unwrap()
                .map(|h| h.time_of_impact)
            })
            .fold(start.z - 0.5, f64::min);
        let id = p.push(start, Support::None);
        let mut s = Settler::new().with_trace();
        let mut tie = || 0.5;
        s.settle(&mut p, &mut g, id.index(), &mut tie).unwrap();
        let kernel = start.z - s.trace()[0].z;
        assert!(
            (kernel - toi).abs() < 1e-7,
            "fall from {start:?}: kernel {kernel}, parry {toi}"
        );
        on_walls += usize::from(toi < start.z - 0.5 - 1e-6);
    }
    assert!(on_walls > 50, "only {on_walls} falls met a wall");
}

/// A roll on a sphere beside a tube's wall ends where parry3d's nonlinear
/// cast (a rotation about the sphere's centre) first meets a side face, or
/// at the equator when no face is met before.
#[test]
fn rolls_towards_a_tube_wall_end_where_parry_casts_say() {
    use parry3d_f64::math::Pose;
    use parry3d_f64::query::{NonlinearRigidMotion, cast_shapes_nonlinear};
    use parry3d_f64::shape::Ball;
    let mut rng = packing_core::test_util::lcg(9);
    let mut compared = 0;
    for _ in 0..300 {
        let (mut p, mut g) = empty(tube(6.0), 1.0);
        let [x0, y0] = p.container.origin();
        // Sphere a on the base, its gap to the wall in x (a face's middle
        // lies on the +x axis) from 0.05 to 0.9; the drop just inside it.
        let gap = 0.05 + 0.85 * rng();
        let a = Vec3::new(x0 + 3.0 - 0.5 - gap, y0 + 0.4 * (rng() - 0.5), 0.5);
        let below = p.push(a, Support::Base);
        g.insert(below.0, &a, 0.5);
        let off = 0.05 + 0.3 * rng();
        let az = 0.6 * (rng() - 0.5);
        let start = a + Vec3::new(off * az.cos(), off * az.sin(), 2.0);
        if !p.container.admits(&start, 0.5) {
            continue;
        }
        let id = p.push(start, Support::None);
        let mut s = Settler::new().with_trace();
        let mut tie = || 0.5;
        s.settle(&mut p, &mut g, id.index(), &mut tie).unwrap();
        let tr = s.trace();
        let (q0, q1) = (tr[0], tr[1]);
        if ((q0 - a).norm() - 1.0).abs() > 1e-12 || ((q1 - a).norm() - 1.0).abs() > 1e-12 {
            continue; // the second segment was not a roll on a
        }
        let h = Vec3::new(q0.x - a.x, q0.y - a.y, 0.0).normalize();
        let axis = Vec3::z().cross(&h);
        let motion = NonlinearRigidMotion::new(
            Pose::from_translation(v(q0)),
            v(a - q0),
            parry3d_f64::math::Vector::ZERO,
            v(axis),
        );
        let th0 = (q0 - a).angle(&Vec3::z());
        let end = std::f64::consts::FRAC_PI_2 - th0;
        let ball = Ball::new(0.5);
        let still = NonlinearRigidMotion::constant_position(Pose::IDENTITY);
        let toi = p
            .container
            .side_faces()
            .iter()
            .filter_map(|t| {
                cast_shapes_nonlinear(&motion, &ball, &still, t, 0.0, end, true)
                    .unwrap()
                    .map(|h| h.time_of_impact)
            })
            .fold(end, f64::min);
        let kernel = (q0 - a).angle(&(q1 - a));
        assert!(
            (kernel - toi).abs() < 1e-6,
            "roll by a wall at gap {gap}: kernel {kernel}, parry {toi}"
        );
        compared += usize::from(toi < end - 1e-6);
    }
    assert!(compared > 50, "only {compared} rolls met the wall");
}
