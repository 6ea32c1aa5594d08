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
//! - `H`, and `C0` without a disturbance frequency: exact zero-order hold (with one, `C0` is
//!   designed in discrete time, see below). The inner loop `(1 − e^{−T̂d s})/s` is the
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
//! `C1` at `0` and `±jωd` (conditions (3)–(4)); a ZOH of `C0` would move the discrete poles
//! slightly off `z = e^{±jωd dt}` (a phase error of `O(ωd dt)`), which would leave a small
//! persistent residual of a sinusoidal disturbance at ωd. With
//! [`SmithSpec::disturbance_freq_rad_s`] set (as [`SmithSpec::from_design`] does), `C0` is
//! instead **designed in discrete time** ([`super::internal_model`]): the discrete `C0_d`
//! (same order as `C0`) makes the nominal discrete loop's poles exactly the design's
//! closed-loop poles mapped by `z = e^{p dt}`, and meets `1 + C0_d·W = 0` exactly at `z = 1`
//! (type 1) and at `z = e^{jωd dt}` — for every `ωd` below the Nyquist frequency and every
//! window length. The inner filter stays the plain FIR window; the step costs the same as a
//! ZOH `C0`.
//!
//! **Torque limit.** When `u_pre` is clipped, the controller is *conditioned* (Hanus): the
//! value `v_eff` that would have produced the applied `u` through `R̂ε⁻¹/K̂` is solved from
//! its feed-through, and C0's input is shifted by `(v_eff − v)/D0` so that its output equals
//! `v_eff`. The window, `R̂ε⁻¹` and C0 are then advanced with these consistent values, so the
//! predictor models the torque that was actually applied and C0 (which has unstable poles)
//! cannot wind up: in saturation its state follows its (stable) zeros. A block without
//! feed-through cannot be conditioned and is advanced with its unclipped input.

use crate::design::SmithDesign;
use crate::error::{Error, Result, check_positive};
use crate::poly::Poly;
use crate::ss::DiscreteSs;
use crate::tf::Tf;

use super::internal_model::discrete_c0;
use super::lti::DiscreteBlock;
use super::sections::realise_series;
use super::window::{MovingWindowIntegral, WindowTaps};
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
    /// The disturbance frequency `ωd` (rad/s, in `(0, π/dt)`) whose internal model (poles of
    /// `C1` at `±jωd`, condition (4)) is kept exactly in discrete time by designing `C0_d`
    /// in discrete time (`C0` must then have order ≥ 3, as eq. 13 has); `None` uses the
    /// zero-order hold of `C0`.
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

/// The discrete controller a [`DiscreteSmith`] steps, block by block: every matrix exactly
/// as stepped (what `flexarm export` writes; [`DiscreteSmith::from_discrete`] rebuilds the
/// same controller from it, bit for bit).
///
/// Per sample, with every block a state space `x⁺ = A x + B u`, `y = C x + D u`:
/// `rf = H(r)`, `e = rf − y`, `w = dt·(Σ whole taps + α·fractional tap)` of the window,
/// `x = e − w`, `v = C0.out(x)`, `u_pre = R̂ε⁻¹.out(v)/K̂`, `u = sat(u_pre)`; when clipped,
/// `v_eff = (K̂ u − C_R x_R)/D_R` and `x_eff = x + (v_eff − v)/D_0` (each only when its
/// feed-through is non-zero); then C0 advances with `x_eff`, R̂ε⁻¹ with `v_eff`, and
/// `v_eff` enters the window.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SmithDiscrete {
    /// Sample time (s).
    pub dt_s: f64,
    /// The discrete prefilter `H` (ZOH; none: `H = 1`), a state-space block.
    pub prefilter: Option<DiscreteBlock>,
    /// The discrete `C0_d` (designed in discrete time with a disturbance frequency, else
    /// the ZOH of `C0`), a state-space block.
    pub c0: DiscreteBlock,
    /// The discrete `R̂ε⁻¹` (Tustin), a state-space block.
    pub r_eps_inv: DiscreteBlock,
    /// Model gain `K̂`.
    pub k_hat: f64,
    /// The window `(1 − e^{−T̂d s})/s` over the past samples of `v_eff`.
    pub window: WindowTaps,
    /// Symmetric torque limit (N·m), with conditioning.
    pub torque_limit_nm: Option<f64>,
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
    /// [`Error::Infeasible`] when `R̂ε⁻¹` or `H` is not stable; with a disturbance frequency,
    /// [`Error::InvalidParameter`] for `ωd` outside `(0, π/dt)` or a `C0` of order below 3.
    pub fn new(spec: &SmithSpec, dt_s: f64) -> Result<Self> {
        check_positive("dt_s", dt_s)?;
        check_positive("k_hat", spec.k_hat)?;
        check_positive("td_hat_s", spec.td_hat_s)?;
        check_limit(spec.torque_limit_nm)?;
        let window = MovingWindowIntegral::new(spec.td_hat_s, dt_s)?;
        let c0 = match spec.disturbance_freq_rad_s {
            Some(wd) => {
                if !spec.c0.is_proper() {
                    return Err(Error::Improper {
                        what: "C0".into(),
                        num_degree: spec.c0.num.degree(),
                        den_degree: spec.c0.den.degree(),
                    });
                }
                discrete_c0(&spec.c0, &window, spec.td_hat_s, wd, dt_s)?
            }
            None => discretise(&spec.c0, "C0", false, Method::Zoh, dt_s)?,
        };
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
        Ok(Self {
            c0,
            r_inv,
            prefilter,
            window,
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

    /// The discrete controller, block by block (see [`SmithDiscrete`]).
    #[must_use]
    pub fn to_discrete(&self) -> SmithDiscrete {
        SmithDiscrete {
            dt_s: self.dt_s,
            prefilter: self.prefilter.as_ref().map(DiscreteBlock::from_discrete_ss),
            c0: DiscreteBlock::from_discrete_ss(&self.c0),
            r_eps_inv: DiscreteBlock::from_discrete_ss(&self.r_inv),
            k_hat: self.k_hat,
            window: self.window.taps(),
            torque_limit_nm: self.torque_limit_nm,
        }
    }

    /// The controller of a [`SmithDiscrete`] (state zero): the same controller as the one
    /// it was taken from, bit for bit.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive `dt_s` or `k_hat`, an invalid torque
    /// limit or window, or a block that is not a valid state space.
    pub fn from_discrete(d: &SmithDiscrete) -> Result<Self> {
        check_positive("dt_s", d.dt_s)?;
        check_positive("k_hat", d.k_hat)?;
        check_limit(d.torque_limit_nm)?;
        let prefilter = d
            .prefilter
            .as_ref()
            .map(|h| h.to_discrete_ss("prefilter", d.dt_s))
            .transpose()?;
        Ok(Self {
            c0: d.c0.to_discrete_ss("c0", d.dt_s)?,
            r_inv: d.r_eps_inv.to_discrete_ss("r_eps_inv", d.dt_s)?,
            prefilter,
            window: MovingWindowIntegral::from_taps(d.window, d.dt_s)?,
            k_hat: d.k_hat,
            torque_limit_nm: d.torque_limit_nm,
            dt_s: d.dt_s,
            last: [0.0; 7],
        })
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

    /// The discrete `C0_d` (δ-domain design with a disturbance frequency, else the ZOH of
    /// `C0`).
    #[must_use]
    pub fn c0_discrete(&self) -> &DiscreteSs {
        &self.c0
    }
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
        let window = self.window.value();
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
