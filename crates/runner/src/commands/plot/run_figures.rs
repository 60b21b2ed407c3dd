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

/// What one run gives: its figures and, for each left out, why.
pub struct RunFigures {
    /// The figures drawn from the run's tables.
    pub figures: Vec<Figure>,
    /// Figures left out: (name, reason).
    pub skipped: Vec<(String, String)>,
}

/// The figures of the run in `run`, titled with `name`.
pub fn run_figures(run: &Path, name: &str, beside: Option<Series>) -> Result<RunFigures> {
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
    let from = cx.steady.as_ref().map_or(0.0, |s| s.first);
    out.figures
        .extend(super::size_figures::run_figures(run, name, from)?);
    out.figures
        .extend(super::bridge_figures::run_figures(run, name, from)?);
    out.figures
        .extend(super::wall_figures::run_figures(run, name, from)?);
    out.figures.extend(super::schedule_figures::run_figures(
        run, name, &cycles, beside,
    )?);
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
/// summary and its window's name.
struct Context<'a> {
    /// The run's folder.
    run: &'a Path,
    /// The name the titles carry.
    name: &'a str,
    /// The steady summary, if the run has one.
    steady: Option<Steady>,
    /// The window's name in titles.
    when: String,
}

impl<'a> Context<'a> {
    /// Loads the steady summary of `run` and names its window.
    fn new(run: &'a Path, name: &'a str) -> Result<Context<'a>> {
        let steady = Steady::load(run)?;
        let when = steady
            .as_ref()
            .map_or("every frame".to_string(), |s| s.window());
        Ok(Context {
            run,
            name,
            steady,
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

    /// The steady hole-radius density (Fig. 10), as the steady pass stored it.
    fn hole_radii(&self, out: &mut RunFigures) -> Result<()> {
        let (name, when) = (self.name, &self.when);
        match Tab::load(&self.analysis("hole_radius_density"))? {
            // A bed with sizes has no holes (its pass takes unit spheres).
            Some(t) if t.rows() == 0 => out.skipped.push((
                "hole_radii".into(),
                "no holes: the holes pass takes beds of unit spheres".into(),
            )),
            Some(t) => {
                let pts: Vec<(f64, f64)> = t
                    .num("radius")?
                    .into_iter()
                    .zip(t.num("density")?)
                    .collect();
                let holes = t.num("holes")?.first().copied().unwrap_or(0.0);
                let bin = t.num("bin")?.first().copied().unwrap_or(f64::NAN);
                out.figures.push(Figure::chart(
                    "hole_radii",
                    format!("{name}: hole radii ({when}, {holes} holes)"),
                    "hole radius (diameters)",
                    format!("probability density (bin {bin})"),
                    vec![Series::line("", pts)],
                ));
            }
            None => out.missing("hole_radii", "hole_radius_density"),
        }
        Ok(())
    }

    /// The steady volume profile with the bulk slab marked (is the bulk
    /// homogeneous?), as the steady pass stored it.
    fn volume_profile(&self, out: &mut RunFigures) -> Result<()> {
        let (name, when) = (self.name, &self.when);
        let Some(t) = Tab::load(&self.analysis("steady_profile"))? else {
            out.missing("volume_profile", "steady_profile");
            return Ok(());
        };
        let (lo, hi, phi) = (t.num("z_lo")?, t.num("z_hi")?, t.num("phi")?);
        let pts: Vec<(f64, f64)> = (0..lo.len())
            .map(|k| (0.5 * (lo[k] + hi[k]), phi[k]))
            .collect();
        let first =
            |col: &str| -> Result<f64> { Ok(t.num(col)?.first().copied().unwrap_or(f64::NAN)) };
        let slope = self
            .steady
            .as_ref()
            .and_then(|s| s.values.get("phi_slope"))
            .map_or(String::new(), |(m, e)| {
                format!(", slope {m:+.4} +/- {e:.4} per diameter")
            });
        let marks = vec![
            (first("slab_lo")?, format!("bulk slab{slope}")),
            (first("slab_hi")?, String::new()),
        ];
        out.figures.push(Figure {
            name: "volume_profile".into(),
            title: format!("{name}: phi against height"),
            x_label: "height z (diameters)".into(),
            y_label: "volume fraction of the layer".into(),
            body: Body::Chart {
                series: vec![Series::line(format!("mean over {when}"), pts)],
                log_x: false,
                marks,
            },
        });
        Ok(())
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
            // A bed with sizes has no holes pass: its slice from the frames.
            None => match super::size_figures::slice_of_frames(self.run)? {
                Some(fig) if !self.unit_spheres()? => out.figures.push(fig),
                _ => out.missing("bed_slice", "hole_slice"),
            },
        }
        Ok(())
    }

    /// Whether the run's bed is of unit spheres (its manifest's scene).
    fn unit_spheres(&self) -> Result<bool> {
        Ok(crate::commands::run::read_manifest(self.run)?.is_none_or(|m| m.scene.sizes.is_unit()))
    }
}

/// The box length of a run, from its manifest.
fn box_length(run: &Path) -> Result<f64> {
    match crate::commands::run::read_manifest(run)? {
        Some(m) => Ok(m.scene.box_length),
        None => bail!("{}: no manifest.json: not a run folder", run.display()),
    }
}
