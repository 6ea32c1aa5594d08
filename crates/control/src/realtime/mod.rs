//! Discrete real-time controllers: the proposed C1 (with H) and the baseline.
//!
//! ```text
//!              ┌──────────────────── RealTimeController ────────────────────┐
//! r[k], y[k] ─▶│ step(r, y) → u[k]   (held by the caller for one sample dt)  │─▶ u[k]
//!              │ signals(): internal signals of the last step, for logging   │
//!              └─────────────────────────────────────────────────────────────┘
//!   DiscreteSmith     u = R̂ε⁻¹/K̂ · C0/(1 + C0·W) · (H r − y)   (paper eq. 2, Fig. 2)
//!   DiscreteBaseline  Mataušek–Micić modified Smith predictor (reconstruction)
//!   DiscretePid       Åström–Hägglund PID: set-point weights, filtered derivative,
//!                     back-calculation anti-windup (scene kind "pid")
//!   DiscreteLti       u = sat(C z^{−d} (F r − y)), C and F state spaces or z⁻¹ transfer
//!                     functions (kinds "transfer_function", "state_space")
//! ```
//!
//! Both use [`MovingWindowIntegral`] for the finite-impulse-response part
//! `(1 − e^{−T̂d s})/s` (the ZOH-exact window sum `W`), the proposed controller's `C0`
//! designed in discrete time ([`internal_model`]: conditions (3)–(4) exact at `z = 1`,
//! `e^{jωd dt}`), exact-ZOH (or, for the
//! baseline's `M(s)`, Tustin) discretisations of the rational parts realised in series form
//! ([`sections`]), and an optional symmetric torque limit handled so that the internal models
//! see the torque that was actually applied. `step` never allocates.

pub mod baseline;
pub mod internal_model;
pub mod lti;
pub mod pid;
pub mod sections;
pub mod smith;
pub mod window;

pub use baseline::{BaselineDiscrete, DiscreteBaseline};
pub use lti::{
    ContinuousBlock, ContinuousLti, DiscreteBlock, DiscreteLti, Discretisation, LtiSpec,
};
pub use pid::{DiscretePid, PidCoefficients, PidSpec};
pub use smith::{DiscreteSmith, SmithDiscrete, SmithSpec};
pub use window::{MovingWindowIntegral, WindowTaps};

use crate::error::{Error, Result};

/// A discrete controller running at a fixed sample time.
///
/// The caller measures `y[k]` at `t = k·dt`, calls [`step`](Self::step) once, and holds the
/// returned torque for one sample.
pub trait RealTimeController {
    /// One sample: reference `r[k]` and measurement `y[k]` in, torque `u[k]` (N·m) out.
    fn step(&mut self, r: f64, y: f64) -> f64;
    /// Returns every internal state to zero (the state at construction).
    fn reset(&mut self);
    /// Sample time (s).
    fn dt_s(&self) -> f64;
    /// Names of the internal signals reported by [`signals`](Self::signals).
    fn signal_names(&self) -> &'static [&'static str];
    /// Writes the internal signals of the last [`step`](Self::step) (in the order of
    /// [`signal_names`](Self::signal_names)) into `out`; writes at most `out.len()` values.
    fn signals(&self, out: &mut [f64]);
    /// Why the controller stopped working, if it did (an external program that crashed or
    /// misbehaved; its [`step`](Self::step) then returns NaN, which ends the closed loop).
    /// Every controller of this crate always works: `None`.
    fn failure(&self) -> Option<String> {
        None
    }
}

/// Checks an optional torque limit: `None`, or finite and `> 0`.
pub(crate) fn check_limit(limit_nm: Option<f64>) -> Result<()> {
    match limit_nm {
        Some(l) if !(l.is_finite() && l > 0.0) => Err(Error::invalid(
            "torque_limit_nm",
            l,
            "finite and > 0 (or none)",
        )),
        _ => Ok(()),
    }
}

/// Saturates `u` to `±limit` when a limit is set.
#[inline]
pub(crate) fn saturate(u: f64, limit_nm: Option<f64>) -> f64 {
    match limit_nm {
        Some(l) => u.clamp(-l, l),
        None => u,
    }
}

/// Copies `values` into `out` (as many as fit).
#[inline]
pub(crate) fn copy_signals(values: &[f64], out: &mut [f64]) {
    let n = values.len().min(out.len());
    out[..n].copy_from_slice(&values[..n]);
}
