//! Where everything is in a run folder and in a sweep's dataset
//! (docs/data-format.md): the one home of every file and folder name, so
//! that no command spells a path of its own.

use std::path::{Path, PathBuf};

/// The folder `powder plot` draws into, in a run folder or a dataset.
pub const FIGURES: &str = "figures";

/// Where `powder run` puts the run of that id unless told (`--out`).
pub fn default_run_dir(run_id: &str) -> PathBuf {
    Path::new("data/runs").join(run_id)
}

/// Where `powder sweep` puts the dataset of a sweep of that name.
pub fn default_dataset(name: &str) -> PathBuf {
    Path::new("data/sweeps").join(name)
}

/// Where `powder deposit` writes the deposit of that id.
pub fn default_deposit(run_id: &str) -> PathBuf {
    Path::new("data/deposits").join(format!("{run_id}.parquet"))
}

/// A run folder (`powder run`): its manifest, its tables, its analysis and
/// figures, and while it runs its parts and checkpoint.
#[derive(Debug, Clone, Copy)]
pub struct RunDir<'a>(pub &'a Path);

impl RunDir<'_> {
    /// `manifest.json`: the scene, the program, what is complete.
    pub fn manifest(self) -> PathBuf {
        self.0.join("manifest.json")
    }

    /// `frames.parquet`, `cycles.parquet` or `timings.parquet`: a table of
    /// the run itself (`frames`, `cycles`, `timings`).
    pub fn run_table(self, table: &str) -> PathBuf {
        self.0.join(format!("{table}.parquet"))
    }

    /// `frames.parquet`.
    pub fn frames(self) -> PathBuf {
        self.run_table("frames")
    }

    /// `cycles.parquet`.
    pub fn cycles(self) -> PathBuf {
        self.run_table("cycles")
    }

    /// `timings.parquet`.
    pub fn timings(self) -> PathBuf {
        self.run_table("timings")
    }

    /// `parts/`: each cycle's part of each table, while the run is going.
    pub fn parts(self) -> PathBuf {
        self.0.join("parts")
    }

    /// `parts/<table>-<cycle>.parquet`.
    pub fn part(self, table: &str, cycle: u64) -> PathBuf {
        self.parts().join(format!("{table}-{cycle:06}.parquet"))
    }

    /// `checkpoint.parquet`: the last completed configuration, while the
    /// run is going.
    pub fn checkpoint(self) -> PathBuf {
        self.0.join("checkpoint.parquet")
    }

    /// `analysis/`: the tables of `powder analyze`.
    pub fn analysis(self) -> PathBuf {
        self.0.join("analysis")
    }

    /// `analysis/<table>.parquet`.
    pub fn analysis_table(self, table: &str) -> PathBuf {
        self.analysis().join(format!("{table}.parquet"))
    }

    /// Any per-run table a dataset gathers: the run's own (`cycles`,
    /// `timings`) or an analysis table.
    pub fn table(self, table: &str) -> PathBuf {
        if matches!(table, "cycles" | "timings") {
            self.run_table(table)
        } else {
            self.analysis_table(table)
        }
    }

    /// `figures/`: what `powder plot` draws.
    pub fn figures(self) -> PathBuf {
        self.0.join(FIGURES)
    }

    /// Whether this is a run folder (it has a manifest).
    pub fn is_run(self) -> bool {
        self.manifest().is_file()
    }
}

/// A sweep's dataset (`powder sweep`): its points, summary, tables and
/// runs.
#[derive(Debug, Clone, Copy)]
pub struct DatasetDir<'a>(pub &'a Path);

impl DatasetDir<'_> {
    /// `sweep.toml`: the sweep file, as run.
    pub fn sweep_copy(self) -> PathBuf {
        self.0.join("sweep.toml")
    }

    /// `points.parquet`: one row per point.
    pub fn points(self) -> PathBuf {
        self.0.join("points.parquet")
    }

    /// `summary.parquet`: every point's steady values.
    pub fn summary(self) -> PathBuf {
        self.0.join("summary.parquet")
    }

    /// `runs/`: the points' run folders.
    pub fn runs(self) -> PathBuf {
        self.0.join("runs")
    }

    /// `runs/<run_id>/`, as a run folder.
    pub fn run(self, run_id: &str) -> PathBuf {
        self.runs().join(run_id)
    }

    /// `tables/`: one folder per table.
    pub fn tables(self) -> PathBuf {
        self.0.join("tables")
    }

    /// `tables/<table>/`: every point's file of that table.
    pub fn table(self, table: &str) -> PathBuf {
        self.tables().join(table)
    }

    /// `tables/<table>/<run_id>.parquet`: one point's file of a table.
    pub fn point_table(self, table: &str, run_id: &str) -> PathBuf {
        self.table(table).join(format!("{run_id}.parquet"))
    }

    /// `figures/`.
    pub fn figures(self) -> PathBuf {
        self.0.join(FIGURES)
    }

    /// `<report>.parquet`: the table of a report over the dataset
    /// (`powder report accuracy`: `accuracy.parquet`).
    pub fn report(self, report: &str) -> PathBuf {
        self.0.join(format!("{report}.parquet"))
    }

    /// Whether this looks like a dataset (its points, or the sweep file a
    /// sweep copies first).
    pub fn is_dataset(self) -> bool {
        self.points().is_file() || self.sweep_copy().is_file()
    }
}
