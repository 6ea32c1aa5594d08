//! What a fuzz campaign found between `check` and `run`, each fixed so that the check says
//! what the run needs, naming the scene's own fields: the fewest identification periods that
//! work (3), the lines a fit needs counted as the excitation really has them (distinct
//! harmonics) for fixed and `"auto"` orders, dense lines only around what the band holds,
//! the backend-dependent limits of the backend that runs (`--backend`), the explicit model's
//! default drive pair and its delay > 0, and delay messages in the user's field names.

use std::path::Path;

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::plan::ModelPlan;
use flexarm_scenario::scene::SceneError;

/// The paper-sized arm on the linear backend with an experiment (the fuzz campaign's base).
const BASE: &str = r#"
[sim]
dt_s = 0.001
substeps = 4
duration_s = 5.0
seed = 1
backend = "linear"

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

[delay]
input_s = 0.1
output_s = 0.1

[identification]
mode = "experiment"
band_rad_s = [0.5, 400.0]
lines = 80
periods = 4
amplitude_nm = 0.05
modes = 1
seed = 7

[[controller]]
kind = "proposed"
name = "proposed"
model = "identified"
disturbance_freq_rad_s = 1.5

[[controller]]
kind = "baseline"
name = "baseline"
model = "nominal"
tr_s = 3.3

[[case]]
name = "step"
kind = "step"
"#;

/// A 33-bar beam (above rapier's 32-segment limit) with a PID: plans on the linear backend.
const BEAM33: &str = r#"
[sim]
dt_s = 0.001
substeps = 4
duration_s = 2.0
seed = 3
backend = "rapier"

[arm.beam]
length_m = 0.6
flexural_rigidity_nm2 = 1.38
mass_per_length_kg_m = 0.162
segments = 33
tip_mass_kg = 0.02
tip_inertia_kg_m2 = 2e-6
hub_inertia_kg_m2 = 0.01
hub_radius_m = 0.02
damping_ratio = 0.02

[motor]
freq_rad_s = 95.0
damping = 0.15

[delay]
input_s = 0.005
output_s = 0.005

[[controller]]
kind = "pid"
name = "pid"
model = "nominal"
kp = 0.01

[[case]]
name = "step"
kind = "step"
"#;

fn plan(text: &str) -> Result<LoadedScene, SceneError> {
    LoadedScene::from_text(text.to_string(), Path::new("fuzz.toml"))
}

/// The refusal's field and message.
fn refused(text: &str) -> (String, String) {
    match plan(text) {
        Err(SceneError::Invalid { field, message, .. }) => (field, message),
        Err(e) => panic!("not a located refusal: {e}"),
        Ok(_) => panic!("accepted: {text}"),
    }
}

fn accepted(text: &str) -> LoadedScene {
    plan(text).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn two_periods_are_refused_with_the_users_value_and_the_true_minimum() {
    let (field, message) = refused(&BASE.replace("periods = 4", "periods = 2"));
    assert_eq!(field, "identification.periods", "{message}");
    assert!(
        message.contains("is 2") && message.contains("≥ 3"),
        "{message}"
    );
    assert!(
        message.contains("transient") && message.contains("two measured periods"),
        "{message}"
    );
    let three = accepted(&BASE.replace("periods = 4", "periods = 3"));
    let ident = three.plan.ident.expect("experiment");
    assert_eq!(ident.excitation.periods, 2, "two measured periods");
}

#[test]
fn auto_order_needs_the_lines_of_its_smallest_trial() {
    for lines in [1, 3] {
        let text = BASE
            .replace("lines = 80", &format!("lines = {lines}"))
            .replace("modes = 1", "modes = \"auto\"");
        let (field, message) = refused(&text);
        assert_eq!(field, "identification.lines", "{message}");
        assert!(
            message.contains(&format!("is {lines}")) && message.contains("at least 4"),
            "{message}"
        );
    }
    let text = BASE
        .replace("lines = 80", "lines = 4")
        .replace("modes = 1", "modes = \"auto\"");
    accepted(&text);
    // modes = 0 keeps its own rule (4 lines), named at `modes`.
    let (field, message) = refused(
        &BASE
            .replace("lines = 80", "lines = 3")
            .replace("modes = 1", "modes = 0"),
    );
    assert_eq!(field, "identification.modes", "{message}");
}

#[test]
fn the_check_counts_the_distinct_lines_the_run_gets() {
    // three_segments.toml asks for 120 lines; the excitation (and so the FRF) has 111: the
    // low log-spaced lines (half of them, the other half dense around the drive and the
    // fitted modes) round to the same harmonics of the 10 s period.
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/three_segments.toml");
    let loaded = LoadedScene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    let spec = loaded.plan.ident.expect("experiment").excitation;
    let ms = flexarm_ident::Multisine::shared(spec).expect("excitation");
    assert_eq!(ms.harmonics().len(), 111);
    // A band of six harmonics (2..=7 of 2π/10 s): 8 lines asked for are 6 lines, too few
    // for one mode (4·1 + 4 = 8); the count asked for alone passed before.
    let narrow = BASE
        .replace("band_rad_s = [0.5, 400.0]", "band_rad_s = [1.0, 4.5]")
        .replace("lines = 80", "lines = 8");
    let (field, message) = refused(&narrow);
    assert_eq!(field, "identification.modes", "{message}");
    assert!(
        message.contains("lines = 8 excite 6 distinct lines"),
        "{message}"
    );
    // "auto" needs 4: six are enough, three (harmonics 2..=4) are not.
    accepted(&narrow.replace("modes = 1", "modes = \"auto\""));
    let (field, message) = refused(
        &narrow
            .replace("[1.0, 4.5]", "[1.0, 2.6]")
            .replace("modes = 1", "modes = \"auto\""),
    );
    assert_eq!(field, "identification.lines", "{message}");
    assert!(message.contains("excites 3 distinct line(s)"), "{message}");
    // Enough distinct lines for "auto": its highest order is what they can identify.
    let wide = accepted(&BASE.replace("modes = 1", "modes = \"auto\""));
    assert!(matches!(
        wide.plan.ident.expect("experiment").order,
        flexarm_ident::ModelOrder::Auto { max_modes } if max_modes >= 1
    ));
}

#[test]
fn dense_lines_go_only_around_what_the_band_holds_on_either_side() {
    // Band above the drive pair (ω0 = 95): only the mode's dense lines, around its
    // anti-resonance (115 rad/s) and resonance (125 rad/s).
    let above = accepted(&BASE.replace("[0.5, 400.0]", "[100.0, 400.0]"));
    let spec = above.plan.ident.expect("experiment").excitation;
    assert_eq!(spec.dense.len(), 2, "{:?}", spec.dense);
    assert!(
        (spec.dense[0].center_rad_s - 115.0).abs() < 1e-6,
        "{:?}",
        spec.dense
    );
    assert!(
        (spec.dense[1].center_rad_s - 125.0).abs() < 1e-6,
        "{:?}",
        spec.dense
    );
    // Above both: none, every line log-spaced.
    let far = accepted(&BASE.replace("[0.5, 400.0]", "[200.0, 400.0]"));
    let spec = far.plan.ident.expect("experiment").excitation;
    assert!(spec.dense.is_empty() && spec.n_lines == 80, "{spec:?}");
    // Below both: none either.
    let below = accepted(
        &BASE
            .replace("[0.5, 400.0]", "[0.5, 50.0]")
            .replace("modes = 1", "modes = 0"),
    );
    let spec = below.plan.ident.expect("experiment").excitation;
    assert!(spec.dense.is_empty() && spec.n_lines == 80, "{spec:?}");
    // Inside: the drive, the anti-resonance and the resonance, a sixth of the lines each
    // (half of them dense), the other half log-spaced.
    let inside = accepted(BASE);
    let spec = inside.plan.ident.expect("experiment").excitation;
    assert_eq!(spec.dense.len(), 3);
    assert!(
        spec.dense.iter().all(|d| d.n_lines == 13),
        "{:?}",
        spec.dense
    );
    assert_eq!(spec.n_lines, 40);
}

#[test]
fn the_segment_limit_is_the_running_backends() {
    let (field, message) = refused(BEAM33);
    assert_eq!(field, "arm.beam.segments", "{message}");
    assert!(message.contains("rapier backend"), "{message}");
    let path = Path::new("beam33.toml");
    let linear = LoadedScene::from_text_on(BEAM33.to_string(), path, Some(Backend::Linear))
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(linear.plan.sim.backend, Backend::Linear);
    assert_eq!(linear.plan.plant.arm.segments.len(), 33);
    // And the other way: a linear scene run on rapier is held to rapier's limit.
    let on_linear = BEAM33.replace("backend = \"rapier\"", "backend = \"linear\"");
    accepted(&on_linear);
    match LoadedScene::from_text_on(on_linear, path, Some(Backend::Rapier)) {
        Err(SceneError::Invalid { field, .. }) => assert_eq!(field, "arm.beam.segments"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn explicit_model_takes_the_nominal_drive_pair_by_default() {
    let text = BASE.replace(
        "model = \"identified\"",
        "model = \"explicit\"\ngain_hat = 18.0\ndelay_hat_s = 0.2",
    );
    let loaded = accepted(&text);
    let ModelPlan::Explicit(m) = &loaded.plan.controllers[0].model else {
        panic!("explicit");
    };
    assert_eq!(m.motor.freq_rad_s, 95.0);
    assert_eq!(m.motor.damping, 0.15);
    assert_eq!(m.gain, 18.0);
    // Given, it is used.
    let given = accepted(&text.replace(
        "delay_hat_s = 0.2",
        "delay_hat_s = 0.2\nmotor_freq_rad_s = 90.0",
    ));
    let ModelPlan::Explicit(m) = &given.plan.controllers[0].model else {
        panic!("explicit");
    };
    assert_eq!((m.motor.freq_rad_s, m.motor.damping), (90.0, 0.15));
}

#[test]
fn a_zero_model_delay_is_refused_at_the_field_the_user_wrote() {
    // delay_hat_s = 0 on the designs that need a delay: named, with the range.
    for (kind, index) in [("proposed", 0), ("baseline", 1)] {
        let text = BASE
            .replace(
                "model = \"identified\"",
                "model = \"explicit\"\ngain_hat = 20.0\ndelay_hat_s = 0.2",
            )
            .replace(
                &format!("name = \"{kind}\"\nmodel = \""),
                &format!("name = \"{kind}\"\ndelay_hat_s = 0.0\nmodel = \""),
            );
        let text = if kind == "proposed" {
            text.replace("delay_hat_s = 0.2", "")
        } else {
            text
        };
        let (field, message) = refused(&text);
        assert_eq!(
            field,
            format!("controller[{index}].delay_hat_s"),
            "{message}"
        );
        assert!(message.contains("is 0; must be > 0"), "{message}");
        assert!(!message.contains("theta_s"), "{message}");
    }
    // No delay in the plant and none given: named at `delay`, about the user's fields.
    let text = BASE
        .replace("input_s = 0.1", "input_s = 0.0")
        .replace("output_s = 0.1", "output_s = 0.0");
    let (field, message) = refused(&text);
    assert_eq!(field, "delay", "{message}");
    assert!(message.contains("input_s + output_s is 0 s"), "{message}");
    assert!(
        !message.contains("invalid parameter `delay_hat_s`"),
        "{message}"
    );
    // A PID has no such need.
    let pid = text.replace(
        "kind = \"proposed\"\nname = \"proposed\"\nmodel = \"identified\"\ndisturbance_freq_rad_s = 1.5",
        "kind = \"pid\"\nname = \"proposed\"\nmodel = \"nominal\"\nkp = 0.01",
    );
    let (field, _) = refused(&pid);
    assert_eq!(field, "delay", "the baseline still needs it");
    let pid_only = pid.replace(
        "[[controller]]\nkind = \"baseline\"\nname = \"baseline\"\nmodel = \"nominal\"\ntr_s = 3.3\n",
        "",
    );
    accepted(&pid_only);
}

#[test]
fn a_delay_below_one_sample_is_named_as_the_scene_spells_it() {
    for field in ["input_s", "output_s"] {
        let text = BASE.replace(&format!("{field} = 0.1"), &format!("{field} = 1e-12"));
        let (f, message) = refused(&text);
        assert_eq!(f, format!("delay.{field}"), "{message}");
        assert!(!message.contains("_delay_s"), "{message}");
        assert!(message.contains("at least one sample"), "{message}");
    }
}
