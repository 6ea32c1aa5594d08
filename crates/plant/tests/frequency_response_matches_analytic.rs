//! The rapier arm's frequency response (periodic multisine, 31+ lines from 0.5 to 400 rad/s,
//! motor included, delays zero) matches the analytic model within 2 % in magnitude and 1° in
//! phase, for one segment (paper-sized, K = 20, ω̃ = 115, ω = 125) and for four segments.
//!
//! The fair reference is the exact ZOH discretisation of the analytic model (the linear twin's
//! `z·H(z)`, since `step` returns the rate at the end of the sample); it differs from the
//! continuous `P(jω)` only by the hold, `sinc(ωdt/2)·e^{+jωdt/2}`, which is also checked.

use crate::common;

use common::{Multisine, measure};
use flexarm_plant::linear::discrete_freq_response;
use flexarm_plant::{
    ArmParams, BeamParams, BeamTargets, DelayParams, LinearModel, LinearTwin, PlantParams,
    RapierPlant, SimParams,
};
use num_complex::Complex64;

fn check(params: &PlantParams, label: &str) {
    check_up_to(params, label, 400.0, 0.04);
}

fn check_up_to(params: &PlantParams, label: &str, w_max: f64, rate_amp: f64) {
    let dt = params.sim.dt_s;
    let lm = LinearModel::new(params).expect("valid");
    let modes = lm.nominal_modes().expect("modes");
    let mut extra: Vec<f64> = vec![params.motor.freq_rad_s];
    for (a, r) in modes.antiresonances.iter().zip(&modes.resonances) {
        if r.freq_rad_s < w_max {
            extra.extend([a.freq_rad_s, r.freq_rad_s]);
        }
    }
    let ms = Multisine::new(dt, 12_566, 28, 0.5, w_max, &extra, rate_amp, lm.gain());
    assert!(ms.lines.len() >= 20);
    // Enough transient periods for the slowest pole (decay e^{-ζωt}) to fall below 1e-8.
    let slowest = modes
        .resonances
        .iter()
        .map(|p| p.damping * p.freq_rad_s)
        .fold(params.motor.damping * params.motor.freq_rad_s, f64::min);
    let period_s = ms.period as f64 * dt;
    let transient = ((18.5 / (slowest * period_s)).ceil() as usize).max(1);
    let mut rapier = RapierPlant::new(params).expect("valid");
    let measured = measure(&mut rapier, &ms, transient, 1);
    let mut twin = LinearTwin::new(params).expect("valid");
    let twin_measured = measure(&mut twin, &ms, transient, 1);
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

/// The shipped `scenes/aluminium_link.toml` arm: a 0.6 m × 30 mm × 2 mm aluminium strip
/// (E = 69 GPa, ρ = 2700 kg/m³: EI = 1.38 N·m², ρA = 0.162 kg/m) on a 0.01 kg·m² hub at
/// 20 mm, a 20 g tip mass, ζ1 = 0.02, in 6 bars, 4 substeps; up to 1.2 × its third mode
/// (≈ 500 rad/s). The excitation is 0.01 rad/s of hub rate per line: on so sharp a first
/// resonance (|H| ≈ 49) the 0.04 of the other arms bends the link far enough for the rapier
/// arm's geometric nonlinearity to show (1.4° at the peak, falling as the amplitude squared:
/// 0.32° at 0.01).
#[test]
fn aluminium_link_matches_up_to_its_third_mode() {
    let beam = BeamParams {
        length_m: 0.6,
        flexural_rigidity_nm2: 69e9 * 0.03 * 0.002_f64.powi(3) / 12.0,
        mass_per_length_kg_m: 2700.0 * 0.03 * 0.002,
        segments: 6,
        tip_mass_kg: 0.02,
        tip_inertia_kg_m2: 2e-6,
        hub_inertia_kg_m2: 0.01,
        hub_radius_m: 0.02,
        damping_ratio: 0.02,
    };
    let params = PlantParams {
        arm: beam.bar_chain().expect("valid"),
        delay: DelayParams::none(),
        sim: SimParams {
            dt_s: 1e-3,
            substeps: 4,
        },
        ..PlantParams::default()
    };
    let third = beam.continuum_modes(3).expect("modes").resonances_rad_s[2];
    check_up_to(&params, "aluminium link n=6", 1.2 * third, 0.01);
}
