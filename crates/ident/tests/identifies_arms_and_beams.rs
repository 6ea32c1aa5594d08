//! Issue 26's acceptance: every mode the fit asks for is identified, on random physical arms
//! and random beams (bar chains from material data), with the experiment the scene plan
//! designs for the modes it fits (`common::arms::planned`).
//!
//! * 30 seeded random arms (`common::arms::random_arm`: 1–4 segments cycling, the drive
//!   below, between and above the modes in turn) and 10 random beams
//!   (`common::arms::random_beam`: 8–32 bars, steel / aluminium / brass, with and without tip
//!   mass and tip inertia; the fitted modes are those the plan can excite at 1 ms, at most 3),
//!   linear twin, noise-free: every frequency within 1 %, damping within 10 %, K within
//!   0.5 % and the delay within 1 ms of the simulated arm's own model (the nominal model:
//!   the twin is its exact zero-order hold), computed in the test from the arm's parameters.
//! * At 30 dB SNR (12 arms, 4 beams with every mode the plan keeps, up to three): every mode
//!   the data do not resolve refused by name (and left out by `"auto"` with a warning naming
//!   it), and at least 95 % of the reported estimates within 3 σ of the arm's own model.
//! * On rapier: one arm in the normal tier; four arms and two beams behind
//!   `#[ignore]` (the long tier: `cargo test -p flexarm-ident --test tests
//!   identifies_arms_and_beams -- --ignored`), with the same tolerances against the rapier
//!   arm's own model (its integrator's exact sampled response, fitted in the model form).
//!
//! Each test prints the worst errors per arm and the identification time (estimate + fit).

use crate::common;

use std::time::Instant;

use common::acceptance::{arm_for, noise_for_snr, outside};
use common::arms::{planned, random_arm, random_beam};
use flexarm_control::PlantModel;
use flexarm_ident::{
    Comparison, Error, FitOptions, Frf, FrfOptions, Identified, ModelOrder, Multisine,
    OrderSelection, estimate, fit, fit_order, run,
};
use flexarm_plant::{LinearModel, LinearTwin, Plant, PlantParams, RapierPlant};

/// One arm to identify: its parameters, its own model and how many modes to fit.
struct Case {
    what: String,
    params: PlantParams,
    truth: PlantModel,
    n_fit: usize,
}

fn arm_case(seed: u64) -> Case {
    let (segments, drive) = arm_for(seed);
    let (params, truth) = random_arm(7000 + seed, segments, drive);
    Case {
        what: format!("arm {seed}: {segments} segment(s), drive {drive:?}"),
        n_fit: truth.modes.len(),
        params,
        truth,
    }
}

fn beam_case(seed: u64) -> Case {
    let (params, truth, n_fit) = random_beam(8000 + seed);
    Case {
        what: format!(
            "beam {seed}: {} bars, {} of {} modes fitted",
            params.arm.segments.len(),
            n_fit,
            truth.modes.len()
        ),
        params,
        truth,
        n_fit,
    }
}

/// Worst relative error of the frequencies, the dampings and K, and the delay error (s).
fn worst(cmp: &Comparison) -> [f64; 4] {
    let mut w = [0.0f64; 4];
    for row in &cmp.rows {
        let (k, e) = match row.name.as_str() {
            "delay_s" => (3, row.abs_err.abs()),
            "gain" => (2, row.rel_err.abs()),
            n if n.ends_with("damping") => (1, row.rel_err.abs()),
            _ => (0, row.rel_err.abs()),
        };
        w[k] = w[k].max(e);
    }
    w
}

fn identify<P: Plant>(plant: &mut P, ms: &Multisine, case: &Case) -> (Identified, f64) {
    let record = run(plant, ms).expect("experiment");
    let t0 = Instant::now();
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    let sel = fit_order(
        &frf,
        &FitOptions {
            drive_hint_rad_s: Some(case.params.motor.freq_rad_s),
            ..FitOptions::default()
        },
        ModelOrder::Fixed(case.n_fit),
    )
    .unwrap_or_else(|e| panic!("{}: {e}\ntruth {}", case.what, case.truth));
    (sel.identified, t0.elapsed().as_secs_f64())
}

fn noise_free(cases: &[Case]) {
    let mut failures = Vec::new();
    println!(
        "{:<44} {:>9} {:>9} {:>9} {:>9} {:>8}",
        "arm", "freq", "damping", "K", "Td (s)", "fit (s)"
    );
    for case in cases {
        let ms = planned(&case.truth, case.n_fit, 240, 2, 11);
        let mut twin = LinearTwin::new(&case.params).expect("twin");
        let (id, secs) = identify(&mut twin, &ms, case);
        let cmp = Comparison::new(&id, &case.truth);
        let w = worst(&cmp);
        println!(
            "{:<44} {:>9.2e} {:>9.2e} {:>9.2e} {:>9.2e} {:>8.3}",
            case.what, w[0], w[1], w[2], w[3], secs
        );
        let bad = outside(&cmp, &case.what);
        if !bad.is_empty() {
            println!("{cmp}\ntruth {}", case.truth);
        }
        failures.extend(bad);
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn thirty_random_arms_noise_free_on_the_twin() {
    let cases: Vec<Case> = (0..30).map(arm_case).collect();
    noise_free(&cases);
}

#[test]
fn ten_random_beams_noise_free_on_the_twin() {
    let cases: Vec<Case> = (0..10).map(beam_case).collect();
    noise_free(&cases);
}

/// Fits `case` at its fixed order (`Err` as the library returns it).
fn try_fixed<P: Plant>(
    plant: &mut P,
    ms: &Multisine,
    case: &Case,
    order: ModelOrder,
) -> Result<OrderSelection, Error> {
    let record = run(plant, ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    fit_order(
        &frf,
        &FitOptions {
            drive_hint_rad_s: Some(case.params.motor.freq_rad_s),
            ..FitOptions::default()
        },
        order,
    )
}

/// 30 dB SNR (`noise_for_snr`) on 12 arms and 4 beams, every mode the plan keeps asked for
/// (up to three for the beams, whose third pole–zero pair is nearly cancelled at the hub,
/// 0.05–0.3 % apart): a mode the data do not resolve is refused by name at the fixed order
/// (`Error::NotResolved`, or `Error::AtBound`), and `"auto"` then leaves it out with a
/// warning naming it. Of the estimates reported (the fixed order's, else `"auto"`'s), at
/// least 95 % lie within 3 σ of the arm's own model (its first modes).
#[test]
fn thirty_db_snr_estimates_within_three_sigma() {
    let cases: Vec<Case> = (0..12).map(arm_case).chain((0..4).map(beam_case)).collect();
    let (mut within, mut total, mut refused) = (0usize, 0usize, Vec::new());
    for (i, case) in cases.iter().enumerate() {
        let ms = planned(&case.truth, case.n_fit, 240, 6, 21 + i as u64);
        let mut params = case.params.clone();
        params.sensor.noise_std_rad_s = noise_for_snr(&params, &ms, 30.0);
        params.sensor.seed = 300 + i as u64;
        let mut twin = LinearTwin::new(&params).expect("twin");
        let fixed = try_fixed(&mut twin, &ms, case, ModelOrder::Fixed(case.n_fit));
        let id = match fixed {
            Ok(sel) => sel.identified,
            Err(e @ (Error::NotResolved { .. } | Error::AtBound { .. })) => {
                let (Error::NotResolved { modes, .. } | Error::AtBound { modes, .. }) = &e else {
                    unreachable!()
                };
                let text = e.to_string();
                assert!(
                    !modes.is_empty(),
                    "{}: refusal names no mode: {text}",
                    case.what
                );
                for k in modes {
                    let name = if *k == 0 {
                        "the drive pair".to_owned()
                    } else {
                        format!("mode {k}")
                    };
                    assert!(text.contains(&name), "{}: {name} not in {text}", case.what);
                }
                println!("{}: {}-mode fit refused: {text}", case.what, case.n_fit);
                // `"auto"` up to the same order: the largest order it can resolve, naming
                // what it leaves out.
                let mut twin = LinearTwin::new(&params).expect("twin");
                let sel = try_fixed(
                    &mut twin,
                    &ms,
                    case,
                    ModelOrder::Auto {
                        max_modes: case.n_fit,
                    },
                )
                .unwrap_or_else(|e| panic!("{}: auto: {e}", case.what));
                assert!(
                    sel.n_modes < case.n_fit,
                    "{}: auto chose the refused order",
                    case.what
                );
                // Every order above the chosen one that was tried failed and is named.
                for t in sel.tried.iter().filter(|t| t.n_modes > sel.n_modes) {
                    let k = t.n_modes;
                    let named = sel
                        .warnings
                        .iter()
                        .any(|w| w.contains(&format!("the {k}-mode fit")));
                    assert!(
                        t.error.is_some() && named,
                        "{}: the {k}-mode order dropped without a warning naming it: {:?} {:?}",
                        case.what,
                        sel.tried,
                        sel.warnings
                    );
                }
                assert!(
                    !sel.warnings.is_empty(),
                    "{}: auto dropped modes silently: {:?}",
                    case.what,
                    sel.tried
                );
                println!(
                    "  auto: {} mode(s); {}",
                    sel.n_modes,
                    sel.warnings.join(" | ")
                );
                refused.push(format!("{}: {:?}", case.what, modes));
                sel.identified
            }
            Err(e) => panic!("{}: {e}\ntruth {}", case.what, case.truth),
        };
        let mut truth = case.truth.clone();
        truth.modes.truncate(id.model.modes.len());
        let cmp = Comparison::new(&id, &truth);
        let n_within = cmp.rows.iter().filter(|r| r.sigmas() < 3.0).count();
        println!(
            "{}: {} mode(s) reported, {n_within} of {} within 3 σ; χ²/dof {:.3}",
            case.what,
            id.model.modes.len(),
            cmp.rows.len(),
            id.quality.reduced_chi2
        );
        if n_within < cmp.rows.len() {
            println!("{cmp}");
        }
        within += n_within;
        total += cmp.rows.len();
    }
    let fraction = within as f64 / total as f64;
    println!(
        "|err|/σ < 3 for {within} of {total} ({:.1} %); refused by name: {refused:?}",
        100.0 * fraction
    );
    assert!(
        fraction >= 0.95,
        "only {:.1} % within 3 σ",
        100.0 * fraction
    );
}

/// The rapier arm's own model at the experiment's lines: its exact sampled response
/// (`LinearModel::simulated_response`: the arm as rapier's integrator steps it, the drive's
/// hand-over, the delay lines; from the matrices, no simulation) put in the model form by the
/// same fit at the same order, started from the integrator's modes
/// (`LinearModel::simulated_model`, or the nominal ones when a top mode of a fine chain
/// makes that model unrepresentable). The integrator shifts the modes from the continuous
/// ones by about `ζωh/2` (e.g. −1.7 % on a beam's third mode at ζ 0.18, 431 rad/s).
fn rapier_reference(case: &Case, ms: &Multisine) -> PlantModel {
    let lm = LinearModel::new(&case.params).expect("linear model");
    let sim = &case.params.sim;
    let mut start = lm
        .simulated_model(sim)
        .ok()
        .filter(|m| m.modes.len() >= case.n_fit)
        .unwrap_or_else(|| case.truth.clone());
    start.modes.truncate(case.n_fit);
    start.delay_s = case.truth.delay_s;
    let lines = ms.freq_rad_s();
    let mut frf = Frf::from_model(&start, &lines, Some(sim.dt_s)).expect("lines");
    frf.response = lm
        .simulated_response(sim, &lines)
        .expect("exact sampled response");
    fit(
        &frf,
        &FitOptions {
            n_modes: case.n_fit,
            initial: Some(start),
            drive_hint_rad_s: Some(case.params.motor.freq_rad_s),
            ..FitOptions::default()
        },
    )
    .unwrap_or_else(|e| panic!("{}: reference fit: {e}", case.what))
    .model
}

/// On rapier: the acceptance's tolerances against the rapier arm's own model
/// ([`rapier_reference`]); the errors against the continuous nominal are printed beside.
fn on_rapier(cases: &[Case]) {
    let mut failures = Vec::new();
    for case in cases {
        let ms = planned(&case.truth, case.n_fit, 240, 2, 31);
        let t0 = Instant::now();
        let mut arm = RapierPlant::new(&case.params).expect("rapier arm");
        let (id, secs) = identify(&mut arm, &ms, case);
        let reference = rapier_reference(case, &ms);
        let cmp = Comparison::new(&id, &reference);
        let w = worst(&cmp);
        let wn = worst(&Comparison::new(&id, &case.truth));
        println!(
            "rapier {}: worst freq {:.2e}, damping {:.2e}, K {:.2e}, Td {:.2e} s \
             (against the nominal: {:.2e}, {:.2e}, {:.2e}, {:.2e} s); \
             experiment + fit {:.1} s (fit {secs:.3} s)",
            case.what,
            w[0],
            w[1],
            w[2],
            w[3],
            wn[0],
            wn[1],
            wn[2],
            wn[3],
            t0.elapsed().as_secs_f64()
        );
        let bad = outside(&cmp, &case.what);
        if !bad.is_empty() {
            println!("{cmp}");
        }
        failures.extend(bad);
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The normal tier's rapier sample: one two-segment arm (a beam's bar chain of 8–32 bars
/// over periods of up to 100 s is the long tier's).
#[test]
fn one_arm_on_rapier() {
    on_rapier(&[arm_case(5)]);
}

/// The long tier: four arms (1–4 segments, every drive position) and two beams on rapier.
/// The beams are 7 (14 bars, three modes fitted) and 3 (17 bars, two): beams 1 and 4 (14
/// and 15 bars) diverge on rapier at the default 4 substeps (hub rate ~1e297 within the
/// first second; stable at 16, four times slower), and the 27–32-bar beams take ~3 s of
/// rapier per simulated second.
#[test]
#[ignore = "long tier: rapier experiments of four arms and two beams"]
fn four_arms_and_two_beams_on_rapier() {
    on_rapier(&[
        arm_case(0),
        arm_case(5),
        arm_case(10),
        arm_case(3),
        beam_case(7),
        beam_case(3),
    ]);
}
