//! Bad input never panics: a record shorter than two periods, a band above the Nyquist
//! frequency, zero excitation and NaN in the data are typed errors.

use crate::common;

use flexarm_control::PlantModel;
use flexarm_ident::{
    Error, FitOptions, Frf, FrfOptions, Multisine, MultisineSpec, Record, estimate, fit, run,
};
use flexarm_plant::Plant;

fn small_excitation() -> Multisine {
    Multisine::new(MultisineSpec {
        period_s: 2.0,
        band_lo_rad_s: 3.2,
        band_hi_rad_s: 300.0,
        n_lines: 40,
        periods: 2,
        transient_periods: 1,
        crest_iterations: 5,
        ..MultisineSpec::default()
    })
    .expect("valid")
}

fn paper_record(ms: &Multisine) -> Record {
    let mut plant = common::SimPlant::new(&PlantModel::paper(), ms.dt_s());
    run(&mut plant, ms).expect("experiment")
}

#[test]
fn record_shorter_than_two_periods() {
    let ms = small_excitation();
    let mut r = paper_record(&ms);
    let keep = 2 * ms.period_samples() + ms.period_samples() / 2; // transient + 1.5 periods
    r.torque_nm.truncate(keep);
    r.rate_rad_s.truncate(keep);
    let e = estimate(&r, &FrfOptions::default()).expect_err("too short");
    assert!(
        matches!(
            e,
            Error::RecordTooShort {
                periods: 1,
                needed: 2,
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn band_above_nyquist() {
    let e = Multisine::new(MultisineSpec {
        band_hi_rad_s: 3500.0,
        ..MultisineSpec::default()
    })
    .expect_err("above π/dt");
    assert!(
        matches!(e, Error::InvalidParameter { ref name, .. } if name == "band_hi_rad_s"),
        "{e}"
    );
    let frf = Frf {
        dt_s: Some(1e-3),
        freq_rad_s: vec![10.0, 5000.0],
        response: vec![num_complex::Complex64::new(1.0, 0.0); 2],
        std_err: vec![0.0; 2],
        periods: 0,
    };
    assert!(matches!(
        fit(&frf, &FitOptions::default()),
        Err(Error::InvalidParameter { .. } | Error::Inconsistent { .. })
    ));
}

#[test]
fn zero_excitation() {
    let ms = small_excitation();
    let mut r = paper_record(&ms);
    r.torque_nm.iter_mut().for_each(|u| *u = 0.0);
    let e = estimate(&r, &FrfOptions::default()).expect_err("no torque");
    assert!(matches!(e, Error::ZeroExcitation { .. }), "{e}");
}

#[test]
fn nan_in_the_data() {
    let ms = small_excitation();
    let mut r = paper_record(&ms);
    r.rate_rad_s[1234] = f64::NAN;
    let e = estimate(&r, &FrfOptions::default()).expect_err("NaN");
    assert!(
        matches!(e, Error::NonFinite { ref signal, index: 1234 } if signal == "rate_rad_s"),
        "{e}"
    );
    let mut frf = estimate(&paper_record(&ms), &FrfOptions::default()).expect("clean");
    frf.response[3].re = f64::NAN;
    assert!(matches!(
        fit(&frf, &FitOptions::default()),
        Err(Error::NonFinite { .. })
    ));
}

/// A plant that breaks down returns NaN: the experiment stops with a typed error.
struct Broken;

impl Plant for Broken {
    fn dt_s(&self) -> f64 {
        1e-3
    }
    fn step(&mut self, _torque_cmd_nm: f64) -> f64 {
        f64::NAN
    }
    fn reset(&mut self) {}
    fn time_s(&self) -> f64 {
        0.0
    }
}

#[test]
fn nan_from_the_plant_and_mismatched_sample_time() {
    let ms = small_excitation();
    assert!(matches!(
        run(&mut Broken, &ms),
        Err(Error::NonFinite { index: 0, .. })
    ));
    let mut slow = common::SimPlant::new(&PlantModel::paper(), 2e-3);
    assert!(matches!(
        run(&mut slow, &ms),
        Err(Error::Inconsistent { .. })
    ));
}

#[test]
fn too_few_lines_for_the_parameters() {
    let truth = PlantModel::paper();
    let frf = Frf::from_model(&truth, &[1.0, 2.0, 3.0, 4.0], None).expect("valid");
    assert!(matches!(
        fit(&frf, &FitOptions::default()),
        Err(Error::Inconsistent { .. })
    ));
}
