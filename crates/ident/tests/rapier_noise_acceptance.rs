//! The noise acceptance on the rapier arm: ten seeded random arms of 1–4 segments (the
//! drive pair below, between and above the modes in turn; ranges in `common::arms`),
//! sensor noise at 30 dB SNR. The tolerances against the continuous nominal hold
//! (frequencies 1 %, dampings 10 %, K 0.5 %, delay 1 ms), the proposed controller designed
//! from the identified model is stable in closed loop with the nominal plant, and
//! `|err|/σ` measured against the simulated arm's own response is below 3 for at least 95 %
//! of the parameters.
//!
//! The reference of `err/σ` is the one of the identify table (computed by the scenario
//! layer's identification stage, `flexarm_scenario::pipeline::References`): the rapier
//! plant's exact sampled response ([`LinearModel::simulated_response`]: the arm as its
//! integrator steps it, the drive's mean-torque hand-over, the delay lines; computed from
//! the matrices, no simulation) at the excited lines, put in the model form by the same fit at the same
//! order, started from [`LinearModel::simulated_model`].
//!
//! The arms are those of the twin's 30 dB test (`identifies_any_arm.rs`, seeds 3000–3009),
//! the experiment too (`designed_for`: the output spectrum flattened with the nominal
//! model, 200 log lines over [0.5, 1000] rad/s plus dense lines at every mode, a period
//! long enough to resolve the sharpest mode, torque peak 1 N·m) with one transient and
//! four measured periods instead of eight, to keep the rapier runs short (about 40 s in
//! all). The rapier chain is geometrically nonlinear (off-axis joints), but at this SNR
//! its departure from the linearisation is far below σ: with a 0.02 N·m peak the
//! estimates of these arms agree with the 1 N·m ones to about 1e-7 relative.
//!
//! SNR: `20·log10(rms(y)/σ)` with `y` the noise-free hub-rate response (of the linear
//! twin) over the measured periods and `σ` the sensor's white-noise standard deviation.
//!
//! Tiers: the ten arms are the long tier (`#[ignore]`d; `.ci/run` runs it with
//! `-- --ignored`); the normal tier runs a fixed sample of them with the same assertions.

use crate::common;

use common::acceptance::{arm_for, assert_design_stable, noise_for_snr, outside};
use common::arms::{designed_for, random_arm};
use flexarm_control::PlantModel;
use flexarm_ident::{Comparison, FitOptions, Frf, FrfOptions, Multisine, estimate, fit, run};
use flexarm_plant::{LinearModel, PlantParams, RapierPlant};

/// Measured periods after the transient one.
const MEASURED_PERIODS: usize = 4;

/// The normal tier runs the arms of seeds `0, SAMPLE_STRIDE, 2·SAMPLE_STRIDE, …` (the long
/// tier, `#[ignore]`d, all ten).
const SAMPLE_STRIDE: usize = 5;

/// The identify table's reference (see the module doc).
fn reference(params: &PlantParams, ms: &Multisine, options: &FitOptions) -> PlantModel {
    let lm = LinearModel::new(params).expect("linear model");
    let simulated = lm.simulated_model(&params.sim).expect("simulated model");
    let lines = ms.freq_rad_s();
    let mut frf = Frf::from_model(&simulated, &lines, Some(params.sim.dt_s)).expect("lines");
    frf.response = lm
        .simulated_response(&params.sim, &lines)
        .expect("exact sampled response");
    fit(
        &frf,
        &FitOptions {
            initial: Some(simulated),
            ..options.clone()
        },
    )
    .expect("reference fit")
    .model
}

/// The normal tier: a fixed sample of the ten arms, every [`SAMPLE_STRIDE`]-th seed.
#[test]
fn thirty_db_snr_on_a_sample_of_the_random_arms_on_rapier() {
    thirty_db_snr_on_rapier((0..10u64).step_by(SAMPLE_STRIDE));
}

/// The long tier: all ten arms.
#[test]
#[ignore = "long tier: ten rapier experiments (cargo test -- --ignored)"]
fn thirty_db_snr_on_ten_random_arms_on_rapier() {
    thirty_db_snr_on_rapier(0..10u64);
}

/// The acceptance above on the arms of `seeds`.
fn thirty_db_snr_on_rapier(seeds: impl Iterator<Item = u64>) {
    let (mut within, mut within_nominal, mut total) = (0usize, 0usize, 0usize);
    let mut worst_sigmas = 0.0f64;
    let mut failures = Vec::new();
    for seed in seeds {
        let (segments, drive) = arm_for(seed);
        let (mut params, nominal) = random_arm(3000 + seed, segments, drive);
        let ms = designed_for(&nominal, MEASURED_PERIODS, 1 + seed);
        params.sensor.noise_std_rad_s = noise_for_snr(&params, &ms, 30.0);
        params.sensor.seed = 200 + seed;
        let options = FitOptions {
            n_modes: nominal.modes.len(),
            drive_hint_rad_s: Some(params.motor.freq_rad_s),
            ..FitOptions::default()
        };
        let mut arm = RapierPlant::new(&params).expect("rapier arm");
        let record = run(&mut arm, &ms).expect("experiment");
        let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
        let id = fit(&frf, &options).expect("fit");
        let reference = reference(&params, &ms, &options);
        let what = format!(
            "rapier 30 dB, seed {seed}, {segments} segments, {drive:?}, period {:.1} s",
            ms.period_samples() as f64 * ms.dt_s()
        );
        let cmp = Comparison::new(&id, &nominal);
        let against = Comparison::new(&id, &reference);
        println!(
            "{what}\nagainst the nominal:\n{cmp}\nagainst the simulated arm's response:\n{against}\n{:?}",
            id.quality
        );
        failures.extend(outside(&cmp, &what));
        assert_design_stable(&id.model, &nominal, &what);
        total += against.rows.len();
        within += against.rows.iter().filter(|r| r.sigmas() < 3.0).count();
        within_nominal += cmp.rows.iter().filter(|r| r.sigmas() < 3.0).count();
        worst_sigmas = against
            .rows
            .iter()
            .map(flexarm_ident::ParamRow::sigmas)
            .fold(worst_sigmas, f64::max);
    }
    let fraction = within as f64 / total as f64;
    println!(
        "rapier, 30 dB: |err|/σ < 3 for {within} of {total} parameters ({:.1} %), worst \
         {worst_sigmas:.2}; against the continuous nominal instead: {within_nominal} of {total}",
        100.0 * fraction
    );
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(
        fraction >= 0.95,
        "only {:.1} % within 3 σ",
        100.0 * fraction
    );
}
