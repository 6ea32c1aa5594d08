//! On the plant crate's linear twin (paper-sized arm, one mode, Td = 0.1 + 0.1 s): without
//! noise every parameter is within 0.1 % of the analytic nominal model and the delay within
//! 0.1 ms; at about 30 dB SNR frequencies are within 1 %, dampings within 10 %, K within 1 %,
//! the delay within 1 ms, and the nominal values lie inside the reported ±3σ.

use crate::common;

use flexarm_ident::{Comparison, FitOptions, FrfOptions, estimate, fit, run};
use flexarm_plant::{LinearModel, LinearTwin, PlantParams};

#[test]
fn noise_free_twin_within_a_tenth_of_a_percent() {
    let params = PlantParams::default();
    let nominal = LinearModel::new(&params)
        .expect("linear model")
        .nominal_model()
        .expect("nominal");
    let ms = common::paper_excitation();
    let mut twin = LinearTwin::new(&params).expect("twin");
    let record = run(&mut twin, &ms).expect("experiment");
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    let id = fit(&frf, &FitOptions::default()).expect("fit");
    let cmp = Comparison::new(&id, &nominal);
    println!("{cmp}\n{:?}", id.quality);
    for row in &cmp.rows {
        if row.name == "delay_s" {
            assert!(row.abs_err.abs() < 1e-4, "{}: {}", row.name, row.abs_err);
        } else {
            assert!(row.rel_err.abs() < 1e-3, "{}: {}", row.name, row.rel_err);
        }
    }
}

#[test]
fn thirty_db_snr_twin_within_tolerance_and_three_sigma() {
    let clean = PlantParams::default();
    let nominal = LinearModel::new(&clean)
        .expect("linear model")
        .nominal_model()
        .expect("nominal");
    let ms = common::paper_excitation();
    let clean_rec = run(&mut LinearTwin::new(&clean).expect("twin"), &ms).expect("experiment");
    let noise_std = common::rms(&clean_rec.rate_rad_s, ms.period_samples()) / 10f64.powf(1.5);
    for seed in [1u64, 2, 3] {
        let mut params = clean.clone();
        params.sensor.noise_std_rad_s = noise_std;
        params.sensor.seed = seed;
        let mut twin = LinearTwin::new(&params).expect("twin");
        let record = run(&mut twin, &ms).expect("experiment");
        let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
        let id = fit(&frf, &FitOptions::default()).expect("fit");
        let cmp = Comparison::new(&id, &nominal);
        println!("seed {seed}\n{cmp}\n{:?}", id.quality);
        common::assert_noisy_fit_within(&cmp, seed);
    }
}
