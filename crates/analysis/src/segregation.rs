//! Size segregation (docs/model.md section 7.9): the spheres of a bed with
//! sizes grouped in size classes, each class's mean centre height, the
//! segregation index of the largest class against the smallest, and the
//! height of every sphere that is a class by itself (an intruder).

use crate::coordination::contact_numbers;
use crate::slab::{Slab, SlabError};
use crate::volume::sphere_volume_between;
use packing_core::Packing;

/// A bed with more distinct radii than this (a continuous distribution) is
/// split in two classes at its median diameter.
pub const MAX_CLASSES: usize = 8;

/// One size class of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassHeight {
    /// The class's number, from the smallest spheres.
    pub class: u32,
    /// The class's smallest diameter.
    pub diameter_min: f64,
    /// Its largest diameter (the same for a class of one size).
    pub diameter_max: f64,
    /// Its spheres.
    pub count: usize,
    /// The mean height of their centres.
    pub mean_height: f64,
}

/// The segregation of one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct SegregationFrame {
    /// The frame's cycle.
    pub cycle: u64,
    /// Its classes, smallest first.
    pub classes: Vec<ClassHeight>,
    /// `(h_large - h_small) / (h_large + h_small)`, the mean centre heights
    /// of the largest and the smallest class: positive when the large rise.
    pub index: f64,
    /// The spheres alone in their class: (id, diameter, centre height).
    pub alone: Vec<(u32, f64, f64)>,
}

/// The class of each sphere of `packing`, and the classes' diameter ranges:
/// one class per distinct radius when there are at most [`MAX_CLASSES`],
/// else the spheres below the median diameter and those at or above it.
pub fn classes_of(packing: &Packing) -> (Vec<u32>, Vec<(f64, f64)>) {
    let mut distinct: Vec<f64> = packing.radius.clone();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if distinct.len() <= MAX_CLASSES {
        let class = packing
            .radius
            .iter()
            .map(|r| distinct.partition_point(|d| d < r) as u32)
            .collect();
        let ranges = distinct.iter().map(|r| (2.0 * r, 2.0 * r)).collect();
        return (class, ranges);
    }
    let mut sorted = packing.radius.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2];
    let class: Vec<u32> = packing
        .radius
        .iter()
        .map(|&r| u32::from(r >= median))
        .collect();
    let below = sorted.partition_point(|&r| r < median);
    let ranges = vec![
        (2.0 * sorted[0], 2.0 * sorted[below.saturating_sub(1)]),
        (2.0 * median, 2.0 * sorted[sorted.len() - 1]),
    ];
    (class, ranges)
}

/// The segregation of one frame, whose spheres' classes and classes'
/// diameters are `classes` ([`classes_of`]).
pub fn segregation_of(
    cycle: u64,
    packing: &Packing,
    (class, ranges): &(Vec<u32>, Vec<(f64, f64)>),
) -> SegregationFrame {
    let mut sum = vec![(0usize, 0.0f64); ranges.len()];
    for (k, p) in class.iter().zip(&packing.pos) {
        let s = &mut sum[*k as usize];
        s.0 += 1;
        s.1 += p.z;
    }
    let classes: Vec<ClassHeight> = ranges
        .iter()
        .zip(&sum)
        .enumerate()
        .map(|(k, (&(lo, hi), &(count, total)))| ClassHeight {
            class: k as u32,
            diameter_min: lo,
            diameter_max: hi,
            count,
            mean_height: total / count as f64,
        })
        .collect();
    let (small, large) = (
        classes[0].mean_height,
        classes[classes.len() - 1].mean_height,
    );
    let alone = (0..packing.len())
        .filter(|&i| classes[class[i] as usize].count == 1)
        .map(|i| (i as u32, 2.0 * packing.radius[i], packing.pos[i].z))
        .collect();
    SegregationFrame {
        cycle,
        index: (large - small) / (large + small),
        classes,
        alone,
    }
}

/// What one size class of a frame measures in the bulk (docs/model.md
/// section 7.9): its spheres' volume fraction in the slab (the class's
/// share of phi), and the coordination of its bulk spheres.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassBulk {
    /// The class's number, from the smallest.
    pub class: u32,
    /// The volume of the class's spheres inside the bulk slab, over the
    /// slab's volume (the classes' values sum to phi).
    pub phi: f64,
    /// The class's spheres whose centres are in the slab.
    pub spheres: usize,
    /// Their mean number of contacts (with spheres of any class, and the
    /// base).
    pub coordination: f64,
    /// `histogram[n]`: how many of them have n contacts.
    pub histogram: Vec<usize>,
    /// The class's volume fraction in the layers `[k w, (k + 1) w)` from
    /// the base up, w the layer width asked for.
    pub profile: Vec<f64>,
}

/// The bulk measures of each size class of a frame, whose spheres' classes
/// and classes' diameters are `classes` ([`classes_of`]), in the slab
/// `margin` from the base and from the bed height, with a height profile in
/// layers of `layer`.
pub fn class_bulk(
    packing: &Packing,
    (class, ranges): &(Vec<u32>, Vec<(f64, f64)>),
    margin: f64,
    layer: f64,
) -> Result<Vec<ClassBulk>, SlabError> {
    let slab = Slab::bulk(packing, margin)?;
    let contacts = contact_numbers(packing);
    let top = packing
        .pos
        .iter()
        .zip(&packing.radius)
        .map(|(p, r)| p.z + r)
        .fold(0.0, f64::max);
    let layers = (top / layer).ceil() as usize;
    let mut out: Vec<ClassBulk> = (0..ranges.len())
        .map(|k| ClassBulk {
            class: k as u32,
            phi: 0.0,
            spheres: 0,
            coordination: 0.0,
            histogram: Vec::new(),
            profile: vec![0.0; layers],
        })
        .collect();
    for (i, (p, &r)) in packing.pos.iter().zip(&packing.radius).enumerate() {
        let c = &mut out[class[i] as usize];
        c.phi += sphere_volume_between(p.z, r, slab.lo, slab.hi);
        let k0 = ((p.z - r) / layer).floor().max(0.0) as usize;
        let k1 = (((p.z + r) / layer).floor() as usize).min(layers.saturating_sub(1));
        for k in k0..=k1 {
            let lo = k as f64 * layer;
            c.profile[k] += sphere_volume_between(p.z, r, lo, lo + layer);
        }
        if slab.contains(p.z) {
            c.spheres += 1;
            c.coordination += contacts[i] as f64;
            if c.histogram.len() <= contacts[i] {
                c.histogram.resize(contacts[i] + 1, 0);
            }
            c.histogram[contacts[i]] += 1;
        }
    }
    for c in &mut out {
        c.phi /= packing.layer_volume(slab.lo, slab.thickness());
        c.coordination /= c.spheres.max(1) as f64;
        for (k, v) in c.profile.iter_mut().enumerate() {
            *v /= packing.layer_volume(k as f64 * layer, layer);
        }
    }
    Ok(out)
}

/// How one size class moved over one cycle: its spheres' mean vertical
/// displacement (the class's drift: positive when it rises) and their mean
/// squared displacement, from unwrapped centres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClassMotion {
    /// The class's number, from the smallest.
    pub class: u32,
    /// Its spheres.
    pub spheres: usize,
    /// Their mean change of centre height.
    pub mean_dz: f64,
    /// Their mean squared displacement.
    pub mean_dr2: f64,
}

/// The motion of each size class from `before` to `after` (the same
/// spheres, one cycle apart).
pub fn class_motion(before: &Packing, after: &Packing) -> Vec<ClassMotion> {
    let (class, ranges) = classes_of(after);
    let mut out: Vec<ClassMotion> = (0..ranges.len())
        .map(|k| ClassMotion {
            class: k as u32,
            spheres: 0,
            mean_dz: 0.0,
            mean_dr2: 0.0,
        })
        .collect();
    for i in 0..after.len().min(before.len()) {
        let d = after.unwrapped(i) - before.unwrapped(i);
        let c = &mut out[class[i] as usize];
        c.spheres += 1;
        c.mean_dz += d.z;
        c.mean_dr2 += d.norm_squared();
    }
    for c in &mut out {
        let n = c.spheres.max(1) as f64;
        c.mean_dz /= n;
        c.mean_dr2 /= n;
    }
    out
}

/// How an intruder rose over a run (docs/model.md section 7.9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rise {
    /// Its height at the first frame.
    pub start: f64,
    /// Its mean height over the last third of the frames: where it ends.
    pub end: f64,
    /// The first cycle at which it has made 90 % of its way from `start`
    /// to `end`; NaN when it did not rise by a diameter.
    pub cycles_to_90: f64,
    /// `0.9 (end - start) / cycles_to_90`, diameters per cycle: its mean
    /// speed over the rise; 0 when it did not rise by a diameter.
    pub rate: f64,
}

/// The rise of an intruder from its heights `(cycle, z)` in cycle order
/// (at least three frames).
pub fn rise(z: &[(f64, f64)]) -> Option<Rise> {
    if z.len() < 3 {
        return None;
    }
    let start = z[0].1;
    let last = &z[z.len() - z.len() / 3..];
    let end = last.iter().map(|p| p.1).sum::<f64>() / last.len() as f64;
    if end - start < 1.0 {
        return Some(Rise {
            start,
            end,
            cycles_to_90: f64::NAN,
            rate: 0.0,
        });
    }
    let target = start + 0.9 * (end - start);
    let t90 = z
        .iter()
        .find(|p| p.1 >= target)
        .map_or(f64::NAN, |p| p.0 - z[0].0);
    Some(Rise {
        start,
        end,
        cycles_to_90: t90,
        rate: 0.9 * (end - start) / t90,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use packing_core::geometry::Vec3;
    use packing_core::{PeriodicBox, Support};

    /// A rise at 0.5 a cycle from 1.5 to 9.5, then a plateau: 90 % of the
    /// way at cycle 15, 0.48 diameters a cycle; one that stays is rate 0.
    #[test]
    fn a_rise_and_its_rate() {
        let z: Vec<(f64, f64)> = (0..60)
            .map(|c| (c as f64, (1.5 + 0.5 * c as f64).min(9.5)))
            .collect();
        let r = rise(&z).unwrap();
        assert_eq!((r.start, r.end, r.cycles_to_90), (1.5, 9.5, 15.0));
        assert!((r.rate - 0.48).abs() < 1e-12);
        let flat: Vec<(f64, f64)> = (0..10).map(|c| (c as f64, 1.5)).collect();
        assert_eq!(rise(&flat).unwrap().rate, 0.0);
        assert!(rise(&flat[..2]).is_none());
    }

    /// The classes' bulk phi adds up to the bed's, and their profiles to
    /// its profile; coordination per class counts contacts of every class.
    #[test]
    fn class_measures_add_up_to_the_beds() {
        use crate::volume::{volume_fraction_in, volume_profile};
        let mut p = Packing::new(PeriodicBox::new(6.0).unwrap());
        let mut next = packing_core::test_util::lcg(4);
        for k in 0..400 {
            let r = if k % 4 == 0 { 0.75 } else { 0.5 };
            let c = Vec3::new(6.0 * next(), 6.0 * next(), r + 20.0 * next());
            p.push_sized(c, r, Support::None);
        }
        let classes = class_bulk(&p, &classes_of(&p), 5.0, 0.1).unwrap();
        let slab = Slab::bulk(&p, 5.0).unwrap();
        let phi: f64 = classes.iter().map(|c| c.phi).sum();
        assert!((phi - volume_fraction_in(&p, slab)).abs() < 1e-12);
        let whole = volume_profile(&p, 0.1);
        for (k, (_, v)) in whole.iter().enumerate() {
            let sum: f64 = classes.iter().map(|c| c.profile[k]).sum();
            assert!((sum - v).abs() < 1e-12, "layer {k}");
        }
        let spheres: usize = classes.iter().map(|c| c.spheres).sum();
        assert_eq!(spheres, p.pos.iter().filter(|q| slab.contains(q.z)).count());
    }

    /// A class moved up by 0.5 and one by a sideways 0.3 across the
    /// periodic boundary: their drifts and mean squared displacements.
    #[test]
    fn class_motion_by_hand() {
        let bbox = PeriodicBox::new(5.0).unwrap();
        let (mut a, mut b) = (Packing::new(bbox), Packing::new(bbox));
        for k in 0..3 {
            let c = Vec3::new(k as f64, 1.0, 2.0);
            a.push_sized(c, 0.5, Support::None);
            b.push_sized(c + Vec3::new(0.0, 0.0, 0.5), 0.5, Support::None);
        }
        a.push_sized(Vec3::new(4.9, 3.0, 4.0), 0.75, Support::None);
        b.push_sized(Vec3::new(5.2, 3.0, 4.0), 0.75, Support::None);
        let m = class_motion(&a, &b);
        assert_eq!((m[0].spheres, m[1].spheres), (3, 1));
        assert!((m[0].mean_dz - 0.5).abs() < 1e-15 && (m[0].mean_dr2 - 0.25).abs() < 1e-15);
        assert!(m[1].mean_dz.abs() < 1e-15 && (m[1].mean_dr2 - 0.09).abs() < 1e-12);
    }

    /// Two sizes, the large ones all above: the classes, their heights and
    /// the index by hand; an intruder is found alone; a continuous spread
    /// splits at its median.
    #[test]
    fn classes_heights_and_the_index() {
        let mut p = Packing::new(PeriodicBox::new(10.0).unwrap());
        for k in 0..4 {
            p.push_sized(Vec3::new(k as f64, 0.0, 0.5), 0.5, Support::None);
        }
        for k in 0..2 {
            p.push_sized(Vec3::new(2.0 * k as f64, 5.0, 3.0), 0.75, Support::None);
        }
        let s = segregation_of(4, &p, &classes_of(&p));
        assert_eq!(s.classes.len(), 2);
        assert_eq!((s.classes[0].count, s.classes[1].count), (4, 2));
        assert_eq!(
            (s.classes[0].mean_height, s.classes[1].mean_height),
            (0.5, 3.0)
        );
        assert!((s.index - 2.5 / 3.5).abs() < 1e-15);
        assert!(s.alone.is_empty());
        p.push_sized(Vec3::new(5.0, 5.0, 7.0), 1.5, Support::None);
        let s = segregation_of(5, &p, &classes_of(&p));
        assert_eq!(s.alone, vec![(6, 3.0, 7.0)]);
        assert!((s.index - 6.5 / 7.5).abs() < 1e-15);
        let mut q = Packing::new(PeriodicBox::new(10.0).unwrap());
        for k in 0..20 {
            let r = (0.5 + 0.01 * k as f64) as f32 as f64;
            q.push_sized(Vec3::new(k as f64 * 0.4, 0.0, k as f64), r, Support::None);
        }
        let (class, ranges) = classes_of(&q);
        assert_eq!(ranges.len(), 2);
        assert_eq!(class.iter().filter(|&&c| c == 0).count(), 10);
    }
}
