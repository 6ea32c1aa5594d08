//! A PID controller in the Åström–Hägglund form, at a fixed sample time.
//!
//! ```text
//! continuous:  v = kp (b r − y) + ki ∫(r − y) dt + kd · s/(1 + tf s) · (c r − y)
//!              u = sat(v),  integrator fed back by (u − v)/tt   (back-calculation)
//! discrete (dt):
//!   P[k] = kp (b r[k] − y[k])
//!   D[k] = tf/(tf + dt) · D[k−1] + kd/(tf + dt) · (w[k] − w[k−1]),   w = c r − y
//!                                                        (backward difference)
//!   v[k] = P[k] + I[k] + D[k],   u[k] = sat(v[k])
//!   I[k+1] = I[k] + ki dt (r[k] − y[k]) + dt/tt · (u[k] − v[k])   (forward difference)
//! ```
//!
//! This is the discretisation of Åström & Hägglund (*Advanced PID Control*, 2006, §3.5 and
//! §13.3): the integral by forward differences (so `I[k]` does not depend on the sample it
//! is used in), the filtered derivative by backward differences (stable for every
//! `tf ≥ 0`, and a plain backward difference `kd (w[k] − w[k−1])/dt` for `tf = 0`). The
//! set-point weights `b`, `c` only shape the reference path; the feedback path is
//! `C(s) = kp + ki/s + kd s/(1 + tf s)` ([`PidSpec::feedback`], what the loop analysis
//! uses). Without a torque limit the back-calculation term is zero.
//!
//! Every update is linear in `(I, D[k−1], w[k−1])`, `r`, `y` and `u − v`, so the controller
//! is also exactly an [`super::lti`]-style state space with a saturation feedback
//! ([`PidSpec::coefficients`] gives the numbers that the exported C code uses).

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::poly::Poly;
use crate::quasi::DelayTf;
use crate::tf::Tf;

use super::{RealTimeController, check_limit, copy_signals, saturate};

/// Names of [`DiscretePid`]'s internal signals.
pub const PID_SIGNALS: [&str; 6] = ["p", "i", "d", "error", "u_unlimited", "u"];

/// The parameters of a PID controller (continuous time) and its torque limit.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidSpec {
    /// Proportional gain (N·m per rad/s), ≥ 0.
    pub kp: f64,
    /// Integral gain (N·m per rad), ≥ 0.
    pub ki: f64,
    /// Derivative gain (N·m·s per rad/s), ≥ 0.
    pub kd: f64,
    /// Derivative filter time constant (s), ≥ 0 (0: no filter).
    pub tf_s: f64,
    /// Set-point weight of the proportional part (default 1).
    pub b: f64,
    /// Set-point weight of the derivative part (default 0: no derivative kick).
    pub c: f64,
    /// Symmetric output limit (N·m), > 0; none if `None`.
    pub torque_limit_nm: Option<f64>,
    /// Back-calculation (tracking) time constant (s), > 0; used only with a limit.
    pub tt_s: Option<f64>,
}

/// The discrete coefficients of a [`PidSpec`] at a sample time (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PidCoefficients {
    /// `kp`.
    pub kp: f64,
    /// `kp·b`.
    pub kp_b: f64,
    /// `ki·dt`.
    pub ki_dt: f64,
    /// `tf/(tf + dt)`.
    pub ad: f64,
    /// `kd/(tf + dt)`.
    pub bd: f64,
    /// `c`.
    pub c: f64,
    /// `dt/tt` (0 without a limit).
    pub aw: f64,
}

impl PidSpec {
    /// A PI(D) with unit proportional set-point weight, no derivative weight, no limit.
    #[must_use]
    pub fn new(kp: f64, ki: f64, kd: f64, tf_s: f64) -> Self {
        Self {
            kp,
            ki,
            kd,
            tf_s,
            b: 1.0,
            c: 0.0,
            torque_limit_nm: None,
            tt_s: None,
        }
    }

    /// Checks the ranges.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_non_negative("kp", self.kp)?;
        check_non_negative("ki", self.ki)?;
        check_non_negative("kd", self.kd)?;
        check_non_negative("tf_s", self.tf_s)?;
        for (name, v) in [("b", self.b), ("c", self.c)] {
            if !v.is_finite() {
                return Err(Error::invalid(name, v, "finite"));
            }
        }
        if self.kp == 0.0 && self.ki == 0.0 && self.kd == 0.0 {
            return Err(Error::invalid("kp", 0.0, "> 0 (or ki or kd > 0)"));
        }
        check_limit(self.torque_limit_nm)?;
        if let Some(tt) = self.tt_s {
            check_positive("tt_s", tt)?;
        }
        Ok(())
    }

    /// The tracking time constant used: `tt_s`, or Åström–Hägglund's rule `√(Ti·Td)`
    /// (`Ti = kp/ki`, `Td = kd/kp`), or `Ti` without a derivative; `None` without a limit or
    /// without integral action.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] (`tt_s`) when the rule is undefined (`kp = 0` with a
    /// limit and integral action): give `tt_s`.
    pub fn tracking_time_s(&self) -> Result<Option<f64>> {
        if self.torque_limit_nm.is_none() || self.ki == 0.0 {
            return Ok(None);
        }
        if let Some(tt) = self.tt_s {
            return Ok(Some(tt));
        }
        if self.kp == 0.0 {
            return Err(Error::invalid(
                "tt_s",
                f64::NAN,
                "given (> 0) when kp = 0 with a torque limit (the rule √(Ti·Td) needs kp > 0)",
            ));
        }
        let ti = self.kp / self.ki;
        let td = self.kd / self.kp;
        Ok(Some(if td > 0.0 { (ti * td).sqrt() } else { ti }))
    }

    /// The discrete coefficients at `dt_s`.
    ///
    /// # Errors
    /// As [`Self::validate`] and [`Self::tracking_time_s`]; `dt_s` must be > 0.
    pub fn coefficients(&self, dt_s: f64) -> Result<PidCoefficients> {
        self.validate()?;
        check_positive("dt_s", dt_s)?;
        let aw = self.tracking_time_s()?.map_or(0.0, |tt| dt_s / tt);
        Ok(PidCoefficients {
            kp: self.kp,
            kp_b: self.kp * self.b,
            ki_dt: self.ki * dt_s,
            ad: self.tf_s / (self.tf_s + dt_s),
            bd: self.kd / (self.tf_s + dt_s),
            c: self.c,
            aw,
        })
    }

    /// The feedback path `C(s) = kp + ki/s + kd s/(1 + tf s)` as one rational function
    /// `(kp s (1 + tf s) + ki (1 + tf s) + kd s²) / (s (1 + tf s))` (the `s` factor only
    /// with integral action).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] as [`Self::validate`]; [`Error::Improper`] for an
    /// unfiltered derivative (`kd > 0`, `tf_s = 0`), which has no frequency response to
    /// analyse at high frequency.
    pub fn feedback(&self) -> Result<DelayTf> {
        self.validate()?;
        if self.kd > 0.0 && self.tf_s == 0.0 {
            return Err(Error::Improper {
                what: "PID with kd > 0 needs a derivative filter tf_s > 0 for the loop analysis"
                    .into(),
                num_degree: 1,
                den_degree: 0,
            });
        }
        let lag = Poly::new(vec![1.0, self.tf_s]);
        let (num, den) = if self.ki > 0.0 {
            let num = &(&(&Poly::s() * &lag).scale(self.kp) + &lag.scale(self.ki))
                + &Poly::new(vec![0.0, 0.0, self.kd]);
            (num, &Poly::s() * &lag)
        } else {
            (
                &lag.scale(self.kp) + &Poly::new(vec![0.0, self.kd]),
                lag.clone(),
            )
        };
        Ok(DelayTf::from_tf(&Tf { num, den }))
    }
}

/// The discrete PID of a [`PidSpec`] (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct DiscretePid {
    spec: PidSpec,
    k: PidCoefficients,
    dt_s: f64,
    integral: f64,
    derivative: f64,
    w_prev: f64,
    last: [f64; 6],
}

impl DiscretePid {
    /// The controller at `dt_s`, state zero.
    ///
    /// # Errors
    /// As [`PidSpec::coefficients`].
    pub fn new(spec: &PidSpec, dt_s: f64) -> Result<Self> {
        Ok(Self {
            spec: *spec,
            k: spec.coefficients(dt_s)?,
            dt_s,
            integral: 0.0,
            derivative: 0.0,
            w_prev: 0.0,
            last: [0.0; 6],
        })
    }

    /// The parameters.
    #[must_use]
    pub fn spec(&self) -> &PidSpec {
        &self.spec
    }

    /// The discrete coefficients.
    #[must_use]
    pub fn coefficients(&self) -> &PidCoefficients {
        &self.k
    }

    /// The state `[I, D[k−1], w[k−1]]`.
    #[must_use]
    pub fn state(&self) -> [f64; 3] {
        [self.integral, self.derivative, self.w_prev]
    }
}

impl RealTimeController for DiscretePid {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let k = &self.k;
        let e = r - y;
        let p = k.kp_b * r - k.kp * y;
        let w = k.c * r - y;
        let d = k.ad * self.derivative + k.bd * (w - self.w_prev);
        let v = p + self.integral + d;
        let u = saturate(v, self.spec.torque_limit_nm);
        let i = self.integral;
        self.integral = i + k.ki_dt * e + k.aw * (u - v);
        self.derivative = d;
        self.w_prev = w;
        self.last = [p, i, d, e, v, u];
        u
    }

    fn reset(&mut self) {
        self.integral = 0.0;
        self.derivative = 0.0;
        self.w_prev = 0.0;
        self.last = [0.0; 6];
    }

    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn signal_names(&self) -> &'static [&'static str] {
        &PID_SIGNALS
    }

    fn signals(&self, out: &mut [f64]) {
        copy_signals(&self.last, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pi_step_response_is_kp_plus_ramp() {
        let spec = PidSpec::new(2.0, 3.0, 0.0, 0.0);
        let mut c = DiscretePid::new(&spec, 0.01).expect("valid");
        // Constant error 1: u[k] = kp + ki·dt·k.
        for k in 0..100 {
            let u = c.step(1.0, 0.0);
            assert!((u - (2.0 + 3.0 * 0.01 * k as f64)).abs() < 1e-12);
        }
    }

    #[test]
    fn filtered_derivative_of_a_ramp_tends_to_kd_times_slope() {
        let spec = PidSpec::new(0.0, 0.0, 0.5, 0.02);
        let mut c = DiscretePid::new(&spec, 0.001).expect("valid");
        let mut u = 0.0;
        for k in 0..2000 {
            u = c.step(0.0, -(k as f64) * 0.001); // y = −t ⇒ w = t, slope 1
        }
        assert!((u - 0.5).abs() < 1e-9, "{u}");
    }

    #[test]
    fn back_calculation_bounds_the_integral_in_saturation() {
        let mut spec = PidSpec::new(1.0, 10.0, 0.0, 0.0);
        spec.torque_limit_nm = Some(0.5);
        let mut c = DiscretePid::new(&spec, 0.001).expect("valid");
        for _ in 0..100_000 {
            assert!(c.step(1.0, 0.0).abs() <= 0.5);
        }
        // Fixed point: I = v − kp with ki·e + (u − v)/tt = 0 ⇒ v = u + ki·tt·e.
        let tt = spec.tracking_time_s().expect("rule").expect("limit");
        let want = 0.5 + 10.0 * tt - 1.0;
        assert!((c.state()[0] - want).abs() < 1e-6, "{:?}", c.state());
    }

    #[test]
    fn feedback_matches_the_parallel_form() {
        let spec = PidSpec::new(2.0, 0.7, 0.3, 0.05);
        let c = spec.feedback().expect("proper");
        for w in [0.01, 0.3, 3.0, 300.0] {
            let s = num_complex::Complex64::new(0.0, w);
            let want = 2.0 + 0.7 / s + 0.3 * s / (1.0 + 0.05 * s);
            assert!((c.eval(s) - want).norm() < 1e-12 * want.norm());
        }
        assert!(PidSpec::new(1.0, 0.0, 1.0, 0.0).feedback().is_err());
        assert!(PidSpec::new(0.0, 0.0, 0.0, 0.0).validate().is_err());
    }
}
