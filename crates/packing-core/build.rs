//! The kernel's tolerances are constants (`src/tolerance.rs`); the accuracy
//! study measures what changing them does. A build with
//! `POWDER_SCALE_CONTACT_TOL`, `POWDER_SCALE_MOVE_TOL` or
//! `POWDER_SCALE_ANGLE_WINDOW` set (a positive factor, e.g. 10 or 0.1)
//! scales that tolerance; unset, each factor is exactly 1 and every constant
//! keeps its bits. A scaled build says so in `tolerance::SCALED` (which
//! `powder --version` and every file's `program` field carry).

use std::fmt::Write;

const KNOBS: [(&str, &str); 3] = [
    ("POWDER_SCALE_CONTACT_TOL", "CONTACT_SCALE"),
    ("POWDER_SCALE_MOVE_TOL", "MOVE_SCALE"),
    ("POWDER_SCALE_ANGLE_WINDOW", "ANGLE_SCALE"),
];

fn main() {
    let mut code = String::new();
    let mut note = Vec::new();
    for (var, name) in KNOBS {
        println!("cargo:rerun-if-env-changed={var}");
        let scale = match std::env::var(var) {
            Ok(v) => {
                let s: f64 = v
                    .parse()
                    .unwrap_or_else(|_| panic!("{var} = {v:?}: not a number"));
                assert!(
                    s.is_finite() && s > 0.0,
                    "{var} = {v:?}: must be a positive factor"
                );
                note.push(format!(
                    "{} x{v}",
                    var.trim_start_matches("POWDER_SCALE_").to_lowercase()
                ));
                s
            }
            Err(_) => 1.0,
        };
        writeln!(code, "const {name}: f64 = {scale:?};").unwrap();
    }
    writeln!(
        code,
        "/// The tolerances this build scales (empty in a normal build)."
    )
    .unwrap();
    writeln!(code, "pub const SCALED: &str = {:?};", note.join(", ")).unwrap();
    let out = std::path::Path::new(&std::env::var("OUT_DIR").unwrap()).join("tolerance_scales.rs");
    std::fs::write(out, code).unwrap();
}
