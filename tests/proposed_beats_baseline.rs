//! The paper's claims on the simulated (rapier) arm, from `scenes/paper.toml` and
//! `scenes/fig11_mismatch.toml`: the proposed controller settles faster than the baseline,
//! rejects the 1.5 rad/s sinusoid (residual ≤ 1 % of the baseline's) and a constant input
//! disturbance, and stays stable in the Fig. 11 mismatch case where the baseline does not;
//! on the rapier arm its set-point settling is within 0.5 s of the linear-twin value of the
//! same design (the paper's 7.19 s ± 0.15 s on the linear plant).

use std::path::PathBuf;
use std::sync::OnceLock;

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{RunOptions, RunResult, SceneRun, run_scene};

fn run(name: &str, backend: Backend) -> SceneRun {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let scene = LoadedScene::load(&path).expect("valid scene");
    run_scene(
        &scene.plan,
        &RunOptions {
            backend: Some(backend),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("the scene runs")
}

fn paper_rapier() -> &'static SceneRun {
    static R: OnceLock<SceneRun> = OnceLock::new();
    R.get_or_init(|| run("paper.toml", Backend::Rapier))
}

fn find<'a>(r: &'a SceneRun, controller: &str, case: &str) -> &'a RunResult {
    r.runs
        .iter()
        .find(|x| x.controller == controller && x.case == case)
        .expect("run exists")
}

fn settling(r: &RunResult) -> f64 {
    assert!(r.stable, "{}/{} unstable", r.controller, r.case);
    r.metrics.settling_time_s.expect("settles")
}

#[test]
fn proposed_settles_faster_than_the_baseline() {
    let r = paper_rapier();
    let (p, b) = (
        settling(find(r, "proposed", "step")),
        settling(find(r, "baseline", "step")),
    );
    assert!(p < b, "proposed {p} s, baseline {b} s");
    assert!((b - 13.11).abs() < 0.5, "baseline {b} s");
}

#[test]
fn rapier_settling_is_within_half_a_second_of_the_linear_twin() {
    let rapier = settling(find(paper_rapier(), "proposed", "step"));
    let linear = settling(find(
        &run("fig3_setpoint.toml", Backend::Linear),
        "proposed",
        "step",
    ));
    assert!((linear - 7.19).abs() <= 0.15, "linear twin {linear} s");
    assert!(
        (rapier - linear).abs() <= 0.5,
        "rapier {rapier} s vs linear {linear} s"
    );
}

#[test]
fn proposed_rejects_the_sinusoid_and_the_baseline_does_not() {
    let r = paper_rapier();
    let p = find(r, "proposed", "sine_disturbance");
    let b = find(r, "baseline", "sine_disturbance");
    assert!(p.stable && b.stable);
    let (rp, rb) = (
        p.metrics.residual.expect("residual"),
        b.metrics.residual.expect("residual"),
    );
    assert!(rp <= 0.01 * rb, "proposed {rp}, baseline {rb}");
    assert!(rb > 5.0, "the baseline keeps oscillating: {rb}");
}

#[test]
fn both_reject_a_constant_input_disturbance() {
    let r = paper_rapier();
    for c in ["proposed", "baseline"] {
        let run = find(r, c, "constant_disturbance");
        assert!(run.stable, "{c}");
        let res = run.metrics.residual.expect("residual");
        assert!(res < 1e-3, "{c}: residual {res}");
        let peak = run.metrics.disturbance_peak.expect("peak");
        assert!(res < 1e-4 * peak, "{c}: residual {res} vs peak {peak}");
    }
}

#[test]
fn mismatch_proposed_stays_stable_and_the_baseline_does_not() {
    let r = run("fig11_mismatch.toml", Backend::Rapier);
    let p = find(&r, "proposed", "step");
    let b = find(&r, "baseline", "step");
    let ts = settling(p);
    assert!(
        (ts - 8.5).abs() < 1.0,
        "proposed settles in {ts} s (paper: about 8.5 s)"
    );
    assert!(!b.stable, "the baseline must lose stability");
    assert!(!b.metrics.residual.is_some_and(|v| v < 1e-2));
}
