//! Metrics on a noisy sensor: the paper's scene with the paper arm's sensor noise
//! (σ = 0.005 rad/s) on the linear backend reports the proposed design's settling time of
//! the true hub rate within 1 % of the noise-free run's, while the measured output's own
//! metrics (beside them, `runs[].measured`) show what the noise does to them; without noise
//! the two sets are identical.

use std::path::Path;

use flexarm_plant::Backend;
use flexarm_scenario::LoadedScene;
use flexarm_scenario::pipeline::{self, RunOptions, SceneRun};

fn run_paper(noise_std_rad_s: f64) -> SceneRun {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper.toml");
    let text = std::fs::read_to_string(&path).expect("scenes/paper.toml");
    let text = text.replace(
        "noise_std_rad_s = 0.0",
        &format!("noise_std_rad_s = {noise_std_rad_s:?}"),
    );
    assert!(text.contains(&format!("noise_std_rad_s = {noise_std_rad_s:?}")));
    let loaded = LoadedScene::from_text(text, &path).expect("the paper's scene plans");
    pipeline::run_scene(
        &loaded.plan,
        &RunOptions {
            backend: Some(Backend::Linear),
            threads: 2,
            ..RunOptions::default()
        },
    )
    .expect("the paper's scene runs")
}

fn step<'a>(r: &'a SceneRun, controller: &str) -> &'a pipeline::RunResult {
    r.runs
        .iter()
        .find(|x| x.controller == controller && x.case == "step")
        .expect("step run")
}

#[test]
fn settling_of_the_true_output_ignores_sensor_noise() {
    let clean = run_paper(0.0);
    let noisy = run_paper(0.005);
    for r in &clean.runs {
        assert_eq!(
            r.metrics, r.measured,
            "{} × {}: exact sensor",
            r.controller, r.case
        );
    }
    let (c, n) = (step(&clean, "proposed"), step(&noisy, "proposed"));
    let t_clean = c.metrics.settling_time_s.expect("noise-free run settles");
    let t_true = n.metrics.settling_time_s.expect("noisy run settles");
    assert!(
        (t_true - t_clean).abs() <= 0.01 * t_clean,
        "settling of the true output {t_true} s vs noise-free {t_clean} s"
    );
    // The measured output leaves the ±2 % band (±0.02 = 4σ) again and again: its settling
    // time is far later (or never), and its IAE carries the noise.
    let measured = n.measured.settling_time_s.unwrap_or(f64::INFINITY);
    assert!(
        measured > 2.0 * t_true,
        "measured settling {measured} s vs true {t_true} s"
    );
    let (iae_true, iae_measured) = (
        n.metrics.iae.expect("iae"),
        n.measured.iae.expect("measured iae"),
    );
    assert!(iae_measured > iae_true, "{iae_measured} vs {iae_true}");
    // The JSON keeps the true metrics at the top level and the measured ones beside them.
    let v = pipeline::run_json(n);
    assert_eq!(v["settling_time_s"].as_f64(), Some(t_true));
    assert_eq!(
        v["measured"]["settling_time_s"].as_f64(),
        n.measured.settling_time_s
    );
    assert_eq!(v["measured"]["iae"].as_f64(), Some(iae_measured));
    // Expectations judge the true output: the noisy scene still meets its settling limit.
    let settle = noisy
        .expectations
        .iter()
        .find(|e| e.controller.as_deref() == Some("proposed") && e.metric == "settling_time_s")
        .expect("the paper's settling expectation");
    assert!(settle.ok, "{}: value {}", settle.name, settle.value_text());
}
