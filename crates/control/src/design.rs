//! The paper's design: Q(s), C0(s), C1(s), T0(s) and the prefilter H(s).
//!
//! ```text
//! DesignParams (a, e, f, ωd, K̂, T̂d, R̂0, ε, prefilter)
//!   │ validate
//!   ▼
//! interpolation (10)–(11): Q(0) = a(1 + aT̂d),  Q(jωd) = (jωd + a − a e^{-jωdT̂d})(jωd + a)/(jωd e^{-jωdT̂d})
//!   │ real 3×3 linear system in (b, c, d) of Q(s) = (bs² + cs + d)/(s² + es + f)      (12)
//!   ▼
//! C0(s) = (a(s+a)(s²+es+f) + s(bs²+cs+d)) / ((s+a)(s²+es+f) − (bs²+cs+d))          (13)
//!   │
//!   ├─ C1(s) = R̂ε⁻¹(s)/K̂ · C0 / (1 + C0 (1 − e^{-T̂d s})/s)                          (2)
//!   ├─ T0(s) = N_T(s) / ((s²+es+f)(s+a)²) · e^{-T̂d s},  N_T = a(s+a)(s²+es+f) + s(bs²+cs+d)  (14)–(15)
//!   └─ H(s) = 1/(1 + τs), τ = 1/|fastest negative real zero of N_T| (auto) or given        (16)
//!        (auto without a negative real zero of N_T: H = 1, see [`PrefilterRule`])
//! ```
//!
//! **Every design the mathematics allows.** The interpolation system (10)–(11) in
//! `(b, c, d)` has determinant `−ωd³`, so it has a unique solution for every `ωd > 0`, every
//! `T̂d > 0` and every `a, e, f > 0`: [`SmithDesign::new`] refuses only parameters outside
//! their domain (non-positive or non-finite, `ε ≥ 1/ω_max(R̂0)`, invalid `R̂0`) and never a
//! valid one. The automatic prefilter always exists ([`PrefilterRule`]). The documented
//! ranges over which this is tested (with a plant mismatch, the discrete controller and the
//! exact-delay analysis) are [`A_RANGE`], [`E_RANGE`], [`F_RANGE`],
//! [`DISTURBANCE_FREQ_RANGE_RAD_S`], [`GAIN_HAT_RANGE`], [`DELAY_HAT_RANGE_S`],
//! [`PLANT_GAIN_RATIO_RANGE`] and [`PLANT_DELAY_RATIO_RANGE`]; outside them the design is
//! still produced, they only bound what the coverage test draws.
//!
//! `R̂ε⁻¹(s) = R̂0⁻¹(s)/(1 + εs)²`. With `r0_hat = None` the flexible modes are ignored and
//! `R̂ε⁻¹ = 1`. With `ε = 0` and a model `R̂0` the inverse is exact but **improper**: that is
//! what the paper's nominal analysis uses (`R0 R̂ε⁻¹ = 1`), and it is fine for frequency-domain
//! analysis; a real-time controller needs `ε > 0` whenever `R̂0 ≠ 1`.

use nalgebra::{Matrix3, Vector3};
use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::plant_model::{FlexMode, PlantModel, PolePair};
use crate::poly::Poly;
use crate::quasi::{DelayTf, QuasiPoly};
use crate::tf::Tf;

/// Default pole `a` of the coprime factorisation (closed-loop double pole at `−a`; paper: 1).
pub const DEFAULT_A: f64 = 1.0;
/// Default `e` of the closed-loop pair `s² + es + f` (paper: 2).
pub const DEFAULT_E: f64 = 2.0;
/// Default `f` of the closed-loop pair `s² + es + f` (paper: 2).
pub const DEFAULT_F: f64 = 2.0;
/// Default frequency ωd of the periodic disturbance to reject (rad/s; paper: 1.5).
pub const DEFAULT_DISTURBANCE_FREQ_RAD_S: f64 = 1.5;
/// Default roll-off ε of the approximate inverse `R̂ε⁻¹` for a real-time controller (s).
///
/// The paper's analysis takes ε → 0 ([`DesignParams::paper`] uses ε = 0, the exact and
/// improper inverse); a discrete controller needs ε > 0 whenever `R̂0 ≠ 1`. 1e-4 s puts the
/// roll-off corner at 1/ε = 10⁴ rad/s, 80 times the paper's fastest mode (125 rad/s).
pub const DEFAULT_EPSILON_S: f64 = 1e-4;

/// The controller's model `R̂0` of the flexible part: motor pair and flexible modes, in the
/// form of [`PlantModel`] (same validation rules).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct R0Hat {
    /// Estimated motor/drive pole pair (ω0, ζ0).
    pub motor: PolePair,
    /// Estimated flexible modes, in increasing frequency.
    pub modes: Vec<FlexMode>,
}

impl R0Hat {
    /// The `R0` of a plant model.
    #[must_use]
    pub fn from_model(model: &PlantModel) -> Self {
        Self {
            motor: model.motor,
            modes: model.modes.clone(),
        }
    }

    fn as_model(&self) -> PlantModel {
        PlantModel {
            gain: 1.0,
            delay_s: 0.0,
            motor: self.motor,
            modes: self.modes.clone(),
        }
    }

    /// Checks the rules of [`PlantModel::validate`] (interlaced modes, the drive pair anywhere,
    /// dampings > 0).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field (prefixed `r0_hat.`).
    pub fn validate(&self) -> Result<()> {
        self.as_model().validate().map_err(|e| match e {
            Error::InvalidParameter {
                name,
                value,
                allowed,
            } => Error::InvalidParameter {
                name: format!("r0_hat.{name}"),
                value,
                allowed,
            },
            other => other,
        })
    }

    /// `R̂0(s)` as a rational transfer function (unit DC gain).
    #[must_use]
    pub fn tf(&self) -> Tf {
        self.as_model().r0()
    }

    /// The highest frequency of `R̂0` (rad/s).
    #[must_use]
    pub fn max_freq_rad_s(&self) -> f64 {
        self.as_model().max_freq_rad_s()
    }
}

/// Documented range of `a` (closed-loop double pole at `−a`; paper: 1).
pub const A_RANGE: [f64; 2] = [0.1, 5.0];
/// Documented range of `e` of the closed-loop pair `s² + es + f` (paper: 2).
pub const E_RANGE: [f64; 2] = [0.2, 10.0];
/// Documented range of `f` of the closed-loop pair `s² + es + f` (paper: 2).
pub const F_RANGE: [f64; 2] = [0.05, 25.0];
/// Documented range of the rejected disturbance frequency `ωd` (rad/s; paper: 1.5). The
/// discrete controller additionally needs `ωd < π/dt` (the Nyquist frequency).
pub const DISTURBANCE_FREQ_RANGE_RAD_S: [f64; 2] = [0.05, 20.0];
/// Documented range of the model gain `K̂` (paper: 20).
pub const GAIN_HAT_RANGE: [f64; 2] = [1.0, 100.0];
/// Documented range of the model delay `T̂d` (s; paper: 0.2). The discrete controller and
/// the linear simulator take it as a whole number of samples of `dt`.
pub const DELAY_HAT_RANGE_S: [f64; 2] = [0.01, 2.0];
/// Documented range of the plant mismatch `K/K̂` used in the analysis (paper, Fig. 7: 0.05–3).
pub const PLANT_GAIN_RATIO_RANGE: [f64; 2] = [0.5, 2.0];
/// Documented range of the plant mismatch `Td/T̂d` used in the analysis (paper, Fig. 11: 1.25).
pub const PLANT_DELAY_RATIO_RANGE: [f64; 2] = [0.5, 2.0];

/// The two-degree-of-freedom prefilter `H(s)` of eq. (16).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Prefilter {
    /// `H = 1`.
    None,
    /// `H = 1/(1 + τs)` with `τ = 1/|z|`, `z` the fastest negative real zero of `N_T`; when
    /// `N_T` has none, `H = 1` (see [`PrefilterRule::UnityNoNegativeRealZero`]).
    #[default]
    Auto,
    /// `H = 1/(1 + τs)` with the given time constant.
    TimeConstant {
        /// τ (s, > 0).
        tau_s: f64,
    },
}

/// Serde format: the string `"auto"`, the string `"none"`, or a number = `τ` in seconds.
#[cfg(feature = "serde")]
impl serde::Serialize for Prefilter {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match *self {
            Self::None => s.serialize_str("none"),
            Self::Auto => s.serialize_str("auto"),
            Self::TimeConstant { tau_s } => s.serialize_f64(tau_s),
        }
    }
}

/// Accepts `"auto"`, `"none"` or a number (`τ` in seconds; its range is checked by
/// [`DesignParams::validate`], not here).
#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Prefilter {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        use serde::de::{self, Visitor};
        struct V;
        impl Visitor<'_> for V {
            type Value = Prefilter;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("\"auto\", \"none\" or a time constant tau_s > 0 (a number)")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Prefilter, E> {
                match v {
                    "auto" => Ok(Prefilter::Auto),
                    "none" => Ok(Prefilter::None),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> std::result::Result<Prefilter, E> {
                Ok(Prefilter::TimeConstant { tau_s: v })
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> std::result::Result<Prefilter, E> {
                Ok(Prefilter::TimeConstant { tau_s: v as f64 })
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> std::result::Result<Prefilter, E> {
                Ok(Prefilter::TimeConstant { tau_s: v as f64 })
            }
        }
        d.deserialize_any(V)
    }
}

/// How the prefilter `H(s)` of a design was chosen (reported as `prefilter.rule`).
///
/// [`Self::as_str`] gives the snake_case name used in JSON output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PrefilterRule {
    /// [`Prefilter::None`] was requested: `H = 1`.
    Unity,
    /// [`Prefilter::TimeConstant`] was requested: `H = 1/(1 + τs)` with the given τ.
    GivenTimeConstant,
    /// [`Prefilter::Auto`]: `H = 1/(1 + τs)` cancels the fastest negative real zero of `N_T`
    /// (the paper's choice, eq. 16).
    CancelFastestNegativeRealZero,
    /// [`Prefilter::Auto`] fallback: `N_T` has no negative real zero (its real zero is in the
    /// right half-plane and the other two form a complex pair), so there is no real zero a
    /// first-order `H` can cancel, and cancelling a complex pair is what the paper warns
    /// against (its location is very sensitive to the plant parameters). `H = 1`: the
    /// set-point response is `T0` itself, which keeps `H(0) = 1` and changes nothing in the
    /// feedback loop.
    UnityNoNegativeRealZero,
}

impl PrefilterRule {
    /// Every rule, in declaration order.
    pub const ALL: [Self; 4] = [
        Self::Unity,
        Self::GivenTimeConstant,
        Self::CancelFastestNegativeRealZero,
        Self::UnityNoNegativeRealZero,
    ];

    /// The snake_case name (`unity`, `given_time_constant`,
    /// `cancel_fastest_negative_real_zero`, `unity_no_negative_real_zero`).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Unity => "unity",
            Self::GivenTimeConstant => "given_time_constant",
            Self::CancelFastestNegativeRealZero => "cancel_fastest_negative_real_zero",
            Self::UnityNoNegativeRealZero => "unity_no_negative_real_zero",
        }
    }

    /// The reason for the choice, in words.
    #[must_use]
    pub fn reason(self) -> &'static str {
        match self {
            Self::Unity => "no prefilter requested (H = 1)",
            Self::GivenTimeConstant => "time constant given (H = 1/(1 + τs))",
            Self::CancelFastestNegativeRealZero => {
                "automatic: H = 1/(1 + τs) cancels the fastest negative real zero of N_T"
            }
            Self::UnityNoNegativeRealZero => {
                "automatic: N_T has no negative real zero to cancel, so H = 1 \
                 (a complex zero pair is not cancelled: it is too sensitive to the model)"
            }
        }
    }
}

impl std::fmt::Display for PrefilterRule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Inputs of the design (the paper's notation in brackets).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DesignParams {
    /// Pole of the coprime factorisation of `1/s`, closed-loop double pole at `−a` (`a`, > 0;
    /// paper: 1).
    pub a: f64,
    /// Closed-loop pair `s² + es + f`: `e` (> 0; paper: 2).
    pub e: f64,
    /// Closed-loop pair `s² + es + f`: `f` (> 0; paper: 2).
    pub f: f64,
    /// Frequency of the periodic disturbance to reject (`ωd`, rad/s, > 0; paper: 1.5).
    pub disturbance_freq_rad_s: f64,
    /// Model gain (`K̂`, > 0; paper: 20).
    pub gain_hat: f64,
    /// Model delay (`T̂d`, s, > 0; paper: 0.2).
    pub delay_hat_s: f64,
    /// Model of the flexible part (`R̂0`); `None` ignores the flexible modes (`R̂ε = 1`).
    pub r0_hat: Option<R0Hat>,
    /// Roll-off time constant of the approximate inverse (`ε`, s, `0 ≤ ε < 1/ω_max(R̂0)`;
    /// paper: → 0). `0` gives the exact, improper inverse (analysis only).
    pub epsilon_s: f64,
    /// Prefilter choice (default: [`Prefilter::Auto`]).
    pub prefilter: Prefilter,
}

impl DesignParams {
    /// The paper's design: a = 1, e = 2, f = 2, ωd = 1.5 rad/s, K̂ = 20, T̂d = 0.2 s,
    /// `R̂0` = the paper's `R0` (eq. 18), ε = 0, automatic prefilter.
    #[must_use]
    pub fn paper() -> Self {
        Self::for_plant(&PlantModel::paper())
    }

    /// The paper's free parameters ([`DEFAULT_A`] = 1, [`DEFAULT_E`] = 2, [`DEFAULT_F`] = 2,
    /// [`DEFAULT_DISTURBANCE_FREQ_RAD_S`] = 1.5 rad/s, ε = 0, automatic prefilter) with `K̂`,
    /// `T̂d` and `R̂0` taken from `model`. For a real-time controller use
    /// [`DesignParams::realtime_for_plant`] (ε = [`DEFAULT_EPSILON_S`]).
    #[must_use]
    pub fn for_plant(model: &PlantModel) -> Self {
        Self {
            a: DEFAULT_A,
            e: DEFAULT_E,
            f: DEFAULT_F,
            disturbance_freq_rad_s: DEFAULT_DISTURBANCE_FREQ_RAD_S,
            gain_hat: model.gain,
            delay_hat_s: model.delay_s,
            r0_hat: Some(R0Hat::from_model(model)),
            epsilon_s: 0.0,
            prefilter: Prefilter::Auto,
        }
    }

    /// [`DesignParams::for_plant`] with ε = [`DEFAULT_EPSILON_S`]: the default design of a
    /// discrete (real-time) controller, whose approximate inverse must be proper.
    #[must_use]
    pub fn realtime_for_plant(model: &PlantModel) -> Self {
        Self {
            epsilon_s: DEFAULT_EPSILON_S,
            ..Self::for_plant(model)
        }
    }

    /// Checks every parameter against its allowed range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("a", self.a)?;
        check_positive("e", self.e)?;
        check_positive("f", self.f)?;
        check_positive("disturbance_freq_rad_s", self.disturbance_freq_rad_s)?;
        check_positive("gain_hat", self.gain_hat)?;
        check_positive("delay_hat_s", self.delay_hat_s)?;
        check_non_negative("epsilon_s", self.epsilon_s)?;
        if let Some(r0) = &self.r0_hat {
            r0.validate()?;
            let w_max = r0.max_freq_rad_s();
            if self.epsilon_s >= 1.0 / w_max {
                return Err(Error::invalid(
                    "epsilon_s",
                    self.epsilon_s,
                    format!("in [0, {}) (below 1/ω_max of r0_hat)", 1.0 / w_max),
                ));
            }
        }
        if let Prefilter::TimeConstant { tau_s } = self.prefilter {
            check_positive("prefilter.tau_s", tau_s)?;
        }
        Ok(())
    }
}

impl Default for DesignParams {
    fn default() -> Self {
        Self::paper()
    }
}

/// What [`SmithDesign::summary`] reports: the free parameters and `b, c, d, τ` of eq. (12)
/// and (16), under the keys of the design JSON.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DesignSummary {
    /// `a`.
    pub a: f64,
    /// `e`.
    pub e: f64,
    /// `f`.
    pub f: f64,
    /// `ωd` (rad/s).
    pub disturbance_freq_rad_s: f64,
    /// `ε` (s).
    pub epsilon_s: f64,
    /// `b` of `Q(s)`.
    pub b: f64,
    /// `c` of `Q(s)`.
    pub c: f64,
    /// `d` of `Q(s)`.
    pub d: f64,
    /// Prefilter time constant τ (s; `None`: `H = 1`).
    pub prefilter_tau_s: Option<f64>,
}

/// The designed controller: `Q`, `C0`, `C1`, `T0`, `H` of the paper.
#[derive(Debug, Clone, PartialEq)]
pub struct SmithDesign {
    params: DesignParams,
    b: f64,
    c: f64,
    d: f64,
    q: Tf,
    c0: Tf,
    r_eps_inv: Tf,
    prefilter_tau_s: Option<f64>,
    prefilter_rule: PrefilterRule,
}

impl SmithDesign {
    /// Solves the interpolation conditions (10)–(11) and builds the controller.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for parameters out of range (see [`DesignParams::validate`]),
    /// [`Error::Singular`] when the interpolation system is numerically singular (its
    /// determinant is `−ωd³`, so never for a valid `ωd`), [`Error::Numerical`] when its
    /// solution overflows. [`Prefilter::Auto`] never fails: without a negative real zero of
    /// `N_T` it falls back to `H = 1` ([`PrefilterRule::UnityNoNegativeRealZero`]).
    pub fn new(params: &DesignParams) -> Result<Self> {
        params.validate()?;
        let (a, e, f) = (params.a, params.e, params.f);
        let w = params.disturbance_freq_rad_s;
        let t = params.delay_hat_s;

        // (10): Q(0) = d/f = a(1 + aT̂d).
        let q0 = a * (1.0 + a * t);
        // (11): Q(jωd).
        let jw = Complex64::new(0.0, w);
        let delay = (-jw * t).exp();
        let q_jw = (jw + a - a * delay) * (jw + a) / (jw * delay);
        // b(jω)² + c(jω) + d = Q(jω)(f − ω² + jeω): real and imaginary parts.
        let rhs = q_jw * Complex64::new(f - w * w, e * w);
        let m = Matrix3::new(0.0, 0.0, 1.0, -w * w, 0.0, 1.0, 0.0, w, 0.0);
        let v = Vector3::new(q0 * f, rhs.re, rhs.im);
        let scale = m.abs().max();
        let lu = m.lu();
        let det = lu.determinant();
        if !det.is_finite() || det.abs() <= 1e-12 * scale.powi(3) {
            return Err(Error::Singular {
                what: format!("interpolation conditions (10)-(11) at ωd = {w} rad/s"),
            });
        }
        let x = lu.solve(&v).ok_or_else(|| Error::Singular {
            what: format!("interpolation conditions (10)-(11) at ωd = {w} rad/s"),
        })?;
        let (b, c, d) = (x[0], x[1], x[2]);
        if !(b.is_finite() && c.is_finite() && d.is_finite()) {
            return Err(Error::Numerical {
                what: "interpolation solution is not finite".into(),
            });
        }

        let nq = Poly::new(vec![d, c, b]);
        let dq = Poly::new(vec![f, e, 1.0]);
        let q = Tf {
            num: nq.clone(),
            den: dq.clone(),
        };
        let s_plus_a = Poly::new(vec![a, 1.0]);
        let c0_num = &(&s_plus_a * &dq).scale(a) + &(&Poly::s() * &nq);
        let c0_den = &(&s_plus_a * &dq) - &nq;
        let c0 = Tf::new(c0_num, c0_den)?;

        let r_eps_inv = match &params.r0_hat {
            None => Tf::constant(1.0),
            Some(r0) => {
                let r = r0.tf();
                let roll_off = Poly::new(vec![1.0, params.epsilon_s]).powi(2);
                Tf::new(r.den, &r.num * &roll_off)?
            }
        };

        let mut design = Self {
            params: params.clone(),
            b,
            c,
            d,
            q,
            c0,
            r_eps_inv,
            prefilter_tau_s: None,
            prefilter_rule: PrefilterRule::Unity,
        };
        (design.prefilter_tau_s, design.prefilter_rule) = match params.prefilter {
            Prefilter::None => (None, PrefilterRule::Unity),
            Prefilter::TimeConstant { tau_s } => (Some(tau_s), PrefilterRule::GivenTimeConstant),
            Prefilter::Auto => match design.negative_real_zeros()?.first() {
                Some(z) => (
                    Some(1.0 / z.abs()),
                    PrefilterRule::CancelFastestNegativeRealZero,
                ),
                None => (None, PrefilterRule::UnityNoNegativeRealZero),
            },
        };
        Ok(design)
    }

    /// The paper's design ([`DesignParams::paper`]).
    ///
    /// # Errors
    /// Never for the paper's parameters; kept fallible like [`Self::new`].
    pub fn paper() -> Result<Self> {
        Self::new(&DesignParams::paper())
    }

    /// The fastest (largest magnitude) negative real zero of `N_T`.
    ///
    /// # Errors
    /// [`Error::Infeasible`] when `N_T` has no negative real zero.
    /// (The automatic prefilter then falls back to `H = 1`, see [`PrefilterRule`].)
    pub fn fastest_negative_real_zero(&self) -> Result<f64> {
        self.negative_real_zeros()?
            .first()
            .copied()
            .ok_or_else(|| Error::Infeasible {
                reason: "N_T(s) has no negative real zero (its real zero is in the right \
                         half-plane)"
                    .into(),
            })
    }

    /// The negative real zeros of `N_T`, fastest (most negative) first.
    ///
    /// # Errors
    /// Root-finding failures.
    pub fn negative_real_zeros(&self) -> Result<Vec<f64>> {
        let mut zeros: Vec<f64> = self
            .n_t()
            .roots()?
            .into_iter()
            .filter(|z| z.re < 0.0 && z.im.abs() <= 1e-9 * z.norm())
            .map(|z| z.re)
            .collect();
        zeros.sort_by(f64::total_cmp);
        Ok(zeros)
    }

    /// How the prefilter was chosen.
    #[must_use]
    pub fn prefilter_rule(&self) -> PrefilterRule {
        self.prefilter_rule
    }

    /// The parameters the design was built from.
    #[must_use]
    pub fn params(&self) -> &DesignParams {
        &self.params
    }

    /// The free parameters and the designed numbers (the proposed controller's `design`
    /// object of the runner's design JSON, without its `kind` tag).
    #[must_use]
    pub fn summary(&self) -> DesignSummary {
        DesignSummary {
            a: self.params.a,
            e: self.params.e,
            f: self.params.f,
            disturbance_freq_rad_s: self.params.disturbance_freq_rad_s,
            epsilon_s: self.params.epsilon_s,
            b: self.b,
            c: self.c,
            d: self.d,
            prefilter_tau_s: self.prefilter_tau_s,
        }
    }

    /// `b` of `Q(s)` (coefficient of `s²` in its numerator).
    #[must_use]
    pub fn b(&self) -> f64 {
        self.b
    }

    /// `c` of `Q(s)` (coefficient of `s`).
    #[must_use]
    pub fn c(&self) -> f64 {
        self.c
    }

    /// `d` of `Q(s)` (constant coefficient).
    #[must_use]
    pub fn d(&self) -> f64 {
        self.d
    }

    /// Model gain `K̂`.
    #[must_use]
    pub fn gain_hat(&self) -> f64 {
        self.params.gain_hat
    }

    /// Model delay `T̂d` (s): the window of the predictor FIR `(1 − e^{-T̂d s})/s`.
    #[must_use]
    pub fn delay_hat_s(&self) -> f64 {
        self.params.delay_hat_s
    }

    /// Rejected disturbance frequency `ωd` (rad/s).
    #[must_use]
    pub fn disturbance_freq_rad_s(&self) -> f64 {
        self.params.disturbance_freq_rad_s
    }

    /// Roll-off `ε` of `R̂ε⁻¹` (s).
    #[must_use]
    pub fn epsilon_s(&self) -> f64 {
        self.params.epsilon_s
    }

    /// `Q(s) = (bs² + cs + d)/(s² + es + f)`, eq. (12).
    #[must_use]
    pub fn q(&self) -> Tf {
        self.q.clone()
    }

    /// `C0(s)`, eq. (13) (third order over third order; `C0(0) = −1/T̂d`).
    #[must_use]
    pub fn c0(&self) -> Tf {
        self.c0.clone()
    }

    /// `R̂ε⁻¹(s) = R̂0⁻¹(s)/(1 + εs)²`; `1` when the flexible modes are ignored.
    ///
    /// With `ε = 0` and a model `R̂0` this is the exact, improper inverse: usable for
    /// analysis, not for a real-time controller (which needs `ε > 0` when `R̂0 ≠ 1`).
    #[must_use]
    pub fn r_eps_inv(&self) -> Tf {
        self.r_eps_inv.clone()
    }

    /// Whether `R̂ε⁻¹` is proper (always true without `R̂0`, or with `ε > 0`).
    #[must_use]
    pub fn is_realisable(&self) -> bool {
        self.r_eps_inv.is_proper()
    }

    /// `N_T(s) = a(s+a)(s²+es+f) + s(bs²+cs+d)`, eq. (15) (equal to the numerator of `C0`).
    #[must_use]
    pub fn n_t(&self) -> Poly {
        self.c0.num.clone()
    }

    /// `(s² + es + f)(s + a)²`: the nominal closed-loop characteristic polynomial.
    #[must_use]
    pub fn closed_loop_poly(&self) -> Poly {
        let p = &self.params;
        &Poly::new(vec![p.f, p.e, 1.0]) * &Poly::new(vec![p.a, 1.0]).powi(2)
    }

    /// `T0(s)` of eq. (14) without its delay: `N_T / ((s²+es+f)(s+a)²)`.
    #[must_use]
    pub fn t0_delay_free(&self) -> Tf {
        Tf {
            num: self.n_t(),
            den: self.closed_loop_poly(),
        }
    }

    /// `T0(s)` of eq. (14) with its delay `e^{-T̂d s}`.
    #[must_use]
    pub fn t0(&self) -> DelayTf {
        let t0 = self.t0_delay_free();
        DelayTf {
            num: delayed(QuasiPoly::from_poly(t0.num), self.params.delay_hat_s),
            den: QuasiPoly::from_poly(t0.den),
        }
    }

    /// The prefilter time constant τ (s) of `H = 1/(1 + τs)`; `None` for `H = 1`.
    #[must_use]
    pub fn prefilter_tau_s(&self) -> Option<f64> {
        self.prefilter_tau_s
    }

    /// The prefilter `H(s)`: `1/(1 + τs)` or `1`.
    #[must_use]
    pub fn prefilter(&self) -> Tf {
        match self.prefilter_tau_s {
            None => Tf::constant(1.0),
            Some(tau) => Tf {
                num: Poly::one(),
                den: Poly::new(vec![1.0, tau]),
            },
        }
    }

    /// The Smith-predictor loop `C0 / (1 + C0 (1 − e^{-T̂d s})/s)` (no gain, no `R̂ε⁻¹`),
    /// formed as `s·N0 / (s·D0 + N0 − N0 e^{-T̂d s})`.
    #[must_use]
    pub fn predictor_loop(&self) -> DelayTf {
        let n0 = &self.c0.num;
        let d0 = &self.c0.den;
        let num = QuasiPoly::from_poly(&Poly::s() * n0);
        let den = &QuasiPoly::from_poly(&(&Poly::s() * d0) + n0)
            - &delayed(QuasiPoly::from_poly(n0.clone()), self.params.delay_hat_s);
        DelayTf { num, den }
    }

    /// The feedback controller `C1(s) = R̂ε⁻¹(s)/K̂ · C0/(1 + C0 (1 − e^{-T̂d s})/s)`, eq. (2):
    /// `s·N0·Nr / (K̂·Dr·(s·D0 + N0 − N0 e^{-T̂d s}))` with `R̂ε⁻¹ = Nr/Dr`. It has poles at
    /// `0` and `±jωd` (zeros of the denominator quasi-polynomial).
    #[must_use]
    pub fn c1(&self) -> DelayTf {
        let inner = self.predictor_loop();
        DelayTf {
            num: inner.num.mul_poly(&self.r_eps_inv.num),
            den: inner
                .den
                .mul_poly(&self.r_eps_inv.den.scale(self.params.gain_hat)),
        }
    }
}

/// `q · e^{-τ s}` for a delay already validated as finite and `≥ 0`.
fn delayed(q: QuasiPoly, delay_s: f64) -> QuasiPoly {
    q.delay_by(delay_s).unwrap_or(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_coefficients() {
        let d = SmithDesign::paper().expect("paper design");
        assert!((d.b() - 3.87892).abs() < 1e-4 * 3.87892, "b = {}", d.b());
        assert!((d.c() - 0.98651).abs() < 1e-4 * 0.98651, "c = {}", d.c());
        assert!((d.d() - 2.4).abs() < 1e-12, "d = {}", d.d());
    }

    #[test]
    fn c0_matches_eq_13() {
        let d = SmithDesign::paper().expect("paper design");
        let p = d.params();
        let (a, e, f) = (p.a, p.e, p.f);
        let (l1, l2, l3) = (e + a, f + a * e, a * f);
        let num = Poly::new(vec![a * l3, l2 * a + d.d(), l1 * a + d.c(), a + d.b()]);
        let den = Poly::new(vec![l3 - d.d(), l2 - d.c(), l1 - d.b(), 1.0]);
        let c0 = d.c0();
        for (x, y) in c0.num.coeffs().iter().zip(num.coeffs()) {
            assert!((x - y).abs() < 1e-12);
        }
        for (x, y) in c0.den.coeffs().iter().zip(den.coeffs()) {
            assert!((x - y).abs() < 1e-12);
        }
    }

    #[test]
    fn c1_has_integral_and_disturbance_poles() {
        let d = SmithDesign::paper().expect("paper design");
        let c1 = d.c1();
        let wd = d.disturbance_freq_rad_s();
        assert!(c1.den.freq_response(wd).norm() < 1e-9 * c1.num.freq_response(wd).norm());
        // Near s = 0 the denominator vanishes to second order, the numerator to first.
        let g = c1.freq_response(1e-5).norm();
        assert!(g > 1e3, "|C1(j·1e-5)| = {g}");
    }
}
