//! Model order from the data: how many flexible modes the excited band shows.
//!
//! ```text
//! Frf ─▶ for n = 0, 1, …, max: fit(n modes) ─▶ OrderTrial { χ², χ²/dof, BIC, error }
//!     ─▶ chosen: the smallest n whose χ²/dof reaches the noise floor
//!                (≤ 1 + 4·√(2/dof), what a right model gives for the measured σ),
//!                then n + 1, n + 2, … while each is at the floor too and lowers the
//!                BIC by more than [`BIC_STRONG_EVIDENCE`] (a mode left in the residual),
//!        else the smallest BIC = χ² + p·ln(2·lines)
//! ```
//! The step past the first order at the floor matters where the floor is not the noise:
//! on a noise-free record σ is floored at a fraction of |G| (round-off), and a nearly
//! cancelling pole–zero pair can sit below that floor while the next order fits the record
//! exactly (a 4-segment chain: 3 modes at χ²/dof 0.86, 4 modes at 6.6e-20, BIC 474 → 122).
//! On a noisy record a right model's next order lowers χ² by about 4 (χ² with 4 degrees of
//! freedom), so its BIC rises by `4·ln(2·lines) − 4 ≈ 20`: lowering it by more than 10
//! instead has probability ≈ 5e-7.
//! Every order's optimum is also tested mode by mode ([`crate::fit::mode_significance`]:
//! the F-test of the fit without the mode, and each frequency's relative σ): an order with
//! a mode the data do not resolve is [`crate::Error::NotResolved`] — refused at a fixed
//! order, never chosen by `"auto"`, which names the mode in its warnings when it chooses a
//! lower order.
//!
//! The search stops one order after the chosen one (that order is reported as the
//! alternative that did not improve enough to matter). Each order is
//! continued from the fit below it ([`crate::fit::fit_continuing`]). An order whose fit
//! failed (no valid optimum, or a parameter at a bound: [`crate::Error::AtBound`]) is never
//! chosen; when a higher order failed, [`OrderSelection::warnings`] says so, naming what the
//! failed order left unidentified (and whether the chosen order is above the noise floor).

use crate::error::{Error, Result};
use flexarm_control::PlantModel;

use crate::fit::{FitOptions, Identified, ModeSignificance, fit_continuing, mode_significance};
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
    /// An order above the smallest one at the noise floor: each order up to it is at the
    /// floor too and lowers the BIC by more than [`BIC_STRONG_EVIDENCE`].
    NoiseFloorBic,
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
    /// What the caller must tell the user: a higher order than the chosen one failed (which,
    /// why, and whether the chosen order is above the noise floor). Empty when the choice is
    /// clean.
    pub warnings: Vec<String>,
}

/// How much an order above the first one at the noise floor must lower the BIC to be chosen
/// instead ("very strong" evidence on the Kass–Raftery scale).
pub const BIC_STRONG_EVIDENCE: f64 = 10.0;

/// The χ²/dof a right model stays below (mean 1, standard deviation √(2/dof); four of them).
#[must_use]
pub fn noise_floor_reduced_chi2(dof: usize) -> f64 {
    1.0 + 4.0 * (2.0 / dof.max(1) as f64).sqrt()
}

/// Fits `frf` at the order `order` asks for (`options.n_modes` is ignored).
///
/// Every fitted order's modes are tested ([`crate::fit::mode_significance`]): an order with a
/// mode the data do not resolve is refused ([`ModelOrder::Fixed`]) or never chosen
/// ([`ModelOrder::Auto`], which names the mode in [`OrderSelection::warnings`] when it
/// chooses a lower order).
///
/// # Errors
/// As [`crate::fit::fit`] for [`ModelOrder::Fixed`], and [`Error::NotResolved`] naming the
/// modes the data do not resolve; for [`ModelOrder::Auto`], the first error when no order
/// could be fitted.
pub fn fit_order(frf: &Frf, options: &FitOptions, order: ModelOrder) -> Result<OrderSelection> {
    let opts = |n: usize| FitOptions {
        n_modes: n,
        ..options.clone()
    };
    // The fit at `n` modes and its modes' significance; an optimum with an unresolved mode
    // is `Error::NotResolved` (the fit itself is kept for the continuation of `n + 1`).
    let run = |n: usize, lower: Option<&PlantModel>| -> (Result<Identified>, Option<Identified>) {
        let id = match fit_continuing(frf, &opts(n), lower) {
            Ok(id) => id,
            Err(e) => return (Err(e), None),
        };
        let sig = match mode_significance(frf, &opts(n), &id) {
            Ok(sig) => sig,
            Err(e) => return (Err(e), Some(id)),
        };
        let bad: Vec<&ModeSignificance> = sig.iter().filter(|s| !s.resolved()).collect();
        if bad.is_empty() {
            (Ok(id), None)
        } else {
            let e = Error::NotResolved {
                n_modes: n,
                modes: bad.iter().map(|s| s.mode).collect(),
                reasons: bad
                    .iter()
                    .map(|s| format!("mode {}: {}", s.mode, s.reason()))
                    .collect(),
            };
            (Err(e), Some(id))
        }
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
            let (r, _) = run(n, None);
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
            // Every optimum free of bounds, resolved or not: the continuation's start.
            let mut lowers: Vec<Option<PlantModel>> = Vec::new();
            let mut unresolved: Vec<usize> = Vec::new();
            let mut first_error: Option<Error> = None;
            let mut floor_at: Option<usize> = None;
            // The order chosen so far among those at the floor (see the module docs).
            let mut chosen: Option<usize> = None;
            for n in 0..=max_modes {
                if chosen.is_some_and(|c| n > c + 1) {
                    break;
                }
                let lower = n
                    .checked_sub(1)
                    .and_then(|k| lowers.get(k))
                    .and_then(Option::as_ref);
                let (r, kept) = run(n, lower);
                let t = trial(n, &r);
                if t.at_noise_floor && floor_at.is_none() {
                    floor_at = Some(n);
                    chosen = Some(n);
                } else if let Some(c) = chosen.filter(|&c| n == c + 1 && t.at_noise_floor) {
                    let lower_bic = tried.get(c).and_then(|l: &OrderTrial| l.bic);
                    if let (Some(b), Some(lb)) = (t.bic, lower_bic)
                        && b < lb - BIC_STRONG_EVIDENCE
                    {
                        chosen = Some(n);
                    }
                }
                tried.push(t);
                match r {
                    Ok(id) => {
                        lowers.push(Some(id.model.clone()));
                        fits.push(Some(id));
                    }
                    Err(e) => {
                        if matches!(e, Error::NotResolved { .. }) {
                            unresolved.push(n);
                        }
                        lowers.push(kept.map(|id| id.model));
                        first_error.get_or_insert(e);
                        fits.push(None);
                    }
                }
            }
            let (n, rule) = match (floor_at, chosen) {
                (Some(f), Some(c)) if c > f => (c, OrderRule::NoiseFloorBic),
                (Some(n), _) => (n, OrderRule::NoiseFloor),
                (None, _) => {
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
            // Every higher order that failed is named: the text says whether the chosen
            // order is above the noise floor (a fall-back) or at it.
            let at_floor = tried.get(n).is_some_and(|t| t.at_noise_floor);
            let warnings: Vec<String> = tried
                .iter()
                .filter(|t| t.n_modes > n)
                .filter_map(|t| {
                    let e = t.error.as_ref()?;
                    let k = t.n_modes;
                    Some(if unresolved.contains(&k) {
                        format!(
                            "modes = \"auto\" chose {n} mode(s): {e}; what the {k}-mode fit \
                             would add is left out of the model"
                        )
                    } else if at_floor {
                        format!(
                            "modes = \"auto\" chose {n} mode(s), at the noise floor: the {k}-mode \
                             fit failed ({e}); what that order would fit is left out of the model"
                        )
                    } else {
                        format!(
                            "modes = \"auto\" fell back to {n} mode(s), whose χ²/dof {} is above \
                             the noise floor {:.3}: the {k}-mode fit failed ({e}); what that \
                             order would fit is left out of the model",
                            tried[n]
                                .reduced_chi2
                                .map_or_else(|| "—".to_owned(), |v| format!("{v:.4e}")),
                            noise_floor_reduced_chi2(
                                (2 * frf.len()).saturating_sub(tried[n].parameters)
                            ),
                        )
                    })
                })
                .collect();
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
    /// A second pair nearly cancelled (zero and pole 0.05 % apart) under 5 % noise per line:
    /// the two-mode optimum is free of bounds but removing its second mode does not raise
    /// χ² significantly, so the fixed order is refused naming mode 2, and `"auto"` chooses
    /// one mode with a warning naming it. The paper's mode is resolved (p far below 1e-3).
    #[test]
    fn a_mode_below_the_noise_is_refused_by_name() {
        let mut truth = PlantModel::paper();
        truth.modes.push(flexarm_control::FlexMode {
            antiresonance_rad_s: 300.0,
            antiresonance_damping: 0.02,
            resonance_rad_s: 300.15,
            resonance_damping: 0.02,
        });
        let w: Vec<f64> = (0..300).map(|i| 1.0 * 1.02f64.powi(i)).collect();
        let mut frf = Frf::from_model(&truth, &w, Some(1e-3)).expect("frf");
        let mut rng = flexarm_control::SplitMix64::new(5);
        for (g, s) in frf.response.iter_mut().zip(frf.std_err.iter_mut()) {
            *s = 0.05 * g.norm();
            let n = num_complex::Complex64::new(rng.next_normal(), rng.next_normal());
            *g += n * (*s * std::f64::consts::FRAC_1_SQRT_2);
        }
        let one = fit_order(&frf, &FitOptions::default(), ModelOrder::Fixed(1)).expect("1 mode");
        let sig = mode_significance(&frf, &FitOptions::default(), &one.identified).expect("sig");
        assert!(sig[0].resolved() && sig[0].p_value < 1e-12, "{sig:?}");
        let e = fit_order(&frf, &FitOptions::default(), ModelOrder::Fixed(2))
            .expect_err("mode 2 is not resolved");
        match &e {
            Error::NotResolved { modes, .. } => assert_eq!(modes, &[2], "{e}"),
            other => panic!("{other}"),
        }
        let text = e.to_string();
        assert!(
            text.contains("the 2-mode fit did not resolve mode 2"),
            "{text}"
        );
        let sel = fit_order(
            &frf,
            &FitOptions::default(),
            ModelOrder::Auto { max_modes: 2 },
        )
        .expect("auto");
        assert_eq!(sel.n_modes, 1, "{:?}", sel.tried);
        assert!(
            sel.warnings
                .iter()
                .any(|w| w.contains("chose 1 mode(s)") && w.contains("did not resolve mode 2")),
            "{:?}",
            sel.warnings
        );
    }

    /// Noise-free, a second pair nearly cancelling (zero and pole 0.06 % apart, ζ 0.1): its
    /// signature is below the σ floor the fit puts on a noise-free record, so the 1-mode fit
    /// is "at the noise floor"; the 2-mode fit is exact and lowers the BIC by far more than
    /// [`BIC_STRONG_EVIDENCE`]: `"auto"` chooses it, with its rule.
    #[test]
    fn auto_goes_past_the_floor_where_the_next_order_is_exact() {
        let mut truth = PlantModel::paper();
        truth.modes.push(flexarm_control::FlexMode {
            antiresonance_rad_s: GAP_ZERO_RAD_S,
            antiresonance_damping: 0.1,
            resonance_rad_s: GAP_POLE_RAD_S,
            resonance_damping: 0.1,
        });
        let w: Vec<f64> = (0..240).map(|i| 1.0 * 1.026f64.powi(i)).collect();
        let frf = Frf::from_model(&truth, &w, Some(1e-3)).expect("frf");
        let sel = fit_order(
            &frf,
            &FitOptions::default(),
            ModelOrder::Auto { max_modes: 3 },
        )
        .expect("auto");
        eprintln!("{:?}", sel.tried);
        assert!(sel.tried[1].at_noise_floor, "{:?}", sel.tried);
        assert_eq!(sel.n_modes, 2, "{:?}", sel.tried);
        assert_eq!(sel.rule, OrderRule::NoiseFloorBic);
        let bic = |k: usize| sel.tried[k].bic.expect("a fitted order");
        let (b1, b2) = (bic(1), bic(2));
        assert!(b2 < b1 - BIC_STRONG_EVIDENCE, "{b1} {b2}");
        let m = &sel.identified.model.modes[1];
        assert!(
            (m.resonance_rad_s / GAP_POLE_RAD_S - 1.0).abs() < 1e-6,
            "{m:?}"
        );
        assert!(
            (m.antiresonance_rad_s / GAP_ZERO_RAD_S - 1.0).abs() < 1e-6,
            "{m:?}"
        );
    }
    const GAP_ZERO_RAD_S: f64 = 345.6;
    const GAP_POLE_RAD_S: f64 = 345.8;
}
