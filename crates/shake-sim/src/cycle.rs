//! One shake cycle (docs/model.md section 5) as a composition of phases.
//!
//! Each phase is one [`Phase`]: dilation (with or without lateral shifts),
//! Monte Carlo consolidation, nonsequential stabilization. A stage of a scene
//! builds the cycle from the effects it asks for; an effect left out is not
//! in the list and costs nothing, and its report is `None`.

use crate::bed::Bed;
use crate::consolidate::{Consolidation, Scheme};
use crate::dilate::Dilation;
use crate::phase::{
    ConsolidationReport, CycleError, DilationReport, Phase, PhaseKind, PhaseReport,
    StabilizationReport,
};
use crate::rng::Stream;
use crate::stabilize::{Stabilization, StabilizationRule};
use std::time::Instant;

/// What one cycle did: each phase's report (`None` for a phase the cycle
/// does not have), the bridges it left and each phase's wall time. (Bulk
/// measures come from the analysis passes.)
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CycleReport {
    /// The dilation's report.
    pub dilation: Option<DilationReport>,
    /// The consolidation's report.
    pub consolidation: Option<ConsolidationReport>,
    /// The stabilization's report.
    pub stabilization: Option<StabilizationReport>,
    /// Pairs of spheres that support each other after the cycle.
    pub mutual_supports: u64,
    /// Wall seconds of each phase that ran, in order. Measured, never used
    /// by the physics.
    pub seconds: Vec<(PhaseKind, f64)>,
}

impl CycleReport {
    /// Files a phase's report under its kind.
    pub fn record(&mut self, report: PhaseReport) {
        match report {
            PhaseReport::Dilation(r) => self.dilation = Some(r),
            PhaseReport::Consolidation(r) => self.consolidation = Some(r),
            PhaseReport::Stabilization(r) => self.stabilization = Some(r),
        }
    }

    /// Wall seconds of the phase of this kind, if the cycle had one.
    pub fn seconds_of(&self, kind: PhaseKind) -> Option<f64> {
        self.seconds
            .iter()
            .find(|(k, _)| *k == kind)
            .map(|(_, s)| *s)
    }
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
    /// How the consolidation makes its trials (serial by default).
    pub scheme: Scheme,
    /// The reading of the stabilization rule.
    pub stabilization: StabilizationRule,
}

impl Default for StageParams {
    /// The paper's parameters at eps = 0.05: d = e = 0.01, a batch of one
    /// sweep, every effect on, stabilization by passes.
    fn default() -> Self {
        Self {
            eps: 0.05,
            d: 0.01,
            e: 0.01,
            batch: None,
            lateral: true,
            monte_carlo: true,
            scheme: Scheme::Serial,
            stabilization: StabilizationRule::Passes,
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
                scheme: p.scheme,
            }));
        }
        phases.push(Box::new(Stabilization {
            rule: p.stabilization,
        }));
        Self { phases }
    }

    /// A cycle of the given phases (for tests and new compositions).
    pub fn from_phases(phases: Vec<Box<dyn Phase>>) -> Self {
        Self { phases }
    }

    /// The kinds of the phases, in order.
    pub fn phase_kinds(&self) -> Vec<PhaseKind> {
        self.phases.iter().map(|p| p.kind()).collect()
    }

    /// Runs one cycle on `bed`.
    pub fn run(&mut self, bed: &mut Bed, rng: &mut Stream) -> Result<CycleReport, CycleError> {
        let mut report = CycleReport::default();
        for phase in &mut self.phases {
            let t = Instant::now();
            let r = phase.apply(bed, rng)?;
            report
                .seconds
                .push((phase.kind(), t.elapsed().as_secs_f64()));
            report.record(r);
        }
        report.mutual_supports = bed.packing.mutual_support_pairs() as u64;
        Ok(report)
    }
}
