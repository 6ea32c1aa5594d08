//! With sensor noise at about 30 dB SNR, frequencies are within 1 %, dampings within 10 %,
//! K within 1 %, the delay within 1 ms, and the true values lie inside ±3σ.

use crate::common;

use flexarm_control::PlantModel;
use flexarm_ident::{Comparison, FitOptions, FrfOptions, estimate, fit, run};

#[test]
fn thirty_db_snr_record_of_the_paper_plant() {
    let truth = PlantModel::paper();
    let ms = common::paper_excitation();
    let mut clean = common::SimPlant::new(&truth, ms.dt_s());
    let clean_rec = run(&mut clean, &ms).expect("clean experiment");
    let signal_rms = common::rms(&clean_rec.rate_rad_s, ms.period_samples());
    let noise_std = signal_rms / 10f64.powf(30.0 / 20.0);
    for seed in [11u64, 12, 13] {
        let mut plant = common::SimPlant::new(&truth, ms.dt_s()).with_noise(noise_std, seed);
        let record = run(&mut plant, &ms).expect("experiment");
        let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
        let id = fit(&frf, &FitOptions::default()).expect("fit");
        let cmp = Comparison::new(&id, &truth);
        println!("seed {seed}\n{cmp}\n{:?}", id.quality);
        common::assert_noisy_fit_within(&cmp, seed);
        assert!(
            id.quality.reduced_chi2 < 3.0,
            "reduced χ² {}",
            id.quality.reduced_chi2
        );
    }
}
