//! Time responses: y(t) and u(t) of every controller, one pair of figures per case.

use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::plan::ScenePlan;
use flexarm_scenario::scene::CaseKind;

use super::*;
use crate::error::Result;
use crate::plot::{Axis, LegendPos, LinePlot};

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
        let y_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.sim.y))
                .chain(first.sim.r.iter().copied()),
        );
        let u_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.sim.u))
                .chain(first.sim.d.iter().copied()),
        );
        let kind = case_kind_name(case.kind);
        let y_plot = LinePlot {
            title: format!("Case `{}` ({kind}): output y(t)", case.name),
            x: Axis::linear("time t (s)", 0.0, t_end),
            y: Axis::linear("motor rate y (rad/s)", y_range.0, y_range.1),
            series: ys,
            markers: Vec::new(),
            legend: LegendPos::Outside,
        };
        let u_plot = LinePlot {
            title: format!("Case `{}` ({kind}): control torque u(t)", case.name),
            x: Axis::linear("time t (s)", 0.0, t_end),
            y: Axis::linear("torque u (N·m)", u_range.0, u_range.1),
            series: us,
            markers: Vec::new(),
            legend: LegendPos::Outside,
        };
        let metrics: Vec<String> = runs
            .iter()
            .map(|r| {
                let m = &r.metrics;
                let f = |x: Option<f64>, unit: &str| {
                    x.filter(|v| v.is_finite())
                        .map_or_else(|| "—".into(), |v| format!("{v:.3}{unit}"))
                };
                if r.kind == CaseKind::Step {
                    format!(
                        "{}: settling {}, overshoot {}",
                        r.controller,
                        f(m.settling_time_s, " s"),
                        f(m.overshoot_pct, " %")
                    )
                } else {
                    format!(
                        "{}: peak {}, recovery {}",
                        r.controller,
                        f(m.disturbance_peak, " rad/s"),
                        f(m.recovery_time_s, " s")
                    )
                }
            })
            .collect();
        let section = format!("Case `{}` — {kind}", case.name);
        out.push(Figure {
            file: format!("case-{}-y.svg", k + 1),
            section: section.clone(),
            caption: format!(
                "Output y(t) of every controller on the {} backend, reference dashed. {}.",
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
