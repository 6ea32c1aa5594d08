//! Time responses: y(t) and u(t) of every controller, one pair of figures per case.
//!
//! A step case shows the ±2 % band around the reference after the step and, per controller,
//! its 2 % settling time (a dotted vertical line and a marker on the curve); a disturbance
//! case marks each controller's peak deviation. The numbers are the run's metrics.

use flexarm_scenario::pipeline::{RunResult, SceneRun};
use flexarm_scenario::plan::ScenePlan;
use flexarm_scenario::scene::CaseKind;

use super::*;
use crate::error::Result;
use crate::plot::{Axis, Band, LinePlot, Marker, Series};

/// `y` at the sample nearest `t` (linear interpolation).
fn value_at(t: &[f64], y: &[f64], at: f64) -> Option<f64> {
    let k = t.partition_point(|&x| x < at);
    match (k.checked_sub(1), t.get(k)) {
        (Some(j), Some(&tk)) if tk > t[j] => {
            let a = (at - t[j]) / (tk - t[j]);
            Some(y[j] + a * (y[k] - y[j]))
        }
        (_, Some(_)) => y.get(k).copied(),
        (Some(j), None) => y.get(j).copied(),
        (None, None) => None,
    }
}

/// First sample time at or after `start_s` (where the metrics start counting).
fn metric_start(r: &RunResult, start_s: f64) -> f64 {
    let t = &r.sim.t_s;
    t.get(t.partition_point(|&x| x < start_s))
        .copied()
        .unwrap_or(start_s)
}

/// The y(t) and u(t) figures of every case (the paper's Figs. 3–5, 8, 9, 11 in kind).
///
/// # Errors
/// A figure that cannot be drawn (no samples).
pub fn case_figures(plan: &ScenePlan, report: &SceneRun) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    for (k, case) in plan.cases.iter().enumerate() {
        let runs: Vec<_> = report.runs.iter().filter(|r| r.case == case.name).collect();
        let Some(first) = runs.first() else { continue };
        let t_end = first.sim.t_s.last().copied().unwrap_or(1.0).max(1e-6);
        let mut ys = Vec::new();
        let mut us = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            let status = if r.stable { "" } else { " (unstable)" };
            ys.push(series(
                Some(format!("{}{status}", r.controller)),
                decimate(&r.sim.t_s, &r.sim.y, 4000),
                color(i),
                false,
            ));
            us.push(series(
                Some(r.controller.clone()),
                decimate(&r.sim.t_s, &r.sim.u, 4000),
                color(i),
                false,
            ));
        }
        ys.push(series(
            Some("reference r".into()),
            decimate(&first.sim.t_s, &first.sim.r, 4000),
            "#000000".into(),
            true,
        ));
        if first.kind != CaseKind::Step {
            us.push(series(
                Some("disturbance d".into()),
                decimate(&first.sim.t_s, &first.sim.d, 4000),
                "#555555".into(),
                true,
            ));
        }
        let clip = |v: &[f64]| v.iter().map(|x| x.clamp(-1e3, 1e3)).collect::<Vec<_>>();
        let mut y_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.sim.y))
                .chain(first.sim.r.iter().copied()),
        );
        let u_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.sim.u))
                .chain(first.sim.d.iter().copied()),
        );
        let mut bands = Vec::new();
        let mut markers = Vec::new();
        if case.kind == CaseKind::Step && case.amplitude != 0.0 {
            let a = case.amplitude;
            let tol = 0.02 * a.abs();
            y_range = (y_range.0.min(a - 2.0 * tol), y_range.1.max(a + 2.0 * tol));
            bands.push(Band {
                label: Some(format!("±2 % band around r = {}", sig(a))),
                x_min: case.start_s,
                x_max: t_end,
                y_min: a - tol,
                y_max: a + tol,
                color: "#2ca02c".into(),
                opacity: 0.18,
            });
            for (i, r) in runs.iter().enumerate() {
                let Some(ts) = r.metrics.settling_time_s.filter(|v| v.is_finite()) else {
                    continue;
                };
                let at = metric_start(r, case.start_s) + ts;
                ys.push(Series {
                    label: None,
                    points: vec![(at, y_range.0), (at, y_range.1)],
                    color: color(i),
                    width: 1.0,
                    dash: Some("2 3".into()),
                });
                if let Some(v) = value_at(&r.sim.t_s, &r.sim.y, at) {
                    markers.push(Marker {
                        label: format!("{}: settles at {} s", r.controller, sig(ts)),
                        x: at,
                        y: v,
                        color: color(i),
                    });
                }
            }
        } else {
            for (i, r) in runs.iter().enumerate() {
                let (Some(p), Some(tp)) = (
                    r.metrics.disturbance_peak,
                    r.metrics.disturbance_peak_time_s,
                ) else {
                    continue;
                };
                if let Some(v) = value_at(&r.sim.t_s, &r.sim.y, tp) {
                    markers.push(Marker {
                        label: format!("{}: peak {} rad/s", r.controller, sig(p)),
                        x: tp,
                        y: v,
                        color: color(i),
                    });
                }
            }
        }
        let kind = case_kind_name(case.kind);
        let name = quoted(&case.name);
        let mut y_plot = LinePlot::new(
            format!("Case {name} ({kind}): output y(t)"),
            Axis::linear("time t (s)", 0.0, t_end),
            Axis::linear("motor rate y (rad/s)", y_range.0, y_range.1),
        );
        y_plot.series = ys;
        y_plot.bands = bands;
        y_plot.markers = markers;
        let mut u_plot = LinePlot::new(
            format!("Case {name} ({kind}): control torque u(t)"),
            Axis::linear("time t (s)", 0.0, t_end),
            Axis::linear("torque u (N·m)", u_range.0, u_range.1),
        );
        u_plot.series = us;
        let metrics: Vec<String> = runs
            .iter()
            .map(|r| {
                let m = &r.metrics;
                if r.kind == CaseKind::Step {
                    format!(
                        "{}: 2 % settling {}, overshoot {}",
                        r.controller,
                        opt_sig(m.settling_time_s, " s"),
                        opt_sig(m.overshoot_pct, " %")
                    )
                } else {
                    format!(
                        "{}: peak {}, recovery {}",
                        r.controller,
                        opt_sig(m.disturbance_peak, " rad/s"),
                        opt_sig(m.recovery_time_s, " s")
                    )
                }
            })
            .collect();
        let section = format!("Case {name} — {kind}");
        let marks = if case.kind == CaseKind::Step {
            "the shaded band is ±2 % around the reference, a dotted line and a dot mark each \
             controller's settling time"
        } else {
            "a dot marks each controller's peak deviation"
        };
        out.push(Figure {
            file: format!("case-{}-y.svg", k + 1),
            section: section.clone(),
            caption: format!(
                "Output y(t) of every controller on the {} backend, reference dashed; {marks}. \
                 {}.",
                report.backend.as_str(),
                metrics.join("; ")
            ),
            svg: y_plot.to_svg()?,
        });
        out.push(Figure {
            file: format!("case-{}-u.svg", k + 1),
            section,
            caption: "Control torque u(t) of every controller (the disturbance, when the case \
                      has one, dashed; it enters at the plant input)."
                .into(),
            svg: u_plot.to_svg()?,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::value_at;

    #[test]
    fn interpolates_between_samples() {
        let t = [0.0, 1.0, 2.0];
        let y = [0.0, 10.0, 20.0];
        assert_eq!(value_at(&t, &y, 0.5), Some(5.0));
        assert_eq!(value_at(&t, &y, -1.0), Some(0.0));
        assert_eq!(value_at(&t, &y, 5.0), Some(20.0));
        assert_eq!(value_at(&[], &[], 1.0), None);
    }
}
