//! Sweep files: a base scene and axes of values, resolved into points, each
//! a validated scene addressed by the hash of its canonical rendering
//! (docs/data-format.md, "Sweeps").
//!
//! ```toml
//! name = "quick"              # default: the file's stem
//! [scene.system]              # the base scene, as a scene file holds it
//! n = 300
//! box = 5.0
//! [[scene.stage]]
//! eps = 0.3
//! cycles = 12
//! [axes]                      # lists of values; the points are their product
//! eps = [0.1, 0.3]
//! seed = [1, 2]
//! [[zip]]                     # axes that vary together (equal lengths)
//! d = [0.01, 0.02]
//! e = [0.01, 0.005]
//! ```

use crate::scene::{self, Scene};
use anyhow::{Result, anyhow, bail};
use std::hash::Hasher;
use std::path::{Path, PathBuf};

mod axes;
use axes::{collect_axes, count_points, point_values};

/// The keys an axis may vary, in the order points are enumerated (the last
/// varies fastest): the system's, then every stage's.
pub const AXIS_KEYS: [&str; 18] = [
    "n",
    "box",
    "seed",
    "intruder_diameter",
    "sizes_width",
    "eps",
    "eps_from",
    "eps_to",
    "eps_steps",
    "eps_spacing",
    "ramp",
    "d",
    "e",
    "batch",
    "lateral",
    "monte_carlo",
    "stabilization",
    "cycles",
];

/// The top-level keys of a sweep file.
pub const TOP_KEYS: [&str; 4] = ["name", "scene", "axes", "zip"];

/// The most points a sweep may have.
pub const MAX_POINTS: usize = 100_000;

fn is_system_key(k: &str) -> bool {
    matches!(k, "n" | "box" | "seed")
}

/// The table under `[system]` and the key an axis of the sizes sets:
/// `intruder_diameter` the diameter of every `[[system.intruder]]`,
/// `sizes_width` the width of `[system.sizes]`.
fn sizes_key(k: &str) -> Option<(&'static str, &'static str)> {
    match k {
        "intruder_diameter" => Some(("intruder", "diameter")),
        "sizes_width" => Some(("sizes", "width")),
        _ => None,
    }
}

/// The key of a stage's eps range an axis of the schedule sets.
fn schedule_key(k: &str) -> Option<&'static str> {
    match k {
        "eps_from" => Some("from"),
        "eps_to" => Some("to"),
        "eps_steps" => Some("steps"),
        "eps_spacing" => Some("spacing"),
        _ => None,
    }
}

/// Sets `field` of the eps range of every `[[stage]]` of the base scene,
/// each of which must have one.
fn set_schedule_key(scene: &mut toml::Table, field: &str, v: toml::Value) -> Result<()> {
    let Some(toml::Value::Array(stages)) = scene.get_mut("stage") else {
        bail!("scene.stage: the base scene needs at least one [[scene.stage]] to vary eps_{field}");
    };
    for (k, st) in stages.iter_mut().enumerate() {
        match st.get_mut("eps") {
            Some(toml::Value::Table(range)) => {
                range.insert(field.to_string(), v.clone());
            }
            _ => bail!(
                "scene.stage[{k}].eps: not a range {{ from, to, steps, spacing }}, so there is no eps_{field} to vary"
            ),
        }
    }
    Ok(())
}

/// Sets `field` of the base scene's `[system.<table>]` (every one, for an
/// array of tables), which must be there.
fn set_sizes_key(scene: &mut toml::Table, table: &str, field: &str, v: toml::Value) -> Result<()> {
    let missing =
        || anyhow!("scene.system.{table}: the base scene has none, so there is no {field} to vary");
    let Some(toml::Value::Table(system)) = scene.get_mut("system") else {
        return Err(missing());
    };
    match system.get_mut(table) {
        Some(toml::Value::Table(t)) => {
            t.insert(field.to_string(), v);
        }
        Some(toml::Value::Array(a)) if !a.is_empty() => {
            for t in a {
                let toml::Value::Table(t) = t else {
                    return Err(missing());
                };
                t.insert(field.to_string(), v.clone());
            }
        }
        _ => return Err(missing()),
    }
    Ok(())
}

/// A resolved sweep.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The sweep's name.
    pub name: String,
    /// The sweep file.
    pub path: PathBuf,
    /// Its text, copied into the dataset.
    pub text: String,
    /// The points, in enumeration order.
    pub points: Vec<Point>,
}

/// One point of a sweep: a run.
#[derive(Debug, Clone)]
pub struct Point {
    /// Its index in the sweep (what `--point` and Slurm array tasks take).
    pub index: usize,
    /// The axis values that make it, in [`AXIS_KEYS`] order.
    pub values: Vec<(String, toml::Value)>,
    /// The resolved scene; its name is the run id.
    pub scene: Scene,
    /// The hash of [`canonical`] of the scene, 16 hex digits.
    pub hash: String,
}

impl Point {
    /// The run id: `p` and the hash. The same point in two sweeps is the
    /// same run.
    pub fn run_id(&self) -> String {
        format!("p{}", self.hash)
    }

    /// The axis values as `key = value` text.
    pub fn label(&self) -> String {
        self.values
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The canonical rendering of a scene that addresses its run: its JSON
/// (fields in declaration order, floats in shortest round-trip form, as
/// `serde_json` writes them) with the name left empty, since the name is
/// the address.
pub fn canonical(scene: &Scene) -> String {
    let mut s = scene.clone();
    s.name = String::new();
    serde_json::to_string(&s).expect("a scene serializes")
}

/// The xxHash64 of the canonical rendering, as 16 hex digits.
pub fn hash_of(scene: &Scene) -> String {
    let mut h = twox_hash::XxHash64::with_seed(0);
    h.write(canonical(scene).as_bytes());
    format!("{:016x}", h.finish())
}

/// Reads and resolves a sweep file: every point validated as a scene,
/// before anything runs.
pub fn load(path: &Path) -> Result<Sweep> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| anyhow!("{}: cannot read ({e})", path.display()))?;
    parse(&text, path)
}

/// Parses and resolves sweep text; `path` names it in errors.
pub fn parse(text: &str, path: &Path) -> Result<Sweep> {
    let f = path.display();
    let mut top: toml::Table = toml::from_str(text)
        .map_err(|e| anyhow!("{f}: {}", crate::store::one_line(e.message().trim())))?;
    for k in top.keys() {
        if !TOP_KEYS.contains(&k.as_str()) {
            bail!("{f}: unknown key `{k}` (expected {})", TOP_KEYS.join(", "));
        }
    }
    let name = sweep_name(&mut top, path)?;
    let base = base_scene(&mut top, path)?;
    let axes = collect_axes(&mut top, path)?;
    let total = count_points(&axes, path)?;
    let mut points: Vec<Point> = Vec::with_capacity(total);
    for index in 0..total {
        let values = point_values(&axes, index);
        let mut scene = resolve_point(&base, &values, index, path)?;
        let hash = hash_of(&scene);
        if let Some(other) = points.iter().find(|p| p.hash == hash) {
            bail!(
                "{f}: points {} and {index} are the same run (an axis repeats a value)",
                other.index
            );
        }
        scene.name = format!("p{hash}");
        points.push(Point {
            index,
            values,
            scene,
            hash,
        });
    }
    Ok(Sweep {
        name,
        path: path.to_path_buf(),
        text: text.to_string(),
        points,
    })
}

/// Takes the sweep's name from `top` (default: the file's stem).
fn sweep_name(top: &mut toml::Table, path: &Path) -> Result<String> {
    let f = path.display();
    Ok(match top.remove("name") {
        None => path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "sweep".into()),
        Some(toml::Value::String(s)) if valid_name(&s) => s,
        Some(v) => bail!("{f}: name = {v}: must be a string of letters, digits, '-', '_' and '.'"),
    })
}

/// Takes the base scene table from `top`.
fn base_scene(top: &mut toml::Table, path: &Path) -> Result<toml::Table> {
    let f = path.display();
    Ok(match top.remove("scene") {
        Some(toml::Value::Table(t)) => t,
        Some(_) => {
            bail!("{f}: scene: must be a table (the base scene: [scene.system], [[scene.stage]])")
        }
        None => bail!("{f}: scene: missing (the base scene: [scene.system], [[scene.stage]])"),
    })
}

/// The scene of point `index`: the base scene with the point's `values`
/// set, parsed and validated.
fn resolve_point(
    base: &toml::Table,
    values: &[(String, toml::Value)],
    index: usize,
    path: &Path,
) -> Result<Scene> {
    let f = path.display();
    let mut scene_table = base.clone();
    for (k, v) in values {
        set_key(&mut scene_table, k, v.clone())
            .map_err(|e| anyhow!("{f}: point {index} ({k} = {v}): {e}"))?;
    }
    let scene_text = toml::to_string(&toml::Value::Table(scene_table))
        .map_err(|e| anyhow!("{f}: point {index}: {e}"))?;
    scene::parse(&scene_text, path).map_err(|e| point_error(&e, values, index, path))
}

/// The error of a point whose scene is refused: the scene's message,
/// named by the point and without the made-up scene text's line numbers.
fn point_error(
    e: &anyhow::Error,
    values: &[(String, toml::Value)],
    index: usize,
    path: &Path,
) -> anyhow::Error {
    let f = path.display();
    let msg = e.to_string();
    let msg = msg
        .strip_prefix(&format!("{f}: "))
        .unwrap_or(&msg)
        .to_string();
    let label = values
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ");
    // A refused value, or one of the wrong type, names its key as
    // the scene does (stage[0].eps); the line numbers are those of
    // the scene text made for the point, which mean nothing here.
    let msg = match msg.rfind(" (line ") {
        Some(k) if msg.ends_with(')') => msg[..k].to_string(),
        _ => msg,
    };
    if ["system.", "stage", "initial", "output"]
        .iter()
        .any(|k| msg.starts_with(k))
    {
        anyhow!("{f}: point {index} ({label}): scene.{msg}")
    } else {
        anyhow!("{f}: point {index} ({label}): {msg}")
    }
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with('.')
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// Sets an axis key in the base scene: a system key in `[system]`, a stage
/// key in every `[[stage]]`.
fn set_key(scene: &mut toml::Table, key: &str, v: toml::Value) -> Result<()> {
    if let Some((table, field)) = sizes_key(key) {
        return set_sizes_key(scene, table, field, v);
    }
    if let Some(field) = schedule_key(key) {
        return set_schedule_key(scene, field, v);
    }
    if is_system_key(key) {
        let system = scene
            .entry("system")
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(t) = system else {
            bail!("scene.system: must be a table");
        };
        t.insert(key.to_string(), v);
        return Ok(());
    }
    match scene.get_mut("stage") {
        Some(toml::Value::Array(stages)) if !stages.is_empty() => {
            for s in stages {
                let toml::Value::Table(t) = s else {
                    bail!("scene.stage: must be tables ([[scene.stage]])");
                };
                t.insert(key.to_string(), v.clone());
            }
            Ok(())
        }
        _ => bail!("scene.stage: the base scene needs at least one [[scene.stage]] to vary {key}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str =
        "[scene.system]\nn = 100\nbox = 5.0\n[[scene.stage]]\neps = 0.3\ncycles = 2\n";

    fn err(text: &str) -> String {
        parse(text, Path::new("s.toml")).unwrap_err().to_string()
    }

    #[test]
    fn points_are_the_product_of_the_axes_last_fastest() {
        let s = parse(
            &format!("{BASE}[axes]\nseed = [1, 2]\neps = [0.1, 0.2, 0.3]\n[[zip]]\nd = [0.01, 0.02]\ne = [0.01, 0.005]\n"),
            Path::new("q.toml"),
        )
        .unwrap();
        assert_eq!(s.name, "q");
        assert_eq!(s.points.len(), 12);
        let p = &s.points[1];
        assert_eq!(p.label(), "seed = 1, eps = 0.1, d = 0.02, e = 0.005");
        assert_eq!(
            (p.scene.seed, p.scene.stages[0].d, p.scene.stages[0].e),
            (1, 0.02, 0.005)
        );
        assert_eq!(
            s.points[11].label(),
            "seed = 2, eps = 0.3, d = 0.02, e = 0.005"
        );
        // The address is the resolved scene's, whatever the sweep or its name.
        let alone = parse(
            &format!(
                "name = \"other\"\n{}",
                BASE.replace("eps = 0.3", "eps = 0.1\nd = 0.02\ne = 0.005")
            ),
            Path::new("x.toml"),
        )
        .unwrap();
        assert_eq!(alone.points[0].hash, p.hash);
        assert_eq!(p.run_id(), format!("p{}", p.hash));
    }

    /// Axes over a schedule's keys set every stage's eps range: the points
    /// differ in their steps' eps, and a base scene without a range says so.
    #[test]
    fn axes_vary_the_keys_of_a_schedule() {
        let ranged = "[scene.system]\nn = 100\nbox = 5.0\n[[scene.stage]]\neps = { from = 0.1, to = 1.0, steps = 3 }\ncycles = 2\n";
        let sw = parse(
            &format!("{ranged}[axes]\neps_to = [1.0, 2.0]\nramp = [\"up-down\"]\n"),
            Path::new("x.toml"),
        )
        .unwrap();
        assert_eq!(sw.points.len(), 2);
        let tops: Vec<f64> = sw.points.iter().map(|p| p.scene.stages[2].eps).collect();
        assert_eq!(tops, [1.0, 2.0]);
        assert!(sw.points.iter().all(|p| p.scene.stages.len() == 5));
        let none = err(&format!("{BASE}[axes]\neps_steps = [3, 4]\n"));
        assert!(none.contains("scene.stage[0].eps: not a range"), "{none}");
    }

    #[test]
    fn bad_sweeps_are_refused_naming_the_key() {
        assert!(err(&format!("{BASE}[axes]\ncolour = [1]\n")).contains("axes.colour"));
        assert!(err(&format!("{BASE}[axes]\neps = []\n")).contains("axes.eps = []"));
        assert!(err(&format!("{BASE}[axes]\neps = 0.2\n")).contains("must be a list"));
        let bad = err(&format!("{BASE}[axes]\neps = [0.2, -1.0]\n"));
        assert!(
            bad.contains("point 1 (eps = -1.0): scene.stage[0].eps = -1"),
            "{bad}"
        );
        assert!(err(&format!("{BASE}[[zip]]\nd = [0.1]\ne = [0.1, 0.2]\n")).contains("zip[0].e"));
        let typed = err(&format!("{BASE}[axes]\neps = [0.1, \"x\"]\n"));
        assert!(
            typed.contains("point 1 (eps = \"x\"): scene.stage[0].eps = \"x\": must be a number")
                && !typed.contains("line"),
            "{typed}"
        );
        assert!(
            err(&format!(
                "{BASE}[axes]\neps = [0.2]\n[[zip]]\neps = [0.1]\n"
            ))
            .contains("already an axis")
        );
        assert!(err(&format!("{BASE}[axes]\nseed = [1, 1]\n")).contains("same run"));
        assert!(err("[axes]\neps = [0.1]\n").contains("scene: missing"));
        assert!(err(&format!("speed = 3\n{BASE}")).contains("unknown key `speed`"));
        let in_stage = err(&format!("{BASE}speed = 3\n"));
        assert!(
            in_stage.contains("point 0 ()") && in_stage.contains("speed"),
            "{in_stage}"
        );
        // 64^11 = 2^66 points: a plain product wraps to 0, and the sweep
        // would have pruned its whole dataset.
        let list = format!("[{}]", vec!["1"; 64].join(", "));
        let huge: String = AXIS_KEYS
            .iter()
            .map(|k| format!("{k} = {list}\n"))
            .collect();
        let huge = err(&format!("{BASE}[axes]\n{huge}"));
        assert!(
            huge.contains("make 64 x 64 x 64") && huge.contains("at most 100000"),
            "{huge}"
        );
        for e in [err(&format!("{BASE}[axes]\nn = [0]\n")), err("x = [")] {
            assert!(!e.contains('\n'), "{e}");
        }
    }
}
