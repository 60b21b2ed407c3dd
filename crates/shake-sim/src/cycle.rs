//! One shake cycle (model.md section 5) as a composition of phases.
//!
//! Each phase is one [`Phase`]: dilation (with or without lateral shifts),
//! Monte Carlo consolidation, nonsequential stabilization. A stage of a scene
//! builds the cycle from the effects it asks for; an effect left out is not
//! in the list and costs nothing.

use crate::consolidate::Consolidation;
use crate::dilate::Dilation;
use crate::rng::Stream;
use crate::stabilize::Stabilization;
use packing_core::{CellGrid, Packing, SettleError, Settler};
use std::f64::consts::PI;
use std::time::Instant;

/// The packing being shaken, with its neighbour grid and kernel buffers.
#[derive(Debug, Clone)]
pub struct Bed {
    /// The spheres.
    pub packing: Packing,
    /// The neighbour grid, always in step with `packing`.
    pub grid: CellGrid,
    /// The settle kernel's scratch buffers.
    pub settler: Settler,
}

impl Bed {
    /// A bed over an existing packing.
    pub fn new(packing: Packing) -> Self {
        let grid = CellGrid::from_positions(packing.bbox, 1.0, &packing.pos);
        Self {
            packing,
            grid,
            settler: Settler::new(),
        }
    }

    /// Rebuilds the grid after every position changed.
    pub fn rebuild_grid(&mut self) {
        self.grid = CellGrid::from_positions(self.packing.bbox, 1.0, &self.packing.pos);
    }

    /// Whole-bed volume fraction: sphere volume over the box up to the top of
    /// the highest sphere, `N (pi/6) / (L^2 (z_max + 1/2))`.
    pub fn bed_volume_fraction(&self) -> f64 {
        let l = self.packing.bbox.length();
        self.packing.len() as f64 * PI / 6.0 / (l * l * (self.packing.max_height() + 0.5))
    }
}

/// Why a cycle failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CycleError {
    /// The kernel failed on one sphere.
    #[error(transparent)]
    Settle(#[from] SettleError),
    /// Stabilization did not finish within its bound.
    #[error(
        "stabilization did not finish after {settles} settle calls; most resettled spheres (id, count): {worst:?}"
    )]
    Stuck {
        /// Settle calls made.
        settles: u64,
        /// The spheres settled most often, with their counts.
        worst: Vec<(u32, u32)>,
    },
}

/// What one cycle did: the per-cycle diagnostics that shake-sim can know.
/// (Bulk measures come from the analysis passes.)
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CycleReport {
    /// Whole-bed volume fraction after dilation (NaN if no dilation).
    pub phi_bed_dilated: f64,
    /// Whole-bed volume fraction after consolidation (NaN if no Monte Carlo).
    pub phi_bed_consolidated: f64,
    /// Lateral shifts kept.
    pub lateral_kept: u64,
    /// Monte Carlo trials, N_MC.
    pub mc_trials: u64,
    /// Monte Carlo trials accepted.
    pub mc_accepted: u64,
    /// Acceptance of the last batch (NaN if no Monte Carlo).
    pub mc_last_acceptance: f64,
    /// Settle calls during stabilization.
    pub settles: u64,
    /// Of those, calls for spheres that had lost a support (re-queued).
    pub resettles: u64,
    /// Pairs of spheres that support each other after the cycle.
    pub mutual_supports: u64,
    /// Wall seconds of each phase, by phase name, in order.
    pub seconds: Vec<(&'static str, f64)>,
}

/// One phase of a cycle.
pub trait Phase: Send {
    /// A short name, used for timings.
    fn name(&self) -> &'static str;
    /// Applies the phase to the bed, drawing from `rng`, and records what it
    /// did in `report`.
    fn apply(
        &mut self,
        bed: &mut Bed,
        rng: &mut Stream,
        report: &mut CycleReport,
    ) -> Result<(), CycleError>;
}

/// Parameters of a shaking stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageParams {
    /// Intensity of vibration eps: heights scale by (1 + eps), lateral shifts
    /// have standard deviation eps.
    pub eps: f64,
    /// Monte Carlo step size d (each component of a move uniform in [-d, d]).
    pub d: f64,
    /// Monte Carlo efficiency threshold e: stop after a batch whose acceptance
    /// falls below e.
    pub e: f64,
    /// Trials per Monte Carlo batch; `None` means one sweep, N trials.
    pub batch: Option<u64>,
    /// Whether the dilation includes the lateral Gaussian shifts.
    pub lateral: bool,
    /// Whether the cycle includes the Monte Carlo consolidation.
    pub monte_carlo: bool,
}

impl Default for StageParams {
    /// The paper's parameters at eps = 0.05: d = e = 0.01, a batch of one
    /// sweep, every effect on.
    fn default() -> Self {
        Self {
            eps: 0.05,
            d: 0.01,
            e: 0.01,
            batch: None,
            lateral: true,
            monte_carlo: true,
        }
    }
}

/// A shake cycle: its phases, in order.
pub struct ShakeCycle {
    phases: Vec<Box<dyn Phase>>,
}

impl ShakeCycle {
    /// The cycle a stage asks for: dilation, then consolidation if asked,
    /// then stabilization.
    pub fn new(p: &StageParams) -> Self {
        let mut phases: Vec<Box<dyn Phase>> = vec![Box::new(Dilation {
            eps: p.eps,
            lateral: p.lateral,
        })];
        if p.monte_carlo {
            phases.push(Box::new(Consolidation {
                d: p.d,
                e: p.e,
                batch: p.batch,
            }));
        }
        phases.push(Box::new(Stabilization));
        Self { phases }
    }

    /// A cycle of the given phases (for tests and new compositions).
    pub fn from_phases(phases: Vec<Box<dyn Phase>>) -> Self {
        Self { phases }
    }

    /// The names of the phases, in order.
    pub fn phase_names(&self) -> Vec<&'static str> {
        self.phases.iter().map(|p| p.name()).collect()
    }

    /// Runs one cycle on `bed`.
    pub fn run(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<CycleReport, CycleError> {
        let mut report = CycleReport {
            phi_bed_dilated: f64::NAN,
            phi_bed_consolidated: f64::NAN,
            mc_last_acceptance: f64::NAN,
            ..Default::default()
        };
        for phase in &mut self.phases {
            let t = Instant::now();
            phase.apply(bed, rng, &mut report)?;
            report
                .seconds
                .push((phase.name(), t.elapsed().as_secs_f64()));
        }
        report.mutual_supports = bed.packing.mutual_support_pairs() as u64;
        Ok(report)
    }
}
