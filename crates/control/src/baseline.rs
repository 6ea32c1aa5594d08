//! The baseline: the Mataušek–Micić modified Smith predictor (IEEE TAC 1996, 41(8); 1999,
//! 44(8)), **as reconstructed** for flexarm (the paper compares against it without giving its
//! tuning; this structure and the default tuning [`BaselineTuning::default_for`] reproduce
//! the 13.1 s settling, the fast constant-disturbance rejection, the lack of rejection of
//! the sinusoid and the instability of the Fig. 11 case that the paper reports).
//!
//! ```text
//! model:             ym0 = (Kv/s) · ur            (delay-free model, driven by ur only)
//! error:             e   = y − e^{−θs} · ym0
//! set-point loop:    ur  = Kr · (r − ym0 − e),    Kr = 1/(Kv·Tr)
//! disturbance loop:  u   = ur − M(s) · e,         M(s) = K0 (1 + Td·s)/(1 + Td·s/N)
//! ```
//!
//! Nominally `y/r = e^{−θs}/(Tr s + 1)` and the disturbance loop is `s + M(s)·Kv·e^{−θs} = 0`.
//! For loop analysis on a plant `P` the controller is the single feedback block of
//! `L = P · C`:
//!
//! ```text
//! C  = Cr (1 + M e^{−θs} Kv/s) + M,       Cr = Kr / (1 + Kr (Kv/s)(1 − e^{−θs}))
//!    = [Kr (s·Dm + Kv·Nm e^{−θs}) + Nm·Δ] / (Δ·Dm),   Δ = s + Kr·Kv (1 − e^{−θs}),  M = Nm/Dm
//! ```
//! `Δ` carries the model integrator `Kv/s` (its zero at `s = 0` is the controller's integral
//! action); no other factor is introduced, so `den(L) + num(L)` is the characteristic
//! quasi-polynomial of the interconnection. This is a **reconstruction** (the paper gives
//! neither the tuning nor the exact structure), which reproduces every behaviour it reports.

use crate::error::{Error, Result, check_positive};
use crate::poly::Poly;
use crate::quasi::{DelayTf, QuasiPoly};
use crate::tf::Tf;

/// Default set-point time constant Tr (s).
pub const DEFAULT_TR_S: f64 = 3.3;
/// Default disturbance-loop gain as a multiple of `1/(Kv θ)`: `K0 = 0.5/(Kv θ)`.
pub const DEFAULT_K0_TIMES_KV_THETA: f64 = 0.5;
/// Default derivative time as a fraction of θ: `Td = θ/2`.
pub const DEFAULT_TD_OVER_THETA: f64 = 0.5;
/// Default derivative filter ratio N.
pub const DEFAULT_N: f64 = 10.0;

/// Tuning of the reconstructed Mataušek–Micić controller.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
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
    /// The default tuning for a model gain and delay: `Tr` = [`DEFAULT_TR_S`] = 3.3 s,
    /// `K0 = 0.5/(Kv θ)` ([`DEFAULT_K0_TIMES_KV_THETA`]), `Td = θ/2`
    /// ([`DEFAULT_TD_OVER_THETA`]), `N` = [`DEFAULT_N`] = 10. Its nominal margins on the
    /// paper's plant: VM 0.648, GM 2.90, PM 66.1°.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for a non-positive gain or delay.
    pub fn default_for(kv: f64, theta_s: f64) -> Result<Self> {
        check_positive("kv", kv)?;
        check_positive("theta_s", theta_s)?;
        Ok(Self {
            kv,
            theta_s,
            tr_s: DEFAULT_TR_S,
            k0: DEFAULT_K0_TIMES_KV_THETA / (kv * theta_s),
            td_s: DEFAULT_TD_OVER_THETA * theta_s,
            n: DEFAULT_N,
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
        check_positive("n", self.n).map_err(Error::from)
    }

    /// `Kr = 1/(Kv·Tr)`.
    #[must_use]
    pub fn kr(&self) -> f64 {
        1.0 / (self.kv * self.tr_s)
    }

    /// The disturbance-loop filter `M(s) = K0 (1 + Td s)/(1 + Td s/N)` (continuous time).
    #[must_use]
    pub fn m(&self) -> Tf {
        Tf {
            num: Poly::new(vec![self.k0, self.k0 * self.td_s]),
            den: Poly::new(vec![1.0, self.td_s / self.n]),
        }
    }

    /// `Δ(s) = s + Kr·Kv (1 − e^{−θs})`: `s` times the set-point loop's return difference.
    fn delta(&self) -> Result<QuasiPoly> {
        let g = self.kr() * self.kv;
        QuasiPoly::new(vec![
            (Poly::new(vec![g, 1.0]), 0.0),
            (Poly::constant(-g), self.theta_s),
        ])
    }

    /// The set-point loop `Cr(s) = Kr / (1 + Kr (Kv/s)(1 − e^{−θs})) = Kr·s / Δ(s)`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an invalid tuning (see [`Self::validate`]).
    pub fn cr(&self) -> Result<DelayTf> {
        self.validate()?;
        DelayTf::new(
            QuasiPoly::from_poly(Poly::new(vec![0.0, self.kr()])),
            self.delta()?,
        )
    }

    /// The feedback controller `C` of the loop `L = P·C` used for analysis (see the module
    /// docs): `C = Cr (1 + M e^{−θs} Kv/s) + M`, formed as
    /// `[Kr (s·Dm + Kv·Nm e^{−θs}) + Nm·Δ] / (Δ·Dm)` with no spurious common factor.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an invalid tuning (see [`Self::validate`]).
    pub fn feedback_controller(&self) -> Result<DelayTf> {
        self.validate()?;
        let m = self.m();
        let delta = self.delta()?;
        let kr = self.kr();
        let setpoint = QuasiPoly::new(vec![
            ((&Poly::s() * &m.den).scale(kr), 0.0),
            (m.num.scale(kr * self.kv), self.theta_s),
        ])?;
        let num = &setpoint + &delta.mul_poly(&m.num);
        let den = delta.mul_poly(&m.den);
        DelayTf::new(num, den)
    }
}

#[cfg(test)]
mod tests {
    use num_complex::Complex64;

    use super::*;

    #[test]
    fn controller_matches_block_formula() {
        let t = BaselineTuning::default_for(20.0, 0.2).expect("valid");
        let c = t.feedback_controller().expect("valid");
        let m = t.m();
        for w in [0.05, 0.7, 3.0, 40.0] {
            let s = Complex64::new(0.0, w);
            let delay = (-s * t.theta_s).exp();
            let cr = t.kr() / (1.0 + t.kr() * (t.kv / s) * (1.0 - delay));
            let mm = m.eval(s);
            let want = cr * (1.0 + mm * delay * t.kv / s) + mm;
            let got = c.eval(s);
            assert!((got - want).norm() < 1e-10 * want.norm(), "ω = {w}");
            assert!((t.cr().expect("valid").eval(s) - cr).norm() < 1e-12 * cr.norm());
        }
    }

    #[test]
    fn controller_has_integral_action() {
        let t = BaselineTuning::default_for(20.0, 0.2).expect("valid");
        let c = t.feedback_controller().expect("valid");
        assert_eq!(c.den.s_multiplicity(), 0);
        assert!(c.den.freq_response(0.0).norm() < 1e-15);
        assert!(c.num.freq_response(0.0).norm() > 1e-3);
        let mut bad = t;
        bad.n = 0.0;
        assert!(bad.feedback_controller().is_err());
    }
}
