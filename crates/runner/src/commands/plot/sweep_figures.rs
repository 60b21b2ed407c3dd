//! The figures of a sweep's dataset (docs/data-format.md, "Sweeps"), from
//! `points.parquet`, `summary.parquet` and the points' runs: the steady
//! phi and c against the swept parameter with error bars (the paper's Figs.
//! 4 and 5 kind), and the per-run figures with one curve per value of it.
//!
//! The x axis is `eps` when the sweep varies it, else the first parameter
//! it varies (the seed is a replica, never an axis). Each point of phi(x)
//! averages the seeds' steady means; its error bar is that of
//! `analysis::mean_over_seeds`, the rule every report of a mean over seeds
//! takes. Other parameters the sweep varies make one
//! curve per combination of their values.

use super::figure::{Body, Figure, Series};
use super::run_figures::{RunFigures, Tab};
use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// Sums of y and counts per x (keyed by the bits of x), for a mean curve.
type Sums = BTreeMap<u64, (f64, f64, usize)>;

/// Per key of the other varied parameters, per x: the seeds' (mean, error).
type BySeeds<'a> = BTreeMap<&'a str, BTreeMap<u64, (f64, Vec<(f64, f64)>)>>;

/// The columns of `summary.parquet` the steady figures read.
struct Steady {
    run: Vec<String>,
    quantity: Vec<String>,
    mean: Vec<f64>,
    error: Vec<f64>,
}

impl Steady {
    fn of(summary: &Tab) -> Result<Self> {
        Ok(Self {
            run: summary.text("run_id")?,
            quantity: summary.text("quantity")?,
            mean: summary.num("mean")?,
            error: summary.num("error")?,
        })
    }

    /// Each run's (mean, error) of `quantity` (empty if no run has it).
    fn by_run(&self, quantity: &str) -> BTreeMap<&str, (f64, f64)> {
        (0..self.quantity.len())
            .filter(|&k| self.quantity[k] == quantity)
            .map(|k| (self.run[k].as_str(), (self.mean[k], self.error[k])))
            .collect()
    }
}

/// A point of the sweep as the figures need it.
struct Point {
    run_id: String,
    /// The swept parameter's value.
    x: f64,
    /// The other varied parameters, as the legend names them.
    key: String,
}

/// The figures of the dataset under `root`.
pub fn sweep_figures(root: &Path) -> Result<RunFigures> {
    let name = root
        .file_name()
        .map_or("sweep".into(), |n| n.to_string_lossy().to_string());
    let dataset = crate::store::DatasetDir(root);
    let Some(points) = Tab::load(&dataset.points())? else {
        if dataset.sweep_copy().is_file() {
            bail!(
                "{}: no points.parquet yet: the sweep has not finished (give `powder sweep` again to finish it)",
                root.display()
            );
        }
        bail!(
            "{}: no points.parquet: not a sweep's dataset",
            root.display()
        );
    };
    let mut out = RunFigures {
        figures: Vec::new(),
        skipped: Vec::new(),
    };
    let Some((axis_name, pts)) = complete_points(&points)? else {
        out.skipped.push((
            "phi_<axis>".into(),
            "the sweep varies no numeric parameter but the seed".into(),
        ));
        return Ok(out);
    };
    let log_x = {
        let (lo, hi) = pts
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
        lo > 0.0 && hi / lo >= 20.0
    };
    let sweep = Axis {
        dataset,
        name: &name,
        axis_name: &axis_name,
        pts: &pts,
    };
    sweep.steady_figures(log_x, &mut out)?;
    sweep.per_run_figures(&mut out)?;
    out.figures
        .extend(super::size_figures::rise_figures(&sweep.dataset, &name)?);
    Ok(out)
}

/// The steady phi of a sweep over eps against eps (the mean over seeds,
/// with its error): the curve `powder plot --beside` draws beside a run's
/// steps. An error unless the dataset sweeps eps alone (and seeds).
pub(super) fn steady_phi_against_eps(root: &Path) -> Result<Series> {
    let dataset = crate::store::DatasetDir(root);
    let points = Tab::load(&dataset.points())?.with_context(|| {
        format!(
            "--beside {}: not a sweep's dataset (no points.parquet)",
            root.display()
        )
    })?;
    let summary = Tab::load(&dataset.summary())?.with_context(|| {
        format!(
            "--beside {}: no summary.parquet (the sweep did not finish)",
            root.display()
        )
    })?;
    let Some((axis, pts)) = complete_points(&points)? else {
        bail!(
            "--beside {}: the sweep varies no parameter but the seed",
            root.display()
        );
    };
    if axis != "eps" {
        bail!(
            "--beside {}: the sweep's axis is {axis}, not eps",
            root.display()
        );
    }
    let steady = Steady::of(&summary)?;
    let by_run = steady.by_run("phi");
    let mut series = curves(&pts, |p| by_run.get(p.run_id.as_str()).copied());
    if series.len() != 1 {
        bail!(
            "--beside {}: the sweep varies more than eps (curves: {})",
            root.display(),
            series
                .iter()
                .map(|s| s.label.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    let mut s = series.remove(0);
    s.label = format!(
        "steady phi(eps), {} (mean over seeds)",
        root.file_name()
            .map_or("dataset".into(), |n| n.to_string_lossy().into_owned())
    );
    Ok(s)
}

/// The x axis of the sweep (the name of the parameter, without `param_`)
/// and its complete points; `None` if it varies no numeric parameter but
/// the seed.
fn complete_points(points: &Tab) -> Result<Option<(String, Vec<Point>)>> {
    let params: Vec<String> = points
        .columns()
        .into_iter()
        .filter(|c| c.starts_with("param_"))
        .collect();
    let mut values: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for p in &params {
        values.insert(p.clone(), points.display(p)?);
    }
    let varied: Vec<&String> = params
        .iter()
        .filter(|p| *p != "param_seed")
        .filter(|p| {
            let v = &values[*p];
            v.iter().any(|x| x != &v[0])
        })
        .collect();
    let numeric = |p: &str| {
        points
            .num(p)
            .ok()
            .filter(|v| v.iter().all(|x| x.is_finite()))
    };
    let Some(axis) = varied
        .iter()
        .find(|p| p.as_str() == "param_eps")
        .or_else(|| varied.iter().find(|p| numeric(p).is_some()))
        .map(|p| p.to_string())
    else {
        return Ok(None);
    };
    let axis_name = axis.trim_start_matches("param_").to_string();
    let xs = numeric(&axis).expect("the axis is numeric");
    let others: Vec<&String> = varied.iter().copied().filter(|p| **p != axis).collect();
    let (run_ids, status) = (points.text("run_id")?, points.text("status")?);
    let pts: Vec<Point> = (0..points.rows())
        .filter(|&r| status[r] == "complete")
        .map(|r| Point {
            run_id: run_ids[r].clone(),
            x: xs[r],
            key: others
                .iter()
                .map(|p| format!("{} {}", p.trim_start_matches("param_"), values[*p][r]))
                .collect::<Vec<_>>()
                .join(", "),
        })
        .collect();
    Ok(Some((axis_name, pts)))
}

/// A sweep's dataset seen along its x axis: what its figures need.
struct Axis<'a> {
    /// The dataset.
    dataset: crate::store::DatasetDir<'a>,
    /// The name the titles carry.
    name: &'a str,
    /// The swept parameter, without `param_`.
    axis_name: &'a str,
    /// The complete points.
    pts: &'a [Point],
}

impl Axis<'_> {
    /// Steady phi and c against the axis.
    fn steady_figures(&self, log_x: bool, out: &mut RunFigures) -> Result<()> {
        let (name, axis_name, pts) = (self.name, self.axis_name, self.pts);
        match Tab::load(&self.dataset.summary())? {
            Some(summary) => {
                let summary = Steady::of(&summary)?;
                for (quantity, label) in [
                    ("phi", "steady bulk volume fraction phi"),
                    ("c", "steady bulk mean coordination c"),
                    ("bridge_mean_age", "steady mean bridge age (cycles)"),
                    (
                        "pair_mean_age",
                        "steady mean age of mutual-support pairs (cycles)",
                    ),
                    (
                        "bridge_flatness",
                        "steady mean bridge flatness (height over span)",
                    ),
                ] {
                    let by_run = summary.by_run(quantity);
                    if by_run.is_empty() && !matches!(quantity, "phi" | "c") {
                        // Runs without bridges followed (sparse frames).
                        continue;
                    }
                    let series = curves(pts, |p| by_run.get(p.run_id.as_str()).copied());
                    out.figures.push(Figure {
                        name: format!("{quantity}_{axis_name}"),
                        title: format!("{name}: {label} against {axis_name} (mean over seeds)"),
                        x_label: axis_label(axis_name),
                        y_label: label.into(),
                        body: Body::Chart {
                            series,
                            log_x,
                            marks: Vec::new(),
                        },
                    });
                }
            }
            None => out.skipped.push((
                format!("phi_{axis_name}"),
                "no summary.parquet (the sweep did not finish)".into(),
            )),
        }
        if let Some(fig) = self.phi_against_pair_age()? {
            out.figures.push(fig);
        }
        Ok(())
    }

    /// phi against the mean age of mutual-support pairs, a point per value
    /// of the axis (each the mean over seeds, with phi's error bar): does
    /// phi follow the age of the bridges' pairs? None without pair ages.
    fn phi_against_pair_age(&self) -> Result<Option<Figure>> {
        let Some(summary) = Tab::load(&self.dataset.summary())? else {
            return Ok(None);
        };
        let summary = Steady::of(&summary)?;
        let (phi, age) = (summary.by_run("phi"), summary.by_run("pair_mean_age"));
        if age.is_empty() {
            return Ok(None);
        }
        let (phi_curves, age_curves) = (
            curves(self.pts, |p| phi.get(p.run_id.as_str()).copied()),
            curves(self.pts, |p| age.get(p.run_id.as_str()).copied()),
        );
        let series = phi_curves
            .into_iter()
            .zip(age_curves)
            .map(|(phi, age)| {
                // Paired by the axis's value (a point needs both).
                let age_at: BTreeMap<u64, f64> =
                    age.points.iter().map(|a| (a.0.to_bits(), a.1)).collect();
                let errors = phi.errors.clone().unwrap_or_default();
                let mut rows: Vec<(f64, f64, f64)> = phi
                    .points
                    .iter()
                    .zip(errors)
                    .filter_map(|(p, e)| age_at.get(&p.0.to_bits()).map(|a| (*a, p.1, e)))
                    .collect();
                rows.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series::with_errors(
                    phi.label,
                    rows.iter().map(|r| (r.0, r.1)).collect(),
                    rows.iter().map(|r| r.2).collect(),
                )
            })
            .collect();
        Ok(Some(Figure::chart(
            "phi_pair_age",
            format!(
                "{}: steady phi against the mean age of mutual-support pairs, a point per {} (mean over seeds)",
                self.name, self.axis_name
            ),
            "mean age of mutual-support pairs (cycles)",
            "steady bulk volume fraction phi",
            series,
        )))
    }

    /// Per-run figures, a curve per value of the axis (the other varied
    /// parameters at their first value), averaged over the seeds.
    fn per_run_figures(&self, out: &mut RunFigures) -> Result<()> {
        let pts = self.pts;
        let first_key = pts.first().map(|p| p.key.clone()).unwrap_or_default();
        let chosen: Vec<&Point> = pts.iter().filter(|p| p.key == first_key).collect();
        let fixed = if first_key.is_empty() {
            String::new()
        } else {
            format!(", {first_key}")
        };
        for (fig, table, xcol, ycol, filter, x_label, y_label) in [
            (
                "z_t",
                "contacts",
                "lag",
                "z",
                None,
                "lag t (cycles)",
                "contact autocorrelation z(t)",
            ),
            (
                "phi_t",
                "cycles",
                "cycle",
                "phi_bulk",
                None,
                "shake cycle t",
                "bulk volume fraction phi",
            ),
            (
                "h_r",
                "pairs",
                "separation",
                "value",
                Some(("distribution", "h")),
                "horizontal separation r (diameters)",
                "radial pair correlation h(r)",
            ),
            (
                "intruder_z_t",
                "intruder_heights",
                "cycle",
                "z",
                None,
                "shake cycle t",
                "intruder centre height z",
            ),
            (
                "segregation_t",
                "segregation",
                "cycle",
                "index",
                None,
                "shake cycle t",
                "segregation index",
            ),
        ] {
            let figure = PerRun {
                fig,
                table,
                xcol,
                ycol,
                filter,
                x_label,
                y_label,
            };
            self.per_run_figure(&figure, &chosen, &fixed, out)?;
        }
        Ok(())
    }

    /// One per-run figure over the points `chosen` (`fixed` names the other
    /// varied parameters' values), or the reason it is skipped.
    fn per_run_figure(
        &self,
        figure: &PerRun,
        chosen: &[&Point],
        fixed: &str,
        out: &mut RunFigures,
    ) -> Result<()> {
        let (name, axis_name) = (self.name, self.axis_name);
        let PerRun {
            fig,
            table,
            xcol,
            ycol,
            filter,
            x_label,
            y_label,
        } = *figure;
        let mut curves: BTreeMap<u64, (f64, Sums)> = BTreeMap::new();
        let mut any = false;
        for p in chosen {
            let path = crate::store::RunDir(&self.dataset.run(&p.run_id)).table(table);
            let Some(t) = Tab::load(&path)? else { continue };
            any = true;
            let (x, y) = (t.num(xcol)?, t.num(ycol)?);
            let keep: Vec<bool> = match filter {
                Some((col, v)) => t.text(col)?.iter().map(|s| s == v).collect(),
                None => vec![true; x.len()],
            };
            let c = curves
                .entry(p.x.to_bits())
                .or_insert((p.x, BTreeMap::new()));
            for k in 0..x.len() {
                if keep[k] {
                    let e = c.1.entry(x[k].to_bits()).or_insert((x[k], 0.0, 0));
                    e.1 += y[k];
                    e.2 += 1;
                }
            }
        }
        let rows = curves.values().any(|c| !c.1.is_empty());
        if !(any && rows) && matches!(table, "intruder_heights" | "segregation") {
            // Tables of beds with sizes: a sweep of unit spheres has none,
            // and a mixture without intruders has no intruder heights.
            return Ok(());
        }
        if !any {
            out.skipped.push((
                format!("{fig}_by_{axis_name}"),
                format!("no run of the dataset has {table}.parquet"),
            ));
            return Ok(());
        }
        // In increasing order of the axis (keys are the bits of positive
        // floats, which sort as the floats do).
        let series: Vec<Series> = curves
            .into_values()
            .map(|(xv, c)| {
                let mut pts: Vec<(f64, f64)> =
                    c.into_values().map(|(x, s, n)| (x, s / n as f64)).collect();
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Series::line(format!("{axis_name} {xv}"), pts)
            })
            .collect();
        out.figures.push(Figure::chart(
            format!("{fig}_by_{axis_name}"),
            format!("{name}: {y_label}, a curve per {axis_name}{fixed} (mean over seeds)"),
            x_label,
            y_label,
            series,
        ));
        Ok(())
    }
}

/// A per-run figure of a sweep: which table and columns it draws, and its
/// labels.
#[derive(Clone, Copy)]
struct PerRun<'a> {
    /// The figure's name (before `_by_<axis>`).
    fig: &'a str,
    /// The run's table it reads.
    table: &'a str,
    /// The x column.
    xcol: &'a str,
    /// The y column.
    ycol: &'a str,
    /// Only the rows whose column (first) holds the value (second).
    filter: Option<(&'a str, &'a str)>,
    /// The x axis label.
    x_label: &'a str,
    /// The y axis label.
    y_label: &'a str,
}

/// One curve per key: for each x, the mean over the points (seeds) of
/// their values and its error (see the module doc).
fn curves(pts: &[Point], value: impl Fn(&Point) -> Option<(f64, f64)>) -> Vec<Series> {
    let mut by_key: BySeeds = BTreeMap::new();
    for p in pts {
        if let Some(v) = value(p) {
            by_key
                .entry(&p.key)
                .or_default()
                .entry(p.x.to_bits())
                .or_insert((p.x, Vec::new()))
                .1
                .push(v);
        }
    }
    by_key
        .into_iter()
        .map(|(key, at)| {
            let mut rows: Vec<(f64, f64, f64)> = at
                .into_values()
                .map(|(x, v)| {
                    let m = analysis::mean_over_seeds(&v).expect("a point per x");
                    (x, m.mean, m.error)
                })
                .collect();
            rows.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series::with_errors(
                key,
                rows.iter().map(|r| (r.0, r.1)).collect(),
                rows.iter().map(|r| r.2).collect(),
            )
        })
        .collect()
}

/// The axis label of a swept parameter, with its unit.
fn axis_label(p: &str) -> String {
    match p {
        "eps" => "intensity of vibration eps (diameters)".into(),
        "d" => "Monte Carlo step d (diameters)".into(),
        "e" => "Monte Carlo efficiency threshold e".into(),
        "batch" => "Monte Carlo batch (trials)".into(),
        "n" => "spheres N".into(),
        "box" => "box length L (diameters)".into(),
        "cycles" => "cycles".into(),
        other => other.to_string(),
    }
}
