//! One (controller, case) run on a fresh plant: the closed loop at `dt`, arm poses at
//! [`POSE_RATE_HZ`](super::POSE_RATE_HZ), progress and the stop flag every
//! [`TICK_SAMPLES`](super::TICK_SAMPLES) samples, then the metrics.

use std::sync::atomic::Ordering;

use flexarm_control::sim::{Outcome, SimResult};
use flexarm_plant::{AnyPlant, Backend, Plant, PlantParams};

use super::metrics::{Metrics, compute_metrics};
use super::{DIVERGENCE_BOUND, POSE_RATE_HZ, RunOptions, TICK_SAMPLES};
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
    let mut controller = designed.controller(dt)?;
    plant.reset();
    controller.reset();
    let samples = case.samples;
    let names = controller.signal_names().to_vec();
    let mut sim = SimResult {
        t_s: Vec::with_capacity(samples),
        r: Vec::with_capacity(samples),
        y: Vec::with_capacity(samples),
        u: Vec::with_capacity(samples),
        d: Vec::with_capacity(samples),
        signal_names: names.clone(),
        signals: vec![Vec::with_capacity(samples); names.len()],
        outcome: Outcome::Completed,
    };
    let mut poses = Vec::new();
    let pose_stride = ((1.0 / (POSE_RATE_HZ * dt)).round() as usize).max(1);
    let mut scratch = vec![0.0; names.len()];
    let mut y = 0.0;
    let mut since_tick = 0usize;
    let mut reported = 0usize;
    let mut interrupted = false;
    let scenario = &case.scenario;
    for k in 0..samples {
        let t = k as f64 * dt;
        if k % pose_stride == 0 {
            poses.push((
                t,
                plant
                    .world_from_bodies()
                    .iter()
                    .map(pose7)
                    .collect::<Vec<_>>(),
            ));
        }
        let r = scenario.reference.eval(t);
        let d = scenario.disturbance.eval(t);
        let u = controller.step(r, y);
        controller.signals(&mut scratch);
        let bad = |v: f64| !v.is_finite() || v.abs() > DIVERGENCE_BOUND;
        if bad(y) || bad(u) || scratch.iter().any(|&v| !v.is_finite()) {
            // Finite values only are kept (and ever logged): the run ends before this sample.
            let (signal, value) = if bad(y) {
                ("y", y)
            } else if bad(u) {
                ("u", u)
            } else {
                ("controller signal", f64::NAN)
            };
            sim.outcome = Outcome::Diverged {
                time_s: t,
                signal,
                value,
            };
            break;
        }
        sim.t_s.push(t);
        sim.r.push(r);
        sim.y.push(y);
        sim.u.push(u);
        sim.d.push(d);
        for (s, v) in sim.signals.iter_mut().zip(&scratch) {
            s.push(*v);
        }
        y = plant.step(u + d);
        since_tick += 1;
        if since_tick == TICK_SAMPLES {
            if let Some(p) = options.progress {
                p(since_tick as u64);
            }
            reported += since_tick;
            since_tick = 0;
            if options.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                interrupted = true;
                break;
            }
        }
    }
    if let Some(p) = options.progress {
        // Report the rest (also what a diverged or interrupted run skips).
        p(samples.saturating_sub(reported) as u64);
    }
    // Poses only for the samples kept.
    let t_last = sim.t_s.last().copied().unwrap_or(-1.0);
    poses.retain(|(t, p)| *t <= t_last && p.iter().flatten().all(|v| v.is_finite()));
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
    out.stable = designed.stability.is_stable() && !out.sim.diverged() && !out.growing;
    Ok(out)
}
