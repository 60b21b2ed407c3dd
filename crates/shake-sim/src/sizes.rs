//! Sphere sizes: the distribution a bed's diameters are drawn from, the
//! intruders placed before the deposit, and what the engine supports
//! (docs/model.md section 1.1). Lengths are in the length unit, the
//! reference diameter 1: a bed without sizes has every diameter 1.

use crate::rng;
use packing_core::geometry::UNIT_RADIUS;

/// The largest ratio of the largest to the smallest diameter of a bed: the
/// ratio up to which the kernel's property tests and the parry3d oracle
/// check every path (crates/packing-core/tests/sizes.rs).
pub const MAX_SIZE_RATIO: f64 = 5.0;

/// What the fractions of a distribution count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum By {
    /// The fraction of the spheres.
    Number,
    /// The fraction of the spheres' volume.
    Volume,
}

/// A distribution of diameters.
#[derive(Debug, Clone, PartialEq)]
pub enum Distribution {
    /// Every sphere of one diameter.
    Single(f64),
    /// Given diameters in given fractions (summing to 1). The counts are
    /// the fractions' shares of n rounded by largest remainders, so a bed
    /// holds exactly the mixture asked for, in a seeded random order.
    Discrete {
        /// The diameters.
        diameters: Vec<f64>,
        /// Their fractions.
        fractions: Vec<f64>,
        /// What the fractions count.
        by: By,
    },
    /// ln d normal with median `median` and standard deviation `width` (the
    /// relative width), truncated to `[min, max]`.
    Lognormal {
        /// The median diameter.
        median: f64,
        /// The standard deviation of ln d.
        width: f64,
        /// The smallest diameter kept.
        min: f64,
        /// The largest diameter kept.
        max: f64,
        /// Whether the distribution is of numbers or of volume.
        by: By,
    },
    /// Diameters uniform in `[min, max]`.
    Uniform {
        /// The smallest diameter.
        min: f64,
        /// The largest diameter.
        max: f64,
        /// Whether the distribution is of numbers or of volume.
        by: By,
    },
}

/// Where an intruder starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Place {
    /// Resting on the base, before any other sphere.
    Base,
    /// Dropped once the bed has grown to this height (of its highest
    /// centre), so that it comes to rest about there.
    Height(f64),
}

/// A given sphere placed before (or, at a height, during) the deposit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intruder {
    /// Its diameter.
    pub diameter: f64,
    /// Where it starts.
    pub place: Place,
    /// Its x (default: the middle of the box).
    pub x: Option<f64>,
    /// Its y (default: the middle of the box).
    pub y: Option<f64>,
}

/// A bed's sizes: the distribution of its n drawn spheres and its intruders.
#[derive(Debug, Clone, PartialEq)]
pub struct Sizes {
    /// The distribution the n spheres of the deposit are drawn from.
    pub distribution: Distribution,
    /// The intruders, placed first (or at their heights), in order.
    pub intruders: Vec<Intruder>,
}

impl Default for Sizes {
    /// Unit spheres, no intruder: a bed of the paper.
    fn default() -> Self {
        Self {
            distribution: Distribution::Single(2.0 * UNIT_RADIUS),
            intruders: Vec::new(),
        }
    }
}

/// Why sizes cannot be simulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SizeError {
    /// The largest diameter is more than [`MAX_SIZE_RATIO`] times the smallest.
    #[error(
        "the largest diameter {largest} is {ratio:.3} times the smallest {smallest}: at most {MAX_SIZE_RATIO} is supported (the ratio up to which the kernel's paths are tested)"
    )]
    Ratio {
        /// The largest diameter.
        largest: f64,
        /// The smallest.
        smallest: f64,
        /// Their ratio.
        ratio: f64,
    },
    /// The box is narrower than three times the largest contact distance.
    #[error(
        "box length {box_length} is below 3 times the largest contact distance {sigma} (the two largest radii summed): a sphere could touch two images of another"
    )]
    Box {
        /// The box length.
        box_length: f64,
        /// The sum of the two largest radii.
        sigma: f64,
    },
    /// Two intruders on the base overlap.
    #[error("intruder {1} overlaps intruder {0} on the base")]
    Overlap(usize, usize),
    /// No sphere is left to draw: n counts the intruders too.
    #[error(
        "{intruders} intruders leave none of the n = {n} spheres to draw (n counts the intruders)"
    )]
    Intruders {
        /// The intruders.
        intruders: usize,
        /// The spheres of the bed.
        n: usize,
    },
}

impl Sizes {
    /// Whether every sphere has the unit diameter and none is an intruder:
    /// the beds whose runs are the paper's, bit for bit.
    pub fn is_unit(&self) -> bool {
        self.distribution == Distribution::Single(2.0 * UNIT_RADIUS) && self.intruders.is_empty()
    }

    /// The smallest and the largest diameter the distribution draws.
    fn drawn_range(&self) -> (f64, f64) {
        match &self.distribution {
            Distribution::Single(d) => (*d, *d),
            Distribution::Discrete { diameters, .. } => diameters
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), &d| (a.min(d), b.max(d))),
            Distribution::Lognormal { min, max, .. } | Distribution::Uniform { min, max, .. } => {
                (*min, *max)
            }
        }
    }

    /// The smallest and the largest diameter the bed can hold.
    pub fn range(&self) -> (f64, f64) {
        self.intruders
            .iter()
            .fold(self.drawn_range(), |(lo, hi), i| {
                (lo.min(i.diameter), hi.max(i.diameter))
            })
    }

    /// The sum of the two largest radii the bed can hold: its largest
    /// contact distance (the drawn spheres can hold two of their largest).
    pub fn largest_sigma(&self) -> f64 {
        let drawn_max = self.drawn_range().1;
        let mut radii: Vec<f64> = self.intruders.iter().map(|i| 0.5 * i.diameter).collect();
        radii.extend([0.5 * drawn_max, 0.5 * drawn_max]);
        radii.sort_by(|a, b| b.total_cmp(a));
        radii[0] + radii[1]
    }

    /// Checks what the engine supports: the size ratio, the box, and the
    /// intruders on the base clear of each other (in a box of `box_length`).
    pub fn check(&self, box_length: f64) -> Result<(), SizeError> {
        let (smallest, largest) = self.range();
        let ratio = largest / smallest;
        if ratio > MAX_SIZE_RATIO {
            return Err(SizeError::Ratio {
                largest,
                smallest,
                ratio,
            });
        }
        let sigma = self.largest_sigma();
        if box_length < 3.0 * sigma {
            return Err(SizeError::Box { box_length, sigma });
        }
        let centre = |i: &Intruder| {
            (
                i.x.unwrap_or(0.5 * box_length),
                i.y.unwrap_or(0.5 * box_length),
            )
        };
        let on_base: Vec<(usize, &Intruder)> = self
            .intruders
            .iter()
            .enumerate()
            .filter(|(_, i)| i.place == Place::Base)
            .collect();
        for (a, (ia, pa)) in on_base.iter().enumerate() {
            for (ib, pb) in &on_base[..a] {
                let ((xa, ya), (xb, yb)) = (centre(pa), centre(pb));
                let wrap = |d: f64| d - box_length * (d / box_length).round();
                let (dx, dy) = (wrap(xa - xb), wrap(ya - yb));
                // Both on the base: centres at their radii.
                let dz = 0.5 * (pa.diameter - pb.diameter);
                let sigma = 0.5 * (pa.diameter + pb.diameter);
                if dx * dx + dy * dy + dz * dz < sigma * sigma {
                    return Err(SizeError::Overlap(*ib, *ia));
                }
            }
        }
        Ok(())
    }

    /// The radii of the `n` drawn spheres, in the order they are dropped (a
    /// seeded random order), each rounded to an f32 (see
    /// `packing_core::packing::check_radius`). Intruders are not among them.
    pub fn drawn_radii(&self, n: usize, seed: u64) -> Vec<f64> {
        // A stream of its own, so that a bed's drop points do not depend on
        // its sizes' draws.
        let mut rng = rng::stream(seed, u64::MAX);
        let mut diameters: Vec<f64> = match &self.distribution {
            Distribution::Single(d) => vec![*d; n],
            Distribution::Discrete {
                diameters,
                fractions,
                by,
            } => counts(n, &number_fractions(diameters, fractions, *by))
                .into_iter()
                .zip(diameters)
                .flat_map(|(c, &d)| std::iter::repeat_n(d, c))
                .collect(),
            continuous => (0..n).map(|_| draw(continuous, &mut rng)).collect(),
        };
        // Fisher-Yates with the run's stream: the order of the drops.
        for k in (1..diameters.len()).rev() {
            let j = rng::index(&mut rng, k + 1);
            diameters.swap(k, j);
        }
        diameters.into_iter().map(radius_of).collect()
    }
}

/// The radius of a sphere of diameter `d`, rounded to an f32.
pub fn radius_of(d: f64) -> f64 {
    (0.5 * d) as f32 as f64
}

/// The fractions by number of a discrete distribution whose fractions count
/// `by`: by volume, each share divided by its diameter cubed.
pub fn number_fractions(diameters: &[f64], fractions: &[f64], by: By) -> Vec<f64> {
    let w: Vec<f64> = match by {
        By::Number => fractions.to_vec(),
        By::Volume => fractions
            .iter()
            .zip(diameters)
            .map(|(f, d)| f / (d * d * d))
            .collect(),
    };
    let total: f64 = w.iter().sum();
    w.iter().map(|x| x / total).collect()
}

/// Counts summing to `n` in the proportions `fractions` (summing to 1):
/// each floor(n f), the remainder to the largest fractional parts (ties to
/// the first).
fn counts(n: usize, fractions: &[f64]) -> Vec<usize> {
    let exact: Vec<f64> = fractions.iter().map(|f| f * n as f64).collect();
    let mut c: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
    let mut order: Vec<usize> = (0..c.len()).collect();
    order.sort_by(|&a, &b| {
        (exact[b] - exact[b].floor())
            .total_cmp(&(exact[a] - exact[a].floor()))
            .then(a.cmp(&b))
    });
    // The floors leave fewer than one sphere per diameter to place.
    let left = n.saturating_sub(c.iter().sum());
    for &k in order.iter().take(left) {
        c[k] += 1;
    }
    c
}

/// One diameter from a continuous distribution: by number directly; by
/// volume by rejection, keeping a draw from the volume distribution with
/// probability (min / d)^3, which gives numbers in proportion to p(d) / d^3.
fn draw(dist: &Distribution, rng: &mut rng::Stream) -> f64 {
    let (by, min) = match dist {
        Distribution::Lognormal { by, min, .. } | Distribution::Uniform { by, min, .. } => {
            (*by, *min)
        }
        _ => unreachable!("only continuous distributions are drawn"),
    };
    loop {
        let d = match dist {
            Distribution::Uniform { min, max, .. } => min + (max - min) * rng::uniform(rng),
            Distribution::Lognormal {
                median,
                width,
                min,
                max,
                ..
            } => loop {
                let g: f64 = rand::RngExt::sample(rng, rand_distr::StandardNormal);
                let d = median * (width * g).exp();
                if (*min..=*max).contains(&d) {
                    break d;
                }
            },
            _ => unreachable!(),
        };
        if by == By::Number || rng::uniform(rng) < (min / d).powi(3) {
            return d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_counts_are_the_mixture_asked_for() {
        let s = Sizes {
            distribution: Distribution::Discrete {
                diameters: vec![1.0, 1.5],
                fractions: vec![0.5, 0.5],
                by: By::Volume,
            },
            intruders: vec![],
        };
        let r = s.drawn_radii(1000, 3);
        let big = r.iter().filter(|&&r| r == 0.75).count();
        // Equal volumes: n_big / n_small = 1 / 1.5^3.
        let want = 1000.0 / (1.0 + 1.5f64.powi(3));
        assert!((big as f64 - want).abs() <= 1.0, "{big} large, want {want}");
        let vb = big as f64 * 1.5f64.powi(3);
        let vs = (1000 - big) as f64;
        assert!((vb / vs - 1.0).abs() < 0.01);
        // A seeded order: the same seed, the same order; another, another.
        assert_eq!(r, s.drawn_radii(1000, 3));
        assert_ne!(r, s.drawn_radii(1000, 4));
    }

    #[test]
    fn continuous_draws_keep_their_bounds_and_moments() {
        let uniform = Sizes {
            distribution: Distribution::Uniform {
                min: 1.0,
                max: 2.0,
                by: By::Number,
            },
            intruders: vec![],
        };
        let r = uniform.drawn_radii(20_000, 1);
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        assert!((mean - 0.75).abs() < 0.005, "mean radius {mean}");
        assert!(r.iter().all(|&x| (0.5..=1.0).contains(&x)));
        // By volume the number density goes as 1 / d^3 times uniform: mean
        // diameter int d^-2 / int d^-3 over [1, 2] = (1/2) / (3/8) = 4/3.
        let by_volume = Sizes {
            distribution: Distribution::Uniform {
                min: 1.0,
                max: 2.0,
                by: By::Volume,
            },
            intruders: vec![],
        };
        let r = by_volume.drawn_radii(20_000, 1);
        let mean = 2.0 * r.iter().sum::<f64>() / r.len() as f64;
        assert!((mean - 4.0 / 3.0).abs() < 0.01, "mean diameter {mean}");
        let lognormal = Sizes {
            distribution: Distribution::Lognormal {
                median: 1.0,
                width: 0.05,
                min: 0.85,
                max: 1.15,
                by: By::Number,
            },
            intruders: vec![],
        };
        let r = lognormal.drawn_radii(20_000, 2);
        let logs: Vec<f64> = r.iter().map(|x| (2.0 * x).ln()).collect();
        let m = logs.iter().sum::<f64>() / logs.len() as f64;
        let sd = (logs.iter().map(|l| (l - m).powi(2)).sum::<f64>() / logs.len() as f64).sqrt();
        assert!(m.abs() < 0.002 && (sd - 0.05).abs() < 0.002, "{m} {sd}");
        assert!(r.iter().all(|&x| (0.425..=0.575).contains(&x)));
    }

    #[test]
    fn the_limits_are_refused_with_their_reason() {
        let mut s = Sizes {
            distribution: Distribution::Single(1.0),
            intruders: vec![Intruder {
                diameter: 6.0,
                place: Place::Base,
                x: None,
                y: None,
            }],
        };
        assert!(matches!(s.check(30.0), Err(SizeError::Ratio { .. })));
        s.intruders[0].diameter = 3.0;
        // Largest contact distance 1.5 + 0.5 = 2: the box must be >= 6.
        assert!(matches!(s.check(5.9), Err(SizeError::Box { .. })));
        assert!(s.check(8.0).is_ok());
        s.intruders.push(Intruder {
            diameter: 3.0,
            place: Place::Base,
            x: Some(6.0 + 2.9),
            y: None,
        });
        assert!(matches!(s.check(12.0), Err(SizeError::Overlap(0, 1))));
        s.intruders[1].x = Some(6.0 + 3.0);
        assert!(s.check(12.0).is_ok());
        assert!(Sizes::default().is_unit());
    }
}
