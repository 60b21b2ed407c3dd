//! Scene files (TOML in `pipelines/`): parsed into a raw form, then validated
//! into a resolved [`Scene`] whose errors name the file, the key and the
//! allowed range.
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

use anyhow::{Result, anyhow, bail};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    system: RawSystem,
    initial: Option<RawInitial>,
    stage: Option<Vec<RawStage>>,
    output: Option<RawOutput>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSystem {
    n: i64,
    #[serde(rename = "box")]
    box_length: f64,
    seed: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    kind: String,
    path: Option<String>,
    cycle: Option<i64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStage {
    name: Option<String>,
    eps: f64,
    cycles: i64,
    d: Option<f64>,
    e: Option<f64>,
    batch: Option<i64>,
    lateral: Option<bool>,
    monte_carlo: Option<bool>,
    stabilization: Option<String>,
    mc: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    store_every: Option<i64>,
    store_pairs: Option<bool>,
}

/// Beds up to this many spheres store every cycle by default; larger ones
/// every [`LARGE_BED_STORE_EVERY`]-th. A frame costs about 40 bytes a
/// sphere on disk and some 100 in memory when analysed: 150 frames of
/// 1e5 spheres are 0.6 GB on disk, of 1e6 six; at 2e4 and above a cycle
/// of the paper's setting takes ten seconds or more (docs/scale.md), so
/// the frames the default keeps are still many an hour.
pub const STORE_ALL_UP_TO: usize = 20_000;

/// The default `store_every` of beds above [`STORE_ALL_UP_TO`] spheres.
pub const LARGE_BED_STORE_EVERY: u64 = 10;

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
    #[serde(default = "queue", with = "named")]
    pub stabilization: shake_sim::StabilizationRule,
    /// How the consolidation makes its trials. Left out of the manifest
    /// (and so of a sweep point's id) when serial, the default, so that the
    /// runs of scenes written before the choice keep their ids.
    #[serde(default, skip_serializing_if = "is_serial", with = "named")]
    pub mc: shake_sim::consolidate::Scheme,
}

fn is_serial(s: &shake_sim::consolidate::Scheme) -> bool {
    *s == shake_sim::consolidate::Scheme::Serial
}

fn queue() -> shake_sim::StabilizationRule {
    shake_sim::StabilizationRule::Queue
}

/// A stage choice that scenes and manifests spell by name: the
/// stabilization rule and the consolidation scheme.
trait Named: Copy + 'static {
    /// The stage key it is given by.
    const KEY: &'static str;
    /// Every choice, in the order the errors list them.
    const ALL: &'static [Self];
    /// The choice's name, as scenes spell it.
    fn name(self) -> &'static str;
}

impl Named for shake_sim::StabilizationRule {
    const KEY: &'static str = "stabilization";
    const ALL: &'static [Self] = &[Self::Passes, Self::Queue];
    fn name(self) -> &'static str {
        self.name()
    }
}

impl Named for shake_sim::consolidate::Scheme {
    const KEY: &'static str = "mc";
    const ALL: &'static [Self] = &[Self::Serial, Self::Checkerboard, Self::Floored];
    fn name(self) -> &'static str {
        self.name()
    }
}

/// The choice of that name.
fn by_name<T: Named>(name: &str) -> Option<T> {
    T::ALL.iter().copied().find(|c| c.name() == name)
}

/// The error of a name that is none of the choices, for `key`.
fn not_a_choice<T: Named>(key: &str, name: &str) -> String {
    let names: Vec<String> = T::ALL.iter().map(|c| format!("{:?}", c.name())).collect();
    format!("{key} = {name:?}: must be {}", names.join(" or "))
}

/// A [`Named`] choice in manifests, by its name.
mod named {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<T: super::Named, S: Serializer>(c: &T, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(c.name())
    }

    pub fn deserialize<'de, T: super::Named, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        let name = String::deserialize(d)?;
        super::by_name(&name)
            .ok_or_else(|| serde::de::Error::custom(super::not_a_choice::<T>(T::KEY, &name)))
    }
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
    /// elsewhere (a run's manifest): the error names the field and its
    /// allowed range.
    pub fn check(&self) -> std::result::Result<(), String> {
        if self.n < 1 || self.n > u32::MAX as usize {
            return Err(format!("n = {}: must be from 1 to {}", self.n, u32::MAX));
        }
        if !(self.box_length.is_finite() && self.box_length >= 3.0) {
            return Err(format!("box_length = {}: must be >= 3", self.box_length));
        }
        if self.stages.is_empty() {
            return Err("stages: a scene needs at least one stage".into());
        }
        for (k, st) in self.stages.iter().enumerate() {
            let bad = |field: &str, v: &dyn std::fmt::Display, range: &str| {
                Err(format!("stages[{k}].{field} = {v}: must be {range}"))
            };
            if !(st.eps.is_finite() && st.eps > 0.0 && st.eps <= 100.0) {
                return bad("eps", &st.eps, "in (0, 100]");
            }
            if st.cycles < 1 {
                return bad("cycles", &st.cycles, ">= 1");
            }
            if !(MIN_STEP..=1.0).contains(&st.d) {
                return bad(
                    "d",
                    &format!("{:?}", st.d),
                    &format!("in [{MIN_STEP:e}, 1]"),
                );
            }
            if !(st.e > 0.0 && st.e < 1.0) {
                return bad("e", &st.e, "in (0, 1)");
            }
            let most = (self.n as u64).saturating_mul(MAX_BATCH_SWEEPS as u64);
            if !(1..=most).contains(&st.batch) {
                return bad("batch", &st.batch, &format!("from 1 to {most}"));
            }
            if st.mc == shake_sim::consolidate::Scheme::Checkerboard
                && self.box_length < shake_sim::checkerboard::MIN_BOX
            {
                return bad(
                    "mc",
                    &"\"checkerboard\"",
                    &format!("serial in a box below {}", shake_sim::checkerboard::MIN_BOX),
                );
            }
        }
        if self.checked_total_cycles().is_none() {
            return Err("stages: the cycles add up past 2^64".into());
        }
        if self.store_every < 1 {
            return Err(format!("store_every = {}: must be >= 1", self.store_every));
        }
        Ok(())
    }

    /// Total cycles over all stages, or None past `u64::MAX`.
    fn checked_total_cycles(&self) -> Option<u64> {
        self.stages
            .iter()
            .try_fold(0u64, |t, s| t.checked_add(s.cycles))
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

/// The 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// The shortest Monte Carlo step a stage takes: a millionth of a diameter.
/// Far shorter steps are lost in the rounding of the coordinates (1e-13 at
/// a coordinate of 1000), so every downward trial would be accepted and
/// the acceptance never fall below e.
pub const MIN_STEP: f64 = 1e-6;

/// The longest batch, in sweeps (N trials): a whole consolidation of the
/// paper's takes some 4,000 sweeps (docs/accuracy.md), so a batch longer
/// than this is a typing error, and one near `i64::MAX` would never end.
pub const MAX_BATCH_SWEEPS: i64 = 10_000;

/// The key a TOML error at byte `offset` of `text` is about, as the scene
/// names keys (`system.n`, `stage[1].eps`): the key of the line it falls
/// on, under the last table header above it. None when the line holds no
/// `key =` (an error in the syntax itself).
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |k| k + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    // Only a bare or dotted key on its own line: inside an inline table
    // (`system = { n = ... }`) or past a quoted key the line does not say
    // which key it is, and no key is better than a wrong one.
    let bare = |k: &str| {
        !k.is_empty()
            && k.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
    };
    if !bare(key) || line[..line.len().min(offset - line_start)].contains('{') {
        return None;
    }
    let mut table = String::new();
    let mut stages = 0usize;
    for l in text[..line_start].lines().map(str::trim) {
        if let Some(h) = l.strip_prefix("[[").and_then(|h| h.split("]]").next()) {
            let h = h.trim().trim_matches('"');
            if h == "stage" {
                stages += 1;
                table = format!("stage[{}]", stages - 1);
            } else {
                table = h.to_string();
            }
        } else if let Some(h) = l.strip_prefix('[').and_then(|h| h.split(']').next()) {
            table = h.trim().trim_matches('"').to_string();
        }
    }
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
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
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let at = e
            .span()
            .map(|s| format!(" (line {})", line_of(text, s.start)))
            .unwrap_or_default();
        let key = e
            .span()
            .and_then(|s| key_at(text, s.start))
            .map(|k| format!("{k}: "))
            .unwrap_or_default();
        anyhow!(
            "{f}: {key}{}{at}",
            crate::store::one_line(e.message().trim())
        )
    })?;
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".into());
    let s = &raw.system;
    if s.n < 1 || s.n > u32::MAX as i64 {
        bail!(
            "{f}: system.n = {}: must be a whole number from 1 to {}",
            s.n,
            u32::MAX
        );
    }
    if !(s.box_length.is_finite() && s.box_length >= 3.0) {
        bail!(
            "{f}: system.box = {}: must be a number >= 3 (below 3 a sphere can touch two images of another)",
            s.box_length
        );
    }
    let seed = s.seed.unwrap_or(1);
    if seed < 0 {
        bail!("{f}: system.seed = {seed}: must be >= 0");
    }
    let n = s.n as usize;
    let initial = match raw.initial {
        None => Initial::Deposit,
        Some(i) => match i.kind.as_str() {
            "deposit" => {
                if i.path.is_some() || i.cycle.is_some() {
                    bail!("{f}: initial.path and initial.cycle go with kind = \"file\"");
                }
                Initial::Deposit
            }
            "file" => {
                let p = i
                    .path
                    .ok_or_else(|| anyhow!("{f}: initial.path is required with kind = \"file\""))?;
                let cycle = match i.cycle {
                    Some(c) if c < 0 => bail!("{f}: initial.cycle = {c}: must be >= 0"),
                    c => c.map(|c| c as u64),
                };
                Initial::File {
                    path: PathBuf::from(p),
                    cycle,
                }
            }
            k => bail!("{f}: initial.kind = \"{k}\": must be \"deposit\" or \"file\""),
        },
    };
    let raw_stages = raw.stage.unwrap_or_default();
    if raw_stages.is_empty() {
        bail!("{f}: no [[stage]]: a scene needs at least one shaking stage");
    }
    let mut stages = Vec::new();
    for (k, r) in raw_stages.into_iter().enumerate() {
        let key = |field: &str| format!("{f}: stage[{k}].{field}");
        if !(r.eps.is_finite() && r.eps > 0.0 && r.eps <= 100.0) {
            bail!("{} = {}: must be a number in (0, 100]", key("eps"), r.eps);
        }
        if r.cycles < 1 {
            bail!(
                "{} = {}: must be a whole number >= 1",
                key("cycles"),
                r.cycles
            );
        }
        let d = r.d.unwrap_or(0.01);
        if !(d.is_finite() && (MIN_STEP..=1.0).contains(&d)) {
            bail!(
                "{} = {d:?}: must be a number in [{MIN_STEP:e}, 1] (shorter steps vanish in the coordinates' rounding, and the consolidation would never stop)",
                key("d")
            );
        }
        let e = r.e.unwrap_or(0.01);
        if !(e.is_finite() && e > 0.0 && e < 1.0) {
            bail!("{} = {e}: must be a number in (0, 1)", key("e"));
        }
        let batch = r.batch.unwrap_or(n as i64);
        let most = (n as i64).saturating_mul(MAX_BATCH_SWEEPS);
        if !(1..=most).contains(&batch) {
            bail!(
                "{} = {batch}: must be a whole number from 1 to {MAX_BATCH_SWEEPS} n = {most} (a batch is the trials between two looks at the acceptance)",
                key("batch")
            );
        }
        let stabilization = match r.stabilization.as_deref() {
            None => shake_sim::StabilizationRule::Passes,
            Some(name) => by_name(name).ok_or_else(|| {
                anyhow!(not_a_choice::<shake_sim::StabilizationRule>(
                    &key("stabilization"),
                    name
                ))
            })?,
        };
        let mc = match r.mc.as_deref() {
            None => shake_sim::consolidate::Scheme::Serial,
            Some(name) => by_name(name).ok_or_else(|| {
                anyhow!(not_a_choice::<shake_sim::consolidate::Scheme>(
                    &key("mc"),
                    name
                ))
            })?,
        };
        if mc == shake_sim::consolidate::Scheme::Checkerboard
            && s.box_length < shake_sim::checkerboard::MIN_BOX
        {
            bail!(
                "{} = \"checkerboard\": needs system.box >= {} (two domains of width 2 a side), not {}",
                key("mc"),
                shake_sim::checkerboard::MIN_BOX,
                s.box_length
            );
        }
        stages.push(Stage {
            name: r.name.unwrap_or_else(|| format!("stage{k}")),
            eps: r.eps,
            cycles: r.cycles as u64,
            d,
            e,
            batch: batch as u64,
            lateral: r.lateral.unwrap_or(true),
            monte_carlo: r.monte_carlo.unwrap_or(true),
            stabilization,
            mc,
        });
    }
    if stages
        .iter()
        .try_fold(0u64, |t, s| t.checked_add(s.cycles))
        .is_none()
    {
        bail!("{f}: stage[].cycles: the stages' cycles add up past 2^64");
    }
    let (store_every, store_pairs) = raw
        .output
        .map_or((None, None), |o| (o.store_every, o.store_pairs));
    let default_every = if n > STORE_ALL_UP_TO {
        LARGE_BED_STORE_EVERY as i64
    } else {
        1
    };
    let store_every = store_every.unwrap_or(default_every);
    if store_every < 1 {
        bail!("{f}: output.store_every = {store_every}: must be a whole number >= 1");
    }
    let store_pairs = store_every > 1 && store_pairs.unwrap_or(true);
    Ok(Scene {
        name,
        n,
        box_length: s.box_length,
        seed: seed as u64,
        initial,
        stages,
        store_every: store_every as u64,
        store_pairs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse(text, Path::new("s.toml")).unwrap_err().to_string()
    }

    const OK: &str = "[system]\nn = 100\nbox = 5\n[[stage]]\neps = 0.5\ncycles = 3\n";

    /// Beds above STORE_ALL_UP_TO spheres store every 10th cycle and the
    /// one before it by default; a scene may say otherwise. Storing every
    /// cycle leaves no pairs to add, and the manifest of such a scene has
    /// no `store_pairs` key (so that it reads as it did before the key).
    #[test]
    fn large_beds_store_every_tenth_cycle_and_its_pair_by_default() {
        let at = |n: usize, output: &str| {
            let text =
                format!("[system]\nn = {n}\nbox = 40\n[[stage]]\neps = 0.5\ncycles = 30\n{output}");
            let s = parse(&text, Path::new("big.toml")).unwrap();
            (s.store_every, s.store_pairs)
        };
        assert_eq!(at(STORE_ALL_UP_TO, ""), (1, false));
        assert_eq!(at(STORE_ALL_UP_TO + 1, ""), (LARGE_BED_STORE_EVERY, true));
        assert_eq!(at(30_000, "[output]\nstore_every = 1\n"), (1, false));
        assert_eq!(at(30_000, "[output]\nstore_pairs = false\n"), (10, false));
        assert_eq!(at(100, "[output]\nstore_every = 4\n"), (4, true));
        assert_eq!(
            at(100, "[output]\nstore_every = 1\nstore_pairs = true\n"),
            (1, false)
        );
        let big = parse(
            "[system]\nn = 30000\nbox = 40\n[[stage]]\neps = 0.5\ncycles = 30\n",
            Path::new("big.toml"),
        )
        .unwrap();
        let stored: Vec<u64> = (0..=30).filter(|&c| big.stores(c, 30)).collect();
        assert_eq!(stored, [0, 9, 10, 19, 20, 29, 30]);
        // A last cycle off the grid has its pair too.
        let stored: Vec<u64> = (0..=24).filter(|&c| big.stores(c, 24)).collect();
        assert_eq!(stored, [0, 9, 10, 19, 20, 23, 24]);
        let small = parse(OK, Path::new("x.toml")).unwrap();
        assert!(
            !serde_json::to_string(&small)
                .unwrap()
                .contains("store_pairs")
        );
        assert!(
            serde_json::to_string(&big)
                .unwrap()
                .contains("\"store_pairs\":true")
        );
    }

    #[test]
    fn defaults_are_filled_in() {
        let s = parse(OK, Path::new("pipelines/x.toml")).unwrap();
        assert_eq!(
            (s.name.as_str(), s.n, s.seed, s.store_every),
            ("x", 100, 1, 1)
        );
        let st = &s.stages[0];
        assert_eq!(
            (st.d, st.e, st.batch, st.lateral, st.monte_carlo),
            (0.01, 0.01, 100, true, true)
        );
        assert_eq!(st.stabilization, shake_sim::StabilizationRule::Passes);
        let q = parse(
            &format!("{OK}stabilization = \"queue\"\n"),
            Path::new("q.toml"),
        )
        .unwrap();
        assert_eq!(
            q.stages[0].stabilization,
            shake_sim::StabilizationRule::Queue
        );
        assert_eq!(s.initial, Initial::Deposit);
    }

    /// A scene read back from a manifest is held to the parser's bounds.
    #[test]
    fn a_scene_read_back_is_checked_as_a_parsed_one_is() {
        let ok = parse(OK, Path::new("s.toml")).unwrap();
        assert_eq!(ok.check(), Ok(()));
        let mut s = ok.clone();
        s.stages[0].d = 1e-300;
        assert!(s.check().unwrap_err().starts_with("stages[0].d"));
        let mut s = ok.clone();
        s.stages[0].batch = u64::MAX;
        assert!(s.check().unwrap_err().starts_with("stages[0].batch"));
        let mut s = ok.clone();
        s.box_length = 3.5;
        s.stages[0].mc = shake_sim::consolidate::Scheme::Checkerboard;
        assert!(s.check().unwrap_err().starts_with("stages[0].mc"));
    }

    #[test]
    fn errors_name_the_key() {
        assert!(
            err("[system]\nn = 0\nbox = 5\n[[stage]]\neps = 0.5\ncycles = 3\n")
                .contains("system.n = 0")
        );
        assert!(
            err("[system]\nn = 10\nbox = 2\n[[stage]]\neps = 0.5\ncycles = 3\n")
                .contains("system.box = 2")
        );
        assert!(err(&OK.replace("eps = 0.5", "eps = -1")).contains("stage[0].eps = -1"));
        assert!(err(&OK.replace("cycles = 3", "cycles = 0")).contains("stage[0].cycles"));
        assert!(err(&format!("{OK}e = 1.5\n")).contains("stage[0].e = 1.5"));
        assert!(
            err(&format!("{OK}stabilization = \"heap\"\n"))
                .contains("stage[0].stabilization = \"heap\"")
        );
        let unknown = err(&format!("{OK}colour = 3\n"));
        assert!(
            unknown.contains("colour") && unknown.contains("s.toml"),
            "{unknown}"
        );
        let typed = err(&OK.replace("n = 100", "n = \"many\""));
        assert!(
            typed.contains("system.n: invalid type") && typed.contains("line 2"),
            "{typed}"
        );
        // Inside an inline table the line does not say which key: none is named.
        let inline = err("system = { n = \"many\", box = 5 }\n[[stage]]\neps = 0.5\ncycles = 3\n");
        assert!(
            inline.contains("s.toml: invalid type") && inline.contains("line 1"),
            "{inline}"
        );
        let quoted = err(&OK
            .replace("[system]", "[\"system\"]")
            .replace("n = 100", "n = 1.5"));
        assert!(
            quoted.contains("s.toml: system.n: invalid type"),
            "{quoted}"
        );
        let typed_stage = err(&format!("{OK}[[stage]]\neps = 0.2\ncycles = 1.5\n"));
        assert!(
            typed_stage.contains("stage[1].cycles: invalid type"),
            "{typed_stage}"
        );
        let tiny = err(&format!("{OK}d = 1e-300\n"));
        assert!(tiny.contains("stage[0].d = 1e-300: must be"), "{tiny}");
        let long = err(&format!("{OK}batch = 9223372036854775807\n"));
        assert!(
            long.contains("stage[0].batch = 9223372036854775807"),
            "{long}"
        );
        assert!(err("[system]\nn = 10\nbox = 5\n").contains("[[stage]]"));
        assert!(!unknown.contains('\n') && !typed.contains('\n'));
        assert!(err(&format!("{OK}mc = \"gpu\"\n")).contains("stage[0].mc = \"gpu\""));
        let small = err(&format!("{OK}mc = \"checkerboard\"\n").replace("box = 5", "box = 3.5"));
        assert!(
            small.contains("stage[0].mc") && small.contains("system.box >= 4"),
            "{small}"
        );
    }

    /// The consolidation scheme: serial unless asked, and left out of the
    /// manifest when serial, so that the ids of runs made before the choice
    /// (the hash of the scene's JSON) stay as they were.
    #[test]
    fn the_scheme_is_a_stage_choice_that_keeps_old_ids() {
        use shake_sim::consolidate::Scheme;
        let s = parse(OK, Path::new("s.toml")).unwrap();
        assert_eq!(s.stages[0].mc, Scheme::Serial);
        let json = serde_json::to_string(&s).unwrap();
        assert!(!json.contains("\"mc\""), "{json}");
        let c = parse(&format!("{OK}mc = \"checkerboard\"\n"), Path::new("c.toml")).unwrap();
        assert_eq!(c.stages[0].mc, Scheme::Checkerboard);
        assert_eq!(c.schedule().stages[0].params.scheme, Scheme::Checkerboard);
        let json = serde_json::to_string(&c).unwrap();
        assert!(json.contains("\"mc\":\"checkerboard\""), "{json}");
        let back: Scene = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        let f = parse(&format!("{OK}mc = \"floored\"\n"), Path::new("f.toml")).unwrap();
        assert_eq!(f.schedule().stages[0].params.scheme, Scheme::Floored);
        let json = serde_json::to_string(&f).unwrap();
        assert!(json.contains("\"mc\":\"floored\""), "{json}");
        assert_eq!(serde_json::from_str::<Scene>(&json).unwrap(), f);
        let bad = parse(&format!("{OK}mc = \"fast\"\n"), Path::new("b.toml")).unwrap_err();
        assert!(
            bad.to_string().contains(
                "stage[0].mc = \"fast\": must be \"serial\" or \"checkerboard\" or \"floored\""
            ),
            "{bad}"
        );
    }
}
