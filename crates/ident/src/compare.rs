//! Identified vs nominal: one row per parameter with absolute and relative error.
//!
//! ```text
//! Identified (model ± σ) ─┐
//!                         ├─▶ Comparison { rows: name, nominal, identified, σ, abs, rel, |err|/σ }
//! nominal PlantModel    ──┘        (Display: a plain-text table)
//! ```
//! When the identified model has fewer modes than the nominal one (e.g. one mode fitted to
//! a four-segment arm), the first modes are compared. The delay is compared as given: the
//! identified `Td` of sampled data is the continuous delay between the held command and the
//! sampled measurement (see [`crate::model`]); pass a nominal model whose `delay_s` follows
//! the same definition.

use std::fmt;

use flexarm_control::PlantModel;

use crate::fit::{Identified, StdErrors};

/// One parameter compared.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ParamRow {
    /// Parameter name (`gain`, `delay_s`, `motor.freq_rad_s`, `modes[0].resonance_damping`, …).
    pub name: String,
    /// Nominal value.
    pub nominal: f64,
    /// Identified value.
    pub identified: f64,
    /// Standard error of the identified value.
    pub std_err: f64,
    /// `identified − nominal`.
    pub abs_err: f64,
    /// `(identified − nominal) / |nominal|`.
    pub rel_err: f64,
}

impl ParamRow {
    /// `|identified − nominal| / σ` (∞ for σ = 0 and a non-zero error).
    #[must_use]
    pub fn sigmas(&self) -> f64 {
        if self.abs_err == 0.0 {
            0.0
        } else {
            self.abs_err.abs() / self.std_err
        }
    }
}

/// The comparison table.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Comparison {
    /// One row per compared parameter.
    pub rows: Vec<ParamRow>,
}

/// `(name, value)` for every parameter of `m`, in a fixed order.
#[must_use]
pub fn parameters(m: &PlantModel) -> Vec<(String, f64)> {
    let mut v = vec![
        ("gain".to_string(), m.gain),
        ("delay_s".to_string(), m.delay_s),
        ("motor.freq_rad_s".to_string(), m.motor.freq_rad_s),
        ("motor.damping".to_string(), m.motor.damping),
    ];
    for (k, f) in m.modes.iter().enumerate() {
        v.push((
            format!("modes[{k}].antiresonance_rad_s"),
            f.antiresonance_rad_s,
        ));
        v.push((
            format!("modes[{k}].antiresonance_damping"),
            f.antiresonance_damping,
        ));
        v.push((format!("modes[{k}].resonance_rad_s"), f.resonance_rad_s));
        v.push((format!("modes[{k}].resonance_damping"), f.resonance_damping));
    }
    v
}

/// One identified parameter with its standard error.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Parameter name, as in [`parameters`].
    pub name: String,
    /// Identified value.
    pub value: f64,
    /// Standard error (from the Jacobian at the optimum, scaled by the reduced χ²).
    pub std_err: f64,
}

/// Every identified parameter with its standard error, in the order of [`parameters`].
#[must_use]
pub fn estimates(identified: &Identified) -> Vec<Estimate> {
    parameters(&identified.model)
        .into_iter()
        .zip(std_values(&identified.std_err))
        .map(|((name, value), std_err)| Estimate {
            name,
            value,
            std_err,
        })
        .collect()
}

fn std_values(s: &StdErrors) -> Vec<f64> {
    let mut v = vec![s.gain, s.delay_s, s.motor.freq_rad_s, s.motor.damping];
    for f in &s.modes {
        v.extend([
            f.antiresonance_rad_s,
            f.antiresonance_damping,
            f.resonance_rad_s,
            f.resonance_damping,
        ]);
    }
    v
}

impl Comparison {
    /// Compares `identified` with `nominal`, parameter by parameter.
    #[must_use]
    pub fn new(identified: &Identified, nominal: &PlantModel) -> Self {
        let ident = parameters(&identified.model);
        let sig = std_values(&identified.std_err);
        let nom = parameters(nominal);
        let rows = ident
            .iter()
            .zip(&sig)
            .filter_map(|((name, value), s)| {
                let (_, n) = nom.iter().find(|(nn, _)| nn == name)?;
                let abs_err = value - n;
                Some(ParamRow {
                    name: name.clone(),
                    nominal: *n,
                    identified: *value,
                    std_err: *s,
                    abs_err,
                    rel_err: if *n != 0.0 {
                        abs_err / n.abs()
                    } else {
                        f64::INFINITY
                    },
                })
            })
            .collect();
        Self { rows }
    }

    /// The row of parameter `name`.
    #[must_use]
    pub fn row(&self, name: &str) -> Option<&ParamRow> {
        self.rows.iter().find(|r| r.name == name)
    }

    /// Largest `|rel_err|` over the rows.
    #[must_use]
    pub fn max_abs_rel_err(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| r.rel_err.abs())
            .fold(0.0, f64::max)
    }
}

/// `(identified − nominal)/|nominal|` of one pole pair (`None` for a zero nominal value).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RelativePolePair {
    /// Of ω (rad/s).
    pub freq_rad_s: Option<f64>,
    /// Of ζ.
    pub damping: Option<f64>,
}

/// `(identified − nominal)/|nominal|` of one flexible mode (`None` for a zero nominal value).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RelativeFlexMode {
    /// Of ω̃.
    pub antiresonance_rad_s: Option<f64>,
    /// Of ζ̃.
    pub antiresonance_damping: Option<f64>,
    /// Of ω.
    pub resonance_rad_s: Option<f64>,
    /// Of ζ.
    pub resonance_damping: Option<f64>,
}

/// `(identified − nominal)/|nominal|` in the shape of [`PlantModel`] (same field names, so
/// the same JSON keys): the first `min(len)` modes are compared, and a zero nominal value
/// gives `None` (JSON `null`).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RelativeErrors {
    /// Of K.
    pub gain: Option<f64>,
    /// Of Td.
    pub delay_s: Option<f64>,
    /// Of the motor pair.
    pub motor: RelativePolePair,
    /// Of the flexible modes.
    pub modes: Vec<RelativeFlexMode>,
}

impl RelativeErrors {
    /// Compares `identified` with `nominal`.
    #[must_use]
    pub fn new(identified: &PlantModel, nominal: &PlantModel) -> Self {
        let rel = |a: f64, b: f64| Some((a - b) / b.abs()).filter(|_| b != 0.0);
        Self {
            gain: rel(identified.gain, nominal.gain),
            delay_s: rel(identified.delay_s, nominal.delay_s),
            motor: RelativePolePair {
                freq_rad_s: rel(identified.motor.freq_rad_s, nominal.motor.freq_rad_s),
                damping: rel(identified.motor.damping, nominal.motor.damping),
            },
            modes: identified
                .modes
                .iter()
                .zip(&nominal.modes)
                .map(|(a, b)| RelativeFlexMode {
                    antiresonance_rad_s: rel(a.antiresonance_rad_s, b.antiresonance_rad_s),
                    antiresonance_damping: rel(a.antiresonance_damping, b.antiresonance_damping),
                    resonance_rad_s: rel(a.resonance_rad_s, b.resonance_rad_s),
                    resonance_damping: rel(a.resonance_damping, b.resonance_damping),
                })
                .collect(),
        }
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{:<34} {:>13} {:>13} {:>11} {:>12} {:>9} {:>7}",
            "parameter", "nominal", "identified", "std err", "abs err", "rel err", "err/σ"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<34} {:>13.6} {:>13.6} {:>11.3e} {:>12.3e} {:>8.4}% {:>7.2}",
                r.name,
                r.nominal,
                r.identified,
                r.std_err,
                r.abs_err,
                100.0 * r.rel_err,
                r.sigmas()
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_errors_follow_the_model_shape() {
        let nominal = PlantModel::paper();
        let mut identified = nominal.clone();
        identified.gain = 21.0;
        identified.modes.clear();
        let r = RelativeErrors::new(&identified, &nominal);
        assert_eq!(r.gain, Some(0.05));
        assert_eq!(r.delay_s, Some(0.0));
        assert!(r.modes.is_empty(), "only min(len) modes are compared");
        let zero = PlantModel {
            delay_s: 0.0,
            ..nominal.clone()
        };
        assert_eq!(RelativeErrors::new(&nominal, &zero).delay_s, None);
    }
}

/// The JSON of the comparison is what the runner writes (`identify --json`): a failure here
/// means a key changed for every consumer.
#[cfg(all(test, feature = "serde"))]
mod serde_tests {
    use serde_json::json;

    use super::*;

    #[test]
    fn paper_model_relative_errors_json_is_pinned() {
        let nominal = PlantModel::paper();
        let mut identified = nominal.clone();
        identified.gain = 21.0;
        identified.modes[0].resonance_rad_s = 150.0;
        let zero_delay = PlantModel {
            delay_s: 0.0,
            ..nominal.clone()
        };
        let v =
            serde_json::to_value(RelativeErrors::new(&identified, &zero_delay)).expect("serialise");
        assert_eq!(
            v,
            json!({
                "gain": 0.05,
                "delay_s": null,
                "motor": {"freq_rad_s": 0.0, "damping": 0.0},
                "modes": [{
                    "antiresonance_rad_s": 0.0,
                    "antiresonance_damping": 0.0,
                    "resonance_rad_s": 0.2,
                    "resonance_damping": 0.0,
                }],
            })
        );
        let row = ParamRow {
            name: "gain".into(),
            nominal: 20.0,
            identified: 21.0,
            std_err: 0.5,
            abs_err: 1.0,
            rel_err: 0.05,
        };
        assert_eq!(
            serde_json::to_value(Comparison { rows: vec![row] }).ok(),
            Some(json!({"rows": [{
                "name": "gain", "nominal": 20.0, "identified": 21.0,
                "std_err": 0.5, "abs_err": 1.0, "rel_err": 0.05,
            }]}))
        );
    }
}
