//! The baseline: the Mataušek–Micić modified Smith predictor **as reconstructed** in
//! `docs/paper-reference.md` (see [`crate::baseline`]), at a fixed sample time.
//!
//! ```text
//! model:             ym0 = (Kv/s) · ur                    accumulator, ZOH-exact
//! delayed model:     ym0(t − θ) = ym0 − Kv · W(ur)         W = moving-window sum over θ
//! error:             e   = y − ym0(t − θ)
//! set-point loop:    ur  = Kr (r − ym0 − e) = Kr (r − y − Kv·W(ur))
//! disturbance loop:  u   = ur − M(s) e,   M = K0 (1 + Td s)/(1 + Td s/N), Tustin
//! ```
//!
//! The delayed model is the model minus the moving-window integral of its input, i.e.
//! exactly the value `ym0` had θ seconds ago (the window holds past samples only, so it is
//! the ZOH-exact delay line in FIR form, with a fractional last tap when `θ/dt` is not
//! whole). The set-point loop therefore only sees the finite window `Kv·W(ur)`: nothing
//! there can drift. `M(s)` is discretised by Tustin, as in the reference computation.
//!
//! **Torque limit.** When `u` is clipped, the model is driven by
//! `ur_eff = ur + (u − u_pre)`, so model and plant receive the same torque deficit and the
//! disturbance loop does not mistake the saturation for a load (no windup of `M` or of the
//! set-point loop).

use num_complex::Complex64;

use crate::baseline::BaselineTuning;
use crate::error::{Result, check_positive};
use crate::poly::Poly;
use crate::ss::{DiscreteSs, StateSpace};
use crate::tf::Tf;

use super::lti::DiscreteBlock;
use super::window::{MovingWindowIntegral, WindowTaps};
use super::{RealTimeController, check_limit, copy_signals, saturate};

/// Names of [`DiscreteBaseline`]'s internal signals.
pub const BASELINE_SIGNALS: [&str; 7] = [
    "ym0",
    "ym0_delayed",
    "model_error",
    "ur",
    "m_output",
    "u_unlimited",
    "u",
];

/// The discrete controller a [`DiscreteBaseline`] steps: what `flexarm export` writes;
/// [`DiscreteBaseline::from_discrete`] rebuilds the same controller from it, bit for bit.
///
/// Per sample: `ym0_delayed = ym0 − Kv·w` (`w` the window's value), `e = y − ym0_delayed`,
/// `ur = Kr (r − ym0 − e)`, `m = M.out(e)`, `u_pre = ur − m`, `u = sat(u_pre)`,
/// `ur_eff = ur + (u − u_pre)`; then `M` advances with `e`, `ym0 += Kv·dt·ur_eff` and
/// `ur_eff` enters the window.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BaselineDiscrete {
    /// Sample time (s).
    pub dt_s: f64,
    /// The tuning (its `kv` is the model gain the step uses).
    pub tuning: BaselineTuning,
    /// Set-point gain `Kr`.
    pub kr: f64,
    /// The discrete `M(s)` (Tustin), a state-space block.
    pub m: DiscreteBlock,
    /// The window over θ of the past samples of `ur_eff`.
    pub window: WindowTaps,
    /// Symmetric torque limit (N·m).
    pub torque_limit_nm: Option<f64>,
}

/// The reconstructed Mataušek–Micić controller at sample time `dt`.
#[derive(Debug, Clone)]
pub struct DiscreteBaseline {
    tuning: BaselineTuning,
    kr: f64,
    m: DiscreteSs,
    window: MovingWindowIntegral,
    ym0: f64,
    torque_limit_nm: Option<f64>,
    dt_s: f64,
    last: [f64; 7],
}

impl DiscreteBaseline {
    /// Discretises a tuning at sample time `dt_s`, with an optional symmetric torque limit.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an invalid tuning field or a non-positive
    /// `dt_s` or torque limit; [`crate::Error::Singular`] if the Tustin map of `M(s)` is
    /// singular (only when its pole sits exactly at `s = 2/dt`).
    pub fn new(tuning: &BaselineTuning, dt_s: f64, torque_limit_nm: Option<f64>) -> Result<Self> {
        tuning.validate()?;
        check_positive("dt_s", dt_s)?;
        check_limit(torque_limit_nm)?;
        let m = Tf {
            num: Poly::new(vec![tuning.k0, tuning.k0 * tuning.td_s]),
            den: Poly::new(vec![1.0, tuning.td_s / tuning.n]),
        };
        let m = StateSpace::realise(&m)?.tustin(dt_s, None)?;
        Ok(Self {
            tuning: *tuning,
            kr: tuning.kr(),
            m,
            window: MovingWindowIntegral::new(tuning.theta_s, dt_s)?,
            ym0: 0.0,
            torque_limit_nm,
            dt_s,
            last: [0.0; 7],
        })
    }

    /// The discrete controller (see [`BaselineDiscrete`]).
    #[must_use]
    pub fn to_discrete(&self) -> BaselineDiscrete {
        BaselineDiscrete {
            dt_s: self.dt_s,
            tuning: self.tuning,
            kr: self.kr,
            m: DiscreteBlock::from_discrete_ss(&self.m),
            window: self.window.taps(),
            torque_limit_nm: self.torque_limit_nm,
        }
    }

    /// The controller of a [`BaselineDiscrete`] (state zero): the same controller as the
    /// one it was taken from, bit for bit.
    ///
    /// `kr`, `m` and `window` are derived from the tuning (the step also uses its `kv`), so
    /// they must be the ones the tuning gives at `dt_s`: `kr` and the window's fraction to
    /// 1e-9 relative, the same whole taps, and `m`'s frequency response to 1e-9 relative at
    /// eight points of the unit circle (any realisation of the same `M_d(z)` is accepted).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for an invalid tuning, `dt_s`, `kr`, torque
    /// limit or window, an `m` that is not a valid state space, or a `kr`, `m` or window
    /// that disagrees with the tuning.
    pub fn from_discrete(d: &BaselineDiscrete) -> Result<Self> {
        d.tuning.validate()?;
        check_positive("dt_s", d.dt_s)?;
        check_positive("kr", d.kr)?;
        check_limit(d.torque_limit_nm)?;
        let m = d.m.to_discrete_ss("m", d.dt_s)?;
        let window = MovingWindowIntegral::from_taps(d.window, d.dt_s)?;
        let derived = Self::new(&d.tuning, d.dt_s, d.torque_limit_nm)?;
        agrees("kr", d.kr, derived.kr, "the tuning's 1/(kv·tr_s)")?;
        let taps = derived.window.taps();
        if d.window.full_taps != taps.full_taps {
            return Err(crate::Error::InvalidParameter {
                name: "window.full_taps".into(),
                value: d.window.full_taps as f64,
                allowed: format!(
                    "{} (the tuning's θ = {} s at dt_s = {} s)",
                    taps.full_taps, d.tuning.theta_s, d.dt_s
                ),
            });
        }
        agrees(
            "window.fraction",
            d.window.fraction,
            taps.fraction,
            "the tuning's θ/dt_s − full_taps",
        )?;
        for k in 0..8 {
            let z = Complex64::from_polar(1.0, std::f64::consts::PI * (f64::from(k) + 0.5) / 8.0);
            let (got, want) = (m.eval_z(z)?, derived.m.eval_z(z)?);
            if (got - want).norm() > 1e-9 * want.norm().max(f64::MIN_POSITIVE) {
                return Err(crate::Error::InvalidParameter {
                    name: "m".into(),
                    value: got.norm(),
                    allowed: format!(
                        "the Tustin map of the tuning's M(s) (|M_d| = {} at z = {z:.4})",
                        want.norm()
                    ),
                });
            }
        }
        Ok(Self {
            tuning: d.tuning,
            kr: d.kr,
            m,
            window,
            ym0: 0.0,
            torque_limit_nm: d.torque_limit_nm,
            dt_s: d.dt_s,
            last: [0.0; 7],
        })
    }

    /// The tuning.
    #[must_use]
    pub fn tuning(&self) -> &BaselineTuning {
        &self.tuning
    }

    /// The torque limit (N·m), if any.
    #[must_use]
    pub fn torque_limit_nm(&self) -> Option<f64> {
        self.torque_limit_nm
    }
}

/// `value` agrees with the `derived` one to 1e-9 relative.
fn agrees(name: &str, value: f64, derived: f64, what: &str) -> Result<()> {
    if (value - derived).abs() <= 1e-9 * derived.abs() {
        Ok(())
    } else {
        Err(crate::Error::InvalidParameter {
            name: name.into(),
            value,
            allowed: format!("{derived} ({what})"),
        })
    }
}

impl RealTimeController for DiscreteBaseline {
    fn step(&mut self, r: f64, y: f64) -> f64 {
        let kv = self.tuning.kv;
        let ym0 = self.ym0;
        let ym0_delayed = ym0 - kv * self.window.value();
        let e = y - ym0_delayed;
        let ur = self.kr * (r - ym0 - e);
        let m_out = self.m.output(e);
        let u_pre = ur - m_out;
        let u = saturate(u_pre, self.torque_limit_nm);
        let ur_eff = ur + (u - u_pre);
        self.m.advance(e);
        self.ym0 += kv * self.dt_s * ur_eff;
        self.window.push(ur_eff);
        self.last = [ym0, ym0_delayed, e, ur_eff, m_out, u_pre, u];
        u
    }

    fn reset(&mut self) {
        self.m.reset();
        self.window.reset();
        self.ym0 = 0.0;
        self.last = [0.0; 7];
    }

    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    fn signal_names(&self) -> &'static [&'static str] {
        &BASELINE_SIGNALS
    }

    fn signals(&self, out: &mut [f64]) {
        copy_signals(&self.last, out);
    }
}
