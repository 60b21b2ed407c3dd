//! What a pass is: its identity (its name, the version of what it
//! computes, the tables it fills, the parameters its result depends on),
//! the stored frames it can use and its computation, in one [`Pass`]
//! value. The runner keys every table on these and derives its command
//! line, its plans and its dataset's tables from the list of every pass,
//! [`crate::registry::PASSES`].
//!
//! Parameters are plain structs with a `Default` that says why each value
//! is what it is, serialized into the key from the struct itself, so that a
//! field added to a pass's parameters changes the key of its tables without
//! anyone having to remember to.

use crate::slab::BULK_MARGIN;
use crate::table::PassOutput;
use packing_core::Packing;

/// Why a pass could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PassError {
    /// A frame (or the cycle that ends at it) cannot be measured.
    #[error("cycle {cycle}: {message}")]
    Frame {
        /// The cycle of the frame.
        cycle: u64,
        /// Why.
        message: String,
    },
    /// The steady window holds no frame.
    #[error("no frame from cycle {0} on")]
    NoFrame(u64),
    /// The steady window holds no pair of consecutive frames.
    #[error("no cycle from {0} on")]
    NoCycle(u64),
    /// The frames are not a sequence the pass can correlate.
    #[error("{0}")]
    Sequence(String),
}

/// Progress on a pass's work, reported from worker threads. The runner's
/// implementation draws a bar; [`Silent`] reports nothing.
pub trait Progress: Sync {
    /// Work of `total` units labelled `label` begins.
    fn start(&self, label: &str, total: u64);
    /// One more unit is done.
    fn advance(&self);
    /// The work is done.
    fn finish(&self);
}

/// Progress that reports nothing (tests, library use).
pub struct Silent;

impl Progress for Silent {
    fn start(&self, _: &str, _: u64) {}
    fn advance(&self) {}
    fn finish(&self) {}
}

/// A pass: what it is called and computes, and what from.
pub struct Pass {
    /// Its name, as tables and the command line spell it.
    pub name: &'static str,
    /// What it measures, in a line (the command line's help).
    pub about: &'static str,
    /// The version of what it computes: bumped whenever its results
    /// change, which makes every table it wrote stale.
    pub version: u32,
    /// The tables it writes, its main table first.
    pub tables: &'static [&'static str],
    /// Its parameters, as the key of its tables, given the first cycle of
    /// the steady window ([`key`] of its parameter struct).
    pub params: fn(u64) -> serde_json::Value,
    /// The stored frames it can use.
    pub frames: FrameNeed,
    /// What it is computed from, and how.
    pub source: Source,
    /// The beds it measures: a run of another bed skips it, with the reason.
    pub beds: Beds,
}

/// The beds a pass measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Beds {
    /// Every bed.
    Any,
    /// Beds of unit spheres only, for the reason given.
    UnitOnly(&'static str),
    /// Beds with sizes only, for the reason given.
    WithSizes(&'static str),
    /// Periodic beds only (no container), for the reason given.
    Periodic(&'static str),
    /// Beds of unit spheres in the periodic box only, for each reason.
    UnitPeriodic {
        /// Why a bed with sizes is skipped.
        unit: &'static str,
        /// Why a bed in a container is skipped.
        walls: &'static str,
    },
    /// Beds in a container only, for the reason given.
    Walled(&'static str),
}

impl Beds {
    /// Why a bed (of unit spheres if `unit`, in a container if `walled`)
    /// is skipped, if it is.
    pub fn skips(self, unit: bool, walled: bool) -> Option<&'static str> {
        match self {
            Beds::UnitOnly(why) if !unit => Some(why),
            Beds::WithSizes(why) if unit => Some(why),
            Beds::Periodic(why) if walled => Some(why),
            Beds::UnitPeriodic { unit: why, .. } if !unit => Some(why),
            Beds::UnitPeriodic { walls: why, .. } if walled => Some(why),
            Beds::Walled(why) if !walled => Some(why),
            _ => None,
        }
    }
}

impl Pass {
    /// The parameters' key as canonical JSON (what table metadata holds).
    pub fn params_key(&self, from_cycle: u64) -> String {
        (self.params)(from_cycle).to_string()
    }
}

impl PartialEq for Pass {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl std::fmt::Debug for Pass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Pass({})", self.name)
    }
}

/// Which of a run's stored frames a pass can measure.
#[derive(Debug, Clone, Copy)]
pub enum FrameNeed {
    /// Any stored frames.
    Any,
    /// Pairs of stored frames at most this many cycles apart (the
    /// correlations over cycles): a run storing sparser frames cannot feed it.
    PairsWithin(fn() -> u64),
    /// Every cycle (what follows things from one cycle to the next): a run
    /// storing sparser frames cannot feed it.
    EveryCycle,
}

/// The frames a pass computes from, in cycle order, with their cycles.
pub type Frames<'a> = &'a [(u64, Packing)];

/// What a pass is computed from.
#[derive(Clone, Copy)]
pub enum Source {
    /// The run's stored frames (in cycle order) and the first cycle of the
    /// steady window, which the passes that average over cycles start from.
    Frames(fn(Frames, u64, &dyn Progress) -> Result<PassOutput, PassError>),
    /// The main tables of these passes, read back by the runner: the
    /// steady-state summary ([`crate::steady::output`]), which runs after them.
    Summary(&'static [&'static str]),
}

/// A parameter struct as the key of a pass's tables: a JSON object of its
/// fields, with the fields of `extra` (an object) added.
pub fn key<T: serde::Serialize>(params: &T, extra: serde_json::Value) -> serde_json::Value {
    let mut v = serde_json::to_value(params).expect("parameters serialize to JSON");
    if let (Some(obj), serde_json::Value::Object(more)) = (v.as_object_mut(), extra) {
        obj.extend(more);
    }
    v
}

/// No fields to add to a key.
pub fn nothing() -> serde_json::Value {
    serde_json::Value::Null
}

/// Parameters of the passes that measure the bulk slab and nothing else
/// (coordination, surface, bridges).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BulkParams {
    /// Distance of the bulk slab from the base and from the surface.
    pub margin: f64,
}

impl Default for BulkParams {
    /// The bulk slab of docs/model.md section 7 ([`BULK_MARGIN`]).
    fn default() -> Self {
        Self {
            margin: BULK_MARGIN,
        }
    }
}

/// Parameters of the volume pass.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct VolumeParams {
    /// Distance of the bulk slab from the base and from the surface.
    pub margin: f64,
    /// Width of the layers of the height profile and of the slope of phi
    /// over the bulk slab.
    pub profile_width: f64,
}

impl Default for VolumeParams {
    /// The bulk slab of docs/model.md section 7; layers of 0.1, a tenth of a
    /// diameter, fine enough to resolve the layering at the base.
    fn default() -> Self {
        Self {
            margin: BULK_MARGIN,
            profile_width: crate::volume::LAYER,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key of a pass's tables is its parameter struct serialized field
    /// by field: a field added to the struct changes the key by itself.
    #[test]
    fn a_field_added_to_a_pass_parameters_changes_its_key() {
        #[derive(serde::Serialize)]
        struct PairParamsWithMore {
            bin: f64,
            z_max: f64,
            r_max: f64,
            margin: f64,
            smoothing: f64,
        }
        let p = crate::PairParams::default();
        let now = key(&p, nothing());
        let keys: Vec<&String> = now.as_object().unwrap().keys().collect();
        assert_eq!(keys, ["bin", "margin", "r_max", "z_max"]);
        let more = key(
            &PairParamsWithMore {
                bin: p.bin,
                z_max: p.z_max,
                r_max: p.r_max,
                margin: p.margin,
                smoothing: 0.0,
            },
            nothing(),
        );
        assert_ne!(now.to_string(), more.to_string());
        // A changed value changes it too.
        let wider = key(&crate::PairParams { bin: 0.05, ..p }, nothing());
        assert_ne!(now.to_string(), wider.to_string());
    }
}
