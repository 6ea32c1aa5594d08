//! `flexarm design` run as a real binary: the paper's design prints the recomputed reference
//! values (`docs/paper-reference.md`) in its JSON, the Fig. 11 mismatch stays stable, and bad flags
//! give one clear message with exit code 2.

use serde_json::Value;

use crate::common;

use common::{flexarm, num, success_json};

const PAPER: [&str; 12] = [
    "design",
    "--gain",
    "20",
    "--delay",
    "0.2",
    "--a",
    "1",
    "--e",
    "2",
    "--f",
    "2",
    "--disturbance-frequency",
];

fn design_json(extra: &[&str]) -> Value {
    let mut args: Vec<&str> = PAPER.to_vec();
    args.push("1.5");
    args.extend_from_slice(extra);
    args.push("--json");
    success_json(&args)
}

#[test]
fn paper_design_json_matches_reference() {
    let v = design_json(&[]);
    assert!((num(&v, "q.b") - 3.87892).abs() < 1e-4 * 3.87892);
    assert!((num(&v, "q.c") - 0.98651).abs() < 1e-4);
    assert!((num(&v, "q.d") - 2.4).abs() < 1e-4 * 2.4);
    let zeros = v["c0"]["zeros"].as_array().expect("zeros");
    let poles = v["c0"]["poles"].as_array().expect("poles");
    assert_eq!((zeros.len(), poles.len()), (3, 3));
    let has = |list: &Vec<Value>, re: f64, im: f64| {
        list.iter().any(|z| {
            (z[0].as_f64().expect("re") - re).abs() < 1e-4
                && (z[1].as_f64().expect("im") - im).abs() < 1e-4
        })
    };
    assert!(has(zeros, -0.35724, 0.0) && has(zeros, -0.22993, 1.04624));
    assert!(has(poles, 0.13738, 0.0) && has(poles, 0.37077, -1.66558));
    assert!((num(&v, "prefilter_tau_s") - 1.0 / 0.35724).abs() < 1e-3);
    assert!((num(&v, "margins.gain") / 2.996 - 1.0).abs() < 0.01);
    assert!((num(&v, "margins.gain_db") - 20.0 * 2.996f64.log10()).abs() < 0.1);
    assert!((num(&v, "margins.phase_deg") - 46.92).abs() < 0.3);
    assert!((num(&v, "margins.delay_s") - 0.2647).abs() < 0.002);
    assert!((num(&v, "margins.vector") - 0.6263).abs() < 0.002);
    let crossings = v["margins"]["crossings"].as_array().expect("crossings");
    let gain: Vec<&Value> = crossings.iter().filter(|c| c["kind"] == "gain").collect();
    assert_eq!(gain.len(), 1, "one gain crossing");
    assert!((num(gain[0], "freq_rad_s") - 3.094).abs() < 0.01);
    assert!(
        crossings
            .iter()
            .any(|c| c["kind"] == "phase" && (num(c, "freq_rad_s") - 9.53).abs() < 0.05)
    );
    assert_eq!(v["stable"], Value::Bool(true));
    assert!((num(&v, "setpoint.settling_time_s") - 7.19).abs() < 0.15);
    assert!(num(&v, "setpoint.overshoot_pct") < 0.5);
}

#[test]
fn no_prefilter_overshoots_like_t0_alone() {
    let v = design_json(&["--no-prefilter"]);
    assert_eq!(v["prefilter_tau_s"], Value::Null);
    assert!((num(&v, "setpoint.settling_time_s") - 7.61).abs() < 0.15);
    assert!((num(&v, "setpoint.overshoot_pct") - 18.6).abs() < 1.0);
}

#[test]
fn detuned_gain_hat_has_larger_margins() {
    let mut args: Vec<&str> = PAPER.to_vec();
    args[2] = "28.5";
    args.extend_from_slice(&["1.5", "--plant-gain", "20", "--json"]);
    let out = flexarm(&args);
    assert!(out.status.success());
    let v: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!((num(&v, "margins.vector") - 0.7161).abs() < 0.002);
    assert!((num(&v, "margins.gain") / 4.269 - 1.0).abs() < 0.01);
    assert!((num(&v, "margins.delay_s") - 0.3365).abs() < 0.002);
}

#[test]
fn fig11_mismatch_is_stable_with_reported_margins() {
    let v = design_json(&[
        "--ignore-flexible-modes",
        "--plant-gain",
        "25",
        "--plant-delay",
        "0.25",
    ]);
    assert_eq!(v["stable"], Value::Bool(true));
    assert!((num(&v, "margins.vector") - 0.422).abs() < 0.002);
    assert!((num(&v, "margins.gain") / 1.92 - 1.0).abs() < 0.01);
    assert!((num(&v, "margins.phase_deg") - 33.9).abs() < 0.3);
    assert!((num(&v, "margins.delay_s") - 0.160).abs() < 0.002);
    assert!(v["setpoint"]["settling_time_s"].is_number());
}

#[test]
fn human_table_names_the_margins() {
    let mut args: Vec<&str> = PAPER.to_vec();
    args.push("1.5");
    let out = flexarm(&args);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for word in ["b = 3.87", "phase (deg)", "vector", "stable", "settling"] {
        assert!(text.contains(word), "missing {word:?} in\n{text}");
    }
}

#[test]
fn bad_flags_exit_2_with_a_clear_message() {
    let too_long = common::paper_design_args(&["--duration", "1e5"]);
    let cases: [(&[&str], &str); 5] = [
        (&["design", "--gain", "20"], "required"),
        (
            &[
                "design",
                "--gain",
                "-1",
                "--delay",
                "0.2",
                "--a",
                "1",
                "--e",
                "2",
                "--f",
                "2",
                "--disturbance-frequency",
                "1.5",
            ],
            "gain_hat",
        ),
        (
            &[
                "design",
                "--gain",
                "20",
                "--delay",
                "0.2",
                "--a",
                "1",
                "--e",
                "2",
                "--f",
                "2",
                "--disturbance-frequency",
                "0",
            ],
            "disturbance_freq_rad_s",
        ),
        (
            &[
                "design",
                "--gain",
                "20",
                "--delay",
                "0.2",
                "--a",
                "1",
                "--e",
                "2",
                "--f",
                "2",
                "--disturbance-frequency",
                "1.5",
                "--plant-delay",
                "0.2005",
            ],
            "whole number",
        ),
        (
            // 1e8 samples: refused before the simulation (it took 2 min and 9.4 GB).
            &too_long,
            "--duration = 100000 s at --dt = 0.001 s is 1.000e8 samples; at most 10000000",
        ),
    ];
    for (args, needle) in cases {
        let out = flexarm(args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(needle),
            "{args:?}: stderr {err:?} lacks {needle:?}"
        );
        assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    }
}

/// `design` uses the adaptive grid: every crossing and summary margin equals the dense
/// reference grid's to 1e-6 relative (the paper's design, the detuned K̂ = 28.5, ε = 1e-3,
/// the Fig. 11 mismatch).
#[test]
fn margins_equal_the_dense_grid() {
    use flexarm_control::PlantModel;
    use flexarm_control::analysis::{FreqGrid, OpenLoop};
    use flexarm_control::design::{DesignParams, Prefilter, R0Hat, SmithDesign};
    let rel = |a: f64, b: f64| (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-12);
    // (extra flags, K̂, plant K, plant Td, models the modes, ε)
    type Case<'a> = (&'a [&'a str], f64, f64, f64, bool, f64);
    let cases: [Case; 4] = [
        (&[], 20.0, 20.0, 0.2, true, 1e-4),
        (&["--plant-gain", "20"], 28.5, 20.0, 0.2, true, 1e-4),
        (&["--epsilon", "1e-3"], 20.0, 20.0, 0.2, true, 1e-3),
        (
            &[
                "--ignore-flexible-modes",
                "--plant-gain",
                "25",
                "--plant-delay",
                "0.25",
            ],
            20.0,
            25.0,
            0.25,
            false,
            1e-4,
        ),
    ];
    for (extra, gain_hat, plant_gain, plant_delay, modes, eps) in cases {
        let gain = gain_hat.to_string();
        let mut args: Vec<&str> = PAPER.to_vec();
        args[2] = &gain;
        args.push("1.5");
        args.extend_from_slice(extra);
        args.push("--json");
        let v = success_json(&args);
        let plant = PlantModel {
            gain: plant_gain,
            delay_s: plant_delay,
            ..PlantModel::paper()
        };
        let params = DesignParams {
            gain_hat,
            r0_hat: modes.then(|| R0Hat::from_model(&PlantModel::paper())),
            epsilon_s: eps,
            prefilter: Prefilter::Auto,
            ..DesignParams::paper()
        };
        let d = SmithDesign::new(&params).expect("design");
        let dense = OpenLoop::from_plant(&plant, &d.c1())
            .expect("loop")
            .margins(&FreqGrid::default())
            .expect("dense");
        assert!(
            rel(num(&v, "margins.vector"), dense.vector_margin),
            "{extra:?}"
        );
        assert!(
            rel(num(&v, "margins.gain"), dense.gm().expect("gm")),
            "{extra:?}"
        );
        assert!(
            rel(num(&v, "margins.phase_deg"), dense.pm_deg().expect("pm")),
            "{extra:?}"
        );
        assert!(
            rel(num(&v, "margins.delay_s"), dense.dm_s().expect("dm")),
            "{extra:?}"
        );
        let crossings = v["margins"]["crossings"].as_array().expect("crossings");
        assert_eq!(
            crossings.len(),
            dense.gain_crossings.len() + dense.phase_crossings.len(),
            "{extra:?}"
        );
        for g in &dense.gain_crossings {
            assert!(
                crossings.iter().any(|c| c["kind"] == "gain"
                    && rel(c["freq_rad_s"].as_f64().unwrap_or(0.0), g.freq_rad_s)
                    && rel(c["margin"].as_f64().unwrap_or(0.0), g.phase_margin_deg)),
                "{extra:?}: {g:?}"
            );
        }
        for p in &dense.phase_crossings {
            assert!(
                crossings.iter().any(|c| c["kind"] == "phase"
                    && rel(c["freq_rad_s"].as_f64().unwrap_or(0.0), p.freq_rad_s)
                    && rel(c["margin"].as_f64().unwrap_or(0.0), p.gain_margin)),
                "{extra:?}: {p:?}"
            );
        }
    }
}
