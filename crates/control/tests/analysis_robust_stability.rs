//! Robust-stability test (23): the paper's Fig. 10 (±20 % on each of the 8 plant
//! parameters, nominal design) and Fig. 12 (25 % in K and Td, R0 unmodelled): the proposed
//! controller passes, the baseline fails.

use flexarm_control::analysis::{
    FreqGrid, OpenLoop, plant_tf, rigid_plant_tf, robust_stability, robust_stability_with,
};
use flexarm_control::design::{DesignParams, SmithDesign};
use flexarm_control::{BaselineTuning, PlantModel};

#[test]
fn twenty_percent_parameter_variations_pass_for_the_nominal_design() {
    let nominal = PlantModel::paper();
    let d = SmithDesign::paper().expect("design");
    let ol = OpenLoop::from_plant(&nominal, &d.c1()).expect("loop");
    type Edit = fn(&mut PlantModel, f64);
    let edits: [Edit; 8] = [
        |p, k| p.gain *= k,
        |p, k| p.delay_s *= k,
        |p, k| p.motor.freq_rad_s *= k,
        |p, k| p.motor.damping *= k,
        |p, k| p.modes[0].antiresonance_rad_s *= k,
        |p, k| p.modes[0].antiresonance_damping *= k,
        |p, k| p.modes[0].resonance_rad_s *= k,
        |p, k| p.modes[0].resonance_damping *= k,
    ];
    for (i, edit) in edits.iter().enumerate() {
        for k in [0.8, 1.2] {
            let mut p = nominal.clone();
            edit(&mut p, k);
            // Δm = P/P0 − 1 evaluated factor by factor (a ±20 % move of ω̃1 or ω1 may
            // reorder them; that is still a valid perturbation of the response).
            let r = robust_stability_with(
                &ol,
                |w| p.freq_response(w) / nominal.freq_response(w) - 1.0,
                &FreqGrid::default(),
                p.delay_s.max(nominal.delay_s),
            )
            .expect("test runs");
            assert!(r.passed, "parameter {i} × {k}: {r:?}");
        }
    }
}

#[test]
fn fig_12_proposed_passes_and_baseline_fails() {
    let p0 = rigid_plant_tf(20.0, 0.2).expect("plant");
    let mut model = PlantModel::paper();
    model.gain = 25.0;
    model.delay_s = 0.25;
    let p = plant_tf(&model).expect("plant");
    let proposed = SmithDesign::new(&DesignParams {
        r0_hat: None,
        ..DesignParams::paper()
    })
    .expect("design");
    let ol = OpenLoop::series(&p0, &proposed.c1()).expect("loop");
    let r = robust_stability(&ol, &p0, &p, &FreqGrid::default()).expect("test runs");
    assert!(r.passed, "{r:?}");
    assert!(r.min_ratio > 1.5, "{r:?}");

    let baseline = BaselineTuning::default_for(20.0, 0.2)
        .expect("valid")
        .feedback_controller()
        .expect("valid");
    let ol = OpenLoop::series(&p0, &baseline).expect("loop");
    let r = robust_stability(&ol, &p0, &p, &FreqGrid::default()).expect("test runs");
    assert!(!r.passed, "{r:?}");
    // Violated at the flexible resonance.
    assert!((r.worst_freq_rad_s - 125.0).abs() < 5.0, "{r:?}");
}

#[test]
fn zero_perturbation_always_passes_and_a_large_one_fails() {
    let d = SmithDesign::paper().expect("design");
    let ol = OpenLoop::from_plant(&PlantModel::paper(), &d.c1()).expect("loop");
    let grid = FreqGrid::default();
    let none = robust_stability_with(&ol, |_| num_complex::Complex64::new(0.0, 0.0), &grid, 0.0)
        .expect("runs");
    assert!(none.passed && none.min_ratio.is_infinite());
    // |Δm| = 2 everywhere exceeds 1/|T0| near the bandwidth (|T0| peaks above 1/2).
    let big = robust_stability_with(&ol, |_| num_complex::Complex64::new(2.0, 0.0), &grid, 0.0)
        .expect("runs");
    assert!(!big.passed, "{big:?}");
    assert!(
        robust_stability_with(&ol, |_| num_complex::Complex64::new(0.0, 0.0), &grid, -1.0).is_err()
    );
}
