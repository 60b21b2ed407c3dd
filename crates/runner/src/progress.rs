//! Progress on long work: an indicatif bar on a terminal, plain lines
//! (at most one every few seconds) when stderr is not a terminal.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress reporter for `total` units of work.
pub struct Progress {
    bar: Option<ProgressBar>,
    label: String,
    total: u64,
    last_line: Instant,
    start: Instant,
}

/// How often plain progress lines are printed.
const LINE_EVERY: Duration = Duration::from_secs(5);

impl Progress {
    /// Starts reporting `total` units labelled `label` (e.g. "spheres").
    pub fn new(label: &str, total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(
                    "{spinner} {msg} [{bar:30}] {pos}/{len} {per_sec} eta {eta}",
                )
                .expect("a valid progress template")
                .progress_chars("=> "),
            );
            b.set_message(label.to_string());
            b
        });
        Self {
            bar,
            label: label.into(),
            total,
            last_line: Instant::now(),
            start: Instant::now(),
        }
    }

    /// Reports `done` units finished, with an optional status message.
    pub fn update(&mut self, done: u64, msg: Option<&str>) {
        if let Some(b) = &self.bar {
            b.set_position(done);
            if let Some(m) = msg {
                b.set_message(format!("{} {m}", self.label));
            }
        } else if self.last_line.elapsed() >= LINE_EVERY {
            self.last_line = Instant::now();
            let rate = done as f64 / self.start.elapsed().as_secs_f64().max(1e-9);
            eprintln!(
                "{} {done}/{} ({rate:.1}/s){}",
                self.label,
                self.total,
                msg.map(|m| format!(" {m}")).unwrap_or_default()
            );
        }
    }

    /// Ends the report.
    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}
