//! The rapier arm's frequency response (periodic multisine, 31+ lines from 0.5 to 400 rad/s,
//! motor included, delays zero) matches the analytic model within 2 % in magnitude and 1° in
//! phase, for one segment (paper-sized, K = 20, ω̃ = 115, ω = 125) and for four segments.
//!
//! The fair reference is the exact ZOH discretisation of the analytic model (the linear twin's
//! `z·H(z)`, since `step` returns the rate at the end of the sample); it differs from the
//! continuous `P(jω)` only by the hold, `sinc(ωdt/2)·e^{+jωdt/2}`, which is also checked.

mod common;

use common::{Multisine, measure};
use flexarm_plant::linear::discrete_freq_response;
use flexarm_plant::{
    ArmParams, BeamTargets, DelayParams, LinearModel, LinearTwin, PlantParams, RapierPlant,
};
use num_complex::Complex64;

fn check(params: &PlantParams, label: &str) {
    let dt = params.sim.dt_s;
    let lm = LinearModel::new(params).expect("valid");
    let modes = lm.nominal_modes().expect("modes");
    let mut extra: Vec<f64> = vec![params.motor.freq_rad_s];
    for (a, r) in modes.antiresonances.iter().zip(&modes.resonances) {
        if r.freq_rad_s < 400.0 {
            extra.extend([a.freq_rad_s, r.freq_rad_s]);
        }
    }
    let ms = Multisine::new(dt, 12_566, 28, 0.5, 400.0, &extra, 0.04, lm.gain());
    assert!(ms.lines.len() >= 20);
    let mut rapier = RapierPlant::new(params).expect("valid");
    let measured = measure(&mut rapier, &ms, 1, 1);
    let mut twin = LinearTwin::new(params).expect("valid");
    let twin_measured = measure(&mut twin, &ms, 1, 1);
    let d = twin.system().clone();
    let (mut worst_mag, mut worst_deg) = (0.0f64, 0.0f64);
    for (i, h) in measured.iter().enumerate() {
        let w = ms.freq(i, dt);
        let z = Complex64::from_polar(1.0, w * dt);
        let reference = z * discrete_freq_response(&d, w);
        // The harness itself: the twin reproduces its own exact response.
        assert!(
            (twin_measured[i] - reference).norm() < 1e-6 * reference.norm(),
            "{label} harness ω={w}"
        );
        // Exact ZOH vs continuous analytic model with the hold's sinc and half-sample timing.
        let x = w * dt / 2.0;
        let continuous =
            lm.delay_free_freq_response(w) * (x.sin() / x) * Complex64::from_polar(1.0, x);
        assert!(
            (continuous / reference - 1.0).norm() < 1e-3,
            "{label} ZOH vs continuous ω={w}"
        );
        let ratio = h / reference;
        let mag_err = (ratio.norm() - 1.0).abs();
        let deg_err = ratio.arg().to_degrees().abs();
        println!(
            "{label} ω = {w:8.3}: |H| {:.5e}, mag err {:6.3} %, phase err {:6.3}°",
            reference.norm(),
            100.0 * mag_err,
            deg_err
        );
        worst_mag = worst_mag.max(mag_err);
        worst_deg = worst_deg.max(deg_err);
    }
    println!(
        "{label}: worst {:.3} % / {:.3}° over {} lines",
        100.0 * worst_mag,
        worst_deg,
        ms.lines.len()
    );
    assert!(
        worst_mag < 0.02,
        "{label}: magnitude error {:.3} %",
        100.0 * worst_mag
    );
    assert!(worst_deg < 1.0, "{label}: phase error {worst_deg:.3}°");
}

#[test]
fn one_segment_paper_arm_matches_within_2_percent_and_1_degree() {
    let params = PlantParams {
        delay: DelayParams::none(),
        ..PlantParams::default()
    };
    check(&params, "n=1");
}

#[test]
fn four_segment_beam_matches_within_2_percent_and_1_degree() {
    let params = PlantParams {
        arm: ArmParams::from_beam_targets(&BeamTargets::paper_sized(4)).expect("valid"),
        delay: DelayParams::none(),
        ..PlantParams::default()
    };
    check(&params, "n=4");
}
