//! The containers' shapes, walls, volumes and refusals.

use super::*;

#[test]
fn a_box_has_four_walls_at_its_sides() {
    let c = Container::new(ContainerKind::Box { width: 6.0 }, 1.0).unwrap();
    assert_eq!(c.walls().len(), 4);
    assert_eq!(c.period(), 16.0);
    assert_eq!((c.period() * 64.0).fract(), 0.0);
    let mid = Vec3::new(8.0, 8.0, 3.0);
    assert!((c.min_gap(&mid, 0.5) - 2.5).abs() < 1e-12);
    // The walls at x = 5 and 11 (the box centred in the period 16).
    assert!(c.admits(&Vec3::new(5.5, 8.0, 1.0), 0.5));
    assert!(!c.admits(&Vec3::new(5.4, 8.0, 1.0), 0.5));
    assert!((c.boundary_distance(&Vec3::new(5.7, 8.0, 1.0)) - 0.7).abs() < 1e-12);
    assert!((c.boundary_distance(&Vec3::new(8.0, 8.0, 0.4)) - 0.4).abs() < 1e-12);
    assert!(c.boundary_distance(&Vec3::new(4.0, 8.0, 1.0)) < 0.0);
    assert_eq!(c.area_at(3.0, 16.0), 36.0);
    assert_eq!(c.layer_volume(1.0, 0.5, 16.0), 18.0);
}

#[test]
fn a_tube_has_its_sides_as_vertical_walls_at_half_its_diameter() {
    let c = Container::new(
        ContainerKind::Tube {
            diameter: 9.0,
            sides: 48,
        },
        1.0,
    )
    .unwrap();
    assert_eq!(c.walls().len(), 48);
    let [x0, y0] = c.origin();
    let axis = Vec3::new(x0, y0, 2.0);
    for w in c.walls() {
        assert_eq!(w.normal.z, 0.0);
        assert!((w.normal.norm() - 1.0).abs() < 1e-15);
        assert!((w.gap(&axis, 0.0) - 4.5).abs() < 1e-9, "{w:?}");
    }
    // parry3d's distance from the axis is the apothem.
    assert!((c.boundary_distance(&axis) - 2.0).abs() < 1e-9);
    let high = Vec3::new(x0, y0, 20.0);
    assert!((c.boundary_distance(&high) - 4.5).abs() < 1e-9);
    let area = c.area_at(1.0, c.period());
    assert!(area > PI * 4.5 * 4.5 && area < PI * 4.5 * 4.5 * 1.01);
    // The minimum image of two centres inside is their difference.
    let b = crate::PeriodicBox::new(c.period()).unwrap();
    let (p, q) = (Vec3::new(x0 - 4.0, y0, 1.0), Vec3::new(x0 + 4.0, y0, 1.0));
    assert_eq!(b.separation(&p, &q), q - p);
}

#[test]
fn a_hopper_narrows_downwards_and_turns_vertical_at_its_height() {
    let c = Container::new(
        ContainerKind::Hopper {
            diameter: 6.0,
            sides: 12,
            angle: 30.0,
            height: 5.0,
        },
        1.0,
    )
    .unwrap();
    assert_eq!(c.walls().len(), 24);
    let [x0, y0] = c.origin();
    let slanted = c.walls().iter().filter(|w| w.normal.z > 0.0).count();
    assert_eq!(slanted, 12);
    let grow = (30.0 * PI / 180.0).tan();
    for z in [0.0, 2.0, 5.0, 9.0] {
        let axis = Vec3::new(x0, y0, z);
        let want = 3.0 + z.min(5.0) * grow;
        // Horizontal distance to the nearest wall at that height.
        let horizontal = c
            .walls()
            .iter()
            .map(|w| w.gap(&axis, 0.0) / w.normal.xy().norm())
            .fold(f64::INFINITY, f64::min);
        assert!((horizontal - want).abs() < 1e-9, "z = {z}: {horizontal}");
    }
    // The layer volumes add up to the integral of the area, by layers
    // thin enough for the midpoint rule.
    let l = c.period();
    let whole = c.layer_volume(0.0, 7.0, l);
    let sum: f64 = (0..7000)
        .map(|k| c.area_at((k as f64 + 0.5) * 1e-3, l) * 1e-3)
        .sum();
    assert!((whole - sum).abs() < 1e-5 * whole, "{whole} against {sum}");
    let parts = c.layer_volume(0.0, 2.0, l) + c.layer_volume(2.0, 5.0, l);
    assert!((whole - parts).abs() < 1e-9 * whole);
}

#[test]
fn hostile_containers_are_refused_naming_the_key() {
    let narrow = Container::new(
        ContainerKind::Tube {
            diameter: 1.5,
            sides: 48,
        },
        1.0,
    );
    assert!(matches!(narrow, Err(ContainerError::TooNarrow { .. })));
    let sides = Container::new(
        ContainerKind::Tube {
            diameter: 9.0,
            sides: 2,
        },
        1.0,
    );
    assert_eq!(sides, Err(ContainerError::TooFewSides(2)));
    for angle in [0.0, 90.0, -5.0, f64::NAN] {
        let h = Container::new(
            ContainerKind::Hopper {
                diameter: 6.0,
                sides: 12,
                angle,
                height: 4.0,
            },
            1.0,
        );
        assert!(matches!(h, Err(ContainerError::Angle(_))), "{angle}");
    }
    let small = Container::new(ContainerKind::Box { width: 0.8 }, 1.0);
    assert!(matches!(small, Err(ContainerError::BoxTooSmall { .. })));
    assert!(
        Container::new(ContainerKind::Box { width: f64::NAN }, 1.0)
            .unwrap_err()
            .to_string()
            .starts_with("width = NaN")
    );
}

#[test]
fn a_slab_has_two_walls_across_x_and_is_periodic_in_y() {
    let kind = ContainerKind::Slab {
        width: 4.0,
        period: 12.0,
    };
    let c = Container::new(kind, 1.0).unwrap();
    assert_eq!(c.walls().len(), 2);
    assert_eq!(c.period(), 12.0);
    assert!(
        c.walls()
            .iter()
            .all(|w| w.normal.y == 0.0 && w.normal.z == 0.0)
    );
    let [x0, _] = c.origin();
    assert_eq!(x0, 4.0);
    // Anywhere in y, against the wall at x = 4.
    for y in [0.0, 0.3, 6.0, 11.99] {
        let p = Vec3::new(4.5, y, 3.0);
        assert!(c.admits(&p, 0.5) && !c.admits(&Vec3::new(4.49, y, 3.0), 0.5));
        assert!((c.boundary_distance(&p) - 0.5).abs() < 1e-12);
    }
    assert_eq!(c.area_at(2.0, 12.0), 48.0);
    // Too small a period for the width: refused, naming the least.
    let small = Container::new(
        ContainerKind::Slab {
            width: 4.0,
            period: 11.0,
        },
        1.0,
    );
    assert!(
        matches!(small, Err(ContainerError::Period { least, .. }) if least == 12.0),
        "{small:?}"
    );
}
