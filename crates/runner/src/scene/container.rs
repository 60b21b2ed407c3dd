//! A scene's container: `[system.container]` as a scene file gives it,
//! checked into the [`ContainerSpec`] a manifest keeps (left out for the
//! periodic bed, so that its manifests and ids stay as they were), which
//! packing-core's [`Container`] is built from.

use super::raw::RawContainer;
use packing_core::{Container, ContainerKind};
use serde::{Deserialize, Serialize};

/// The number of faces a tube or hopper has unless the scene says.
pub const DEFAULT_SIDES: u32 = 48;

/// A container as a manifest keeps it.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ContainerSpec {
    /// No side walls.
    #[default]
    Periodic,
    /// Side walls at the four sides of a square of side `width`, or (with
    /// `walls = "x"`) at two sides only, periodic in y with the box's period.
    Box {
        /// The inner side.
        width: f64,
        /// Which sides have walls (left out of the manifest for all four).
        #[serde(default, skip_serializing_if = "BoxWalls::is_xy")]
        walls: BoxWalls,
    },
    /// An n-gon prism about a cylinder of diameter `diameter`.
    Tube {
        /// The inner diameter at the faces.
        diameter: f64,
        /// The number of faces.
        sides: u32,
    },
    /// An n-gon frustum narrowing downwards, vertical above `height`.
    Hopper {
        /// The inner diameter at the base.
        diameter: f64,
        /// The number of faces.
        sides: u32,
        /// The walls' angle from the vertical, in degrees.
        angle: f64,
        /// Where the walls turn vertical.
        height: f64,
    },
}

/// Which sides of a box have walls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoxWalls {
    /// All four: `walls = "xy"`.
    #[default]
    Xy,
    /// Two, at the sides across x, periodic in y: `walls = "x"`.
    X,
}

impl BoxWalls {
    fn is_xy(&self) -> bool {
        *self == BoxWalls::Xy
    }
}

impl ContainerSpec {
    /// Whether the bed is periodic (no side walls).
    pub fn is_periodic(&self) -> bool {
        *self == ContainerSpec::Periodic
    }

    /// Whether the scene gives the box's period (`system.box`): the
    /// periodic bed, and a box with walls in x only (periodic in y).
    pub fn takes_box(&self) -> bool {
        match self {
            ContainerSpec::Periodic => true,
            ContainerSpec::Box { walls, .. } => *walls == BoxWalls::X,
            _ => false,
        }
    }

    /// The kind packing-core builds, in a box of period `box_length` (what
    /// a box with walls in x only is periodic with in y).
    pub fn kind(&self, box_length: f64) -> ContainerKind {
        match self {
            ContainerSpec::Periodic => ContainerKind::Periodic,
            ContainerSpec::Box { width, walls } if *walls == BoxWalls::X => ContainerKind::Slab {
                width: *width,
                period: box_length,
            },
            ContainerSpec::Box { width, .. } => ContainerKind::Box { width: *width },
            ContainerSpec::Tube { diameter, sides } => ContainerKind::Tube {
                diameter: *diameter,
                sides: *sides,
            },
            ContainerSpec::Hopper {
                diameter,
                sides,
                angle,
                height,
            } => ContainerKind::Hopper {
                diameter: *diameter,
                sides: *sides,
                angle: *angle,
                height: *height,
            },
        }
    }

    /// The container for spheres of largest diameter `largest` (in the box
    /// of `box_length` where the scene gives it, see
    /// [`ContainerSpec::takes_box`]), or the one-line reason it cannot be
    /// built, naming the key.
    pub fn build(&self, largest: f64, box_length: f64) -> Result<Container, String> {
        Container::new(self.kind(box_length), largest).map_err(|e| match e {
            packing_core::container::ContainerError::Period { period, least } => format!(
                "system.box = {period}: a box with walls in x only is periodic in y with system.box, which must be at least {least} (twice its width and two largest diameters, so that no sphere meets an image across a wall)"
            ),
            e => format!("system.container.{e}"),
        })
    }
}

/// The container of a scene's `[system.container]` (periodic when absent),
/// each key checked against its kind.
pub(super) fn spec_of(raw: &Option<RawContainer>) -> Result<ContainerSpec, String> {
    let Some(c) = raw else {
        return Ok(ContainerSpec::Periodic);
    };
    let key = |k: &str| format!("system.container.{k}");
    let need = |v: Option<f64>, k: &str| {
        v.ok_or_else(|| format!("{} is required with kind = \"{}\"", key(k), c.kind))
    };
    let refuse_extra = |given: &[(&str, bool)]| -> Result<(), String> {
        match given.iter().find(|(_, set)| *set) {
            Some((k, _)) => Err(format!(
                "{} does not apply to kind = \"{}\"",
                key(k),
                c.kind
            )),
            None => Ok(()),
        }
    };
    let sides = match c.sides {
        None => DEFAULT_SIDES,
        Some(s) if (0..=u32::MAX as i64).contains(&s) => s as u32,
        Some(s) => {
            return Err(format!(
                "{} = {s}: must be a whole number >= 3",
                key("sides")
            ));
        }
    };
    match c.kind.as_str() {
        "periodic" => {
            refuse_extra(&[
                ("walls", c.walls.is_some()),
                ("width", c.width.is_some()),
                ("diameter", c.diameter.is_some()),
                ("sides", c.sides.is_some()),
                ("angle", c.angle.is_some()),
                ("height", c.height.is_some()),
            ])?;
            Ok(ContainerSpec::Periodic)
        }
        "box" => {
            refuse_extra(&[
                ("diameter", c.diameter.is_some()),
                ("sides", c.sides.is_some()),
                ("angle", c.angle.is_some()),
                ("height", c.height.is_some()),
            ])?;
            let walls = match c.walls.as_deref() {
                None | Some("xy") => BoxWalls::Xy,
                Some("x") => BoxWalls::X,
                Some(other) => {
                    return Err(format!(
                        "{} = {other:?}: must be \"xy\" (four walls) or \"x\" (two, periodic in y)",
                        key("walls")
                    ));
                }
            };
            Ok(ContainerSpec::Box {
                width: need(c.width, "width")?,
                walls,
            })
        }
        "tube" => {
            refuse_extra(&[
                ("walls", c.walls.is_some()),
                ("width", c.width.is_some()),
                ("angle", c.angle.is_some()),
                ("height", c.height.is_some()),
            ])?;
            Ok(ContainerSpec::Tube {
                diameter: need(c.diameter, "diameter")?,
                sides,
            })
        }
        "hopper" => {
            refuse_extra(&[("walls", c.walls.is_some()), ("width", c.width.is_some())])?;
            Ok(ContainerSpec::Hopper {
                diameter: need(c.diameter, "diameter")?,
                sides,
                angle: need(c.angle, "angle")?,
                height: need(c.height, "height")?,
            })
        }
        other => Err(format!(
            "{} = {other:?}: must be \"periodic\", \"box\", \"tube\" or \"hopper\"",
            key("kind")
        )),
    }
}
