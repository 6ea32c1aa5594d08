//! `flexarm tune` run as a real binary: the paper scene's tuned design settles at least 30 %
//! faster than the paper's and `flexarm design` / `flexarm analyze uncertainty` re-check its
//! constraints; the Fig. 11 scene's tuned controller is stable on the true plant and passes
//! the mismatch test; the result is deterministic for a seed; an infeasible VM floor exits 2
//! naming the constraint and the best VM; `--write-scene` writes a scene that runs the
//! tuned values; bad flags exit 2 with the flag named.

use serde_json::Value;

mod common;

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
