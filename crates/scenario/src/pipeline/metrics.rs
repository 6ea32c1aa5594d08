//! Closed-loop metrics of one run: settling, overshoot, rise and IAE for a step; peak,
//! recovery and residual for a disturbance; the growth flag of the stability rule.

use flexarm_control::metrics;

use super::{GROWTH_FACTOR, GROWTH_FLOOR, RESIDUAL_WINDOW_S, RunResult};
use crate::error::{Error, Result};
use crate::plan::CasePlan;
use crate::scene::CaseKind;

fn metric_error(e: flexarm_control::Error) -> Error {
    Error::control("metrics", e)
}

/// Closed-loop metrics of one run (`None`: not applicable, or not reached).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    /// Step: 2 % settling time after the step (s).
    pub settling_time_s: Option<f64>,
    /// Step: overshoot (%).
    pub overshoot_pct: Option<f64>,
    /// Step: 10–90 % rise time (s).
    pub rise_time_s: Option<f64>,
    /// Integral of `|y − target|` over the run (target: the reference after the step).
    pub iae: Option<f64>,
    /// Disturbance: peak `|y|`.
    pub disturbance_peak: Option<f64>,
    /// Disturbance: time of that peak (s).
    pub disturbance_peak_time_s: Option<f64>,
    /// Disturbance: time after which `|y|` stays within 2 % of its peak (s, from the start).
    pub recovery_time_s: Option<f64>,
    /// Disturbance: residual amplitude over the last window (constant: max `|y|`; sine: half
    /// the peak-to-peak); step: max `|y − amplitude|` over the last window.
    pub residual: Option<f64>,
}

/// Fills the metrics and the growth flag of a run from its samples.
pub(crate) fn compute_metrics(run: &mut RunResult, case: &CasePlan) -> Result<()> {
    let n = run.sim.t_s.len();
    if n < 2 {
        return Ok(());
    }
    let t = &run.sim.t_s;
    let y = &run.sim.y;
    let start = t.partition_point(|&ti| ti < case.start_s);
    let duration = t[n - 1] - t[0];
    let window = RESIDUAL_WINDOW_S.min(0.25 * duration);
    let (target, scale) = match case.kind {
        CaseKind::Step => (case.amplitude, case.amplitude.abs()),
        _ => (0.0, case.amplitude.abs()),
    };
    let m = &mut run.metrics;
    m.iae = Some(metrics::iae(t, y, target).map_err(metric_error)?);
    if window > 0.0 {
        // Growth: deviation over the last window vs the window before.
        let dev = |from: f64, to: f64| {
            t.iter()
                .zip(y)
                .filter(|(ti, _)| **ti > from && **ti <= to)
                .map(|(_, v)| (v - target).abs())
                .fold(0.0, f64::max)
        };
        let end = t[n - 1];
        let (last, before) = (
            dev(end - window, end),
            dev(end - 2.0 * window, end - window),
        );
        run.growing = last > GROWTH_FACTOR * before && last > GROWTH_FLOOR * scale.max(1e-12);
    }
    let diverged = run.sim.diverged();
    let (ts, ys) = (&t[start..], &y[start..]);
    if ts.len() < 2 || scale == 0.0 {
        return Ok(());
    }
    match case.kind {
        CaseKind::Step => {
            let t0 = ts[0];
            if !diverged {
                m.settling_time_s = metrics::settling_time_s(ts, ys, target, 0.02)
                    .map_err(metric_error)?
                    .map(|v| v - t0);
                m.rise_time_s = metrics::rise_time_s(ts, ys, 0.0, target).map_err(metric_error)?;
                if window > 0.0 {
                    m.residual = Some(
                        metrics::residual_max_abs(t, y, target, window).map_err(metric_error)?,
                    );
                }
            }
            m.overshoot_pct = Some(metrics::overshoot_pct(ys, 0.0, target).map_err(metric_error)?);
        }
        CaseKind::ConstantDisturbance | CaseKind::SineDisturbance => {
            let peak = metrics::peak_deviation(ts, ys, 0.0).map_err(metric_error)?;
            m.disturbance_peak = Some(peak.value);
            m.disturbance_peak_time_s = Some(peak.time_s);
            if !diverged {
                if peak.value > 0.0 {
                    m.recovery_time_s = metrics::recovery_time_s(ts, ys, 0.0, 0.02 * peak.value)
                        .map_err(metric_error)?
                        .map(|v| v - ts[0]);
                }
                if window > 0.0 {
                    m.residual = Some(if case.kind == CaseKind::SineDisturbance {
                        metrics::residual_half_peak_to_peak(t, y, window).map_err(metric_error)?
                    } else {
                        metrics::residual_max_abs(t, y, 0.0, window).map_err(metric_error)?
                    });
                }
            }
        }
    }
    Ok(())
}
