//! The export from plain inputs only: control's discrete controllers and the facts of a
//! design, without the scenario layer.

use flexarm_control::realtime::{DiscreteBaseline, PidSpec, RealTimeController};
use flexarm_control::{BaselineTuning, PlantModel};
use flexarm_export::{
    DesignKind, Error, ExportSpec, ExportedDesign, FORMAT, ModelSource, controller_from_json,
    spec_from_json, spec_to_json, to_c,
};
use serde_json::{Value, json};

const DT_S: f64 = 1e-3;

fn torques(c: &mut dyn RealTimeController) -> Vec<u64> {
    (0..5_000)
        .map(|k| {
            let t = k as f64 * DT_S;
            c.step(1.0 + 0.2 * (0.9 * t).sin(), 0.7 * (1.0 - (-t).exp()))
                .to_bits()
        })
        .collect()
}

fn facts<'a>(name: &'a str, kind: DesignKind<'a>, model: &'a PlantModel) -> ExportedDesign<'a> {
    ExportedDesign {
        name,
        kind,
        design_json: json!({ "name": name, "design": { "kind": "given" } }),
        model,
        margins_json: Some(json!({ "gain_margin": 2.5, "closed_loop_stable": true })),
        stable: Some(true),
    }
}

#[test]
fn a_baseline_document_carries_the_given_facts_and_reads_back_bit_for_bit() {
    let model = PlantModel::paper();
    let tuning = BaselineTuning::default_for(model.gain, model.delay_s).expect("tuning");
    let run = DiscreteBaseline::new(&tuning, DT_S, Some(0.5)).expect("discrete");
    let spec = ExportSpec::Baseline(run.to_discrete());
    let design = facts("baseline", DesignKind::Baseline(&tuning), &model);
    let doc = spec_to_json(&design, &spec, DT_S, &ModelSource::Nominal).expect("document");
    assert_eq!(doc["format"], FORMAT);
    assert_eq!(doc["name"], "baseline");
    assert_eq!(doc["controller"]["kind"], "baseline");
    assert_eq!(doc["design"], design.design_json);
    assert_eq!(
        doc["margins"],
        json!({ "gain_margin": 2.5, "closed_loop_stable": true })
    );
    assert_eq!(doc["stable"], true);
    assert_eq!(doc["model"]["gain"], 20.0);
    assert_eq!(doc["model_source"]["kind"], "nominal");
    assert_eq!(doc["design_parameters"]["m_discretisation"], "tustin");
    assert!(doc["design_parameters"]["tuning"].is_object());
    let text = serde_json::to_string_pretty(&doc).expect("text");
    let back: Value = serde_json::from_str(&text).expect("parses");
    let mut read = controller_from_json(&back).expect("reads back");
    let mut want = DiscreteBaseline::new(&tuning, DT_S, Some(0.5)).expect("discrete");
    assert_eq!(torques(&mut want), torques(read.as_mut()));
}

#[test]
fn a_pid_has_no_design_parameters_and_its_c_has_the_three_functions() {
    let model = PlantModel::paper();
    let pid = PidSpec {
        kp: 0.05,
        ki: 0.01,
        kd: 0.0,
        tf_s: 0.01,
        b: 1.0,
        c: 1.0,
        torque_limit_nm: Some(0.4),
        tt_s: None,
    };
    let spec = ExportSpec::Pid(pid);
    let mut design = facts("pi", DesignKind::Other, &model);
    design.margins_json = None;
    design.stable = None;
    let doc = spec_to_json(&design, &spec, DT_S, &ModelSource::Explicit).expect("document");
    assert_eq!(doc["design_parameters"], Value::Null);
    assert_eq!(doc["margins"], Value::Null);
    assert_eq!(doc["stable"], Value::Null);
    assert_eq!(doc["model_source"]["kind"], "explicit");
    let (spec_back, dt_s) = spec_from_json(&doc).expect("reads back");
    assert_eq!(spec_back, spec);
    assert_eq!(dt_s.to_bits(), DT_S.to_bits());
    let (h, c) = to_c("pi", &spec, DT_S).expect("C");
    for f in ["pi_init(", "pi_reset(", "pi_step("] {
        assert!(h.contains(f) && c.contains(f), "{f}");
    }
    assert!(h.contains(FORMAT), "{h}");
}

#[test]
fn a_name_that_is_not_a_c_identifier_and_another_format_are_refused_by_name() {
    let pid = ExportSpec::Pid(PidSpec {
        kp: 0.05,
        ki: 0.0,
        kd: 0.0,
        tf_s: 0.01,
        b: 1.0,
        c: 1.0,
        torque_limit_nm: None,
        tt_s: None,
    });
    let e = to_c("2nd-pi", &pid, DT_S).expect_err("not an identifier");
    assert!(matches!(e, Error::Export { .. }), "{e:?}");
    assert!(
        e.to_string()
            .starts_with("export: controller name `2nd-pi` is not a C identifier"),
        "{e}"
    );
    let e = spec_from_json(&json!({ "format": "something/9" })).expect_err("format");
    assert!(e.to_string().contains("(field `format`)"), "{e}");
}
