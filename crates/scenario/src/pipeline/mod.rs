//! The scenario pipeline: a [`ScenePlan`] → identification → designs → closed-loop runs →
//! metrics → expectations; observers (the MCAP log) hear of it through [`Observer`].
//!
//! ```text
//! ScenePlan ─ plant: PlantParams, nominal: PlantModel (made once, by the plan)
//!   │   ident: IdentPlan ─ fresh plant ─ multisine experiment ─ FRF ─ fit ─▶ Identified
//!   │                                                                   Comparison (vs nominal)
//!   ├─ controllers ─ model (identified | nominal | explicit) + overrides
//!   │        ─▶ SmithDesign / BaselineTuning ─▶ margins + stability on the nominal model
//!   ├─ cases × controllers ─ fresh plant, closed loop at dt (RunOptions::threads, ordered):
//!   │        y ─▶ controller.step(r, y) ─▶ u ─(+ d)─▶ plant.step ─▶ y   (divergence guard)
//!   │        ─▶ Metrics (settling, overshoot, rise, IAE | peak, recovery, residual; stability)
//!   └─ expectations ─▶ Expectation { name, metric, check (typed), ok }
//! ```
//!
//! **Timing.** At `t_k = k·dt` the controller gets `r(t_k)` and the measurement `y_k` (the
//! plant's output of the previous step, `y_0 = 0`), returns `u_k`, and `u_k + d(t_k)` goes
//! into [`flexarm_plant::Plant::step`], which returns `y_{k+1}` — the timing of
//! [`flexarm_control::sim::LinearLoop`], so the linear twin reproduces it exactly.
//!
//! **Stability** of a run: the exact-delay verdict of the loop on the nominal model
//! ([`ControllerDesign::analysis`]; an external controller has none) and no divergence (every value finite and below
//! [`flexarm_control::sim::Scenario::DEFAULT_BOUND`] times the case's amplitude, when that is over 1) and no growing oscillation (the deviation over the last window is
//! not more than [`GROWTH_FACTOR`] times the one over the window before).
//!
//! **Determinism.** Every random source is seeded from the scene; each run has its own plant
//! and controller, so the parallel schedule does not change any number.

mod case;
mod expect;
mod ident_table;
mod identify;
mod json;
mod metrics;
mod observer;

use std::sync::Mutex;

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use flexarm_plant::Backend;

pub use case::{RunResult, STREAMED_TRACE_SAMPLES, run_case, run_case_logged};
pub use expect::{Check, Expectation, Op, check_expectations};
pub use ident_table::{IdentTable, ModeRow, ParameterRow, ROUND_OFF_REL};
pub use identify::reference::References;
pub use identify::{IdentOutcome, identify};
pub use json::{
    design_json, design_modes_json, design_modes_summary, expectation_json, identification_json,
    model_json, relative_error_json, run_json,
};
pub use metrics::Metrics;
pub use observer::{Observer, ObserverError, RunRecorder, RunStart, Streams, run_kind};

use crate::design::{ControllerDesign, design_controller};
use crate::error::{Error, Result};
use crate::plan::ScenePlan;

/// A run is "growing" when its deviation over the last window exceeds this factor times the
/// deviation over the window before (and [`GROWTH_FLOOR`] times the case amplitude).
pub const GROWTH_FACTOR: f64 = 1.25;

/// Deviations below this fraction of the case amplitude never count as growth.
pub const GROWTH_FLOOR: f64 = 1e-3;

/// Length of the "last window" of residual and growth metrics (s), at most a quarter of the run.
pub const RESIDUAL_WINDOW_S: f64 = 10.0;

/// Default rate at which arm poses are kept for the log (Hz); the plan's
/// [`LogSettings::pose_rate_hz`](crate::plan::LogSettings) decides.
pub const POSE_RATE_HZ: f64 = crate::plan::DEFAULT_POSE_RATE_HZ;

/// At most this many (controller, case) runs are streamed to a log, each in its own thread;
/// a scene with more runs simulates them on the worker pool, keeps their samples and
/// replays them into the log afterwards (memory then grows with the duration).
pub const MAX_STREAMED_RUNS: usize = 64;

/// How often (in samples) a run reports progress (it looks at the stop flag every sample).
pub(crate) const TICK_SAMPLES: usize = 1000;

/// Options of [`run_scene`] beyond the scene itself.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Backend override (`--backend`); the scene's `sim.backend` otherwise.
    pub backend: Option<Backend>,
    /// Worker threads for the (controller, case) runs (0 or 1: sequential).
    pub threads: usize,
    /// When set (Ctrl-C), running loops stop at the next tick and no new run starts.
    pub stop: Option<&'a AtomicBool>,
    /// Called with the number of samples just simulated (progress bar).
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Called when a stage starts (progress bar); runs are announced from the worker thread
    /// that starts them.
    pub phase: Option<&'a (dyn Fn(Phase<'_>) + Sync)>,
    /// Report the runs to this observer while they are simulated (the MCAP log streams the
    /// identification samples, every run's loop signals and poses, in log-time order; see
    /// [`Observer`]). Every (controller, case) run then has its own thread (`threads` is
    /// ignored) and the runs' poses are not kept in the results (beyond
    /// [`MAX_STREAMED_RUNS`] runs: the pool, then [`Observer::runs_finished`]). The log's
    /// metadata and attachments are written afterwards by [`crate::logging::finish`] /
    /// [`crate::logging::write_records`].
    pub log: Option<&'a Mutex<dyn Observer + 'a>>,
    /// The user allowed external controllers (`--allow-external`): their programs run in
    /// this folder (the scene file's). `None`: a scene with one is refused before any work.
    pub external_dir: Option<&'a std::path::Path>,
    /// The load stage's designs of this same plan ([`crate::LoadedScene::designs`]): each
    /// `Some` is used instead of designing that controller again. Empty: every controller
    /// is designed.
    pub designs: &'a [Option<ControllerDesign>],
}

/// A stage of [`run_scene`], announced through [`RunOptions::phase`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase<'a> {
    /// The identification experiment and fit (only when the scene has one).
    Identification,
    /// Designing every controller.
    Design,
    /// One closed-loop run started: `index` of `total` (0-based, controller-major).
    Run {
        /// The controller's name.
        controller: &'a str,
        /// The case's name.
        case: &'a str,
        /// Index of the run.
        index: usize,
        /// Number of runs.
        total: usize,
    },
}

impl std::fmt::Display for Phase<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Identification => f.write_str("identification"),
            Self::Design => f.write_str("design"),
            Self::Run {
                controller,
                case,
                index,
                total,
            } => write!(f, "run {}/{total}: {controller} × {case}", index + 1),
        }
    }
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("backend", &self.backend)
            .field("threads", &self.threads)
            .field("log", &self.log.is_some())
            .field("external_dir", &self.external_dir)
            .finish_non_exhaustive()
    }
}

/// Everything a scene run produced.
#[derive(Debug, Clone)]
pub struct SceneRun {
    /// Nominal and identified models.
    pub ident: IdentOutcome,
    /// The designed controllers, in scene order.
    pub designs: Vec<ControllerDesign>,
    /// The runs, controller-major (every case of the first controller, then the next …).
    pub runs: Vec<RunResult>,
    /// The checked expectations.
    pub expectations: Vec<Expectation>,
    /// The backend used.
    pub backend: Backend,
    /// Ctrl-C stopped the run early.
    pub interrupted: bool,
}

impl SceneRun {
    /// Every expectation holds (and the run was not interrupted).
    #[must_use]
    pub fn all_ok(&self) -> bool {
        !self.interrupted && self.expectations.iter().all(|e| e.ok)
    }
}

/// Designs every controller of a plan from an identification outcome, each as
/// [`design_one`] (reusing the load stage's designs `pre` of the same plan, see
/// [`RunOptions::designs`]). `stop` is polled between controllers and by a scene's tuning
/// before every evaluation: `Ok(None)` when it was raised.
///
/// # Errors
/// As [`design_controller`].
pub fn design_all(
    plan: &ScenePlan,
    ident: &IdentOutcome,
    pre: &[Option<ControllerDesign>],
    stop: Option<&AtomicBool>,
) -> Result<Option<Vec<ControllerDesign>>> {
    let mut designs = Vec::with_capacity(plan.controllers.len());
    for index in 0..plan.controllers.len() {
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            return Ok(None);
        }
        match design_one_with_stop(plan, ident, pre, index, stop) {
            Ok(d) => designs.push(d),
            Err(Error::Tune {
                cause: flexarm_tune::Error::Interrupted,
                ..
            }) => return Ok(None),
            Err(e) => return Err(e),
        }
    }
    Ok(Some(designs))
}

/// Designs the plan's controller number `index` as [`design_all`] (and so the run) does:
/// tuned when the scene asks for it, else `pre[index]` when the load stage kept that design
/// of this same plan ([`crate::LoadedScene::designs`]; `&[]`: none), else from its plan.
///
/// # Errors
/// As [`design_controller`]; [`Error::Export`] for an `index` out of range.
pub fn design_one(
    plan: &ScenePlan,
    ident: &IdentOutcome,
    pre: &[Option<ControllerDesign>],
    index: usize,
) -> Result<ControllerDesign> {
    design_one_with_stop(plan, ident, pre, index, None)
}

/// [`design_one`], its tuning (if any) ended by `stop` ([`flexarm_tune::tune_with_stop`]).
///
/// # Errors
/// As [`design_one`]; [`Error::Tune`] with [`flexarm_tune::Error::Interrupted`] once `stop`
/// is raised during a tuning.
pub fn design_one_with_stop(
    plan: &ScenePlan,
    ident: &IdentOutcome,
    pre: &[Option<ControllerDesign>],
    index: usize,
    stop: Option<&AtomicBool>,
) -> Result<ControllerDesign> {
    let Some(c) = plan.controllers.get(index) else {
        return Err(Error::Export {
            message: format!("no controller number {index}"),
        });
    };
    let identified = ident.identified.as_ref().map(|i| &i.model);
    Ok(match &c.tune {
        // `tune = { … }`: the tuned parameters, designed as any controller.
        Some(t) => {
            let dt_s = plan.sim.dt_s;
            let tuned = crate::tune::tune_controller(c, t, &ident.nominal, identified, dt_s, stop)?;
            let mut d = design_controller(&tuned.plan, &ident.nominal, identified, plan.sim.dt_s)?;
            d.tuned = Some(Box::new(tuned));
            d
        }
        None => match pre.get(index) {
            Some(Some(d)) => d.clone(),
            _ => design_controller(c, &ident.nominal, identified, plan.sim.dt_s)?,
        },
    })
}

/// Runs a whole scene: identify, design, every (controller, case) in closed loop, metrics,
/// expectations. Writing the log is [`crate::logging::write`]. A raised `options.stop` ends the
/// stage in progress (experiment, design, loops) and returns an interrupted run.
///
/// # Errors
/// Plant, identification, design or construction failures (a diverging loop is a result).
pub fn run_scene(plan: &ScenePlan, options: &RunOptions<'_>) -> Result<SceneRun> {
    if options.external_dir.is_none()
        && let Some((c, x)) = plan.external_controllers().next()
    {
        return Err(Error::ExternalNotAllowed {
            controller: c.to_owned(),
            command: x.command_line(),
        });
    }
    let backend = options.backend.unwrap_or(plan.sim.backend);
    let interrupted = |ident: IdentOutcome| SceneRun {
        ident,
        designs: Vec::new(),
        runs: Vec::new(),
        expectations: Vec::new(),
        backend,
        interrupted: true,
    };
    let announce = |p: Phase<'_>| {
        if let Some(phase) = options.phase {
            phase(p);
        }
    };
    if plan.ident.is_some() {
        announce(Phase::Identification);
    }
    let Some(ident) = identify(plan, backend, options.stop)? else {
        return Ok(interrupted(IdentOutcome::nominal_only(
            plan.nominal.clone(),
        )));
    };
    announce(Phase::Design);
    let Some(designs) = design_all(plan, &ident, options.designs, options.stop)? else {
        return Ok(interrupted(ident));
    };
    let jobs: Vec<(usize, usize)> = (0..designs.len())
        .flat_map(|c| (0..plan.cases.len()).map(move |k| (c, k)))
        .collect();
    let results: Vec<Mutex<Option<Result<RunResult>>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    // The first failed run (e.g. an external program that crashed) ends the scene: no new
    // run starts, and its error is returned.
    let failed = AtomicBool::new(false);
    let stopped = || options.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let worker = || {
        loop {
            let j = next.fetch_add(1, Ordering::Relaxed);
            let Some(&(c, k)) = jobs.get(j) else { break };
            if stopped() || failed.load(Ordering::Relaxed) {
                break;
            }
            announce(Phase::Run {
                controller: &designs[c].name,
                case: &plan.cases[k].name,
                index: j,
                total: jobs.len(),
            });
            let r = run_case_logged(
                plan,
                backend,
                &designs[c],
                &plan.cases[k],
                options,
                &plan.log,
                None,
            );
            if r.is_err() {
                failed.store(true, Ordering::Relaxed);
            }
            if let Ok(mut slot) = results[j].lock() {
                *slot = Some(r);
            }
        }
    };
    let threads = options.threads.clamp(1, jobs.len().max(1));
    let streaming = options.log.filter(|_| jobs.len() <= MAX_STREAMED_RUNS);
    if let Some(sink) = streaming {
        stream_runs(
            plan, backend, &ident, &designs, &jobs, &results, options, sink,
        )?;
    } else if threads == 1 {
        worker();
    } else {
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(worker);
            }
        });
    }
    let mut runs = Vec::with_capacity(jobs.len());
    let mut interrupted = false;
    for slot in results {
        let value = slot.into_inner().map_err(|_| Error::ThreadPanicked)?;
        match value {
            Some(r) => {
                let r = r?;
                interrupted |= r.interrupted;
                runs.push(r);
            }
            None => interrupted = true,
        }
    }
    if interrupted && !stopped() {
        return Err(Error::Incomplete);
    }
    if let (Some(observer), None) = (options.log, streaming) {
        let mut guard = observer.lock().map_err(|_| Error::ThreadPanicked)?;
        guard
            .runs_finished(plan, &ident, &designs, &runs, options.stop)
            .map_err(|cause| Error::Log {
                path: "(log stream)".into(),
                cause,
            })?;
    }
    let expectations = check_expectations(plan, &runs);
    Ok(SceneRun {
        ident,
        designs,
        runs,
        expectations,
        backend,
        interrupted,
    })
}

/// The streaming schedule: one recorder per run, every run in its own thread, the
/// observer's delivery (the log's merge) in this thread.
#[allow(clippy::too_many_arguments)]
fn stream_runs(
    plan: &ScenePlan,
    backend: Backend,
    ident: &IdentOutcome,
    designs: &[ControllerDesign],
    jobs: &[(usize, usize)],
    results: &[Mutex<Option<Result<RunResult>>>],
    options: &RunOptions<'_>,
    observer: &Mutex<dyn Observer + '_>,
) -> Result<()> {
    let log_error = |cause| Error::Log {
        path: "(log stream)".into(),
        cause,
    };
    let mut guard = observer.lock().map_err(|_| Error::ThreadPanicked)?;
    let Streams { recorders, deliver } = guard
        .runs_started(plan, ident, jobs.len())
        .map_err(log_error)?;
    if recorders.len() != jobs.len() {
        return Err(log_error(
            format!(
                "the observer returned {} recorders for {} runs",
                recorders.len(),
                jobs.len()
            )
            .into(),
        ));
    }
    let delivered = std::thread::scope(|s| {
        for ((j, &(c, k)), recorder) in jobs.iter().enumerate().zip(recorders) {
            let (design, case, slot) = (&designs[c], &plan.cases[k], &results[j]);
            s.spawn(move || {
                if options.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                    return;
                }
                let r = run_case_logged(
                    plan,
                    backend,
                    design,
                    case,
                    options,
                    &plan.log,
                    Some((recorder, j)),
                );
                if let Ok(mut slot) = slot.lock() {
                    *slot = Some(r);
                }
            });
        }
        deliver()
    });
    delivered.map_err(log_error)
}
