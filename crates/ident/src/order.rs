//! Model order from the data: how many flexible modes the excited band shows.
//!
//! ```text
//! Frf ─▶ for n = 0, 1, …, max: fit(n modes) ─▶ OrderTrial { χ², χ²/dof, BIC, error }
//!     ─▶ chosen: the smallest n whose χ²/dof reaches the noise floor
//!                (≤ 1 + 4·√(2/dof), what a right model gives for the measured σ),
//!        else the smallest BIC = χ² + p·ln(2·lines)
//! ```
//! The search stops one order after the first that reaches the noise floor (that order is
//! reported as the alternative that did not improve enough to matter). Each order is
//! continued from the fit below it ([`crate::fit::fit_continuing`]). An order whose fit
//! failed (no valid optimum, or a parameter at a bound: [`crate::Error::AtBound`]) is never
//! chosen; when the chosen order is above the noise floor and a higher order failed,
//! [`OrderSelection::warnings`] says so, naming what the failed order left unidentified.

use crate::error::{Error, Result};
use flexarm_control::PlantModel;

use crate::fit::{FitOptions, Identified, fit_continuing};
use crate::frf::Frf;

/// How many flexible modes to fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelOrder {
    /// Exactly this many.
    Fixed(usize),
    /// Chosen from the data, trying `0 ..= max_modes`.
    Auto {
        /// Highest order tried.
        max_modes: usize,
    },
}

/// Why the order was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OrderRule {
    /// [`ModelOrder::Fixed`].
    Fixed,
    /// The smallest order whose reduced χ² reached the noise floor.
    NoiseFloor,
    /// No order reached the floor: the smallest Bayesian information criterion.
    Bic,
}

/// One order tried.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderTrial {
    /// Flexible modes fitted.
    pub n_modes: usize,
    /// Real parameters of the model (`4 + 4·n_modes`).
    pub parameters: usize,
    /// Weighted cost χ² (`None` if the fit failed).
    pub chi2: Option<f64>,
    /// χ²/dof.
    pub reduced_chi2: Option<f64>,
    /// `χ² + p·ln(2·lines)`.
    pub bic: Option<f64>,
    /// Whether χ²/dof is within the noise floor.
    pub at_noise_floor: bool,
    /// The fit's error, if it failed.
    pub error: Option<String>,
}

/// The chosen fit and every order tried.
#[derive(Debug, Clone, PartialEq)]
pub struct OrderSelection {
    /// The fit at the chosen order.
    pub identified: Identified,
    /// The chosen number of flexible modes.
    pub n_modes: usize,
    /// Why.
    pub rule: OrderRule,
    /// Every order tried, in increasing order.
    pub tried: Vec<OrderTrial>,
    /// What the caller must tell the user: the chosen order is above the noise floor and
    /// a higher order failed (which, and why). Empty when the choice is clean.
    pub warnings: Vec<String>,
}

/// The χ²/dof a right model stays below (mean 1, standard deviation √(2/dof); four of them).
#[must_use]
pub fn noise_floor_reduced_chi2(dof: usize) -> f64 {
    1.0 + 4.0 * (2.0 / dof.max(1) as f64).sqrt()
}

/// Fits `frf` at the order `order` asks for (`options.n_modes` is ignored).
///
/// # Errors
/// As [`crate::fit::fit`] for [`ModelOrder::Fixed`]; for [`ModelOrder::Auto`], the first error when no
/// order could be fitted.
pub fn fit_order(frf: &Frf, options: &FitOptions, order: ModelOrder) -> Result<OrderSelection> {
    let run = |n: usize, lower: Option<&PlantModel>| {
        fit_continuing(
            frf,
            &FitOptions {
                n_modes: n,
                ..options.clone()
            },
            lower,
        )
    };
    let trial = |n: usize, r: &Result<Identified>| {
        let parameters = 4 + 4 * n;
        match r {
            Ok(id) => OrderTrial {
                n_modes: n,
                parameters,
                chi2: Some(id.quality.chi2),
                reduced_chi2: Some(id.quality.reduced_chi2),
                bic: Some(id.quality.chi2 + parameters as f64 * ((2 * frf.len()) as f64).ln()),
                at_noise_floor: id.quality.reduced_chi2 <= noise_floor_reduced_chi2(id.quality.dof),
                error: None,
            },
            Err(e) => OrderTrial {
                n_modes: n,
                parameters,
                chi2: None,
                reduced_chi2: None,
                bic: None,
                at_noise_floor: false,
                error: Some(e.to_string()),
            },
        }
    };
    match order {
        ModelOrder::Fixed(n) => {
            let r = run(n, None);
            let t = trial(n, &r);
            Ok(OrderSelection {
                identified: r?,
                n_modes: n,
                rule: OrderRule::Fixed,
                tried: vec![t],
                warnings: Vec::new(),
            })
        }
        ModelOrder::Auto { max_modes } => {
            let mut tried = Vec::new();
            let mut fits: Vec<Option<Identified>> = Vec::new();
            let mut first_error: Option<Error> = None;
            let mut floor_at: Option<usize> = None;
            for n in 0..=max_modes {
                if floor_at.is_some_and(|f| n > f + 1) {
                    break;
                }
                let lower = n
                    .checked_sub(1)
                    .and_then(|k| fits.get(k))
                    .and_then(Option::as_ref)
                    .map(|id: &Identified| &id.model);
                let r = run(n, lower);
                let t = trial(n, &r);
                if t.at_noise_floor && floor_at.is_none() {
                    floor_at = Some(n);
                }
                tried.push(t);
                match r {
                    Ok(id) => fits.push(Some(id)),
                    Err(e) => {
                        first_error.get_or_insert(e);
                        fits.push(None);
                    }
                }
            }
            let (n, rule) = match floor_at {
                Some(n) => (n, OrderRule::NoiseFloor),
                None => {
                    let best = tried
                        .iter()
                        .filter_map(|t| t.bic.map(|b| (t.n_modes, b)))
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    match best {
                        Some((n, _)) => (n, OrderRule::Bic),
                        None => {
                            return Err(first_error.unwrap_or(Error::Inconsistent {
                                what: "no model order could be fitted".into(),
                            }));
                        }
                    }
                }
            };
            let warnings = if tried.get(n).is_some_and(|t| t.at_noise_floor) {
                Vec::new()
            } else {
                tried
                    .iter()
                    .filter(|t| t.n_modes > n)
                    .filter_map(|t| {
                        t.error.as_ref().map(|e| {
                            format!(
                                "modes = \"auto\" fell back to {n} mode(s), whose χ²/dof {} is above \
                                 the noise floor {:.3}: the {}-mode fit failed ({e}); what that \
                                 order would fit is left out of the model",
                                tried[n]
                                    .reduced_chi2
                                    .map_or_else(|| "—".to_owned(), |v| format!("{v:.4e}")),
                                noise_floor_reduced_chi2(
                                    (2 * frf.len()).saturating_sub(tried[n].parameters)
                                ),
                                t.n_modes
                            )
                        })
                    })
                    .collect()
            };
            let identified =
                fits.get_mut(n)
                    .and_then(Option::take)
                    .ok_or_else(|| Error::Inconsistent {
                        what: format!("order {n} has no fit"),
                    })?;
            Ok(OrderSelection {
                identified,
                n_modes: n,
                rule,
                tried,
                warnings,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::{Multisine, MultisineSpec};

    #[test]
    fn auto_order_finds_the_paper_plants_one_mode() {
        let ms = Multisine::new(MultisineSpec {
            n_lines: 120,
            crest_iterations: 0,
            ..MultisineSpec::default()
        })
        .expect("excitation");
        let frf =
            Frf::from_model(&PlantModel::paper(), &ms.freq_rad_s(), Some(ms.dt_s())).expect("frf");
        let sel = fit_order(
            &frf,
            &FitOptions::default(),
            ModelOrder::Auto { max_modes: 3 },
        )
        .expect("fit");
        assert_eq!(sel.n_modes, 1, "{:?}", sel.tried);
        assert_eq!(sel.rule, OrderRule::NoiseFloor);
        // Order 0 tried and rejected, order 2 tried as the alternative, order 3 not needed.
        assert_eq!(sel.tried.len(), 3, "{:?}", sel.tried);
        assert!(!sel.tried[0].at_noise_floor);
        assert!((sel.identified.model.gain - 20.0).abs() < 1e-6);
        let est = crate::compare::estimates(&sel.identified);
        assert_eq!(est.len(), 8);
        assert!(
            est.iter()
                .all(|e| e.std_err.is_finite() && e.std_err >= 0.0),
            "{est:?}"
        );
    }

    /// A second mode whose resonance lies above the lines (its anti-resonance inside): the
    /// two-mode fit can only place it beyond the data, so it fails at the bound; the largest
    /// order that fits is chosen, above the noise floor, and the selection says so (here the
    /// one-mode fit also puts a pole beyond the lines to follow the notch: it fails too).
    #[test]
    fn auto_falls_back_below_a_failed_order_and_warns() {
        let mut truth = PlantModel::paper();
        truth.modes.push(flexarm_control::FlexMode {
            antiresonance_rad_s: 300.0,
            antiresonance_damping: 0.03,
            resonance_rad_s: 360.0,
            resonance_damping: 0.03,
        });
        let w: Vec<f64> = (1..=200).map(|i| 0.5 * 1.03275f64.powi(i)).collect();
        assert!(w[199] > 300.0 && w[199] < 330.0, "{}", w[199]);
        let frf = Frf::from_model(&truth, &w, Some(1e-3)).expect("frf");
        let sel = fit_order(
            &frf,
            &FitOptions::default(),
            ModelOrder::Auto { max_modes: 2 },
        )
        .expect("fit");
        let n = sel.n_modes;
        assert!(n < 2, "{:?}", sel.tried);
        assert!(!sel.tried[n].at_noise_floor);
        let e = sel.tried[2].error.as_deref().expect("the 2-mode fit fails");
        assert!(e.contains("did not identify mode 2"), "{e}");
        assert_eq!(sel.warnings.len(), 2 - n, "{:?}", sel.warnings);
        let last = sel.warnings.last().expect("a warning");
        assert!(
            last.contains(&format!("fell back to {n} mode(s)"))
                && last.contains("the 2-mode fit failed")
                && last.contains("did not identify mode 2"),
            "{last}"
        );
    }
}
