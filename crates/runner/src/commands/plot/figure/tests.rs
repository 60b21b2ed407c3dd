//! Tests of `figure`.

use super::*;

/// A disc a million diameters up (a tampered `hole_slice` table) made
/// the PNG's size overflow `u32` and plotters panic; it is refused, and
/// the ordinary bed is drawn.
#[test]
fn a_slice_too_tall_for_a_png_is_refused() {
    let slice = |z: f64| Figure {
        name: "bed_slice".into(),
        title: "t".into(),
        x_label: "x".into(),
        y_label: "z".into(),
        body: Body::Slice {
            width: 4.0,
            discs: vec![Disc {
                x: 1.0,
                z,
                radius: 0.5,
                hole: false,
            }],
        },
    };
    let e = render(&slice(1e6), Format::Png).unwrap_err().to_string();
    assert!(e.contains("bed_slice") && e.contains("too large"), "{e}");
    assert!(render(&slice(1e300), Format::Png).is_err());
    assert!(!render(&slice(3.0), Format::Png).unwrap().is_empty());
}
