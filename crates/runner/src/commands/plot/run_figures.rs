//! The figures of one run, from its stored tables only (`cycles.parquet`
//! and `analysis/*.parquet`): never by simulating again. A figure whose
//! table is missing (a pass not run) is skipped with the reason.

use super::figure::{Body, Disc, Figure, Series};
pub(crate) use crate::store::Tab;
use anyhow::{Result, bail};
use std::collections::BTreeMap;
use std::path::Path;

/// The steady summary of a run: quantity -> (mean, error), and the window.
pub(super) struct Steady {
    pub(super) values: BTreeMap<String, (f64, f64)>,
    pub(super) first: f64,
    pub(super) last: f64,
}

impl Steady {
    pub(super) fn load(run: &Path) -> Result<Option<Steady>> {
        let Some(t) = Tab::load(&crate::store::RunDir(run).analysis_table("steady"))? else {
            return Ok(None);
        };
        let (q, m, e) = (t.text("quantity")?, t.num("mean")?, t.num("error")?);
        let (f, l) = (t.num("first_cycle")?, t.num("last_cycle")?);
        let values = q.into_iter().zip(m.into_iter().zip(e)).collect();
        Ok(Some(Steady {
            values,
            first: f.first().copied().unwrap_or(0.0),
            last: l.first().copied().unwrap_or(f64::INFINITY),
        }))
    }

    fn window(&self) -> String {
        format!("cycles {}-{}", self.first, self.last)
    }
}

/// Bin width of the hole-radius distribution (in diameters).
pub const HOLE_RADIUS_BIN: f64 = 0.005;

/// What one run gives: its figures and, for each left out, why.
pub struct RunFigures {
    /// The figures drawn from the run's tables.
    pub figures: Vec<Figure>,
    /// Figures left out: (name, reason).
    pub skipped: Vec<(String, String)>,
}

/// The figures of the run in `run`, titled with `name`.
pub fn run_figures(run: &Path, name: &str) -> Result<RunFigures> {
    let cycles_path = crate::store::RunDir(run).cycles();
    let Some(cycles) = Tab::load(&cycles_path)? else {
        bail!(
            "{}: no cycles.parquet: not a finished run (a run in progress or failed has its cycles in parts/)",
            run.display()
        );
    };
    let mut out = RunFigures {
        figures: Vec::new(),
        skipped: Vec::new(),
    };
    let cx = Context::new(run, name)?;
    cx.time_series(&cycles, &mut out)?;
    cx.pn(&mut out);
    cx.z_t(&mut out)?;
    cx.correlations(&mut out)?;
    cx.hole_radii(&mut out)?;
    cx.volume_profile(&mut out)?;
    cx.surface_width(&mut out)?;
    cx.bed_slice(&mut out)?;
    Ok(out)
}

impl RunFigures {
    /// Records `fig` as skipped because the analysis table `table` is missing.
    fn missing(&mut self, fig: &str, table: &str) {
        self.skipped.push((
            fig.to_string(),
            format!("no analysis/{table}.parquet (run `powder analyze` on the run first)"),
        ));
    }
}

/// What every figure of one run needs: the run, its name, its steady
/// summary, the steady window and the window's name.
struct Context<'a> {
    /// The run's folder.
    run: &'a Path,
    /// The name the titles carry.
    name: &'a str,
    /// The steady summary, if the run has one.
    steady: Option<Steady>,
    /// The steady window (every frame without a steady table).
    window: (f64, f64),
    /// The window's name in titles.
    when: String,
}

impl<'a> Context<'a> {
    /// Loads the steady summary of `run` and derives its window.
    fn new(run: &'a Path, name: &'a str) -> Result<Context<'a>> {
        let steady = Steady::load(run)?;
        // The steady window (every frame without a steady table) and its name.
        let window = steady
            .as_ref()
            .map_or((0.0, f64::INFINITY), |s| (s.first, s.last));
        let when = steady
            .as_ref()
            .map_or("every frame".to_string(), |s| s.window());
        Ok(Context {
            run,
            name,
            steady,
            window,
            when,
        })
    }

    /// The path of the run's analysis table `t`.
    fn analysis(&self, t: &str) -> std::path::PathBuf {
        crate::store::RunDir(self.run).analysis_table(t)
    }

    /// phi(t) and c(t), the paper's Fig. 2 kind, with the steady mean.
    fn time_series(&self, cycles: &Tab, out: &mut RunFigures) -> Result<()> {
        let name = self.name;
        let cycle = cycles.num("cycle")?;
        for (fig, col, label, quantity) in [
            ("phi_t", "phi_bulk", "bulk volume fraction phi", "phi"),
            ("c_t", "coordination_bulk", "bulk mean coordination c", "c"),
        ] {
            let y = cycles.num(col)?;
            let mut series = vec![Series::line(
                "",
                cycle.iter().copied().zip(y.iter().copied()).collect(),
            )];
            if let Some(s) = &self.steady
                && let Some(&(m, e)) = s.values.get(quantity)
            {
                series[0].label = "each cycle".into();
                let name = format!("steady mean {m:.4} +/- {e:.4} ({})", s.window());
                // Not data: the mean drawn over the window, without markers.
                series.push(Series::guide(name, vec![(s.first, m), (s.last, m)]));
            }
            out.figures.push(Figure::chart(
                fig,
                format!("{name}: {label} against cycles"),
                "shake cycle t",
                label,
                series,
            ));
        }
        Ok(())
    }

    /// P(n): the steady fraction of bulk spheres with n contacts.
    fn pn(&self, out: &mut RunFigures) {
        let name = self.name;
        match &self.steady {
            Some(s) => {
                let mut pn: Vec<(f64, f64, f64)> = s
                    .values
                    .iter()
                    .filter_map(|(q, &(m, e))| {
                        let n = q.strip_prefix("P(")?.strip_suffix(')')?.parse().ok()?;
                        Some((n, m, e))
                    })
                    .collect();
                pn.sort_by(|a, b| a.0.total_cmp(&b.0));
                let pts = pn.iter().map(|p| (p.0, p.1)).collect();
                let err = pn.iter().map(|p| p.2).collect();
                out.figures.push(Figure::chart(
                    "pn",
                    format!("{name}: coordination distribution ({})", s.window()),
                    "contacts n",
                    "fraction of bulk spheres P(n)",
                    vec![Series::with_errors("", pts, err)],
                ));
            }
            None => out.missing("pn", "steady"),
        }
    }

    /// z(t), Fig. 6: the contact autocorrelation against the lag.
    fn z_t(&self, out: &mut RunFigures) -> Result<()> {
        let name = self.name;
        match Tab::load(&self.analysis("contacts"))? {
            Some(t) => {
                let pts = t.num("lag")?.into_iter().zip(t.num("z")?).collect();
                out.figures.push(Figure::chart(
                    "z_t",
                    format!("{name}: contacts kept after t cycles"),
                    "lag t (cycles)",
                    "contact autocorrelation z(t)",
                    vec![Series::line("", pts)],
                ));
            }
            None => out.missing("z_t", "contacts"),
        }
        Ok(())
    }

    /// h(r), g(z) (Fig. 8) and H(r), G(z) (Fig. 9).
    fn correlations(&self, out: &mut RunFigures) -> Result<()> {
        for (table, key, figs) in [
            (
                "pairs",
                "distribution",
                [
                    (
                        "h",
                        "h_r",
                        "radial pair correlation h(r)",
                        "horizontal separation r (diameters)",
                    ),
                    (
                        "g",
                        "g_z",
                        "vertical pair correlation g(z)",
                        "vertical separation z (diameters)",
                    ),
                ],
            ),
            (
                "displacement",
                "correlation",
                [
                    (
                        "H",
                        "H_r",
                        "displacement correlation H(r)",
                        "horizontal separation r (diameters)",
                    ),
                    (
                        "G",
                        "G_z",
                        "displacement correlation G(z)",
                        "vertical separation z (diameters)",
                    ),
                ],
            ),
        ] {
            self.correlation_table(table, key, figs, out)?;
        }
        Ok(())
    }

    /// The figures of one correlation table: a curve per value of `key`.
    fn correlation_table(
        &self,
        table: &str,
        key: &str,
        figs: [(&str, &str, &str, &str); 2],
        out: &mut RunFigures,
    ) -> Result<()> {
        let name = self.name;
        match Tab::load(&self.analysis(table))? {
            Some(t) => {
                let (k, x, v) = (t.text(key)?, t.num("separation")?, t.num("value")?);
                for (which, fig, label, x_label) in figs {
                    let pts = (0..k.len())
                        .filter(|&r| k[r] == which)
                        .map(|r| (x[r], v[r]))
                        .collect();
                    out.figures.push(Figure::chart(
                        fig,
                        format!("{name}: {label}"),
                        x_label,
                        label,
                        vec![Series::line("", pts)],
                    ));
                }
            }
            None => {
                for (_, fig, _, _) in figs {
                    out.missing(fig, table);
                }
            }
        }
        Ok(())
    }

    /// The hole-radius distribution (Fig. 10), over the steady frames.
    fn hole_radii(&self, out: &mut RunFigures) -> Result<()> {
        let (name, window, when) = (self.name, self.window, &self.when);
        match Tab::load(&self.analysis("holes"))? {
            Some(t) => {
                let (c, r) = (t.num("cycle")?, t.num("radius")?);
                let radii: Vec<f64> = (0..c.len())
                    .filter(|&k| c[k] >= window.0 && c[k] <= window.1)
                    .map(|k| r[k])
                    .collect();
                let pts = histogram(&radii, HOLE_RADIUS_BIN);
                out.figures.push(Figure::chart(
                    "hole_radii",
                    format!("{name}: hole radii ({when}, {} holes)", radii.len()),
                    "hole radius (diameters)",
                    format!("probability density (bin {HOLE_RADIUS_BIN})"),
                    vec![Series::line("", pts)],
                ));
            }
            None => out.missing("hole_radii", "holes"),
        }
        Ok(())
    }

    /// The steady volume profile with the bulk slab marked (issue: is the
    /// bulk homogeneous?).
    fn volume_profile(&self, out: &mut RunFigures) -> Result<()> {
        match (
            Tab::load(&self.analysis("volume_profile"))?,
            Tab::load(&self.analysis("volume"))?,
        ) {
            (Some(p), Some(v)) => out.figures.push(self.volume_profile_figure(&p, &v)?),
            _ => out.missing("volume_profile", "volume_profile"),
        }
        Ok(())
    }

    /// The volume-profile figure from the `volume_profile` table `p` and
    /// the `volume` table `v`.
    fn volume_profile_figure(&self, p: &Tab, v: &Tab) -> Result<Figure> {
        let (name, window, when) = (self.name, self.window, &self.when);
        let inside = |c: f64| c >= window.0 && c <= window.1;
        let (c, lo, hi, phi) = (
            p.num("cycle")?,
            p.num("z_lo")?,
            p.num("z_hi")?,
            p.num("phi")?,
        );
        let mut layers: BTreeMap<u64, (f64, f64, usize)> = BTreeMap::new();
        for k in 0..c.len() {
            if inside(c[k]) {
                let e = layers
                    .entry(lo[k].to_bits())
                    .or_insert((0.5 * (lo[k] + hi[k]), 0.0, 0));
                e.1 += phi[k];
                e.2 += 1;
            }
        }
        let mut pts: Vec<(f64, f64)> = layers
            .values()
            .map(|&(z, s, n)| (z, s / n as f64))
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (vc, slo, shi) = (v.num("cycle")?, v.num("slab_lo")?, v.num("slab_hi")?);
        let mean = |x: &[f64]| {
            let s: Vec<f64> = (0..vc.len())
                .filter(|&k| inside(vc[k]))
                .map(|k| x[k])
                .collect();
            s.iter().sum::<f64>() / s.len().max(1) as f64
        };
        let slope = self
            .steady
            .as_ref()
            .and_then(|s| s.values.get("phi_slope"))
            .map_or(String::new(), |(m, e)| {
                format!(", slope {m:+.4} +/- {e:.4} per diameter")
            });
        let marks = vec![
            (mean(&slo), format!("bulk slab{slope}")),
            (mean(&shi), String::new()),
        ];
        Ok(Figure {
            name: "volume_profile".into(),
            title: format!("{name}: phi against height"),
            x_label: "height z (diameters)".into(),
            y_label: "volume fraction of the layer".into(),
            body: Body::Chart {
                series: vec![Series::line(format!("mean over {when}"), pts)],
                log_x: false,
                marks,
            },
        })
    }

    /// The surface width over cycles.
    fn surface_width(&self, out: &mut RunFigures) -> Result<()> {
        let name = self.name;
        match Tab::load(&self.analysis("surface"))? {
            Some(t) => {
                let pts = t.num("cycle")?.into_iter().zip(t.num("sigma2")?).collect();
                out.figures.push(Figure::chart(
                    "surface_width",
                    format!("{name}: surface width against cycles"),
                    "shake cycle t",
                    "surface width sigma^2 (diameters^2)",
                    vec![Series::line("", pts)],
                ));
            }
            None => out.missing("surface_width", "surface"),
        }
        Ok(())
    }

    /// The bed cut by y = L/2, spheres and holes as discs (Fig. 11 kind).
    fn bed_slice(&self, out: &mut RunFigures) -> Result<()> {
        match Tab::load(&self.analysis("hole_slice"))? {
            Some(t) => {
                let (c, kind, x, z, r) = (
                    t.num("cycle")?,
                    t.text("kind")?,
                    t.num("x")?,
                    t.num("z")?,
                    t.num("radius")?,
                );
                let last = c.iter().copied().fold(f64::MIN, f64::max);
                let discs: Vec<Disc> = (0..c.len())
                    .filter(|&k| c[k] == last)
                    .map(|k| Disc {
                        x: x[k],
                        z: z[k],
                        radius: r[k],
                        hole: kind[k] == "hole",
                    })
                    .collect();
                let holes = discs.iter().filter(|d| d.hole).count();
                let width = box_length(self.run)?;
                out.figures.push(Figure {
                    name: "bed_slice".into(),
                    title: format!(
                        "cycle {last}, plane y = L/2: {} spheres, {holes} holes",
                        discs.len() - holes
                    ),
                    x_label: "x (diameters)".into(),
                    y_label: "height z (diameters)".into(),
                    body: Body::Slice { width, discs },
                });
            }
            None => out.missing("bed_slice", "hole_slice"),
        }
        Ok(())
    }
}

/// The box length of a run, from its manifest.
fn box_length(run: &Path) -> Result<f64> {
    match crate::commands::run::read_manifest(run)? {
        Some(m) => Ok(m.scene.box_length),
        None => bail!("{}: no manifest.json: not a run folder", run.display()),
    }
}

/// A normalized histogram (a probability density) of `values` in bins of
/// `width` from 0: one point per non-empty bin, at its centre.
pub fn histogram(values: &[f64], width: f64) -> Vec<(f64, f64)> {
    let mut counts: BTreeMap<i64, usize> = BTreeMap::new();
    for &v in values.iter().filter(|v| v.is_finite()) {
        *counts.entry((v / width).floor() as i64).or_insert(0) += 1;
    }
    let total = values.len().max(1) as f64;
    counts
        .into_iter()
        .map(|(b, n)| ((b as f64 + 0.5) * width, n as f64 / (total * width)))
        .collect()
}
