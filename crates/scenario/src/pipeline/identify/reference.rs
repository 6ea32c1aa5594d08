//! What the identification is compared with, computed once by the stage and handed to the
//! table as plain values ([`References`]): the simulated arm's own model, the reference
//! `err/σ` is measured against and, for an `[arm.beam]` link, the continuum beam's modes.
//!
//! ```text
//! ScenePlan ─ LinearModel (once, rapier only) ─┬─ simulated_model (integrator) ─▶ simulated
//!                                              └─ simulated_response at the excited lines
//!                                                 ─ fit in the model form ──────▶ reference
//! ScenePlan::continuum (frequency equation, β ω/2) ──────────────────────────▶ continuum
//! ```
//! On the linear backend the plant is the exact-ZOH twin of the continuous model: the
//! simulated arm and the reference are the nominal model (shift 0). On rapier the arm's
//! modes are those of its integrator ([`LinearModel::simulated_model`]: resonances lower by
//! about `ζωh/2` relative); the plant a noise-free experiment measures also has the drive's
//! mean-torque hand-over ([`LinearModel::simulated_response`], a factor of order `(ω dt)²`
//! that is not of the model form). So `err/σ` is measured against the *reference*: that
//! exact sampled response, computed from the matrices (no simulation, no noise) at the
//! excited lines, put in the model form by the same fit at the same order. The difference
//! between reference and simulated arm is the hand-over's imprint on the parameters.
//!
//! Not in the reference, so kept out of the experiment instead: the start-up transient (the
//! plan drops the periods the slowest pole needs, [`flexarm_ident::transient_periods`]) and
//! the rapier chain's geometric nonlinearity (joints off the hub axis), whose bias grows
//! with the square of the excitation's amplitude (the physical-arm scenes excite at
//! 0.002 N·m: noise-free `err/σ` 0.29 there, 14 at 0.02 N·m).

use flexarm_control::PlantModel;
use flexarm_ident::{FitOptions, Frf};
use flexarm_plant::{Backend, LinearModel};

use crate::plan::ScenePlan;

/// The values the identification table compares with (see the module doc); the table
/// computes none of them.
#[derive(Debug, Clone, PartialEq)]
pub struct References {
    /// The simulated arm's model (integrator modes; the nominal drive and delay).
    pub simulated: PlantModel,
    /// The reference model (`err/σ` is measured against it).
    pub reference: PlantModel,
    /// What the simulated and reference columns are.
    pub text: String,
    /// For an `[arm.beam]` link, per nominal mode: the continuum beam's anti-resonance, its
    /// damping, resonance and its damping (the frequency equation; the material damping
    /// `β ω/2`), `None` where the beam has no such mode; empty for any other arm.
    pub continuum: Vec<[Option<f64>; 4]>,
}

impl References {
    /// The references of a scene without experiment nor simulated arm: the nominal model.
    #[must_use]
    pub fn nominal(nominal: &PlantModel) -> Self {
        Self {
            simulated: nominal.clone(),
            reference: nominal.clone(),
            text: "continuous nominal".into(),
            continuum: Vec::new(),
        }
    }
}

/// The simulated arm on one backend: its linear model (formed once, on rapier only), its
/// own model and a sentence saying what that is.
pub(super) struct SimulatedArm {
    linear: Option<Result<LinearModel, flexarm_plant::Error>>,
    model: PlantModel,
    text: String,
}

impl SimulatedArm {
    /// The simulated arm's model on `backend` (integrator modes on rapier, the nominal model
    /// on the linear twin). When the integrator's model cannot be formed (hub friction, a
    /// step too long for a mode), the nominal one with the reason.
    pub(super) fn new(plan: &ScenePlan, backend: Backend) -> Self {
        let nominal = &plan.nominal;
        let params = &plan.plant;
        if backend == Backend::Linear || plan.transfer_function.is_some() {
            return Self {
                linear: None,
                model: nominal.clone(),
                text: "linear twin: the exact zero-order hold of the continuous model (no shift)"
                    .into(),
            };
        }
        let linear = LinearModel::new(params);
        let simulated = match &linear {
            Ok(m) => m.simulated_model(&params.sim),
            Err(e) => Err(e.clone()),
        };
        let (model, text) = match simulated {
            Ok(m) if m.modes.len() == nominal.modes.len() => (
                PlantModel {
                    delay_s: nominal.delay_s,
                    ..m
                },
                format!(
                    "rapier arm as its integrator steps it (dt_s = {}, {} substeps), computed \
                     from the integrator's discrete map",
                    params.sim.dt_s, params.sim.substeps
                ),
            ),
            Ok(_) => (
                nominal.clone(),
                "continuous nominal (the integrator's model has another number of modes)".into(),
            ),
            Err(e) => (
                nominal.clone(),
                format!("continuous nominal (the integrator's model cannot be formed: {e})"),
            ),
        };
        Self {
            linear: Some(linear),
            model,
            text,
        }
    }

    /// The references without experiment: the simulated arm is the reference.
    pub(super) fn references(self, plan: &ScenePlan) -> References {
        References {
            reference: self.model.clone(),
            text: format!("simulated: {}", self.text),
            continuum: continuum(plan),
            simulated: self.model,
        }
    }

    /// The references of an identification at `n_modes` whose excited lines are `lines`:
    /// on rapier the exact sampled response of the plant ([`LinearModel::simulated_response`])
    /// at those lines, fitted in the model form (started from the simulated arm's model);
    /// otherwise, or when that cannot be formed, the simulated arm itself.
    pub(super) fn references_of_fit(
        self,
        plan: &ScenePlan,
        lines: &[f64],
        fit: &FitOptions,
        n_modes: usize,
    ) -> References {
        let (reference, ref_text) = self.reference_model(plan, lines, fit, n_modes);
        References {
            reference,
            text: format!("simulated: {}\nreference (err/σ): {ref_text}", self.text),
            continuum: continuum(plan),
            simulated: self.model,
        }
    }

    fn reference_model(
        &self,
        plan: &ScenePlan,
        lines: &[f64],
        fit: &FitOptions,
        n_modes: usize,
    ) -> (PlantModel, String) {
        let simulated = &self.model;
        let fallback = |why: String| (simulated.clone(), why);
        let Some(linear) = &self.linear else {
            return fallback("the simulated arm".into());
        };
        let exact = match linear {
            Ok(m) => m.simulated_response(&plan.plant.sim, lines),
            Err(e) => Err(e.clone()),
        };
        let response = match exact {
            Ok(r) => r,
            Err(e) => return fallback(format!("the simulated arm (no exact response: {e})")),
        };
        let mut frf = match Frf::from_model(simulated, lines, Some(plan.sim.dt_s)) {
            Ok(f) => f,
            Err(e) => return fallback(format!("the simulated arm ({e})")),
        };
        frf.response = response;
        let mut start = simulated.clone();
        start.modes.truncate(n_modes);
        let options = FitOptions {
            n_modes,
            initial: (start.modes.len() == n_modes).then_some(start),
            ..fit.clone()
        };
        match flexarm_ident::fit(&frf, &options) {
            Ok(r) => (
                r.model,
                "the rapier plant's exact sampled response (integrator arm, the drive's \
                 mean-torque hand-over, delay lines; computed from the matrices, no \
                 simulation) at the excited lines, in the model form"
                    .into(),
            ),
            Err(e) => fallback(format!("the simulated arm (the reference fit failed: {e})")),
        }
    }
}

/// The `[arm.beam]` link's continuum modes, per nominal mode (empty for any other arm).
fn continuum(plan: &ScenePlan) -> Vec<[Option<f64>; 4]> {
    let Some(c) = &plan.continuum else {
        return Vec::new();
    };
    (0..plan.nominal.modes.len())
        .map(|k| {
            let anti = c.antiresonances_rad_s.get(k).copied();
            let res = c.resonances_rad_s.get(k).copied();
            [
                anti,
                anti.map(|w| c.damping_at(w)),
                res,
                res.map(|w| c.damping_at(w)),
            ]
        })
        .collect()
}
