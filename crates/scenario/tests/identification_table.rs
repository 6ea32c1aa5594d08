//! The identification as a user sees it: per parameter the continuous nominal, the simulated
//! plant's own value (from the integrator, not fitted), their shift, the identified value,
//! σ and `err/σ` against the simulated plant; every mode listed (over-damped ones as real
//! pairs) with what the design keeps; the order chosen from the data; the paper's exact
//! plant (transfer-function form) on the linear backend only.

use std::path::{Path, PathBuf};

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{
    self, IdentOutcome, RunOptions, design_modes_json, identification_json, run_scene,
};

fn scene(name: &str) -> LoadedScene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name);
    LoadedScene::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn identify(loaded: &LoadedScene, backend: Backend) -> IdentOutcome {
    pipeline::identify(&loaded.plan, backend, None)
        .unwrap_or_else(|e| panic!("{}: {e}", loaded.path.display()))
        .expect("not interrupted")
}

/// Every identified row: `|err|/σ` against the simulated plant below `limit`, and the
/// JSON carries the row with its standard error.
fn assert_consistent(name: &str, ident: &IdentOutcome, limit: f64) -> f64 {
    let t = &ident.table;
    let worst = t.max_err_sigmas().expect("an experiment ran");
    assert!(worst < limit, "{name}: max err/σ {worst:.3} ≥ {limit}\n{t}");
    let v = identification_json(ident);
    let rows = v["parameters"].as_array().expect("parameters[]");
    assert_eq!(rows.len(), t.rows.len());
    for r in rows.iter().filter(|r| !r["identified"].is_null()) {
        assert!(r["std_err"].as_f64().is_some_and(|s| s > 0.0), "{r}");
        assert!(r["err_sigmas"].is_number(), "{r}");
    }
    assert!(v["simulated"]["modes"].is_array());
    worst
}

#[test]
fn paper_scene_on_rapier_is_within_five_sigma_of_the_simulated_arm() {
    let loaded = scene("paper.toml");
    let ident = identify(&loaded, Backend::Rapier);
    let worst = assert_consistent("paper.toml (rapier)", &ident, 5.0);
    eprintln!("paper.toml rapier: max err/σ {worst:.3}\n{}", ident.table);
    // The simulated column is the integrator's, not the continuous model: the resonance
    // is lower by about 9e-4 relative at 1 ms and 4 substeps.
    let r = ident.table.row("modes[0].resonance_rad_s").expect("row");
    let shift = r.shift_rel.expect("shift");
    assert!((shift / -8.95e-4 - 1.0).abs() < 0.01, "shift {shift:e}");
    let v = identification_json(&ident);
    assert!(
        v["simulated_reference"]
            .as_str()
            .is_some_and(|s| s.contains("integrator"))
    );
}

/// The physical-form arms on rapier, noise-free: within 5 σ of the simulated plant too. Two
/// biases had put them at 14 σ: the three-segment arm's first mode (`ζω` ≈ 1/s) left
/// `e^{-10}` of its start-up transient in the first measured 10 s period (now the plan drops
/// as many periods as the slowest pole needs to decay by 1e-12), and the chains' geometric
/// nonlinearity (joints off the hub axis) grows with the square of the torque (the scenes
/// now excite at 0.002 N·m instead of 0.02).
#[test]
fn physical_arms_on_rapier_are_within_five_sigma_of_the_simulated_arm() {
    for name in ["two_segments.toml", "three_segments.toml"] {
        let loaded = scene(name);
        let spec = &loaded.plan.ident.as_ref().expect("experiment").excitation;
        // As many whole periods as the slowest pole needs to decay by 1e-12 after the delay
        // (the period is planned from the modes: two lines per half-power band).
        let nominal = &loaded.plan.nominal;
        let rate = flexarm_ident::slowest_decay_rate_per_s(nominal).expect("a decaying pole");
        let needed_s = nominal.delay_s + (1e12f64).ln() / rate;
        let t = spec.transient_periods as f64;
        assert!(
            t * spec.period_s >= needed_s && (t - 1.0) * spec.period_s < needed_s,
            "{name}: {t} periods of {} s for {needed_s} s",
            spec.period_s
        );
        let ident = identify(&loaded, Backend::Rapier);
        let worst = assert_consistent(name, &ident, 5.0);
        eprintln!("{name} rapier: max err/σ {worst:.3}\n{}", ident.table);
        let order = ident.order.as_ref().expect("order");
        assert_eq!(order.n_modes, loaded.plan.nominal.modes.len(), "{name}");
    }
}

#[test]
fn auto_order_on_the_linear_twin_finds_one_mode_and_reports_the_alternatives() {
    let loaded = scene("paper.toml");
    let mut plan = loaded.plan.clone();
    let id = plan.ident.as_mut().expect("experiment");
    id.order = flexarm_ident::ModelOrder::Auto { max_modes: 4 };
    let ident = pipeline::identify(&plan, Backend::Linear, None)
        .expect("identify")
        .expect("not interrupted");
    let order = ident.order.as_ref().expect("order");
    assert_eq!(order.n_modes, 1, "{:?}", order.tried);
    assert!(order.tried.len() >= 2, "{:?}", order.tried);
    let v = identification_json(&ident);
    assert_eq!(v["order"]["n_modes"], 1);
    assert_eq!(v["order"]["rule"], "noise_floor");
    assert!(v["order"]["tried"][0]["reduced_chi2"].is_number());
    // The linear twin is the exact ZOH of the continuous model: no shift.
    let r = ident.table.row("modes[0].resonance_rad_s").expect("row");
    assert_eq!(r.shift_rel, Some(0.0));
    assert_consistent("paper.toml (linear, auto)", &ident, 5.0);
}

#[test]
fn four_segments_lists_every_mode_and_says_which_the_design_uses() {
    let loaded = scene("four_segments.toml");
    let ident = IdentOutcome::nominal_only(loaded.plan.nominal.clone());
    assert_eq!(ident.table.modes.len(), 4);
    let over: Vec<usize> = ident
        .table
        .modes
        .iter()
        .filter(|m| m.overdamped)
        .map(|m| m.index)
        .collect();
    assert_eq!(over, [2, 3]);
    let text = ident.table.to_string();
    assert!(text.contains("mode 4: over-damped"), "{text}");
    let v = identification_json(&ident);
    assert_eq!(v["modes"].as_array().map(Vec::len), Some(4));
    assert_eq!(v["modes"][3]["kind"], "over_damped");
    assert!(v["modes"][3]["poles"]["real_roots_rad_s"][1].is_number());
    let d = design_modes_json(&loaded.plan.nominal);
    assert_eq!(d["kept"], serde_json::json!([0, 1]));
    assert_eq!(d["omitted"].as_array().map(Vec::len), Some(2));
    let summary = d["summary"].as_str().expect("summary");
    assert!(summary.starts_with("modes 3–4 over-damped"), "{summary}");
    assert!(summary.contains("% (phase <"), "{summary}");
}

/// The identify JSON of four_segments also says what its `model = "identified"` designs
/// use: the one fitted mode (nominal mode 1), nominal modes 2–4 not fitted.
#[test]
fn four_segments_identify_json_names_the_modes_an_identified_design_uses() {
    let loaded = scene("four_segments.toml");
    let ident = identify(&loaded, Backend::Rapier);
    let v = identification_json(&ident);
    let d = &v["design_modes_identified"];
    assert_eq!(d["kept"], serde_json::json!([0]), "{d}");
    assert_eq!(d["nominal_index"], serde_json::json!([0]), "{d}");
    assert_eq!(d["not_fitted"], serde_json::json!([1, 2, 3]), "{d}");
    assert!(d["summary"].is_string(), "{d}");
    assert_eq!(v["modes"].as_array().map(Vec::len), Some(4));
}

#[test]
fn paper_exact_plant_runs_on_the_linear_backend_and_refuses_rapier() {
    let loaded = scene("paper_exact.toml");
    let tf = loaded.plan.transfer_function.as_ref().expect("tf form");
    assert_eq!(tf.modes[0].antiresonance_damping, 0.22);
    assert_eq!(tf.modes[0].resonance_damping, 0.06);
    let err = loaded
        .check_backend(Backend::Rapier)
        .expect_err("rapier refused")
        .to_string();
    assert!(
        err.contains("paper_exact.toml:") && err.contains("`arm.mode`"),
        "{err}"
    );
    assert!(
        pipeline::identify(&loaded.plan, Backend::Rapier, None).is_err(),
        "the pipeline refuses it too"
    );
    let run = run_scene(
        &loaded.plan,
        &RunOptions {
            backend: Some(Backend::Linear),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("runs");
    let get = |c: &str, k: &str| {
        run.runs
            .iter()
            .find(|r| r.controller == c && r.case == k)
            .map(|r| r.metrics.clone())
            .expect("run")
    };
    let near = |what: &str, got: Option<f64>, want: f64, tol: f64| {
        let g = got.unwrap_or(f64::NAN);
        assert!((g - want).abs() <= tol, "{what}: {g} vs {want} ± {tol}");
    };
    near(
        "proposed settling",
        get("proposed", "step").settling_time_s,
        7.19,
        0.15,
    );
    near(
        "baseline settling",
        get("baseline", "step").settling_time_s,
        13.11,
        0.15,
    );
    near(
        "proposed constant-disturbance peak",
        get("proposed", "constant_disturbance").disturbance_peak,
        10.29,
        0.2,
    );
    near(
        "baseline constant-disturbance peak",
        get("baseline", "constant_disturbance").disturbance_peak,
        6.76,
        0.15,
    );
    near(
        "proposed sine peak",
        get("proposed", "sine_disturbance").disturbance_peak,
        6.36,
        0.15,
    );
    near(
        "baseline sine residual",
        get("baseline", "sine_disturbance").residual,
        7.66,
        0.2,
    );
    assert!(run.all_ok(), "{:#?}", run.expectations);
}

fn physical(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenes")
        .join(name)
}

/// The physical example arms: the drive pair above the first mode; identified on both
/// backends, the identified modes within 1 % (frequencies) of the simulated arm's.
#[test]
fn physical_example_arms_identify_on_both_backends() {
    for name in ["two_segments.toml", "three_segments.toml"] {
        let loaded = LoadedScene::load(&physical(name)).unwrap_or_else(|e| panic!("{e}"));
        let nominal = &loaded.plan.nominal;
        assert!(
            nominal.modes[0].resonance_rad_s < nominal.motor.freq_rad_s,
            "{name}: the drive pair sits above the first mode"
        );
        for backend in [Backend::Linear, Backend::Rapier] {
            let ident = identify(&loaded, backend);
            let t = &ident.table;
            let fitted = t
                .modes
                .iter()
                .filter(|m| m.identified_index.is_some())
                .count();
            assert!(fitted >= 1, "{name} {backend:?}:\n{t}");
            for r in t.rows.iter().filter(|r| r.identified.is_some()) {
                let rel = r.err_rel.unwrap_or(0.0).abs();
                let limit = if r.name.ends_with("_rad_s") {
                    0.01
                } else if r.name.ends_with("damping") {
                    0.10
                } else if r.name == "gain" {
                    0.005
                } else {
                    f64::INFINITY
                };
                assert!(rel < limit, "{name} {backend:?} {}: {rel:e}\n{t}", r.name);
            }
            let td = t.row("delay_s").and_then(|r| r.err).expect("delay");
            assert!(td.abs() < 1e-3, "{name} {backend:?}: delay error {td}");
            eprintln!(
                "{name} {backend:?}: max err/σ {:.3}\n{t}",
                t.max_err_sigmas().unwrap_or(f64::NAN)
            );
        }
    }
}
