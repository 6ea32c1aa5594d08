//! The scene JSON Schema and reference (`flexarm_scenario::schema`) against the code and the
//! shipped files:
//! - `docs/scenes.md` and `docs/scene.schema.json` are what the code generates, compared in
//!   memory (regenerate: `cargo run -p flexarm -- schema --markdown > docs/scenes.md` and
//!   `cargo run -p flexarm -- schema > docs/scene.schema.json`);
//! - every field of the format has a row in the reference table, and every row a field;
//! - every range of the table is the plan's: a value just outside it is refused naming the
//!   field;
//! - every shipped scene, the tutorial's final scene and every table example validate against
//!   the schema; a few wrong scenes do not;
//! - the tutorial's final scene (extracted from `docs/scenes.md`) plans and runs, and its
//!   expectations hold.

use std::collections::BTreeSet;
use std::path::Path;

use crate::common::{root_dir, shipped_scenes};
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{Phase, RunOptions, run_scene};
use flexarm_scenario::scene::SceneError;
use flexarm_scenario::schema::{self, fields};
use serde_json::Value;

fn validator() -> jsonschema::Validator {
    jsonschema::validator_for(&schema::json_schema()).expect("the schema is a valid JSON Schema")
}

fn toml_to_json(text: &str) -> Value {
    let table: toml::Table = toml::from_str(text).expect("TOML");
    serde_json::to_value(table).expect("TOML → JSON")
}

fn errors(v: &jsonschema::Validator, instance: &Value) -> Vec<String> {
    v.iter_errors(instance).map(|e| e.to_string()).collect()
}

/// Compares a generated file with the shipped one, in memory (the test never writes into the
/// tree); a stale file fails with the command that regenerates it.
fn fresh(relative: &str, generated: &str) {
    let path = root_dir().join(relative);
    let shipped = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        shipped == generated,
        "{relative} is stale: regenerate it with `cargo run -p flexarm -- schema{}`",
        if relative.ends_with(".md") {
            " --markdown > docs/scenes.md"
        } else {
            " > docs/scene.schema.json"
        }
    );
}

#[test]
fn the_shipped_reference_and_schema_are_what_the_code_generates() {
    fresh("docs/scenes.md", &schema::markdown());
    fresh("docs/scene.schema.json", &schema::json_schema_text());
}

#[test]
fn every_field_has_a_reference_row_and_every_row_a_field() {
    let root = schema::json_schema();
    let in_schema: BTreeSet<String> = schema::leaf_paths(&root).into_iter().collect();
    let in_table: BTreeSet<String> = fields::all().map(|f| f.path.to_owned()).collect();
    let missing: Vec<&String> = in_schema.difference(&in_table).collect();
    let stale: Vec<&String> = in_table.difference(&in_schema).collect();
    assert!(
        missing.is_empty(),
        "scene fields without a row in crates/scenario/src/schema/fields.rs (add range, \
         default, example): {missing:?}"
    );
    assert!(
        stale.is_empty(),
        "rows for fields that do not exist: {stale:?}"
    );
    let reference = schema::markdown();
    for path in &in_schema {
        let name = path.rsplit('.').next().expect("name");
        assert!(
            reference.contains(&format!("| `{name}` |")),
            "{path} is in the reference"
        );
    }
}

/// A valid scene using every section (target-form arm, experiment, explicit and nominal
/// controllers, step and sine cases, every expectation kind).
const BASE_TARGET: &str = r#"
description = "schema test"
[sim]
dt_s = 0.001
substeps = 2
duration_s = 20.0
seed = 1
backend = "linear"
max_samples = 10000000
[arm]
gain = 20.0
antiresonance_rad_s = 115.0
resonance_rad_s = 125.0
resonance_damping = 0.06
segments = 1
length_m = 0.5
[motor]
freq_rad_s = 95.0
damping = 0.15
torque_limit_nm = 50.0
[delay]
input_s = 0.1
output_s = 0.1
[sensor]
noise_std_rad_s = 0.0
quantum_rad_s = 0.0001
[identification]
mode = "experiment"
band_rad_s = [0.5, 400.0]
lines = 80
periods = 3
amplitude_nm = 0.05
modes = 1
seed = 7
[log]
encoding = "json"
[[controller]]
kind = "proposed"
name = "proposed"
model = "explicit"
gain_hat = 20.0
delay_hat_s = 0.2
motor_freq_rad_s = 95.0
motor_damping = 0.15
flexible_modes = [{ antiresonance_rad_s = 115.0, antiresonance_damping = 0.06, resonance_rad_s = 125.0, resonance_damping = 0.06 }]
a = 1.0
e = 2.0
f = 2.0
disturbance_freq_rad_s = 1.5
epsilon_s = 0.001
prefilter = "auto"
torque_limit_nm = 50.0
[[controller]]
kind = "baseline"
name = "baseline"
tr_s = 3.3
k0 = 0.05
td_s = 0.1
n = 10.0
[[case]]
name = "step"
kind = "step"
amplitude = 1.0
start_s = 0.0
duration_s = 10.0
[[case]]
name = "sine"
kind = "sine_disturbance"
freq_rad_s = 1.5
[[expect]]
controller = "proposed"
case = "step"
stable = true
settling_time_max_s = 10.0
overshoot_max_pct = 50.0
faster_than = "baseline"
[[expect]]
controller = "proposed"
case = "sine"
peak_max = 100.0
residual_max = 10.0
residual_ratio_max = 10.0
relative_to = "baseline"
"#;

/// The same with the physical arm form.
fn base_physical() -> String {
    let target = "[arm]\ngain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\n\
                  resonance_damping = 0.06\nsegments = 1\nlength_m = 0.5\n";
    assert!(BASE_TARGET.contains(target));
    BASE_TARGET.replace(
        target,
        "[arm]\nhub_inertia_kg_m2 = 0.0423\nhub_radius_m = 0.0\nhub_friction_nms_per_rad = 0.0\n\
         [[arm.segment]]\nmass_kg = 0.0922\nlength_m = 0.5\ncom_m = 0.25\ninertia_kg_m2 = 0.00192\n\
         joint_stiffness_nm_per_rad = 101.6\njoint_damping_nms_per_rad = 0.1\n",
    )
}

/// The same with a link from material data (`[arm.beam]`).
fn base_beam() -> String {
    let target = "[arm]\ngain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\n\
                  resonance_damping = 0.06\nsegments = 1\nlength_m = 0.5\n";
    BASE_TARGET.replace(
        target,
        "[arm.beam]\nlength_m = 0.6\nflexural_rigidity_nm2 = 1.38\nmass_per_length_kg_m = 0.162\n\
         segments = 4\ntip_mass_kg = 0.02\ntip_inertia_kg_m2 = 2e-6\nhub_inertia_kg_m2 = 0.01\n\
         hub_radius_m = 0.02\ndamping_ratio = 0.02\n",
    )
}

/// The same with the transfer-function form (`[[arm.mode]]`, linear backend).
fn base_transfer_function() -> String {
    let target = "[arm]\ngain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\n\
                  resonance_damping = 0.06\nsegments = 1\nlength_m = 0.5\n";
    BASE_TARGET.replace(
        target,
        "[arm]\ngain = 20.0\n[[arm.mode]]\nantiresonance_rad_s = 115.0\nantiresonance_damping = 0.22\n\
         resonance_rad_s = 125.0\nresonance_damping = 0.06\n",
    )
}

/// The same with a `tune` table on the proposed controller (a place for its fields).
fn base_tune() -> String {
    BASE_TARGET.replace(
        "prefilter = \"auto\"\n",
        "prefilter = \"auto\"\ntune = { objective = \"settling\", bounds = { a = [0.6, 2.0] } }\n",
    )
}

fn bases() -> Vec<String> {
    vec![
        BASE_TARGET.to_owned(),
        base_physical(),
        base_beam(),
        base_transfer_function(),
        base_tune(),
    ]
}

/// Sets `path` (`a.b[].c`) in `doc` to `value`, the first array level at `index` and deeper
/// ones at 0; returns the field as the plan names it (`a.b[index].c`), or `None` when the
/// document has no such place.
fn set(doc: &mut toml::Table, path: &str, index: usize, value: toml::Value) -> Option<String> {
    let steps: Vec<&str> = path.split('.').collect();
    let mut named = Vec::new();
    let mut table = doc;
    let mut first_array = true;
    for (k, step) in steps.iter().enumerate() {
        let last = k + 1 == steps.len();
        if let Some(name) = step.strip_suffix("[]") {
            let i = if first_array { index } else { 0 };
            first_array = false;
            let item = table.get_mut(name)?.as_array_mut()?.get_mut(i)?;
            named.push(format!("{name}[{i}]"));
            table = item.as_table_mut()?;
        } else if last {
            table.insert((*step).to_owned(), value.clone());
            named.push((*step).to_owned());
        } else {
            table = table.get_mut(*step)?.as_table_mut()?;
            named.push((*step).to_owned());
        }
    }
    Some(named.join(".").replace(".[", "["))
}

fn is_integer(root: &Value, path: &str) -> bool {
    let pointer = schema::pointer_of(root, path).expect("field in the schema");
    let node = root.pointer(&pointer).expect("node");
    let ty = &node["type"];
    ty == "integer"
        || ty
            .as_array()
            .is_some_and(|t| t.contains(&Value::from("integer")))
}

fn value_of(x: f64, integer: bool, items: bool) -> toml::Value {
    let scalar = if integer {
        toml::Value::Integer(x as i64)
    } else {
        toml::Value::Float(x)
    };
    if items {
        toml::Value::Array(vec![scalar, toml::Value::Float(400.0)])
    } else {
        scalar
    }
}

#[test]
fn the_bases_are_valid_scenes() {
    let v = validator();
    for base in bases() {
        LoadedScene::from_text(base.clone(), Path::new("base.toml")).expect("the base plans");
        assert_eq!(errors(&v, &toml_to_json(&base)), Vec::<String>::new());
    }
}

#[test]
fn every_range_of_the_table_is_the_plans() {
    let root = schema::json_schema();
    let mut checked = 0;
    for field in fields::all() {
        let integer = is_integer(&root, field.path);
        let items = field.range == fields::Range::PositiveItems;
        for x in field.range.outside() {
            if integer && x < 0.0 {
                // Not representable in the field's type: serde refuses it (tested elsewhere).
                continue;
            }
            let mut refusals = Vec::new();
            let mut placed = false;
            for base in bases() {
                let doc: toml::Table = toml::from_str(&base).expect("base");
                for index in 0..2 {
                    let mut doc = doc.clone();
                    let Some(expected) =
                        set(&mut doc, field.path, index, value_of(x, integer, items))
                    else {
                        continue;
                    };
                    placed = true;
                    let text = toml::to_string(&doc).expect("TOML");
                    match LoadedScene::from_text(text, Path::new("range.toml")) {
                        Err(SceneError::Invalid { field: f, .. }) if f == expected => {
                            refusals.push(expected);
                        }
                        Err(e) => refusals.push(format!("other: {e}")),
                        Ok(_) => refusals.push("accepted".into()),
                    }
                }
            }
            assert!(placed, "{}: no base scene has a place for it", field.path);
            assert!(
                refusals
                    .iter()
                    .any(|r| !r.starts_with("other") && r != "accepted"),
                "{} = {x} (outside {:?}) must be refused naming the field: {refusals:?}",
                field.path,
                field.range
            );
            checked += 1;
        }
    }
    assert!(checked > 60, "{checked} range ends checked");
}

#[test]
fn every_example_of_the_table_fits_the_schema() {
    let v = validator();
    for field in fields::all() {
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("x = {}", field.example))
            .unwrap_or_else(|e| {
                panic!("{}: example {} is not TOML: {e}", field.path, field.example)
            })
            .remove("x")
            .expect("x");
        let mut fits = false;
        for base in bases() {
            let mut doc: toml::Table = toml::from_str(&base).expect("base");
            if set(&mut doc, field.path, 0, value.clone()).is_some() {
                let json = serde_json::to_value(&doc).expect("JSON");
                fits |= errors(&v, &json).is_empty();
            }
        }
        assert!(
            fits,
            "{}: example {} does not fit the schema",
            field.path, field.example
        );
    }
}

#[test]
fn every_shipped_scene_validates_against_the_schema() {
    let v = validator();
    for (path, text) in shipped_scenes() {
        let errs = errors(&v, &toml_to_json(&text));
        assert!(errs.is_empty(), "{}: {errs:?}", path.display());
    }
}

#[test]
fn wrong_scenes_fail_the_schema() {
    let v = validator();
    let good = BASE_TARGET;
    let wrong = [
        (
            "unknown field",
            good.replace("dt_s = 0.001", "dt_s = 0.001\nspeed = 3"),
        ),
        (
            "wrong type",
            good.replace("dt_s = 0.001", "dt_s = \"fast\""),
        ),
        ("zero time step", good.replace("dt_s = 0.001", "dt_s = 0.0")),
        (
            "damping ≥ 1",
            good.replace("damping = 0.15\ntorque", "damping = 1.5\ntorque"),
        ),
        (
            "unknown backend",
            good.replace("backend = \"linear\"", "backend = \"gpu\""),
        ),
        (
            "unknown controller kind",
            good.replace("kind = \"baseline\"", "kind = \"fuzzy_logic\""),
        ),
        (
            "negative delay",
            good.replace("input_s = 0.1", "input_s = -0.1"),
        ),
        ("missing [motor]", {
            let s = good.replace(
                "[motor]\nfreq_rad_s = 95.0\ndamping = 0.15\ntorque_limit_nm = 50.0\n",
                "",
            );
            assert_ne!(s, good);
            s
        }),
        (
            "zero substeps",
            good.replace("substeps = 2", "substeps = 0"),
        ),
        (
            "band edge ≤ 0",
            good.replace("[0.5, 400.0]", "[0.0, 400.0]"),
        ),
    ];
    for (what, text) in wrong {
        assert_ne!(text, good, "{what}: the edit applies");
        assert!(
            !errors(&v, &toml_to_json(&text)).is_empty(),
            "{what}: the schema must refuse it"
        );
    }
}

/// The tutorial's final scene, as shipped in `docs/scenes.md`.
fn tutorial_scene() -> String {
    let doc = std::fs::read_to_string(root_dir().join("docs/scenes.md")).expect("docs/scenes.md");
    let after = doc
        .split("<!-- tutorial: final scene -->")
        .nth(1)
        .expect("the tutorial's final-scene marker");
    let body = after
        .split("```toml\n")
        .nth(1)
        .and_then(|b| b.split("\n```").next())
        .expect("a toml block after the marker");
    body.to_owned()
}

#[test]
fn the_tutorials_final_scene_validates_plans_and_runs() {
    let text = tutorial_scene();
    assert_eq!(
        errors(&validator(), &toml_to_json(&text)),
        Vec::<String>::new()
    );
    let loaded = LoadedScene::from_text(text, Path::new("my_arm.toml"))
        .unwrap_or_else(|e| panic!("the tutorial's scene plans: {e}"));
    // Physical form: the arm the tutorial computes by hand (K ≈ 26.3, ω̃ = 120, ω ≈ 165.4 rad/s).
    let m = &loaded.plan.nominal;
    assert!((m.gain - 1.0 / 0.038).abs() < 1e-6, "K = {}", m.gain);
    let mode = m.modes.first().expect("one flexible mode");
    assert!((mode.antiresonance_rad_s - 120.0).abs() < 0.5, "{mode:?}");
    assert!((mode.resonance_rad_s - 165.4).abs() < 1.0, "{mode:?}");
    let phases = std::sync::Mutex::new(Vec::new());
    let record = |p: Phase<'_>| phases.lock().expect("lock").push(p.to_string());
    let run = run_scene(
        &loaded.plan,
        &RunOptions {
            threads: 2,
            phase: Some(&record),
            ..RunOptions::default()
        },
    )
    .expect("the tutorial's scene runs");
    // The progress phases: no identification (none in the scene), the design, each run once.
    let mut phases = phases.into_inner().expect("phases");
    assert_eq!(phases.first().map(String::as_str), Some("design"));
    phases.sort();
    assert_eq!(
        phases,
        [
            "design",
            "run 1/4: proposed × step",
            "run 2/4: proposed × load",
            "run 3/4: baseline × step",
            "run 4/4: baseline × load",
        ]
    );
    assert!(!run.expectations.is_empty());
    for e in &run.expectations {
        assert!(
            e.ok,
            "{}: value {}, limit {}",
            e.name,
            e.value_text(),
            e.limit_text()
        );
    }
}
