//! A stage's intensity as a schedule: `eps` a number, a list of numbers,
//! or a range `{ from, to, steps, spacing }`, optionally returning along the
//! same steps (`ramp = "up-down"`). A schedule of several steps becomes one
//! stage per step, `cycles` each, named after the stage and the step, so
//! that the per-cycle table says which step and which eps each cycle had
//! and every step has its own steady window.

use super::rules;

/// The steps of a stage's `eps` as (suffix of the stage's name, eps): one
/// unnamed step for a single number. `key` names the stage's keys in
/// errors (`stage[0]`).
pub(super) fn steps(
    eps: &toml::Value,
    ramp: Option<&str>,
    key: &str,
) -> Result<Vec<(String, f64)>, String> {
    let one = |v: &toml::Value, at: &str| -> Result<f64, String> {
        let x = match v {
            toml::Value::Float(x) => *x,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(format!(
                    "{at} = {other}: must be a number, a list of numbers or a table {{ from, to, steps, spacing }}"
                ));
            }
        };
        rules::eps(x).map_err(|w| format!("{at} = {x}: {w}"))
    };
    let eps_key = format!("{key}.eps");
    let values: Vec<f64> = match eps {
        toml::Value::Array(list) => {
            if list.len() < 2 {
                return Err(format!(
                    "{eps_key}: a list of {} values is no schedule: give two or more (or one number)",
                    list.len()
                ));
            }
            list.iter()
                .enumerate()
                .map(|(k, v)| one(v, &format!("{eps_key}[{k}]")))
                .collect::<Result<_, _>>()?
        }
        toml::Value::Table(t) => range(t, &eps_key)?,
        v => vec![one(v, &eps_key)?],
    };
    let up_down = match ramp {
        None => false,
        Some("up-down") => true,
        Some(other) => {
            return Err(format!(
                "{key}.ramp = {other:?}: must be \"up-down\" (up the steps, then back down them)"
            ));
        }
    };
    if values.len() == 1 {
        if up_down {
            return Err(format!(
                "{key}.ramp = \"up-down\" needs a schedule of eps (a list or a range), not one number"
            ));
        }
        return Ok(vec![(String::new(), values[0])]);
    }
    let width = if up_down {
        (values.len() - 1).to_string().len()
    } else {
        values.len().to_string().len()
    };
    let mut out: Vec<(String, f64)> = Vec::new();
    if up_down {
        for (k, &x) in values.iter().enumerate() {
            out.push((format!(".up{:0width$}", k + 1), x));
        }
        // Back down the same steps, the turning step not repeated.
        for (k, &x) in values.iter().rev().skip(1).enumerate() {
            out.push((format!(".down{:0width$}", k + 1), x));
        }
    } else {
        for (k, &x) in values.iter().enumerate() {
            out.push((format!(".{:0width$}", k + 1), x));
        }
    }
    Ok(out)
}

/// The eps of a range `{ from, to, steps, spacing }`: `steps` values from
/// `from` to `to`, both included, evenly spaced (`"linear"`, the default)
/// or evenly in ln eps (`"log"`).
fn range(t: &toml::Table, key: &str) -> Result<Vec<f64>, String> {
    for k in t.keys() {
        if !["from", "to", "steps", "spacing"].contains(&k.as_str()) {
            return Err(format!(
                "{key}.{k}: unknown key (a range has from, to, steps, spacing)"
            ));
        }
    }
    let number = |name: &str| -> Result<f64, String> {
        let at = format!("{key}.{name}");
        match t.get(name) {
            None => Err(format!("{at} is required in a range")),
            Some(toml::Value::Float(x)) => rules::eps(*x).map_err(|w| format!("{at} = {x}: {w}")),
            Some(toml::Value::Integer(i)) => {
                rules::eps(*i as f64).map_err(|w| format!("{at} = {i}: {w}"))
            }
            Some(v) => Err(format!("{at} = {v}: must be a number")),
        }
    };
    let (from, to) = (number("from")?, number("to")?);
    if from == to {
        return Err(format!(
            "{key}.to = {to}: equals from: a range needs two intensities (or give eps one number)"
        ));
    }
    let steps = match t.get("steps") {
        None => return Err(format!("{key}.steps is required in a range")),
        Some(toml::Value::Integer(s)) if (2..=10_000).contains(s) => *s as usize,
        Some(v) => {
            return Err(format!(
                "{key}.steps = {v}: must be a whole number from 2 to 10000 (both ends are steps)"
            ));
        }
    };
    let log = match t.get("spacing") {
        None => false,
        Some(toml::Value::String(s)) if s == "linear" => false,
        Some(toml::Value::String(s)) if s == "log" => true,
        Some(v) => {
            return Err(format!(
                "{key}.spacing = {v}: must be \"linear\" or \"log\""
            ));
        }
    };
    let last = (steps - 1) as f64;
    Ok((0..steps)
        .map(|k| {
            let f = k as f64 / last;
            // The ends exactly as given.
            if k == 0 {
                from
            } else if k == steps - 1 {
                to
            } else if log {
                (from.ln() + f * (to.ln() - from.ln())).exp()
            } else {
                from + f * (to - from)
            }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> toml::Value {
        text.parse::<toml::Table>().unwrap()["eps"].clone()
    }

    #[test]
    fn schedules_expand_into_named_steps() {
        assert_eq!(
            steps(&parse("eps = 0.5"), None, "stage[0]").unwrap(),
            vec![(String::new(), 0.5)]
        );
        let list = steps(&parse("eps = [0.1, 0.2, 0.3]"), Some("up-down"), "stage[0]").unwrap();
        let names: Vec<&str> = list.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(names, [".up1", ".up2", ".up3", ".down1", ".down2"]);
        let eps: Vec<f64> = list.iter().map(|s| s.1).collect();
        assert_eq!(eps, [0.1, 0.2, 0.3, 0.2, 0.1]);
        let log = steps(
            &parse("eps = { from = 0.05, to = 3.0, steps = 20, spacing = \"log\" }"),
            None,
            "stage[1]",
        )
        .unwrap();
        assert_eq!(log.len(), 20);
        assert_eq!((log[0].1, log[19].1), (0.05, 3.0));
        assert_eq!((log[0].0.as_str(), log[19].0.as_str()), (".01", ".20"));
        let ratio = log[1].1 / log[0].1;
        for w in log.windows(2) {
            assert!((w[1].1 / w[0].1 - ratio).abs() < 1e-12);
        }
        let lin = steps(&parse("eps = { from = 1, to = 0.5, steps = 3 }"), None, "s").unwrap();
        assert_eq!(
            lin.iter().map(|s| s.1).collect::<Vec<_>>(),
            [1.0, 0.75, 0.5]
        );
    }

    #[test]
    fn bad_schedules_name_the_key() {
        let bad =
            |text: &str, ramp: Option<&str>| steps(&parse(text), ramp, "stage[2]").unwrap_err();
        for (text, ramp, says) in [
            (
                "eps = { from = 0.1, to = 0.5, steps = 0 }",
                None,
                "stage[2].eps.steps = 0",
            ),
            (
                "eps = { from = 0.1, to = 0.5, steps = 1 }",
                None,
                "stage[2].eps.steps = 1",
            ),
            (
                "eps = { from = 0.5, to = 0.5, steps = 4 }",
                None,
                "stage[2].eps.to = 0.5: equals from",
            ),
            (
                "eps = { from = -0.5, to = 0.5, steps = 4 }",
                None,
                "stage[2].eps.from = -0.5",
            ),
            (
                "eps = { from = 0.1, steps = 4 }",
                None,
                "stage[2].eps.to is required",
            ),
            (
                "eps = { from = 0.1, to = 1, steps = 4, spacing = \"cubic\" }",
                None,
                "stage[2].eps.spacing",
            ),
            (
                "eps = { from = 0.1, to = 1, steps = 4, step = 2 }",
                None,
                "stage[2].eps.step: unknown key",
            ),
            ("eps = [0.1, -0.2]", None, "stage[2].eps[1] = -0.2"),
            ("eps = [0.1]", None, "stage[2].eps: a list of 1 values"),
            (
                "eps = 0.3",
                Some("up-down"),
                "stage[2].ramp = \"up-down\" needs a schedule",
            ),
            ("eps = [0.1, 0.3]", Some("down"), "stage[2].ramp = \"down\""),
            ("eps = \"high\"", None, "stage[2].eps = \"high\""),
        ] {
            let e = bad(text, ramp);
            assert!(e.contains(says), "{text}: {e}");
            assert!(!e.contains('\n'));
        }
    }
}
