//! The tuning trade-off of a controller the scene asked to tune with `pareto = N`: the
//! objective against the vector margin of the N designs, from the most robust to the
//! fastest, with the design that ran marked.

use flexarm_scenario::pipeline::SceneRun;

use super::{Figure, padded_range};
use crate::error::Result;
use crate::plot::{Axis, LegendPos, LinePlot, Marker, Series};

/// One figure per tuned controller with a trade-off curve.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn tuning_figures(report: &SceneRun) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    for d in &report.designs {
        let Some(t) = &d.tuned else { continue };
        let (Some(curve), Some(plan)) = (&t.pareto, &t.plan.tune) else {
            continue;
        };
        // The tuned value is the robust objective: the worst over the plant's neighbourhood.
        let objective = if plan.spec.neighbourhood.is_empty() {
            plan.spec.objective.name().to_owned()
        } else {
            format!(
                "{} (worst over K, Td neighbours)",
                plan.spec.objective.name()
            )
        };
        let points: Vec<(f64, f64)> = curve
            .iter()
            .filter_map(|e| e.objective.map(|o| (e.vm, o)))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        if points.is_empty() {
            continue;
        }
        let (x0, x1) = padded_range(points.iter().map(|p| p.0));
        let (y0, y1) = padded_range(points.iter().map(|p| p.1));
        let best = &t.outcome.best;
        let plot = LinePlot {
            title: format!(
                "Tuning trade-off of “{}”: {objective} against the vector margin",
                d.name
            ),
            x: Axis::linear("vector margin min |1 + G(jω)|", x0, x1),
            y: Axis::linear(objective.clone(), y0, y1),
            series: vec![Series {
                label: Some(format!("{} designs, most robust to fastest", points.len())),
                points,
                color: "#1f77b4".into(),
                width: 1.8,
                dash: None,
            }],
            markers: best
                .objective
                .map(|o| Marker {
                    label: format!(
                        "tuned (ran): a = {}, e = {}, f = {}",
                        crate::plot::fmt_sig(best.params.a, 4),
                        crate::plot::fmt_sig(best.params.e, 4),
                        crate::plot::fmt_sig(best.params.f, 4)
                    ),
                    x: best.vm,
                    y: o,
                    color: "#d62728".into(),
                })
                .into_iter()
                .collect(),
            bands: Vec::new(),
            legend: LegendPos::Below,
            equal_scales: false,
        };
        out.push(Figure {
            file: format!("tuning-{}.svg", d.name),
            section: "Tuning".into(),
            caption: format!(
                "Designs of “{}” tuned for {objective} with the VM floor raised step by step \
                 (every other constraint of the scene's `tune` held); the red mark is the \
                 design that ran.",
                d.name
            ),
            svg: plot.to_svg()?,
        });
    }
    Ok(out)
}
