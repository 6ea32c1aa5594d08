//! Every scene in `scenes/` parses and validates; malformed scenes give one clear line
//! `file:line:col: `field`: message` pointing at the offending key.

use std::path::{Path, PathBuf};

use crate::common::scenes_dir;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::scene::{Backend, CaseKind, ControllerKind, ModelSource, Prefilter, Scene};

fn load(path: PathBuf) -> LoadedScene {
    LoadedScene::load(&path).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn every_scene_file_parses_and_validates() {
    let mut count = 0;
    for entry in std::fs::read_dir(scenes_dir()).expect("scenes/") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let loaded = load(path);
            assert!(!loaded.plan.controllers.is_empty() && !loaded.plan.cases.is_empty());
            count += 1;
        }
    }
    assert!(count >= 7, "expected the paper scenes, found {count}");
}

#[test]
fn paper_scene_is_the_paper_sized_arm() {
    let loaded = load(scenes_dir().join("paper.toml"));
    let scene = &loaded.scene;
    assert_eq!(scene.sim.backend, Backend::Rapier);
    let arm = &scene.arm;
    assert_eq!(
        (arm.gain, arm.antiresonance_rad_s, arm.resonance_rad_s),
        (Some(20.0), Some(115.0), Some(125.0))
    );
    assert_eq!((scene.motor.freq_rad_s, scene.motor.damping), (95.0, 0.15));
    assert!((scene.delay.total_s() - 0.2).abs() < 1e-12);
    assert_eq!(loaded.plan.delay_samples(), (100, 100));
    // The plan's nominal model is the paper's plant (eqs. 17-18 sized from the targets).
    let m = &loaded.plan.nominal;
    assert!((m.gain - 20.0).abs() < 1e-9 && (m.delay_s - 0.2).abs() < 1e-12);
    assert!((m.modes[0].antiresonance_rad_s - 115.0).abs() < 1e-6);
    assert_eq!(scene.controller[0].kind, ControllerKind::Proposed);
    assert_eq!(scene.controller[0].prefilter, Prefilter::Auto);
    assert_eq!(scene.controller[1].kind, ControllerKind::Baseline);
    let kinds: Vec<CaseKind> = scene.case.iter().map(|c| c.kind).collect();
    assert_eq!(
        kinds,
        [
            CaseKind::Step,
            CaseKind::ConstantDisturbance,
            CaseKind::SineDisturbance
        ]
    );
    assert_eq!(scene.case[2].freq_rad_s, Some(1.5));
}

#[test]
fn mismatch_scene_ignores_the_modes_with_a_larger_plant() {
    let scene = load(scenes_dir().join("fig11_mismatch.toml")).scene;
    assert_eq!(scene.arm.gain, Some(25.0));
    assert!((scene.delay.total_s() - 0.25).abs() < 1e-12);
    for c in &scene.controller {
        assert_eq!(c.model, ModelSource::Explicit);
        assert!(c.ignore_flexible_modes);
        assert_eq!((c.gain_hat, c.delay_hat_s), (Some(20.0), Some(0.2)));
    }
    let detuned = load(scenes_dir().join("fig8_9_detuned_gain.toml")).scene;
    assert_eq!(detuned.controller[0].gain_hat, Some(28.5));
    let four = load(scenes_dir().join("four_segments.toml"));
    assert_eq!(four.scene.arm.segments, Some(4));
    assert_eq!(four.plan.plant.arm.segments.len(), 4);
}

const GOOD: &str = r#"[sim]
dt_s = 0.001
duration_s = 10.0

[arm]
gain = 20.0
antiresonance_rad_s = 115.0
resonance_rad_s = 125.0
resonance_damping = 0.06

[motor]
freq_rad_s = 95.0
damping = 0.15

[delay]
input_s = 0.1
output_s = 0.1

[[controller]]
kind = "proposed"
name = "p"
disturbance_freq_rad_s = 1.5

[[case]]
name = "step"
kind = "step"
"#;

/// Parses `text` and returns the single-line error message.
fn error_of(text: &str) -> String {
    let err = LoadedScene::from_text(text.to_string(), Path::new("bad.toml"))
        .expect_err("must be refused");
    let msg = err.to_string();
    assert_eq!(msg.lines().count(), 1, "one line: {msg}");
    msg
}

/// 1-based (line, col) of the first occurrence of `needle` in `text`.
fn pos(text: &str, needle: &str) -> (usize, usize) {
    let at = text.find(needle).expect("needle");
    let line = text[..at].matches('\n').count() + 1;
    let col = at - text[..at].rfind('\n').map_or(0, |i| i + 1) + 1;
    (line, col)
}

#[test]
fn the_good_scene_parses() {
    let scene = LoadedScene::from_text(GOOD.to_string(), Path::new("good.toml"))
        .expect("good")
        .scene;
    assert_eq!(scene.sim.substeps, 4);
    assert_eq!(scene.case[0].amplitude, 1.0);
}

#[test]
fn wrong_type_names_the_field_and_position() {
    let text = GOOD.replace("dt_s = 0.001", "dt_s = \"fast\"");
    let msg = error_of(&text);
    let (line, col) = pos(&text, "\"fast\"");
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:{col}: `sim.dt_s`:")),
        "{msg}"
    );
    assert!(msg.contains("invalid type"), "{msg}");
}

#[test]
fn unknown_field_is_refused_with_the_allowed_names() {
    let text = GOOD.replace("damping = 0.15", "damping = 0.15\ndampnig = 0.2");
    let msg = error_of(&text);
    let (line, col) = pos(&text, "dampnig");
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:{col}: `motor.dampnig`:")),
        "{msg}"
    );
    assert!(
        msg.contains("unknown field") && msg.contains("freq_rad_s"),
        "{msg}"
    );
}

#[test]
fn missing_section_is_named() {
    let text = GOOD.replace("[motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n", "");
    let msg = error_of(&text);
    assert!(msg.starts_with("bad.toml:1:1: `motor`:"), "{msg}");
    assert!(msg.contains("missing field `motor`"), "{msg}");
}

#[test]
fn negative_inertia_points_at_the_segment() {
    let text = GOOD.replace(
        "gain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\nresonance_damping = 0.06\n",
        "hub_inertia_kg_m2 = 0.042\n\n[[arm.segment]]\nmass_kg = 0.1\nlength_m = 0.5\ninertia_kg_m2 = 0.002\njoint_stiffness_nm_per_rad = 100.0\njoint_damping_nms_per_rad = 0.01\n\n[[arm.segment]]\nmass_kg = 0.1\nlength_m = 0.5\ninertia_kg_m2 = -0.002\njoint_stiffness_nm_per_rad = 100.0\njoint_damping_nms_per_rad = 0.01\n",
    );
    let msg = error_of(&text);
    let (line, col) = pos(&text, "inertia_kg_m2 = -0.002");
    assert!(
        msg.starts_with(&format!(
            "bad.toml:{line}:{col}: `arm.segment[1].inertia_kg_m2`:"
        )),
        "{msg}"
    );
    assert!(msg.contains("must be finite and > 0"), "{msg}");
    // And the same file with a positive inertia (and stiff joints, so that the first
    // anti-resonance lies above the drive pair) is a valid physical arm.
    let fixed = text.replace("-0.002", "0.002").replace(
        "joint_stiffness_nm_per_rad = 100.0",
        "joint_stiffness_nm_per_rad = 1000.0",
    );
    let loaded = LoadedScene::from_text(fixed, Path::new("ok.toml")).expect("physical arm");
    assert_eq!(loaded.plan.plant.arm.segments.len(), 2);
}

#[test]
fn delay_that_is_not_whole_samples_is_refused() {
    let text = GOOD.replace("output_s = 0.1", "output_s = 0.1005");
    let msg = error_of(&text);
    let (line, col) = pos(&text, "output_s");
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:{col}: `delay.output_s`:")),
        "{msg}"
    );
    assert!(msg.contains("whole number of samples"), "{msg}");
}

#[test]
fn non_positive_disturbance_frequency_is_refused() {
    for bad in ["0.0", "-1.5"] {
        let text = GOOD.replace(
            "disturbance_freq_rad_s = 1.5",
            &format!("disturbance_freq_rad_s = {bad}"),
        );
        let msg = error_of(&text);
        let (line, col) = pos(&text, "disturbance_freq_rad_s");
        assert!(
            msg.starts_with(&format!(
                "bad.toml:{line}:{col}: `controller[0].disturbance_freq_rad_s`:"
            )),
            "{msg}"
        );
        assert!(msg.contains("> 0"), "{msg}");
    }
}

#[test]
fn mixed_or_missing_arm_forms_are_explained() {
    let text = GOOD.replace("gain = 20.0", "gain = 20.0\nhub_inertia_kg_m2 = 0.04");
    let msg = error_of(&text);
    assert!(msg.contains("`arm.gain`") && msg.contains("mixed"), "{msg}");
    let text = GOOD.replace(
        "gain = 20.0\nantiresonance_rad_s = 115.0\nresonance_rad_s = 125.0\nresonance_damping = 0.06\n",
        "",
    );
    let msg = error_of(&text);
    let (line, col) = pos(&text, "arm]");
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:{}: `arm`:", col)),
        "{msg}"
    );
    assert!(msg.contains("either the physical form"), "{msg}");
}

#[test]
fn wrong_enum_value_lists_the_allowed_ones() {
    let text = GOOD.replace("kind = \"step\"", "kind = \"ramp\"");
    let msg = error_of(&text);
    let (line, col) = pos(&text, "\"ramp\"");
    assert!(
        msg.starts_with(&format!("bad.toml:{line}:{col}: `case[0].kind`:")),
        "{msg}"
    );
    assert!(msg.contains("sine_disturbance"), "{msg}");
    let text = GOOD.replace("name = \"p\"", "name = \"p\"\nprefilter = \"fast\"");
    let msg = error_of(&text);
    assert!(
        msg.contains("`controller[0].prefilter`") && msg.contains("\"auto\""),
        "{msg}"
    );
}

#[test]
fn cross_references_are_checked() {
    let text = format!("{GOOD}\n[[expect]]\ncontroller = \"p\"\nfaster_than = \"baseline\"\n");
    let msg = error_of(&text);
    assert!(
        msg.contains("`expect[0].faster_than`") && msg.contains("\"p\""),
        "{msg}"
    );
    let text = GOOD.replace("name = \"p\"", "name = \"p\"\nmodel = \"identified\"");
    let msg = error_of(&text);
    assert!(
        msg.contains("`controller[0].model`") && msg.contains("experiment"),
        "{msg}"
    );
    let text = GOOD.replace("name = \"p\"", "name = \"p\"\ntr_s = 3.3");
    let msg = error_of(&text);
    assert!(
        msg.contains("`controller[0].tr_s`") && msg.contains("baseline"),
        "{msg}"
    );
}

#[test]
fn unreadable_file_is_an_io_error() {
    let err = Scene::load("/no/such/scene.toml").expect_err("missing file");
    assert!(
        err.to_string()
            .starts_with("/no/such/scene.toml: cannot read"),
        "{err}"
    );
}

/// Extreme values are shown in scientific notation, not as hundreds of digits.
#[test]
fn tiny_and_huge_values_are_shown_short() {
    let tiny = GOOD.replace("resonance_rad_s = 125.0", "resonance_rad_s = 1e-300");
    let msg = error_of(&tiny);
    assert!(
        msg.contains("`arm.resonance_rad_s`: is 1e-300; must be > antiresonance_rad_s = 115"),
        "{msg}"
    );
    let huge = GOOD.replace("gain = 20.0", "gain = -1e300");
    let msg = error_of(&huge);
    assert!(msg.contains("is -1e300;"), "{msg}");
    assert!(msg.len() < 300, "{msg}");
}
