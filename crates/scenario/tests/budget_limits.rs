//! The limits that protect the machine come from the command line ([`LoadOptions`]), never
//! from the scene: a scene's `sim.max_samples` may only lower the sample cap, and the
//! estimated rapier CPU time is bounded, with the estimate and the flag in the message.

use std::path::Path;

use flexarm_scenario::plan::budget::{self, Limits};
use flexarm_scenario::scene::Backend;
use flexarm_scenario::{LoadOptions, LoadedScene};

/// A linear one-segment scene of `duration_s` with `sim` extras (e.g. `max_samples = …`).
fn scene(duration_s: f64, backend: &str, segments: u32, substeps: u32, extra: &str) -> String {
    format!(
        r#"
[sim]
dt_s = 0.001
substeps = {substeps}
duration_s = {duration_s}
seed = 1
backend = "{backend}"
{extra}

[arm]
gain = 20.0
antiresonance_rad_s = 115.0
resonance_rad_s = 125.0
resonance_damping = 0.06
segments = {segments}
length_m = 0.5

[motor]
freq_rad_s = 95.0
damping = 0.15

[delay]
input_s = 0.1
output_s = 0.1

[sensor]
noise_std_rad_s = 0.0

[[controller]]
kind = "proposed"
name = "proposed"
model = "nominal"
a = 1.0
e = 2.0
f = 2.0
disturbance_freq_rad_s = 1.5

[[case]]
name = "step"
kind = "step"
amplitude = 1.0
start_s = 0.0
"#
    )
}

fn load(text: String, limits: Limits) -> Result<LoadedScene, String> {
    LoadedScene::from_text_with(
        text,
        Path::new("budget.toml"),
        &LoadOptions {
            backend: None,
            limits,
        },
    )
    .map_err(|e| e.to_string())
}

#[test]
fn a_scene_cannot_raise_its_own_sample_budget() {
    // 2e7 samples: over the default cap of 1e7 whatever the scene says.
    let raised = scene(20_000.0, "linear", 1, 4, "max_samples = 1000000000");
    let e = load(raised.clone(), Limits::default()).expect_err("the scene cannot raise it");
    assert!(
        e.contains("sim.duration_s")
            && e.contains("--max-samples")
            && e.contains("may only lower it"),
        "{e}"
    );
    // The command line can.
    let limits = Limits {
        max_samples: 30_000_000,
        ..Limits::default()
    };
    let ok = load(raised, limits).expect("raised on the command line");
    assert_eq!(ok.plan.sim.max_samples, 30_000_000);
    assert!(!ok.plan.sim.max_samples_lowered);
}

#[test]
fn a_scene_may_lower_the_sample_budget() {
    let lowered = scene(20.0, "linear", 1, 4, "max_samples = 1000");
    let e = load(lowered, Limits::default()).expect_err("lowered below the runs");
    assert!(
        e.contains("the scene's sim.max_samples = 1000") && !e.contains("raise it"),
        "{e}"
    );
    let fits = load(
        scene(20.0, "linear", 1, 4, "max_samples = 100000"),
        Limits::default(),
    )
    .expect("fits");
    assert_eq!(fits.plan.sim.max_samples, 100_000);
    assert!(fits.plan.sim.max_samples_lowered);
}

#[test]
fn the_rapier_cpu_estimate_is_bounded_on_the_command_line() {
    // 32 segments × 1000 sub-steps × 1e7 samples: weeks of CPU.
    let weeks = scene(9999.999, "rapier", 32, 1000, "");
    let e = load(weeks, Limits::default()).expect_err("refused");
    assert!(
        e.contains("sim.substeps") && e.contains("days") && e.contains("--max-rapier-cpu-s"),
        "{e}"
    );
    assert!(!e.contains("  "), "one line of prose: {e}");
    // A short rapier scene fits; the same on the linear backend is never estimated.
    let short = scene(10.0, "rapier", 4, 10, "");
    let est = budget::rapier_cpu_s(4, 10, 10_001.0);
    assert!(est < budget::DEFAULT_MAX_RAPIER_CPU_S, "{est}");
    load(short.clone(), Limits::default()).expect("fits");
    let tight = Limits {
        max_rapier_cpu_s: est / 2.0,
        ..Limits::default()
    };
    let e = load(short.clone(), tight).expect_err("over a lowered limit");
    assert!(e.contains("--max-rapier-cpu-s"), "{e}");
    let on_linear = LoadedScene::from_text_with(
        short,
        Path::new("budget.toml"),
        &LoadOptions {
            backend: Some(Backend::Linear),
            limits: tight,
        },
    );
    assert!(on_linear.is_ok(), "{on_linear:?}");
}
