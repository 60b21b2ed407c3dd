//! A figure as data ([`Figure`]) and its drawing with plotters, as SVG or
//! PNG: the only place that knows plotters. The figures of a run or a
//! sweep are built from stored tables elsewhere (`run_figures`,
//! `sweep_figures`) and never touch a backend.
//!
//! Every data point is drawn as one filled circle (error bars and legend
//! marks are lines), and every disc of a bed picture is one filled circle,
//! so a figure's SVG holds as many filled circles as it has points: the
//! tests count them against the rows of the table.

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::register_font as register_font_plotters;
use std::sync::OnceLock;

/// The bundled font (DejaVu Sans, assets/DejaVuSans-LICENSE.txt): text is
/// laid out and drawn from it, so no system font or fontconfig is needed.
const FONT: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

/// The family the figures ask for, registered to [`FONT`].
const FAMILY: &str = "sans-serif";

/// One curve of a chart: points in order of x, an optional error bar (one
/// standard error) per point.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// The legend's text (empty: no legend entry).
    pub label: String,
    /// The points (x, y).
    pub points: Vec<(f64, f64)>,
    /// One half-width per point, when the data have errors.
    pub errors: Option<Vec<f64>>,
    /// Whether consecutive points are joined by a line.
    pub joined: bool,
    /// Whether each point is drawn as a marker: data are, guides (a mean
    /// drawn across a window) are not, and are not counted as points.
    pub dots: bool,
}

impl Series {
    /// A joined curve without error bars.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            errors: None,
            joined: true,
            dots: true,
        }
    }

    /// A line without markers that is not data (a mean across a window).
    pub fn guide(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            dots: false,
            ..Self::line(label, points)
        }
    }

    /// A joined curve with an error bar per point.
    pub fn with_errors(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        errors: Vec<f64>,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            errors: Some(errors),
            joined: true,
            dots: true,
        }
    }
}

/// A sphere or a hole cut by a vertical plane, in the plane's (x, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Horizontal position in the plane.
    pub x: f64,
    /// Height.
    pub z: f64,
    /// Radius of the cut.
    pub radius: f64,
    /// A hole (true) or a sphere.
    pub hole: bool,
}

/// What a figure shows.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// Curves on x-y axes, with optional vertical marks (x, label).
    Chart {
        /// The curves.
        series: Vec<Series>,
        /// A logarithmic x axis.
        log_x: bool,
        /// Vertical lines marking values of x, with their legend text.
        marks: Vec<(f64, String)>,
    },
    /// A picture of a vertical slice of the bed, to scale.
    Slice {
        /// The box length (the slice's width).
        width: f64,
        /// The discs.
        discs: Vec<Disc>,
    },
}

/// One figure: a file stem, a title, axis labels and what it shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// The file name without extension, e.g. `phi_t`.
    pub name: String,
    /// The caption at the top.
    pub title: String,
    /// The x axis's label, with its unit.
    pub x_label: String,
    /// The y axis's label, with its unit.
    pub y_label: String,
    /// What it shows.
    pub body: Body,
}

impl Figure {
    /// A chart with a linear x axis and no marks.
    pub fn chart(
        name: impl Into<String>,
        title: String,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Self {
            name: name.into(),
            title,
            x_label: x_label.into(),
            y_label: y_label.into(),
            body: Body::Chart {
                series,
                log_x: false,
                marks: Vec::new(),
            },
        }
    }
}

/// The output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Scalable vector graphics (text as text).
    Svg,
    /// A bitmap (text drawn from the bundled font).
    Png,
}

impl Format {
    /// The file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Svg => "svg",
            Format::Png => "png",
        }
    }
}

/// Distinct colours for up to eight curves, then again.
const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The colour of curve `k` of `n`: the eight distinct colours, or for more
/// curves (a curve per value of a swept parameter) a gradient from dark
/// blue to yellow (viridis's ends and middle), in the curves' order.
fn colour(k: usize, n: usize) -> RGBColor {
    if n <= COLOURS.len() {
        return COLOURS[k % COLOURS.len()];
    }
    const STOPS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = k as f64 / (n - 1) as f64 * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let f = t - i as f64;
    let mix = |a: f64, b: f64| (a + (b - a) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

fn register_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| register_font_plotters(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the bundled font cannot be read"))
    }
}

/// The pixel size of a figure.
fn size(fig: &Figure) -> (u32, u32) {
    match &fig.body {
        Body::Chart { .. } => (800, 560),
        Body::Slice { width, discs } => {
            // To scale: a fixed number of pixels per diameter, the height
            // from the highest disc.
            let top = discs.iter().map(|d| d.z + d.radius).fold(1.0, f64::max);
            let per = PIXELS_PER_DIAMETER;
            // (The casts saturate; a tampered table's heights make a size
            // that `render` refuses, never an overflow.)
            let w = ((width * per) as u32).saturating_add(140);
            let h = ((top * per) as u32).saturating_add(120);
            (w, h)
        }
    }
}

/// The caption's font size: 22 pixels, smaller for a title that would not
/// fit the figure's width (about 0.55 of the size per character).
fn caption_size(title: &str, width: impl Into<f64>) -> f64 {
    let fit = 0.9 * width.into() / (0.55 * title.chars().count().max(1) as f64);
    fit.clamp(11.0, 22.0)
}

/// The largest PNG picture drawn, in bytes of pixels: the bed slice of a
/// 1e6-sphere bed (L = 222, depth 30) takes some 50 MiB.
const MAX_PNG_BYTES: u64 = 1 << 30;

/// Scale of the bed picture.
const PIXELS_PER_DIAMETER: f64 = 48.0;

/// Draws `fig` in `format`: the file's bytes.
pub fn render(fig: &Figure, format: Format) -> Result<Vec<u8>> {
    register_font()?;
    let (w, h) = size(fig);
    match format {
        Format::Svg => {
            let mut s = String::new();
            {
                let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
                draw(&root, fig).map_err(|e| anyhow!("{}: {e}", fig.name))?;
                root.present().map_err(|e| anyhow!("{}: {e}", fig.name))?;
            }
            Ok(s.into_bytes())
        }
        Format::Png => {
            let bytes = u64::from(w) * u64::from(h) * 3;
            if bytes > MAX_PNG_BYTES {
                bail!(
                    "{}: a picture of {w} x {h} pixels is too large for a PNG (at most {} MiB); its data reach too far (say --format svg)",
                    fig.name,
                    MAX_PNG_BYTES >> 20
                );
            }
            let mut buf = vec![0u8; bytes as usize];
            {
                let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
                draw(&root, fig).map_err(|e| anyhow!("{}: {e}", fig.name))?;
                root.present().map_err(|e| anyhow!("{}: {e}", fig.name))?;
            }
            let mut out = Vec::new();
            {
                let mut enc = png::Encoder::new(&mut out, w, h);
                enc.set_color(png::ColorType::Rgb);
                enc.set_depth(png::BitDepth::Eight);
                let mut wr = enc.write_header()?;
                wr.write_image_data(&buf)?;
            }
            Ok(out)
        }
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &Figure) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    match &fig.body {
        Body::Chart {
            series,
            log_x,
            marks,
        } => {
            let (xr, yr) = ranges(series, marks, *log_x);
            // Whole-number data (cycles, contact counts) get whole ticks.
            let whole = |x: f64| !x.is_finite() || x.fract() == 0.0;
            let integer = !*log_x
                && series.iter().all(|s| s.points.iter().all(|p| whole(p.0)))
                && marks.iter().all(|m| whole(m.0));
            let ticks = super::ticks::ticks(xr.0, xr.1, *log_x, integer, 10);
            let corner = legend_corner(series, xr, yr, *log_x);
            if *log_x {
                let x = (xr.0..xr.1).log_scale().with_key_points(ticks);
                chart(root, fig, series, marks, x, yr, corner)
            } else {
                let x = super::ticks::Ticked((xr.0..xr.1).with_key_points(ticks));
                chart(root, fig, series, marks, x, yr, corner)
            }
        }
        Body::Slice { width, discs } => slice(root, fig, *width, discs),
    }
}

/// The corner of the plot the legend covers: the upper right unless more
/// data points lie there than in another corner (the third of the width
/// and the quarter of the height at that corner, in the axes' scales).
fn legend_corner(
    series: &[Series],
    x: (f64, f64),
    y: (f64, f64),
    log_x: bool,
) -> SeriesLabelPosition {
    let fx = |v: f64| {
        if log_x {
            (v.ln() - x.0.ln()) / (x.1.ln() - x.0.ln())
        } else {
            (v - x.0) / (x.1 - x.0)
        }
    };
    let fy = |v: f64| (v - y.0) / (y.1 - y.0);
    let corners = [
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let count = |right: bool, upper: bool| {
        series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(px, py)| px.is_finite() && py.is_finite())
            .filter(|(px, py)| {
                let (u, v) = (fx(*px), fy(*py));
                (if right { u > 2.0 / 3.0 } else { u < 1.0 / 3.0 })
                    && (if upper { v > 0.75 } else { v < 0.25 })
            })
            .count()
    };
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (corner, right, upper) in corners {
        let n = count(right, upper);
        if n < best.1 {
            best = (corner, n);
        }
    }
    best.0
}

/// The ranges of the axes: the data's, with a margin, error bars included;
/// a degenerate range is widened so that the axes can be drawn.
fn ranges(series: &[Series], marks: &[(f64, String)], log_x: bool) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for s in series {
        for (k, &(x, y)) in s.points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) || (log_x && x <= 0.0) {
                continue;
            }
            let e = s.errors.as_ref().map_or(0.0, |e| e[k].max(0.0));
            (x0, x1) = (x0.min(x), x1.max(x));
            (y0, y1) = (y0.min(y - e), y1.max(y + e));
        }
    }
    for (x, _) in marks {
        (x0, x1) = (x0.min(*x), x1.max(*x));
    }
    if x0 > x1 {
        (x0, x1) = (if log_x { 0.1 } else { 0.0 }, 1.0);
    }
    if y0 > y1 {
        (y0, y1) = (0.0, 1.0);
    }
    let widen = |a: f64, b: f64| {
        if b - a <= 1e-12 * a.abs().max(1.0) {
            let h = 0.05 * a.abs().max(1e-3);
            (a - h, b + h)
        } else {
            (a, b)
        }
    };
    let (x0, x1) = widen(x0, x1);
    let (y0, y1) = widen(y0, y1);
    let pad = 0.05 * (y1 - y0);
    let x = if log_x {
        (x0 / 1.3, x1 * 1.3)
    } else {
        let p = 0.02 * (x1 - x0);
        (x0 - p, x1 + p)
    };
    (x, (y0 - pad, y1 + pad))
}

fn chart<DB: DrawingBackend, X>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    series: &[Series],
    marks: &[(f64, String)],
    x_range: X,
    y: (f64, f64),
    corner: SeriesLabelPosition,
) -> DrawResult<DB>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut c = ChartBuilder::on(root)
        .caption(&fig.title, (FAMILY, caption_size(&fig.title, 800)))
        .margin(16)
        // Room for the half of the last tick's label past the axis's end.
        .margin_right(36)
        .x_label_area_size(52)
        .y_label_area_size(76)
        .build_cartesian_2d(x_range, y.0..y.1)?;
    c.configure_mesh()
        .x_desc(&fig.x_label)
        .x_label_formatter(&|v| super::ticks::label(*v))
        .y_label_formatter(&|v| super::ticks::label(*v))
        .y_desc(&fig.y_label)
        .label_style((FAMILY, 15))
        .axis_desc_style((FAMILY, 17))
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    let mut legend = false;
    for (k, s) in series.iter().enumerate() {
        let colour = colour(k, series.len());
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        if let Some(err) = &s.errors {
            for (&(x, yv), &e) in s.points.iter().zip(err) {
                if e > 0.0 && x.is_finite() && yv.is_finite() {
                    c.draw_series(std::iter::once(PathElement::new(
                        vec![(x, yv - e), (x, yv + e)],
                        colour.stroke_width(1),
                    )))?;
                }
            }
        }
        if s.joined && pts.len() > 1 {
            c.draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                colour.stroke_width(2),
            )))?;
        }
        let shown = if s.dots { &pts[..] } else { &[] };
        let dots = c.draw_series(shown.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
        if !s.label.is_empty() {
            legend = true;
            dots.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
            });
        }
    }
    for (x, label) in marks {
        let grey = RGBColor(110, 110, 110);
        let line = c.draw_series(std::iter::once(PathElement::new(
            vec![(*x, y.0), (*x, y.1)],
            grey.stroke_width(1),
        )))?;
        if !label.is_empty() {
            legend = true;
            line.label(label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], grey.stroke_width(1))
            });
        }
    }
    if legend {
        c.configure_series_labels()
            .label_font((FAMILY, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .position(corner)
            .draw()?;
    }
    Ok(())
}

fn slice<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    width: f64,
    discs: &[Disc],
) -> DrawResult<DB> {
    let top = discs.iter().map(|d| d.z + d.radius).fold(1.0, f64::max);
    let mut c = ChartBuilder::on(root)
        .caption(
            &fig.title,
            (
                FAMILY,
                caption_size(&fig.title, width * PIXELS_PER_DIAMETER + 140.0),
            ),
        )
        .margin(10)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..width, 0.0..top)?;
    c.configure_mesh()
        .x_desc(&fig.x_label)
        .x_label_formatter(&|v| super::ticks::label(*v))
        .y_label_formatter(&|v| super::ticks::label(*v))
        .y_desc(&fig.y_label)
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .disable_mesh()
        .draw()?;
    // Pixels per unit length, from the plotting area (the axes are to
    // scale: the picture's size follows the bed's).
    let area = c.plotting_area().dim_in_pixel();
    let per = area.0 as f64 / width;
    let sphere = RGBColor(150, 160, 175);
    let hole = RGBColor(214, 39, 40);
    // A pixel less than the radius leaves a gap between touching spheres.
    c.draw_series(discs.iter().map(|d| {
        let r = ((d.radius * per) - 1.0).max(1.0) as u32;
        let colour = if d.hole { hole } else { sphere };
        Circle::new((d.x, d.z), r, colour.filled())
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests;
