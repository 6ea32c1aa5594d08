//! The identification table: per parameter the continuous nominal value, the value the
//! *simulated* arm itself has at the scene's `dt_s`/`substeps` (computed from its
//! integrator, not fitted), their shift, the identified value, its standard error σ and
//! `err/σ` measured against the simulated plant; per mode its kind (a resonant pair, or an
//! over-damped real pole/zero pair) and which fitted mode it was matched with.
//!
//! ```text
//! nominal PlantModel (continuous, every mode) ──────────┐
//! References (the stage's: simulated arm, reference, ───┼─▶ IdentTable { rows[], modes[] }
//!             continuum link; see identify/reference.rs) │          └─▶ Display, JSON
//! Identified (model ± σ), if an experiment ran ──────────┘
//! ```
//! The table computes no model: it lays the values it is given out in rows (shift, error
//! and `err/σ` against the reference) and formats them. A fitted mode is matched with the
//! nominal mode of nearest resonance (each nominal mode at most once).

use std::fmt;

use flexarm_control::{FlexMode, PlantModel};
use flexarm_ident::{Identified, StdErrors};

use super::identify::reference::References;
use crate::plan::describe_pair;

/// The relative round-off of the reference (its ZOH, eigen- and fit computations): `err/σ`
/// divides by at least this fraction of the reference value. A noise-free fit on the exact
/// linear twin has σ ≈ 1e-16 relative, below what the reference itself is computed to, so
/// without the floor `err/σ` would measure round-off.
pub const ROUND_OFF_REL: f64 = 1e-10;

/// One parameter of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterRow {
    /// `gain`, `delay_s`, `motor.freq_rad_s`, `modes[k].resonance_damping`, … (`k` the
    /// nominal mode's index).
    pub name: String,
    /// The continuous nominal value.
    pub nominal: f64,
    /// The simulated arm's own value at `dt_s`/`substeps` (from its integrator).
    pub simulated: f64,
    /// `simulated/nominal − 1` (`None` for a zero nominal value).
    pub shift_rel: Option<f64>,
    /// The reference the identification is measured against: the simulated plant's exact
    /// sampled response in the model form (see the module doc).
    pub reference: f64,
    /// The identified value (`None`: no experiment, or the mode was not fitted).
    pub identified: Option<f64>,
    /// Its standard error σ.
    pub std_err: Option<f64>,
    /// `identified − reference`.
    pub err: Option<f64>,
    /// `(identified − reference)/|reference|`.
    pub err_rel: Option<f64>,
    /// `|identified − reference|/σ`, σ floored at [`ROUND_OFF_REL`]`·|reference|`; `None`
    /// when σ is not finite (see [`IdentTable::undetermined`]).
    pub err_sigmas: Option<f64>,
    /// Whether `err_sigmas` divides by the round-off floor rather than σ (σ below
    /// [`ROUND_OFF_REL`]`·|reference|`); the table then prints the floor, marked, in the σ
    /// column, so that `err/σ` is the ratio of the printed columns.
    pub sigma_floored: bool,
    /// For an `[arm.beam]` link: the continuum beam's value (its frequency equation; the
    /// material damping `β ω/2` for the dampings), of which `nominal` is the bar chain's.
    pub continuum: Option<f64>,
}

/// How a mode's factors look: resonant pairs, or over-damped real pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeRow {
    /// Index in the nominal model.
    pub index: usize,
    /// Whether either factor is over-damped (a real pole and/or zero pair).
    pub overdamped: bool,
    /// The nominal mode.
    pub nominal: FlexMode,
    /// The simulated plant's mode (same index).
    pub simulated: Option<FlexMode>,
    /// Index of the fitted mode matched with it (`None`: not fitted).
    pub identified_index: Option<usize>,
}

/// The identification table (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct IdentTable {
    /// What the simulated and reference columns are.
    pub reference_text: String,
    /// The simulated arm's model (integrator modes; the nominal drive and delay).
    pub simulated: PlantModel,
    /// The reference model (`err/σ` is measured against it).
    pub reference: PlantModel,
    /// One row per nominal parameter.
    pub rows: Vec<ParameterRow>,
    /// One row per nominal mode.
    pub modes: Vec<ModeRow>,
}

/// For each fitted mode, the nominal mode of nearest resonance (log distance), each nominal
/// mode used once.
fn match_modes(identified: &[FlexMode], nominal: &[FlexMode]) -> Vec<Option<usize>> {
    let mut used = vec![false; nominal.len()];
    let mut out = vec![None; nominal.len()];
    for (i, m) in identified.iter().enumerate() {
        let best = nominal
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .min_by(|a, b| {
                let d = |n: &FlexMode| (m.resonance_rad_s / n.resonance_rad_s).ln().abs();
                d(a.1).total_cmp(&d(b.1))
            });
        if let Some((k, _)) = best {
            used[k] = true;
            out[k] = Some(i);
        }
    }
    out
}

fn mode_values(m: &FlexMode) -> [f64; 4] {
    [
        m.antiresonance_rad_s,
        m.antiresonance_damping,
        m.resonance_rad_s,
        m.resonance_damping,
    ]
}

const MODE_FIELDS: [&str; 4] = [
    "antiresonance_rad_s",
    "antiresonance_damping",
    "resonance_rad_s",
    "resonance_damping",
];

impl IdentTable {
    /// The table of `nominal` against the stage's references and, if given, the fit.
    #[must_use]
    pub fn new(
        nominal: &PlantModel,
        references: &References,
        identified: Option<&Identified>,
    ) -> Self {
        let simulated = &references.simulated;
        let reference = &references.reference;
        let matched = identified.map_or_else(
            || vec![None; nominal.modes.len()],
            |id| match_modes(&id.model.modes, &nominal.modes),
        );
        let ref_matched = match_modes(&reference.modes, &nominal.modes);
        let mut rows = Vec::new();
        let mut push =
            |name: String, [n, s, r]: [f64; 3], fit: Option<(f64, f64)>, continuum: Option<f64>| {
                let err = fit.map(|(v, _)| v - r);
                rows.push(ParameterRow {
                    name,
                    nominal: n,
                    simulated: s,
                    shift_rel: (n != 0.0).then(|| s / n - 1.0),
                    reference: r,
                    identified: fit.map(|(v, _)| v),
                    std_err: fit.map(|(_, e)| e),
                    err,
                    err_rel: err.filter(|_| r != 0.0).map(|e| e / r.abs()),
                    err_sigmas: fit
                        .filter(|(_, e)| e.is_finite())
                        .map(|(v, e)| sigmas(v - r, e.max(ROUND_OFF_REL * r.abs()))),
                    sigma_floored: fit
                        .is_some_and(|(_, e)| e.is_finite() && e < ROUND_OFF_REL * r.abs()),
                    continuum,
                });
            };
        let fit = |f: fn(&PlantModel, &StdErrors) -> (f64, f64)| {
            identified.map(|id| f(&id.model, &id.std_err))
        };
        push(
            "gain".into(),
            [nominal.gain, simulated.gain, reference.gain],
            fit(|m, s| (m.gain, s.gain)),
            None,
        );
        push(
            "delay_s".into(),
            [nominal.delay_s, simulated.delay_s, reference.delay_s],
            fit(|m, s| (m.delay_s, s.delay_s)),
            None,
        );
        push(
            "motor.freq_rad_s".into(),
            [
                nominal.motor.freq_rad_s,
                simulated.motor.freq_rad_s,
                reference.motor.freq_rad_s,
            ],
            fit(|m, s| (m.motor.freq_rad_s, s.motor.freq_rad_s)),
            None,
        );
        push(
            "motor.damping".into(),
            [
                nominal.motor.damping,
                simulated.motor.damping,
                reference.motor.damping,
            ],
            fit(|m, s| (m.motor.damping, s.motor.damping)),
            None,
        );
        let mut modes = Vec::new();
        for (k, n) in nominal.modes.iter().enumerate() {
            let s = simulated.modes.get(k).copied().unwrap_or(*n);
            let r = ref_matched[k]
                .and_then(|i| reference.modes.get(i).copied())
                .unwrap_or(s);
            let fitted = matched[k].and_then(|i| {
                let id = identified?;
                let m = id.model.modes.get(i)?;
                let e = id.std_err.modes.get(i)?;
                Some((mode_values(m), mode_values(e)))
            });
            for (j, field) in MODE_FIELDS.iter().enumerate() {
                push(
                    format!("modes[{k}].{field}"),
                    [mode_values(n)[j], mode_values(&s)[j], mode_values(&r)[j]],
                    fitted.map(|(v, e)| (v[j], e[j])),
                    references.continuum.get(k).and_then(|c| c[j]),
                );
            }
            modes.push(ModeRow {
                index: k,
                overdamped: n.is_overdamped(),
                nominal: *n,
                simulated: simulated.modes.get(k).copied(),
                identified_index: matched[k],
            });
        }
        Self {
            reference_text: references.text.clone(),
            simulated: simulated.clone(),
            reference: reference.clone(),
            rows,
            modes,
        }
    }

    /// The row of parameter `name`.
    #[must_use]
    pub fn row(&self, name: &str) -> Option<&ParameterRow> {
        self.rows.iter().find(|r| r.name == name)
    }

    /// The identified parameters the data do not determine: their standard error is not
    /// finite (the fit's Jacobian is singular in them, e.g. a damping at its bound in a band
    /// the noise covers); their `err/σ` is `None`.
    #[must_use]
    pub fn undetermined(&self) -> Vec<&str> {
        self.rows
            .iter()
            .filter(|r| r.identified.is_some() && r.std_err.is_some_and(|e| !e.is_finite()))
            .map(|r| r.name.as_str())
            .collect()
    }

    /// Largest `err/σ` over the identified rows (`None` without an experiment).
    #[must_use]
    pub fn max_err_sigmas(&self) -> Option<f64> {
        self.rows
            .iter()
            .filter_map(|r| r.err_sigmas)
            .reduce(f64::max)
    }
}

/// `|err|/σ` (0 for no error, ∞ for σ = 0 and an error).
fn sigmas(err: f64, std_err: f64) -> f64 {
    if err == 0.0 { 0.0 } else { err.abs() / std_err }
}

impl fmt::Display for IdentTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.reference_text)?;
        writeln!(
            f,
            "{:<32} {:>12} {:>12} {:>10} {:>12} {:>12} {:>10} {:>10} {:>8}",
            "parameter",
            "nominal",
            "simulated",
            "shift",
            "reference",
            "identified",
            "σ",
            "err",
            "err/σ"
        )?;
        let opt = |x: Option<f64>, w: usize, p: usize, e: bool| match x {
            Some(v) if e => format!("{v:>w$.p$e}"),
            Some(v) => format!("{v:>w$.p$}"),
            None => format!("{:>w$}", "—"),
        };
        for r in &self.rows {
            writeln!(
                f,
                "{:<32} {:>12.6} {:>12.6} {} {:>12.6} {} {} {} {}",
                r.name,
                r.nominal,
                r.simulated,
                match r.shift_rel {
                    Some(s) => format!("{:>9.4}%", 100.0 * s),
                    None => format!("{:>10}", "—"),
                },
                r.reference,
                opt(r.identified, 12, 6, false),
                if r.sigma_floored {
                    format!("{:>9.2e}ʳ", ROUND_OFF_REL * r.reference.abs())
                } else {
                    opt(r.std_err, 10, 2, true)
                },
                opt(r.err, 10, 2, true),
                opt(r.err_sigmas, 8, 2, false),
            )?;
        }
        if self.rows.iter().any(|r| r.sigma_floored) {
            writeln!(
                f,
                "ʳ the fit's σ is below the reference's round-off ({ROUND_OFF_REL:.0e} of its \
                 value): the σ column shows that floor, and err/σ divides by it"
            )?;
        }
        if self.rows.iter().any(|r| r.continuum.is_some()) {
            writeln!(
                f,
                "continuum link (the beam's frequency equation) → bar chain (nominal):"
            )?;
            for r in &self.rows {
                if let Some(c) = r.continuum {
                    writeln!(
                        f,
                        "  {:<30} continuum {:>12.6}  chain {:>12.6}  ({:+.3} %)",
                        r.name,
                        c,
                        r.nominal,
                        100.0 * (r.nominal / c - 1.0)
                    )?;
                }
            }
        }
        for m in &self.modes {
            writeln!(
                f,
                "mode {}: {}; zeros {}; poles {}; {}",
                m.index + 1,
                if m.overdamped {
                    "over-damped (real pole/zero pairs)"
                } else {
                    "resonant"
                },
                describe_pair(m.nominal.antiresonance()),
                describe_pair(m.nominal.resonance()),
                match m.identified_index {
                    Some(i) => format!("fitted as mode {}", i + 1),
                    None => "not fitted".into(),
                }
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexarm_control::PolePair;

    #[test]
    fn fitted_modes_are_matched_by_nearest_resonance() {
        let mut nominal = PlantModel::paper();
        let second = FlexMode {
            antiresonance_rad_s: 600.0,
            antiresonance_damping: 0.05,
            resonance_rad_s: 700.0,
            resonance_damping: 0.05,
        };
        nominal.modes.push(second);
        let fitted = vec![FlexMode {
            resonance_rad_s: 690.0,
            ..second
        }];
        assert_eq!(match_modes(&fitted, &nominal.modes), vec![None, Some(0)]);
    }

    #[test]
    fn rows_without_experiment_have_no_errors() {
        let nominal = PlantModel::paper();
        let mut sim = nominal.clone();
        sim.modes[0].resonance_rad_s *= 1.0 - 1e-3;
        let refs = References {
            simulated: sim.clone(),
            reference: sim,
            text: "test".into(),
            continuum: Vec::new(),
        };
        let t = IdentTable::new(&nominal, &refs, None);
        assert_eq!(t.rows.len(), 8);
        let r = t.row("modes[0].resonance_rad_s").expect("row");
        assert!((r.shift_rel.expect("shift") + 1e-3).abs() < 1e-12);
        assert!(r.identified.is_none() && r.err_sigmas.is_none());
        assert_eq!(t.max_err_sigmas(), None);
        assert!(t.to_string().contains("resonant"));
    }

    /// The continuum link's values are the stage's, laid out per mode field and printed
    /// beside the chain's; the table computes none.
    #[test]
    fn continuum_values_handed_in_are_laid_out_per_mode_field() {
        let nominal = PlantModel::paper();
        let mut refs = References::nominal(&nominal);
        refs.continuum = vec![[Some(110.0), None, Some(130.0), Some(0.07)]];
        let t = IdentTable::new(&nominal, &refs, None);
        let c = |name: &str| t.row(name).expect("row").continuum;
        assert_eq!(c("modes[0].antiresonance_rad_s"), Some(110.0));
        assert_eq!(c("modes[0].antiresonance_damping"), None);
        assert_eq!(c("modes[0].resonance_rad_s"), Some(130.0));
        assert_eq!(c("modes[0].resonance_damping"), Some(0.07));
        assert_eq!(c("gain"), None);
        let text = t.to_string();
        assert!(text.contains("continuum link"), "{text}");
        assert!(text.contains("continuum   130.000000"), "{text}");
    }

    /// A parameter with an infinite or NaN σ is listed as undetermined and gets no `err/σ`
    /// (a NaN σ used to fall back to the round-off floor and print `err/σ` ≈ 1e10).
    #[test]
    fn parameters_with_a_non_finite_sigma_are_undetermined() {
        let nominal = PlantModel::paper();
        let mut model = nominal.clone();
        model.modes[0].antiresonance_damping = 0.0005;
        let sigma = PolePair {
            freq_rad_s: 0.1,
            damping: 0.01,
        };
        let id = Identified {
            model,
            std_err: StdErrors {
                gain: f64::INFINITY,
                delay_s: 1e-4,
                motor: sigma,
                modes: vec![FlexMode {
                    antiresonance_rad_s: 0.1,
                    antiresonance_damping: f64::NAN,
                    resonance_rad_s: 0.1,
                    resonance_damping: 0.01,
                }],
            },
            quality: flexarm_ident::FitQuality {
                chi2: 1.0,
                dof: 1,
                reduced_chi2: 1.0,
                rms_rel_error: 0.0,
                max_rel_error: 0.0,
                iterations: 1,
            },
            delay_profile: Vec::new(),
            sampled: true,
        };
        let t = IdentTable::new(&nominal, &References::nominal(&nominal), Some(&id));
        assert_eq!(
            t.undetermined(),
            vec!["gain", "modes[0].antiresonance_damping"]
        );
        let r = t.row("modes[0].antiresonance_damping").expect("row");
        assert!(r.err.is_some() && r.err_sigmas.is_none());
        assert!(t.row("delay_s").expect("row").err_sigmas.is_some());
        assert!(t.max_err_sigmas().is_some_and(f64::is_finite));
    }
}
