//! What the pipeline reports while a scene runs, to whoever listens (the MCAP log, through
//! the scenario crate's adapter in `crate::logging`; a live view): the pipeline owns this
//! trait and knows nothing of the log.
//!
//! ```text
//! run_scene ── ≤ MAX_STREAMED_RUNS runs ─▶ Observer::runs_started(plan, ident, n)
//!                                            ─▶ Streams { recorders: one per run, deliver }
//!              each run, in its own thread:   recorder.started(run) · sample(s) · pose(..) · finished()
//!              this thread:                   deliver() (returns when every recorder is done)
//!          └─ more runs (the worker pool) ─▶ Observer::runs_finished(plan, ident, designs, runs)
//! ```
//! A recorder dropped without [`RunRecorder::finished`] (a run stopped before it started, or
//! failed) ends its stream all the same.

use flexarm_control::sim::Sample;
use nalgebra::Isometry3;

use super::{IdentOutcome, RunResult};
use crate::design::{ControllerDesign, DesignKind};
use crate::plan::ScenePlan;

/// An observer's failure (boxed: the pipeline does not know the observer's error type).
pub type ObserverError = Box<dyn std::error::Error + Send + Sync>;

/// One closed-loop run as its recorder sees it when it starts.
#[derive(Debug, Clone, Copy)]
pub struct RunStart<'a> {
    /// The controller's name.
    pub controller: &'a str,
    /// The case's name.
    pub case: &'a str,
    /// The controller's kind ([`run_kind`]).
    pub kind: &'static str,
    /// Names of the controller's internal signals (the values of [`Sample::signals`]).
    pub signal_names: &'a [&'a str],
    /// Index of the run (controller-major, 0-based).
    pub index: usize,
}

/// Receives one run's samples and poses, in the run's own thread.
pub trait RunRecorder: Send {
    /// The run starts (its controller is built).
    ///
    /// # Errors
    /// The recorder refuses the run (the run then fails with this error).
    fn started(&mut self, run: &RunStart<'_>) -> Result<(), ObserverError>;
    /// One closed-loop sample.
    fn sample(&mut self, sample: &Sample<'_>);
    /// Whether the recorder wants the bodies' poses of sample `k`.
    fn wants_pose(&self, k: usize) -> bool;
    /// The bodies' world poses (hub first) at `t_s`.
    fn pose(&mut self, t_s: f64, world_from_bodies: &[Isometry3<f64>]);
    /// The run ended (also when it diverged or was stopped).
    fn finished(self: Box<Self>);
}

/// What [`Observer::runs_started`] returns: one recorder per run, and the delivery that the
/// pipeline runs in its own thread while the runs are simulated.
pub struct Streams<'o> {
    /// One recorder per run, in the order of the runs.
    pub recorders: Vec<Box<dyn RunRecorder + 'o>>,
    /// Delivers what the recorders (and the identification record) produce; returns when
    /// every recorder has finished or been dropped.
    pub deliver: Box<dyn FnOnce() -> Result<(), ObserverError> + 'o>,
}

impl std::fmt::Debug for Streams<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Streams")
            .field("recorders", &self.recorders.len())
            .finish_non_exhaustive()
    }
}

/// Listens to [`run_scene`](super::run_scene) (through
/// [`RunOptions::log`](super::RunOptions::log)).
pub trait Observer: Send {
    /// The identification is done and `runs` closed-loop runs start, each streamed while it
    /// is simulated.
    ///
    /// # Errors
    /// The observer cannot take the runs (the scene run then fails).
    fn runs_started<'o>(
        &'o mut self,
        plan: &'o ScenePlan,
        ident: &'o IdentOutcome,
        runs: usize,
    ) -> Result<Streams<'o>, ObserverError>;

    /// The runs were simulated without streaming (more than
    /// [`MAX_STREAMED_RUNS`](super::MAX_STREAMED_RUNS)): here they are, finished. A raised
    /// `stop` may leave out the runs not handed over yet.
    ///
    /// # Errors
    /// What the observer reports.
    fn runs_finished(
        &mut self,
        plan: &ScenePlan,
        ident: &IdentOutcome,
        designs: &[ControllerDesign],
        runs: &[RunResult],
        stop: Option<&std::sync::atomic::AtomicBool>,
    ) -> Result<(), ObserverError>;
}

/// The kind of a controller as observers name it (`Proposed`, `Baseline`, `Pid`, `Lti`,
/// `External`; the log's schema `flexarm.LoopSignals.<kind>`).
#[must_use]
pub fn run_kind(kind: &DesignKind) -> &'static str {
    match kind {
        DesignKind::Proposed(_) => "Proposed",
        DesignKind::Baseline(_) => "Baseline",
        DesignKind::Pid(_) => "Pid",
        DesignKind::ContinuousLti(_) | DesignKind::DiscreteLti(_) => "Lti",
        DesignKind::External(_) => "External",
    }
}
