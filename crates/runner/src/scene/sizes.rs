//! The sizes of a scene's spheres: `[system.sizes]` and `[[system.intruder]]`
//! as a scene file gives them, checked into the [`SizeSpec`] a manifest
//! keeps, which shake-sim's [`Sizes`] is made from.

use super::raw::{RawIntruder, RawSizes, RawSystem};
use serde::{Deserialize, Serialize};
use shake_sim::sizes::{By, Distribution, Intruder, Place, Sizes};

/// How close to 1 the fractions of a discrete distribution must sum.
const FRACTION_SUM_TOL: f64 = 1e-9;

/// A scene's sizes as its manifest keeps them. The default, unit spheres
/// and no intruder, is left out of a manifest, so that runs of scenes
/// without sizes keep their manifests and ids.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SizeSpec {
    /// The distribution of the drawn spheres; none for unit spheres.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distribution: Option<DistributionSpec>,
    /// The intruders, in order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub intruders: Vec<IntruderSpec>,
}

/// A distribution of diameters, as `[system.sizes]` names it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum DistributionSpec {
    /// Every drawn sphere of one diameter (`system.diameter`).
    Single {
        /// The diameter.
        diameter: f64,
    },
    /// Given diameters in given fractions.
    Discrete {
        /// The diameters.
        diameters: Vec<f64>,
        /// Their fractions, summing to 1.
        fractions: Vec<f64>,
        /// "number" or "volume".
        by: String,
    },
    /// A truncated lognormal.
    Lognormal {
        /// The median diameter.
        median: f64,
        /// The standard deviation of ln d.
        width: f64,
        /// The smallest diameter.
        min: f64,
        /// The largest diameter.
        max: f64,
        /// "number" or "volume".
        by: String,
    },
    /// Uniform between two diameters.
    Uniform {
        /// The smallest diameter.
        min: f64,
        /// The largest diameter.
        max: f64,
        /// "number" or "volume".
        by: String,
    },
}

/// An intruder as a manifest keeps it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntruderSpec {
    /// Its diameter.
    pub diameter: f64,
    /// The height it is dropped at once the bed has grown there; none for
    /// one resting on the base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height: Option<f64>,
    /// Its x (default the middle of the box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<f64>,
    /// Its y (default the middle of the box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<f64>,
}

impl SizeSpec {
    /// Whether every sphere has the unit diameter and there is no intruder.
    pub fn is_unit(&self) -> bool {
        self.sizes().is_unit()
    }

    /// The sizes shake-sim deposits (the spec is checked: the names of `by`
    /// are known).
    pub fn sizes(&self) -> Sizes {
        let by = |name: &str| {
            if name == "volume" {
                By::Volume
            } else {
                By::Number
            }
        };
        let distribution = match &self.distribution {
            None => Distribution::Single(1.0),
            Some(DistributionSpec::Single { diameter }) => Distribution::Single(*diameter),
            Some(DistributionSpec::Discrete {
                diameters,
                fractions,
                by: b,
            }) => Distribution::Discrete {
                diameters: diameters.clone(),
                fractions: fractions.clone(),
                by: by(b),
            },
            Some(DistributionSpec::Lognormal {
                median,
                width,
                min,
                max,
                by: b,
            }) => Distribution::Lognormal {
                median: *median,
                width: *width,
                min: *min,
                max: *max,
                by: by(b),
            },
            Some(DistributionSpec::Uniform { min, max, by: b }) => Distribution::Uniform {
                min: *min,
                max: *max,
                by: by(b),
            },
        };
        Sizes {
            distribution,
            intruders: self
                .intruders
                .iter()
                .map(|i| Intruder {
                    diameter: i.diameter,
                    place: i.height.map_or(Place::Base, Place::Height),
                    x: i.x,
                    y: i.y,
                })
                .collect(),
        }
    }

    /// Checks the spec (a manifest's, or one just read) in a bed of `n`
    /// spheres in a box of `box_length`: every value, then what the engine
    /// supports. The error starts with the key, as a scene file spells it.
    pub fn check(&self, n: usize, box_length: f64) -> Result<(), String> {
        let diameter = |key: &str, d: f64| {
            if d.is_finite() && d > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{key} = {d}: a diameter must be a positive finite number"
                ))
            }
        };
        let by = |b: &str| match b {
            "number" | "volume" => Ok(()),
            _ => Err(format!(
                "system.sizes.by = \"{b}\": must be \"number\" or \"volume\" (what the fractions count)"
            )),
        };
        match &self.distribution {
            None => {}
            Some(DistributionSpec::Single { diameter: d }) => diameter("system.diameter", *d)?,
            Some(DistributionSpec::Discrete {
                diameters,
                fractions,
                by: b,
            }) => {
                by(b)?;
                if diameters.is_empty() || diameters.len() != fractions.len() {
                    return Err(format!(
                        "system.sizes.fractions: {} fractions for {} diameters (one each, at least one)",
                        fractions.len(),
                        diameters.len()
                    ));
                }
                for (k, &d) in diameters.iter().enumerate() {
                    diameter(&format!("system.sizes.diameters[{k}]"), d)?;
                }
                for (k, &f) in fractions.iter().enumerate() {
                    if !(f.is_finite() && f > 0.0) {
                        return Err(format!(
                            "system.sizes.fractions[{k}] = {f}: a fraction must be a number in (0, 1]"
                        ));
                    }
                }
                let sum: f64 = fractions.iter().sum();
                if (sum - 1.0).abs() > FRACTION_SUM_TOL {
                    return Err(format!(
                        "system.sizes.fractions sum to {sum}: they must sum to 1"
                    ));
                }
            }
            Some(DistributionSpec::Lognormal {
                median,
                width,
                min,
                max,
                by: b,
            }) => {
                by(b)?;
                diameter("system.sizes.median", *median)?;
                diameter("system.sizes.min", *min)?;
                diameter("system.sizes.max", *max)?;
                if !(width.is_finite() && *width > 0.0 && *width <= 1.0) {
                    return Err(format!(
                        "system.sizes.width = {width}: must be in (0, 1] (the standard deviation of ln d)"
                    ));
                }
                if !(min < median && median < max) {
                    return Err(format!(
                        "system.sizes: min = {min}, median = {median}, max = {max}: need min < median < max"
                    ));
                }
            }
            Some(DistributionSpec::Uniform { min, max, by: b }) => {
                by(b)?;
                diameter("system.sizes.min", *min)?;
                diameter("system.sizes.max", *max)?;
                if min >= max {
                    return Err(format!(
                        "system.sizes: min = {min} is not below max = {max}"
                    ));
                }
            }
        }
        for (k, i) in self.intruders.iter().enumerate() {
            let key = |f: &str| format!("system.intruder[{k}].{f}");
            diameter(&key("diameter"), i.diameter)?;
            for (name, v) in [("x", i.x), ("y", i.y)] {
                if let Some(v) = v
                    && !(v.is_finite() && (0.0..box_length).contains(&v))
                {
                    return Err(format!(
                        "{} = {v}: must be in [0, {box_length}) (the box)",
                        key(name)
                    ));
                }
            }
            if let Some(h) = i.height
                && !(h.is_finite() && h >= 0.5 * i.diameter)
            {
                return Err(format!(
                    "{} = {h}: must be a number at least the intruder's radius {}",
                    key("height"),
                    0.5 * i.diameter
                ));
            }
        }
        if self.intruders.len() >= n {
            return Err(format!(
                "system.intruder: {} intruders in a bed of n = {n} (n counts the intruders too, and some spheres must be drawn)",
                self.intruders.len()
            ));
        }
        self.sizes().check(box_length).map_err(|e| match e {
            shake_sim::sizes::SizeError::Overlap(a, b) => {
                format!("system.intruder[{b}]: overlaps system.intruder[{a}] on the base")
            }
            shake_sim::sizes::SizeError::Box { .. } => format!("system.box: {e}"),
            e => format!("system.sizes: {e}"),
        })
    }
}

/// The spec of a scene file's `[system]`: its `diameter`, `[system.sizes]`
/// and `[[system.intruder]]`, unchecked.
pub(super) fn spec_of(s: &RawSystem) -> Result<SizeSpec, String> {
    let distribution = match (&s.sizes, s.diameter) {
        (Some(_), Some(_)) => {
            return Err(
                "system.diameter and [system.sizes]: give one (diameter is every sphere's)".into(),
            );
        }
        (None, None) => None,
        (None, Some(1.0)) => None,
        (None, Some(d)) => Some(DistributionSpec::Single { diameter: d }),
        (Some(r), None) => Some(distribution_of(r)?),
    };
    let intruders = s
        .intruder
        .iter()
        .flatten()
        .enumerate()
        .map(|(k, i)| intruder_of(k, i))
        .collect::<Result<Vec<_>, String>>()?;
    Ok(SizeSpec {
        distribution,
        intruders,
    })
}

fn distribution_of(r: &RawSizes) -> Result<DistributionSpec, String> {
    let need = |v: Option<f64>, key: &str| {
        v.ok_or_else(|| format!("system.sizes.{key} is required with kind = \"{}\"", r.kind))
    };
    let by = r.by.clone().ok_or_else(|| {
        "system.sizes.by is required: \"number\" or \"volume\" (say which the fractions count)"
            .to_string()
    })?;
    let unused = |keys: &[(&str, bool)]| match keys.iter().find(|(_, given)| *given) {
        Some((key, _)) => Err(format!(
            "system.sizes.{key} does not go with kind = \"{}\"",
            r.kind
        )),
        None => Ok(()),
    };
    match r.kind.as_str() {
        "discrete" => {
            unused(&[
                ("median", r.median.is_some()),
                ("width", r.width.is_some()),
                ("min", r.min.is_some()),
                ("max", r.max.is_some()),
            ])?;
            Ok(DistributionSpec::Discrete {
                diameters: r.diameters.clone().ok_or(
                    "system.sizes.diameters is required with kind = \"discrete\"".to_string(),
                )?,
                fractions: r.fractions.clone().ok_or(
                    "system.sizes.fractions is required with kind = \"discrete\"".to_string(),
                )?,
                by,
            })
        }
        "lognormal" => {
            unused(&[
                ("diameters", r.diameters.is_some()),
                ("fractions", r.fractions.is_some()),
            ])?;
            Ok(DistributionSpec::Lognormal {
                median: need(r.median, "median")?,
                width: need(r.width, "width")?,
                min: need(r.min, "min")?,
                max: need(r.max, "max")?,
                by,
            })
        }
        "uniform" => {
            unused(&[
                ("diameters", r.diameters.is_some()),
                ("fractions", r.fractions.is_some()),
                ("median", r.median.is_some()),
                ("width", r.width.is_some()),
            ])?;
            Ok(DistributionSpec::Uniform {
                min: need(r.min, "min")?,
                max: need(r.max, "max")?,
                by,
            })
        }
        k => Err(format!(
            "system.sizes.kind = \"{k}\": must be \"discrete\", \"lognormal\" or \"uniform\""
        )),
    }
}

fn intruder_of(k: usize, i: &RawIntruder) -> Result<IntruderSpec, String> {
    let key = |f: &str| format!("system.intruder[{k}].{f}");
    let height = match (i.at.as_deref(), i.height) {
        (Some("base"), None) | (None, None) => None,
        (None, Some(h)) => Some(h),
        (Some("base"), Some(_)) => {
            return Err(format!(
                "{} and {}: give one (\"base\", or a height)",
                key("at"),
                key("height")
            ));
        }
        (Some(a), _) => {
            return Err(format!(
                "{} = \"{a}\": must be \"base\" (or give a height instead)",
                key("at")
            ));
        }
    };
    Ok(IntruderSpec {
        diameter: i.diameter,
        height,
        x: i.x,
        y: i.y,
    })
}
