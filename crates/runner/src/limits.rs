//! Sizes refused before any work: a bed whose grid or spheres the machine
//! cannot hold ends with one line saying what it would need, instead of an
//! allocation failure, an abort or the OOM killer halfway through.

use anyhow::{Result, bail};
use shake_sim::Footprint;

/// Bytes of memory this process can count on: the kernel's estimate of
/// what is available without swapping, capped by the cgroup's limit when
/// there is one. `None` where neither can be read (then only the absolute
/// bounds apply).
pub fn available_memory() -> Option<f64> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok();
    let avail = meminfo.as_deref().and_then(|m| {
        m.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
            .map(|kb| kb * 1024.0)
    });
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|s| s.trim().parse::<f64>().ok());
    match (avail, cgroup) {
        (Some(a), Some(c)) => Some(a.min(c)),
        (a, c) => a.or(c),
    }
}

/// The share of the available memory a bed may use: the rest is the
/// system's and other processes'.
const MEMORY_SHARE: f64 = 0.8;

/// The memory a bed, and a read of stored frames, may use: 80 % of what the
/// machine has available, or 8 GiB where that cannot be read.
pub fn memory_budget() -> f64 {
    available_memory().map_or(8.0 * 1024.0 * 1024.0 * 1024.0, |a| MEMORY_SHARE * a)
}

/// Bytes in a human unit.
fn human(bytes: f64) -> String {
    const UNITS: [&str; 6] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB"];
    if !bytes.is_finite() || bytes >= 1024f64.powi(6) {
        return "more than an exbibyte".into();
    }
    let mut v = bytes;
    let mut k = 0;
    while v >= 1024.0 && k + 1 < UNITS.len() {
        v /= 1024.0;
        k += 1;
    }
    format!("{v:.1} {}", UNITS[k])
}

/// Refuses a scene that cannot run here ([`check_bed`] with its sizes, its
/// strongest shaking and whether a stage takes the checkerboard), against
/// this machine's [`available_memory`].
pub fn check_scene(what: &str, scene: &crate::scene::Scene) -> Result<()> {
    let max_eps = scene.stages.iter().map(|s| s.eps).fold(0.0, f64::max);
    let checkerboard = scene
        .stages
        .iter()
        .any(|s| s.mc == shake_sim::consolidate::Scheme::Checkerboard);
    check_bed(
        what,
        scene.n,
        scene.box_length,
        max_eps,
        checkerboard,
        available_memory(),
    )
}

/// Refuses a bed of `n` spheres in a box of side `box_length`, shaken at
/// intensities up to `max_eps` (with the checkerboard's board if
/// `checkerboard`), that cannot run here. `what` names the
/// source of the sizes in the message (for example `scene.toml: system`).
/// `available` is the memory to compare against (see [`available_memory`]);
/// a bed may use up to 80 % of it.
pub fn check_bed(
    what: &str,
    n: usize,
    box_length: f64,
    max_eps: f64,
    checkerboard: bool,
    available: Option<f64>,
) -> Result<()> {
    let mut f = Footprint::of(n, box_length, max_eps);
    if checkerboard {
        f = f.with_checkerboard(n, box_length, max_eps);
    }
    let sizes = format!("n = {n}, box = {}", short(box_length));
    if let Some(avail) = available
        && (f.bytes > MEMORY_SHARE * avail || f.bytes.is_nan())
    {
        bail!(
            "{what}: {sizes}: needs about {} ({} for the two cell grids of {} columns (L x L) \
             x {} layers, {}{} for the spheres), more than 80 % of the {} this machine has \
             available: use a smaller box or fewer spheres, or a machine with more memory",
            human(f.bytes),
            human(2.0 * f.grid.bytes),
            short(f.grid.columns),
            short(f.grid.layers),
            if f.board > 0.0 {
                format!("{} for the checkerboard's board, ", human(f.board))
            } else {
                String::new()
            },
            human(f.bytes - 2.0 * f.grid.bytes - f.board),
            human(avail)
        );
    }
    if !f.grid.codes_fit() {
        bail!(
            "{what}: {sizes}: a cell grid of {} columns (L x L) x {} layers has more cells than \
             it can number (4.3e9): use a smaller box or fewer spheres",
            short(f.grid.columns),
            short(f.grid.layers)
        );
    }
    Ok(())
}

/// A number as a person would write it: plain up to a million, with an
/// exponent beyond (a box of 1e300 is not three hundred digits).
fn short(v: f64) -> String {
    if v.is_finite() && v.abs() < 1e6 {
        format!("{v}")
    } else if v.is_finite() {
        format!("{v:.3e}")
    } else {
        "more than 1e308".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

    #[test]
    fn absurd_boxes_and_sphere_counts_are_refused_with_what_they_need() {
        for (n, l) in [(100, 1e300), (100, 1e5), (4_000_000_000, 8.0)] {
            let e = check_bed("s.toml: system", n, l, 0.5, false, Some(24.0 * GIB))
                .unwrap_err()
                .to_string();
            assert!(
                e.starts_with("s.toml: system: n = ") && !e.contains('\n'),
                "{e}"
            );
        }
        let e = check_bed("s.toml: system", 100, 1e4, 0.5, false, Some(24.0 * GIB))
            .unwrap_err()
            .to_string();
        assert!(e.contains("GiB") && e.contains("available"), "{e}");
        // The checkerboard's board counts, and says so: a bed that fits
        // the serial scheme in 1 GiB does not fit with it.
        check_bed("s", 1_000_000, 221.88, 0.5, false, Some(1.5 * GIB)).unwrap();
        let e = check_bed("s", 1_000_000, 221.88, 0.5, true, Some(1.5 * GIB))
            .unwrap_err()
            .to_string();
        assert!(e.contains("for the checkerboard's board"), "{e}");
    }

    #[test]
    fn beds_that_fit_run() {
        check_bed("s", 1300, 8.0, 100.0, false, Some(GIB)).unwrap();
        // A thin bed in a wide box: a million spheres one layer deep.
        check_bed("s", 1_000_000, 1000.0, 0.5, false, Some(24.0 * GIB)).unwrap();
        // A deep bed in the paper's box.
        check_bed("s", 1_000_000, 8.0, 0.5, false, Some(24.0 * GIB)).unwrap();
        // Without a memory reading only the grid's numbering bounds it.
        check_bed("s", 1300, 8.0, 0.5, false, None).unwrap();
        assert!(check_bed("s", 100, 1e5, 0.5, false, None).is_err());
    }

    #[test]
    fn this_machine_reports_its_memory() {
        // On Linux, where the tests run, /proc/meminfo is always there.
        let m = available_memory().expect("MemAvailable readable");
        assert!(m > 1e8 && m.is_finite(), "{m}");
    }
}
