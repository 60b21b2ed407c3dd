//! The axes of a sweep file (`[axes]` and `[[zip]]`), checked, and the
//! points they make.

use super::{AXIS_KEYS, MAX_POINTS};
use anyhow::{Result, bail};
use std::path::Path;

/// An axis: one key, or keys that vary together.
pub(super) struct Axis {
    /// Its keys (one, or those of a `[[zip]]`).
    keys: Vec<String>,
    /// Its values: per step, one value per key.
    values: Vec<Vec<toml::Value>>,
}

/// Checks one axis key and its list of values; `seen` holds the keys
/// already taken, `at` names the table it is in.
fn take_axis(
    path: &Path,
    seen: &mut Vec<String>,
    key: &str,
    v: toml::Value,
    at: &str,
) -> Result<Vec<toml::Value>> {
    let f = path.display();
    if !AXIS_KEYS.contains(&key) {
        bail!(
            "{f}: {at}.{key}: not a key an axis can vary (one of {})",
            AXIS_KEYS.join(", ")
        );
    }
    if seen.iter().any(|s| s == key) {
        bail!("{f}: {at}.{key}: this key is already an axis");
    }
    seen.push(key.to_string());
    match v {
        toml::Value::Array(a) if !a.is_empty() => Ok(a),
        toml::Value::Array(_) => {
            bail!("{f}: {at}.{key} = []: an axis needs at least one value")
        }
        other => bail!("{f}: {at}.{key} = {other}: must be a list of values"),
    }
}

/// Takes the axes (`[axes]` and every `[[zip]]`) from `top`, sorted in
/// [`AXIS_KEYS`] order.
pub(super) fn collect_axes(top: &mut toml::Table, path: &Path) -> Result<Vec<Axis>> {
    let f = path.display();
    let mut axes: Vec<Axis> = Vec::new();
    let mut seen: Vec<String> = Vec::new();
    match top.remove("axes") {
        None => {}
        Some(toml::Value::Table(t)) => {
            for (k, v) in t {
                let values = take_axis(path, &mut seen, &k, v, "axes")?;
                axes.push(Axis {
                    keys: vec![k],
                    values: values.into_iter().map(|x| vec![x]).collect(),
                });
            }
        }
        Some(_) => bail!("{f}: axes: must be a table of lists"),
    }
    match top.remove("zip") {
        None => {}
        Some(toml::Value::Array(groups)) => {
            for (g, group) in groups.into_iter().enumerate() {
                axes.push(zip_axis(path, &mut seen, g, group)?);
            }
        }
        Some(_) => bail!("{f}: zip: must be a list of tables ([[zip]])"),
    }
    let rank = |a: &Axis| {
        a.keys
            .iter()
            .map(|k| {
                AXIS_KEYS
                    .iter()
                    .position(|x| x == k)
                    .expect("checked above")
            })
            .min()
            .expect("an axis has a key")
    };
    axes.sort_by_key(rank);
    Ok(axes)
}

/// The axis of the `g`-th `[[zip]]` table: keys that vary together.
fn zip_axis(path: &Path, seen: &mut Vec<String>, g: usize, group: toml::Value) -> Result<Axis> {
    let f = path.display();
    let toml::Value::Table(t) = group else {
        bail!("{f}: zip[{g}]: must be a table of lists ([[zip]])");
    };
    let at = format!("zip[{g}]");
    let mut keys = Vec::new();
    let mut lists: Vec<Vec<toml::Value>> = Vec::new();
    for (k, v) in t {
        let values = take_axis(path, seen, &k, v, &at)?;
        if let Some(first) = lists.first()
            && first.len() != values.len()
        {
            bail!(
                "{f}: {at}.{k}: {} values, but {}.{} has {}: axes that vary together need as many values",
                values.len(),
                at,
                keys[0],
                first.len()
            );
        }
        keys.push(k);
        lists.push(values);
    }
    if keys.is_empty() {
        bail!("{f}: {at}: empty");
    }
    let count = lists[0].len();
    let values = (0..count)
        .map(|i| lists.iter().map(|l| l[i].clone()).collect())
        .collect();
    Ok(Axis { keys, values })
}

/// The number of points the axes make, refused above [`MAX_POINTS`].
pub(super) fn count_points(axes: &[Axis], path: &Path) -> Result<usize> {
    let f = path.display();
    // The product, the last axis fastest.
    // Counted without overflow: enough long axes would wrap a plain
    // product to a small number, and the sweep would prune the dataset to
    // that many points.
    let total = axes
        .iter()
        .try_fold(1usize, |t, a| t.checked_mul(a.values.len()))
        .filter(|&t| t <= MAX_POINTS);
    let Some(total) = total else {
        let sizes: Vec<String> = axes.iter().map(|a| a.values.len().to_string()).collect();
        bail!(
            "{f}: the axes make {} points; at most {MAX_POINTS}",
            sizes.join(" x ")
        );
    };
    Ok(total)
}

/// The axis values of point `index` (the last axis fastest), in
/// [`AXIS_KEYS`] order.
pub(super) fn point_values(axes: &[Axis], index: usize) -> Vec<(String, toml::Value)> {
    let mut rest = index;
    let mut pick = vec![0; axes.len()];
    for (a, axis) in axes.iter().enumerate().rev() {
        pick[a] = rest % axis.values.len();
        rest /= axis.values.len();
    }
    let mut values: Vec<(String, toml::Value)> = Vec::new();
    for (a, axis) in axes.iter().enumerate() {
        for (k, key) in axis.keys.iter().enumerate() {
            values.push((key.clone(), axis.values[pick[a]][k].clone()));
        }
    }
    values.sort_by_key(|(k, _)| AXIS_KEYS.iter().position(|x| x == k));
    values
}
