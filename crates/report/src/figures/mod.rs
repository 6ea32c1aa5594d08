//! The figures of a scene's report, each an SVG with its section and caption.
//!
//! ```text
//! SceneRun ─┬ time::case_figures           y(t), u(t) of every controller per case, the
//!              │                              ±2 % band and settling / peak markers
//!              ├ frequency::bode_figures      |G|, ∠G of every design's loop on the nominal
//!              │                              model, GM/PM as margin lines (MATLAB `margin`)
//!              ├ frequency::nyquist_figure    G near −1, VM circle and nearest point per design
//!              ├ robustness_figures           VM map and uncertainty study of the first
//!              │                              proposed design, on the run's design and model
//!              ├ ident::ident_figures         FRF estimate vs identified and nominal models
//!              │                              (phase with the nominal delay removed)
//!              └ tuning::tuning_figures       VM vs objective of a `tune = { pareto = N }`
//! ```
//!
//! Every number in a title, label or caption goes through `sig` (4 significant digits);
//! names are set in typographic quotes, not Markdown.

mod frequency;
mod ident;
mod robustness;
mod time;
mod tuning;

use num_complex::Complex64;
use serde_json::Value;

use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::plan::ScenePlan;
use flexarm_scenario::scene::CaseKind;

pub use frequency::{bode_figures, nyquist_figure};
pub use ident::ident_figures;
pub use robustness::robustness_figures;
pub use time::case_figures;
pub use tuning::tuning_figures;

use crate::error::Result;
use crate::plot::Series;

/// Frequency range of the Bode plots (rad/s).
pub(crate) const BODE_FREQ_RAD_S: (f64, f64) = (1e-2, 1e3);
/// Frequencies of the Bode and Nyquist curves.
pub(crate) const BODE_POINTS: usize = 3000;
/// Lowest phase drawn on the Bode phase plot (degrees); the delay turns the phase without end.
pub(crate) const PHASE_FLOOR_DEG: f64 = -1080.0;
/// Grid of the VM map in the report (gains × delays × frequencies).
pub(crate) const VM_MAP_GRID: (usize, usize, usize) = (80, 80, 1500);
/// Line colours, one per controller (then repeated).
pub(crate) const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// One figure of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File name inside the report folder.
    pub file: String,
    /// Section heading it is shown under.
    pub section: String,
    /// Caption under the figure.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

pub(crate) fn color(i: usize) -> String {
    COLORS[i % COLORS.len()].to_string()
}

pub(crate) fn series(
    label: Option<String>,
    points: Vec<(f64, f64)>,
    color: String,
    dash: bool,
) -> Series {
    Series {
        label,
        points,
        color,
        width: 1.6,
        dash: dash.then(|| "6 4".to_string()),
    }
}

/// `(lo, hi)` of finite values padded by 5 % (a flat signal gets ±1 or ±10 % of its value).
pub(crate) fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-12) {
        let pad = if lo.abs() > 0.0 { 0.1 * lo.abs() } else { 1.0 };
        return (lo - pad, hi + pad);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Every k-th sample so that a curve has at most about `max_points` points.
pub(crate) fn decimate(t: &[f64], v: &[f64], max_points: usize) -> Vec<(f64, f64)> {
    let step = (t.len() / max_points.max(1)).max(1);
    let mut pts: Vec<(f64, f64)> = t
        .iter()
        .zip(v)
        .step_by(step)
        .map(|(&a, &b)| (a, b))
        .collect();
    if let (Some(&a), Some(&b)) = (t.last(), v.last())
        && pts.last() != Some(&(a, b))
    {
        pts.push((a, b));
    }
    pts
}

pub(crate) fn case_kind_name(k: CaseKind) -> &'static str {
    match k {
        CaseKind::Step => "set-point step",
        CaseKind::ConstantDisturbance => "constant input disturbance",
        CaseKind::SineDisturbance => "sinusoidal input disturbance",
    }
}

/// Log-spaced frequencies.
pub(crate) fn log_freqs(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    (0..n)
        .map(|i| 10f64.powf(a + (b - a) * i as f64 / (n - 1).max(1) as f64))
        .collect()
}

/// Continuous phase (radians) of a sampled response: each value's branch nearest the last.
pub(crate) fn unwrap(values: &[Complex64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(values.len());
    let mut last: Option<f64> = None;
    for v in values {
        let p = v.arg();
        let q = match last {
            Some(l) => nearest_branch(p, l),
            None => p,
        };
        out.push(q);
        last = Some(q);
    }
    out
}

/// `phase + 2πk` nearest `target`.
pub(crate) fn nearest_branch(phase: f64, target: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    phase + ((target - phase) / tau).round() * tau
}

/// Interpolated unwrapped phase (radians) at `w` on the grid `ws` with phases `ph`, then the
/// branch of `arg(value)` nearest it.
pub(crate) fn phase_at(ws: &[f64], ph: &[f64], w: f64, value: Complex64) -> f64 {
    let i = ws
        .partition_point(|&x| x < w)
        .min(ws.len().saturating_sub(1));
    let guess = ph.get(i).copied().unwrap_or(0.0);
    nearest_branch(value.arg(), guess)
}

pub(crate) fn db(v: Complex64) -> f64 {
    20.0 * v.norm().log10()
}

/// A number rounded to 4 significant digits for titles, labels and captions (`20`, `0.2`,
/// `7.109`; see [`crate::plot::fmt_sig`]).
pub(crate) fn sig(x: f64) -> String {
    crate::plot::fmt_sig(x, 4)
}

/// [`sig`] with a unit, `—` for none.
pub(crate) fn opt_sig(x: Option<f64>, unit: &str) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "—".into(), |v| format!("{}{unit}", sig(v)))
}

/// A name in running text (figure titles, captions, headings): in typographic quotes, never
/// Markdown backticks.
pub(crate) fn quoted(name: &str) -> String {
    format!("“{name}”")
}

/// Every figure of a scene's report, in the order of `index.html`.
///
/// # Errors
/// As the figure functions.
pub fn figures(plan: &ScenePlan, report: &SceneRun) -> Result<(Vec<Figure>, Value)> {
    let mut all = case_figures(plan, report)?;
    all.extend(bode_figures(report)?);
    all.push(nyquist_figure(report)?);
    let (robust, numbers) = robustness_figures(plan, report)?;
    all.extend(robust);
    all.extend(ident_figures(report)?);
    all.extend(tuning_figures(report)?);
    Ok((all, numbers))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_follows_a_delay_past_pi() {
        let ws: Vec<f64> = (0..100).map(|i| 0.1 * f64::from(i)).collect();
        let v: Vec<Complex64> = ws
            .iter()
            .map(|&w| Complex64::from_polar(1.0, -w * 1.0))
            .collect();
        let p = unwrap(&v);
        for (w, p) in ws.iter().zip(&p) {
            assert!((p + w).abs() < 1e-9, "phase {p} at {w}");
        }
    }

    #[test]
    fn padded_range_handles_flat_and_empty_data() {
        assert_eq!(padded_range([].into_iter()), (-1.0, 1.0));
        let (lo, hi) = padded_range([2.0, 2.0].into_iter());
        assert!(lo < 2.0 && hi > 2.0);
        let (lo, hi) = padded_range([0.0, 10.0, f64::NAN].into_iter());
        assert!((lo + 0.5).abs() < 1e-12 && (hi - 10.5).abs() < 1e-12);
    }

    #[test]
    fn decimate_keeps_the_last_sample() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let p = decimate(&t, &t, 3);
        assert_eq!(p.first(), Some(&(0.0, 0.0)));
        assert_eq!(p.last(), Some(&(9.0, 9.0)));
        assert!(p.len() <= 5);
    }
}
