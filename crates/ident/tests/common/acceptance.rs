//! The any-arm acceptance shared by the twin and rapier tests: which arm each seed draws,
//! the tolerances, the noise for an SNR and the closed-loop check of the design.

use flexarm_control::PlantModel;
use flexarm_control::analysis::OpenLoop;
use flexarm_control::design::{DesignParams, SmithDesign};
use flexarm_ident::{Comparison, Multisine, run};
use flexarm_plant::{LinearTwin, PlantParams};

use super::arms::Drive;

/// Segments cycle 1–4 with the seed, the drive pair below, between and above the modes in
/// turn (every combination within 12 seeds).
pub fn arm_for(seed: u64) -> (usize, Drive) {
    let drives = [Drive::Below, Drive::Between, Drive::Above];
    (1 + (seed % 4) as usize, drives[(seed / 4 % 3) as usize])
}

/// What is outside the acceptance's tolerances: frequencies 1 %, dampings 10 %, K 0.5 %,
/// delay 1 ms.
pub fn outside(cmp: &Comparison, what: &str) -> Vec<String> {
    cmp.rows
        .iter()
        .filter(|row| match row.name.as_str() {
            "delay_s" => row.abs_err.abs() >= 1e-3,
            "gain" => row.rel_err.abs() >= 5e-3,
            n if n.ends_with("damping") => row.rel_err.abs() >= 0.10,
            _ => row.rel_err.abs() >= 0.01,
        })
        .map(|row| format!("{what}: {} off by {:e}", row.name, row.rel_err))
        .collect()
}

pub fn assert_within(cmp: &Comparison, what: &str) {
    let bad = outside(cmp, what);
    assert!(bad.is_empty(), "{bad:?}\n{cmp}");
}

/// The proposed controller designed from the identified model (ε = 0.05/ω_max) is stable in
/// closed loop with the nominal plant (control's stability verdict).
pub fn assert_design_stable(identified: &PlantModel, nominal: &PlantModel, what: &str) {
    let mut p = DesignParams::for_plant(identified);
    p.epsilon_s = 0.05 / identified.max_freq_rad_s();
    let d = SmithDesign::new(&p).expect("design");
    let v = OpenLoop::from_plant(nominal, &d.c1())
        .expect("loop")
        .stability()
        .expect("verdict");
    assert!(v.is_stable(), "{what}: {v:?}");
}

/// The sensor noise for `snr_db`: `σ = rms(y)/10^(snr/20)`, with `y` the noise-free hub-rate
/// response of the linear twin to the excitation over the measured periods (the transient
/// periods excluded; the rapier arm's response differs by its integrator's ~0.1 %).
pub fn noise_for_snr(params: &PlantParams, ms: &Multisine, snr_db: f64) -> f64 {
    let mut clean = LinearTwin::new(params).expect("twin");
    let rec = run(&mut clean, ms).expect("clean experiment");
    let skip = ms.spec().transient_periods * ms.period_samples();
    super::rms(&rec.rate_rad_s, skip) / 10f64.powf(snr_db / 20.0)
}
