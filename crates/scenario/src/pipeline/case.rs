//! One (controller, case) run on a fresh plant: the workspace's one closed loop
//! ([`flexarm_control::sim::run_closed_loop`], whose divergence convention keeps finite
//! samples only), arm poses at [`POSE_RATE_HZ`](super::POSE_RATE_HZ), progress and the stop
//! flag every [`TICK_SAMPLES`](super::TICK_SAMPLES) samples, then the metrics.

use std::ops::ControlFlow;
use std::sync::atomic::Ordering;

use flexarm_control::sim::{Outcome, SimResult, run_closed_loop};
use flexarm_plant::{AnyPlant, Backend, PlantParams};

use super::metrics::{Metrics, compute_metrics};
use super::{POSE_RATE_HZ, RunOptions, TICK_SAMPLES};
use crate::design::ControllerDesign;
use crate::error::{Error, Result};
use crate::plan::CasePlan;
use crate::scene::CaseKind;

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
    /// The metrics.
    pub metrics: Metrics,
    /// The sampled signals and how the loop ended (every kept sample is finite).
    pub sim: SimResult,
    /// Arm poses at [`POSE_RATE_HZ`]: `(t_s, [x, y, z, qx, qy, qz, qw] per body)`.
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

/// Runs one case with one controller on a fresh plant.
///
/// # Errors
/// Plant or controller construction failures (never a divergence: that is a result).
pub fn run_case(
    params: &PlantParams,
    backend: Backend,
    designed: &ControllerDesign,
    case: &CasePlan,
    options: &RunOptions<'_>,
) -> Result<RunResult> {
    let dt = params.sim.dt_s;
    let mut plant = AnyPlant::new(params, backend).map_err(|e| Error::plant("plant", e))?;
    let mut controller = designed.controller_in(dt, options.external_dir)?;
    let samples = case.samples;
    let mut poses = Vec::new();
    let pose_stride = ((1.0 / (POSE_RATE_HZ * dt)).round() as usize).max(1);
    let mut reported = 0usize;
    let stopped = || options.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let sim = run_closed_loop(&mut plant, controller.as_mut(), &case.scenario, |p, k| {
        if k % pose_stride == 0 {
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
            if stopped() {
                return ControlFlow::Break(());
            }
        }
        ControlFlow::Continue(())
    })
    .map_err(|e| Error::control(format!("closed loop of `{}`", designed.name), e))?;
    if let Some(message) = controller.failure() {
        return Err(Error::External {
            message: format!("case `{}`: {message}", case.name),
        });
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
        sim,
        poses,
    };
    compute_metrics(&mut out, case)?;
    out.stable = designed.nominally_stable() && !out.sim.diverged() && !out.growing;
    Ok(out)
}
