//! Scene files (TOML in `pipelines/`): read as raw tables (`raw`), then
//! validated by the rules of `rules` into a resolved [`Scene`] whose errors
//! name the file, the key and the allowed range. docs/scenes.md documents
//! every key; a test holds it to [`accepted_keys`].
//!
//! ```toml
//! [system]
//! n = 1300        # spheres
//! box = 8.0       # repeat length L in x and y (>= 3)
//! seed = 1
//!
//! [initial]
//! kind = "deposit"          # or "file", with path = "..." and optional cycle = K
//!
//! [[stage]]
//! name = "shake"
//! eps = 0.05                # intensity, > 0
//! cycles = 150
//! d = 0.01                  # Monte Carlo step
//! e = 0.01                  # Monte Carlo efficiency threshold, in (0, 1)
//! batch = 1300              # trials per batch (default: N, one sweep)
//! lateral = true            # lateral shifts in the dilation
//! monte_carlo = true        # the consolidation phase
//! stabilization = "passes"  # or "queue": the reading of the stabilization
//!                           # rule (docs/model.md section 5.3)
//! mc = "serial"             # or "checkerboard": the consolidation on every
//!                           # core, by domains (needs box >= 4; docs/scale.md);
//!                           # or "floored": the serial chain from fewer draws
//!                           # (docs/model.md section 5.2)
//!
//! [output]
//! store_every = 1           # store every k-th cycle's configuration
//!                           # (default 1 up to n = 20000, 10 above)
//! store_pairs = true        # with store_every > 1, also the cycle before
//!                           # each stored one (default), so that z(1) and
//!                           # the displacements have their pairs
//! ```

mod choices;
mod container;
mod raw;
mod rules;
mod schedule;
mod sizes;

pub use container::{BoxWalls, ContainerSpec};
pub use raw::accepted_keys;
pub use rules::{MAX_BATCH_SWEEPS, MIN_STEP};
pub use sizes::{DistributionSpec, IntruderSpec, SizeSpec};

use anyhow::{Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Beds up to this many spheres store every cycle by default; larger ones
/// every [`LARGE_BED_STORE_EVERY`]-th. A frame costs about 40 bytes a
/// sphere on disk and some 100 in memory when analysed: 150 frames of
/// 1e5 spheres are 0.6 GB on disk, of 1e6 six; at 2e4 and above a cycle
/// of the paper's setting takes ten seconds or more (docs/scale.md), so
/// the frames the default keeps are still many an hour.
pub const STORE_ALL_UP_TO: usize = 20_000;

/// The default `store_every` of beds above [`STORE_ALL_UP_TO`] spheres.
pub const LARGE_BED_STORE_EVERY: u64 = 10;

/// Runs of more cycles than this store, by default, about
/// [`LONG_RUN_FRAMES`] configurations (and the cycle before each), however
/// long they are: 10^4 cycles of the paper's bed would otherwise take 0.5
/// GB; the per-cycle rows are kept for every cycle.
pub const LONG_RUN_CYCLES: u64 = 2000;

/// The configurations a long run stores by default, pairs aside: 500
/// frames and their pairs of the paper's bed take some 50 MB.
pub const LONG_RUN_FRAMES: u64 = 500;

/// Where the first configuration comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Initial {
    /// A sequential deposit of the system's spheres with its seed.
    Deposit,
    /// A stored frame file; the frame of `cycle`, or the last one.
    File {
        /// The frame file.
        path: PathBuf,
        /// Which stored cycle to start from (default: the last).
        cycle: Option<u64>,
    },
}

/// One shaking stage, resolved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stage {
    /// Name, for tables.
    pub name: String,
    /// Intensity eps.
    pub eps: f64,
    /// Number of cycles.
    pub cycles: u64,
    /// Monte Carlo step d.
    pub d: f64,
    /// Monte Carlo threshold e.
    pub e: f64,
    /// Trials per batch.
    pub batch: u64,
    /// Lateral shifts on.
    pub lateral: bool,
    /// Monte Carlo consolidation on.
    pub monte_carlo: bool,
    /// The reading of the stabilization rule. A manifest written before
    /// the rule was a choice holds none and ran the queue.
    #[serde(default = "choices::queue", with = "choices::named")]
    pub stabilization: shake_sim::StabilizationRule,
    /// How the consolidation makes its trials. Left out of the manifest
    /// (and so of a sweep point's id) when serial, the default, so that the
    /// runs of scenes written before the choice keep their ids.
    #[serde(
        default,
        skip_serializing_if = "choices::is_serial",
        with = "choices::named"
    )]
    pub mc: shake_sim::consolidate::Scheme,
}

/// A validated scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// The scene's name (its file stem).
    pub name: String,
    /// Number of spheres.
    pub n: usize,
    /// Box repeat length L.
    pub box_length: f64,
    /// Seed.
    pub seed: u64,
    /// The spheres' sizes (left out of the manifest for unit spheres, so
    /// that runs of scenes without sizes keep their manifests and ids).
    #[serde(default, skip_serializing_if = "SizeSpec::is_unit")]
    pub sizes: SizeSpec,
    /// The side walls (left out of the manifest for the periodic bed, so
    /// that its runs keep their manifests and ids). With walls, `box_length`
    /// is the period of the box the container sits in.
    #[serde(default, skip_serializing_if = "ContainerSpec::is_periodic")]
    pub container: ContainerSpec,
    /// The first configuration.
    pub initial: Initial,
    /// The shaking stages, in order.
    pub stages: Vec<Stage>,
    /// Store every k-th cycle (the last cycle is always stored).
    pub store_every: u64,
    /// With `store_every` > 1, also store the cycle before each stored
    /// one (false when every cycle is stored; left out of the manifest
    /// then, so that earlier runs keep their manifests).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub store_pairs: bool,
}

impl Scene {
    /// Whether the configuration after `cycle` is stored: the initial one,
    /// every `store_every`-th and the last (`total`), and with
    /// `store_pairs` the one before each of those.
    pub fn stores(&self, cycle: u64, total: u64) -> bool {
        let k = self.store_every;
        let kept = |c: u64| c.is_multiple_of(k) || c == total;
        kept(cycle) || (self.store_pairs && kept(cycle + 1))
    }

    /// Total cycles over all stages.
    pub fn total_cycles(&self) -> u64 {
        self.stages.iter().map(|s| s.cycles).sum()
    }

    /// Re-checks what [`parse`] guarantees, for a scene read back from
    /// elsewhere (a run's manifest), by the same rules: the error names the
    /// field as the manifest spells it and gives its allowed range.
    pub fn check(&self) -> std::result::Result<(), String> {
        let refused = |key: &str, v: &dyn std::fmt::Display, why: rules::Refusal| {
            format!("{key} = {v}: {why}")
        };
        rules::n(self.n as i128).map_err(|w| refused("n", &self.n, w))?;
        rules::box_length(self.box_length)
            .map_err(|w| refused("box_length", &self.box_length, w))?;
        self.sizes.check(self.n, self.box_length)?;
        if !self.container.is_periodic() {
            let built = self
                .container
                .build(self.sizes.sizes().range().1, self.box_length)?;
            if built.period() != self.box_length {
                return Err(format!(
                    "box_length = {}: the container's box is {}",
                    self.box_length,
                    built.period()
                ));
            }
        }
        if self.stages.is_empty() {
            return Err("stages: a scene needs at least one stage".into());
        }
        for (k, st) in self.stages.iter().enumerate() {
            let key = |field: &str| format!("stages[{k}].{field}");
            rules::eps(st.eps).map_err(|w| refused(&key("eps"), &st.eps, w))?;
            rules::cycles(st.cycles.into()).map_err(|w| refused(&key("cycles"), &st.cycles, w))?;
            rules::d(st.d).map_err(|w| refused(&key("d"), &format!("{:?}", st.d), w))?;
            rules::e(st.e).map_err(|w| refused(&key("e"), &st.e, w))?;
            rules::batch(st.batch.into(), self.n)
                .map_err(|w| refused(&key("batch"), &st.batch, w))?;
            rules::scheme(st.mc, self.box_length)
                .and_then(|mc| rules::scheme_for_sizes(mc, &self.sizes))
                .and_then(|mc| rules::scheme_for_container(mc, &self.container))
                .map_err(|w| refused(&key("mc"), &format!("{:?}", st.mc.name()), w))?;
        }
        rules::total_cycles(self.stages.iter().map(|s| s.cycles))
            .map_err(|w| format!("stages: {w}"))?;
        rules::store_every(self.store_every.into())
            .map_err(|w| refused("store_every", &self.store_every, w))?;
        Ok(())
    }

    /// The run's stages and cycle streams as shake-sim shakes them (which
    /// also says which stage a cycle belongs to).
    pub fn schedule(&self) -> shake_sim::Schedule {
        shake_sim::Schedule {
            seed: self.seed,
            stages: self
                .stages
                .iter()
                .map(|s| shake_sim::schedule::Stage {
                    params: shake_sim::StageParams {
                        eps: s.eps,
                        d: s.d,
                        e: s.e,
                        batch: Some(s.batch),
                        lateral: s.lateral,
                        monte_carlo: s.monte_carlo,
                        scheme: s.mc,
                        stabilization: s.stabilization,
                    },
                    cycles: s.cycles,
                })
                .collect(),
        }
    }
}

/// Reads and validates a scene file.
pub fn load(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow!("{}: cannot read ({e})", path.display()))?;
    parse(&text, path)
}

/// Parses and validates scene text; `path` names it in errors and gives the
/// scene its name.
pub fn parse(text: &str, path: &Path) -> Result<Scene> {
    let f = path.display();
    let raw = raw::read(text, path)?;
    let refused = |key: &str, v: &dyn std::fmt::Display, why: rules::Refusal| {
        anyhow!("{f}: {key} = {v}: {why}")
    };
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let s = &raw.system;
    let n = rules::n(s.n.into()).map_err(|w| refused("system.n", &s.n, w))?;
    let seed = s.seed.unwrap_or(1);
    let seed = rules::seed(seed.into()).map_err(|w| refused("system.seed", &seed, w))?;
    let sizes = sizes::spec_of(s).map_err(|e| anyhow!("{f}: {e}"))?;
    let container = container::spec_of(&s.container).map_err(|e| anyhow!("{f}: {e}"))?;
    // A container sets its own box, twice its width and a margin, unless
    // it is periodic in y (walls in x only), whose period is system.box.
    let largest = sizes.sizes().range().1;
    let box_length = match (container.takes_box(), s.box_length) {
        (true, Some(l)) => {
            let l = rules::box_length(l).map_err(|w| refused("system.box", &l, w))?;
            container
                .build(largest, l)
                .map_err(|e| anyhow!("{f}: {e}"))?;
            l
        }
        (true, None) => bail!(
            "{f}: system.box is required: the repeat length L of the periodic bed (in y, with walls in x only)"
        ),
        (false, Some(l)) => bail!(
            "{f}: system.box = {l}: a container sets its own periodic box (its width and a margin); leave system.box out"
        ),
        (false, None) => container
            .build(largest, 0.0)
            .map_err(|e| anyhow!("{f}: {e}"))?
            .period(),
    };
    sizes
        .check(n, box_length)
        .map_err(|e| anyhow!("{f}: {e}"))?;
    let initial = initial(raw.initial).map_err(|e| anyhow!("{f}: {e}"))?;
    let raw_stages = raw.stage.unwrap_or_default();
    if raw_stages.is_empty() {
        bail!("{f}: no [[stage]]: a scene needs at least one shaking stage");
    }
    let stages = raw_stages
        .into_iter()
        .enumerate()
        .map(|(k, r)| stage(k, r, n, box_length).map_err(|e| anyhow!("{f}: {e}")))
        .collect::<Result<Vec<Vec<Stage>>>>()?
        .into_iter()
        .flatten()
        .collect::<Vec<Stage>>();
    rules::total_cycles(stages.iter().map(|s| s.cycles))
        .map_err(|w| anyhow!("{f}: stage[].cycles: {w}"))?;
    let (store_every, store_pairs) = raw
        .output
        .map_or((None, None), |o| (o.store_every, o.store_pairs));
    let total: u64 = stages.iter().map(|s| s.cycles).sum();
    let default_every = if n > STORE_ALL_UP_TO {
        LARGE_BED_STORE_EVERY as i64
    } else if total > LONG_RUN_CYCLES {
        total.div_ceil(LONG_RUN_FRAMES) as i64
    } else {
        1
    };
    let store_every = store_every.unwrap_or(default_every);
    let store_every = rules::store_every(store_every.into())
        .map_err(|w| refused("output.store_every", &store_every, w))?;
    for (k, st) in stages.iter().enumerate() {
        rules::scheme_for_sizes(st.mc, &sizes)
            .and_then(|mc| rules::scheme_for_container(mc, &container))
            .map_err(|w| refused(&format!("stage[{k}].mc"), &format!("{:?}", st.mc.name()), w))?;
    }
    Ok(Scene {
        name,
        n,
        box_length,
        seed,
        sizes,
        container,
        initial,
        stages,
        store_every,
        store_pairs: store_every > 1 && store_pairs.unwrap_or(true),
    })
}

/// The first configuration of a scene's `[initial]` (a deposit when absent).
fn initial(raw: Option<raw::RawInitial>) -> std::result::Result<Initial, String> {
    let Some(i) = raw else {
        return Ok(Initial::Deposit);
    };
    match i.kind.as_str() {
        "deposit" if i.path.is_some() || i.cycle.is_some() => {
            Err("initial.path and initial.cycle go with kind = \"file\"".into())
        }
        "deposit" => Ok(Initial::Deposit),
        "file" => {
            let path = i
                .path
                .ok_or("initial.path is required with kind = \"file\"")?;
            let cycle = match i.cycle {
                Some(c) if c < 0 => return Err(format!("initial.cycle = {c}: must be >= 0")),
                c => c.map(|c| c as u64),
            };
            Ok(Initial::File {
                path: PathBuf::from(path),
                cycle,
            })
        }
        k => Err(format!(
            "initial.kind = \"{k}\": must be \"deposit\" or \"file\""
        )),
    }
}

/// The `k`-th `[[stage]]` of a scene of `n` spheres in a box of
/// `box_length`, its defaults filled in: one stage, or one per step of its
/// eps schedule (`schedule`).
fn stage(
    k: usize,
    r: raw::RawStage,
    n: usize,
    box_length: f64,
) -> std::result::Result<Vec<Stage>, String> {
    let key = |field: &str| format!("stage[{k}].{field}");
    let refused = |field: &str, v: &dyn std::fmt::Display, why: rules::Refusal| {
        format!("{} = {v}: {why}", key(field))
    };
    let steps = schedule::steps(&r.eps, r.ramp.as_deref(), &format!("stage[{k}]"))?;
    let cycles = rules::cycles(r.cycles.into()).map_err(|w| refused("cycles", &r.cycles, w))?;
    let d = r.d.unwrap_or(0.01);
    let d = rules::d(d).map_err(|w| refused("d", &format!("{d:?}"), w))?;
    let e = r.e.unwrap_or(0.01);
    let e = rules::e(e).map_err(|w| refused("e", &e, w))?;
    let batch = r.batch.unwrap_or(n as i64);
    let batch = rules::batch(batch.into(), n).map_err(|w| refused("batch", &batch, w))?;
    let stabilization = match r.stabilization.as_deref() {
        None => shake_sim::StabilizationRule::Passes,
        Some(name) => choices::by_name(name).ok_or_else(|| {
            choices::not_a_choice::<shake_sim::StabilizationRule>(&key("stabilization"), name)
        })?,
    };
    let mc = match r.mc.as_deref() {
        None => shake_sim::consolidate::Scheme::Serial,
        Some(name) => choices::by_name(name).ok_or_else(|| {
            choices::not_a_choice::<shake_sim::consolidate::Scheme>(&key("mc"), name)
        })?,
    };
    let mc =
        rules::scheme(mc, box_length).map_err(|w| refused("mc", &format!("{:?}", mc.name()), w))?;
    let name = r.name.unwrap_or_else(|| format!("stage{k}"));
    Ok(steps
        .into_iter()
        .map(|(step, eps)| Stage {
            name: format!("{name}{step}"),
            eps,
            cycles,
            d,
            e,
            batch,
            lateral: r.lateral.unwrap_or(true),
            monte_carlo: r.monte_carlo.unwrap_or(true),
            stabilization,
            mc,
        })
        .collect())
}

#[cfg(test)]
mod tests;
