//! One (controller, case) run on a fresh plant: the workspace's one closed loop
//! ([`flexarm_control::sim::run_closed_loop`], whose divergence convention keeps finite
//! samples only), arm poses at the plan's log pose rate, progress every
//! [`TICK_SAMPLES`](super::TICK_SAMPLES) samples and the stop flag every sample (one relaxed
//! load: a slow sample — an external controller answering in 50 ms, a stiff rapier arm —
//! must not delay an interrupt by a thousand of them), then the metrics. With a
//! [`RunRecorder`] the loop signals and poses go to the observer (the log) as they are
//! produced (and the poses are not kept in the result).

use std::ops::ControlFlow;
use std::sync::atomic::Ordering;

use flexarm_control::sim::{Keep, Outcome, SimResult, run_closed_loop_observed};
use flexarm_plant::Backend;

use super::metrics::{Metrics, MetricsStream};
use super::observer::{RunRecorder, RunStart, run_kind};
use super::{RunOptions, TICK_SAMPLES};
use crate::design::ControllerDesign;
use crate::error::{Error, Result};
use crate::plan::{CasePlan, LogSettings, ScenePlan};
use crate::scene::CaseKind;

/// At most this many samples are kept in [`RunResult::sim`] of a run that streamed its log
/// (evenly strided, see [`Keep::AtMost`]).
pub const STREAMED_TRACE_SAMPLES: usize = 8192;

/// One (controller, case) run: the samples and what came out of them.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Controller name.
    pub controller: String,
    /// Case name.
    pub case: String,
    /// Case kind.
    pub kind: CaseKind,
    /// Case amplitude.
    pub amplitude: f64,
    /// Stable: verdict, no divergence, no growth (see the module docs).
    pub stable: bool,
    /// The deviation grew over the last two windows.
    pub growing: bool,
    /// Stopped early by an interruption.
    pub interrupted: bool,
    /// The metrics, of the true output (the hub rate the sensor measures, after the
    /// measurement delay, before its noise and quantisation): what expectations judge.
    pub metrics: Metrics,
    /// The same metrics of the measured output (noisy, quantised): equal to
    /// [`Self::metrics`] for an exact sensor.
    pub measured: Metrics,
    /// The sampled signals and how the loop ended (every kept sample is finite): every
    /// sample, or at most [`STREAMED_TRACE_SAMPLES`] evenly strided ones when the run
    /// streamed its log.
    pub sim: SimResult,
    /// World poses of the bodies (hub first) at the log's pose rate:
    /// `(t_s, [x, y, z, qx, qy, qz, qw] per body)`; empty when the run streamed them to a
    /// log ([`run_case_logged`]).
    pub poses: Vec<(f64, Vec<[f64; 7]>)>,
}

impl RunResult {
    /// The reference after the prefilter (the proposed controller's `r_filtered`, else `r`).
    #[must_use]
    pub fn r_filtered(&self) -> &[f64] {
        self.sim.signal("r_filtered").unwrap_or(&self.sim.r)
    }

    /// When and on which signal the divergence guard stopped the run.
    #[must_use]
    pub fn diverged(&self) -> Option<(f64, &'static str)> {
        match self.sim.outcome {
            Outcome::Diverged { time_s, signal, .. } => Some((time_s, signal)),
            _ => None,
        }
    }
}

fn pose7(iso: &nalgebra::Isometry3<f64>) -> [f64; 7] {
    let t = iso.translation.vector;
    let q = iso.rotation.coords; // [i, j, k, w]
    [t[0], t[1], t[2], q[0], q[1], q[2], q[3]]
}

/// Runs one case with one controller on a fresh plant (poses kept at the default log pose
/// rate; see [`run_case_logged`]).
///
/// # Errors
/// Plant or controller construction failures (never a divergence: that is a result).
pub fn run_case(
    plan: &ScenePlan,
    backend: Backend,
    designed: &ControllerDesign,
    case: &CasePlan,
    options: &RunOptions<'_>,
) -> Result<RunResult> {
    run_case_logged(
        plan,
        backend,
        designed,
        case,
        options,
        &LogSettings::default(),
        None,
    )
}

/// [`run_case`] that streams the run's loop signals and poses into `log = (recorder, run
/// index)` while it runs, at the rates of `settings` (the poses are then not kept); without
/// a log the poses are kept at `settings.pose_rate_hz`.
///
/// # Errors
/// Plant or controller construction failures (never a divergence: that is a result).
pub fn run_case_logged(
    plan: &ScenePlan,
    backend: Backend,
    designed: &ControllerDesign,
    case: &CasePlan,
    options: &RunOptions<'_>,
    settings: &LogSettings,
    log: Option<(Box<dyn RunRecorder + '_>, usize)>,
) -> Result<RunResult> {
    let params = &plan.plant;
    let dt = params.sim.dt_s;
    let mut plant = plan.new_plant(params, backend)?;
    let mut controller = designed.controller_in(dt, options.external_dir, options.stop)?;
    let pose_rate_hz = settings.pose_rate_hz;
    let mut log = match log {
        Some((mut recorder, index)) => {
            let run = RunStart {
                controller: &designed.name,
                case: &case.name,
                kind: run_kind(&designed.kind),
                signal_names: controller.signal_names(),
                index,
            };
            recorder.started(&run).map_err(|cause| Error::Log {
                path: "(log stream)".into(),
                cause,
            })?;
            Some(recorder)
        }
        None => None,
    };
    let samples = case.samples;
    let mut poses = Vec::new();
    let pose_stride = LogSettings::stride(pose_rate_hz, dt);
    let mut reported = 0usize;
    let stopped = || options.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    // Metrics of the true output; of the measurement too when the sensor alters it (one
    // more fold per sample, no allocation).
    let mut metrics = MetricsStream::new(case);
    let mut measured = (!params.sensor.is_exact()).then(|| MetricsStream::new(case));
    // A streamed run keeps a bounded, evenly strided trace (the log has the signals); the
    // metrics are folded from every sample either way.
    let keep = if log.is_some() {
        Keep::AtMost(STREAMED_TRACE_SAMPLES)
    } else {
        Keep::All
    };
    let sim = run_closed_loop_observed(
        &mut plant,
        controller.as_mut(),
        &case.scenario,
        keep,
        |p, s| {
            let k = s.k;
            metrics.push(s.t_s, s.y_true);
            if let Some(m) = measured.as_mut() {
                m.push(s.t_s, s.y);
            }
            if let Some(log) = log.as_mut() {
                log.sample(s);
                if log.wants_pose(k) {
                    log.pose(s.t_s, &p.world_from_bodies());
                }
            } else if k % pose_stride == 0 {
                let pose: Vec<[f64; 7]> = p.world_from_bodies().iter().map(pose7).collect();
                if pose.iter().flatten().all(|v| v.is_finite()) {
                    poses.push((k as f64 * dt, pose));
                }
            }
            if (k + 1) % TICK_SAMPLES == 0 {
                if let Some(progress) = options.progress {
                    progress(TICK_SAMPLES as u64);
                }
                reported += TICK_SAMPLES;
            }
            if stopped() {
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        },
    )
    .map_err(|e| Error::control(format!("closed loop of `{}`", designed.name), e))?;
    if let Some(message) = controller.failure() {
        return Err(Error::External {
            message: format!("case `{}`: {message}", case.name),
        });
    }
    if let Some(log) = log {
        log.finished();
    }
    drop(controller);
    if let Some(progress) = options.progress {
        // Report the rest (also what a diverged or interrupted run skips).
        progress(samples.saturating_sub(reported) as u64);
    }
    let interrupted = sim.stopped();
    let mut out = RunResult {
        controller: designed.name.clone(),
        case: case.name.clone(),
        kind: case.kind,
        amplitude: case.amplitude,
        stable: false,
        growing: false,
        interrupted,
        metrics: Metrics::default(),
        measured: Metrics::default(),
        sim,
        poses,
    };
    let (m, growing) = metrics.finish(out.sim.diverged());
    out.measured = match measured {
        Some(s) => s.finish(out.sim.diverged()).0,
        None => m.clone(),
    };
    out.metrics = m;
    out.growing = growing;
    out.stable = designed.nominally_stable() && !out.sim.diverged() && !out.growing;
    Ok(out)
}
