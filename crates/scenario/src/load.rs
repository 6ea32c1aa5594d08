//! Loading a scene, what `flexarm check` runs: the file read and parsed ([`crate::scene`]),
//! its plan built and checked ([`crate::plan`]), and every controller designed once to
//! check it ([`crate::design`]). This stage sits above the design: the plan holds plain
//! data and imports no design.
//!
//! ```text
//! file ─ read_scene_text ─ Scene::parse ─ ScenePlan::build ─┬ sim, plant, nominal, ident,
//!                                                           │ controllers, cases, expect
//!                                                           ├ preflight: every controller
//!                                                           │   designed on the nominal model
//!                                                           │   (margins, verdict) with its
//!                                                           │   discrete controller at dt
//!                                                           └ log
//! any Issue ─ locate(text, file) ─▶ SceneError::Invalid "<file>:<line>:<col>: `<field>`: …"
//! ```
//!
//! The designs of the controllers whose model is known before the identification are kept
//! beside the plan ([`LoadedScene::designs`]): the pipeline reuses them
//! ([`crate::pipeline::RunOptions::designs`]) instead of designing again (a long discrete
//! transfer function's analysis takes seconds).

use std::path::{Path, PathBuf};

use flexarm_control::PlantModel;

use crate::design::{ControllerDesign, design_controller};
use crate::plan::budget::Limits;
use crate::plan::{ControllerPlan, ModelPlan, ScenePlan, Tuning};
use crate::scene::{Backend, FieldPath, Issue, Scene, SceneError, read_scene_text};

/// A scene file read, parsed and planned.
#[derive(Debug, Clone)]
pub struct LoadedScene {
    /// The file as given.
    pub path: PathBuf,
    /// Its text (attached to the log).
    pub text: String,
    /// The parsed format.
    pub scene: Scene,
    /// The plan.
    pub plan: ScenePlan,
    /// The load stage's designs, per controller of the plan: `Some` for each one designed
    /// on the nominal model and not tuned (what the pipeline would design again), `None`
    /// for an `identified` or tuned one.
    pub designs: Vec<Option<ControllerDesign>>,
}

impl LoadedScene {
    /// Reads, parses and plans a scene file.
    ///
    /// # Errors
    /// [`SceneError::Io`] if it cannot be read; [`SceneError::Invalid`] with `file:line:col`
    /// and the field for any syntax, range, cross-reference or model-level problem.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = read_scene_text(path)?;
        Self::from_text(text, path)
    }

    /// Parses and plans scene text; `path` names the file in messages.
    ///
    /// # Errors
    /// As [`LoadedScene::load`].
    pub fn from_text(text: String, path: &Path) -> Result<Self, SceneError> {
        Self::from_text_inner(text, path, None)
    }

    /// [`LoadedScene::load`] for a run on `backend` (a `--backend` flag; `None`: the
    /// scene's own `sim.backend`): the backend-dependent checks (the segment limits, the
    /// transfer-function form's refusal of rapier) are those of the backend that will run,
    /// and the plan's `sim.backend` is it.
    ///
    /// # Errors
    /// As [`LoadedScene::load`].
    pub fn load_on(path: &Path, backend: Option<Backend>) -> Result<Self, SceneError> {
        let text = read_scene_text(path)?;
        Self::from_text_inner(text, path, backend)
    }

    /// [`LoadedScene::from_text`] for a run on `backend`, as [`LoadedScene::load_on`].
    ///
    /// # Errors
    /// As [`LoadedScene::load`].
    pub fn from_text_on(
        text: String,
        path: &Path,
        backend: Option<Backend>,
    ) -> Result<Self, SceneError> {
        Self::from_text_inner(text, path, backend)
    }

    /// Checks that the scene can run on `backend` (a `--backend` override): the
    /// transfer-function form refuses rapier, located at its `[[arm.mode]]`.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] with `file:line:col` and the field.
    pub fn check_backend(&self, backend: Backend) -> Result<(), SceneError> {
        match self.plan.backend_issue(backend, "--backend rapier") {
            Some(issue) => Err(issue.locate(&self.text, &self.path)),
            None => Ok(()),
        }
    }

    /// [`LoadedScene::load`] with the command line's options: the backend that will run
    /// and the limits that protect the machine ([`LoadOptions`]). Every command that plans
    /// a scene loads it through this (or [`LoadedScene::from_text_with`]).
    ///
    /// # Errors
    /// As [`LoadedScene::load`]; a scene beyond `options.limits` names the field, the
    /// estimate and the flag that raises the limit.
    pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Self, SceneError> {
        let text = read_scene_text(path)?;
        Self::from_text_with(text, path, options)
    }

    /// [`LoadedScene::from_text`] with the command line's options, as
    /// [`LoadedScene::load_with`].
    ///
    /// # Errors
    /// As [`LoadedScene::load_with`].
    pub fn from_text_with(
        text: String,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<Self, SceneError> {
        let scene = Scene::parse(&text, path)?;
        let mut designs = Vec::new();
        let plan = ScenePlan::build(
            &scene,
            options.backend,
            &options.limits,
            |c, nominal, dt_s| {
                designs = preflight(c, nominal, dt_s)?;
                Ok(())
            },
        )
        .map_err(|issue| issue.locate(&text, path))?;
        Ok(Self {
            path: path.to_path_buf(),
            text,
            scene,
            plan,
            designs,
        })
    }

    fn from_text_inner(
        text: String,
        path: &Path,
        backend: Option<Backend>,
    ) -> Result<Self, SceneError> {
        Self::from_text_with(
            text,
            path,
            &LoadOptions {
                backend,
                limits: Limits::default(),
            },
        )
    }
}

/// What the command line decides about loading a scene: the backend that will run and the
/// limits that protect the machine (a scene cannot raise them).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LoadOptions {
    /// `--backend` (`None`: the scene's `sim.backend`).
    pub backend: Option<Backend>,
    /// `--max-samples`, `--max-rapier-cpu-s` (default: [`Limits::default`]).
    pub limits: Limits,
}

impl ScenePlan {
    /// Checks a parsed scene and builds its plan, including the model-level checks: the
    /// plant crate's parameter validation, the nominal model, and every design (with its
    /// margins, stability verdict and discrete controller) that does not wait for the
    /// identification.
    ///
    /// # Errors
    /// The first [`Issue`] found, naming the field.
    pub fn new(scene: &Scene) -> Result<Self, Issue> {
        Self::on_backend(scene, None)
    }

    /// [`ScenePlan::new`] for a run on `backend` (a `--backend` flag; `None`: the scene's
    /// `sim.backend`): the limits that depend on the backend are checked against it, and
    /// `sim.backend` of the plan is it.
    ///
    /// # Errors
    /// As [`ScenePlan::new`].
    pub fn on_backend(scene: &Scene, backend: Option<Backend>) -> Result<Self, Issue> {
        Self::build(scene, backend, &Limits::default(), |c, nominal, dt_s| {
            preflight(c, nominal, dt_s).map(drop)
        })
    }
}

/// Designs every controller on the nominal model, analyses it and builds its discrete
/// controller at `dt_s`, so that `check` finds an infeasible design (an `identified`
/// controller too: the nominal model is the model the identification recovers). Returns,
/// per controller, the design the pipeline would make again: `Some` for one on the nominal
/// (or an explicit) model that is not tuned, `None` otherwise.
fn preflight(
    plans: &[ControllerPlan],
    nominal: &PlantModel,
    dt_s: f64,
) -> Result<Vec<Option<ControllerDesign>>, Issue> {
    plans
        .iter()
        .map(|c| {
            delay_designable(c, nominal.delay_s)?;
            let issue = |e: crate::Error| {
                Issue::new(
                    e.field()
                        .cloned()
                        .unwrap_or_else(|| FieldPath::key("controller").index(c.index)),
                    e.to_string(),
                )
            };
            let designed = design_controller(c, nominal, Some(nominal), dt_s).map_err(issue)?;
            // An external controller is a program: the check never starts it.
            if !matches!(c.tuning, Tuning::External(_)) {
                designed.controller(dt_s).map_err(issue)?;
            }
            Ok((c.model != ModelPlan::Identified && c.tune.is_none()).then_some(designed))
        })
        .collect()
}

/// The proposed and baseline designs need a model delay `T̂d > 0` (the predictor's delay,
/// the baseline's dead time): `delay_hat_s = 0` is refused there, and so is a zero total
/// plant delay when the controller takes the plant's (no `delay_hat_s`), each naming the
/// field the scene wrote.
fn delay_designable(c: &ControllerPlan, plant_delay_s: f64) -> Result<(), Issue> {
    let kind = match c.tuning {
        Tuning::Proposed(_) => "proposed",
        Tuning::Baseline(_) => "baseline",
        _ => return Ok(()),
    };
    let index = c.index;
    match c.delay_hat_s {
        Some(td) if td <= 0.0 => Err(Issue::new(
            FieldPath::key("controller")
                .index(index)
                .then("delay_hat_s"),
            format!(
                "is 0; must be > 0 for kind = \"{kind}\": its design needs a model delay \
                 (controller `{}`)",
                c.name
            ),
        )),
        None if plant_delay_s == 0.0 => Err(Issue::new(
            FieldPath::key("delay"),
            format!(
                "the total delay input_s + output_s is 0 s, and controller[{index}] `{}` \
                 (kind = \"{kind}\") is designed with the plant's delay: its design needs a \
                 model delay > 0; give [delay] a delay of at least one sample, or the \
                 controller delay_hat_s > 0",
                c.name
            ),
        )),
        _ => Ok(()),
    }
}
