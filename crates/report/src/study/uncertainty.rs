//! Parameter uncertainty against `1/|T0|` and the robust-stability test (23) (the paper's
//! Figs. 10 and 12), for a given feedback controller and nominal model.
//!
//! ```text
//! UncertaintyStudy { nominal P0, controller C, v, random N, seed, mismatch m, grid }
//!   G = P0·C, T0 = G/(1 + G)
//!   for each parameter p of (K, Td, ω0, ζ0, ω̃1, ζ̃1, ω1, ζ1), for p·(1 − v) and p·(1 + v)
//!     (and N seeded random mixes, every parameter × (1 + v·u), u uniform in [−1, 1]):
//!     Δm(jω) = P(jω)/P0(jω) − 1, evaluated factor by factor (ω̃1 > ω1 is allowed)
//!     robust_stability_with(G, Δm) → passed, min (1/|T0|)/|Δm|, worst ω
//!   Fig. 12: rigid P0 = K̂/s · e^{-T̂d s}, P = K̂(1+m)/s · R0 · e^{-T̂d(1+m) s};
//!     each rigid controller (designed for R̂ = 1): robust_stability(P0·C, P0, P)
//! ```

use flexarm_control::analysis::{
    FreqGrid, OpenLoop, RobustStability, plant_tf, rigid_plant_tf, robust_stability,
    robust_stability_with,
};
use flexarm_control::{DelayTf, PlantModel, SplitMix64};
use std::sync::atomic::{AtomicBool, Ordering};

use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::plot::{Axis, LinePlot, Marker, Series, fmt_sig};

/// Largest number of random combinations accepted.
pub const MAX_RANDOM: usize = 10_000;

/// What to study.
#[derive(Debug, Clone)]
pub struct UncertaintyStudy {
    /// The nominal plant `P0` (the controller's model).
    pub nominal: PlantModel,
    /// Where `P0` comes from, in words (e.g. "the identified model of “proposed” …" or "the
    /// paper's model with K̂, T̂d from the flags"): every output states it with
    /// [`model_text`] of `nominal`.
    pub model_source: String,
    /// The feedback controller `C` of the loop `P0·C`.
    pub controller: DelayTf,
    /// Relative variation v of each parameter, in (0, 1).
    pub variation: f64,
    /// Number of seeded random combinations, ≤ [`MAX_RANDOM`].
    pub random: usize,
    /// Seed of the random combinations.
    pub seed: u64,
    /// Relative increase m of K and Td in the Fig. 12 check, in [0, 10].
    pub mismatch: f64,
    /// Frequencies of test (23).
    pub grid: FreqGrid,
    /// The Fig. 12 controllers, designed for the rigid model `K̂/s · e^{-T̂d s}` (name, C).
    pub rigid_controllers: Vec<(String, DelayTf)>,
    /// Polled before every test (23); when raised the study ends with [`Error::Interrupted`].
    pub stop: Option<&'static AtomicBool>,
}

/// The 8 plant parameters: (key, symbol for figures).
pub const PARAMETERS: [(&str, &str); 8] = [
    ("gain", "K"),
    ("delay_s", "Td"),
    ("motor.freq_rad_s", "ω0"),
    ("motor.damping", "ζ0"),
    ("modes[0].antiresonance_rad_s", "ω̃1"),
    ("modes[0].antiresonance_damping", "ζ̃1"),
    ("modes[0].resonance_rad_s", "ω1"),
    ("modes[0].resonance_damping", "ζ1"),
];

/// Frequencies of the figures (rad/s) and their number.
const PLOT_FREQ: (f64, f64, usize) = (1e-2, 1e3, 1200);
/// One colour per parameter.
const COLORS: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

/// One perturbed plant and its test (23).
#[derive(Debug, Clone, PartialEq)]
pub struct Perturbation {
    /// `"gain ×0.8"`, `"random 3"`, …
    pub name: String,
    /// Index into [`PARAMETERS`] for single-parameter cases.
    pub parameter: Option<usize>,
    /// The factor on each of the 8 parameters.
    pub factors: [f64; 8],
    /// The perturbed plant.
    pub plant: PlantModel,
    /// Outcome of test (23).
    pub test: RobustStability,
}

/// One controller in the Fig. 12 check.
#[derive(Debug, Clone, PartialEq)]
pub struct MismatchCase {
    /// `"proposed"` or `"baseline"`.
    pub controller: String,
    /// Nominal loop `P0·C`.
    pub open_loop: OpenLoop,
    /// Outcome of test (23).
    pub test: RobustStability,
}

/// Everything `uncertainty` computes.
#[derive(Debug)]
pub struct UncertaintyReport {
    /// Nominal plant `P0` (the controller's model).
    pub nominal: PlantModel,
    /// Where `P0` comes from ([`UncertaintyStudy::model_source`]).
    pub model_source: String,
    /// Nominal loop `P0·C1`.
    pub open_loop: OpenLoop,
    /// Single-parameter cases (2 per parameter), then the random ones.
    pub perturbations: Vec<Perturbation>,
    /// The Fig. 12 perturbed plant.
    pub mismatch_plant: PlantModel,
    /// Fig. 12: one case per rigid controller.
    pub mismatch: Vec<MismatchCase>,
    /// The relative variation v of the study.
    pub variation: f64,
    /// The relative mismatch m of Fig. 12.
    pub relative_mismatch: f64,
}

/// The parameters of a model the study used, in words: `K = 20, Td = 0.2 s, ω0 = 95 rad/s,
/// ζ0 = 0.15, ω̃1 = 115 rad/s, ζ̃1 = 0.05517, ω1 = 125 rad/s, ζ1 = 0.06` (4 significant
/// digits; every mode, numbered from 1).
#[must_use]
pub fn model_text(m: &PlantModel) -> String {
    let mut s = format!(
        "K = {}, Td = {} s, ω0 = {} rad/s, ζ0 = {}",
        fmt_sig(m.gain, 4),
        fmt_sig(m.delay_s, 4),
        fmt_sig(m.motor.freq_rad_s, 4),
        fmt_sig(m.motor.damping, 4)
    );
    for (i, f) in m.modes.iter().enumerate() {
        let n = i + 1;
        s.push_str(&format!(
            ", ω̃{n} = {} rad/s, ζ̃{n} = {}, ω{n} = {} rad/s, ζ{n} = {}",
            fmt_sig(f.antiresonance_rad_s, 4),
            fmt_sig(f.antiresonance_damping, 4),
            fmt_sig(f.resonance_rad_s, 4),
            fmt_sig(f.resonance_damping, 4)
        ));
    }
    s
}

/// The model with each of the 8 parameters multiplied by its factor.
#[must_use]
pub fn perturbed(nominal: &PlantModel, factors: &[f64; 8]) -> PlantModel {
    let mut p = nominal.clone();
    p.gain *= factors[0];
    p.delay_s *= factors[1];
    p.motor.freq_rad_s *= factors[2];
    p.motor.damping *= factors[3];
    if let Some(m) = p.modes.first_mut() {
        m.antiresonance_rad_s *= factors[4];
        m.antiresonance_damping *= factors[5];
        m.resonance_rad_s *= factors[6];
        m.resonance_damping *= factors[7];
    }
    p
}

/// `Δm(jω) = P(jω)/P0(jω) − 1`, factor by factor (no ordering of ω̃1, ω1 needed).
#[must_use]
pub fn delta_m(p: &PlantModel, p0: &PlantModel, freq_rad_s: f64) -> Complex64 {
    p.freq_response(freq_rad_s) / p0.freq_response(freq_rad_s) - 1.0
}

/// Runs every test (23).
///
/// # Errors
/// [`Error::Invalid`] for a variation, count or mismatch out of range; [`Error::Control`]
/// for a loop or test that fails.
pub fn compute(study: &UncertaintyStudy) -> Result<UncertaintyReport> {
    let v = study.variation;
    if !(v.is_finite() && v > 0.0 && v < 1.0) {
        return Err(Error::Invalid(format!(
            "variation = {v}: must be in (0, 1) (a relative change that keeps every parameter positive)"
        )));
    }
    if study.random > MAX_RANDOM {
        return Err(Error::Invalid(format!(
            "random = {}: must be in 0 ..= {MAX_RANDOM}",
            study.random
        )));
    }
    let m = study.mismatch;
    if !(m.is_finite() && (0.0..=10.0).contains(&m)) {
        return Err(Error::Invalid(format!(
            "mismatch = {m}: must be in [0, 10]"
        )));
    }
    let grid = &study.grid;
    let nominal = study.nominal.clone();
    let open_loop = OpenLoop::from_plant(&nominal, &study.controller)
        .map_err(|e| Error::control("nominal loop", e))?;

    let mut cases: Vec<(String, Option<usize>, [f64; 8])> = Vec::new();
    for (k, (key, _)) in PARAMETERS.iter().enumerate() {
        for factor in [1.0 - v, 1.0 + v] {
            let mut f = [1.0; 8];
            f[k] = factor;
            cases.push((format!("{key} ×{factor}"), Some(k), f));
        }
    }
    let mut rng = SplitMix64::new(study.seed);
    for n in 0..study.random {
        let mut f = [1.0; 8];
        for x in &mut f {
            *x = 1.0 + v * (2.0 * rng.next_f64() - 1.0);
        }
        cases.push((format!("random {n}"), None, f));
    }
    let mut perturbations = Vec::with_capacity(cases.len());
    for (name, parameter, factors) in cases {
        if study.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Err(Error::Interrupted);
        }
        let plant = perturbed(&nominal, &factors);
        let test = robust_stability_with(
            &open_loop,
            |w| delta_m(&plant, &nominal, w),
            grid,
            plant.delay_s.max(nominal.delay_s),
        )
        .map_err(|e| Error::control(format!("test (23) for {name}"), e))?;
        perturbations.push(Perturbation {
            name,
            parameter,
            factors,
            plant,
            test,
        });
    }

    // Fig. 12.
    let p0 = rigid_plant_tf(nominal.gain, nominal.delay_s)
        .map_err(|e| Error::control("rigid model", e))?;
    let mismatch_plant = PlantModel {
        gain: nominal.gain * (1.0 + m),
        delay_s: nominal.delay_s * (1.0 + m),
        ..nominal.clone()
    };
    let p = plant_tf(&mismatch_plant).map_err(|e| Error::control("mismatch plant", e))?;
    let mut mismatch = Vec::new();
    for (name, ctrl) in &study.rigid_controllers {
        let ol =
            OpenLoop::series(&p0, ctrl).map_err(|e| Error::control(format!("{name} loop"), e))?;
        let test = robust_stability(&ol, &p0, &p, grid)
            .map_err(|e| Error::control(format!("test (23), Fig. 12, {name}"), e))?;
        mismatch.push(MismatchCase {
            controller: name.clone(),
            open_loop: ol,
            test,
        });
    }
    Ok(UncertaintyReport {
        nominal,
        model_source: study.model_source.clone(),
        open_loop,
        perturbations,
        mismatch_plant,
        mismatch,
        variation: v,
        relative_mismatch: m,
    })
}

fn plot_freqs() -> Vec<f64> {
    let (lo, hi, n) = PLOT_FREQ;
    (0..n)
        .map(|i| (lo.ln() + (hi.ln() - lo.ln()) * i as f64 / (n - 1) as f64).exp())
        .collect()
}

/// `1/|T0(jω)| = |1 + G|/|G|`.
fn inv_t0(ol: &OpenLoop, w: f64) -> f64 {
    let g = ol.freq_response(w);
    (1.0 + g).norm() / g.norm()
}

/// Decade range covering the finite positive values, clamped to [1e-4, 1e4].
fn decade_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo.is_finite() && hi > 0.0) {
        return (1e-2, 1e2);
    }
    let lo = 10f64.powf(lo.log10().floor()).clamp(1e-4, 1e3);
    let hi = 10f64.powf(hi.log10().ceil()).clamp(lo * 10.0, 1e4);
    (lo, hi)
}

/// `"pass"` or `"FAIL"` (test (23)'s outcome in tables and legends).
#[must_use]
pub fn verdict(t: &RobustStability) -> &'static str {
    if t.passed { "pass" } else { "FAIL" }
}

/// Fig. 10 in kind: every |Δm| (solid +v, dashed −v, thin grey for random mixes) and 1/|T0|.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn fig10_svg(r: &UncertaintyReport) -> Result<String> {
    let w = plot_freqs();
    let mut series = Vec::new();
    let mut random_labelled = false;
    for p in &r.perturbations {
        let points: Vec<(f64, f64)> = w
            .iter()
            .map(|&x| (x, delta_m(&p.plant, &r.nominal, x).norm()))
            .collect();
        match p.parameter {
            Some(k) => {
                let plus = p.factors[k] > 1.0;
                series.push(Series {
                    label: plus.then(|| {
                        format!(
                            "|Δm|, {} ±{} %",
                            PARAMETERS[k].1,
                            fmt_sig(100.0 * r.variation, 3)
                        )
                    }),
                    points,
                    color: COLORS[k].into(),
                    width: 1.4,
                    dash: (!plus).then(|| "6 3".to_string()),
                });
            }
            None => {
                series.insert(
                    0,
                    Series {
                        label: (!random_labelled).then(|| "|Δm|, random combinations".into()),
                        points,
                        color: "#bbbbbb".into(),
                        width: 0.8,
                        dash: None,
                    },
                );
                random_labelled = true;
            }
        }
    }
    series.push(Series {
        label: Some("1/|T0(jω)|".into()),
        points: w.iter().map(|&x| (x, inv_t0(&r.open_loop, x))).collect(),
        color: "black".into(),
        width: 2.6,
        dash: None,
    });
    let (y0, y1) = decade_range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let worst = r
        .perturbations
        .iter()
        .min_by(|a, b| a.test.min_ratio.total_cmp(&b.test.min_ratio));
    let markers = worst
        .map(|p| {
            let x = p.test.worst_freq_rad_s;
            vec![Marker {
                label: format!(
                    "closest: {} (ratio {} at {} rad/s)",
                    p.parameter.map_or(p.name.clone(), |k| format!(
                        "{} ×{}",
                        PARAMETERS[k].1,
                        fmt_sig(p.factors[k], 3)
                    )),
                    fmt_sig(p.test.min_ratio, 3),
                    fmt_sig(x, 3)
                ),
                x,
                y: delta_m(&p.plant, &r.nominal, x).norm(),
                color: "#ffdd00".into(),
            }]
        })
        .unwrap_or_default();
    let mut plot = LinePlot::new(
        format!(
            "Multiplicative perturbations vs 1/|T0| (±{} % per parameter; dashed: −)",
            fmt_sig(100.0 * r.variation, 3)
        ),
        Axis::log10("frequency ω (rad/s)", PLOT_FREQ.0, PLOT_FREQ.1),
        Axis::log10("magnitude (1)", y0, y1),
    );
    plot.series = series;
    plot.markers = markers;
    Ok(plot.to_svg()?)
}

/// Fig. 12 in kind: |Δm| of the mismatch against 1/|T0| of the proposed and baseline loops.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn fig12_svg(r: &UncertaintyReport) -> Result<String> {
    let w = plot_freqs();
    let rigid = PlantModel {
        modes: Vec::new(),
        ..r.nominal.clone()
    };
    // P0 here has no R0 at all: K̂/s · e^{-T̂d s}.
    let p0 = |x: f64| {
        Complex64::new(rigid.gain, 0.0) / Complex64::new(0.0, x)
            * Complex64::from_polar(1.0, -x * rigid.delay_s)
    };
    let dm: Vec<(f64, f64)> = w
        .iter()
        .map(|&x| (x, (r.mismatch_plant.freq_response(x) / p0(x) - 1.0).norm()))
        .collect();
    let colors = ["#1f77b4", "#ff7f0e"];
    let mut series = vec![Series {
        label: Some(format!(
            "|Δm|: K, Td +{} %, R0 unmodelled",
            fmt_sig(100.0 * r.relative_mismatch, 3)
        )),
        points: dm,
        color: "black".into(),
        width: 2.2,
        dash: None,
    }];
    let mut markers = Vec::new();
    for (case, color) in r.mismatch.iter().zip(colors) {
        series.push(Series {
            label: Some(format!(
                "1/|T0|, {} ({})",
                case.controller,
                verdict(&case.test)
            )),
            points: w.iter().map(|&x| (x, inv_t0(&case.open_loop, x))).collect(),
            color: color.into(),
            width: 2.0,
            dash: (case.controller == "baseline").then(|| "7 3".to_string()),
        });
        let x = case.test.worst_freq_rad_s;
        markers.push(Marker {
            label: format!(
                "{}: min ratio {} at {} rad/s",
                case.controller,
                fmt_sig(case.test.min_ratio, 3),
                fmt_sig(x, 3)
            ),
            x,
            y: inv_t0(&case.open_loop, x),
            color: color.into(),
        });
    }
    let (y0, y1) = decade_range(series.iter().flat_map(|s| s.points.iter().map(|p| p.1)));
    let mut plot = LinePlot::new(
        format!(
            "Robust stability with unmodelled modes (K = {}, Td = {} s{} vs K̂ = {}, T̂d = {} s)",
            fmt_sig(r.mismatch_plant.gain, 4),
            fmt_sig(r.mismatch_plant.delay_s, 4),
            // The R0 of the plant: its first anti-resonance damping decides many verdicts.
            r.mismatch_plant
                .modes
                .first()
                .map_or_else(String::new, |f| format!(
                    ", ζ̃1 = {}",
                    fmt_sig(f.antiresonance_damping, 4)
                )),
            fmt_sig(r.nominal.gain, 4),
            fmt_sig(r.nominal.delay_s, 4)
        ),
        Axis::log10("frequency ω (rad/s)", PLOT_FREQ.0, PLOT_FREQ.1),
        Axis::log10("magnitude (1)", y0, y1),
    );
    plot.series = series;
    plot.markers = markers;
    Ok(plot.to_svg()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_factors_give_zero_perturbation() {
        let p0 = PlantModel::paper();
        let p = perturbed(&p0, &[1.0; 8]);
        assert_eq!(p, p0);
        assert!(delta_m(&p, &p0, 3.0).norm() < 1e-15);
        // A gain change alone is a constant Δm = k − 1.
        let mut f = [1.0; 8];
        f[0] = 1.2;
        let p = perturbed(&p0, &f);
        for w in [0.01, 1.0, 100.0] {
            assert!((delta_m(&p, &p0, w) - Complex64::new(0.2, 0.0)).norm() < 1e-12);
        }
    }

    #[test]
    fn decade_range_rounds_outwards() {
        assert_eq!(decade_range([0.03, 40.0].into_iter()), (1e-2, 1e2));
        assert_eq!(decade_range([f64::NAN].into_iter()), (1e-2, 1e2));
    }
}
