//! Helpers shared by the kernel's integration tests.
#![allow(dead_code)]

use packing_core::check::check_packing;
use packing_core::geometry::Vec3;
use packing_core::{CellGrid, Packing, PeriodicBox, SettleError, SettleOutcome, Settler, Support};

/// A packing of fixed spheres (not necessarily stable: the kernel holds all
/// other spheres where they are) and its grid.
pub fn scene(l: f64, fixed: &[[f64; 3]]) -> (Packing, CellGrid) {
    let bbox = PeriodicBox::new(l).unwrap();
    let mut p = Packing::new(bbox);
    for r in fixed {
        p.push(Vec3::new(r[0], r[1], r[2]), Support::None);
    }
    let g = CellGrid::from_positions(bbox, 1.0, &p.pos);
    (p, g)
}

/// Adds a sphere at `r` and settles it with `tie` as the tie-break source.
pub fn drop_at(
    p: &mut Packing,
    g: &mut CellGrid,
    r: [f64; 3],
    tie: &mut impl FnMut() -> f64,
    settler: &mut Settler,
) -> Result<SettleOutcome, SettleError> {
    let id = p.push(Vec3::new(r[0], r[1], r[2]), Support::None);
    settler.settle(p, g, id.index(), tie)
}

/// Minimum-image distance between spheres i and j.
pub fn dist(p: &Packing, i: usize, j: usize) -> f64 {
    p.bbox.separation(&p.pos[i], &p.pos[j]).norm()
}

/// No overlap deeper than `1e-12` anywhere, and sphere `i` stable.
pub fn assert_rests(p: &Packing, i: usize) {
    let rep = check_packing(p);
    assert!(
        rep.overlaps.is_empty() && rep.max_depth < 1e-12,
        "overlaps: {:?}, deepest {}",
        rep.overlaps,
        rep.max_depth
    );
    assert!(
        !rep.unstable.iter().any(|(k, _)| *k as usize == i),
        "sphere {i} is not stable: {:?} at {:?}",
        rep.unstable,
        p.pos[i]
    );
}

/// Drops spheres at the given (x, y) fractions of a box of side `l`, each
/// from above the current top, with `ties` cycled as the tie-break stream;
/// after every one checks that it did not rise, that nothing overlaps by
/// more than 1e-9 and that every sphere is stable. The first violation is
/// the error.
pub fn drop_sequence(l: f64, drops: &[(f64, f64)], ties: &[f64]) -> Result<(), String> {
    let (mut p, mut g) = scene(l, &[]);
    let mut s = Settler::new();
    let mut k = 0usize;
    let mut tie = || {
        k += 1;
        ties[k % ties.len()]
    };
    for (n, &(fx, fy)) in drops.iter().enumerate() {
        let start = p.max_height() + 1.5;
        let out = drop_at(&mut p, &mut g, [fx * l, fy * l, start], &mut tie, &mut s)
            .map_err(|e| format!("sphere {n}: {e}"))?;
        if p.pos[n].z > start || out.drop < 0.0 {
            return Err(format!("sphere {n} rose: {} > {start}", p.pos[n].z));
        }
        let rep = check_packing(&p);
        if !(rep.is_ok() && rep.max_depth < 1e-9) {
            return Err(format!(
                "after sphere {n} at ({fx}, {fy}) in L = {l}: overlaps {:?}, unstable {:?}, deepest {}",
                rep.overlaps, rep.unstable, rep.max_depth
            ));
        }
    }
    Ok(())
}

/// A bed stored to the bit by a regression test (`tests/data/*.txt`): a
/// comment line, then the box length (f64 bits) and the sphere count, then
/// per line an id and a centre (f64 bits, hex). Supports are left out: the
/// kernel does not read them.
pub fn stored_bed(text: &str) -> Packing {
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let head: Vec<&str> = lines.next().unwrap().split_whitespace().collect();
    let l = f64::from_bits(head[0].parse().unwrap());
    let mut p = Packing::new(PeriodicBox::new(l).unwrap());
    for line in lines {
        let w: Vec<&str> = line.split_whitespace().collect();
        let f = |s: &str| f64::from_bits(u64::from_str_radix(s, 16).unwrap());
        p.push(Vec3::new(f(w[1]), f(w[2]), f(w[3])), Support::None);
    }
    assert_eq!(p.len(), head[1].parse::<usize>().unwrap());
    p
}

/// The number in the environment variable `name`, or `default`: how far a
/// property test explores.
pub fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}
