//! The identification stage: with an experiment planned, a fresh plant (its sensor seeded
//! with the identification seed) is driven by the planned multisine, its FRF estimated and
//! `K/s · R0 · e^{-Td s}` fitted; the result is compared with the nominal model.

use std::sync::atomic::{AtomicBool, Ordering};

use flexarm_control::PlantModel;
use flexarm_ident::{Comparison, FrfOptions, Identified, Multisine, Record};
use flexarm_plant::{AnyPlant, Backend};

use crate::error::{Error, Result};
use crate::plan::ScenePlan;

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
}

impl IdentOutcome {
    /// The outcome without an experiment: the nominal model alone.
    #[must_use]
    pub fn nominal_only(nominal: PlantModel) -> Self {
        Self {
            nominal,
            identified: None,
            comparison: None,
            record: None,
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
    let nominal = plan.nominal.clone();
    let Some(id) = &plan.ident else {
        return Ok(Some(IdentOutcome::nominal_only(nominal)));
    };
    // One excitation per distinct spec in the process (the plan's check built it already).
    let ms = Multisine::shared(id.excitation.clone())
        .map_err(|e| Error::ident("identification excitation", e))?;
    let mut params = plan.plant.clone();
    params.sensor.seed = id.seed;
    let mut plant =
        AnyPlant::new(&params, backend).map_err(|e| Error::plant("identification plant", e))?;
    let stopped = |_| stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let Some(record) = flexarm_ident::run_until(&mut plant, &ms, stopped)
        .map_err(|e| Error::ident("identification experiment", e))?
    else {
        return Ok(None);
    };
    let frf = flexarm_ident::estimate(&record, &FrfOptions::default())
        .map_err(|e| Error::ident("FRF estimate", e))?;
    let identified = flexarm_ident::fit(&frf, &id.fit).map_err(|e| Error::ident("model fit", e))?;
    let comparison = Comparison::new(&identified, &nominal);
    Ok(Some(IdentOutcome {
        nominal,
        identified: Some(identified),
        comparison: Some(comparison),
        record: Some(record),
    }))
}
