//! The fit recovers exact continuous-time responses with 0, 1 and 2 flexible modes, and the
//! delay even when it is far from the phase-slope guess of a lightly damped plant.

use flexarm_control::{FlexMode, PlantModel, PolePair};
use flexarm_ident::{Comparison, FitOptions, Frf, Multisine, MultisineSpec, fit};

fn lines(hi: f64) -> Vec<f64> {
    Multisine::new(MultisineSpec {
        band_hi_rad_s: hi,
        n_lines: 150,
        crest_iterations: 0,
        ..MultisineSpec::default()
    })
    .expect("valid")
    .freq_rad_s()
}

fn check(truth: &PlantModel, hi: f64, tol: f64) {
    let frf = Frf::from_model(truth, &lines(hi), None).expect("valid");
    let id = fit(
        &frf,
        &FitOptions {
            n_modes: truth.modes.len(),
            ..FitOptions::default()
        },
    )
    .expect("fit");
    let cmp = Comparison::new(&id, truth);
    println!("{cmp}");
    for r in &cmp.rows {
        assert!(r.rel_err.abs() < tol, "{}: {}", r.name, r.rel_err);
    }
}

#[test]
fn motor_only() {
    let mut m = PlantModel::paper();
    m.modes.clear();
    check(&m, 400.0, 1e-6);
}

#[test]
fn paper_plant_one_mode() {
    check(&PlantModel::paper(), 400.0, 1e-6);
}

#[test]
fn two_modes_and_a_long_delay() {
    let mut m = PlantModel::paper();
    m.delay_s = 0.35;
    m.modes.push(FlexMode {
        antiresonance_rad_s: 260.0,
        antiresonance_damping: 0.05,
        resonance_rad_s: 300.0,
        resonance_damping: 0.03,
    });
    check(&m, 600.0, 1e-6);
}

#[test]
fn well_damped_motor_without_a_peak() {
    let m = PlantModel {
        gain: 5.0,
        delay_s: 0.05,
        motor: PolePair {
            freq_rad_s: 60.0,
            damping: 0.7,
        },
        modes: vec![FlexMode {
            antiresonance_rad_s: 150.0,
            antiresonance_damping: 0.1,
            resonance_rad_s: 180.0,
            resonance_damping: 0.04,
        }],
    };
    check(&m, 500.0, 1e-6);
}
