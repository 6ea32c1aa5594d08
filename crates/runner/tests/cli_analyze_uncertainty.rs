//! `flexarm analyze uncertainty` run as a real binary: every ±20 % single-parameter
//! perturbation of the paper's plant passes test (23) for the proposed controller (Fig. 10);
//! with the flexible modes unmodelled and K, Td + 25 % the proposed controller passes and
//! the baseline fails at the resonance (Fig. 12); random combinations are seeded; large
//! variations do fail; the figures are written; bad flags exit 2.

use serde_json::Value;

use crate::common;

use common::{flexarm, success_json};

fn uncertainty(extra: &[&str]) -> Value {
    let mut args = vec!["analyze", "uncertainty"];
    args.extend_from_slice(extra);
    args.push("--json");
    success_json(&args)
}

fn cases(v: &Value) -> &Vec<Value> {
    v["single"].as_array().expect("single cases")
}

#[test]
fn every_twenty_percent_single_parameter_perturbation_passes() {
    let v = uncertainty(&[]);
    let single = cases(&v);
    assert_eq!(single.len(), 16);
    let mut params: Vec<&str> = single
        .iter()
        .map(|c| c["parameter"].as_str().expect("name"))
        .collect();
    params.dedup();
    assert_eq!(params.len(), 8, "{params:?}");
    for c in single {
        let factor = c["factor"].as_f64().expect("factor");
        assert!((factor - 0.8).abs() < 1e-12 || (factor - 1.2).abs() < 1e-12);
        assert_eq!(c["test"]["passed"], true, "{c}");
        assert!(c["test"]["min_ratio"].as_f64().expect("ratio") > 1.0);
    }
    assert_eq!(v["all_single_passed"], true);
    // ±20 % on K is |Δm| = 0.2 everywhere: the ratio is 5·min|1 + G|/|G| ... > 3.
    let k = &single[0];
    assert_eq!(k["parameter"], "gain");
    let r = k["test"]["min_ratio"].as_f64().expect("ratio");
    assert!(r > 3.0 && r < 4.5, "{r}");
}

#[test]
fn fig_12_passes_for_the_proposed_controller_and_fails_for_the_baseline() {
    let v = uncertainty(&[]);
    let m = &v["mismatch"];
    assert_eq!(m["plant"]["gain"], 25.0);
    assert!((m["plant"]["delay_s"].as_f64().expect("delay") - 0.25).abs() < 1e-12);
    let cases = m["cases"].as_array().expect("cases");
    assert_eq!(cases[0]["controller"], "proposed");
    assert_eq!(cases[0]["test"]["passed"], true, "{}", cases[0]);
    assert!(cases[0]["test"]["min_ratio"].as_f64().expect("ratio") > 1.5);
    assert_eq!(cases[1]["controller"], "baseline");
    assert_eq!(cases[1]["test"]["passed"], false, "{}", cases[1]);
    let w = cases[1]["test"]["worst_freq_rad_s"].as_f64().expect("freq");
    assert!(
        (w - 125.0).abs() < 5.0,
        "violated at the resonance, not at {w}"
    );
}

#[test]
fn large_variations_fail() {
    // ±90 %: |Δm| = 0.9 on K exceeds 1/|T0| near its minimum (≈ 0.73 at 2.3 rad/s).
    let v = uncertainty(&["--variation", "0.9"]);
    assert_eq!(v["all_single_passed"], false);
    assert!(
        cases(&v)
            .iter()
            .any(|c| c["parameter"] == "gain" && c["test"]["passed"] == false)
    );
}

#[test]
fn random_combinations_are_deterministic_for_a_seed() {
    let a = uncertainty(&["--random", "4", "--seed", "9"]);
    let b = uncertainty(&["--random", "4", "--seed", "9"]);
    let c = uncertainty(&["--random", "4", "--seed", "10"]);
    assert_eq!(a["random"], b["random"]);
    assert_ne!(a["random"]["cases"], c["random"]["cases"]);
    let list = a["random"]["cases"].as_array().expect("cases");
    assert_eq!(list.len(), 4);
    for case in list {
        let factors = case["factors"].as_object().expect("factors");
        assert_eq!(factors.len(), 8);
        for f in factors.values() {
            let f = f.as_f64().expect("factor");
            assert!((0.8..=1.2).contains(&f), "{f}");
        }
        assert!(case["test"]["passed"].is_boolean());
    }
}

#[test]
fn figures_are_written_with_curves_and_labels() {
    let dir = tempfile::tempdir().expect("temp dir");
    let svg = dir.path().join("fig10.svg");
    let v = uncertainty(&["--svg", svg.to_str().expect("utf-8"), "--random", "2"]);
    let second = dir.path().join("fig10-mismatch.svg");
    assert_eq!(
        v["svg_mismatch"].as_str(),
        Some(second.to_str().expect("utf-8"))
    );
    for (path, labels) in [
        (
            &svg,
            vec!["1/|T0(jω)|", "|Δm|, K ±20 %", "|Δm|, ζ1 ±20 %", "random"],
        ),
        (
            &second,
            vec!["1/|T0|, proposed (pass)", "1/|T0|, baseline (FAIL)"],
        ),
    ] {
        let text = std::fs::read_to_string(path).expect("svg written");
        assert!(text.starts_with("<svg") && text.trim_end().ends_with("</svg>"));
        assert!(text.contains("frequency ω (rad/s)") && text.contains("magnitude (1)"));
        for l in labels {
            assert!(
                text.contains(&l.replace('&', "&amp;")),
                "{}: missing {l}",
                path.display()
            );
        }
        let paths = text
            .lines()
            .filter(|l| l.starts_with("<path class=\"series\"") && l.matches('L').count() > 100)
            .count();
        assert!(paths >= 2, "{}: {paths} curves", path.display());
    }
}

#[test]
fn bad_flags_exit_2_naming_the_flag() {
    for (args, flag) in [
        (vec!["--variation", "1.5"], "--variation"),
        (vec!["--variation", "0"], "--variation"),
        (vec!["--random", "100000"], "--random"),
        (vec!["--mismatch", "-1"], "--mismatch"),
        (vec!["--freq-points", "3"], "--freq-points"),
        (vec!["--delay-hat", "0"], "--delay-hat"),
        (vec!["--seed", "x"], "--seed"),
    ] {
        let mut all = vec!["analyze", "uncertainty"];
        all.extend_from_slice(&args);
        let out = flexarm(&all);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag), "{args:?}: {err}");
    }
}

/// One question, one answer: `analyze uncertainty --scene` studies the model `flexarm
/// report` studies (the proposed design's identified model, not the paper's R0), states it,
/// and gives the same verdicts as report.json, with the settings report.json states.
#[test]
fn scene_study_gives_the_reports_verdicts_on_the_same_model() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rest = format!(
        "{}[[case]]\nname = \"step\"\nkind = \"step\"\n",
        common::both_controllers("identified")
    );
    let scene = common::write(
        dir.path(),
        "arm.toml",
        &common::paper_scene("linear", 10.0, 1, Some(40), &rest),
    );
    let s = scene.to_str().expect("utf-8");
    let out = dir.path().join("report");
    let o = flexarm(&["report", s, "--out", out.to_str().expect("utf-8")]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json")).expect("report.json"),
    )
    .expect("json");
    let u = &report["robustness"]["uncertainty"];
    let settings = &u["settings"];
    let flag = |k: &str| settings[k].to_string();
    let (variation, mismatch, points, random, seed) = (
        flag("variation"),
        flag("mismatch"),
        flag("freq_points"),
        flag("random"),
        flag("seed"),
    );
    let v = uncertainty(&[
        "--scene",
        s,
        "--variation",
        &variation,
        "--mismatch",
        &mismatch,
        "--freq-points",
        &points,
        "--random",
        &random,
        "--seed",
        &seed,
    ]);
    assert_eq!(
        v["verdicts"], u["verdicts"],
        "the same verdicts on the same model"
    );
    assert_eq!(v["verdicts"]["single"].as_array().map(Vec::len), Some(16));
    assert_eq!(v["verdicts"]["mismatch"].as_array().map(Vec::len), Some(2));
    // The model studied is the proposed design's model that ran, and it says so.
    let model = &v["model"];
    let design = report["designs"]
        .as_array()
        .expect("designs")
        .iter()
        .find(|d| d["name"] == "proposed")
        .expect("proposed design");
    assert_eq!(
        model["parameters"], design["model"],
        "P0 is the design's model"
    );
    let source = model["source"].as_str().expect("source");
    assert!(
        source.contains("identified model of “proposed”"),
        "{source}"
    );
    // The scene's arm: ζ̃1 = ζ1·ω̃1/ω1 = 0.06·115/125 = 0.0552 (identified to a few %),
    // not the paper's 0.22 that the flags' study uses (and states).
    let zeta_of = |m: &Value| {
        m["parameters"]["modes"][0]["antiresonance_damping"]
            .as_f64()
            .unwrap_or_else(|| panic!("no ζ̃1 in {m}"))
    };
    let zeta = zeta_of(model);
    let zeta_arm = 0.06 * 115.0 / 125.0;
    assert!((zeta - zeta_arm).abs() < 0.1 * zeta_arm, "ζ̃1 = {zeta}");
    let flags = uncertainty(&[]);
    let zeta_flags = zeta_of(&flags["model"]);
    assert!((zeta_flags - 0.22).abs() < 1e-12, "{zeta_flags}");
    assert!(
        flags["model"]["source"]
            .as_str()
            .is_some_and(|s| s.contains("paper's model")),
        "{}",
        flags["model"]
    );
    // The report's captions state the model too.
    let caption = report["figures"]
        .as_array()
        .expect("figures")
        .iter()
        .find(|f| f["file"] == "mismatch.svg")
        .and_then(|f| f["caption"].as_str())
        .expect("Fig. 12 caption");
    assert!(
        caption.contains("identified model of “proposed”") && caption.contains("ζ̃1 = "),
        "{caption}"
    );
    // And the table of the scene study names it.
    let o = flexarm(&["analyze", "uncertainty", "--scene", s]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("P0 = the identified model of “proposed”"),
        "{table}"
    );
    assert!(table.contains("ζ̃1 = "), "{table}");
}
