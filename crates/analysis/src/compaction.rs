//! Compaction laws fitted to a bed's phi(t) under constant shaking
//! (docs/model.md section 7.12): Knight's inverse logarithm (Knight et al.,
//! Phys. Rev. E 51, 3957 (1995)),
//!
//! ```text
//! phi(t) = phi_f - dphi / (1 + B ln(1 + t / tau)),
//! ```
//!
//! and the stretched exponential (Philippe and Bideau, Europhys. Lett. 60,
//! 677 (2002)),
//!
//! ```text
//! phi(t) = phi_inf - (phi_inf - phi_0) exp(-(t / tau)^beta),
//! ```
//!
//! with t the cycle counted from the start of the shaking (1 for the first
//! cycle). Each is fitted by least squares with the levenberg-marquardt
//! crate; the parameters' errors come from the covariance at the minimum
//! (the residuals' variance times (J^T J)^-1) and, over a dataset point's
//! seeds, from a bootstrap ([`bootstrap`]).
//!
//! The positive scales (B and tau, tau and beta) are fitted as their
//! logarithms, so that a step of the optimizer can never make them
//! negative (where the laws are not defined), and their errors carried back
//! to first order.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use lm_nalgebra::{Dyn, Matrix4, OMatrix, OVector, U4, Vector4, storage::Owned};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Fewer points than this are not a series to fit four parameters to: the
/// fit would follow the noise, and its covariance mean nothing.
pub const MIN_POINTS: usize = 20;

/// Resamples of the seeds in [`bootstrap`].
pub const BOOTSTRAP_RESAMPLES: usize = 200;

/// A compaction law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Law {
    /// phi_f - dphi / (1 + B ln(1 + t / tau)).
    Knight,
    /// phi_inf - (phi_inf - phi_0) exp(-(t / tau)^beta).
    StretchedExponential,
}

impl Law {
    /// Both laws, in the order the report lists them.
    pub const ALL: [Law; 2] = [Law::Knight, Law::StretchedExponential];

    /// The law's name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Law::Knight => "knight",
            Law::StretchedExponential => "stretched_exponential",
        }
    }

    /// The parameters' names, in the order of [`Fit::params`].
    pub fn parameters(self) -> [&'static str; 4] {
        match self {
            Law::Knight => ["phi_f", "dphi", "B", "tau"],
            Law::StretchedExponential => ["phi_inf", "phi_0", "tau", "beta"],
        }
    }

    /// The law at cycle `t` with parameters `p` (natural, as [`Fit::params`]).
    pub fn value(self, p: &[f64; 4], t: f64) -> f64 {
        match self {
            Law::Knight => p[0] - p[1] / (1.0 + p[2] * (t / p[3]).ln_1p()),
            Law::StretchedExponential => p[0] - (p[0] - p[1]) * (-(t / p[2]).powf(p[3])).exp(),
        }
    }

    /// Which of the four parameters are fitted as logarithms: the scales
    /// (both laws put them last).
    fn logged(self) -> [bool; 4] {
        [false, false, true, true]
    }

    /// The law and its gradient with respect to the internal parameters
    /// `q` (natural, or logarithms where [`Law::logged`]) at cycle `t`.
    fn value_and_gradient(self, q: &Vector4<f64>, t: f64) -> (f64, [f64; 4]) {
        match self {
            Law::Knight => {
                let (phi_f, dphi, b, tau) = (q[0], q[1], q[2].exp(), q[3].exp());
                let l = (t / tau).ln_1p();
                let den = 1.0 + b * l;
                let f = phi_f - dphi / den;
                let den2 = den * den;
                (
                    f,
                    [
                        1.0,
                        -1.0 / den,
                        dphi * b * l / den2,
                        -dphi * b * t / ((tau + t) * den2),
                    ],
                )
            }
            Law::StretchedExponential => {
                let (phi_inf, phi_0, tau, beta) = (q[0], q[1], q[2].exp(), q[3].exp());
                let x = t / tau;
                let u = x.powf(beta);
                let e = (-u).exp();
                let a = phi_inf - phi_0;
                // At t = 0, u = 0 and u ln x -> 0.
                let u_ln_x = if u > 0.0 { u * x.ln() } else { 0.0 };
                (
                    phi_inf - a * e,
                    [1.0 - e, e, -a * e * beta * u, a * e * beta * u_ln_x],
                )
            }
        }
    }

    /// Bounds of the internal parameters. A scale the data do not determine
    /// (Knight's B and tau where phi(t) is not logarithmic) runs off towards
    /// infinity and would overflow; held at e^30 (1e13 cycles), it stops
    /// there, and its error says it is not determined. beta between e^-5
    /// and e^3 (0.007 to 20), where x^beta stays finite over any run.
    fn bounds(self) -> [(f64, f64); 4] {
        let free = (f64::NEG_INFINITY, f64::INFINITY);
        let scale = (-30.0, 30.0);
        match self {
            Law::Knight => [free, free, scale, scale],
            Law::StretchedExponential => [free, free, scale, (-5.0, 3.0)],
        }
    }

    fn to_internal(self, p: &[f64; 4]) -> Vector4<f64> {
        let l = self.logged();
        Vector4::from_fn(|k, _| if l[k] { p[k].ln() } else { p[k] })
    }

    fn to_natural(self, q: &Vector4<f64>) -> [f64; 4] {
        let l = self.logged();
        std::array::from_fn(|k| if l[k] { q[k].exp() } else { q[k] })
    }

    /// Starting points for the fit of `phi` at cycles `t` (ascending): the
    /// levels from the series' ends, the scales over the decades it covers.
    fn starts(self, t: &[f64], phi: &[f64]) -> Vec<[f64; 4]> {
        let n = phi.len();
        let head = phi[..n.div_ceil(10)].iter().sum::<f64>() / n.div_ceil(10) as f64;
        let tail = phi[n - n.div_ceil(10)..].iter().sum::<f64>() / n.div_ceil(10) as f64;
        let rise = (tail - head).abs().max(1e-4);
        let t_end = t[n - 1];
        let mut out = Vec::new();
        match self {
            Law::Knight => {
                for b in [0.1, 1.0, 10.0] {
                    for tau in [1.0, 10.0, 100.0] {
                        out.push([tail + rise, 2.0 * rise, b, tau]);
                    }
                }
            }
            Law::StretchedExponential => {
                for tau in [t_end / 100.0, t_end / 10.0, t_end] {
                    for beta in [0.3, 0.7, 1.0] {
                        out.push([tail, head, tau.max(1.0), beta]);
                    }
                }
            }
        }
        out
    }
}

/// Why a series was not fitted.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    /// Too few cycles.
    #[error(
        "a series of {points} cycles is too short to fit a law of four parameters to \
         (at least {MIN_POINTS} are needed)"
    )]
    TooShort {
        /// The cycles with a finite phi.
        points: usize,
    },
    /// Cycles out of order, or phi and t of different lengths.
    #[error("the cycles of a series must be ascending, one phi each")]
    Malformed,
    /// No start converged to finite parameters.
    #[error("the fit of {law} did not converge from any start")]
    NoConvergence {
        /// The law's name.
        law: &'static str,
    },
}

/// A law fitted to a series.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The law.
    pub law: Law,
    /// Its parameters, in the order of [`Law::parameters`].
    pub params: [f64; 4],
    /// Their standard errors from the covariance at the minimum (NaN when
    /// J^T J is singular, or for a parameter held at its bound: one the
    /// data do not determine).
    pub errors: [f64; 4],
    /// The number of cycles fitted.
    pub points: usize,
    /// The sum of squared residuals.
    pub ssr: f64,
    /// The root mean square residual.
    pub rms: f64,
    /// The coefficient of determination, 1 - SSR / (sum of squares about
    /// the mean).
    pub r2: f64,
    /// Akaike's criterion for least squares, n ln(SSR / n) + 2 k: of two
    /// laws fitted to one series, the lower fits better (both laws have
    /// k = 4, so this orders them as their SSR).
    pub aic: f64,
    /// The reduced chi-square, sum((r / sigma)^2) / (n - 4), with sigma each
    /// cycle's error over seeds (NaN without errors).
    pub chi2_reduced: f64,
    /// Whether the optimizer converged (otherwise: the lowest point it
    /// reached from any start, which the report flags).
    pub converged: bool,
    /// Whether the data do not determine the law's parameters: a scale ran
    /// off to its bound (e^30 for B and tau), the covariance is singular, or a
    /// parameter's error is as large as its value (the law degenerates on
    /// these data, Knight's B and tau running off together, and its
    /// parameters describe the data only through their combinations).
    pub degenerate: bool,
    /// The parameters as fitted (logarithms of the scales).
    internal: Vector4<f64>,
}

impl Fit {
    /// The fitted law at cycle `t`.
    pub fn value(&self, t: f64) -> f64 {
        self.law.value(&self.params, t)
    }
}

/// The least-squares problem of one law and one series.
struct Problem<'a> {
    law: Law,
    t: &'a [f64],
    phi: &'a [f64],
    q: Vector4<f64>,
}

impl LeastSquaresProblem<f64, Dyn, U4> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, U4>;
    type ParameterStorage = Owned<f64, U4>;

    fn set_params(&mut self, q: &Vector4<f64>) {
        let b = self.law.bounds();
        self.q = Vector4::from_fn(|k, _| q[k].clamp(b[k].0, b[k].1));
    }

    fn params(&self) -> Vector4<f64> {
        self.q
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let r = OVector::<f64, Dyn>::from_iterator(
            self.t.len(),
            self.t
                .iter()
                .zip(self.phi)
                .map(|(&t, &y)| self.law.value_and_gradient(&self.q, t).0 - y),
        );
        r.iter().all(|x| x.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        // A parameter held at a bound has no gradient: the optimizer stops
        // pushing it.
        let held = self.held();
        let mut j = self.gradients()?;
        for (k, _) in held.iter().enumerate().filter(|(_, h)| **h) {
            j.column_mut(k).fill(0.0);
        }
        Some(j)
    }
}

impl Problem<'_> {
    /// Which parameters sit at a bound ([`Law::bounds`]).
    fn held(&self) -> [bool; 4] {
        let b = self.law.bounds();
        std::array::from_fn(|k| self.q[k] <= b[k].0 || self.q[k] >= b[k].1)
    }

    /// The law's gradients at every cycle, bounds ignored.
    fn gradients(&self) -> Option<OMatrix<f64, Dyn, U4>> {
        let mut j = OMatrix::<f64, Dyn, U4>::zeros(self.t.len());
        for (row, &t) in self.t.iter().enumerate() {
            let g = self.law.value_and_gradient(&self.q, t).1;
            for (k, gk) in g.iter().enumerate() {
                j[(row, k)] = *gk;
            }
        }
        j.iter().all(|x| x.is_finite()).then_some(j)
    }
}

/// Checks a series: ascending cycles, one phi each, at least [`MIN_POINTS`].
fn check_series(t: &[f64], phi: &[f64]) -> Result<(), FitError> {
    if t.len() != phi.len() {
        return Err(FitError::Malformed);
    }
    if t.len() < MIN_POINTS {
        return Err(FitError::TooShort { points: t.len() });
    }
    if t.windows(2).any(|w| w[1] <= w[0]) || t[0] < 0.0 {
        return Err(FitError::Malformed);
    }
    Ok(())
}

/// Minimizes from one start: the parameters reached, their sum of squares
/// and whether the optimizer converged there; `None` if it ended on
/// non-finite values.
fn minimize(
    law: Law,
    t: &[f64],
    phi: &[f64],
    start: Vector4<f64>,
) -> Option<(Vector4<f64>, f64, bool)> {
    let problem = Problem {
        law,
        t,
        phi,
        q: start,
    };
    let (problem, report) = LevenbergMarquardt::new().minimize(problem);
    let ssr = problem.residuals()?.norm_squared();
    (ssr.is_finite() && problem.q.iter().all(|x| x.is_finite())).then_some((
        problem.q,
        ssr,
        report.termination.was_successful(),
    ))
}

/// Fits `law` to `phi` at cycles `t` (ascending, t >= 0), from several
/// starts, keeping the lowest sum of squares. `sigma`, when given, is each
/// cycle's error (over seeds), for the reduced chi-square only: the fit
/// itself weighs cycles equally, since neighbouring cycles' errors are
/// correlated and estimated from a few seeds.
pub fn fit(law: Law, t: &[f64], phi: &[f64], sigma: Option<&[f64]>) -> Result<Fit, FitError> {
    check_series(t, phi)?;
    let ends: Vec<_> = law
        .starts(t, phi)
        .into_iter()
        .filter_map(|p| minimize(law, t, phi, law.to_internal(&p)))
        .collect();
    // The lowest of the minima the optimizer converged to; failing any, the
    // lowest point reached, flagged.
    let lowest = |converged: bool| {
        ends.iter()
            .filter(|e| e.2 == converged)
            .min_by(|a, b| a.1.total_cmp(&b.1))
    };
    let best = lowest(true)
        .or_else(|| lowest(false))
        .ok_or(FitError::NoConvergence { law: law.name() })?;
    let mut f = summarize(law, t, phi, sigma, best.0, best.1);
    f.converged = best.2;
    Ok(f)
}

/// The fit's errors and goodness at its minimum `q`.
fn summarize(
    law: Law,
    t: &[f64],
    phi: &[f64],
    sigma: Option<&[f64]>,
    q: Vector4<f64>,
    ssr: f64,
) -> Fit {
    let n = t.len();
    let dof = (n - 4) as f64;
    let problem = Problem { law, t, phi, q };
    let held = problem.held();
    let errors = problem
        .gradients()
        .and_then(|j| {
            let jtj: Matrix4<f64> = j.transpose() * &j;
            jtj.try_inverse()
        })
        .map(|inv| {
            let s2 = ssr / dof;
            let logged = law.logged();
            let natural = law.to_natural(&q);
            std::array::from_fn(|k| {
                let v = s2 * inv[(k, k)];
                let e = if v > 0.0 { v.sqrt() } else { f64::NAN };
                if held[k] {
                    f64::NAN
                } else if logged[k] {
                    natural[k] * e
                } else {
                    e
                }
            })
        })
        .unwrap_or([f64::NAN; 4]);
    let mean = phi.iter().sum::<f64>() / n as f64;
    let sst: f64 = phi.iter().map(|y| (y - mean) * (y - mean)).sum();
    let params = law.to_natural(&q);
    let chi2_reduced = sigma.map_or(f64::NAN, |s| {
        let terms: Vec<f64> = t
            .iter()
            .zip(phi)
            .zip(s)
            .filter(|(_, s)| **s > 0.0)
            .map(|((&t, &y), &s)| ((law.value(&params, t) - y) / s).powi(2))
            .collect();
        terms.iter().sum::<f64>() / (terms.len() as f64 - 4.0)
    });
    Fit {
        law,
        params,
        errors,
        points: n,
        ssr,
        rms: (ssr / n as f64).sqrt(),
        r2: 1.0 - ssr / sst,
        aic: n as f64 * (ssr / n as f64).ln() + 8.0,
        chi2_reduced,
        converged: true,
        degenerate: held.iter().any(|&h| h)
            || errors
                .iter()
                .zip(&params)
                .any(|(e, p)| !(*e > 0.0 && *e < p.abs())),
        internal: q,
    }
}

/// The bootstrap errors of `fit`'s parameters over seeds: `series` holds
/// each seed's phi at the cycles `t` the fit was made on; each of
/// [`BOOTSTRAP_RESAMPLES`] resamples draws as many seeds with replacement,
/// averages them, and refits from `fit`'s minimum. Each parameter's spread
/// over the resamples that converged, as half the range between their 16th
/// and 84th percentiles (one standard deviation for a normal spread, and
/// not blown up by the few resamples on which a law degenerates and its
/// scales run off); NaN with fewer than two seeds. Deterministic: the draws
/// come from a fixed seed.
pub fn bootstrap(fit: &Fit, t: &[f64], series: &[Vec<f64>]) -> [f64; 4] {
    let k = series.len();
    if k < 2 {
        return [f64::NAN; 4];
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x5eed_b007);
    let mut draws: Vec<[f64; 4]> = Vec::new();
    let mut mean = vec![0.0; t.len()];
    for _ in 0..BOOTSTRAP_RESAMPLES {
        mean.iter_mut().for_each(|m| *m = 0.0);
        for _ in 0..k {
            let s = &series[rng.random_range(0..k)];
            for (m, y) in mean.iter_mut().zip(s) {
                *m += y / k as f64;
            }
        }
        if let Some((q, _, true)) = minimize(fit.law, t, &mean, fit.internal) {
            draws.push(fit.law.to_natural(&q));
        }
    }
    if draws.len() < 2 {
        return [f64::NAN; 4];
    }
    std::array::from_fn(|p| {
        let mut v: Vec<f64> = draws.iter().map(|d| d[p]).collect();
        v.sort_by(f64::total_cmp);
        0.5 * (quantile(&v, 0.8413) - quantile(&v, 0.1587))
    })
}

/// The `q` quantile of sorted values, interpolated linearly.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let x = q * (sorted.len() - 1) as f64;
    let (i, f) = (x.floor() as usize, x.fract());
    let next = sorted[(i + 1).min(sorted.len() - 1)];
    sorted[i] + f * (next - sorted[i])
}

/// The slope of phi against ln t over one decade of t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decade {
    /// The decade's first cycle in the series.
    pub first: f64,
    /// Its last.
    pub last: f64,
    /// d phi / d ln t, by least squares over its cycles.
    pub slope: f64,
    /// The slope's standard error, as if the cycles were independent.
    pub error: f64,
}

/// The slope of phi against ln t over each decade the series covers (1-10,
/// 10-100, ...; the last one partial if it holds at least a third of a
/// decade), by least squares of phi on ln t over the decade's cycles. A
/// logarithmic compaction has one slope in every decade; Knight's law's
/// slope falls from decade to decade as phi nears phi_f.
pub fn decade_slopes(t: &[f64], phi: &[f64]) -> Vec<Decade> {
    let mut out = Vec::new();
    let Some(&t_end) = t.last() else {
        return out;
    };
    let mut lo = 1.0_f64;
    while lo < t_end {
        let hi = lo * 10.0;
        let sel: Vec<(f64, f64)> = t
            .iter()
            .zip(phi)
            .filter(|(x, _)| **x >= lo && **x < hi)
            .map(|(x, y)| (x.ln(), *y))
            .collect();
        let covers = (t_end.min(hi) / lo).log10();
        if sel.len() >= 3 && covers >= 1.0 / 3.0 {
            let n = sel.len() as f64;
            let mx = sel.iter().map(|p| p.0).sum::<f64>() / n;
            let my = sel.iter().map(|p| p.1).sum::<f64>() / n;
            let sxx: f64 = sel.iter().map(|p| (p.0 - mx).powi(2)).sum();
            let sxy: f64 = sel.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let slope = sxy / sxx;
            let ssr: f64 = sel
                .iter()
                .map(|p| (p.1 - my - slope * (p.0 - mx)).powi(2))
                .sum();
            let err = (ssr / (n - 2.0) / sxx).sqrt();
            out.push(Decade {
                first: sel[0].0.exp().round(),
                last: sel[sel.len() - 1].0.exp().round(),
                slope,
                error: err,
            });
        }
        lo = hi;
    }
    out
}

#[cfg(test)]
mod tests;
