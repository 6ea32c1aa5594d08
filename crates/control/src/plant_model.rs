//! The plant model of the paper's eq. (1): `P0(s) = K/s · R0(s) · e^{-Td s}`.
//!
//! ```text
//! R0(s) = ω0² / (s² + 2ζ0ω0 s + ω0²) · Π_k [(s/ω̃k)² + 2ζ̃k s/ω̃k + 1] / [(s/ωk)² + 2ζk s/ωk + 1]
//! ```
//! The first pole pair `(ω0, ζ0)` is the motor/drive; each [`FlexMode`] is an
//! anti-resonance/resonance pair of the flexible arm. This is the common currency of the
//! workspace: the plant crate returns its nominal model in this form, identification returns
//! its estimate in this form, and the design takes it as `K̂, T̂d, R̂0`.

use num_complex::Complex64;

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::poly::Poly;
use crate::tf::Tf;

/// A second-order factor `s² + 2ζωs + ω²` (normalised to unit DC gain in `R0`).
///
/// `ζ < 1`: a complex-conjugate pair. `ζ ≥ 1`: an over-damped factor, two real roots
/// `−ω(ζ ± √(ζ²−1))` with product `ω²` (ω is then their geometric mean, not a frequency
/// at which anything rings); [`Self::real_roots`] gives them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PolePair {
    /// Natural frequency ω (rad/s).
    pub freq_rad_s: f64,
    /// Damping ratio ζ (dimensionless).
    pub damping: f64,
}

impl PolePair {
    /// Whether the factor has two real roots (`ζ ≥ 1`).
    #[must_use]
    pub fn is_overdamped(&self) -> bool {
        self.damping >= 1.0
    }

    /// The two real roots `−ω(ζ ± √(ζ²−1))` (rad/s, slowest first) of an over-damped
    /// factor; `None` for `ζ < 1`.
    #[must_use]
    pub fn real_roots(&self) -> Option<(f64, f64)> {
        if !self.is_overdamped() {
            return None;
        }
        let r = (self.damping * self.damping - 1.0).sqrt();
        let fast = -self.freq_rad_s * (self.damping + r);
        // Product of the roots is ω²: the slow one without cancellation.
        Some((self.freq_rad_s * self.freq_rad_s / fast, fast))
    }

    /// The factor built from two real roots `r1, r2 < 0` (rad/s): `ω = √(r1 r2)`,
    /// `ζ = −(r1 + r2)/(2ω) ≥ 1`.
    #[must_use]
    pub fn from_real_roots(r1: f64, r2: f64) -> Self {
        let w = (r1 * r2).sqrt();
        Self {
            freq_rad_s: w,
            damping: -(r1 + r2) / (2.0 * w),
        }
    }
}

/// One flexible mode: an anti-resonance (zero pair) below a resonance (pole pair).
///
/// Either factor may be over-damped (damping `≥ 1`, see [`PolePair`]): a real pole/zero pair
/// of a heavily damped high mode of a chain.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FlexMode {
    /// Anti-resonance frequency ω̃ (rad/s).
    pub antiresonance_rad_s: f64,
    /// Anti-resonance damping ζ̃.
    pub antiresonance_damping: f64,
    /// Resonance frequency ω (rad/s).
    pub resonance_rad_s: f64,
    /// Resonance damping ζ.
    pub resonance_damping: f64,
}

impl FlexMode {
    /// The anti-resonance factor `(ω̃, ζ̃)`.
    #[must_use]
    pub fn antiresonance(&self) -> PolePair {
        PolePair {
            freq_rad_s: self.antiresonance_rad_s,
            damping: self.antiresonance_damping,
        }
    }

    /// The resonance factor `(ω, ζ)`.
    #[must_use]
    pub fn resonance(&self) -> PolePair {
        PolePair {
            freq_rad_s: self.resonance_rad_s,
            damping: self.resonance_damping,
        }
    }

    /// Whether either factor is over-damped (a real pole or zero pair, damping `≥ 1`).
    #[must_use]
    pub fn is_overdamped(&self) -> bool {
        self.antiresonance().is_overdamped() || self.resonance().is_overdamped()
    }
}

/// `K/s · R0(s) · e^{-Td s}`: gain, total delay, drive pair and flexible modes.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantModel {
    /// Integrator gain K (rad/s² per N·m, i.e. 1/inertia times any scaling).
    pub gain: f64,
    /// Total input–output delay Td (s).
    pub delay_s: f64,
    /// The drive pole pair (ω0, ζ0): actuator dynamics, anywhere relative to the modes.
    pub motor: PolePair,
    /// Flexible modes, in increasing frequency (interlacing, see [`Self::validate`]).
    pub modes: Vec<FlexMode>,
}

/// One line for messages: `K = 30.97, Td = 0.02496 s, drive ω0 = 39.91 rad/s ζ0 = 0.3008;
/// mode 1: zeros ω̃ = 48.82 rad/s ζ̃ = 0.02134, poles ω = 87.01 rad/s ζ = 0.03751; …`
/// (4 significant digits).
impl std::fmt::Display for PlantModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let decimals = |v: f64| {
            if v == 0.0 || !v.is_finite() {
                0
            } else {
                (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize
            }
        };
        let g = |v: f64| {
            let p = decimals(v);
            let s = format!("{v:.p$}");
            // Rounding may carry into the next decade (99.996 → 100.00): count again.
            match s.parse::<f64>().map(decimals) {
                Ok(q) if q < p => format!("{v:.q$}"),
                _ => s,
            }
        };
        write!(
            f,
            "K = {}, Td = {} s, drive ω0 = {} rad/s ζ0 = {}",
            g(self.gain),
            g(self.delay_s),
            g(self.motor.freq_rad_s),
            g(self.motor.damping)
        )?;
        for (k, m) in self.modes.iter().enumerate() {
            write!(
                f,
                "; mode {}: zeros ω̃ = {} rad/s ζ̃ = {}, poles ω = {} rad/s ζ = {}",
                k + 1,
                g(m.antiresonance_rad_s),
                g(m.antiresonance_damping),
                g(m.resonance_rad_s),
                g(m.resonance_damping)
            )?;
        }
        Ok(())
    }
}

impl PlantModel {
    /// The paper's plant, eqs. (17)–(18): K = 20, Td = 0.2 s, ω0 = 95, ζ0 = 0.15,
    /// ω̃1 = 115, ζ̃1 = 0.22, ω1 = 125, ζ1 = 0.06.
    #[must_use]
    pub fn paper() -> Self {
        Self {
            gain: 20.0,
            delay_s: 0.2,
            motor: PolePair {
                freq_rad_s: 95.0,
                damping: 0.15,
            },
            modes: vec![FlexMode {
                antiresonance_rad_s: 115.0,
                antiresonance_damping: 0.22,
                resonance_rad_s: 125.0,
                resonance_damping: 0.06,
            }],
        }
    }

    /// Checks what physics and the design need, not the paper's ordering:
    ///
    /// * `K > 0`, `Td ≥ 0`;
    /// * every frequency finite and `> 0`, every damping finite and `> 0`; a damping `≥ 1`
    ///   is an over-damped factor `s² + 2ζωs + ω²` with two real roots `−ω(ζ ± √(ζ²−1))`
    ///   (see [`PolePair::is_overdamped`]);
    /// * the flexible modes interlace, as for any torque-in, hub-rate-out (collocated) chain:
    ///   `ω̃1 < ω1 < ω̃2 < ω2 < …` (each mode's anti-resonance below its resonance, and each
    ///   mode above the previous one);
    /// * the drive pair `(ω0, ζ0)` is actuator dynamics and may lie anywhere: below, between
    ///   or above the modes.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("gain", self.gain)?;
        check_non_negative("delay_s", self.delay_s)?;
        check_positive("motor.freq_rad_s", self.motor.freq_rad_s)?;
        check_damping("motor.damping", self.motor.damping)?;
        let mut previous: Option<f64> = None;
        for (k, m) in self.modes.iter().enumerate() {
            let name = |field: &str| format!("modes[{k}].{field}");
            check_positive(&name("antiresonance_rad_s"), m.antiresonance_rad_s)?;
            if let Some(prev) = previous
                && m.antiresonance_rad_s <= prev
            {
                return Err(Error::invalid(
                    name("antiresonance_rad_s"),
                    m.antiresonance_rad_s,
                    format!(
                        "> modes[{}].resonance_rad_s = {prev} (anti-resonances and resonances interlace)",
                        k - 1
                    ),
                ));
            }
            if !(m.resonance_rad_s.is_finite() && m.resonance_rad_s > m.antiresonance_rad_s) {
                return Err(Error::invalid(
                    name("resonance_rad_s"),
                    m.resonance_rad_s,
                    format!(
                        "> modes[{k}].antiresonance_rad_s = {} (a collocated anti-resonance lies below its resonance)",
                        m.antiresonance_rad_s
                    ),
                ));
            }
            check_damping(&name("antiresonance_damping"), m.antiresonance_damping)?;
            check_damping(&name("resonance_damping"), m.resonance_damping)?;
            previous = Some(m.resonance_rad_s);
        }
        Ok(())
    }

    /// `R0(s)` as a rational transfer function (unit DC gain).
    #[must_use]
    pub fn r0(&self) -> Tf {
        let mut num = Poly::one();
        let mut den = Poly::second_order_normalised(self.motor.freq_rad_s, self.motor.damping);
        for m in &self.modes {
            num = &num
                * &Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping);
            den = &den * &Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping);
        }
        Tf { num, den }
    }

    /// `K/s · R0(s)`, the delay-free part.
    #[must_use]
    pub fn delay_free(&self) -> Tf {
        &Tf::integrator().scale(self.gain) * &self.r0()
    }

    /// `R0(jω)`, evaluated factor by factor.
    #[must_use]
    pub fn r0_response(&self, freq_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, freq_rad_s);
        let mut r = Poly::second_order_normalised(self.motor.freq_rad_s, self.motor.damping)
            .eval(s)
            .inv();
        for m in &self.modes {
            r *= Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping)
                .eval(s)
                / Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping).eval(s);
        }
        r
    }

    /// `P0(jω)` with the delay evaluated exactly as `e^{-jωTd}`.
    #[must_use]
    pub fn freq_response(&self, freq_rad_s: f64) -> Complex64 {
        let s = Complex64::new(0.0, freq_rad_s);
        self.gain / s
            * self.r0_response(freq_rad_s)
            * Complex64::from_polar(1.0, -freq_rad_s * self.delay_s)
    }

    /// The highest frequency in `R0` (the last resonance, or ω0 without modes).
    #[must_use]
    pub fn max_freq_rad_s(&self) -> f64 {
        self.modes
            .iter()
            .map(|m| m.resonance_rad_s)
            .fold(self.motor.freq_rad_s, f64::max)
    }

    /// The same model without flexible modes and without the motor pair (`R0 = 1`),
    /// as used when the controller "ignores the flexible modes".
    #[must_use]
    pub fn rigid(&self) -> RigidModel {
        RigidModel {
            gain: self.gain,
            delay_s: self.delay_s,
        }
    }
}

/// `K/s · e^{-Td s}` alone (`R0 = 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidModel {
    /// Integrator gain K.
    pub gain: f64,
    /// Delay Td (s).
    pub delay_s: f64,
}

fn check_damping(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            "finite and > 0 (in (0, 1) for a pair, >= 1 for an over-damped real pair)",
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_keeps_four_significant_digits_when_rounding_carries() {
        let mut m = PlantModel::paper();
        m.gain = 99.996;
        m.delay_s = 0.009_999_96;
        m.motor.freq_rad_s = 9.999_96;
        let text = m.to_string();
        assert!(
            text.starts_with("K = 100.0, Td = 0.01000 s, drive ω0 = 10.00 rad/s ζ0 = 0.1500;"),
            "{text}"
        );
        assert!(
            PlantModel::paper()
                .to_string()
                .starts_with("K = 20.00, Td = 0.2000 s")
        );
    }

    #[test]
    fn the_one_line_form_names_every_parameter_to_four_digits() {
        let mut p = PlantModel::paper();
        p.gain = 30.970800939;
        p.delay_s = 0.024959399;
        assert_eq!(
            p.to_string(),
            "K = 30.97, Td = 0.02496 s, drive ω0 = 95.00 rad/s ζ0 = 0.1500; mode 1: zeros \
             ω̃ = 115.0 rad/s ζ̃ = 0.2200, poles ω = 125.0 rad/s ζ = 0.06000"
        );
    }

    #[test]
    fn paper_model_is_valid_and_has_unit_dc_r0() {
        let p = PlantModel::paper();
        p.validate().expect("paper model is valid");
        assert!((p.r0().dc_gain() - 1.0).abs() < 1e-15);
        assert!((p.r0_response(1e-6) - Complex64::new(1.0, 0.0)).norm() < 1e-6);
        assert_eq!(p.max_freq_rad_s(), 125.0);
    }

    #[test]
    fn factored_and_rational_responses_agree() {
        let p = PlantModel::paper();
        for w in [0.1, 1.0, 10.0, 95.0, 115.0, 125.0, 1000.0] {
            let s = Complex64::new(0.0, w);
            let a = p.r0().eval(s);
            let b = p.r0_response(w);
            assert!((a - b).norm() <= 1e-10 * b.norm(), "ω = {w}");
        }
    }

    #[test]
    fn delay_phase_is_exact() {
        let mut p = PlantModel::paper();
        let w = 7.3;
        let with = p.freq_response(w);
        p.delay_s = 0.0;
        let without = p.freq_response(w);
        let dphi = (with / without).arg();
        assert!((dphi - (-w * 0.2)).abs() < 1e-12);
    }

    #[test]
    fn invalid_models_name_the_field() {
        // Interlacing: the second mode's anti-resonance must lie above the first resonance.
        let mut p = PlantModel::paper();
        p.modes.push(FlexMode {
            antiresonance_rad_s: 120.0,
            antiresonance_damping: 0.1,
            resonance_rad_s: 300.0,
            resonance_damping: 0.1,
        });
        let err = p.validate().expect_err("ω̃2 below ω1");
        assert!(
            err.to_string().contains("modes[1].antiresonance_rad_s"),
            "{err}"
        );
        let mut p = PlantModel::paper();
        p.modes[0].resonance_rad_s = 110.0;
        let err = p.validate().expect_err("ω1 below ω̃1");
        assert!(
            err.to_string().contains("modes[0].resonance_rad_s"),
            "{err}"
        );
        let mut p = PlantModel::paper();
        p.modes[0].resonance_damping = -0.2;
        assert!(p.validate().is_err());
        let mut p = PlantModel::paper();
        p.gain = -1.0;
        assert!(
            p.validate()
                .expect_err("negative")
                .to_string()
                .contains("gain")
        );
    }

    #[test]
    fn drive_pair_may_lie_anywhere() {
        for w0 in [20.0, 95.0, 120.0, 125.0, 500.0] {
            let mut p = PlantModel::paper();
            p.motor.freq_rad_s = w0;
            p.validate().expect("drive pair anywhere");
            assert_eq!(p.max_freq_rad_s(), f64::max(w0, 125.0));
        }
    }

    #[test]
    fn overdamped_factors_have_real_roots() {
        let f = PolePair::from_real_roots(-1136.0, -12529.0);
        assert!(f.is_overdamped());
        let (slow, fast) = f.real_roots().expect("real");
        assert!((slow + 1136.0).abs() < 1e-9 && (fast + 12529.0).abs() < 1e-8);
        let mut p = PlantModel::paper();
        p.modes.push(FlexMode {
            antiresonance_rad_s: 3000.0,
            antiresonance_damping: 1.8,
            resonance_rad_s: 3500.0,
            resonance_damping: 2.1,
        });
        p.validate().expect("over-damped mode");
        assert!(p.modes[1].is_overdamped() && !p.modes[0].is_overdamped());
        let s = Complex64::new(0.0, 800.0);
        assert!((p.r0().eval(s) - p.r0_response(800.0)).norm() < 1e-10);
    }
}

/// The JSON of the domain types is part of the runner's output format (`identify --json`,
/// `design --json`): a failure here means a key changed for every consumer of those files.
#[cfg(all(test, feature = "serde"))]
mod serde_tests {
    use serde_json::json;

    use super::*;
    use crate::design::{DesignParams, Prefilter, SmithDesign};
    use crate::{BaselineTuning, FreqGrid, OpenLoop, analysis};

    #[test]
    fn paper_model_json_has_the_runner_keys() {
        let v = serde_json::to_value(PlantModel::paper()).expect("serialise");
        assert_eq!(
            v,
            json!({
                "gain": 20.0,
                "delay_s": 0.2,
                "motor": {"freq_rad_s": 95.0, "damping": 0.15},
                "modes": [{
                    "antiresonance_rad_s": 115.0,
                    "antiresonance_damping": 0.22,
                    "resonance_rad_s": 125.0,
                    "resonance_damping": 0.06,
                }],
            })
        );
        let back: PlantModel = serde_json::from_value(v).expect("deserialise");
        assert_eq!(back, PlantModel::paper());
    }

    #[test]
    fn prefilter_is_auto_none_or_a_time_constant() {
        assert_eq!(
            serde_json::to_value(Prefilter::Auto).ok(),
            Some(json!("auto"))
        );
        assert_eq!(
            serde_json::to_value(Prefilter::None).ok(),
            Some(json!("none"))
        );
        let tau = Prefilter::TimeConstant { tau_s: 2.5 };
        assert_eq!(serde_json::to_value(tau).ok(), Some(json!(2.5)));
        for p in [Prefilter::Auto, Prefilter::None, tau] {
            let v = serde_json::to_value(p).expect("serialise");
            assert_eq!(serde_json::from_value::<Prefilter>(v).ok(), Some(p));
        }
        assert_eq!(
            serde_json::from_str::<Prefilter>("3").ok(),
            Some(Prefilter::TimeConstant { tau_s: 3.0 })
        );
        assert!(serde_json::from_str::<Prefilter>("\"fast\"").is_err());
    }

    #[test]
    fn design_baseline_and_margins_json_have_the_runner_keys() {
        let params = DesignParams::paper();
        let v = serde_json::to_value(&params).expect("serialise");
        assert_eq!(v["prefilter"], json!("auto"));
        let back: DesignParams = serde_json::from_value(v).expect("deserialise");
        assert_eq!(back, params);

        let design = SmithDesign::new(&params).expect("design");
        let v = serde_json::to_value(design.summary()).expect("serialise");
        let mut keys: Vec<&str> = v
            .as_object()
            .map(|o| o.keys().map(String::as_str).collect())
            .unwrap_or_default();
        keys.sort_unstable();
        let mut want = [
            "a",
            "e",
            "f",
            "disturbance_freq_rad_s",
            "epsilon_s",
            "b",
            "c",
            "d",
            "prefilter_tau_s",
        ];
        want.sort_unstable();
        assert_eq!(keys, want);
        assert!((v["b"].as_f64().unwrap_or(0.0) - 3.87892).abs() < 1e-4);

        let t = BaselineTuning::default_for(20.0, 0.2).expect("tuning");
        assert_eq!(
            serde_json::to_value(t).ok(),
            Some(
                json!({"kv": 20.0, "theta_s": 0.2, "tr_s": 3.3, "k0": 0.125, "td_s": 0.1, "n": 10.0})
            )
        );

        let plant = analysis::plant_tf(&PlantModel::paper()).expect("plant");
        let ol = OpenLoop::series(&plant, &design.c1()).expect("loop");
        let m = ol.margins(&FreqGrid::default()).expect("margins");
        let s = serde_json::to_value(m.summary()).expect("serialise");
        for key in ["gain", "gain_db", "phase_deg", "delay_s", "vector"] {
            assert!(s[key].is_number(), "{key}: {s}");
        }
        let full = serde_json::to_value(&m).expect("serialise");
        let back: crate::Margins = serde_json::from_value(full).expect("deserialise");
        assert_eq!(back, m);
    }
}
