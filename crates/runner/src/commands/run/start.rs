//! Where a run starts: the rows of a run found complete, the checkpoint of
//! a killed run, or the initial configuration of a new one; and the parts
//! a resumed run keeps.

use super::cycles::*;
use super::folder::*;
use crate::progress::Progress;
use crate::scene::{Initial, Scene};
use crate::store;
use anyhow::{Context, Result, anyhow, bail};
use packing_core::Packing;
use packing_core::check::check_packing;
use shake_sim::{CycleReport, DepositParams, deposit_in};
use std::path::Path;

/// The rows of the run in `dir` if it is complete already (after checking
/// it is the same scene's), else `None`.
pub(super) fn complete_rows(
    scene: &Scene,
    dir: &Path,
    total: u64,
    show_progress: bool,
) -> Result<Option<Vec<CycleRow>>> {
    if let Some(m) = read_manifest(dir)? {
        if m.scene != *scene {
            bail!(
                "{}: holds run {:?} of a different scene; give another --out, or remove the folder",
                dir.display(),
                m.run_id
            );
        }
        if m.status == RunStatus::Complete && show_progress {
            eprintln!(
                "{}: run already complete ({} cycles); nothing to do",
                dir.display(),
                m.cycles_done
            );
        }
        if m.status == RunStatus::Complete {
            remove_leftovers(dir)?;
            let path = store::RunDir(dir).cycles();
            let rows = read_cycle_rows(&path)?;
            check_cycle_rows(&path, &rows, scene, total)?;
            return Ok(Some(rows));
        }
    }
    Ok(None)
}

impl Manifest {
    /// The manifest of run `run_id` of `scene` (`total` cycles) as it
    /// starts: running, no cycle done.
    pub(super) fn running(run_id: &str, scene: &Scene, total: u64) -> Manifest {
        Manifest {
            schema_version: store::SCHEMA_VERSION,
            program: store::program(),
            run_id: run_id.to_string(),
            status: RunStatus::Running,
            cycles_done: 0,
            total_cycles: total,
            scene: scene.clone(),
        }
    }
}

/// The cycle and configuration a killed run resumes from: its checkpoint,
/// checked against the scene.
pub(super) fn resume_from_checkpoint(
    checkpoint: &Path,
    scene: &Scene,
    total: u64,
    dir: &Path,
) -> Result<(u64, Packing)> {
    let st = store::read_frames(checkpoint)?;
    let (_, c, p) = st
        .frames
        .into_iter()
        .last()
        .expect("read_frames never returns no frames");
    let ck = checkpoint.display();
    if c > total {
        bail!("{ck}: holds cycle {c}, but the scene has {total} cycles");
    }
    if p.len() != scene.n || p.bbox.length() != scene.box_length {
        bail!(
            "{ck}: {} spheres in L = {}, but the scene has n = {} and box = {}",
            p.len(),
            p.bbox.length(),
            scene.n,
            scene.box_length
        );
    }
    // The run checked it when it wrote it: a checkpoint that fails now
    // was not written by this run.
    refuse_unless_settled(checkpoint, c, &p, "it cannot resume the run")?;
    eprintln!("{}: resuming after cycle {c} of {total}", dir.display());
    Ok((c, p))
}

/// What a run writes with: its scene, id, folder, checkpoint, cycles and
/// the metadata of each kind of table.
pub(super) struct RunFiles<'a> {
    /// The resolved scene.
    pub(super) scene: &'a Scene,
    /// The run id.
    pub(super) run_id: &'a str,
    /// The run folder.
    pub(super) dir: &'a Path,
    /// The checkpoint file.
    pub(super) checkpoint: &'a Path,
    /// The cycles the scene asks for.
    pub(super) total: u64,
    /// The metadata of a table of the given kind.
    pub(super) md: &'a dyn Fn(&str) -> Vec<(String, String)>,
}

impl RunFiles<'_> {
    /// Starts a new run: its initial configuration, written as cycle 0
    /// (frame, cycle row, checkpoint and manifest).
    pub(super) fn fresh_start(
        &self,
        manifest: &Manifest,
        show_progress: bool,
    ) -> Result<(u64, Packing)> {
        let (scene, run_id, dir, md) = (self.scene, self.run_id, self.dir, self.md);
        let p = initial_packing(scene, show_progress)?;
        let row = measure(0, 0, f64::NAN, &p, None);
        let frame = store::frame_batch(run_id, 0, &p);
        write_part(dir, "frames", 0, frame.clone(), &md("frames"))?;
        let cb = cycles_batch(run_id, scene.n, &[row]);
        write_part(dir, "cycles", 0, cb, &md("cycles"))?;
        write_checkpoint(self.checkpoint, frame, &md("frames"))?;
        write_manifest(dir, manifest, false)?;
        Ok((0, p))
    }

    /// Writes cycle `cyc` done: its parts (the frame if the scene stores
    /// it, the row, the timings), the checkpoint, and the manifest.
    pub(super) fn write_cycle(
        &self,
        cyc: u64,
        packing: &Packing,
        row: &CycleRow,
        report: &CycleReport,
        manifest: &mut Manifest,
    ) -> Result<()> {
        let (scene, run_id, dir, md) = (self.scene, self.run_id, self.dir, self.md);
        let frame = store::frame_batch(run_id, cyc, packing);
        if scene.stores(cyc, self.total) {
            write_part(dir, "frames", cyc, frame.clone(), &md("frames"))?;
        }
        let cb = cycles_batch(run_id, scene.n, std::slice::from_ref(row));
        write_part(dir, "cycles", cyc, cb, &md("cycles"))?;
        let tb = timings_batch(run_id, cyc, report);
        write_part(dir, "timings", cyc, tb, &md("timings"))?;
        write_checkpoint(self.checkpoint, frame, &md("frames"))?;
        manifest.cycles_done = cyc;
        write_manifest(dir, manifest, false)
    }
}

/// Removes the parts beyond the checkpoint's cycle `start`: they belong to
/// a cycle that did not complete.
pub(super) fn discard_parts_beyond(dir: &Path, start: u64) -> Result<()> {
    for table in ["frames", "cycles", "timings"] {
        for c in part_cycles(dir, table)? {
            if c > start {
                let p = part(dir, table, c);
                std::fs::remove_file(&p)
                    .with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
    }
    Ok(())
}

/// The cycle rows of the parts already written, each checked.
pub(super) fn read_part_rows(dir: &Path, scene: &Scene, total: u64) -> Result<Vec<CycleRow>> {
    let mut rows = Vec::new();
    for c in part_cycles(dir, "cycles")? {
        let path = part(dir, "cycles", c);
        let read = read_cycle_rows(&path)?;
        check_cycle_rows(&path, &read, scene, total)?;
        // A cycle's part holds that cycle's row and no other.
        if read.len() != 1 || read[0].cycle != c {
            bail!(
                "{}: holds the rows of cycles {:?}; the part of cycle {c} holds its row alone",
                path.display(),
                read.iter().map(|r| r.cycle).collect::<Vec<_>>()
            );
        }
        rows.extend(read);
    }
    Ok(rows)
}

/// The first configuration of a run.
pub(super) fn initial_packing(scene: &Scene, show_progress: bool) -> Result<Packing> {
    match &scene.initial {
        Initial::Deposit => {
            let params = DepositParams {
                n: scene.n,
                box_length: scene.box_length,
                seed: scene.seed,
            };
            let mut bar = show_progress.then(|| Progress::new("deposit", scene.n as u64));
            let p = deposit_in(
                &params,
                &scene.sizes.sizes(),
                &scene.container.kind(scene.box_length),
                |k| {
                    if let Some(b) = &mut bar {
                        b.update(k as u64, None)
                    }
                },
            )
            .context("initial deposit failed")?;
            if let Some(b) = bar {
                b.finish();
            }
            Ok(p)
        }
        Initial::File { path, cycle } => {
            // The reader names the file; the key says where it came from.
            let st = store::read_frames(path).map_err(|e| anyhow!("initial.path: {e:#}"))?;
            let (_, c, p) = match cycle {
                Some(c) => st.frames.into_iter().find(|f| f.1 == *c).ok_or_else(|| {
                    anyhow!(
                        "{}: has no frame of cycle {c} (initial.cycle)",
                        path.display()
                    )
                })?,
                None => st
                    .frames
                    .into_iter()
                    .last()
                    .expect("read_frames never returns no frames"),
            };
            if p.len() != scene.n {
                bail!(
                    "{}: cycle {c} has {} spheres but system.n = {}",
                    path.display(),
                    p.len(),
                    scene.n
                );
            }
            if p.bbox.length() != scene.box_length {
                bail!(
                    "{}: box length {} differs from system.box = {}",
                    path.display(),
                    p.bbox.length(),
                    scene.box_length
                );
            }
            // The scene's container holds the file's spheres: one outside
            // it is refused below, as an overlap is.
            let mut p = p;
            if p.container.kind() != scene.container.kind(scene.box_length) {
                if p.container.is_walled() {
                    bail!(
                        "{}: its container {:?} differs from the scene's system.container",
                        path.display(),
                        p.container.kind()
                    );
                }
                p.container = packing_core::Container::in_period(
                    scene.container.kind(scene.box_length),
                    scene.box_length,
                    2.0 * p.largest_radius(),
                )
                .map_err(|e| anyhow!("{}: system.container: {e}", path.display()))?;
            }
            refuse_unless_settled(path, c, &p, "it cannot start a run")?;
            Ok(p)
        }
    }
}

/// Refuses a configuration read as input that overlaps or is not stable,
/// naming the first spheres at fault. A run never stabilizes an input
/// itself: the shake cycle assumes a settled bed, and a scene has no key
/// that asks for it (docs/data-format.md).
pub(super) fn refuse_unless_settled(path: &Path, cycle: u64, p: &Packing, why: &str) -> Result<()> {
    let rep = check_packing(p);
    if rep.is_ok() {
        return Ok(());
    }
    let mut faults: Vec<String> = rep.overlaps.iter().take(3).map(|o| o.to_string()).collect();
    faults.extend(
        rep.outside
            .iter()
            .take(3)
            .map(|(i, d)| format!("sphere {i} lies {d:.2e} outside the container")),
    );
    faults.extend(
        rep.unstable
            .iter()
            .take(3)
            .map(|(i, k)| format!("sphere {i} is not stable ({k} contacts)")),
    );
    faults.extend(
        rep.non_finite
            .iter()
            .take(3)
            .map(|i| format!("sphere {i} has a non-finite position")),
    );
    bail!(
        "{}: cycle {cycle}: {} overlaps, {} unstable spheres ({}); {why}",
        path.display(),
        rep.overlaps.len(),
        rep.unstable.len(),
        faults.join(", ")
    )
}

/// Refuses cycle rows (of `path`) that the scene cannot have made: a stage
/// it does not have, or a cycle beyond its last, which a tampered or
/// foreign file could hold and the summary would index with.
pub(super) fn check_cycle_rows(
    path: &Path,
    rows: &[CycleRow],
    scene: &Scene,
    total: u64,
) -> Result<()> {
    if let Some(r) = rows
        .iter()
        .find(|r| r.stage as usize >= scene.stages.len() || r.cycle > total)
    {
        bail!(
            "{}: row of cycle {} (stage {}): the scene has {} stages and {total} cycles",
            path.display(),
            r.cycle,
            r.stage,
            scene.stages.len()
        );
    }
    Ok(())
}
