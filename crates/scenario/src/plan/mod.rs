//! The typed plan of a scene: every value checked, defaulted and converted once, before any
//! work starts. `flexarm check` builds it, `flexarm run` consumes it, so every error that a
//! scene's content can cause is raised by `check`, with `file:line:col` and the field.
//!
//! ```text
//! Scene (serde format) ─ ScenePlan::new ─┬ sim        dt, substeps, seed, backend
//!                                        ├ plant      PlantParams (arm sized from its form)
//!                                        ├ nominal    PlantModel of the arm (analytic modes)
//!                                        ├ ident      Option<IdentPlan>: multisine spec + fit options
//!                                        ├ controllers[i]  model source + design parameters
//!                                        ├ cases[k]   control::sim::Scenario + sample count
//!                                        ├ expect[j]  typed rules (names resolved)
//!                                        ├ (the design stage's check: every controller
//!                                        │  designed, with margins and verdict, and its
//!                                        │  discrete controller at dt; the designs are kept
//!                                        │  beside the plan, in LoadedScene::designs)
//!                                        └ log        LogSettings: rates, encoding, compression
//! any Issue ─ locate(text, file) ─▶ SceneError::Invalid "<file>:<line>:<col>: `<field>`: …"
//! ```
//!
//! The plan is plain data and imports only the scene format (and the crate's error type): no
//! design, pipeline or log.
//! `ScenePlan::new` and `LoadedScene` are defined by the load stage above the design (the
//! crate's `load` module), which hands its design check to `ScenePlan::build`; the log
//! settings' types are the scene's (`[log]`) and the plan's ([`LogSettings`]), and the log
//! reads them.
//!
//! Defaults live in the crate that owns the concept: design defaults in
//! [`flexarm_control::design`] and [`flexarm_control::baseline`], the excitation's and the
//! fit's in [`flexarm_ident`] (`MultisineSpec::default`, `FitOptions::default`); an
//! experiment's band, lines, periods, amplitude and modes are required (no silent default).

mod arm;
pub mod budget;
pub(crate) mod checks;
mod controllers;
mod custom;
mod entries;
mod ident;
mod log;
mod tune;

use flexarm_control::sim::Scenario;
use flexarm_control::{PlantModel, PolePair, sim::Signal};
use flexarm_plant::{DelayParams, LinearModel, MotorParams, PlantParams, SensorParams, SimParams};

pub(crate) use arm::{DEFAULT_BEAM_DAMPING_RATIO, DEFAULT_TARGET_LENGTH_M};
pub use controllers::{
    BaselineOverrides, ControllerPlan, DESIGN_BAND_RAD_S, LtiPlan, ModelPlan, ProposedTuning,
    Tuning,
};
pub use custom::{DEFAULT_SAMPLE_TIMEOUT_S, ExternalPlan, MAX_SAMPLE_TIMEOUT_S};
pub use entries::CasePlan;
pub use ident::{AUTO_MAX_MODES, IdentPlan, MIN_PERIOD_S, MIN_PERIODS, describe_pair};
pub use log::{DEFAULT_POSE_RATE_HZ, DEFAULT_SIGNAL_RATE_HZ, LogSettings};
pub use tune::TunePlan;

use crate::scene::{Backend, CaseKind, Expect, FieldPath, Issue, Scene};
use checks::{non_negative, open_unit, opt, positive, whole_samples};

/// `[sim]`, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimPlan {
    /// Control/sample period (s).
    pub dt_s: f64,
    /// Physics sub-steps per sample.
    pub substeps: usize,
    /// Seed of every random source.
    pub seed: u64,
    /// The scene's backend (`--backend` may override it at run time).
    pub backend: Backend,
    /// Work budget: closed-loop samples over every run (the command line's cap,
    /// [`budget::Limits::max_samples`], or the scene's `sim.max_samples` when lower).
    pub max_samples: u64,
    /// Whether the scene's `sim.max_samples` lowered the command line's cap.
    pub max_samples_lowered: bool,
}

/// A scene, fully checked: what every stage of the pipeline consumes.
#[derive(Debug, Clone)]
pub struct ScenePlan {
    /// The scene's description.
    pub description: Option<String>,
    /// Simulation settings.
    pub sim: SimPlan,
    /// The plant (arm, motor, delays, sensor seeded with `sim.seed`, sim).
    pub plant: PlantParams,
    /// The plant's nominal model: every analytic mode of the arm (over-damped ones as real
    /// pole/zero pairs), or the transfer function of the transfer-function form.
    pub nominal: PlantModel,
    /// The `[arm.beam]` link's own (continuum) modes, beside the chain's nominal ones; `None`
    /// for the other arm forms.
    pub continuum: Option<flexarm_plant::ContinuumModes>,
    /// The transfer-function form (`[arm] gain` with `[[arm.mode]]`): the plant *is* this
    /// model (equal to `nominal`), simulated by [`flexarm_plant::LinearTwin::from_model`] on
    /// the linear backend only; `plant.arm` is then a stand-in that nothing simulates.
    pub transfer_function: Option<PlantModel>,
    /// The identification experiment, when the scene asks for one.
    pub ident: Option<IdentPlan>,
    /// The controllers, in scene order.
    pub controllers: Vec<ControllerPlan>,
    /// The cases, in scene order.
    pub cases: Vec<CasePlan>,
    /// The expectation rules, in scene order (names checked).
    pub expectations: Vec<Expect>,
    /// What the log records: rates and encoding (`[log]`).
    pub log: LogSettings,
}

impl ScenePlan {
    /// Notes on how the loops are analysed, printed by `check`, `identify` and `run`: the
    /// nominal modes above the Nyquist frequency `π/dt` that the analysis of every continuous
    /// controller's loop leaves out (`flexarm_control::analysis::sampled_band`); empty when
    /// the analysis has the whole nominal model.
    #[must_use]
    pub fn notes(&self) -> Vec<String> {
        let continuous = self.controllers.iter().any(|c| {
            !matches!(
                c.tuning,
                Tuning::External(_) | Tuning::Lti(LtiPlan::Discrete(_))
            )
        });
        match flexarm_control::analysis::sampled_band(&self.nominal, self.sim.dt_s) {
            Ok(band) if continuous && band.omits() => vec![format!(
                "{band}; each continuous controller's stability verdict is certified for the \
                 full plant by small gain (`run --json`: designs[].analysis_omitted_modes), and \
                 analysed on the whole plant where it is not"
            )],
            _ => Vec::new(),
        }
    }

    /// The external controllers (name, command): what `--allow-external` permits.
    pub fn external_controllers(&self) -> impl Iterator<Item = (&str, &ExternalPlan)> {
        self.controllers.iter().filter_map(|c| match &c.tuning {
            Tuning::External(x) => Some((c.name.as_str(), x)),
            _ => None,
        })
    }

    /// Checks a parsed scene and builds its plan on `backend` (a `--backend` flag; `None`:
    /// the scene's `sim.backend`) within `limits` (the command line's): every range, cross-reference and model-level check (the
    /// plant crate's parameter validation, the nominal model); the limits that depend on the
    /// backend are checked against it, and `sim.backend` of the plan is it.
    ///
    /// The plan holds no design: `check_designs` is the design stage's check of the
    /// controllers (`ScenePlan::new` passes it), called with the controllers, the nominal
    /// model and `dt_s` after the expectations and before `[log]`, so that the first issue of
    /// a scene is the same whichever stage finds it.
    ///
    /// # Errors
    /// The first [`Issue`] found, naming the field.
    pub(crate) fn build(
        scene: &Scene,
        backend: Option<Backend>,
        limits: &budget::Limits,
        check_designs: impl FnOnce(&[ControllerPlan], &PlantModel, f64) -> Result<(), Issue>,
    ) -> Result<Self, Issue> {
        let mut sim = sim_plan(scene, limits)?;
        let given_by = match backend {
            Some(b) => {
                sim.backend = b;
                "--backend rapier"
            }
            None => "sim.backend",
        };
        count_limits(scene)?;
        let plant = plant_params(scene, &sim)?;
        let transfer_function = match arm::transfer_function(&scene.arm)? {
            Some((gain, modes)) => {
                if let Some(issue) = backend_issue(true, sim.backend, given_by) {
                    return Err(issue);
                }
                let model = PlantModel {
                    gain,
                    delay_s: plant.delay.total_s(),
                    motor: PolePair {
                        freq_rad_s: plant.motor.freq_rad_s,
                        damping: plant.motor.damping,
                    },
                    modes,
                };
                model.validate().map_err(|e| {
                    Issue::new(
                        FieldPath::key("arm").then("mode"),
                        format!("the transfer function is outside the model form: {e}"),
                    )
                })?;
                Some(model)
            }
            None => None,
        };
        let nominal = match &transfer_function {
            Some(m) => m.clone(),
            None => nominal_model(&plant, &scene.arm)?,
        };
        let continuum = arm::continuum_modes(&scene.arm, sim.backend)?;
        let ident = ident::ident_plan(scene, &sim, &nominal)?;
        let controllers = controllers::plans(scene, &nominal)?;
        let cases = entries::cases(scene, &sim)?;
        budget::loop_samples(
            &sim,
            cases.iter().map(|c| c.samples as u64).sum(),
            controllers.len(),
            FieldPath::key("sim").then("duration_s"),
        )?;
        if sim.backend == Backend::Rapier && transfer_function.is_none() {
            let record = ident.as_ref().map_or(0.0, |i| {
                i.excitation.periods as f64 * i.excitation.period_s / sim.dt_s
            });
            budget::rapier_time(
                plant.arm.segments.len(),
                sim.substeps,
                record
                    + cases.iter().map(|c| c.samples as f64).sum::<f64>()
                        * controllers.len() as f64,
                limits,
                FieldPath::key("sim").then("substeps"),
            )?;
        }
        let expectations = entries::expectations(scene)?;
        check_designs(&controllers, &nominal, sim.dt_s)?;
        let log = log::log_settings(&scene.log, sim.dt_s)?;
        Ok(Self {
            description: scene.description.clone(),
            sim,
            plant,
            nominal,
            continuum,
            transfer_function,
            ident,
            controllers,
            cases,
            expectations,
            log,
        })
    }

    /// Why this plan cannot run on `backend` (the transfer-function form on rapier), as an
    /// issue naming the field; `given_by` says where the backend came from.
    #[must_use]
    pub fn backend_issue(&self, backend: Backend, given_by: &str) -> Option<Issue> {
        backend_issue(self.transfer_function.is_some(), backend, given_by)
    }

    /// A fresh plant of this plan on `backend` with `params` (the plan's, possibly with
    /// another sensor seed): the rapier arm or linear twin of the arm, or the linear twin of
    /// the transfer function.
    ///
    /// # Errors
    /// [`crate::Error::Plant`] when the plant cannot be built, or for the transfer-function
    /// form on rapier.
    pub fn new_plant(
        &self,
        params: &PlantParams,
        backend: Backend,
    ) -> crate::Result<flexarm_plant::AnyPlant> {
        let what = "plant";
        self.require_backend(backend)?;
        match &self.transfer_function {
            None => flexarm_plant::AnyPlant::new(params, backend)
                .map_err(|e| crate::Error::plant(what, e)),
            Some(m) => flexarm_plant::AnyPlant::from_model(m, params)
                .map_err(|e| crate::Error::plant(what, e)),
        }
    }

    /// `Ok` when this plan can run on `backend`.
    ///
    /// # Errors
    /// [`crate::Error::Plant`] for the transfer-function form on rapier.
    pub fn require_backend(&self, backend: Backend) -> crate::Result<()> {
        if self.transfer_function.is_some() && backend == Backend::Rapier {
            return Err(crate::Error::plant(
                "plant",
                flexarm_plant::Error::NotRepresentable {
                    what: "the transfer-function form ([[arm.mode]]) on the rapier backend: \
                           it has no physical arm; use the linear backend"
                        .into(),
                },
            ));
        }
        Ok(())
    }

    /// Delays in whole samples: `(input, output)`.
    #[must_use]
    pub fn delay_samples(&self) -> (usize, usize) {
        let n = |x: f64| (x / self.sim.dt_s).round() as usize;
        (
            n(self.plant.delay.input_delay_s),
            n(self.plant.delay.output_delay_s),
        )
    }

    /// Samples simulated in closed loop, over every (controller, case) run.
    #[must_use]
    pub fn total_samples(&self) -> u64 {
        let per_controller: u64 = self.cases.iter().map(|c| c.samples as u64).sum();
        per_controller * self.controllers.len() as u64
    }
}

/// The transfer-function form runs on the linear backend only: an issue at `arm.mode`.
fn backend_issue(transfer_function: bool, backend: Backend, given_by: &str) -> Option<Issue> {
    (transfer_function && backend == Backend::Rapier).then(|| {
        Issue::new(
            FieldPath::key("arm").then("mode"),
            format!(
                "the transfer-function form (gain with [[arm.mode]]) has no physical arm: the \
                 rapier backend ({given_by}) cannot simulate it; use the linear backend \
                 (sim.backend = \"linear\")"
            ),
        )
    })
}

/// The counts that size everything else, checked first (before any allocation they drive).
fn count_limits(scene: &Scene) -> Result<(), Issue> {
    let (nc, nk) = (scene.controller.len(), scene.case.len());
    budget::at_most(
        nc as f64,
        budget::MAX_CONTROLLERS as f64,
        FieldPath::key("controller"),
        "the number of controllers",
    )?;
    budget::at_most(
        nk as f64,
        budget::MAX_CASES as f64,
        FieldPath::key("case"),
        "the number of cases",
    )?;
    budget::at_most(
        (nc * nk) as f64,
        budget::MAX_RUNS as f64,
        FieldPath::key("case"),
        "the number of (controller, case) runs",
    )
}

fn sim_plan(scene: &Scene, limits: &budget::Limits) -> Result<SimPlan, Issue> {
    let s = &scene.sim;
    let sim = |f: &str| FieldPath::key("sim").then(f);
    positive(s.dt_s, sim("dt_s"))?;
    if s.substeps < 1 {
        return Err(Issue::new(sim("substeps"), "is 0; must be ≥ 1"));
    }
    budget::at_most(
        f64::from(s.substeps),
        f64::from(budget::MAX_SUBSTEPS),
        sim("substeps"),
        "the number of physics sub-steps per sample",
    )?;
    if s.max_samples == Some(0) {
        return Err(Issue::new(sim("max_samples"), "is 0; must be ≥ 1"));
    }
    // The scene may lower the command line's cap, never raise it.
    let max_samples_lowered = s.max_samples.is_some_and(|m| m < limits.max_samples);
    let max_samples = s
        .max_samples
        .map_or(limits.max_samples, |m| m.min(limits.max_samples));
    if !(s.duration_s.is_finite() && s.duration_s > s.dt_s) {
        return Err(Issue::new(
            sim("duration_s"),
            format!("is {}; must be > dt_s = {}", s.duration_s, s.dt_s),
        ));
    }
    Ok(SimPlan {
        dt_s: s.dt_s,
        substeps: s.substeps as usize,
        seed: s.seed,
        backend: s.backend,
        max_samples,
        max_samples_lowered,
    })
}

fn plant_params(scene: &Scene, sim: &SimPlan) -> Result<PlantParams, Issue> {
    let arm = arm::arm_params(&scene.arm, sim.backend)?;
    let m = |f: &str| FieldPath::key("motor").then(f);
    positive(scene.motor.freq_rad_s, m("freq_rad_s"))?;
    open_unit(scene.motor.damping, m("damping"))?;
    opt(scene.motor.torque_limit_nm, m("torque_limit_nm"), positive)?;
    for (field, value) in [
        ("input_s", scene.delay.input_s),
        ("output_s", scene.delay.output_s),
    ] {
        let path = FieldPath::key("delay").then(field);
        non_negative(value, path.clone())?;
        budget::at_most(
            value / sim.dt_s,
            budget::MAX_DELAY_SAMPLES,
            path.clone(),
            &format!("the delay in samples of dt_s = {}", sim.dt_s),
        )?;
        whole_samples(value, sim.dt_s, path.clone())?;
        // Within rounding of zero samples but not zero: the delay line cannot hold it.
        if value > 0.0 && (value / sim.dt_s).round() < 1.0 {
            return Err(Issue::new(
                path,
                format!(
                    "is {value}; must be 0 or at least one sample of sim.dt_s = {}",
                    sim.dt_s
                ),
            ));
        }
    }
    let se = |f: &str| FieldPath::key("sensor").then(f);
    non_negative(scene.sensor.noise_std_rad_s, se("noise_std_rad_s"))?;
    opt(scene.sensor.quantum_rad_s, se("quantum_rad_s"), positive)?;
    let params = PlantParams {
        arm,
        motor: MotorParams {
            freq_rad_s: scene.motor.freq_rad_s,
            damping: scene.motor.damping,
            torque_limit_nm: scene.motor.torque_limit_nm,
        },
        delay: DelayParams {
            input_delay_s: scene.delay.input_s,
            output_delay_s: scene.delay.output_s,
        },
        sensor: SensorParams {
            noise_std_rad_s: scene.sensor.noise_std_rad_s,
            quantum_rad_s: scene.sensor.quantum_rad_s.unwrap_or(0.0),
            seed: scene.sim.seed,
        },
        sim: SimParams {
            dt_s: sim.dt_s,
            substeps: sim.substeps,
        },
    };
    params.validate().map_err(|e| {
        let message = e.to_string();
        Issue::new(plant_field(&message), scene_names(&message))
    })?;
    Ok(params)
}

/// The plant crate's parameter names that differ from the scene's: (plant name, section,
/// scene field).
const PLANT_RENAMED: [(&str, &str, &str); 2] = [
    ("input_delay_s", "delay", "input_s"),
    ("output_delay_s", "delay", "output_s"),
];

/// A plant-crate message with its parameter names as the scene spells them
/// (`delay.output_delay_s` → `delay.output_s`).
fn scene_names(message: &str) -> String {
    PLANT_RENAMED
        .iter()
        .fold(message.to_string(), |m, (name, section, field)| {
            m.replace(&format!("{section}.{name}"), &format!("{section}.{field}"))
                .replace(name, &format!("{section}.{field}"))
        })
}

/// The scene field a plant-crate message is about (its parameter names are the scene's field
/// names with a section prefix), else the `[arm]` table.
fn plant_field(message: &str) -> FieldPath {
    const FIELDS: [(&str, &str, &str); 8] = [
        ("input_delay_s", "delay", "input_s"),
        ("output_delay_s", "delay", "output_s"),
        ("dt_s", "sim", "dt_s"),
        ("substeps", "sim", "substeps"),
        ("noise_std_rad_s", "sensor", "noise_std_rad_s"),
        ("quantum_rad_s", "sensor", "quantum_rad_s"),
        ("torque_limit_nm", "motor", "torque_limit_nm"),
        ("freq_rad_s", "motor", "freq_rad_s"),
    ];
    FIELDS
        .iter()
        .find(|(name, _, _)| message.contains(name))
        .map_or_else(
            || FieldPath::key("arm"),
            |(_, section, field)| FieldPath::key(section).then(field),
        )
}

fn nominal_model(plant: &PlantParams, arm: &crate::scene::Arm) -> Result<PlantModel, Issue> {
    let nominal = LinearModel::new(plant)
        .and_then(|m| m.nominal_model())
        .map_err(|e| {
            Issue::new(
                FieldPath::key("arm"),
                format!("the arm has no valid nominal model: {e}"),
            )
        })?;
    // An undamped mode (ζ = 0, exactly: the plant crate clears round-off) is refused naming
    // what the scene wrote. The target and beam forms refuse a damping of 0 at their own
    // field; this is the physical form's joint dampers.
    let undamped = nominal.modes.iter().enumerate().find_map(|(k, m)| {
        if m.antiresonance_damping <= 0.0 {
            Some((k, "anti-resonance", m.antiresonance_rad_s))
        } else if m.resonance_damping <= 0.0 {
            Some((k, "resonance", m.resonance_rad_s))
        } else {
            None
        }
    });
    if let Some((k, which, freq)) = undamped {
        let all_zero = arm
            .segment
            .iter()
            .all(|s| s.joint_damping_nms_per_rad == 0.0);
        let field = if arm.segment.is_empty() {
            FieldPath::key("arm")
        } else if all_zero {
            FieldPath::key("arm")
                .then("segment")
                .index(0)
                .then("joint_damping_nms_per_rad")
        } else {
            FieldPath::key("arm").then("segment")
        };
        let cause = if all_zero && !arm.segment.is_empty() {
            "every joint_damping_nms_per_rad is 0".to_string()
        } else {
            format!("no damped joint moves in mode {}", k + 1)
        };
        return Err(Issue::new(
            field,
            format!(
                "{cause}: the nominal model's {which} {} at {freq:.4} rad/s has damping 0; every \
                 mode needs damping > 0{}",
                k + 1,
                arm::UNDAMPED_WHY
            ),
        ));
    }
    // Every mode is kept, over-damped ones (real pole/zero pairs of a long chain's stiffness-
    // proportional damping) included; the design states which it models (`design::ControllerDesign`).
    nominal.validate().map_err(|e| {
        Issue::new(
            FieldPath::key("arm"),
            format!("the arm's nominal model is outside the model form: {e}"),
        )
    })?;
    Ok(nominal)
}

/// The scenario of a case: a reference step, or a constant or sinusoidal input disturbance,
/// switched on at `start_s`.
pub(crate) fn case_scenario(
    kind: CaseKind,
    amplitude: f64,
    start_s: f64,
    freq: f64,
    duration_s: f64,
) -> Scenario {
    let (reference, disturbance) = match kind {
        CaseKind::Step => (Signal::Step { start_s, amplitude }, Signal::Zero),
        CaseKind::ConstantDisturbance => (Signal::Zero, Signal::Step { start_s, amplitude }),
        CaseKind::SineDisturbance => (
            Signal::Zero,
            Signal::Sine {
                start_s,
                amplitude,
                freq_rad_s: freq,
            },
        ),
    };
    Scenario {
        duration_s,
        reference,
        disturbance,
        divergence_bound: divergence_bound(amplitude),
    }
}

/// The divergence bound of a case: [`Scenario::DEFAULT_BOUND`] times the case's amplitude
/// (at least 1), so a stable loop driven by a large step is not called diverged — the
/// linear loop's signals scale with the amplitude.
pub(crate) fn divergence_bound(amplitude: f64) -> f64 {
    Scenario::DEFAULT_BOUND * amplitude.abs().max(1.0)
}
