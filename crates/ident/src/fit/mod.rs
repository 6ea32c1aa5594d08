//! Parametric fit of `K/s · R0(s) · e^{-Td s}` to a frequency response.
//!
//! ```text
//! Frf ─▶ K₀ from the lowest lines (R0 ≈ 1)
//!     ─▶ shape-based starts (features.rs): peaks and notches of |jω·G| give the poles and
//!        zeros (interlacing ω̃1 < ω1 < ω̃2 < …, the drive pair anywhere), the drive also
//!        from the magnitude left after the modes; LM on the log-magnitude alone; Td from
//!        the unwrapped phase of G/model
//!     ─▶ Levenberg–Marquardt from each start on
//!        r_i = (M(jω_i; θ) − G_i) / max(σ_i, floor·|G_i|)   (real and imaginary parts)
//!        θ = [ln K, Td, ln ω0, s(ζ0), (ln ω̃k, s(ζ̃k), ln ωk, s(ζk))…]
//!     ─▶ only if no start reached the noise floor (χ²/dof, see crate::order): the linear
//!        stage (sk.rs: a delay profile of Sanathanan–Koerner fits) as further starts
//!     ─▶ only if still no valid optimum free of bounds at the noise floor: continuation
//!        (search.rs), the fit with one mode fewer (given by the order search, or fitted)
//!        plus the pair it misses: from the peaks and notches of G/M(n−1) and at its three
//!        largest weighted residuals, several dampings and pair spacings
//!     ─▶ lowest valid optimum with no parameter at a bound (search::at_bound): PlantModel,
//!        standard errors s²(JᵀJ)⁻¹ (a parameter the residuals do not depend on gets
//!        σ = ∞), fit quality; if every valid optimum is at a bound: Error::AtBound
//! ```
//! The integrator is fixed in the structure, so `K` comes out directly. Log parameters keep
//! frequencies positive; `s(x) = ζmin + (ζmax − ζmin)/(1 + e^{−x})` keeps dampings in
//! `(5e-4, 0.999)`, bounded away from 0 so that a damping cannot run off to a singular
//! Jacobian. For sampled data
//! (`Frf::dt_s = Some(T)`) the model `M` is the exact ZOH-sampled response of
//! [`crate::model`], so `Td` is the continuous delay between the held command and the sampled
//! measurement in the plant crate's timing, without the half-sample of the hold.

use flexarm_control::{FlexMode, PlantModel, PolePair};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;

use crate::error::{Error, Result};
use crate::frf::Frf;
use crate::lm::{self, LmOptions};
use crate::model;

/// Options of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Number of flexible modes to fit (0, 1, 2, …). Default `1`.
    pub n_modes: usize,
    /// Floor of the per-line standard error, relative to `|G|`, so that noise-free data
    /// still has finite weights (relative-error weighting). Default `1e-3`.
    pub noise_floor_rel: f64,
    /// Half width (s) of the delay profile around the phase-slope estimate. Default `0.03`.
    pub delay_search_half_width_s: f64,
    /// Points of the delay profile. Default `61`.
    pub delay_grid_points: usize,
    /// Profile minima from which LM is started. Default `3`.
    pub starts: usize,
    /// Start from this model instead of the profile (its `modes.len()` must be `n_modes`).
    pub initial: Option<PlantModel>,
    /// Which pole pair to call the drive when the data cannot tell (see [`canonical`]):
    /// the choice closest to this frequency (rad/s). Only the labelling depends on it, never
    /// the response. Default `None` (the optimiser's own labelling).
    pub drive_hint_rad_s: Option<f64>,
    /// LM stopping rules.
    pub lm: LmOptions,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            n_modes: 1,
            noise_floor_rel: 1e-3,
            delay_search_half_width_s: 0.03,
            delay_grid_points: 61,
            starts: 3,
            initial: None,
            drive_hint_rad_s: None,
            lm: LmOptions::default(),
        }
    }
}

/// One standard error per model parameter, in the same layout as [`PlantModel`].
#[derive(Debug, Clone, PartialEq)]
pub struct StdErrors {
    /// σ of the gain K.
    pub gain: f64,
    /// σ of the delay (s).
    pub delay_s: f64,
    /// σ of the motor pair's frequency (rad/s) and damping.
    pub motor: PolePair,
    /// σ of each mode's four parameters.
    pub modes: Vec<FlexMode>,
}

/// How well the model reproduces the data.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitQuality {
    /// Weighted cost `χ² = Σ r²`.
    pub chi2: f64,
    /// Degrees of freedom `2·lines − parameters`.
    pub dof: usize,
    /// `χ²/dof` (≈ 1 when the model is right and the noise estimate is right).
    pub reduced_chi2: f64,
    /// RMS over lines of `|M − G|/|G|`.
    pub rms_rel_error: f64,
    /// Largest `|M − G|/|G|` over lines.
    pub max_rel_error: f64,
    /// LM iterations of the chosen start.
    pub iterations: usize,
}

/// The result of [`fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// The identified model, in the controller crate's form, ready for the design.
    pub model: PlantModel,
    /// Standard errors of every parameter (from the Jacobian at the optimum).
    pub std_err: StdErrors,
    /// Fit quality.
    pub quality: FitQuality,
    /// The delay profile: `(Td, cost of the linear-stage candidate)` per grid point (empty
    /// when the shape-based starts reached the noise floor and the linear stage did not run).
    pub delay_profile: Vec<(f64, f64)>,
    /// Whether the model is the exact sampled one (`Frf::dt_s` was `Some`).
    pub sampled: bool,
}

mod features;
mod search;
mod significance;
mod sk;

pub use search::{DAMPING_AT_LOWER_BOUND, DAMPING_AT_UPPER_BOUND, at_bound};
pub use significance::{
    MAX_REL_FREQ_SIGMA, ModeSignificance, SAME_MODE_REL, SIGNIFICANCE_P, f_survival_4,
    mode_significance,
};

const N_BASE: usize = 4;

/// K₀: the median of `|jω G|` over the lowest lines, where `R0 ≈ 1`.
fn k0_estimate(frf: &Frf) -> Result<f64> {
    let lines = frf.len();
    let low = (lines / 20).clamp(1, 5);
    let mut k_low: Vec<f64> = (0..low)
        .map(|i| frf.freq_rad_s[i] * frf.response[i].norm())
        .collect();
    k_low.sort_by(f64::total_cmp);
    let k0 = k_low[k_low.len() / 2];
    if k0.is_finite() && k0 > 0.0 {
        Ok(k0)
    } else {
        Err(Error::ZeroExcitation {
            what: "the response is zero at the lowest lines".into(),
        })
    }
}

/// Dampings live in `(ZETA_MIN, ZETA_MAX)`: bounded away from 0 so that a damping cannot run
/// off to zero (where its Jacobian column vanishes) and away from 1 (the pair stays complex).
const ZETA_MIN: f64 = 5e-4;
const ZETA_MAX: f64 = 0.999;

/// `ζ → x`, the inverse of [`sigmoid`].
fn logit(z: f64) -> f64 {
    let p = ((z - ZETA_MIN) / (ZETA_MAX - ZETA_MIN)).clamp(1e-12, 1.0 - 1e-12);
    (p / (1.0 - p)).ln()
}

/// `x → ζ = ZETA_MIN + (ZETA_MAX − ZETA_MIN)·σ(x)`.
fn sigmoid(x: f64) -> f64 {
    ZETA_MIN + (ZETA_MAX - ZETA_MIN) / (1.0 + (-x).exp())
}

/// `dζ/dx` at `ζ`.
fn dzeta_dx(z: f64) -> f64 {
    (z - ZETA_MIN) * (ZETA_MAX - z) / (ZETA_MAX - ZETA_MIN)
}

fn pack(m: &PlantModel) -> DVector<f64> {
    let mut v = vec![
        m.gain.ln(),
        m.delay_s,
        m.motor.freq_rad_s.ln(),
        logit(m.motor.damping),
    ];
    for f in &m.modes {
        v.extend([
            f.antiresonance_rad_s.ln(),
            logit(f.antiresonance_damping),
            f.resonance_rad_s.ln(),
            logit(f.resonance_damping),
        ]);
    }
    DVector::from_vec(v)
}

fn unpack(x: &DVector<f64>, n_modes: usize) -> PlantModel {
    PlantModel {
        gain: x[0].exp(),
        delay_s: x[1],
        motor: PolePair {
            freq_rad_s: x[2].exp(),
            damping: sigmoid(x[3]),
        },
        modes: (0..n_modes)
            .map(|k| {
                let o = N_BASE + 4 * k;
                FlexMode {
                    antiresonance_rad_s: x[o].exp(),
                    antiresonance_damping: sigmoid(x[o + 1]),
                    resonance_rad_s: x[o + 2].exp(),
                    resonance_damping: sigmoid(x[o + 3]),
                }
            })
            .collect(),
    }
}

/// Data and weights in the form the cost needs.
struct Problem<'a> {
    frf: &'a Frf,
    weight: Vec<f64>,
    n_modes: usize,
    scratch: Vec<Complex64>,
}

impl Problem<'_> {
    fn residual(&mut self, x: &DVector<f64>, r: &mut DVector<f64>) -> bool {
        if !x.iter().all(|v| v.is_finite()) || x[1] < 0.0 {
            return false;
        }
        let m = unpack(x, self.n_modes);
        self.model_residual(&m, r)
    }

    fn model_residual(&mut self, m: &PlantModel, r: &mut DVector<f64>) -> bool {
        model::response_into(m, &self.frf.freq_rad_s, self.frf.dt_s, &mut self.scratch);
        for (i, (mi, gi)) in self.scratch.iter().zip(&self.frf.response).enumerate() {
            let e = (mi - gi) * self.weight[i];
            r[2 * i] = e.re;
            r[2 * i + 1] = e.im;
        }
        r.iter().all(|v| v.is_finite())
    }

    fn cost(&mut self, m: &PlantModel) -> f64 {
        let mut r = DVector::zeros(2 * self.frf.len());
        if self.model_residual(m, &mut r) {
            r.norm_squared()
        } else {
            f64::INFINITY
        }
    }
}

/// The weight of each line: `1/max(σ/√2, floor·|G|)`. `std_err` is the complex standard
/// error; real and imaginary parts each carry σ/√2, so that χ² ≈ dof for a right model and a
/// right noise estimate.
fn weights(frf: &Frf, options: &FitOptions) -> Vec<f64> {
    frf.response
        .iter()
        .zip(&frf.std_err)
        .map(|(g, s)| {
            1.0 / (s * std::f64::consts::FRAC_1_SQRT_2)
                .max(options.noise_floor_rel * g.norm())
                .max(1e-300)
        })
        .collect()
}

/// The weighted cost `χ² = Σ r²` of `model` on `frf` (the fit's weights).
pub(crate) fn chi2_of(frf: &Frf, options: &FitOptions, model: &PlantModel) -> f64 {
    let mut problem = Problem {
        frf,
        weight: weights(frf, options),
        n_modes: model.modes.len(),
        scratch: vec![Complex64::new(0.0, 0.0); frf.len()],
    };
    problem.cost(model)
}

/// Fits `K/s · R0(s) · e^{-Td s}` with `options.n_modes` flexible modes to `frf`.
///
/// # Errors
/// [`Error::Inconsistent`]/[`Error::NonFinite`] for a malformed response or too few lines
/// for the parameters; [`Error::InvalidParameter`] for bad options;
/// [`Error::NotConverged`] when no start converges to a valid [`PlantModel`] (interlaced
/// modes `ω̃1 < ω1 < ω̃2 < …`, the drive pair anywhere, dampings in (0, 1));
/// [`Error::AtBound`] when every valid optimum has a parameter at a bound ([`at_bound`]):
/// the order is not identified, naming the mode.
pub fn fit(frf: &Frf, options: &FitOptions) -> Result<Identified> {
    fit_continuing(frf, options, None)
}

/// The modes (index, parameter) of an optimum that sit at a bound.
type AtBoundModes = Vec<(usize, String)>;

/// The optima found so far: the lowest without a parameter at a bound, and the lowest with.
#[derive(Default)]
struct Best {
    ok: Option<(lm::LmReport, PlantModel)>,
    bound: Option<(lm::LmReport, PlantModel, AtBoundModes)>,
}

impl Best {
    /// Whether the search can stop: a valid optimum at the noise floor.
    fn good(&self, floor_chi2: f64) -> bool {
        self.ok
            .as_ref()
            .is_some_and(|(rep, _)| rep.cost <= floor_chi2)
    }
}

/// [`fit`], with the fit of one mode fewer (`lower`, if the caller has it: the order search
/// does) for the continuation; without it the continuation fits it when needed.
///
/// # Errors
/// As [`fit`].
pub fn fit_continuing(
    frf: &Frf,
    options: &FitOptions,
    lower: Option<&PlantModel>,
) -> Result<Identified> {
    frf.validate()?;
    let n_modes = options.n_modes;
    let p = N_BASE + 4 * n_modes;
    let lines = frf.len();
    if 2 * lines <= p + 1 {
        return Err(Error::Inconsistent {
            what: format!("{lines} lines cannot determine {p} parameters"),
        });
    }
    if !(options.noise_floor_rel.is_finite() && options.noise_floor_rel > 0.0) {
        return Err(Error::invalid(
            "noise_floor_rel",
            options.noise_floor_rel,
            "finite and > 0",
        ));
    }
    if !(options.delay_search_half_width_s.is_finite() && options.delay_search_half_width_s >= 0.0)
    {
        return Err(Error::invalid(
            "delay_search_half_width_s",
            options.delay_search_half_width_s,
            "finite and >= 0",
        ));
    }
    let weight = weights(frf, options);
    let mut problem = Problem {
        frf,
        weight,
        n_modes,
        scratch: vec![Complex64::new(0.0, 0.0); lines],
    };

    let mut fd = vec![1e-6; p];
    fd[1] = 1e-7;
    let fd = DVector::from_vec(fd);
    let mut best = Best::default();
    let mut first_error = None;
    let mut profile = Vec::new();
    let dof = 2 * lines - p;
    let floor_chi2 = crate::order::noise_floor_reduced_chi2(dof) * dof as f64;
    match &options.initial {
        Some(init) => {
            if init.modes.len() != n_modes {
                return Err(Error::Inconsistent {
                    what: format!(
                        "initial model has {} modes but n_modes = {n_modes}",
                        init.modes.len()
                    ),
                });
            }
            init.validate()?;
            refine_all(
                &mut problem,
                std::slice::from_ref(init),
                &fd,
                options,
                &mut best,
                &mut first_error,
            );
        }
        None => {
            let k0 = k0_estimate(frf)?;
            let starts = features::starts(&mut problem, options, k0);
            refine_all(
                &mut problem,
                &starts,
                &fd,
                options,
                &mut best,
                &mut first_error,
            );
            // The linear stage only when the shape-based starts did not reach the noise floor.
            if !best.good(floor_chi2) {
                let (starts, prof) = sk::initial_candidates(&mut problem, options)?;
                profile = prof;
                refine_all(
                    &mut problem,
                    &starts,
                    &fd,
                    options,
                    &mut best,
                    &mut first_error,
                );
            }
            // Continuation, when neither stage reached the noise floor with a model free of
            // bounds: the fit with one mode fewer, plus the pair it misses.
            if !best.good(floor_chi2) && n_modes >= 1 {
                let owned;
                let lower = match lower {
                    Some(l) => Some(l),
                    None => {
                        owned = fit(
                            frf,
                            &FitOptions {
                                n_modes: n_modes - 1,
                                initial: None,
                                ..options.clone()
                            },
                        )
                        .ok();
                        owned.as_ref().map(|id| &id.model)
                    }
                };
                if let Some(lower) = lower.filter(|l| l.modes.len() + 1 == n_modes) {
                    let starts = search::continuation_starts(
                        frf,
                        &problem.weight,
                        lower,
                        options.drive_hint_rad_s,
                    );
                    refine_all(
                        &mut problem,
                        &starts,
                        &fd,
                        options,
                        &mut best,
                        &mut first_error,
                    );
                }
            }
        }
    }
    let (rep, model) = match (best.ok, best.bound) {
        (Some(ok), _) => ok,
        (None, Some((rep, _, bound))) => {
            let mut modes: Vec<usize> = bound.iter().map(|b| b.0).collect();
            modes.dedup();
            return Err(Error::AtBound {
                n_modes,
                modes,
                parameters: bound.into_iter().map(|b| b.1).collect(),
                chi2: rep.cost,
            });
        }
        (None, None) => {
            return Err(first_error.unwrap_or(Error::NotConverged {
                iterations: 0,
                cost: f64::NAN,
                reason: "no start point".into(),
            }));
        }
    };
    // Re-evaluate at the sorted model so the Jacobian's layout matches the returned model.
    let x_opt = pack(&model);
    let jac = if x_opt == rep.x {
        rep.jacobian.clone()
    } else {
        jacobian_at(&mut problem, &x_opt, &fd)?
    };
    let chi2 = rep.cost;
    let s2 = chi2 / dof as f64;
    let std_err = std_errors(&model, &jac, s2);
    problem
        .scratch
        .iter_mut()
        .for_each(|z| *z = Complex64::new(0.0, 0.0));
    model::response_into(&model, &frf.freq_rad_s, frf.dt_s, &mut problem.scratch);
    let rel: Vec<f64> = problem
        .scratch
        .iter()
        .zip(&frf.response)
        .map(|(m, g)| (m - g).norm() / g.norm().max(1e-300))
        .collect();
    let quality = FitQuality {
        chi2,
        dof,
        reduced_chi2: s2,
        rms_rel_error: (rel.iter().map(|e| e * e).sum::<f64>() / lines as f64).sqrt(),
        max_rel_error: rel.iter().copied().fold(0.0, f64::max),
        iterations: rep.iterations,
    };
    Ok(Identified {
        model,
        std_err,
        quality,
        delay_profile: profile,
        sampled: frf.dt_s.is_some(),
    })
}

/// Levenberg–Marquardt from each start; the lowest valid (interlaced) optimum goes to `best`
/// (to `best.bound` when a parameter is at a bound).
fn refine_all(
    problem: &mut Problem<'_>,
    starts: &[PlantModel],
    fd: &DVector<f64>,
    options: &FitOptions,
    best: &mut Best,
    first_error: &mut Option<Error>,
) {
    let m = 2 * problem.frf.len();
    for start in starts {
        let x0 = pack(start);
        match lm::minimize(|x, r| problem.residual(x, r), x0, m, fd, &options.lm) {
            Ok(rep) => {
                let raw = unpack(&rep.x, problem.n_modes);
                let Some(m) = canonical(&raw, options.drive_hint_rad_s) else {
                    let why = raw
                        .validate()
                        .err()
                        .map_or(String::new(), |e| e.to_string());
                    first_error.get_or_insert(Error::NotConverged {
                        iterations: rep.iterations,
                        cost: rep.cost,
                        reason: format!(
                            "converged to a model whose modes do not interlace for any choice of the drive pair ({why}): {raw}"
                        ),
                    });
                    continue;
                };
                let bound = at_bound(&m, problem.frf);
                if bound.is_empty() {
                    if best.ok.as_ref().is_none_or(|(b, _)| rep.cost < b.cost) {
                        best.ok = Some((rep, m));
                    }
                } else if best
                    .bound
                    .as_ref()
                    .is_none_or(|(b, _, _)| rep.cost < b.cost)
                {
                    best.bound = Some((rep, m, bound));
                }
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
}

fn jacobian_at(
    problem: &mut Problem<'_>,
    x: &DVector<f64>,
    fd: &DVector<f64>,
) -> Result<DMatrix<f64>> {
    let m = 2 * problem.frf.len();
    let mut jac = DMatrix::zeros(m, x.len());
    let mut rp = DVector::zeros(m);
    let mut rm = DVector::zeros(m);
    let mut xp = x.clone();
    for j in 0..x.len() {
        xp[j] = x[j] + fd[j];
        let a = problem.residual(&xp, &mut rp);
        xp[j] = x[j] - fd[j];
        let b = problem.residual(&xp, &mut rm);
        xp[j] = x[j];
        if !(a && b) {
            return Err(Error::Singular {
                what: "Jacobian at the optimum cannot be evaluated".into(),
            });
        }
        jac.set_column(j, &((&rp - &rm) / (2.0 * fd[j])));
    }
    Ok(jac)
}

fn std_errors(m: &PlantModel, jac: &DMatrix<f64>, s2: f64) -> StdErrors {
    let p = jac.ncols();
    // A parameter the residuals do not depend on (a damping at its bound, where the bounded
    // transform is flat) makes JᵀJ singular: it is undetermined (σ = ∞), and the others get
    // their σ from the rest of the matrix rather than all becoming ∞.
    let norms: Vec<f64> = (0..p).map(|i| jac.column(i).norm()).collect();
    let largest = norms.iter().copied().fold(0.0, f64::max);
    let active: Vec<usize> = (0..p)
        .filter(|&i| norms[i].is_finite() && norms[i] > 1e-10 * largest)
        .collect();
    let mut diag = vec![f64::INFINITY; p];
    let reduced = jac.select_columns(&active);
    if let Some(ch) = (reduced.transpose() * &reduced).cholesky() {
        let inv = ch.inverse();
        for (k, &i) in active.iter().enumerate() {
            diag[i] = (inv[(k, k)] * s2).max(0.0).sqrt();
        }
    }
    let zeta = |z: f64, s: f64| {
        if s.is_finite() {
            dzeta_dx(z) * s
        } else {
            f64::INFINITY
        }
    };
    StdErrors {
        gain: m.gain * diag[0],
        delay_s: diag[1],
        motor: PolePair {
            freq_rad_s: m.motor.freq_rad_s * diag[2],
            damping: zeta(m.motor.damping, diag[3]),
        },
        modes: m
            .modes
            .iter()
            .enumerate()
            .map(|(k, f)| {
                let o = N_BASE + 4 * k;
                FlexMode {
                    antiresonance_rad_s: f.antiresonance_rad_s * diag[o],
                    antiresonance_damping: zeta(f.antiresonance_damping, diag[o + 1]),
                    resonance_rad_s: f.resonance_rad_s * diag[o + 2],
                    resonance_damping: zeta(f.resonance_damping, diag[o + 3]),
                }
            })
            .collect(),
    }
}

/// The same response with the drive pair chosen among the poles so that the modes interlace
/// (`ω̃1 < ω1 < ω̃2 < …`).
///
/// `R0` is a product of factors, so which pole pair is called the drive does not change the
/// response: the drive pair (actuator dynamics) can sit below, between or above the modes.
/// When more than one choice interlaces (the data cannot tell them apart), the one whose
/// drive frequency is closest (in log) to `drive_hint_rad_s` is taken, or to the model's own
/// drive without a hint. `None` when no choice gives a valid model.
#[must_use]
pub fn canonical(model: &PlantModel, drive_hint_rad_s: Option<f64>) -> Option<PlantModel> {
    let mut zeros: Vec<PolePair> = model.modes.iter().map(FlexMode::antiresonance).collect();
    let mut poles: Vec<PolePair> = model.modes.iter().map(FlexMode::resonance).collect();
    poles.push(model.motor);
    zeros.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    poles.sort_by(|a, b| a.freq_rad_s.total_cmp(&b.freq_rad_s));
    let hint = drive_hint_rad_s.unwrap_or(model.motor.freq_rad_s);
    (0..poles.len())
        .filter_map(|drive| {
            let mut rest = poles.clone();
            let motor = rest.remove(drive);
            let m = PlantModel {
                gain: model.gain,
                delay_s: model.delay_s,
                motor,
                modes: zeros
                    .iter()
                    .zip(&rest)
                    .map(|(z, p)| FlexMode {
                        antiresonance_rad_s: z.freq_rad_s,
                        antiresonance_damping: z.damping,
                        resonance_rad_s: p.freq_rad_s,
                        resonance_damping: p.damping,
                    })
                    .collect(),
            };
            m.validate().is_ok().then_some(m)
        })
        .min_by(|a, b| {
            let d = |m: &PlantModel| (m.motor.freq_rad_s / hint).ln().abs();
            d(a).total_cmp(&d(b))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn packing_round_trips() {
        let m = PlantModel::paper();
        let back = unpack(&pack(&m), 1);
        assert!((back.gain - m.gain).abs() < 1e-12);
        assert!((back.modes[0].resonance_damping - 0.06).abs() < 1e-12);
        assert!((back.motor.freq_rad_s - 95.0).abs() < 1e-10);
    }

    #[test]
    fn a_flat_or_non_finite_parameter_is_undetermined_and_the_others_keep_their_sigma() {
        let m = PlantModel::paper();
        let p = N_BASE + 4;
        // Orthogonal columns of norms c_j: (JᵀJ)⁻¹ is diagonal, σ_j = √s² / c_j exactly.
        let c: Vec<f64> = (0..p).map(|j| 0.5 + j as f64).collect();
        let s2 = 0.04;
        let mut jac = DMatrix::zeros(2 * p, p);
        for j in 0..p {
            jac[(2 * j, j)] = c[j];
        }
        // The mode's antiresonance damping at its bound: a zero column.
        jac[(2 * (N_BASE + 1), N_BASE + 1)] = 0.0;
        // The resonance damping's column not finite.
        jac[(2 * (N_BASE + 3), N_BASE + 3)] = f64::NAN;
        let se = std_errors(&m, &jac, s2);
        let sigma = |j: usize| s2.sqrt() / c[j];
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
        assert!(close(se.gain, m.gain * sigma(0)), "{}", se.gain);
        assert!(close(se.delay_s, sigma(1)), "{}", se.delay_s);
        assert!(close(se.motor.freq_rad_s, m.motor.freq_rad_s * sigma(2)));
        assert!(close(
            se.motor.damping,
            dzeta_dx(m.motor.damping) * sigma(3)
        ));
        let (f, sf) = (&m.modes[0], &se.modes[0]);
        assert!(close(
            sf.antiresonance_rad_s,
            f.antiresonance_rad_s * sigma(N_BASE)
        ));
        assert!(close(
            sf.resonance_rad_s,
            f.resonance_rad_s * sigma(N_BASE + 2)
        ));
        assert_eq!(sf.antiresonance_damping, f64::INFINITY);
        assert_eq!(sf.resonance_damping, f64::INFINITY);
    }
}
