//! `flexarm tune` run as a real binary: the paper scene's tuned design settles at least 30 %
//! faster than the paper's and `flexarm design` / `flexarm analyze uncertainty` re-check its
//! constraints; the Fig. 11 scene's tuned controller is stable on the true plant and passes
//! the mismatch test; the result is deterministic for a seed; an infeasible VM floor exits 2
//! naming the constraint and the best VM; `--write-scene` writes a scene that runs the
//! tuned values; bad flags exit 2 with the flag named.

use serde_json::Value;

use crate::common;

use common::{flexarm, num, success_json};

fn scene(name: &str) -> String {
    format!("{}/../../scenes/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn tune_json(extra: &[&str]) -> Value {
    let mut args = vec!["tune"];
    args.extend_from_slice(extra);
    args.push("--json");
    success_json(&args)
}

#[test]
fn paper_tuned_is_faster_and_rechecked_by_design_and_uncertainty() {
    // The identification on the linear twin of the paper's arm (the same plant model).
    let paper = scene("paper.toml");
    let v = tune_json(&[
        &paper,
        "--backend",
        "linear",
        "--pm-min-deg",
        "45",
        "--gm-min",
        "2.5",
    ]);
    assert_eq!(v["feasible"], Value::Bool(true));
    let ts = num(&v, "best.settling_time_s");
    assert!(ts <= 4.98, "tuned settling {ts} s");
    let (a, e, f) = (num(&v, "best.a"), num(&v, "best.e"), num(&v, "best.f"));
    let (a, e, f) = (a.to_string(), e.to_string(), f.to_string());
    let d = success_json(&[
        "design",
        "--gain",
        "20",
        "--delay",
        "0.2",
        "--a",
        &a,
        "--e",
        &e,
        "--f",
        &f,
        "--disturbance-frequency",
        "1.5",
        "--json",
    ]);
    assert_eq!(d["stable"], Value::Bool(true));
    assert!(num(&d, "margins.vector") >= 0.6, "{d}");
    assert!(num(&d, "margins.gain") >= 2.5, "{d}");
    assert!(num(&d, "margins.phase_deg") >= 45.0, "{d}");
    assert!(num(&d, "setpoint.settling_time_s") <= 4.98, "{d}");
    let u = success_json(&[
        "analyze",
        "uncertainty",
        "--a",
        &a,
        "--e",
        &e,
        "--f",
        &f,
        "--json",
    ]);
    assert_eq!(u["all_single_passed"], Value::Bool(true), "{u}");
    assert!(num(&v, "best.mismatch_ratio") > 1.0);
    assert!(v["evaluations"].as_u64().unwrap_or(0) > 50);
}

#[test]
fn fig11_tuned_is_stable_on_the_true_plant_passes_the_mismatch_test_and_is_deterministic() {
    let fig11 = scene("fig11_mismatch.toml");
    let v = tune_json(&[&fig11, "--max-evaluations", "200", "--seed", "3"]);
    assert_eq!(v["feasible"], Value::Bool(true));
    assert_eq!(v["best"]["stable"], Value::Bool(true));
    assert!(num(&v, "best.mismatch_ratio") > 1.0);
    assert_eq!(v["model"]["gain"], 25.0);
    assert_eq!(v["design_model"]["gain"], 20.0);
    assert_eq!(
        v["design_model"]["models_flexible_modes"],
        Value::Bool(false)
    );
    let (a, e, f) = (num(&v, "best.a"), num(&v, "best.e"), num(&v, "best.f"));
    let (a, e, f) = (a.to_string(), e.to_string(), f.to_string());
    let d = success_json(&[
        "design",
        "--gain",
        "20",
        "--delay",
        "0.2",
        "--a",
        &a,
        "--e",
        &e,
        "--f",
        &f,
        "--disturbance-frequency",
        "1.5",
        "--ignore-flexible-modes",
        "--plant-gain",
        "25",
        "--plant-delay",
        "0.25",
        "--json",
    ]);
    assert_eq!(d["stable"], Value::Bool(true));
    let again = tune_json(&[&fig11, "--max-evaluations", "200", "--seed", "3"]);
    assert_eq!(again["best"], v["best"]);
    assert_eq!(again["evaluations"], v["evaluations"]);
}

#[test]
fn an_infeasible_vm_floor_exits_2_naming_it_and_the_best_vm() {
    let out = flexarm(&[
        "tune",
        &scene("fig11_mismatch.toml"),
        "--vm-min",
        "0.95",
        "--max-evaluations",
        "60",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("vm_min = 0.95 cannot be met"), "{err}");
    // The VM reported is the best among designs meeting every other constraint: below
    // the floor, or the floor would have been met.
    let tail = "the best VM among the designs meeting the other constraints is ";
    let at = err.find(tail).unwrap_or_else(|| panic!("{err}")) + tail.len();
    let best: f64 = err[at..]
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(best > 0.3 && best < 0.95, "{err}");
    let n: usize = err
        .rsplit('(')
        .next()
        .and_then(|t| t.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!(n <= 60, "{n} designs for a budget of 60: {err}");
}

#[test]
fn write_scene_writes_a_scene_with_the_tuned_controller() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("tuned.toml");
    let out_s = out.to_str().expect("utf-8");
    let v = tune_json(&[
        &scene("fig11_mismatch.toml"),
        "--max-evaluations",
        "40",
        "--write-scene",
        out_s,
    ]);
    let text = std::fs::read_to_string(&out).expect("written");
    let doc: toml::Table = text.parse().expect("TOML");
    let c = &doc["controller"][0];
    assert_eq!(c["a"].as_float(), v["best"]["a"].as_f64());
    assert_eq!(c["f"].as_float(), v["best"]["f"].as_f64());
    let check = flexarm(&["check", out_s]);
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
}

#[test]
fn bad_flags_exit_2_with_the_flag_named() {
    let fig11 = scene("fig11_mismatch.toml");
    for (flags, needle) in [
        (vec!["--objective", "fast"], "--objective"),
        (vec!["--bounds", "a=2:1"], "--bounds"),
        (vec!["--bounds", "g=1:2"], "--bounds"),
        (vec!["--vm-min", "1.5"], "--vm-min"),
        (vec!["--pareto", "1"], "--pareto"),
        (vec!["--controller", "baseline"], "--controller"),
    ] {
        let mut args = vec!["tune", fig11.as_str()];
        args.extend(flags.iter().copied());
        let out = flexarm(&args);
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{flags:?}: {err}");
    }
}

/// A scene running one proposed controller (`a`, `e`, `f` and the model of a tuning's JSON,
/// `model = "explicit"`) on the paper's arm with gain `20·gain_factor` and delay
/// `0.2 s + delay_samples` ms: the tuned controller on a changed plant.
fn perturbed_scene(v: &Value, gain_factor: f64, delay_samples: i32) -> String {
    let m = &v["design_model"];
    let mode = &m["modes"][0];
    format!(
        r#"[sim]
dt_s = 0.001
substeps = 4
duration_s = 40.0
seed = 1
backend = "linear"

[arm]
gain = {gain}
antiresonance_rad_s = 115.0
resonance_rad_s = 125.0
resonance_damping = 0.06
segments = 1
length_m = 0.5

[motor]
freq_rad_s = 95.0
damping = 0.15

[delay]
input_s = {input_s}
output_s = 0.1

[sensor]
noise_std_rad_s = 0.0

[[controller]]
kind = "proposed"
name = "tuned"
model = "explicit"
gain_hat = {gain_hat}
delay_hat_s = {delay_hat_s}
motor_freq_rad_s = {w0}
motor_damping = {z0}
flexible_modes = [{{ antiresonance_rad_s = {wa}, antiresonance_damping = {za}, resonance_rad_s = {wr}, resonance_damping = {zr} }}]
a = {a}
e = {e}
f = {f}
disturbance_freq_rad_s = 1.5

[[case]]
name = "step"
kind = "step"
amplitude = 1.0
start_s = 0.0
"#,
        gain = 20.0 * gain_factor,
        input_s = (100 + delay_samples) as f64 * 1e-3,
        gain_hat = m["gain"],
        delay_hat_s = m["delay_s"],
        w0 = m["motor"]["freq_rad_s"],
        z0 = m["motor"]["damping"],
        wa = mode["antiresonance_rad_s"],
        za = mode["antiresonance_damping"],
        wr = mode["resonance_rad_s"],
        zr = mode["resonance_damping"],
        a = v["best"]["a"],
        e = v["best"]["e"],
        f = v["best"]["f"],
    )
}

/// Issue 25 item 6: the default `flexarm tune scenes/paper.toml` (identification on the
/// linear twin) settles in ≤ 5 s, and `flexarm run` of the tuned controller on the arm with
/// its gain 1 % and 2 % off and its delay one sample off settles within 10 % of its run on
/// the nominal arm; the JSON reports the objective on each neighbour and the worst over
/// the nominal value.
#[test]
fn paper_default_tune_survives_a_change_of_the_arm_run_by_the_runner() {
    let v = tune_json(&[&scene("paper.toml"), "--backend", "linear"]);
    assert_eq!(v["feasible"], Value::Bool(true));
    assert_eq!(
        v["spec"]["neighbourhood"]["nominal_only"],
        Value::Bool(false)
    );
    let nominal_tuner = num(&v, "best.settling_time_s");
    assert!(nominal_tuner <= 5.0, "tuned settling {nominal_tuner} s");
    let neighbours = v["best"]["neighbours"].as_array().expect("neighbours");
    assert_eq!(neighbours.len(), 6, "{v}");
    let worst = neighbours
        .iter()
        .filter_map(|n| n["objective"].as_f64())
        .fold(nominal_tuner, f64::max);
    assert_eq!(num(&v, "best.objective"), worst);
    assert_eq!(num(&v, "best.nominal_objective"), nominal_tuner);
    assert_eq!(
        num(&v, "best.objective_worst_over_nominal"),
        worst / nominal_tuner
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out");
    let out_s = out.to_str().expect("utf-8");
    let settling = |gain_factor: f64, delay_samples: i32| {
        let path = dir
            .path()
            .join(format!("k{gain_factor}_d{delay_samples}.toml"));
        std::fs::write(&path, perturbed_scene(&v, gain_factor, delay_samples)).expect("write");
        let r = success_json(&[
            "run",
            path.to_str().expect("utf-8"),
            "--out",
            out_s,
            "--json",
        ]);
        num(&r["runs"][0], "settling_time_s")
    };
    let nominal = settling(1.0, 0);
    assert!(nominal <= 5.0, "run on the nominal arm: {nominal} s");
    for (k, d) in [
        (0.98, 0),
        (0.99, 0),
        (1.01, 0),
        (1.02, 0),
        (1.0, -1),
        (1.0, 1),
    ] {
        let ts = settling(k, d);
        assert!(
            ts <= 1.1 * nominal,
            "K ×{k}, Td {d:+} samples: {ts} s vs {nominal} s nominal"
        );
    }
}

#[test]
fn nominal_only_tunes_without_neighbours_and_bad_neighbourhoods_are_named() {
    let fig11 = scene("fig11_mismatch.toml");
    let v = tune_json(&[&fig11, "--max-evaluations", "40", "--nominal-only"]);
    assert_eq!(
        v["spec"]["neighbourhood"]["nominal_only"],
        Value::Bool(true)
    );
    assert_eq!(v["best"]["neighbours"], Value::Array(Vec::new()));
    assert_eq!(v["best"]["objective"], v["best"]["nominal_objective"]);
    for (flags, needle) in [
        (vec!["--neighbourhood-gain", "0.7"], "--neighbourhood-gain"),
        (
            vec!["--neighbourhood-delay-samples", "21"],
            "--neighbourhood-delay-samples",
        ),
        (
            vec!["--nominal-only", "--neighbourhood-gain", "0.01"],
            "--neighbourhood-gain",
        ),
    ] {
        let mut args = vec!["tune", fig11.as_str()];
        args.extend(flags.iter().copied());
        let out = flexarm(&args);
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{flags:?}: {err}");
    }
}
