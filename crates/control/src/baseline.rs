//! The baseline: the Mataušek–Micić modified Smith predictor, **as reconstructed** in
//! `shared/notes/paper-reference.md` (the paper compares against it without giving its tuning).
//!
//! ```text
//! model:             ym0 = (Kv/s) · ur            (delay-free model, driven by ur only)
//! error:             e   = y − e^{−θs} · ym0
//! set-point loop:    ur  = Kr · (r − ym0 − e),    Kr = 1/(Kv·Tr)
//! disturbance loop:  u   = ur − M(s) · e,         M(s) = K0 (1 + Td·s)/(1 + Td·s/N)
//! ```

use crate::error::{Result, check_positive};

/// Tuning of the reconstructed Mataušek–Micić controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineTuning {
    /// Model gain Kv (the integrator gain of the delay-free model; default `K̂`).
    pub kv: f64,
    /// Model delay θ (s; default `T̂d`).
    pub theta_s: f64,
    /// Set-point time constant Tr (s; default 3.3 s): nominal `y/r = e^{−θs}/(Tr s + 1)`.
    pub tr_s: f64,
    /// Disturbance-loop gain K0 (default `0.5/(Kv θ)`).
    pub k0: f64,
    /// Derivative time of `M(s)` (s; default `θ/2`).
    pub td_s: f64,
    /// Derivative filter ratio N of `M(s)` (default 10).
    pub n: f64,
}

impl BaselineTuning {
    /// The default tuning of `paper-reference.md` for a model gain and delay:
    /// `Tr = 3.3 s`, `K0 = 0.5/(Kv θ)`, `Td = θ/2`, `N = 10`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a non-positive gain or delay.
    pub fn default_for(kv: f64, theta_s: f64) -> Result<Self> {
        check_positive("kv", kv)?;
        check_positive("theta_s", theta_s)?;
        Ok(Self {
            kv,
            theta_s,
            tr_s: 3.3,
            k0: 0.5 / (kv * theta_s),
            td_s: theta_s / 2.0,
            n: 10.0,
        })
    }

    /// Checks every field is finite and positive.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("kv", self.kv)?;
        check_positive("theta_s", self.theta_s)?;
        check_positive("tr_s", self.tr_s)?;
        check_positive("k0", self.k0)?;
        check_positive("td_s", self.td_s)?;
        check_positive("n", self.n)
    }

    /// `Kr = 1/(Kv·Tr)`.
    #[must_use]
    pub fn kr(&self) -> f64 {
        1.0 / (self.kv * self.tr_s)
    }
}
