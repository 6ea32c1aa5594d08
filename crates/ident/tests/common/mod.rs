//! Test-only plants and excitations shared by the behaviour tests.
#![allow(dead_code)]

pub mod acceptance;
pub mod arms;

use std::collections::VecDeque;

use flexarm_control::{DiscreteSs, PlantModel, SplitMix64, StateSpace};
use flexarm_ident::{Comparison, DenseBand, Multisine, MultisineSpec};
use flexarm_plant::Plant;

/// Exact ZOH simulation of a `PlantModel` with an integer-sample input delay line:
/// `u[k]` is held on `[kT, (k+1)T)` and `y[k]` is the rate at the end of the step,
/// `t = (k+1)T` (the plant crate's timing).
pub struct SimPlant {
    dss: DiscreteSs,
    line: VecDeque<f64>,
    delay_samples: usize,
    dt_s: f64,
    steps: u64,
    noise_std: f64,
    seed: u64,
    rng: SplitMix64,
}

impl SimPlant {
    pub fn new(model: &PlantModel, dt_s: f64) -> Self {
        let dss = StateSpace::realise(&model.delay_free())
            .expect("proper")
            .zoh(dt_s)
            .expect("dt");
        let delay_samples = (model.delay_s / dt_s).round() as usize;
        Self {
            dss,
            line: VecDeque::from(vec![0.0; delay_samples]),
            delay_samples,
            dt_s,
            steps: 0,
            noise_std: 0.0,
            seed: 7,
            rng: SplitMix64::new(7),
        }
    }

    pub fn with_noise(mut self, noise_std: f64, seed: u64) -> Self {
        self.noise_std = noise_std;
        self.seed = seed;
        self.rng = SplitMix64::new(seed);
        self
    }
}

impl Plant for SimPlant {
    fn dt_s(&self) -> f64 {
        self.dt_s
    }
    fn step(&mut self, torque_cmd_nm: f64) -> f64 {
        self.line.push_back(torque_cmd_nm);
        let u = self.line.pop_front().unwrap_or(0.0);
        self.dss.advance(u);
        let y = self.dss.output_free();
        self.steps += 1;
        y + self.noise_std * self.rng.next_normal()
    }
    fn reset(&mut self) {
        self.dss.reset();
        self.line = VecDeque::from(vec![0.0; self.delay_samples]);
        self.steps = 0;
        self.rng = SplitMix64::new(self.seed);
    }
    fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }
}

/// A 60 s record at 1 kHz: 10 s periods, one transient + five measured, dense lines around
/// the paper's motor pair and mode.
pub fn paper_excitation() -> Multisine {
    Multisine::new(MultisineSpec {
        dt_s: 1e-3,
        period_s: 10.0,
        band_lo_rad_s: 1.0,
        band_hi_rad_s: 400.0,
        n_lines: 120,
        dense: vec![
            DenseBand {
                center_rad_s: 95.0,
                half_width_rel: 0.25,
                n_lines: 40,
            },
            DenseBand {
                center_rad_s: 120.0,
                half_width_rel: 0.15,
                n_lines: 40,
            },
        ],
        periods: 5,
        transient_periods: 1,
        ..MultisineSpec::default()
    })
    .expect("valid excitation")
}

/// RMS of a signal after its first `skip` samples.
pub fn rms(x: &[f64], skip: usize) -> f64 {
    let x = &x[skip..];
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
}

/// The acceptance of a fit to a noisy (30 dB SNR) record: delay within 1 ms, dampings within
/// 10 %, every other parameter within 1 %, and each estimate within 3 σ of the truth.
pub fn assert_noisy_fit_within(cmp: &Comparison, seed: u64) {
    for row in &cmp.rows {
        let ok = match row.name.as_str() {
            "delay_s" => row.abs_err.abs() < 1e-3,
            n if n.ends_with("damping") => row.rel_err.abs() < 0.10,
            _ => row.rel_err.abs() < 0.01,
        };
        assert!(ok, "seed {seed}: {} off by {}", row.name, row.rel_err);
        assert!(
            row.sigmas() < 3.0,
            "seed {seed}: {} is {:.2} σ away",
            row.name,
            row.sigmas()
        );
    }
}
