//! The scene parser: defaults, errors naming the key, manifests read back.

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

/// The tables of docs/scenes.md: each heading with the rows under it, a row
/// being its cells with the backticks of the first (the key) taken off.
fn doc_tables() -> Vec<(String, Vec<Vec<String>>)> {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/scenes.md"))
        .expect("docs/scenes.md");
    let mut tables: Vec<(String, Vec<Vec<String>>)> = Vec::new();
    for line in doc.lines() {
        if line.starts_with('#') {
            tables.push((line.trim_start_matches('#').trim().to_string(), Vec::new()));
        } else if let Some(row) = line.strip_prefix("| `")
            && let Some((_, rows)) = tables.last_mut()
        {
            let mut cells: Vec<String> = format!("`{row}")
                .trim_end_matches('|')
                .split(" | ")
                .map(|c| c.trim().to_string())
                .collect();
            cells[0] = cells[0].trim_matches('`').to_string();
            rows.push(cells);
        }
    }
    tables
}

/// The keys documented under `heading`, sorted.
fn doc_keys(tables: &[(String, Vec<Vec<String>>)], heading: &str) -> Vec<String> {
    let (_, rows) = tables
        .iter()
        .find(|(h, _)| h == heading)
        .unwrap_or_else(|| panic!("docs/scenes.md has no heading {heading:?}"));
    let mut keys: Vec<String> = rows.iter().map(|r| r[0].clone()).collect();
    keys.sort();
    keys
}

fn sorted(keys: &[&str]) -> Vec<String> {
    let mut k: Vec<String> = keys.iter().map(|s| s.to_string()).collect();
    k.sort();
    k
}

/// docs/scenes.md lists exactly the keys the scene and sweep parsers
/// accept, table by table, and every choice a named key takes.
#[test]
fn docs_scenes_md_lists_every_key_the_parsers_accept() {
    let tables = doc_tables();
    for (table, keys) in accepted_keys() {
        let heading = match table {
            "" => "A scene's tables".to_string(),
            "stage" => "`[[stage]]`".to_string(),
            "system.intruder" => "`[[system.intruder]]`".to_string(),
            t => format!("`[{t}]`"),
        };
        assert_eq!(doc_keys(&tables, &heading), sorted(keys), "{heading}");
    }
    use crate::commands::sweep::spec::{AXIS_KEYS, TOP_KEYS};
    assert_eq!(doc_keys(&tables, "A sweep file"), sorted(&TOP_KEYS));
    assert_eq!(
        doc_keys(&tables, "Keys an axis can vary"),
        sorted(&AXIS_KEYS)
    );
    let (_, stage) = tables.iter().find(|(h, _)| h == "`[[stage]]`").unwrap();
    let range = |key: &str| stage.iter().find(|r| r[0] == key).unwrap()[3].clone();
    let quoted = |names: Vec<&str>| {
        names
            .iter()
            .map(|n| format!("`\"{n}\"`"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    use choices::Named;
    let names = |all: &[shake_sim::StabilizationRule]| all.iter().map(|c| c.name()).collect();
    assert_eq!(
        range("stabilization"),
        quoted(names(shake_sim::StabilizationRule::ALL))
    );
    let schemes = shake_sim::consolidate::Scheme::ALL;
    assert_eq!(
        range("mc"),
        quoted(schemes.iter().map(|c| Named::name(*c)).collect())
    );
}

/// Every default docs/scenes.md gives as one TOML value in backticks is
/// what the parser fills in: the scene with the key set to it is the scene
/// without the key.
#[test]
fn docs_scenes_md_defaults_are_the_parsers() {
    let tables = doc_tables();
    let mut checked = Vec::new();
    for (heading, with) in [
        ("`[system]`", "[system]\n"),
        ("`[[stage]]`", "cycles = 3\n"),
        ("`[initial]`", ""),
    ] {
        let (_, rows) = tables.iter().find(|(h, _)| h == heading).unwrap();
        for row in rows {
            let Some(value) = row[2]
                .strip_prefix('`')
                .and_then(|v| v.strip_suffix('`'))
                .filter(|v| !v.contains('`'))
                .filter(|v| toml::from_str::<toml::Table>(&format!("v = {v}")).is_ok())
            else {
                continue;
            };
            let set = format!("{} = {value}\n", row[0]);
            let text = if with.is_empty() {
                format!("{OK}[initial]\n{set}")
            } else {
                OK.replace(with, &format!("{with}{set}"))
            };
            let given = parse(&text, Path::new("d.toml")).unwrap();
            assert_eq!(
                given,
                parse(OK, Path::new("d.toml")).unwrap(),
                "{heading} {}",
                row[0]
            );
            checked.push(row[0].clone());
        }
    }
    // seed, diameter, d, e, lateral, monte_carlo, stabilization, mc, kind.
    assert_eq!(checked.len(), 9, "{checked:?}");
}

const TUBE: &str = "[system]\nn = 100\n[system.container]\nkind = \"tube\"\ndiameter = 6\n[[stage]]\neps = 0.5\ncycles = 3\n";

/// A container sets the box and is kept in the manifest; a periodic scene's
/// manifest has no container key (its ids stay as they were).
#[test]
fn a_container_sets_the_box_and_is_kept_in_the_manifest() {
    let s = parse(TUBE, Path::new("t.toml")).unwrap();
    assert_eq!(
        s.container,
        ContainerSpec::Tube {
            diameter: 6.0,
            sides: 48
        }
    );
    let built = s.container.build(1.0, s.box_length).unwrap();
    assert_eq!(s.box_length, built.period());
    let json = serde_json::to_string(&s).unwrap();
    assert!(json.contains("\"container\":{\"kind\":\"tube\""), "{json}");
    let back: Scene = serde_json::from_str(&json).unwrap();
    assert_eq!(back, s);
    back.check().unwrap();
    let periodic = serde_json::to_string(&parse(OK, Path::new("p.toml")).unwrap()).unwrap();
    assert!(!periodic.contains("container"), "{periodic}");
}

/// Hostile containers get one line naming the key.
#[test]
fn hostile_containers_are_refused_naming_the_key() {
    let with = |table: &str| {
        err(&format!(
            "[system]\nn = 100\n[system.container]\n{table}[[stage]]\neps = 0.5\ncycles = 3\n"
        ))
    };
    let narrow = with("kind = \"tube\"\ndiameter = 1.5\n");
    assert!(
        narrow.contains("system.container.diameter = 1.5 is too narrow"),
        "{narrow}"
    );
    let sides = with("kind = \"tube\"\ndiameter = 9\nsides = 2\n");
    assert!(
        sides.contains("system.container.sides = 2 must be at least 3"),
        "{sides}"
    );
    for angle in ["0", "90", "-3"] {
        let a = with(&format!(
            "kind = \"hopper\"\ndiameter = 6\nangle = {angle}\nheight = 4\n"
        ));
        assert!(a.contains("system.container.angle ="), "{a}");
    }
    let small = with("kind = \"box\"\nwidth = 0.5\n");
    assert!(
        small.contains("system.container.width = 0.5 is smaller than the largest sphere"),
        "{small}"
    );
    let unknown = with("kind = \"cone\"\n");
    assert!(
        unknown.contains("system.container.kind = \"cone\""),
        "{unknown}"
    );
    let misplaced = with("kind = \"box\"\nwidth = 6\nangle = 30\n");
    assert!(
        misplaced.contains("system.container.angle does not apply"),
        "{misplaced}"
    );
    let missing = with("kind = \"hopper\"\ndiameter = 6\nangle = 30\n");
    assert!(
        missing.contains("system.container.height is required"),
        "{missing}"
    );
    let boxed = err(&TUBE.replace("n = 100\n", "n = 100\nbox = 8\n"));
    assert!(
        boxed.contains("system.box = 8: a container sets its own"),
        "{boxed}"
    );
    let mc = err(&format!("{TUBE}mc = \"checkerboard\"\n"));
    assert!(
        mc.contains("stage[0].mc") && mc.contains("knows no walls"),
        "{mc}"
    );
    let no_box = err("[system]\nn = 100\n[[stage]]\neps = 0.5\ncycles = 3\n");
    assert!(no_box.contains("system.box is required"), "{no_box}");
    for e in [
        narrow, sides, small, unknown, misplaced, missing, boxed, mc, no_box,
    ] {
        assert!(!e.contains('\n'), "{e}");
    }
}

/// A box with walls in x only is periodic in y with system.box, which it
/// requires and holds to twice its width and two largest diameters.
#[test]
fn a_box_with_walls_in_x_only_takes_the_box_as_its_period_in_y() {
    let slab = |l: &str| {
        format!(
            "[system]\nn = 100\n{l}[system.container]\nkind = \"box\"\nwidth = 5\nwalls = \"x\"\n[[stage]]\neps = 0.5\ncycles = 3\n"
        )
    };
    let s = parse(&slab("box = 14\n"), Path::new("s.toml")).unwrap();
    assert_eq!(s.box_length, 14.0);
    assert_eq!(
        s.container.kind(s.box_length),
        packing_core::ContainerKind::Slab {
            width: 5.0,
            period: 14.0
        }
    );
    let json = serde_json::to_string(&s).unwrap();
    assert!(
        json.contains(r#""container":{"kind":"box","width":5.0,"walls":"x"}"#),
        "{json}"
    );
    let back: Scene = serde_json::from_str(&json).unwrap();
    back.check().unwrap();
    // Four walls: "walls" left out of the manifest.
    let four = parse(
        &slab("").replace("walls = \"x\"\n", ""),
        Path::new("b.toml"),
    )
    .unwrap();
    assert!(!serde_json::to_string(&four).unwrap().contains("walls"));
    let missing = err(&slab(""));
    assert!(missing.contains("system.box is required"), "{missing}");
    let small = err(&slab("box = 12\n"));
    assert!(
        small.contains("system.box = 12: a box with walls in x only"),
        "{small}"
    );
    let bad = err(&slab("box = 14\n").replace("\"x\"", "\"y\""));
    assert!(bad.contains("system.container.walls = \"y\""), "{bad}");
}

/// A stage's eps schedule becomes one stage per step, named after the
/// stage and the step, each with the stage's cycles and settings; the
/// manifest holds the steps and reads back as the same scene.
#[test]
fn an_eps_schedule_becomes_one_stage_per_step() {
    let text = "[system]\nn = 100\nbox = 5\n[[stage]]\nname = \"anneal\"\neps = { from = 0.1, to = 0.4, steps = 4 }\nramp = \"up-down\"\ncycles = 3\ne = 1e-3\n[[stage]]\neps = 0.2\ncycles = 2\n";
    let s = parse(text, Path::new("a.toml")).unwrap();
    let names: Vec<&str> = s.stages.iter().map(|st| st.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "anneal.up1",
            "anneal.up2",
            "anneal.up3",
            "anneal.up4",
            "anneal.down1",
            "anneal.down2",
            "anneal.down3",
            "stage1"
        ]
    );
    let eps: Vec<f64> = s.stages.iter().map(|st| st.eps).collect();
    assert_eq!(
        eps[..7],
        [
            0.1,
            0.2,
            0.30000000000000004,
            0.4,
            0.30000000000000004,
            0.2,
            0.1
        ]
    );
    assert!(
        s.stages[..7]
            .iter()
            .all(|st| st.cycles == 3 && st.e == 1e-3)
    );
    assert_eq!(s.total_cycles(), 7 * 3 + 2);
    let back: Scene = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    assert_eq!(back, s);
    back.check().unwrap();
    let zero = err(&text.replace("steps = 4", "steps = 0"));
    assert!(zero.contains("stage[0].eps.steps = 0"), "{zero}");
    let cycles = err(&text.replace("cycles = 3", "cycles = 0"));
    assert!(cycles.contains("stage[0].cycles = 0"), "{cycles}");
}

/// A manifest of computed intensities (a log range) reads back as the same
/// scene, to the bit: without serde_json's exact float parsing some came
/// back one ulp off, and the run refused to resume as "a different scene".
#[test]
fn a_log_schedule_reads_back_from_its_manifest_to_the_bit() {
    let text = "[system]\nn = 100\nbox = 5\n[[stage]]\nname = \"a\"\neps = { from = 0.05, to = 3.0, steps = 20, spacing = \"log\" }\nramp = \"up-down\"\ncycles = 2\n";
    let s = parse(text, Path::new("a.toml")).unwrap();
    let back: Scene = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
    for (a, b) in s.stages.iter().zip(&back.stages) {
        assert_eq!(a.eps.to_bits(), b.eps.to_bits(), "{}", a.name);
    }
    assert_eq!(back, s);
}

/// A run of more than LONG_RUN_CYCLES cycles stores about LONG_RUN_FRAMES
/// frames (and their pairs) by default; one of 2000 cycles every cycle.
#[test]
fn long_runs_store_about_500_frames_by_default() {
    let at = |cycles: u64| {
        let text =
            format!("[system]\nn = 1300\nbox = 8\n[[stage]]\neps = 0.05\ncycles = {cycles}\n");
        let s = parse(&text, Path::new("l.toml")).unwrap();
        (s.store_every, s.store_pairs)
    };
    assert_eq!(at(LONG_RUN_CYCLES), (1, false));
    assert_eq!(at(10_000), (20, true));
    assert_eq!(at(3000), (6, true));
    let stored = |cycles: u64| {
        let text =
            format!("[system]\nn = 1300\nbox = 8\n[[stage]]\neps = 0.05\ncycles = {cycles}\n");
        let s = parse(&text, Path::new("l.toml")).unwrap();
        (0..=cycles).filter(|&c| s.stores(c, cycles)).count()
    };
    assert_eq!(stored(10_000), 1001);
}
