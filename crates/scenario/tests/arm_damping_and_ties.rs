//! The fuzzer's arm repros (fixtures/arm/): an undamped arm is refused at the field the scene
//! wrote, with why and what works; the `[arm.beam]` default damping is accepted; a resonance
//! and an anti-resonance equal to round-off (a mode the hub does not move) leave the nominal
//! model instead of refusing the scene, and the model is still the arm's.

use std::path::{Path, PathBuf};

use flexarm_plant::LinearModel;
use flexarm_scenario::LoadedScene;
use nalgebra::Complex;

fn fixture(name: &str) -> (String, PathBuf) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/arm")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
    (text, path)
}

fn plan(text: &str, path: &Path) -> LoadedScene {
    LoadedScene::from_text(text.to_string(), path).unwrap_or_else(|e| panic!("{e}"))
}

fn refusal(text: &str, path: &Path) -> String {
    match LoadedScene::from_text(text.to_string(), path) {
        Ok(_) => panic!("{}: must be refused", path.display()),
        Err(e) => e.to_string(),
    }
}

/// Largest relative gap between the plan's nominal model and the chain's own complex solve
/// (motor · arm, hub rate, delay excluded), at frequencies across and between the modes.
fn model_vs_chain(loaded: &LoadedScene) -> f64 {
    let lm = LinearModel::new(&loaded.plan.plant).expect("linear model");
    let pm = &loaded.plan.nominal;
    let mut freqs = vec![0.5, 5.0, 50.0, 95.0, 300.0, 1000.0, 1e4];
    for m in &pm.modes {
        freqs.extend([m.antiresonance_rad_s, m.resonance_rad_s]);
    }
    freqs
        .iter()
        .map(|&w| {
            let exact = lm.delay_free_freq_response(w);
            let model = pm.freq_response(w) * Complex::from_polar(1.0, w * pm.delay_s);
            (model - exact).norm() / exact.norm()
        })
        .fold(0.0, f64::max)
}

#[test]
fn undamped_target_arm_is_refused_at_resonance_damping() {
    let (text, path) = fixture("target_zero_damping.toml");
    let msg = refusal(&text, &path);
    assert!(
        msg.contains("`arm.resonance_damping`") && msg.contains("must be in (0, 1)"),
        "{msg}"
    );
    assert!(
        msg.contains("marginally stable poles of the controller"),
        "{msg}"
    );
    assert!(
        !msg.contains("modes[0]"),
        "names a field the user never wrote: {msg}"
    );
    let line = text[..text.find("resonance_damping = 0.0").expect("field")]
        .matches('\n')
        .count()
        + 1;
    assert!(msg.contains(&format!(":{line}:")), "{msg}");
    // What the message suggests works.
    let damped = text.replace("resonance_damping = 0.0", "resonance_damping = 0.001");
    let loaded = plan(&damped, &path);
    let m = loaded.plan.nominal.modes[0];
    assert!(
        m.resonance_damping > 0.0 && m.antiresonance_damping > 0.0,
        "{m:?}"
    );
}

#[test]
fn beam_default_damping_is_accepted_and_zero_refused() {
    let (text, path) = fixture("beam_default_damping.toml");
    assert!(!text.contains("damping_ratio"));
    let loaded = plan(&text, &path);
    let continuum = loaded.plan.continuum.as_ref().expect("beam form");
    let w1 = continuum.resonances_rad_s[0];
    // Default ζ1 = 0.02 at the continuum's first resonance.
    assert!((continuum.damping_at(w1) - 0.02).abs() < 1e-12);
    for m in &loaded.plan.nominal.modes {
        assert!(
            m.antiresonance_damping > 0.0 && m.resonance_damping > 0.0,
            "{m:?}"
        );
    }
    let err = model_vs_chain(&loaded);
    assert!(err < 1e-6, "{err}");
    let zero = text.replace("[arm.beam]\n", "[arm.beam]\ndamping_ratio = 0.0\n");
    let msg = refusal(&zero, &path);
    assert!(
        msg.contains("`arm.beam.damping_ratio`") && msg.contains("must be in (0, 1)"),
        "{msg}"
    );
}

#[test]
fn undamped_physical_arm_is_refused_at_the_joint_dampers() {
    let (text, path) = fixture("physical_zero_damping.toml");
    let msg = refusal(&text, &path);
    assert!(
        msg.contains("`arm.segment[0].joint_damping_nms_per_rad`")
            && msg.contains("every joint_damping_nms_per_rad is 0")
            && msg.contains("damping > 0"),
        "{msg}"
    );
    assert!(!msg.contains("modes[0]"), "{msg}");
    // One damped joint damps every mode of this chain (non-proportional damping).
    let one = text.replacen(
        "joint_damping_nms_per_rad = 0.0",
        "joint_damping_nms_per_rad = 0.088",
        1,
    );
    let loaded = plan(&one, &path);
    assert_eq!(loaded.plan.nominal.modes.len(), 3);
    for m in &loaded.plan.nominal.modes {
        assert!(
            m.antiresonance_damping > 0.0 && m.resonance_damping > 0.0,
            "{m:?}"
        );
    }
}

#[test]
fn physical_round_off_tie_is_accepted_and_matches_the_chain() {
    let (text, path) = fixture("physical_interlace_roundoff.toml");
    let loaded = plan(&text, &path);
    let pm = &loaded.plan.nominal;
    // Five segments; the modes at 730.19 and 1786.18 rad/s have zero and pole pairs equal to
    // 3e-9 and 1e-12 and are left out.
    assert_eq!(pm.modes.len(), 3, "{pm}");
    pm.validate().expect("interlaced");
    let err = model_vs_chain(&loaded);
    assert!(err < 1e-6, "{err}");
}

#[test]
fn paper_arm_in_many_segments_is_accepted_on_linear() {
    let (text, path) = fixture("target_segments20.toml");
    for n in [20, 24, 32, 40, 64] {
        let scene = text.replace("segments = 20", &format!("segments = {n}"));
        let loaded = plan(&scene, &path);
        let pm = &loaded.plan.nominal;
        pm.validate().unwrap_or_else(|e| panic!("{n}: {e}"));
        assert!(!pm.modes.is_empty() && pm.modes.len() < n, "{n}: {pm}");
        assert!(
            (pm.modes[0].resonance_rad_s - 125.0).abs() < 1e-6,
            "{n}: {pm}"
        );
        let err = model_vs_chain(&loaded);
        assert!(err < 1e-6, "{n} segments: {err}");
    }
}
