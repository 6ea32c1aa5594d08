//! The proposed controller, paper eq. (2) and Fig. 2, at a fixed sample time.
//!
//! ```text
//!  r ─▶ H ─▶(+)─ e_in ─▶(+)─ x ─▶ C0 ─┬─ v ─▶ R̂ε⁻¹/K̂ ─▶ u_pre ─▶ [±limit] ─▶ u
//!           −│               −│       │
//!            y                └── W ◀─┘   W = (1 − e^{−T̂d s})/s as a moving-window sum
//! ```
//!
//! `u = C1 (H r − y)` with `C1 = R̂ε⁻¹/K̂ · C0/(1 + C0 (1 − e^{−T̂d s})/s)`.
//!
//! **Discretisation.** All rational blocks are realised in series form
//! ([`super::sections`]) and discretised as a whole:
//! - `C0` and `H`: exact zero-order hold. The inner loop `(1 − e^{−T̂d s})/s` is the
//!   [`MovingWindowIntegral`] of the past samples of `v`, which is the *exact* ZOH equivalent
//!   of that block (a strictly causal FIR, with a fractional last tap when `T̂d/dt` is not
//!   whole). With `R̂ = R0 = 1`, `K̂ = K`, `T̂d = Td` the discrete loop then reduces exactly to
//!   `1 + C0_d(z) · dt/(z − 1) = 0`: the predictor's delay cancellation is exact in discrete
//!   time. ZOH keeps DC gains, so `1 + C0_d(1)·W(1) = 1 + C0(0)·T̂d = 0` and C1 keeps its
//!   pole at `z = 1` (type 1).
//! - `R̂ε⁻¹`: **Tustin**. Its feed-through (≈ 94 for the paper's `R̂0` and `ε = 1 ms`) is two
//!   orders of magnitude above its DC gain 1; a ZOH equivalent delays the strictly proper
//!   part by half a sample relative to the feed-through, which turns into a phase *lead* of
//!   ≈ 0.06 rad per rad/s at low frequency and destabilises the loop. The bilinear map keeps
//!   the frequency response up to a warping of `O((ω dt)²)` (0.13 % at 125 rad/s and 1 ms)
//!   and keeps the DC gain, so `u` still has the right static level.
//!
//! Because `W` is strictly causal there is **no algebraic loop** through C0's feed-through.
//!
//! **Internal model of ωd, exact in discrete time.** The continuous design puts poles of
//! `C1` at `±jωd` (condition (4)); the discretised blocks move the discrete poles slightly
//! off `z = e^{±jωd dt}` (a phase error of `O(ωd dt)`), which would leave a small persistent
//! residual of a sinusoidal disturbance at ωd. With [`SmithSpec::disturbance_freq_rad_s`]
//! set (as [`SmithSpec::from_design`] does), the window output `W` is passed through
//! `1 + α(1 − z⁻¹) + β(1 − z⁻ᴸ)` (an FIR correction) with `α, β` solved so that
//! `1 + C0_d·W·(1 + κ) = 0` exactly at `e^{jωd dt}`. Since `κ = 0` at `z = 1`, the type-1
//! pole is untouched, and the whole inner filter stays FIR.
//!
//! **Torque limit.** When `u_pre` is clipped, the controller is *conditioned* (Hanus): the
//! value `v_eff` that would have produced the applied `u` through `R̂ε⁻¹/K̂` is solved from
//! its feed-through, and C0's input is shifted by `(v_eff − v)/D0` so that its output equals
//! `v_eff`. The window, `R̂ε⁻¹` and C0 are then advanced with these consistent values, so the
//! predictor models the torque that was actually applied and C0 (which has unstable poles)
//! cannot wind up: in saturation its state follows its (stable) zeros. A block without
//! feed-through cannot be conditioned and is advanced with its unclipped input.

use num_complex::Complex64;

use crate::design::SmithDesign;
use crate::error::{Error, Result, check_positive};
use crate::poly::Poly;
use crate::ss::DiscreteSs;
use crate::tf::Tf;

use super::sections::realise_series;
use super::window::MovingWindowIntegral;
use super::{RealTimeController, check_limit, copy_signals, saturate};

/// Everything [`DiscreteSmith`] needs, in continuous time.
#[derive(Debug, Clone, PartialEq)]
pub struct SmithSpec {
    /// The free part `C0(s)` of the design (proper; eq. 13 is biproper).
    pub c0: Tf,
    /// `R̂ε⁻¹(s) = R̂0⁻¹(s)/(1 + εs)²`; must be proper and stable (`ε > 0` whenever
    /// `R̂0 ≠ 1`). `Tf::constant(1.0)` when the flexible modes are ignored.
    pub r_eps_inv: Tf,
    /// Model gain `K̂` (> 0).
    pub k_hat: f64,
    /// Model delay `T̂d` (s, > 0): the length of the moving window.
    pub td_hat_s: f64,
    /// Optional prefilter `H(s)` on the reference (proper, stable; `None` means `H = 1`).
    pub prefilter: Option<Tf>,
    /// Optional symmetric torque limit (N·m, > 0; default none).
    pub torque_limit_nm: Option<f64>,
    /// The disturbance frequency `ωd` (rad/s) whose internal model (poles of `C1` at
    /// `±jωd`, condition (4)) is restored exactly in discrete time; `None` leaves the
    /// discretised loop as it is.
    pub disturbance_freq_rad_s: Option<f64>,
}

impl SmithSpec {
    /// A specification without prefilter and without torque limit.
    #[must_use]
    pub fn new(c0: Tf, r_eps_inv: Tf, k_hat: f64, td_hat_s: f64) -> Self {
        Self {
            c0,
            r_eps_inv,
            k_hat,
            td_hat_s,
            prefilter: None,
            torque_limit_nm: None,
            disturbance_freq_rad_s: None,
        }
    }

    /// The real-time specification of a design: its `C0`, `R̂ε⁻¹`, `K̂`, `T̂d` and prefilter
    /// (no torque limit). A design with `ε = 0` and a model `R̂0` gives an improper `R̂ε⁻¹`,
    /// which [`DiscreteSmith::new`] refuses.
    #[must_use]
    pub fn from_design(design: &SmithDesign) -> Self {
        let mut spec = Self::new(
            design.c0(),
            design.r_eps_inv(),
            design.gain_hat(),
            design.delay_hat_s(),
        );
        spec.prefilter = design.prefilter_tau_s().map(|_| design.prefilter());
        spec.disturbance_freq_rad_s = Some(design.disturbance_freq_rad_s());
        spec
    }

    /// Adds the first-order prefilter `H(s) = 1/(1 + τs)` of eq. (16).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `tau_s`.
    pub fn with_prefilter_tau(mut self, tau_s: f64) -> Result<Self> {
        check_positive("prefilter_tau_s", tau_s)?;
        self.prefilter = Some(Tf {
            num: Poly::one(),
            den: Poly::new(vec![1.0, tau_s]),
        });
        Ok(self)
    }

    /// Sets (or removes) the torque limit.
    #[must_use]
    pub fn with_torque_limit(mut self, torque_limit_nm: Option<f64>) -> Self {
        self.torque_limit_nm = torque_limit_nm;
        self
    }
}

/// Names of [`DiscreteSmith`]'s internal signals.
pub const SMITH_SIGNALS: [&str; 7] = [
    "r_filtered",
    "error",
    "window",
    "c0_input",
    "c0_output",
    "u_unlimited",
    "u",
];

/// The proposed controller `u = C1 (H r − y)` at sample time `dt`.
#[derive(Debug, Clone)]
pub struct DiscreteSmith {
    c0: DiscreteSs,
    r_inv: DiscreteSs,
    prefilter: Option<DiscreteSs>,
    window: MovingWindowIntegral,
    /// The window correction `1 + α(1 − z⁻¹) + β(1 − z⁻ᴸ)` (internal model of ωd).
    correction: Correction,
    /// Ring buffer of the last `L` raw window values (empty without a correction).
    window_past: Vec<f64>,
    /// Index of the oldest value in `window_past`.
    past_head: usize,
    k_hat: f64,
    torque_limit_nm: Option<f64>,
    dt_s: f64,
    last: [f64; 7],
}

impl DiscreteSmith {
    /// Discretises a specification at sample time `dt_s`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `dt_s`, `k_hat`, `td_hat_s` or torque
    /// limit; [`Error::Improper`] when `C0`, `R̂ε⁻¹` (use `ε > 0`) or `H` is improper;
    /// [`Error::Infeasible`] when `R̂ε⁻¹` or `H` is not stable.
    pub fn new(spec: &SmithSpec, dt_s: f64) -> Result<Self> {
        check_positive("dt_s", dt_s)?;
        check_positive("k_hat", spec.k_hat)?;
        check_positive("td_hat_s", spec.td_hat_s)?;
        check_limit(spec.torque_limit_nm)?;
        let c0 = discretise(&spec.c0, "C0", false, Method::Zoh, dt_s)?;
        let r_inv = discretise(
            &spec.r_eps_inv,
            "R̂ε⁻¹ (choose ε > 0 so that R̂0⁻¹/(1 + εs)² is proper)",
            true,
            Method::Tustin,
            dt_s,
        )?;
        let prefilter = match &spec.prefilter {
            Some(h) => Some(discretise(h, "prefilter H", true, Method::Zoh, dt_s)?),
            None => None,
        };
        let window = MovingWindowIntegral::new(spec.td_hat_s, dt_s)?;
        let correction = match spec.disturbance_freq_rad_s {
            Some(wd) => internal_model_correction(&c0, &window, wd, dt_s)?,
            None => Correction::NONE,
        };
        Ok(Self {
            c0,
            r_inv,
            prefilter,
            window,
            window_past: vec![0.0; correction.lag],
            past_head: 0,
            correction,
            k_hat: spec.k_hat,
            torque_limit_nm: spec.torque_limit_nm,
            dt_s,
            last: [0.0; 7],
        })
    }

    /// Discretises a design ([`SmithSpec::from_design`]) with an optional torque limit.
    ///
    /// # Errors
    /// As [`Self::new`]; in particular [`Error::Improper`] for `ε = 0` with a model `R̂0`.
    pub fn from_design(
        design: &SmithDesign,
        dt_s: f64,
        torque_limit_nm: Option<f64>,
    ) -> Result<Self> {
        Self::new(
            &SmithSpec::from_design(design).with_torque_limit(torque_limit_nm),
            dt_s,
        )
    }

    /// The moving window that implements `(1 − e^{−T̂d s})/s`.
    #[must_use]
    pub fn window(&self) -> &MovingWindowIntegral {
        &self.window
    }

    /// The torque limit (N·m), if any.
    #[must_use]
    pub fn torque_limit_nm(&self) -> Option<f64> {
        self.torque_limit_nm
    }

    /// The window correction `1 + α(1 − z⁻¹) + β(1 − z⁻ᴸ)` that restores the internal model
    /// of `ωd` exactly: `(α, β, L)`, `(0, 0, 0)` without one.
    #[must_use]
    pub fn internal_model_correction(&self) -> (f64, f64, usize) {
        (
            self.correction.alpha,
            self.correction.beta,
            self.correction.lag,
        )
    }
}

/// `1 + α(1 − z⁻¹) + β(1 − z⁻ᴸ)` applied to the window output.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Correction {
    alpha: f64,
    beta: f64,
    lag: usize,
}

impl Correction {
    const NONE: Self = Self {
        alpha: 0.0,
        beta: 0.0,
        lag: 0,
    };
}

/// Solves the window correction `κ(z) = α(1 − z⁻¹) + β(1 − z⁻ᴸ)` so that the discrete inner
/// loop has its poles exactly at `z = e^{±jωd dt}`: `1 + C0_d(z)·W(z)·(1 + κ(z)) = 0` there.
///
/// `κ(1) = 0`, so the pole at `z = 1` (type 1) is untouched. The discretisation error at ωd
/// is a phase of `O(ωd dt)` (about 1.5 samples: the strictly causal window and C0's hold) and
/// a gain of the same order (C0's feed-through is not delayed, its dynamic part is). Near
/// `z = 1` every FIR `κ` with `κ(1) = 0` is imaginary to first order, so the gain part needs a
/// long lag: `L ≈ π/(4 ωd dt)` puts `ωd L dt` near 45°, which keeps `α, β` small (|α| ≲ 1.5,
/// |β| ≲ 0.01 for the paper at 1 ms) and the correction's gain at every frequency near 1.
fn internal_model_correction(
    c0: &DiscreteSs,
    window: &MovingWindowIntegral,
    wd: f64,
    dt_s: f64,
) -> Result<Correction> {
    let nyquist = std::f64::consts::PI / dt_s;
    if !(wd.is_finite() && wd > 0.0 && wd < nyquist / 4.0) {
        return Err(Error::invalid(
            "disturbance_freq_rad_s",
            wd,
            format!(
                "in (0, {}) (below a quarter of the Nyquist frequency)",
                nyquist / 4.0
            ),
        ));
    }
    let x = wd * dt_s;
    let z = Complex64::from_polar(1.0, x);
    let zinv = z.inv();
    // W(z) = dt (Σ_{i=1..N} z^{-i} + α z^{-N-1}).
    let mut w = Complex64::new(0.0, 0.0);
    let mut zk = Complex64::new(1.0, 0.0);
    for _ in 0..window.full_taps() {
        zk *= zinv;
        w += zk;
    }
    w += zk * zinv * window.fraction();
    w *= dt_s;
    let loop_gain = c0.eval_z(z)? * w;
    if loop_gain.norm() == 0.0 {
        return Err(Error::Singular {
            what: "C0·W vanishes at the disturbance frequency".into(),
        });
    }
    let target = -loop_gain.inv() - 1.0; // κ(e^{jωd dt})
    // Cast: a positive integer well below 1e9 (x ≥ 1e-9 for any sensible dt and ωd).
    let lag = ((std::f64::consts::FRAC_PI_4 / x).round() as usize).clamp(2, 1 << 24);
    let p = Complex64::new(1.0, 0.0) - zinv;
    let q = Complex64::new(1.0, 0.0) - Complex64::from_polar(1.0, -(lag as f64) * x);
    let det = p.re * q.im - q.re * p.im;
    if det.abs() < 1e3 * f64::EPSILON * p.norm() * q.norm() {
        return Err(Error::Singular {
            what: "internal-model correction at the disturbance frequency".into(),
        });
    }
    let alpha = (target.re * q.im - q.re * target.im) / det;
    let beta = (p.re * target.im - target.re * p.im) / det;
    if !(alpha.is_finite() && beta.is_finite() && alpha.abs() < 10.0 && beta.abs() < 1.0) {
        return Err(Error::Infeasible {
            reason: format!(
                "the discretised loop is too far from condition (4) at ωd = {wd} rad/s \
                 (window correction α = {alpha}, β = {beta}); use a smaller dt_s"
            ),
        });
    }
    Ok(Correction { alpha, beta, lag })
}

/// Discretisation method of one block.
#[derive(Debug, Clone, Copy)]
enum Method {
    Zoh,
    Tustin,
}

/// Discretises the series realisation, after the properness (and stability) checks.
fn discretise(
    tf: &Tf,
    what: &str,
    must_be_stable: bool,
    method: Method,
    dt_s: f64,
) -> Result<DiscreteSs> {
    if !tf.is_proper() {
        return Err(Error::Improper {
            what: what.into(),
            num_degree: tf.num.degree(),
            den_degree: tf.den.degree(),
        });
    }
    if must_be_stable {
        let unstable = tf.poles()?.into_iter().find(|p| p.re >= 0.0);
        if let Some(p) = unstable {
            return Err(Error::Infeasible {
                reason: format!("{what} must be stable, but has a pole at {p}"),
            });
        }
    }
    let ss = realise_series(tf)?;
    match method {
        Method::Zoh => ss.zoh(dt_s),
        Method::Tustin => ss.tustin(dt_s, None),
    }
}

impl RealTimeController for DiscreteSmith {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let r_filtered = match &mut self.prefilter {
            Some(h) => h.step(r),
            None => r,
        };
        let error = r_filtered - y;
        let raw = self.window.value();
        let window = match self.correction.lag {
            0 => raw,
            lag => {
                let newest = self.window_past[(self.past_head + lag - 1) % lag];
                let oldest = self.window_past[self.past_head];
                self.window_past[self.past_head] = raw;
                self.past_head = (self.past_head + 1) % lag;
                raw + self.correction.alpha * (raw - newest) + self.correction.beta * (raw - oldest)
            }
        };
        let x = error - window;
        let v = self.c0.output(x);
        let u_pre = self.r_inv.output(v) / self.k_hat;
        let u = saturate(u_pre, self.torque_limit_nm);
        let (x_eff, v_eff) = if u == u_pre {
            (x, v)
        } else {
            // Conditioning: the `v` that yields the applied `u`, and the C0 input that
            // yields that `v`.
            let dr = self.r_inv.feedthrough();
            let v_eff = if dr != 0.0 {
                (self.k_hat * u - self.r_inv.output_free()) / dr
            } else {
                v
            };
            let d0 = self.c0.feedthrough();
            let x_eff = if d0 != 0.0 { x + (v_eff - v) / d0 } else { x };
            (x_eff, v_eff)
        };
        self.c0.advance(x_eff);
        self.r_inv.advance(v_eff);
        self.window.push(v_eff);
        self.last = [r_filtered, error, window, x_eff, v_eff, u_pre, u];
        u
    }

    fn reset(&mut self) {
        self.c0.reset();
        self.r_inv.reset();
        if let Some(h) = &mut self.prefilter {
            h.reset();
        }
        self.window.reset();
        self.window_past.iter_mut().for_each(|v| *v = 0.0);
        self.past_head = 0;
        self.last = [0.0; 7];
    }

    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn signal_names(&self) -> &'static [&'static str] {
        &SMITH_SIGNALS
    }

    fn signals(&self, out: &mut [f64]) {
        copy_signals(&self.last, out);
    }
}
