//! The identification stage: with an experiment planned, a fresh plant (its sensor seeded
//! with the identification seed) is driven by the planned multisine, its FRF estimated and
//! `K/s · R0 · e^{-Td s}` fitted at the planned order (fixed, or chosen from the data with
//! [`flexarm_ident::fit_order`]); the result is compared with the nominal model and with the
//! model the simulated plant itself has. The stage computes every reference of that
//! comparison once ([`reference`]: the simulated arm, the exact sampled response in model
//! form, the continuum link's modes) and hands them to the table ([`IdentTable`]) as plain
//! values.

use std::sync::atomic::{AtomicBool, Ordering};

use flexarm_control::PlantModel;
use flexarm_ident::{Comparison, FrfOptions, Identified, Multisine, OrderSelection, Record, Snr};
use flexarm_plant::Backend;

use crate::error::{Error, Result};
use crate::plan::ScenePlan;

use super::ident_table::IdentTable;

pub mod reference;

use reference::{References, SimulatedArm};

/// The nominal model and, with `[identification] mode = "experiment"`, the identified one.
#[derive(Debug, Clone)]
pub struct IdentOutcome {
    /// The plant's nominal (analytic linear) model.
    pub nominal: PlantModel,
    /// The fit, when an experiment was run.
    pub identified: Option<Identified>,
    /// Identified vs nominal, when an experiment was run.
    pub comparison: Option<Comparison>,
    /// The experiment's torque and rate, when one was run.
    pub record: Option<Record>,
    /// The model order chosen and every order tried, when an experiment was run.
    pub order: Option<OrderSelection>,
    /// The measured response's signal-to-noise ratio over its lines, when an experiment
    /// averaged two periods or more.
    pub snr: Option<Snr>,
    /// Nominal, simulated plant's own and identified values, per parameter and per mode.
    pub table: IdentTable,
    /// What the user must be told: the plan's notes (modes left out because they cannot be
    /// excited, a raised band edge, a capped period) and the order search's warnings (an
    /// `"auto"` order that fell back below a failed one).
    pub notes: Vec<String>,
}

impl IdentOutcome {
    /// The outcome without an experiment: the nominal model alone (its table's simulated
    /// column is the nominal model).
    #[must_use]
    pub fn nominal_only(nominal: PlantModel) -> Self {
        let table = IdentTable::new(&nominal, &References::nominal(&nominal), None);
        Self {
            nominal,
            identified: None,
            comparison: None,
            record: None,
            order: None,
            snr: None,
            table,
            notes: Vec::new(),
        }
    }

    /// The model `model = "identified"` controllers use (the nominal one without experiment).
    #[must_use]
    pub fn identified_model(&self) -> &PlantModel {
        self.identified.as_ref().map_or(&self.nominal, |i| &i.model)
    }
}

/// Runs the planned identification experiment on `backend` (or returns the nominal model
/// alone when the plan has none). `stop` is polled during the experiment
/// ([`flexarm_ident::run_until`]); `Ok(None)` when it was raised.
///
/// # Errors
/// [`Error::Plant`] or [`Error::Ident`]: the plant, the experiment or the fit failed.
pub fn identify(
    plan: &ScenePlan,
    backend: Backend,
    stop: Option<&AtomicBool>,
) -> Result<Option<IdentOutcome>> {
    plan.require_backend(backend)?;
    let nominal = plan.nominal.clone();
    let arm = SimulatedArm::new(plan, backend);
    let Some(id) = &plan.ident else {
        let table = IdentTable::new(&nominal, &arm.references(plan), None);
        return Ok(Some(IdentOutcome {
            table,
            ..IdentOutcome::nominal_only(nominal)
        }));
    };
    // One excitation per distinct spec in the process (the plan's check built it already).
    let ms = Multisine::shared(id.excitation.clone())
        .map_err(|e| Error::ident("identification excitation", e))?;
    let mut params = plan.plant.clone();
    params.sensor.seed = id.seed;
    let mut plant = plan.new_plant(&params, backend)?;
    let stopped = |_| stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let Some(record) = flexarm_ident::run_until(&mut plant, &ms, stopped)
        .map_err(|e| Error::ident("identification experiment", e))?
    else {
        return Ok(None);
    };
    let frf = flexarm_ident::estimate(&record, &FrfOptions::default())
        .map_err(|e| Error::ident("FRF estimate", e))?;
    if let Some(ratio) = divergence_ratio(&frf, &nominal) {
        return Err(Error::Diverged {
            backend,
            ratio,
            substeps: plan.sim.substeps,
        });
    }
    let order = flexarm_ident::fit_order(&frf, &id.fit, id.order)
        .map_err(|e| Error::ident("model fit", e))?;
    let identified = order.identified.clone();
    let comparison = Comparison::new(&identified, &nominal);
    let references = arm.references_of_fit(
        plan,
        &ms.freq_rad_s(),
        &id.fit,
        identified.model.modes.len(),
    );
    let table = IdentTable::new(&nominal, &references, Some(&identified));
    let notes = id.notes.iter().chain(&order.warnings).cloned().collect();
    Ok(Some(IdentOutcome {
        nominal,
        identified: Some(identified),
        comparison: Some(comparison),
        record: Some(record),
        order: Some(order),
        snr: frf.snr(),
        table,
        notes,
    }))
}

/// How far a measured response may stray from the nominal model's (median over the lines of
/// `|Ĝ| / |G|`) before the simulation is declared diverged. The nominal model is the analytic
/// model of the same arm: a stable simulation agrees with it to a few per cent (rapier's
/// integrator shifts modes by ~1 %), so a factor of 1000 is never modelling error.
pub const DIVERGED_RATIO: f64 = 1e3;

/// `Some(median |Ĝ|/|G|)` when the measured response is not finite or strays from the
/// nominal model's by more than a factor [`DIVERGED_RATIO`] either way (a simulation that
/// diverged, or one whose hub does not follow the torque), else `None`.
fn divergence_ratio(frf: &flexarm_ident::Frf, nominal: &PlantModel) -> Option<f64> {
    // The continuous response: at the lines (below 0.8 of Nyquist) the hold changes the
    // magnitude by less than a factor 2, far inside the threshold.
    let mut ratios: Vec<f64> = frf
        .response
        .iter()
        .zip(&frf.freq_rad_s)
        .map(|(m, &w)| (m.norm(), nominal.freq_response(w).norm()))
        .filter(|&(_, g)| g > 0.0)
        .map(|(m, g)| m / g)
        .collect();
    if ratios.is_empty() {
        return None;
    }
    if ratios.iter().any(|r| !r.is_finite()) {
        return Some(f64::INFINITY);
    }
    ratios.sort_by(f64::total_cmp);
    let median = ratios[ratios.len() / 2];
    (!(1.0 / DIVERGED_RATIO..=DIVERGED_RATIO).contains(&median)).then_some(median)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nominal model's own (sampled) response, and ten times it, are not diverged; the
    /// same response 1e-4 or 1e6 times as large, or with a non-finite line, is.
    #[test]
    fn a_response_far_above_the_model_is_a_divergence() {
        let model = PlantModel::paper();
        let w: Vec<f64> = (0..100).map(|i| 0.5 * 1.05f64.powi(i)).collect();
        let mut frf = flexarm_ident::Frf::from_model(&model, &w, Some(1e-3)).expect("frf");
        assert_eq!(divergence_ratio(&frf, &model), None);
        for g in &mut frf.response {
            *g *= 10.0;
        }
        assert_eq!(divergence_ratio(&frf, &model), None);
        for g in &mut frf.response {
            *g *= 1e-5;
        }
        let r = divergence_ratio(&frf, &model).expect("does not follow");
        assert!((r / 1e-4 - 1.0).abs() < 1e-4, "{r}");
        for g in &mut frf.response {
            *g *= 1e10;
        }
        let r = divergence_ratio(&frf, &model).expect("diverged");
        assert!((r / 1e6 - 1.0).abs() < 1e-4, "{r}");
        frf.response[3] *= f64::INFINITY;
        assert_eq!(divergence_ratio(&frf, &model), Some(f64::INFINITY));
    }
}
