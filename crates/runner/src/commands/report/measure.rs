//! The accuracy study's measurements: every complete run's steady values
//! by setting of the Monte Carlo, and their means over seeds. A leaf of
//! `report`.

use crate::store::{self, Tab};
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The quantities of the steady summary the study keeps.
pub(super) const STEADY: [&str; 12] = [
    "phi",
    "c",
    "bridge_pairs",
    "phi_slope",
    "phi_lower",
    "phi_upper",
    "P(3)",
    "P(4)",
    "P(5)",
    "P(6)",
    "P(7)",
    "P(8)",
];

/// One run's measurements: quantity -> (value, error).
pub(super) type Measures = BTreeMap<String, (f64, f64)>;

/// A setting of the study: eps, d, e, batch, as the dataset's parameter
/// columns print them (`-` for the point without Monte Carlo).
pub(super) type Setting = (String, String, String, String);

pub(super) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// The per-run steady tables of a dataset (`tables/steady/<run>.parquet`,
/// each with its point's `param_` columns): one per complete, analyzed
/// run. Read instead of `summary.parquet` so that a sweep still running (or
/// killed) can be reported on as far as it has come.
pub(super) fn steady_tables(root: &Path) -> Result<Vec<Tab>> {
    let dir = root.join("tables/steady");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        bail!(
            "{}: no tables/steady: not a sweep's dataset, or no point has finished",
            root.display()
        );
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        if let Some(t) = Tab::load(&p)? {
            out.push(t);
        }
    }
    Ok(out)
}

/// The first value of a column of a one-run table, as text.
pub(super) fn first(t: &Tab, col: &str) -> Result<String> {
    Ok(t.display(col)?.into_iter().next().unwrap_or_default())
}

/// The measurements of every complete run of a dataset, by setting.
pub(super) fn measure(root: &Path) -> Result<BTreeMap<Setting, Vec<Measures>>> {
    let mut out: BTreeMap<Setting, Vec<Measures>> = BTreeMap::new();
    for steady in steady_tables(root)? {
        let run_id = first(&steady, "run_id")?;
        let (sq, sm, se) = (
            steady.text("quantity")?,
            steady.num("mean")?,
            steady.num("error")?,
        );
        let (sf, sl) = (steady.num("first_cycle")?, steady.num("last_cycle")?);
        let mut m = Measures::new();
        let mut window = (f64::NAN, f64::NAN);
        for r in 0..sq.len() {
            if STEADY.contains(&sq[r].as_str()) {
                m.insert(sq[r].clone(), (sm[r], se[r]));
                window = (sf[r], sl[r]);
            }
        }
        let in_window = |c: f64| c >= window.0 && c <= window.1;
        // The consolidation's length and the transient check, from the
        // run's per-cycle table.
        let cycles_path = store::DatasetDir(root).point_table("cycles", &run_id);
        if let Some(t) = Tab::load(&cycles_path)? {
            let (c, phi, nmc) = (
                t.num("cycle")?,
                t.num("phi_bulk")?,
                t.num("mc_trials_per_sphere")?,
            );
            let sel: Vec<usize> = (0..c.len()).filter(|&r| in_window(c[r])).collect();
            let vals: Vec<f64> = sel
                .iter()
                .map(|&r| nmc[r])
                .filter(|x| x.is_finite())
                .collect();
            if !vals.is_empty() {
                let b = analysis::block_average(&vals);
                m.insert("mc_trials_per_sphere".into(), (b.mean, b.error));
            }
            // The transient is over if phi's mean over the window's second
            // half is its mean over the first half, within their errors.
            let phis: Vec<f64> = sel
                .iter()
                .map(|&r| phi[r])
                .filter(|x| x.is_finite())
                .collect();
            let (a, b) = phis.split_at(phis.len() / 2);
            if a.len() >= 2 && b.len() >= 2 {
                let (a, b) = (analysis::block_average(a), analysis::block_average(b));
                m.insert(
                    "phi_drift".into(),
                    (b.mean - a.mean, a.error.hypot(b.error)),
                );
            }
        }
        let timings_path = store::DatasetDir(root).point_table("timings", &run_id);
        if let Some(t) = Tab::load(&timings_path)? {
            let c = t.num("cycle")?;
            for (col, name) in [
                ("seconds_total", "seconds_per_cycle"),
                ("seconds_dilation", "seconds_per_cycle_dilation"),
                ("seconds_consolidation", "seconds_per_cycle_consolidation"),
                ("seconds_stabilization", "seconds_per_cycle_stabilization"),
            ] {
                let v = t.num(col)?;
                let mut sel: Vec<f64> = (0..c.len())
                    .filter(|&r| in_window(c[r]) && v[r].is_finite())
                    .map(|r| v[r])
                    .collect();
                m.insert(name.into(), (median(&mut sel), 0.0));
            }
        }
        // Without Monte Carlo, d, e and batch mean nothing.
        let eps = first(&steady, "param_eps")?;
        let key = if first(&steady, "param_monte_carlo")? == "false" {
            (eps, "-".into(), "-".into(), "-".into())
        } else {
            (
                eps,
                first(&steady, "param_d")?,
                first(&steady, "param_e")?,
                first(&steady, "param_batch")?,
            )
        };
        out.entry(key).or_default().push(m);
    }
    Ok(out)
}

/// The mean over seeds of a quantity, its error
/// ([`analysis::mean_over_seeds`]) and the number of seeds.
pub(super) fn over_seeds(runs: &[Measures], q: &str) -> Option<(f64, f64, usize)> {
    let v: Vec<(f64, f64)> = runs.iter().filter_map(|m| m.get(q).copied()).collect();
    analysis::mean_over_seeds(&v).map(|m| (m.mean, m.error, m.count))
}

/// The study's rows: (setting, quantity, mean, error, seeds).
pub(super) type Row = (Setting, String, f64, f64, usize);

/// The value of a quantity at a setting.
pub(super) fn value(rows: &[Row], s: &Setting, q: &str) -> Option<(f64, f64)> {
    rows.iter()
        .find(|r| &r.0 == s && r.1 == q)
        .map(|r| (r.2, r.3))
}
