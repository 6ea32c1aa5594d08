//! [`LogObserver`]: the pipeline's [`Observer`] on top of a [`LogSink`]. Streamed runs get
//! one [`RunLogger`] each (through a [`SourceWriter`]), the identification record its own
//! producer, and the delivery is the log-time [`merge`] into the sink; runs handed over
//! finished are replayed ([`super::replay`]).

use std::sync::atomic::AtomicBool;

use flexarm_control::sim::Sample;
use flexarm_log::{LogSink, RunInfo, RunLogger, SourceWriter, log_identification, merge, source};
use nalgebra::Isometry3;

use super::{encoding, replay, run_log_options};
use crate::design::ControllerDesign;
use crate::pipeline::{
    IdentOutcome, Observer, ObserverError, RunRecorder, RunResult, RunStart, Streams,
};
use crate::plan::ScenePlan;

/// Streams what [`run_scene`](crate::pipeline::run_scene) reports into a [`LogSink`] (the
/// MCAP file, a live view, or a [`Tee`](flexarm_log::Tee) of them).
pub struct LogObserver<'s> {
    sink: &'s mut (dyn LogSink + 's),
}

impl std::fmt::Debug for LogObserver<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogObserver").finish_non_exhaustive()
    }
}

impl<'s> LogObserver<'s> {
    /// An observer writing into `sink`.
    pub fn new(sink: &'s mut (dyn LogSink + 's)) -> Self {
        Self { sink }
    }
}

/// One run's recorder: the source until the run starts, then its [`RunLogger`].
enum RunSource<'p> {
    Waiting(SourceWriter, &'p ScenePlan),
    Logging(Box<RunLogger>),
    Done,
}

struct Recorder<'p>(RunSource<'p>);

impl RunRecorder for Recorder<'_> {
    fn started(&mut self, run: &RunStart<'_>) -> Result<(), ObserverError> {
        let RunSource::Waiting(out, plan) = std::mem::replace(&mut self.0, RunSource::Done) else {
            return Err("the run's recorder was started twice".into());
        };
        let info = RunInfo {
            controller: run.controller,
            case: run.case,
            kind: run.kind,
            signal_names: run.signal_names,
            index: run.index,
        };
        let options = run_log_options(&plan.log, plan.plant.sim.dt_s);
        self.0 = RunSource::Logging(Box::new(RunLogger::new(out, &info, &plan.plant, &options)?));
        Ok(())
    }

    fn sample(&mut self, sample: &Sample<'_>) {
        if let RunSource::Logging(log) = &mut self.0 {
            log.sample(sample);
        }
    }

    fn wants_pose(&self, k: usize) -> bool {
        match &self.0 {
            RunSource::Logging(log) => log.wants_pose(k),
            _ => false,
        }
    }

    fn pose(&mut self, t_s: f64, world_from_bodies: &[Isometry3<f64>]) {
        if let RunSource::Logging(log) = &mut self.0 {
            log.pose(t_s, world_from_bodies);
        }
    }

    fn finished(self: Box<Self>) {
        if let RunSource::Logging(log) = self.0 {
            log.finish();
        }
    }
}

impl Observer for LogObserver<'_> {
    fn runs_started<'o>(
        &'o mut self,
        plan: &'o ScenePlan,
        ident: &'o IdentOutcome,
        runs: usize,
    ) -> Result<Streams<'o>, ObserverError> {
        let mut readers = Vec::with_capacity(runs + 1);
        let identification = ident.record.as_ref().map(|rec| {
            let (w, r) = source();
            readers.push(r);
            (w, rec)
        });
        let mut recorders: Vec<Box<dyn RunRecorder + 'o>> = Vec::with_capacity(runs);
        for _ in 0..runs {
            let (w, r) = source();
            readers.push(r);
            recorders.push(Box::new(Recorder(RunSource::Waiting(w, plan))));
        }
        let encoding = encoding(plan.log.encoding);
        let sink = &mut *self.sink;
        let deliver = Box::new(move || {
            std::thread::scope(|s| {
                if let Some((w, rec)) = identification {
                    s.spawn(move || log_identification(w, rec, encoding));
                }
                merge(readers, sink)
            })
            .map(drop)
            .map_err(|e| Box::new(e) as ObserverError)
        });
        Ok(Streams { recorders, deliver })
    }

    fn runs_finished(
        &mut self,
        plan: &ScenePlan,
        ident: &IdentOutcome,
        designs: &[ControllerDesign],
        runs: &[RunResult],
        stop: Option<&AtomicBool>,
    ) -> Result<(), ObserverError> {
        replay(plan, ident, designs, runs, &mut *self.sink, stop)
            .map(drop)
            .map_err(|e| Box::new(e) as ObserverError)
    }
}
