//! Any arm in the physical form, with the drive pair below, between or above its modes, is
//! identified: frequencies within 1 %, dampings within 10 %, K within 0.5 %, the delay
//! within 1 ms of the nominal model, and the proposed controller designed from the
//! identified model is stable in closed loop with the nominal plant. Twenty seeded random
//! arms on the linear twin (segments cycling 1–4, the drive below, between and above in
//! turn), four on the rapier arm (also compared with the modes the simulated arm has at its
//! dt/substeps), and ten at 30 dB SNR on the twin.
//!
//! Random arms (`common::arms::random_arm`; uniform in log unless noted):
//! * hub inertia 0.005–0.05 kg·m², no hub friction;
//! * each segment a uniform rod: mass 0.05–0.5 kg, length 0.1–0.5 m (inertia about its
//!   joint `mL²/3`);
//! * joint stiffness `k = J_joint·ω_j²` with the joint's own frequency ω_j 40–400 rad/s;
//! * joint damping `c = 2ζ√(k·J_joint)` with ζ 0.01–0.08;
//! * drive pair: ζ0 0.1–0.5 (uniform); ω0 0.4–0.8 × ω̃1 (below), the geometric mean of ω1
//!   and ω̃2 (between; of ω̃1 and ω1 for one mode), or 1.3–2 × the last resonance (above);
//! * delays 0.1 + 0.1 s, dt 1 ms, rapier at 4 substeps;
//! * draws rejected unless every modal damping ≤ 0.3, every frequency in 20–700 rad/s, the
//!   drive ≥ 8 % from every mode frequency and ≤ 700 rad/s, consecutive frequencies ≥ 4 %
//!   apart.
//!
//! Noise-free experiment (`wide_band`): 400 log-spaced lines over [0.5, 1000] rad/s,
//! 12.567 s periods, one transient + three measured. Noisy experiment (`designed_for`): the
//! output spectrum flattened with the nominal model, 200 log lines plus dense lines at every
//! mode, a period long enough to resolve the sharpest mode, eight measured periods.
//!
//! SNR: `20·log10(rms(y)/σ)` with `y` the noise-free hub-rate response to the excitation over
//! the measured periods and `σ` the sensor's white-noise standard deviation.

use crate::common;

use common::acceptance::{arm_for, assert_design_stable, assert_within, noise_for_snr, outside};
use common::arms::{Drive, designed_for, random_arm, wide_band};
use flexarm_ident::{Comparison, FitOptions, FrfOptions, Identified, estimate, fit, run};
use flexarm_plant::{
    ArmParams, DelayParams, LinearModel, LinearTwin, MotorParams, PlantParams, RapierPlant,
    SegmentParams,
};

fn identify_twin(params: &PlantParams, n_modes: usize) -> Identified {
    let ms = wide_band(3, 1);
    let mut twin = LinearTwin::new(params).expect("twin");
    let record = run(&mut twin, &ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    fit(
        &frf,
        &FitOptions {
            n_modes,
            drive_hint_rad_s: Some(params.motor.freq_rad_s),
            ..FitOptions::default()
        },
    )
    .expect("fit")
}

/// The reproducer: a two-segment physical arm whose first anti-resonance lies below
/// the paper's drive pair (ω0 = 95, ζ0 = 0.15), delays 0.1 + 0.1 s.
#[test]
fn two_segments_with_antiresonance_below_the_drive_pair() {
    let params = PlantParams {
        arm: ArmParams {
            hub_inertia_kg_m2: 0.03,
            hub_radius_m: 0.0,
            hub_friction_nms_per_rad: 0.0,
            segments: vec![
                SegmentParams::uniform_rod(0.3, 0.4, 60.0, 0.02),
                SegmentParams::uniform_rod(0.2, 0.3, 40.0, 0.01),
            ],
        },
        motor: MotorParams::default(),
        delay: DelayParams::default(),
        ..PlantParams::default()
    };
    let nominal = LinearModel::new(&params)
        .expect("valid")
        .nominal_model()
        .expect("nominal");
    assert!(nominal.modes[0].antiresonance_rad_s < 95.0, "{nominal:?}");
    nominal
        .validate()
        .expect("a chain's nominal model is valid");
    let id = identify_twin(&params, 2);
    let cmp = Comparison::new(&id, &nominal);
    println!("{nominal:?}\n{cmp}\n{:?}", id.quality);
    assert_within(&cmp, "reproducer");
}

fn check_random_arms(seeds: std::ops::Range<u64>) {
    let mut worst = [0.0f64; 4]; // frequency, damping, gain (relative), delay (s)
    for seed in seeds {
        let (segments, drive) = arm_for(seed);
        let (params, nominal) = random_arm(1000 + seed, segments, drive);
        let id = identify_twin(&params, nominal.modes.len());
        let cmp = Comparison::new(&id, &nominal);
        let what = format!("seed {seed}, {segments} segments, {drive:?}");
        println!("{what}\n{cmp}");
        track_worst(&cmp, &mut worst);
        assert_within(&cmp, &what);
        assert_design_stable(&id.model, &nominal, &what);
    }
    println!(
        "worst: frequency {:.2e}, damping {:.2e}, gain {:.2e} (relative), delay {:.2e} s",
        worst[0], worst[1], worst[2], worst[3]
    );
}

/// A four-segment arm with the drive far below (ω0 = 14.6 rad/s) and a very lightly damped
/// first anti-resonance (ζ̃1 = 0.0054): no feature-based or linear-stage start reached a valid
/// four-mode model (they converged to non-interlacing modes); the continuation from the
/// three-mode fit does.
#[test]
fn four_segments_with_a_very_light_first_antiresonance_far_above_the_drive() {
    let (params, nominal) = random_arm(5003, 4, Drive::Below);
    assert!(nominal.modes[0].antiresonance_damping < 0.006);
    let id = identify_twin(&params, nominal.modes.len());
    let cmp = Comparison::new(&id, &nominal);
    let what = "random_arm(5003, 4, Below)";
    println!("{what}\n{cmp}");
    assert_within(&cmp, what);
    assert_design_stable(&id.model, &nominal, what);
}

fn track_worst(cmp: &Comparison, worst: &mut [f64; 4]) {
    for row in &cmp.rows {
        let (k, e) = match row.name.as_str() {
            "delay_s" => (3, row.abs_err.abs()),
            "gain" => (2, row.rel_err.abs()),
            n if n.ends_with("damping") => (1, row.rel_err.abs()),
            _ => (0, row.rel_err.abs()),
        };
        worst[k] = worst[k].max(e);
    }
}

/// The acceptance's arms: 20 seeded random arms of 1–4 segments (ranges in `common::arms`),
/// every drive position, on the linear twin.
#[test]
fn twenty_random_arms_on_the_twin() {
    check_random_arms(0..20);
}

/// Four random arms (1–4 segments, drive below, between, above, between) on the rapier
/// backend, same experiment: within the tolerances of the continuous nominal, and compared
/// with the modes the simulated arm itself has at its dt/substeps
/// ([`LinearModel::simulated_model`]).
#[test]
fn four_random_arms_on_rapier() {
    let arms = [
        (1, Drive::Below),
        (2, Drive::Between),
        (3, Drive::Above),
        (4, Drive::Between),
    ];
    let mut worst = [0.0f64; 4];
    for (i, &(segments, drive)) in arms.iter().enumerate() {
        let seed = 2000 + i as u64;
        let (params, nominal) = random_arm(seed, segments, drive);
        let simulated = LinearModel::new(&params)
            .expect("linear model")
            .simulated_model(&params.sim)
            .expect("simulated model");
        let ms = wide_band(3, 1);
        let mut arm = RapierPlant::new(&params).expect("rapier arm");
        let record = run(&mut arm, &ms).expect("experiment");
        let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
        let id = fit(
            &frf,
            &FitOptions {
                n_modes: nominal.modes.len(),
                drive_hint_rad_s: Some(params.motor.freq_rad_s),
                ..FitOptions::default()
            },
        )
        .expect("fit");
        let cmp = Comparison::new(&id, &nominal);
        let what = format!("rapier seed {seed}, {segments} segments, {drive:?}");
        println!(
            "{what}\n{cmp}\nagainst the simulated arm:\n{}\n{:?}",
            Comparison::new(&id, &simulated),
            id.quality
        );
        track_worst(&cmp, &mut worst);
        assert_within(&cmp, &what);
        assert_design_stable(&id.model, &nominal, &what);
    }
    println!(
        "worst: frequency {:.2e}, damping {:.2e}, gain {:.2e} (relative), delay {:.2e} s",
        worst[0], worst[1], worst[2], worst[3]
    );
}

/// 30 dB SNR (see [`noise_for_snr`]) on ten random arms of 1–4 segments on the twin: the
/// same tolerances hold, and `|err|/σ` against the twin's own modes (the exact ZOH of the
/// continuous nominal, so the nominal itself) is below 3 for at least 95 % of the
/// parameters.
#[test]
fn thirty_db_snr_on_ten_random_arms() {
    let (mut within, mut total) = (0usize, 0usize);
    let mut worst = [0.0f64; 4];
    let mut failures = Vec::new();
    for seed in 0..10u64 {
        let (segments, drive) = arm_for(seed);
        let (mut params, nominal) = random_arm(3000 + seed, segments, drive);
        let ms = designed_for(&nominal, 8, 1 + seed);
        params.sensor.noise_std_rad_s = noise_for_snr(&params, &ms, 30.0);
        params.sensor.seed = 100 + seed;
        let mut twin = LinearTwin::new(&params).expect("twin");
        let record = run(&mut twin, &ms).expect("experiment");
        let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
        let id = fit(
            &frf,
            &FitOptions {
                n_modes: nominal.modes.len(),
                drive_hint_rad_s: Some(params.motor.freq_rad_s),
                ..FitOptions::default()
            },
        )
        .expect("fit");
        let cmp = Comparison::new(&id, &nominal);
        let what = format!(
            "30 dB, seed {seed}, {segments} segments, {drive:?}, period {:.1} s",
            ms.period_samples() as f64 * ms.dt_s()
        );
        println!("{what}\n{cmp}\n{:?}", id.quality);
        track_worst(&cmp, &mut worst);
        failures.extend(outside(&cmp, &what));
        assert_design_stable(&id.model, &nominal, &what);
        total += cmp.rows.len();
        within += cmp.rows.iter().filter(|r| r.sigmas() < 3.0).count();
    }
    let fraction = within as f64 / total as f64;
    println!(
        "|err|/σ < 3 for {within} of {total} parameters ({:.1} %)",
        100.0 * fraction
    );
    println!(
        "worst: frequency {:.2e}, damping {:.2e}, gain {:.2e} (relative), delay {:.2e} s",
        worst[0], worst[1], worst[2], worst[3]
    );
    assert!(failures.is_empty(), "{failures:#?}");
    assert!(
        fraction >= 0.95,
        "only {:.1} % within 3 σ",
        100.0 * fraction
    );
}
