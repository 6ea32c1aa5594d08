//! The export of the scenario's designs (the tests of `flexarm-export` that need a scene):
//! the document of each built-in design, read back bit for bit, and its C code.

use std::path::Path;

use serde_json::{Value, json};

use flexarm_control::realtime::RealTimeController;
use flexarm_export::{
    ExportSpec, FORMAT, FORMAT_V1, ModelSource, controller_from_json, spec_from_json, to_c,
};
use flexarm_scenario::LoadedScene;
use flexarm_scenario::design::{ControllerDesign, design_controller};
use flexarm_scenario::exported::{exportable, to_json};

/// A scene with the proposed design (prefilter, ωd, a torque limit) and the baseline on a
/// whole-sample and a fractional-sample window (`delay_hat_s`), then the proposed design
/// without a prefilter.
const SCENE: &str = r#"
[sim]
dt_s = 0.001
duration_s = 10.0
backend = "linear"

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
name = "proposed"
a = 1.0
e = 2.0
f = 2.0
disturbance_freq_rad_s = 1.5
prefilter = "auto"
torque_limit_nm = 0.4

[[controller]]
kind = "baseline"
name = "baseline"
delay_hat_s = 0.2005

[[controller]]
kind = "proposed"
name = "proposed_no_prefilter"
a = 1.0
e = 2.0
f = 2.0
disturbance_freq_rad_s = 1.5
prefilter = "none"

[[case]]
name = "step"
kind = "step"
amplitude = 1.0
"#;

fn designs() -> Vec<ControllerDesign> {
    let loaded =
        LoadedScene::from_text(SCENE.into(), Path::new("export_test.toml")).expect("scene");
    let plan = &loaded.plan;
    plan.controllers
        .iter()
        .map(|c| design_controller(c, &plan.nominal, None, plan.sim.dt_s).expect("design"))
        .collect()
}

fn torques(c: &mut dyn RealTimeController) -> Vec<u64> {
    (0..20_000)
        .map(|k| {
            let t = k as f64 * 1e-3;
            c.step(
                1.0 + 0.2 * (0.9 * t).sin(),
                0.7 * (1.0 - (-t).exp()) + 0.01 * (31.0 * t).cos(),
            )
            .to_bits()
        })
        .collect()
}

#[test]
fn the_built_in_designs_round_trip_through_the_json_text_bit_for_bit() {
    for d in designs() {
        let doc = to_json(&d, 1e-3, &ModelSource::Nominal).expect("exportable");
        assert_eq!(doc["format"], FORMAT);
        assert_eq!(doc["controller"]["kind"], d.kind.name());
        assert_eq!(doc["model_source"]["kind"], "nominal");
        assert!(doc["design_parameters"].is_object(), "{}", d.name);
        let text = serde_json::to_string_pretty(&doc).expect("text");
        let back: Value = serde_json::from_str(&text).expect("parses");
        let mut c = controller_from_json(&back).expect("reads back");
        let mut want = d.controller(1e-3).expect("controller");
        assert_eq!(torques(want.as_mut()), torques(c.as_mut()), "{}", d.name);
    }
}

#[test]
fn the_json_holds_the_window_prefilter_and_design_parameters() {
    let ds = designs();
    let p = to_json(&ds[0], 1e-3, &ModelSource::Nominal).expect("proposed");
    let c = &p["controller"]["proposed"];
    assert_eq!(c["window"]["full_taps"], 200);
    assert_eq!(c["window"]["fraction"], 0.0);
    assert_eq!(c["prefilter"]["form"], "state_space");
    assert_eq!(c["torque_limit_nm"], 0.4);
    assert_eq!(p["design_parameters"]["params"]["delay_hat_s"], 0.2);
    assert_eq!(p["design_parameters"]["disturbance_freq_rad_s"], 1.5);
    assert!(p["design_parameters"]["c0_s"]["num"].is_array());
    assert!(
        p["design_parameters"]["c0_discretisation"]
            .as_str()
            .is_some_and(|t| t.starts_with("designed in discrete time")),
        "{}",
        p["design_parameters"]
    );
    assert_eq!(p["design_parameters"]["prefilter_discretisation"], "zoh");
    assert!(p["design_parameters"]["prefilter_s"].is_object());
    let plain = to_json(&ds[2], 1e-3, &ModelSource::Nominal).expect("proposed, no prefilter");
    assert_eq!(plain["controller"]["proposed"]["prefilter"], Value::Null);
    assert_eq!(plain["design_parameters"]["prefilter_s"], Value::Null);
    assert_eq!(
        plain["design_parameters"]["prefilter_discretisation"],
        Value::Null
    );
    let b = to_json(&ds[1], 1e-3, &ModelSource::Nominal).expect("baseline");
    assert_eq!(b["controller"]["baseline"]["window"]["full_taps"], 200);
    let frac = b["controller"]["baseline"]["window"]["fraction"]
        .as_f64()
        .expect("number");
    assert!((frac - 0.5).abs() < 1e-9, "{frac}");
    assert_eq!(b["design_parameters"]["tuning"]["theta_s"], 0.2005);
}

#[test]
fn a_version_1_document_reads_but_not_with_a_built_in_kind() {
    let mut doc = to_json(&designs()[0], 1e-3, &ModelSource::Nominal).expect("proposed");
    doc["format"] = json!(FORMAT_V1);
    let e = spec_from_json(&doc)
        .expect_err("v1 has no proposed kind")
        .to_string();
    assert!(
        e.contains(&format!(
            "controller kind \"proposed\" needs format {FORMAT}; a {FORMAT_V1} document has the kinds \"pid\" and \"lti\""
        )),
        "{e}"
    );
    doc["format"] = json!(FORMAT);
    doc["controller"]["kind"] = json!("fuzzy");
    let e = spec_from_json(&doc).expect_err("no such kind").to_string();
    assert!(e.contains("unknown controller kind \"fuzzy\""), "{e}");
    assert!(!e.contains("Some("), "{e}");
    let v1 = json!({
        "format": FORMAT_V1,
        "dt_s": 0.001,
        "controller": { "kind": "lti", "lti": {
            "dt_s": 0.001, "prefilter": null, "delay_samples": 2, "torque_limit_nm": null,
            "feedback": { "form": "transfer_function", "num": [0.5, 0.1], "den": [1.0, -0.9] }
        }}
    });
    assert!(controller_from_json(&v1).is_ok());
}

#[test]
fn a_mismatched_dt_or_a_broken_block_is_refused() {
    let mut doc = to_json(&designs()[1], 1e-3, &ModelSource::Nominal).expect("baseline");
    doc["dt_s"] = json!(0.002);
    let e = spec_from_json(&doc).expect_err("dt").to_string();
    assert!(e.contains("differs"), "{e}");
    let mut doc = to_json(&designs()[1], 1e-3, &ModelSource::Nominal).expect("baseline");
    doc["controller"]["baseline"]["m"]["b"] = json!([]);
    assert!(controller_from_json(&doc).is_err());
}

#[test]
fn the_c_code_has_fixed_size_rings_and_no_allocation() {
    for d in designs() {
        let spec = exportable(&d, 1e-3).expect("exportable");
        let (h, c) = to_c(&d.name, &spec, 1e-3).expect("C");
        assert!(h.contains(&format!("void {}_reset(", d.name)), "{h}");
        // The window of 200 whole taps, and a fractional one (201 samples) for the baseline.
        let ring = if d.name == "baseline" {
            "double win[201];"
        } else {
            "double win[200];"
        };
        assert!(h.contains(ring), "{}: {h}", d.name);
        for banned in ["malloc", "calloc", "#include <", " free("] {
            assert!(!c.contains(banned) && !h.contains(banned), "{banned}");
        }
    }
}

#[test]
fn a_transfer_function_block_in_a_built_in_design_is_not_written_as_c() {
    let spec = exportable(&designs()[0], 1e-3).expect("proposed");
    let ExportSpec::Proposed(mut s) = spec else {
        panic!("not proposed");
    };
    s.c0 = flexarm_control::realtime::DiscreteBlock::TransferFunction {
        num: vec![1.0],
        den: vec![1.0],
    };
    let e = to_c("proposed", &ExportSpec::Proposed(s), 1e-3)
        .expect_err("tf")
        .to_string();
    assert!(e.contains("`c0` is not a state-space block"), "{e}");
}
