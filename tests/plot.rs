//! `powder plot`: every figure of a run and of a sweep is drawn from its
//! stored tables, is a valid SVG or PNG, carries its axis labels, and plots
//! one point per row of its table (counted here from the tables, read with
//! polars, against the filled circles of the SVG: the figures draw each
//! data point, and nothing else, as a filled circle). And the committed
//! figures in docs/figures/ are what `powder plot` draws from their
//! committed sources.

use polars::prelude::*;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn powder(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .output()
        .expect("powder runs")
}

fn ok(args: &[&str]) -> String {
    let o = powder(args);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        o.status.success(),
        "powder {args:?} failed: {out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

fn read(path: &Path) -> DataFrame {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetReader::new(file).finish().unwrap()
}

fn f64s(df: &DataFrame, name: &str) -> Vec<Option<f64>> {
    let c = df.column(name).unwrap().cast(&DataType::Float64).unwrap();
    let ca = c.f64().unwrap();
    (0..ca.len()).map(|i| ca.get(i)).collect()
}

fn strings(df: &DataFrame, name: &str) -> Vec<String> {
    let ca = df.column(name).unwrap().str().unwrap();
    (0..ca.len())
        .map(|i| ca.get(i).unwrap().to_string())
        .collect()
}

/// Rows of a column with a finite value.
fn finite(df: &DataFrame, name: &str) -> usize {
    f64s(df, name)
        .iter()
        .filter(|v| v.is_some_and(f64::is_finite))
        .count()
}

/// The filled circles of an SVG: one per data point.
fn points(svg: &str) -> usize {
    svg.split("<circle")
        .skip(1)
        .filter(|c| c.contains("stroke=\"none\""))
        .count()
}

/// A small finished and analyzed run: 400 spheres in L = 5, 12 cycles.
fn tiny_run(dir: &Path) -> PathBuf {
    let scene = dir.join("tiny.toml");
    std::fs::write(
        &scene,
        "[system]\nn = 400\nbox = 5.0\nseed = 3\n[initial]\nkind = \"deposit\"\n\
         [[stage]]\nname = \"shake\"\neps = 0.3\ncycles = 12\n",
    )
    .unwrap();
    let run = dir.join("run");
    let out = ok(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    // The table `powder run` prints ends with the pointer to the figures.
    assert!(out.lines().last().unwrap().contains("powder plot"), "{out}");
    ok(&["analyze", run.to_str().unwrap()]);
    run
}

/// An SVG file: well formed at its ends, with each of the texts.
fn check_svg(path: &Path, texts: &[&str]) -> String {
    let s = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        s.starts_with("<svg") && s.trim_end().ends_with("</svg>"),
        "{}",
        path.display()
    );
    assert_eq!(s.matches("<svg").count(), 1);
    for t in texts {
        assert!(s.contains(t), "{} lacks {t:?}", path.display());
    }
    s
}

#[test]
fn every_run_figure_has_its_labels_and_one_point_per_row() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tiny_run(tmp.path());
    let out = ok(&["plot", run.to_str().unwrap()]);
    assert!(out.starts_with("16 figures in"), "{out}");
    let figs = run.join("figures");
    let a = run.join("analysis");
    // Rows with a value: a lag longer than the run has no z, a shallow
    // frame no bulk; the figure has no point for them.
    let non_null = |df: &DataFrame, c: &str| finite(df, c);
    let cycles = read(&run.join("cycles.parquet"));
    let steady = read(&a.join("steady.parquet"));
    let first = f64s(&steady, "first_cycle")[0].unwrap();
    let last = f64s(&steady, "last_cycle")[0].unwrap();
    let steady_q = strings(&steady, "quantity");
    let pairs = read(&a.join("pairs.parquet"));
    let disp = read(&a.join("displacement.parquet"));
    // Rows of one distribution with a value (a bin no pair reached has none).
    let rows_of = |df: &DataFrame, key: &str, v: &str| {
        let value = f64s(df, "value");
        let k = strings(df, key);
        (0..k.len())
            .filter(|&r| k[r] == v && value[r].is_some_and(f64::is_finite))
            .count()
    };
    // The hole-radius figure: one point per non-empty bin of width 0.005
    // over the steady frames.
    let holes = read(&a.join("holes.parquet"));
    let (hc, hr) = (f64s(&holes, "cycle"), f64s(&holes, "radius"));
    let bins: BTreeSet<i64> = (0..hc.len())
        .filter(|&k| (first..=last).contains(&hc[k].unwrap()))
        .map(|k| (hr[k].unwrap() / 0.005).floor() as i64)
        .collect();
    // The volume profile: one point per layer over the steady frames.
    let prof = read(&a.join("volume_profile.parquet"));
    let (pc, pz) = (f64s(&prof, "cycle"), f64s(&prof, "z_lo"));
    let layers: BTreeSet<u64> = (0..pc.len())
        .filter(|&k| (first..=last).contains(&pc[k].unwrap()))
        .map(|k| pz[k].unwrap().to_bits())
        .collect();
    let slice = read(&a.join("hole_slice.parquet"));
    let sc = f64s(&slice, "cycle");
    let last_slice = sc.iter().map(|c| c.unwrap()).fold(f64::MIN, f64::max);
    // The bridges followed through time: over the steady window, the
    // ages seen (and, of those with a span, the flatness), the pairs'
    // ages, and the (linear, size) classes of the bridges.
    let tracks = read(&a.join("bridge_tracks.parquet"));
    let (tc, ta, ts, tf) = (
        f64s(&tracks, "cycle"),
        f64s(&tracks, "age"),
        f64s(&tracks, "size"),
        f64s(&tracks, "flatness"),
    );
    let bools = |c: &str| -> Vec<bool> {
        let ca = tracks.column(c).unwrap().bool().unwrap().clone();
        (0..ca.len()).map(|i| ca.get(i).unwrap()).collect()
    };
    let (known, linear) = (bools("age_known"), bools("linear"));
    let window: Vec<usize> = (0..tc.len()).filter(|&k| tc[k].unwrap() >= first).collect();
    let ages: BTreeSet<u64> = window
        .iter()
        .filter(|&&k| known[k])
        .map(|&k| ta[k].unwrap() as u64)
        .collect();
    let flat_ages: BTreeSet<u64> = window
        .iter()
        .filter(|&&k| known[k] && tf[k].is_some_and(f64::is_finite))
        .map(|&k| ta[k].unwrap() as u64)
        .collect();
    let kinds: BTreeSet<(bool, u64)> = window
        .iter()
        .map(|&k| (linear[k], ts[k].unwrap() as u64))
        .collect();
    let pair_ages = read(&a.join("pair_ages.parquet")).height();
    let expected: Vec<(&str, usize, [&str; 2])> = vec![
        (
            "bridge_age",
            ages.len() + pair_ages,
            ["age (cycles lived)", "fraction"],
        ),
        (
            "bridge_flatness_age",
            flat_ages.len(),
            ["age (cycles lived)", "mean flatness"],
        ),
        (
            "pair_elevation_age",
            pair_ages,
            ["age (cycles lived)", "mean elevation of the pair"],
        ),
        (
            "bridge_sizes",
            kinds.len(),
            ["bridge size (spheres)", "fraction of bridges"],
        ),
        (
            "phi_t",
            non_null(&cycles, "phi_bulk"),
            ["shake cycle t", "bulk volume fraction phi"],
        ),
        (
            "c_t",
            non_null(&cycles, "coordination_bulk"),
            ["shake cycle t", "bulk mean coordination c"],
        ),
        (
            "pn",
            steady_q.iter().filter(|q| q.starts_with("P(")).count(),
            ["contacts n", "fraction of bulk spheres P(n)"],
        ),
        (
            "z_t",
            finite(&read(&a.join("contacts.parquet")), "z"),
            ["lag t (cycles)", "contact autocorrelation z(t)"],
        ),
        (
            "h_r",
            rows_of(&pairs, "distribution", "h"),
            [
                "horizontal separation r (diameters)",
                "radial pair correlation h(r)",
            ],
        ),
        (
            "g_z",
            rows_of(&pairs, "distribution", "g"),
            [
                "vertical separation z (diameters)",
                "vertical pair correlation g(z)",
            ],
        ),
        (
            "H_r",
            rows_of(&disp, "correlation", "H"),
            [
                "horizontal separation r (diameters)",
                "displacement correlation H(r)",
            ],
        ),
        (
            "G_z",
            rows_of(&disp, "correlation", "G"),
            [
                "vertical separation z (diameters)",
                "displacement correlation G(z)",
            ],
        ),
        (
            "hole_radii",
            bins.len(),
            ["hole radius (diameters)", "probability density"],
        ),
        (
            "volume_profile",
            layers.len(),
            ["height z (diameters)", "volume fraction of the layer"],
        ),
        (
            "surface_width",
            non_null(&read(&a.join("surface.parquet")), "sigma2"),
            ["shake cycle t", "surface width sigma^2"],
        ),
        (
            "bed_slice",
            sc.iter().filter(|c| c.unwrap() == last_slice).count(),
            ["x (diameters)", "height z (diameters)"],
        ),
    ];
    for (name, rows, labels) in expected {
        let s = check_svg(&figs.join(format!("{name}.svg")), &labels);
        assert!(rows > 0, "{name}: its table has no rows");
        assert_eq!(
            points(&s),
            rows,
            "{name}: points drawn against rows of its table"
        );
    }
    // The steady mean is a guide on phi(t), named in its legend.
    let s = std::fs::read_to_string(figs.join("phi_t.svg")).unwrap();
    assert!(s.contains("steady mean"), "phi_t has no steady mean");
    // The bulk slab is marked on the profile.
    let s = std::fs::read_to_string(figs.join("volume_profile.svg")).unwrap();
    assert!(s.contains("bulk slab"));
}

#[test]
fn png_figures_are_valid_bitmaps_with_text() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tiny_run(tmp.path());
    let out = tmp.path().join("png");
    ok(&[
        "plot",
        run.to_str().unwrap(),
        "--format",
        "png",
        "--out",
        out.to_str().unwrap(),
    ]);
    for name in ["phi_t", "bed_slice", "h_r"] {
        let f = std::fs::File::open(out.join(format!("{name}.png"))).unwrap();
        let mut reader = png::Decoder::new(std::io::BufReader::new(f))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert!(
            info.width >= 300 && info.height >= 300,
            "{name}: {}x{}",
            info.width,
            info.height
        );
        let px = &buf[..info.buffer_size()];
        // Dark pixels: the axes, the curve and the text drawn from the
        // bundled font (a font that failed to load would leave no text).
        let dark = px.chunks(3).filter(|p| p.iter().all(|&c| c < 80)).count();
        assert!(dark > 2000, "{name}: only {dark} dark pixels");
    }
}

#[test]
fn a_sweep_gives_phi_and_c_against_eps_and_a_curve_per_eps() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path().join("quick");
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../pipelines/sweeps/quick.toml");
    ok(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        root.to_str().unwrap(),
        "--progress",
        "plain",
    ]);
    let out = ok(&["plot", root.to_str().unwrap()]);
    assert!(out.starts_with("9 figures"), "{out}");
    let figs = root.join("figures");
    // Two intensities: two points, each the mean over two seeds, with
    // error bars (lines, not circles).
    for (name, label) in [
        ("phi_eps", "steady bulk volume fraction phi"),
        ("c_eps", "steady bulk mean coordination c"),
        ("bridge_mean_age_eps", "steady mean bridge age (cycles)"),
        (
            "pair_mean_age_eps",
            "steady mean age of mutual-support pairs",
        ),
        ("bridge_flatness_eps", "steady mean bridge flatness"),
    ] {
        let s = check_svg(
            &figs.join(format!("{name}.svg")),
            &["intensity of vibration eps", label],
        );
        assert_eq!(points(&s), 2, "{name}");
    }
    // phi against the pairs' mean age: a point per eps.
    let s = check_svg(
        &figs.join("phi_pair_age.svg"),
        &[
            "mean age of mutual-support pairs (cycles)",
            "steady bulk volume fraction phi",
        ],
    );
    assert_eq!(points(&s), 2, "phi_pair_age");
    // A curve per eps, each as many points as one run's table has rows.
    let points_df = read(&root.join("points.parquet"));
    let run = strings(&points_df, "run_id")[0].clone();
    let run = root.join("runs").join(&run);
    let lags = finite(&read(&run.join("analysis/contacts.parquet")), "z");
    let s = check_svg(
        &figs.join("z_t_by_eps.svg"),
        &["eps 0.1", "eps 0.5", "lag t (cycles)"],
    );
    assert_eq!(points(&s), 2 * lags);
    let cycles = finite(&read(&run.join("cycles.parquet")), "phi_bulk");
    let s = check_svg(&figs.join("phi_t_by_eps.svg"), &["eps 0.1", "eps 0.5"]);
    assert_eq!(points(&s), 2 * cycles);

    // The accuracy report over the same dataset: a setting per eps, each
    // the mean over its two seeds of their steady phi.
    let out = ok(&["report", "accuracy", root.to_str().unwrap()]);
    assert!(out.contains("2 settings"), "{out}");
    let acc = read(&root.join("accuracy.parquet"));
    let summary = read(&root.join("summary.parquet"));
    let (q, m, eps) = (
        strings(&summary, "quantity"),
        f64s(&summary, "mean"),
        f64s(&summary, "param_eps"),
    );
    let (aq, am, ae, seeds) = (
        strings(&acc, "quantity"),
        f64s(&acc, "mean"),
        f64s(&acc, "eps"),
        f64s(&acc, "seeds"),
    );
    for e in [0.1, 0.5] {
        let of_seeds: Vec<f64> = (0..q.len())
            .filter(|&r| q[r] == "phi" && eps[r] == Some(e))
            .map(|r| m[r].unwrap())
            .collect();
        assert_eq!(of_seeds.len(), 2);
        let r = (0..aq.len())
            .find(|&r| aq[r] == "phi" && ae[r] == Some(e))
            .expect("a phi row per eps");
        assert!((am[r].unwrap() - 0.5 * (of_seeds[0] + of_seeds[1])).abs() < 1e-12);
        assert_eq!(seeds[r], Some(2.0));
    }
    check_svg(
        &root.join("figures/accuracy_phi_nmc_eps0.5.svg"),
        &[
            "Monte Carlo trials per sphere per cycle N_MC/N",
            "steady bulk phi",
        ],
    );
}

#[test]
fn the_committed_figures_are_what_powder_plot_draws() {
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/figures");
    let tmp = tempfile::tempdir().unwrap();
    let mut compared = 0;
    for src in ["paper-eps0.5", "paper-intensity"] {
        let out = tmp.path().join(src);
        ok(&[
            "plot",
            docs.join("source").join(src).to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        for e in std::fs::read_dir(&out).unwrap() {
            let p = e.unwrap().path();
            let name = p.file_name().unwrap();
            let committed = std::fs::read(docs.join(name)).unwrap_or_else(|_| {
                panic!("{name:?} is drawn but not committed in docs/figures (run `just figures`)")
            });
            assert!(
                std::fs::read(&p).unwrap() == committed,
                "docs/figures/{name:?} is not what powder plot draws now (run `just figures`)"
            );
            compared += 1;
        }
    }
    assert!(compared >= 4, "only {compared} figures compared");
}

#[test]
fn plot_refuses_what_is_neither_a_run_nor_a_dataset() {
    let tmp = tempfile::tempdir().unwrap();
    let o = powder(&["plot", tmp.path().to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains(tmp.path().to_str().unwrap()) && err.contains("neither a run"),
        "{err}"
    );
    let o = powder(&["plot", tmp.path().join("nothing").to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such folder"));
}

/// A ramp up and down: one point per step on each branch of
/// `phi_eps_steps` (4 up, 3 down), each the mean of phi over its step's
/// steady window; a single-intensity run has no such figure.
#[test]
fn a_ramp_gives_phi_of_each_step_against_its_eps() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("ramp.toml");
    std::fs::write(
        &scene,
        "[system]\nn = 300\nbox = 5.0\nseed = 2\n[[stage]]\nname = \"r\"\neps = [0.1, 0.3, 0.6, 1.0]\nramp = \"up-down\"\ncycles = 3\n",
    )
    .unwrap();
    let run = dir.path().join("ramp");
    ok(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
    ]);
    ok(&["plot", run.to_str().unwrap()]);
    let svg = check_svg(
        &run.join("figures/phi_eps_steps.svg"),
        &["way up", "way down", "eps"],
    );
    assert_eq!(points(&svg), 7, "one point per step");
    let cycles = read(&run.join("cycles.parquet"));
    let stage: Vec<Option<f64>> = f64s(&cycles, "stage");
    assert_eq!(stage.last().unwrap(), &Some(6.0), "seven stages");
    let tiny = tiny_run(dir.path());
    ok(&["plot", tiny.to_str().unwrap()]);
    assert!(!tiny.join("figures/phi_eps_steps.svg").exists());
}
