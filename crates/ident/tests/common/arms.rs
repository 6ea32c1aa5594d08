//! Seeded random arms in the physical form (hub inertia, segments with mass, length,
//! inertia, joint stiffness and damping) and a generic wide-band experiment.
//!
//! Documented ranges of [`random_arm`] (uniform in log unless noted):
//! * segments: 1–4 (given);
//! * hub inertia 0.005–0.05 kg·m²;
//! * each segment a uniform rod: mass 0.05–0.5 kg, length 0.1–0.5 m;
//! * joint stiffness: set so that the joint's own frequency `√(k/J_joint)` is 40–400 rad/s
//!   (`J_joint` the rod's inertia about its proximal joint);
//! * joint damping: `c = 2ζ√(k J_joint)` with ζ 0.01–0.08;
//! * drive pair: ζ0 0.1–0.5 (uniform), ω0 below (0.4–0.8 × ω̃1), between two modes (the
//!   geometric mean of ω1 and ω̃2; of ω̃1 and ω1 for one mode) or above (1.3–2 × the last
//!   resonance) the modes, as asked;
//! * delays 0.1 + 0.1 s.
//!
//! Draws are rejected until the nominal model is identifiable from the band: every mode
//! under-damped (ζ ≤ 0.3), every frequency in 20–700 rad/s, the drive pair at least 8 %
//! (in frequency) from every mode frequency, consecutive mode frequencies at least 4 % apart.
#![allow(dead_code)]

use flexarm_control::{PlantModel, SplitMix64};
use flexarm_ident::{DenseBand, Multisine, MultisineSpec};
use flexarm_plant::{ArmParams, DelayParams, LinearModel, MotorParams, PlantParams, SegmentParams};

/// Where the drive pair sits relative to the modes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Drive {
    Below,
    Between,
    Above,
}

fn log_uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.next_f64()).exp()
}

fn uniform(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * rng.next_f64()
}

/// The mode frequencies of a model, in order: ω̃1, ω1, ω̃2, …
fn mode_freqs(m: &PlantModel) -> Vec<f64> {
    m.modes
        .iter()
        .flat_map(|f| [f.antiresonance_rad_s, f.resonance_rad_s])
        .collect()
}

/// A random arm of `segments` segments with the drive pair `drive`, and its nominal model.
pub fn random_arm(seed: u64, segments: usize, drive: Drive) -> (PlantParams, PlantModel) {
    let mut rng = SplitMix64::new(seed);
    for _ in 0..10_000 {
        let arm = ArmParams {
            hub_inertia_kg_m2: log_uniform(&mut rng, 0.005, 0.05),
            hub_radius_m: 0.0,
            hub_friction_nms_per_rad: 0.0,
            segments: (0..segments)
                .map(|_| {
                    let mass = log_uniform(&mut rng, 0.05, 0.5);
                    let len = log_uniform(&mut rng, 0.1, 0.5);
                    let j = mass * len * len / 3.0;
                    let w = log_uniform(&mut rng, 40.0, 400.0);
                    let k = j * w * w;
                    let zeta = log_uniform(&mut rng, 0.01, 0.08);
                    SegmentParams::uniform_rod(mass, len, k, 2.0 * zeta * (k * j).sqrt())
                })
                .collect(),
        };
        let zeta0 = uniform(&mut rng, 0.1, 0.5);
        let pick = rng.next_f64();
        let params = PlantParams {
            arm,
            motor: MotorParams {
                freq_rad_s: 100.0,
                damping: zeta0,
                torque_limit_nm: None,
            },
            delay: DelayParams::default(),
            ..PlantParams::default()
        };
        let Ok(nominal) = LinearModel::new(&params).and_then(|m| m.nominal_model()) else {
            continue;
        };
        let f = mode_freqs(&nominal);
        let ok_modes = nominal
            .modes
            .iter()
            .all(|m| m.antiresonance_damping <= 0.3 && m.resonance_damping <= 0.3)
            && f.iter().all(|w| (20.0..=700.0).contains(w))
            && f.windows(2).all(|p| p[1] > 1.04 * p[0]);
        if !ok_modes {
            continue;
        }
        let w0 = match drive {
            Drive::Below => f[0] * (0.4 + 0.4 * pick),
            Drive::Between if f.len() >= 4 => (f[1] * f[2]).sqrt(),
            Drive::Between => (f[0] * f[1]).sqrt(),
            Drive::Above => f[f.len() - 1] * (1.3 + 0.7 * pick),
        };
        if w0 > 700.0 || f.iter().any(|w| (w0 / w).ln().abs() < 0.08f64.ln_1p()) {
            continue;
        }
        let mut params = params;
        params.motor.freq_rad_s = w0;
        let mut nominal = nominal;
        nominal.motor.freq_rad_s = w0;
        nominal
            .validate()
            .expect("nominal model of a chain is valid");
        return (params, nominal);
    }
    panic!("no admissible arm for seed {seed}");
}

/// A generic experiment without knowledge of the arm: 12.567 s periods (0.5 rad/s lines),
/// 400 log-spaced lines over [0.5, 1000] rad/s, one transient + `periods` measured periods.
pub fn wide_band(periods: usize, seed: u64) -> Multisine {
    Multisine::new(MultisineSpec {
        dt_s: 1e-3,
        period_s: 12.567, // 0.49998 rad/s fundamental
        band_lo_rad_s: 0.5,
        band_hi_rad_s: 1000.0,
        n_lines: 400,
        dense: Vec::new(),
        periods,
        transient_periods: 1,
        seed,
        ..MultisineSpec::default()
    })
    .expect("valid excitation")
}

/// A wide-band experiment (200 log-spaced lines over [0.5, 1000] rad/s, one transient +
/// `periods` measured periods) designed with the knowledge of the arm an experimenter has
/// (its nominal model): the output spectrum is flattened with the nominal model
/// ([`MultisineSpec::flatten_output_of`], the same SNR on every line); the period is long enough that the harmonic spacing `2π/period` is
/// at most the half-power half-width `ζω` of the sharpest resonance or anti-resonance (so
/// lines fall inside every notch and peak, and the transient period lets the slowest mode
/// decay by `e^{-2π}`), capped at 100 s; 16 extra lines within ±3ζ̃ (clamped to ±2–30 %) of
/// every anti-resonance, where the response is smallest, and 4 within ±2ζ (at least ±1 %)
/// of every resonance (few: a resonance's lines carry much of the output power, so of the
/// noise at a given SNR).
pub fn designed_for(nominal: &PlantModel, periods: usize, seed: u64) -> Multisine {
    let mut pairs = vec![nominal.motor];
    let mut dense = Vec::new();
    for m in &nominal.modes {
        pairs.push(m.antiresonance());
        pairs.push(m.resonance());
        dense.push(DenseBand {
            center_rad_s: m.antiresonance_rad_s,
            half_width_rel: (3.0 * m.antiresonance_damping).clamp(0.02, 0.3),
            n_lines: 16,
        });
        dense.push(DenseBand {
            center_rad_s: m.resonance_rad_s,
            half_width_rel: (2.0 * m.resonance_damping).clamp(0.01, 0.3),
            n_lines: 4,
        });
    }
    let sharpest = pairs
        .iter()
        .map(|p| p.damping * p.freq_rad_s)
        .fold(f64::INFINITY, f64::min);
    let period_s = (2.0 * std::f64::consts::PI / sharpest).clamp(12.567, 100.0);
    Multisine::new(MultisineSpec {
        dt_s: 1e-3,
        period_s,
        band_lo_rad_s: 0.5,
        band_hi_rad_s: 1000.0,
        n_lines: 200,
        dense,
        flatten_output_of: Some(nominal.clone()),
        periods,
        transient_periods: 1,
        seed,
        ..MultisineSpec::default()
    })
    .expect("valid excitation")
}

/// A random beam link (`flexarm_plant::BeamParams`: a Hencky bar chain), its nominal model
/// and how many of its modes an experiment at 1 ms can excite and fit (at most three).
///
/// Documented ranges of [`random_beam`] (uniform in log unless noted):
/// * a strip of steel, aluminium or brass (E 200 / 69 / 100 GPa, ρ 7850 / 2700 / 8500
///   kg/m³, in turn), length 0.3–1 m, width 10–40 mm, thickness 1–4 mm (EI = E b h³/12,
///   ρA = ρ b h), 8–32 bars (uniform integer);
/// * hub inertia 0.5–5 × the link's inertia about the hub, hub radius 0–20 mm (uniform);
/// * a tip mass (every second beam) of 0.1–1 × the link's mass, with a tip inertia (every
///   second of those) of `m_t (5–20 mm)²`;
/// * material damping: first-resonance damping ratio 0.005–0.03;
/// * drive pair ζ0 0.1–0.5 (uniform), ω0 30–400 rad/s;
/// * delays 0.1 + 0.1 s, dt 1 ms.
///
/// Draws are rejected unless the first anti-resonance is at least 3 rad/s, every fitted
/// factor has ζ ≤ 0.3, the drive is at least 8 % from every fitted mode frequency and
/// consecutive fitted modes (a resonance and the next anti-resonance) are at least 4 % apart. The fitted modes: the lowest ones
/// whose factors have `ω(1 + ζ) ≤ 0.8·π/dt` (what the scene plan can excite) and `ζ ≤ 0.3`
/// (the documented resonant range), at most 3.
pub fn random_beam(seed: u64) -> (PlantParams, PlantModel, usize) {
    use flexarm_plant::BeamParams;
    let mut rng = SplitMix64::new(seed);
    let materials = [(200e9, 7850.0), (69e9, 2700.0), (100e9, 8500.0)];
    let cap = 0.8 * std::f64::consts::PI / 1e-3;
    for attempt in 0..10_000u64 {
        let (e, rho) = materials[((seed + attempt) % 3) as usize];
        let length = log_uniform(&mut rng, 0.3, 1.0);
        let b = log_uniform(&mut rng, 0.01, 0.04);
        let h = log_uniform(&mut rng, 0.001, 0.004);
        let rho_a = rho * b * h;
        let link_j = rho_a * length.powi(3) / 3.0;
        let tip = seed % 2 == 1;
        let tip_mass = if tip {
            log_uniform(&mut rng, 0.1, 1.0) * rho_a * length
        } else {
            0.0
        };
        let tip_inertia = if tip && seed % 4 == 3 {
            tip_mass * log_uniform(&mut rng, 0.005, 0.02).powi(2)
        } else {
            0.0
        };
        let beam = BeamParams {
            length_m: length,
            flexural_rigidity_nm2: e * b * h.powi(3) / 12.0,
            mass_per_length_kg_m: rho_a,
            segments: 8 + (rng.next_f64() * 25.0) as usize,
            tip_mass_kg: tip_mass,
            tip_inertia_kg_m2: tip_inertia,
            hub_inertia_kg_m2: log_uniform(&mut rng, 0.5, 5.0) * link_j,
            hub_radius_m: uniform(&mut rng, 0.0, 0.02),
            damping_ratio: log_uniform(&mut rng, 0.005, 0.03),
        };
        let zeta0 = uniform(&mut rng, 0.1, 0.5);
        let w0 = log_uniform(&mut rng, 30.0, 400.0);
        let Ok(arm) = beam.bar_chain() else { continue };
        let params = PlantParams {
            arm,
            motor: MotorParams {
                freq_rad_s: w0,
                damping: zeta0,
                torque_limit_nm: None,
            },
            delay: DelayParams::default(),
            ..PlantParams::default()
        };
        let Ok(nominal) = LinearModel::new(&params).and_then(|m| m.nominal_model()) else {
            continue;
        };
        let ok = |p: flexarm_control::PolePair| {
            p.damping <= 0.3 && p.freq_rad_s * (1.0 + p.damping) <= cap
        };
        let n_fit = nominal
            .modes
            .iter()
            .take_while(|m| ok(m.antiresonance()) && ok(m.resonance()))
            .count()
            .min(3);
        if n_fit == 0 {
            continue;
        }
        let fitted: Vec<_> = nominal.modes[..n_fit].to_vec();
        let f: Vec<f64> = fitted
            .iter()
            .flat_map(|m| [m.antiresonance_rad_s, m.resonance_rad_s])
            .collect();
        let fine = f[0] >= 3.0
            && fitted
                .iter()
                .all(|m| m.antiresonance_damping <= 0.3 && m.resonance_damping <= 0.3)
            && fitted
                .windows(2)
                .all(|p| p[1].antiresonance_rad_s > 1.04 * p[0].resonance_rad_s)
            && f.iter().all(|w| (w0 / w).ln().abs() >= 0.08f64.ln_1p());
        if !fine {
            continue;
        }
        return (params, nominal, n_fit);
    }
    panic!("no admissible beam for seed {seed}");
}

/// The experiment the scene plan designs for the first `n_fit` modes of `nominal`
/// (`flexarm_scenario`'s `plan/ident.rs`, restated here): log-spaced lines over
/// `[0.5, hi]` with `hi` 1.3 × the highest fitted frequency (at least 1000 rad/s, at most
/// 0.8·π/dt), `lines/2` of them, plus `lines/2` dense lines (at least 6 per factor) within
/// ±2ζ (1–30 %) of the drive and every fitted factor, a period of at least
/// `2π/(ζω)` of the sharpest fitted factor (two lines in its half-power band; 12.567–100 s),
/// one transient + `periods` measured periods.
pub fn planned(
    nominal: &PlantModel,
    n_fit: usize,
    lines: usize,
    periods: usize,
    seed: u64,
) -> Multisine {
    let cap = 0.8 * std::f64::consts::PI / 1e-3;
    let mut factors = vec![nominal.motor];
    for m in &nominal.modes[..n_fit] {
        factors.push(m.antiresonance());
        factors.push(m.resonance());
    }
    let top = factors
        .iter()
        .skip(1)
        .map(|f| f.freq_rad_s)
        .fold(0.0, f64::max);
    let hi = (1.3 * top).clamp(1000.0, cap);
    factors.retain(|f| f.freq_rad_s <= hi);
    let per = (lines / 2 / factors.len()).max(6);
    let dense = factors
        .iter()
        .map(|f| DenseBand {
            center_rad_s: f.freq_rad_s,
            half_width_rel: (2.0 * f.damping).clamp(0.01, 0.3),
            n_lines: per,
        })
        .collect();
    let sharpest = factors
        .iter()
        .skip(1)
        .map(|f| f.damping * f.freq_rad_s)
        .fold(f64::INFINITY, f64::min);
    let period_s = (2.0 * std::f64::consts::PI / sharpest).clamp(12.567, 100.0);
    Multisine::new(MultisineSpec {
        dt_s: 1e-3,
        period_s,
        band_lo_rad_s: 0.5,
        band_hi_rad_s: hi,
        n_lines: lines - lines / 2,
        dense,
        periods,
        transient_periods: flexarm_ident::transient_periods(nominal, period_s),
        seed,
        ..MultisineSpec::default()
    })
    .expect("valid excitation")
}
