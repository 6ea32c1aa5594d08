//! Closed-loop metrics of one run: settling, overshoot, rise and IAE for a step; peak,
//! recovery and residual for a disturbance; the growth flag of the stability rule. A run
//! folds them from the true output (the hub rate before the sensor's noise and
//! quantisation, [`flexarm_control::sim::Sample::y_true`]) and, when the sensor alters the
//! measurement, from the measured output too (`RunResult::measured`).

use std::collections::VecDeque;

use flexarm_control::metrics;

use super::{GROWTH_FACTOR, GROWTH_FLOOR, RESIDUAL_WINDOW_S, RunResult};
use crate::error::{Error, Result};
use crate::plan::CasePlan;
use crate::scene::CaseKind;

#[cfg_attr(not(test), allow(dead_code))]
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

/// Fills the metrics and the growth flag of a run from its samples (the reference
/// implementation on whole traces; runs use [`MetricsStream`], which gives the same values
/// bit for bit without keeping the samples).
#[cfg_attr(not(test), allow(dead_code))]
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

/// A sample kept for an interpolation: `(t, y)`.
type Pt = (f64, f64);

/// A sample outside a band and the one after it (for the band-crossing interpolation).
#[derive(Debug, Clone, Copy)]
struct Outside {
    at: Pt,
    next: Option<Pt>,
}

/// The metrics of [`compute_metrics`] folded sample by sample, in bounded memory: the same
/// arithmetic in the same order (so the same values bit for bit, checked by a test against
/// [`compute_metrics`]), keeping only the last `2 × RESIDUAL_WINDOW_S` + 1 s of samples for the
/// windows, and for the disturbance recovery the samples that may still be the last one
/// outside `2 %` of the final peak (the decreasing suffix maxima of `|y|` above 2 % of the peak
/// so far: they lie between the peak and the recovery, not growing with the duration).
#[derive(Debug)]
pub(crate) struct MetricsStream {
    kind: CaseKind,
    start_s: f64,
    target: f64,
    scale: f64,
    n: usize,
    first_t: f64,
    prev: Option<Pt>,
    iae: f64,
    window: VecDeque<Pt>,
    // From the case start on.
    ns: usize,
    t0: f64,
    prev_s: Option<Pt>,
    settle_out: Option<Outside>,
    t10: Option<f64>,
    t90: Option<f64>,
    excess: f64,
    peak: metrics::Peak,
    suffix: Vec<Outside>,
}

impl MetricsStream {
    pub(crate) fn new(case: &CasePlan) -> Self {
        let (target, scale) = match case.kind {
            CaseKind::Step => (case.amplitude, case.amplitude.abs()),
            _ => (0.0, case.amplitude.abs()),
        };
        Self {
            kind: case.kind,
            start_s: case.start_s,
            target,
            scale,
            n: 0,
            first_t: 0.0,
            prev: None,
            iae: std::iter::empty::<f64>().sum(),
            window: VecDeque::new(),
            ns: 0,
            t0: 0.0,
            prev_s: None,
            settle_out: None,
            t10: None,
            t90: None,
            excess: 0.0,
            peak: metrics::Peak {
                time_s: 0.0,
                value: 0.0,
            },
            suffix: Vec::new(),
        }
    }

    /// Folds in the next sample (times increasing).
    pub(crate) fn push(&mut self, t: f64, y: f64) {
        let target = self.target;
        if self.n == 0 {
            self.first_t = t;
        }
        if let Some((tp, yp)) = self.prev {
            self.iae += 0.5 * (t - tp) * ((yp - target).abs() + (y - target).abs());
        }
        self.prev = Some((t, y));
        self.n += 1;
        self.window.push_back((t, y));
        let keep_s = 2.0 * RESIDUAL_WINDOW_S + 1.0;
        while self.window.front().is_some_and(|&(tf, _)| tf < t - keep_s) {
            self.window.pop_front();
        }
        if t < self.start_s {
            return;
        }
        let first = self.ns == 0;
        if first {
            self.t0 = t;
        }
        self.ns += 1;
        match self.kind {
            CaseKind::Step => self.push_step(t, y, first),
            CaseKind::ConstantDisturbance | CaseKind::SineDisturbance => {
                self.push_disturbance(t, y, first);
            }
        }
        self.prev_s = Some((t, y));
    }

    fn push_step(&mut self, t: f64, y: f64, first: bool) {
        let target = self.target;
        // Settling: the last sample outside ±2 % of the target and the one after it.
        if let Some(o) = self.settle_out.as_mut()
            && o.next.is_none()
        {
            o.next = Some((t, y));
        }
        let band = 0.02 * target.abs();
        // NaN counts as outside.
        if (y - target).abs().is_nan() || (y - target).abs() > band {
            self.settle_out = Some(Outside {
                at: (t, y),
                next: None,
            });
        }
        // Rise: first crossings of 10 % and 90 % (initial 0).
        let p = |v: f64| (v - 0.0) / (target - 0.0);
        for (level, slot) in [(0.1, &mut self.t10), (0.9, &mut self.t90)] {
            if slot.is_none() && p(y) >= level {
                *slot = Some(match (first, self.prev_s) {
                    (false, Some((tp, yp))) => {
                        let (p0, p1) = (p(yp), p(y));
                        let frac = ((level - p0) / (p1 - p0)).clamp(0.0, 1.0);
                        tp + frac * (t - tp)
                    }
                    _ => t,
                });
            }
        }
        self.excess = self.excess.max((y - target) / (target - 0.0));
    }

    fn push_disturbance(&mut self, t: f64, y: f64, first: bool) {
        let v = y.abs();
        if first || v > self.peak.value || v.is_nan() {
            self.peak = metrics::Peak {
                time_s: t,
                value: v,
            };
        }
        if let Some(top) = self.suffix.last_mut()
            && top.next.is_none()
        {
            top.next = Some((t, y));
        }
        // Entries not above this sample can no longer be the last one outside the band;
        // entries within 2 % of the peak so far are inside the final band.
        let floor = 0.02 * self.peak.value;
        while self
            .suffix
            .last()
            .is_some_and(|o| o.at.1.abs() <= v || o.at.1.abs() <= floor)
        {
            self.suffix.pop();
        }
        if v > floor {
            self.suffix.push(Outside {
                at: (t, y),
                next: None,
            });
        }
    }

    /// The metrics and the growth flag, as [`compute_metrics`] gives them for these samples.
    pub(crate) fn finish(self, diverged: bool) -> (Metrics, bool) {
        let mut m = Metrics::default();
        let mut growing = false;
        if self.n < 2 {
            return (m, growing);
        }
        let target = self.target;
        let (t_end, _) = self.prev.unwrap_or((0.0, 0.0));
        let duration = t_end - self.first_t;
        let window = RESIDUAL_WINDOW_S.min(0.25 * duration);
        m.iae = Some(self.iae);
        let w = &self.window;
        if window > 0.0 {
            let dev = |from: f64, to: f64| {
                w.iter()
                    .filter(|(ti, _)| *ti > from && *ti <= to)
                    .map(|(_, v)| (v - target).abs())
                    .fold(0.0, f64::max)
            };
            let (last, before) = (
                dev(t_end - window, t_end),
                dev(t_end - 2.0 * window, t_end - window),
            );
            growing = last > GROWTH_FACTOR * before && last > GROWTH_FLOOR * self.scale.max(1e-12);
        }
        if self.ns < 2 || self.scale == 0.0 {
            return (m, growing);
        }
        let tail = |target: f64| {
            let from = t_end - window - 1e-12 * window;
            w.iter()
                .filter(move |(ti, _)| *ti >= from)
                .map(move |&(_, v)| v - target)
        };
        match self.kind {
            CaseKind::Step => {
                if !diverged {
                    m.settling_time_s = crossing(self.settle_out, 0.02 * target.abs(), target)
                        .map_or(Some(self.t0), |c| c)
                        .map(|v| v - self.t0);
                    m.rise_time_s = match (self.t10, self.t90) {
                        (Some(a), Some(b)) => Some(b - a),
                        _ => None,
                    };
                    if window > 0.0 {
                        m.residual = Some(tail(target).map(f64::abs).fold(0.0, f64::max));
                    }
                }
                m.overshoot_pct = Some(100.0 * self.excess);
            }
            CaseKind::ConstantDisturbance | CaseKind::SineDisturbance => {
                let peak = self.peak;
                m.disturbance_peak = Some(peak.value);
                m.disturbance_peak_time_s = Some(peak.time_s);
                if !diverged {
                    if peak.value > 0.0 {
                        let band = 0.02 * peak.value;
                        let last = self.suffix.iter().rev().find(|o| o.at.1.abs() > band);
                        m.recovery_time_s = crossing(last.copied(), band, 0.0)
                            .map_or(Some(self.t0), |c| c)
                            .map(|v| v - self.t0);
                    }
                    if window > 0.0 {
                        m.residual = Some(if self.kind == CaseKind::SineDisturbance {
                            let (lo, hi) = tail(0.0)
                                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                                    (lo.min(v), hi.max(v))
                                });
                            0.5 * (hi - lo)
                        } else {
                            tail(0.0).map(f64::abs).fold(0.0, f64::max)
                        });
                    }
                }
            }
        }
        (m, growing)
    }
}

/// The band-entry time after the last sample outside it, as
/// [`metrics::recovery_time_s`] interpolates it: `None` (outer) when no sample was outside,
/// `Some(None)` when the last sample is outside (not settled).
fn crossing(last: Option<Outside>, band: f64, target: f64) -> Option<Option<f64>> {
    let o = last?;
    let Some((t1, y1)) = o.next else {
        return Some(None);
    };
    let (t0, y0) = o.at;
    let (y0, y1) = (y0 - target, y1 - target);
    let edge = if y0 > 0.0 { band } else { -band };
    let frac = if (y1 - y0).abs() > 0.0 && y0.is_finite() {
        ((edge - y0) / (y1 - y0)).clamp(0.0, 1.0)
    } else {
        1.0
    };
    Some(Some(t0 + frac * (t1 - t0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::RunResult;
    use flexarm_control::sim::{Outcome, SimResult};
    use std::path::Path;

    fn plan_case(kind: &str) -> CasePlan {
        let text = include_str!("../../../../scenes/paper.toml")
            .replace("duration_s = 60.0", "duration_s = 30.0");
        let loaded = crate::LoadedScene::from_text(text, Path::new("paper.toml")).expect("plan");
        loaded
            .plan
            .cases
            .iter()
            .find(|c| c.name == kind)
            .cloned()
            .expect("case")
    }

    fn run_of(case: &CasePlan, t: Vec<f64>, y: Vec<f64>, outcome: Outcome) -> RunResult {
        let n = t.len();
        RunResult {
            controller: "c".into(),
            case: case.name.clone(),
            kind: case.kind,
            amplitude: case.amplitude,
            stable: false,
            growing: false,
            interrupted: false,
            metrics: Metrics::default(),
            measured: Metrics::default(),
            sim: SimResult {
                t_s: t,
                r: vec![0.0; n],
                y,
                u: vec![0.0; n],
                d: vec![0.0; n],
                signal_names: vec![],
                signals: vec![],
                outcome,
            },
            poses: vec![],
        }
    }

    /// Streamed metrics equal the whole-trace ones, bit for bit.
    fn same(case: &CasePlan, t: Vec<f64>, y: Vec<f64>, outcome: Outcome) {
        let mut run = run_of(case, t, y, outcome);
        compute_metrics(&mut run, case).expect("metrics");
        let mut s = MetricsStream::new(case);
        for (t, y) in run.sim.t_s.iter().zip(&run.sim.y) {
            s.push(*t, *y);
        }
        let (m, growing) = s.finish(run.sim.diverged());
        assert_eq!(m, run.metrics, "{}", case.name);
        assert_eq!(growing, run.growing, "{}", case.name);
        let bits = |x: Option<f64>| x.map(f64::to_bits);
        assert_eq!(bits(m.iae), bits(run.metrics.iae));
        assert_eq!(bits(m.settling_time_s), bits(run.metrics.settling_time_s));
        assert_eq!(bits(m.recovery_time_s), bits(run.metrics.recovery_time_s));
    }

    #[test]
    fn streamed_metrics_equal_the_whole_trace_metrics() {
        let dt = 1e-3;
        for kind in ["step", "constant_disturbance", "sine_disturbance"] {
            let case = plan_case(kind);
            let n = 30_001;
            let t: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
            let shapes: Vec<Box<dyn Fn(f64) -> f64>> = vec![
                // Damped oscillation about the target (step) or about 0.
                Box::new(|t: f64| {
                    let a = if kind == "step" { 1.0 } else { 0.0 };
                    a - (-0.4 * t).exp() * (2.0 * t).cos() * if kind == "step" { 1.0 } else { -0.7 }
                }),
                // Growing oscillation.
                Box::new(|t: f64| (0.05 * t).exp() * (1.5 * t).sin()),
                // A slow monotone decay (every sample a suffix maximum).
                Box::new(|t: f64| 0.5 * (-0.1 * t).exp()),
                // Never settles: ends outside the band.
                Box::new(|t: f64| if t > 29.0 { 3.0 } else { 0.99 }),
                // Identically zero.
                Box::new(|_| 0.0),
            ];
            for f in &shapes {
                let y: Vec<f64> = t.iter().map(|&t| f(t)).collect();
                same(&case, t.clone(), y.clone(), Outcome::Completed);
                // Cut short by a divergence at 7 s.
                let (tc, yc) = (t[..7000].to_vec(), y[..7000].to_vec());
                let div = Outcome::Diverged {
                    time_s: 7.0,
                    signal: "y",
                    value: f64::INFINITY,
                };
                same(&case, tc, yc, div);
            }
            same(&case, vec![0.0], vec![1.0], Outcome::Completed);
            same(&case, vec![], vec![], Outcome::Completed);
        }
    }
}
