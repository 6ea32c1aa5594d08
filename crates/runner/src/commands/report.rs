//! `flexarm report SCENE --out DIR [--backend rapier|linear] [--mcap]`: runs a scene as
//! `flexarm run` does and writes its figures (SVG), an `index.html` that shows them with
//! captions, and a `report.json` with the metrics.
//!
//! ```text
//! SCENE ─ read + Scene::parse ─ pipeline::run_scene (identify → design → runs → metrics)
//!   ├─ per case:        y(t) of every controller, reference dashed   ─▶ case-<i>-y.svg
//!   │                   control torque u(t) of every controller       ─▶ case-<i>-u.svg
//!   ├─ every design:    G(jω) = P0(jω)·C(jω) on the nominal model (OpenLoop, exact delay)
//!   │                   ─▶ bode-magnitude.svg, bode-phase.svg (crossings + GM/PM marked)
//!   │                   ─▶ nyquist.svg (near −1, circle of radius VM around −1 per design)
//!   ├─ first proposed:  analyze vm-map (G's study, scene K̂, T̂d, a, e, f, ωd, ε) ─▶ vm-map.svg
//!   │                   analyze uncertainty (Figs. 10 and 12)  ─▶ uncertainty.svg, mismatch.svg
//!   ├─ [identification] FRF estimate at the excited lines vs identified and nominal models
//!   │                   ─▶ ident-magnitude.svg, ident-phase.svg
//!   └─ index.html (figures + captions + metric tables), report.json, [<stem>.mcap]
//! ```
//!
//! Exit codes as `flexarm run`: 0 every expectation holds, 1 one failed, 2 error.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use num_complex::Complex64;
use serde_json::{Value, json};

use flexarm_control::{DelayTf, Margins, OpenLoop, PlantModel};

use crate::cli::{EXIT_EXPECTATION_FAILED, EXIT_OK};
use crate::commands::analyze::{ControllerArgs, UncertaintyArgs, VmMapArgs, uncertainty, vm_map};
use crate::commands::identify::BackendArg;
use crate::pipeline::{self, DesignKind, Designed, RunOptions, SceneReport};
use crate::plot::{Axis, LegendPos, LinePlot, Marker, Series, escape};
use crate::scene::{Backend, CaseKind, Scene, SceneError};

/// Worker threads of the closed-loop runs.
const THREADS: usize = crate::commands::run::THREADS;
/// Frequency range of the Bode plots (rad/s).
const BODE_FREQ_RAD_S: (f64, f64) = (1e-2, 1e3);
/// Frequencies of the Bode and Nyquist curves.
const BODE_POINTS: usize = 3000;
/// Lowest phase drawn on the Bode phase plot (degrees); the delay turns the phase without end.
const PHASE_FLOOR_DEG: f64 = -1080.0;
/// Grid of the VM map in the report (gains × delays × frequencies).
const VM_MAP_GRID: (usize, usize, usize) = (80, 80, 1500);
/// Frequencies of test (23) in the uncertainty study of the report.
const UNCERTAINTY_FREQ_POINTS: usize = 5000;
/// Line colours, one per controller (then repeated).
const COLORS: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

/// Flags of `flexarm report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The scene file to run and report.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Folder of the report (created if missing): SVG figures, index.html, report.json.
    #[arg(long = "out", value_name = "DIR")]
    pub out_dir: PathBuf,
    /// Simulation backend (default: the scene's `sim.backend`).
    #[arg(long, value_enum)]
    pub backend: Option<BackendArg>,
    /// Also write the MCAP log of the runs as `DIR/<scene stem>.mcap`.
    #[arg(long)]
    pub mcap: bool,
}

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

fn color(i: usize) -> String {
    COLORS[i % COLORS.len()].to_string()
}

fn series(label: Option<String>, points: Vec<(f64, f64)>, color: String, dash: bool) -> Series {
    Series {
        label,
        points,
        color,
        width: 1.6,
        dash: dash.then(|| "6 4".to_string()),
    }
}

/// `(lo, hi)` of finite values padded by 5 % (a flat signal gets ±1 or ±10 % of its value).
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
fn decimate(t: &[f64], v: &[f64], max_points: usize) -> Vec<(f64, f64)> {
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

fn case_kind_name(k: CaseKind) -> &'static str {
    match k {
        CaseKind::Step => "set-point step",
        CaseKind::ConstantDisturbance => "constant input disturbance",
        CaseKind::SineDisturbance => "sinusoidal input disturbance",
    }
}

/// The y(t) and u(t) figures of every case (the paper's Figs. 3–5, 8, 9, 11 in kind).
///
/// # Errors
/// A figure that cannot be drawn (no samples).
pub fn case_figures(scene: &Scene, report: &SceneReport) -> Result<Vec<Figure>> {
    let mut out = Vec::new();
    for (k, case) in scene.case.iter().enumerate() {
        let runs: Vec<_> = report.runs.iter().filter(|r| r.case == case.name).collect();
        let Some(first) = runs.first() else { continue };
        let t_end = first.t_s.last().copied().unwrap_or(1.0).max(1e-6);
        let mut ys = Vec::new();
        let mut us = Vec::new();
        for (i, r) in runs.iter().enumerate() {
            let status = if r.stable { "" } else { " (unstable)" };
            ys.push(series(
                Some(format!("{}{status}", r.controller)),
                decimate(&r.t_s, &r.y, 4000),
                color(i),
                false,
            ));
            us.push(series(
                Some(r.controller.clone()),
                decimate(&r.t_s, &r.u, 4000),
                color(i),
                false,
            ));
        }
        ys.push(series(
            Some("reference r".into()),
            decimate(&first.t_s, &first.r, 4000),
            "#000000".into(),
            true,
        ));
        if first.kind != CaseKind::Step {
            us.push(series(
                Some("disturbance d".into()),
                decimate(&first.t_s, &first.d, 4000),
                "#555555".into(),
                true,
            ));
        }
        let clip = |v: &[f64]| v.iter().map(|x| x.clamp(-1e3, 1e3)).collect::<Vec<_>>();
        let y_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.y))
                .chain(first.r.iter().copied()),
        );
        let u_range = padded_range(
            runs.iter()
                .flat_map(|r| clip(&r.u))
                .chain(first.d.iter().copied()),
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
                backend_name(report.backend),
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

fn backend_name(b: Backend) -> String {
    format!("{b:?}").to_lowercase()
}

/// The feedback part `C(s)` of a design (the loop is `G = P0·C`).
///
/// # Errors
/// A baseline whose feedback controller cannot be built.
pub fn feedback(d: &Designed) -> Result<DelayTf> {
    Ok(match &d.kind {
        DesignKind::Proposed(s) => s.c1(),
        DesignKind::Baseline(t) => t
            .feedback_controller()
            .with_context(|| format!("controller `{}`", d.name))?,
    })
}

/// Log-spaced frequencies.
fn log_freqs(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    (0..n)
        .map(|i| 10f64.powf(a + (b - a) * i as f64 / (n - 1).max(1) as f64))
        .collect()
}

/// Continuous phase (radians) of a sampled response: each value's branch nearest the last.
fn unwrap(values: &[Complex64]) -> Vec<f64> {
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
fn nearest_branch(phase: f64, target: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    phase + ((target - phase) / tau).round() * tau
}

/// Interpolated unwrapped phase (radians) at `w` on the grid `ws` with phases `ph`, then the
/// branch of `arg(value)` nearest it.
fn phase_at(ws: &[f64], ph: &[f64], w: f64, value: Complex64) -> f64 {
    let i = ws
        .partition_point(|&x| x < w)
        .min(ws.len().saturating_sub(1));
    let guess = ph.get(i).copied().unwrap_or(0.0);
    nearest_branch(value.arg(), guess)
}

fn db(v: Complex64) -> f64 {
    20.0 * v.norm().log10()
}

fn fmt_opt(x: Option<f64>, prec: usize, unit: &str) -> String {
    x.filter(|v| v.is_finite())
        .map_or_else(|| "—".into(), |v| format!("{v:.prec$}{unit}"))
}

/// One design's open loop on the nominal model.
struct Loop<'a> {
    design: &'a Designed,
    open_loop: OpenLoop,
    margins: &'a Margins,
}

fn loops<'a>(report: &'a SceneReport) -> Result<Vec<Loop<'a>>> {
    report
        .designs
        .iter()
        .map(|d| {
            let c = feedback(d)?;
            let open_loop = OpenLoop::from_plant(&report.ident.nominal, &c)
                .with_context(|| format!("controller `{}`: open loop", d.name))?;
            Ok(Loop {
                design: d,
                open_loop,
                margins: &d.margins,
            })
        })
        .collect()
}

/// Bode magnitude and phase of every controller's open loop on the nominal plant, with the
/// gain crossings (PM) and the phase crossings (GM) marked.
///
/// # Errors
/// A loop that cannot be formed or a figure that cannot be drawn.
pub fn bode_figures(report: &SceneReport) -> Result<Vec<Figure>> {
    let ls = loops(report)?;
    let ws = log_freqs(BODE_FREQ_RAD_S.0, BODE_FREQ_RAD_S.1, BODE_POINTS);
    let mut mag_series = Vec::new();
    let mut ph_series = Vec::new();
    let mut mag_markers = Vec::new();
    let mut ph_markers = Vec::new();
    let mut ph_all = Vec::new();
    let mut mag_all = Vec::new();
    let mut caption = Vec::new();
    for (i, l) in ls.iter().enumerate() {
        let g: Vec<Complex64> = ws.iter().map(|&w| l.open_loop.freq_response(w)).collect();
        let ph = unwrap(&g);
        let name = &l.design.name;
        mag_series.push(series(
            Some(format!("{name}: |G(jω)|")),
            ws.iter().zip(&g).map(|(&w, &v)| (w, db(v))).collect(),
            color(i),
            false,
        ));
        ph_series.push(series(
            Some(format!("{name}: ∠G(jω)")),
            ws.iter()
                .zip(&ph)
                .map(|(&w, &p)| (w, p.to_degrees()))
                .collect(),
            color(i),
            false,
        ));
        mag_all.extend(g.iter().map(|&v| db(v)));
        ph_all.extend(ph.iter().map(|p| p.to_degrees()));
        let m = l.margins;
        if let Some(pm) = &m.phase_margin {
            let v = l.open_loop.freq_response(pm.freq_rad_s);
            mag_markers.push(Marker {
                label: format!("{name}: ωc = {:.3} rad/s", pm.freq_rad_s),
                x: pm.freq_rad_s,
                y: 0.0,
                color: color(i),
            });
            ph_markers.push(Marker {
                label: format!("{name}: PM = {:.1}°", pm.phase_margin_deg),
                x: pm.freq_rad_s,
                y: phase_at(&ws, &ph, pm.freq_rad_s, v).to_degrees(),
                color: color(i),
            });
        }
        if let Some(gm) = &m.gain_margin {
            let v = l.open_loop.freq_response(gm.freq_rad_s);
            mag_markers.push(Marker {
                label: format!("{name}: GM = {:.2} ({:.1} dB)", gm.gain_margin, db(v).abs()),
                x: gm.freq_rad_s,
                y: db(v),
                color: color(i),
            });
            ph_markers.push(Marker {
                label: format!("{name}: ω180 = {:.3} rad/s", gm.freq_rad_s),
                x: gm.freq_rad_s,
                y: phase_at(&ws, &ph, gm.freq_rad_s, v).to_degrees(),
                color: color(i),
            });
        }
        caption.push(format!(
            "{name}: GM {}, PM {}, DM {}, VM {:.3}",
            fmt_opt(m.gm(), 3, ""),
            fmt_opt(m.pm_deg(), 2, "°"),
            fmt_opt(m.dm_s(), 4, " s"),
            m.vector_margin
        ));
    }
    let (mlo, mhi) = padded_range(mag_all.into_iter().map(|v| v.clamp(-150.0, 150.0)));
    let (plo, phi) = padded_range(ph_all.into_iter().map(|v| v.max(PHASE_FLOOR_DEG)));
    // The 0 dB line and the −180° line as references.
    mag_series.push(series(
        None,
        vec![(BODE_FREQ_RAD_S.0, 0.0), (BODE_FREQ_RAD_S.1, 0.0)],
        "#888888".into(),
        true,
    ));
    ph_series.push(series(
        None,
        vec![(BODE_FREQ_RAD_S.0, -180.0), (BODE_FREQ_RAD_S.1, -180.0)],
        "#888888".into(),
        true,
    ));
    let mag = LinePlot {
        title: "Open loop G(jω) = P0(jω)·C(jω): magnitude".into(),
        x: Axis::log10("frequency ω (rad/s)", BODE_FREQ_RAD_S.0, BODE_FREQ_RAD_S.1),
        y: Axis::linear("|G(jω)| (dB)", mlo.min(-10.0), mhi.max(10.0)),
        series: mag_series,
        markers: mag_markers,
        legend: LegendPos::Outside,
    };
    let phase = LinePlot {
        title: "Open loop G(jω) = P0(jω)·C(jω): phase".into(),
        x: Axis::log10("frequency ω (rad/s)", BODE_FREQ_RAD_S.0, BODE_FREQ_RAD_S.1),
        y: Axis::linear("∠G(jω) (°)", plo.min(-200.0), phi.max(0.0)),
        series: ph_series,
        markers: ph_markers,
        legend: LegendPos::Outside,
    };
    let section = "Open loop on the nominal plant".to_string();
    Ok(vec![
        Figure {
            file: "bode-magnitude.svg".into(),
            section: section.clone(),
            caption: format!(
                "Bode magnitude of each controller's open loop on the nominal plant model \
                 (exact delay), 0 dB dashed; gain crossings ωc and the gain margin marked. {}.",
                caption.join("; ")
            ),
            svg: mag.to_svg()?,
        },
        Figure {
            file: "bode-phase.svg".into(),
            section,
            caption: format!(
                "Bode phase (unwrapped, drawn down to {PHASE_FLOOR_DEG}°), −180° dashed; the \
                 phase margin at ωc and the phase crossing ω180 marked."
            ),
            svg: phase.to_svg()?,
        },
    ])
}

/// Nyquist plot near −1: G(jω) for ω > 0 (solid) and ω < 0 (dashed), the critical point
/// and a circle of radius VM around −1 per controller, touching the curve at its nearest point.
///
/// # Errors
/// A loop that cannot be formed or a figure that cannot be drawn.
pub fn nyquist_figure(report: &SceneReport) -> Result<Figure> {
    let ls = loops(report)?;
    // Equal scales on both axes (plot area 710 × 452 px).
    let (im_lo, im_hi) = (-1.8, 1.8);
    let width = (im_hi - im_lo) * 710.0 / 452.0;
    let (re_lo, re_hi) = (-1.0 - 0.5 * width, -1.0 + 0.5 * width);
    let ws = log_freqs(1e-3, 3e3, 12_000);
    let near = |v: &Complex64| {
        v.re > re_lo - width && v.re < re_hi + width && v.im > 2.0 * im_lo && v.im < 2.0 * im_hi
    };
    // Only the part of the curve near the window (and one point beyond, so that lines still
    // cross the frame); the rest breaks the polyline.
    let window = |g: &[Complex64], sign: f64| -> Vec<(f64, f64)> {
        (0..g.len())
            .map(|k| {
                let keep =
                    near(&g[k]) || (k > 0 && near(&g[k - 1])) || g.get(k + 1).is_some_and(&near);
                if keep {
                    (g[k].re, sign * g[k].im)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect()
    };
    let mut ss = Vec::new();
    let mut markers = vec![Marker {
        label: "critical point −1".into(),
        x: -1.0,
        y: 0.0,
        color: "#000000".into(),
    }];
    let mut caption = Vec::new();
    for (i, l) in ls.iter().enumerate() {
        let name = &l.design.name;
        let g: Vec<Complex64> = ws.iter().map(|&w| l.open_loop.freq_response(w)).collect();
        ss.push(series(
            Some(format!("{name}: G(jω), ω > 0")),
            window(&g, 1.0),
            color(i),
            false,
        ));
        ss.push(Series {
            label: None,
            points: window(&g, -1.0),
            color: color(i),
            width: 0.8,
            dash: Some("3 3".into()),
        });
        let vm = l.margins.vector_margin;
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = (k as f64).to_radians();
                (-1.0 + vm * a.cos(), vm * a.sin())
            })
            .collect();
        ss.push(Series {
            label: Some(format!("{name}: |1 + G| = VM = {vm:.3}")),
            points: circle,
            color: color(i),
            width: 1.0,
            dash: Some("6 4".into()),
        });
        let v = l
            .open_loop
            .freq_response(l.margins.vector_margin_freq_rad_s);
        markers.push(Marker {
            label: format!(
                "{name}: nearest at ω = {:.3} rad/s",
                l.margins.vector_margin_freq_rad_s
            ),
            x: v.re,
            y: v.im,
            color: color(i),
        });
        caption.push(format!(
            "{name}: VM {vm:.3} at {:.3} rad/s",
            l.margins.vector_margin_freq_rad_s
        ));
    }
    let plot = LinePlot {
        title: "Nyquist plot near −1 with the vector-margin circles".into(),
        x: Axis::linear("Re G(jω)", re_lo, re_hi),
        y: Axis::linear("Im G(jω)", im_lo, im_hi),
        series: ss,
        markers,
        legend: LegendPos::Outside,
    };
    Ok(Figure {
        file: "nyquist.svg".into(),
        section: "Open loop on the nominal plant".into(),
        caption: format!(
            "Nyquist plot of each open loop near −1 (equal scales; ω < 0 thin dashed); the \
             dashed circle around −1 has the vector margin min |1 + G(jω)| as radius. {}.",
            caption.join("; ")
        ),
        svg: plot.to_svg()?,
    })
}

/// The controller flags of the robustness studies from a proposed design of the scene.
fn controller_args(d: &Designed) -> Option<(ControllerArgs, bool)> {
    let DesignKind::Proposed(s) = &d.kind else {
        return None;
    };
    let p = s.params();
    Some((
        ControllerArgs {
            gain_hat: p.gain_hat,
            delay_hat_s: p.delay_hat_s,
            a: p.a,
            e: p.e,
            f: p.f,
            disturbance_freq_rad_s: p.disturbance_freq_rad_s,
            epsilon_s: p.epsilon_s,
        },
        p.r0_hat.is_none(),
    ))
}

/// The robustness figures of the first proposed controller (engineer G's `analyze vm-map`
/// and `analyze uncertainty` studies) and their numbers for `report.json`.
///
/// # Errors
/// A study or figure that fails.
pub fn robustness_figures(report: &SceneReport) -> Result<(Vec<Figure>, Value)> {
    let Some((d, (controller, ignore))) = report
        .designs
        .iter()
        .find_map(|d| controller_args(d).map(|c| (d, c)))
    else {
        return Ok((Vec::new(), Value::Null));
    };
    let nominal = &report.ident.nominal;
    let vm_args = VmMapArgs {
        k_min: 1.0,
        k_max: 60.0,
        k_points: VM_MAP_GRID.0,
        td_min_s: 0.0,
        td_max_s: 0.55,
        td_points: VM_MAP_GRID.1,
        freq_points: VM_MAP_GRID.2,
        freq_min_rad_s: 1e-3,
        freq_max_rad_s: None,
        plant_gain: nominal.gain,
        plant_delay_s: nominal.delay_s,
        controller: controller.clone(),
        ignore_flexible_modes: ignore,
        csv: None,
        svg: None,
        json: false,
    };
    let vm = vm_map::compute(&vm_args).context("VM map")?;
    let unc_args = UncertaintyArgs {
        variation: 0.2,
        random: 0,
        seed: 1,
        mismatch: 0.25,
        freq_points: UNCERTAINTY_FREQ_POINTS,
        controller,
        svg: None,
        svg_mismatch: None,
        json: false,
    };
    let unc = uncertainty::compute(&unc_args).context("uncertainty study")?;
    let section = format!(
        "Robustness of `{}` (paper's R0 as the plant family)",
        d.name
    );
    let passed = unc.perturbations.iter().filter(|p| p.test.passed).count();
    let figures = vec![
        Figure {
            file: "vm-map.svg".into(),
            section: section.clone(),
            caption: format!(
                "Vector margin of `{}` (K̂ = {:.3}, T̂d = {:.3} s) over plants K/s·R0·e^(−Td·s) \
                 with the paper's R0 ({} × {} grid, {} frequencies); VM = 0 is the stability \
                 boundary; the scene's nominal point K = {:.3}, Td = {:.3} s has VM {:.3}.",
                d.name,
                d.model.gain,
                d.model.delay_s,
                VM_MAP_GRID.0,
                VM_MAP_GRID.1,
                VM_MAP_GRID.2,
                nominal.gain,
                nominal.delay_s,
                vm.nominal_vm
            ),
            svg: vm_map::to_svg(&vm_args, &vm)?,
        },
        Figure {
            file: "uncertainty.svg".into(),
            section: section.clone(),
            caption: format!(
                "Multiplicative perturbations |Δm(jω)| of ±20 % on each of the 8 parameters \
                 against 1/|T0(jω)| (the paper's Fig. 10): {passed} of {} pass test (23).",
                unc.perturbations.len()
            ),
            svg: uncertainty::fig10_svg(&unc_args, &unc)?,
        },
        Figure {
            file: "mismatch.svg".into(),
            section,
            caption: format!(
                "Flexible modes unmodelled and K, Td +25 % (the paper's Fig. 12): {}.",
                unc.mismatch
                    .iter()
                    .map(|m| format!(
                        "{} {}",
                        m.controller,
                        if m.test.passed { "passes" } else { "fails" }
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            svg: uncertainty::fig12_svg(&unc_args, &unc)?,
        },
    ];
    let numbers = json!({
        "controller": d.name,
        "vm_map": {
            "nominal_vm": vm.nominal_vm,
            "nominal_vm_map": vm.nominal_vm_map,
            "stable_fraction": vm.stable_fraction(),
            "boundary_disagreements": vm.disagreements().len(),
        },
        "uncertainty": {
            "perturbations": unc.perturbations.len(),
            "passed": passed,
            "mismatch": unc.mismatch.iter().map(|m| json!({
                "controller": m.controller,
                "passed": m.test.passed,
                "min_ratio": m.test.min_ratio,
                "worst_freq_rad_s": m.test.worst_freq_rad_s,
            })).collect::<Vec<_>>(),
        },
    });
    Ok((figures, numbers))
}

/// Identified vs nominal frequency response (magnitude and phase) with the FRF estimate at
/// the excited lines, when the scene ran an identification experiment.
///
/// # Errors
/// An FRF estimate, model response or figure that fails.
pub fn ident_figures(report: &SceneReport) -> Result<Vec<Figure>> {
    let (Some(record), Some(identified)) = (&report.ident.record, &report.ident.identified) else {
        return Ok(Vec::new());
    };
    let frf = flexarm_ident::estimate(record, &flexarm_ident::FrfOptions::default())
        .context("FRF estimate")?;
    let (Some(&lo), Some(&hi)) = (frf.freq_rad_s.first(), frf.freq_rad_s.last()) else {
        return Ok(Vec::new());
    };
    let (w_lo, w_hi) = (lo / 1.5, hi * 1.5);
    let w_hi = frf
        .dt_s
        .map_or(w_hi, |dt| w_hi.min(0.99 * std::f64::consts::PI / dt));
    let ws = log_freqs(w_lo, w_hi, 2000);
    let models: [(&str, &PlantModel, &str, bool); 2] = [
        ("nominal model", &report.ident.nominal, "#000000", true),
        ("identified model", &identified.model, "#d62728", false),
    ];
    let mut mag = Vec::new();
    let mut ph = Vec::new();
    let mut nominal_phase = Vec::new();
    for (name, m, c, dash) in models {
        let g = flexarm_ident::model::response(m, &ws, frf.dt_s)
            .with_context(|| format!("{name} response"))?;
        let p = unwrap(&g);
        mag.push(series(
            Some(name.into()),
            ws.iter().zip(&g).map(|(&w, &v)| (w, db(v))).collect(),
            c.into(),
            dash,
        ));
        ph.push(series(
            Some(name.into()),
            ws.iter()
                .zip(&p)
                .map(|(&w, &v)| (w, v.to_degrees()))
                .collect(),
            c.into(),
            dash,
        ));
        if nominal_phase.is_empty() {
            nominal_phase = p;
        }
    }
    // The estimate at each excited line as a small cross (NaN breaks the polyline).
    let nan = (f64::NAN, f64::NAN);
    let mut mag_pts = Vec::new();
    let mut ph_pts = Vec::new();
    let mut mags = Vec::new();
    let mut phs = Vec::new();
    for (&w, &v) in frf.freq_rad_s.iter().zip(&frf.response) {
        let m = db(v);
        let p = phase_at(&ws, &nominal_phase, w, v).to_degrees();
        mags.push(m);
        phs.push(p);
        mag_pts.extend([
            (w / 1.03, m),
            (w * 1.03, m),
            nan,
            (w, m - 1.0),
            (w, m + 1.0),
            nan,
        ]);
        ph_pts.extend([
            (w / 1.03, p),
            (w * 1.03, p),
            nan,
            (w, p - 8.0),
            (w, p + 8.0),
            nan,
        ]);
    }
    let line = |points| Series {
        label: Some(format!("FRF estimate at the {} excited lines", frf.len())),
        points,
        color: "#1f77b4".into(),
        width: 1.4,
        dash: None,
    };
    mag.push(line(mag_pts));
    ph.push(line(ph_pts));
    let all_mag = mag
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(mags)
        .collect::<Vec<_>>();
    let all_ph = ph
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .chain(phs)
        .collect::<Vec<_>>();
    let (mlo, mhi) = padded_range(all_mag.into_iter().map(|v| v.clamp(-200.0, 200.0)));
    let (plo, phi) = padded_range(all_ph.into_iter().map(|v| v.max(PHASE_FLOOR_DEG)));
    let mag_plot = LinePlot {
        title: "Plant frequency response: identified vs nominal (magnitude)".into(),
        x: Axis::log10("frequency ω (rad/s)", w_lo, w_hi),
        y: Axis::linear("|P(jω)| (dB, rad/s per N·m)", mlo, mhi),
        series: mag,
        markers: Vec::new(),
        legend: LegendPos::Outside,
    };
    let ph_plot = LinePlot {
        title: "Plant frequency response: identified vs nominal (phase)".into(),
        x: Axis::log10("frequency ω (rad/s)", w_lo, w_hi),
        y: Axis::linear("∠P(jω) (°)", plo, phi),
        series: ph,
        markers: Vec::new(),
        legend: LegendPos::Outside,
    };
    let q = &identified.quality;
    let section = "Identification".to_string();
    let sampled = if frf.dt_s.is_some() {
        " (models evaluated ZOH-sampled, as the estimate)"
    } else {
        ""
    };
    Ok(vec![
        Figure {
            file: "ident-magnitude.svg".into(),
            section: section.clone(),
            caption: format!(
                "Magnitude of the torque → motor-rate response: the FRF estimate at the {} \
                 excited multisine lines (crosses), the identified model (fit rms relative \
                 error {:.2e}) and the nominal model (dashed){sampled}. Identified K = {:.4}, \
                 Td = {:.4} s vs nominal K = {:.4}, Td = {:.4} s.",
                frf.len(),
                q.rms_rel_error,
                identified.model.gain,
                identified.model.delay_s,
                report.ident.nominal.gain,
                report.ident.nominal.delay_s
            ),
            svg: mag_plot.to_svg()?,
        },
        Figure {
            file: "ident-phase.svg".into(),
            section,
            caption: "Phase of the same responses (unwrapped; each estimate on the branch \
                      nearest the nominal phase)."
                .into(),
            svg: ph_plot.to_svg()?,
        },
    ])
}

/// Every figure of a scene's report, in the order of `index.html`.
///
/// # Errors
/// As the figure functions.
pub fn figures(scene: &Scene, report: &SceneReport) -> Result<(Vec<Figure>, Value)> {
    let mut all = case_figures(scene, report)?;
    all.extend(bode_figures(report)?);
    all.push(nyquist_figure(report)?);
    let (robust, numbers) = robustness_figures(report)?;
    all.extend(robust);
    all.extend(ident_figures(report)?);
    Ok((all, numbers))
}

fn html_table(head: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = String::from("<table>\n<tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr>\n");
    for r in rows {
        s.push_str("<tr>");
        for c in r {
            let _ = write!(s, "<td>{}</td>", escape(c));
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    s
}

/// The `index.html` of a report: metric tables, then every figure with its caption.
#[must_use]
pub fn index_html(
    scene: &Scene,
    scene_path: &Path,
    report: &SceneReport,
    figures: &[Figure],
) -> String {
    let title = format!("flexarm report — {}", scene_path.display());
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{t}</title>\n<style>\n\
         body {{ font-family: sans-serif; margin: 24px; max-width: 1300px; }}\n\
         figure {{ margin: 16px 0 32px 0; }}\n\
         figure img {{ max-width: 100%; border: 1px solid #ddd; }}\n\
         figcaption {{ font-size: 14px; color: #333; max-width: 1100px; }}\n\
         table {{ border-collapse: collapse; font-size: 13px; margin-bottom: 16px; }}\n\
         td, th {{ border: 1px solid #ccc; padding: 3px 8px; text-align: right; }}\n\
         .ok {{ color: #2ca02c; }} .fail {{ color: #d62728; }}\n\
         </style>\n</head>\n<body>\n<h1>{t}</h1>\n",
        t = escape(&title)
    );
    if let Some(d) = &scene.description {
        let _ = writeln!(s, "<p>{}</p>", escape(d));
    }
    let _ = writeln!(
        s,
        "<p>Backend {}, dt {} s, seed {}. {}</p>",
        backend_name(report.backend),
        scene.sim.dt_s,
        scene.sim.seed,
        if report.all_ok() {
            "<span class=\"ok\">Every expectation holds.</span>"
        } else {
            "<span class=\"fail\">An expectation failed.</span>"
        }
    );
    s.push_str("<h2>Controllers (margins on the nominal plant model)</h2>\n");
    let rows: Vec<Vec<String>> = report
        .designs
        .iter()
        .map(|d| {
            let m = &d.margins;
            vec![
                d.name.clone(),
                match d.kind {
                    DesignKind::Proposed(_) => "proposed".into(),
                    DesignKind::Baseline(_) => "baseline".into(),
                },
                format!("{:.4}", d.model.gain),
                format!("{:.4}", d.model.delay_s),
                fmt_opt(m.gm(), 3, ""),
                fmt_opt(m.pm_deg(), 2, ""),
                fmt_opt(m.dm_s(), 4, ""),
                format!("{:.4}", m.vector_margin),
                if d.stability.is_stable() {
                    "stable".into()
                } else {
                    "UNSTABLE".into()
                },
            ]
        })
        .collect();
    s.push_str(&html_table(
        &[
            "name", "kind", "K̂", "T̂d (s)", "GM", "PM (°)", "DM (s)", "VM", "verdict",
        ],
        &rows,
    ));
    s.push_str("<h2>Runs</h2>\n");
    let rows: Vec<Vec<String>> = report
        .runs
        .iter()
        .map(|r| {
            let m = &r.metrics;
            vec![
                r.controller.clone(),
                r.case.clone(),
                if r.stable { "yes".into() } else { "NO".into() },
                fmt_opt(m.settling_time_s, 3, ""),
                fmt_opt(m.overshoot_pct, 2, ""),
                fmt_opt(m.iae, 4, ""),
                fmt_opt(m.disturbance_peak, 4, ""),
                fmt_opt(m.recovery_time_s, 2, ""),
                m.residual
                    .map_or_else(|| "—".into(), |v| format!("{v:.3e}")),
            ]
        })
        .collect();
    s.push_str(&html_table(
        &[
            "controller",
            "case",
            "stable",
            "settling (s)",
            "overshoot (%)",
            "IAE",
            "peak (rad/s)",
            "recovery (s)",
            "residual",
        ],
        &rows,
    ));
    if !report.expectations.is_empty() {
        s.push_str("<h2>Expectations</h2>\n<ul>\n");
        for e in &report.expectations {
            let _ = writeln!(
                s,
                "<li class=\"{}\">{} {} (value {}, limit {})</li>",
                if e.ok { "ok" } else { "fail" },
                if e.ok { "ok" } else { "FAIL" },
                escape(&e.name),
                escape(&e.value.to_string()),
                escape(&e.limit.to_string())
            );
        }
        s.push_str("</ul>\n");
    }
    let mut section = "";
    for (i, f) in figures.iter().enumerate() {
        if f.section != section {
            section = &f.section;
            let _ = writeln!(s, "<h2>{}</h2>", escape(section));
        }
        let _ = writeln!(
            s,
            "<figure>\n<img src=\"{file}\" alt=\"{file}\">\n<figcaption>Figure {n}. {c}</figcaption>\n</figure>",
            file = escape(&f.file),
            n = i + 1,
            c = escape(&f.caption)
        );
    }
    s.push_str("</body>\n</html>\n");
    s
}

fn write(dir: &Path, name: &str, text: &str) -> Result<PathBuf> {
    let path = dir.join(name);
    std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}

/// Runs `flexarm report`.
///
/// # Errors
/// An invalid scene (before anything is written), a failed run, study or figure, or a file
/// that cannot be written.
pub fn run(args: &ReportArgs) -> Result<u8> {
    let text = std::fs::read_to_string(&args.scene).map_err(|source| SceneError::Io {
        path: args.scene.clone(),
        source,
    })?;
    let scene = Scene::parse(&text, &args.scene)?;
    let options = RunOptions {
        backend: args.backend.map(Backend::from),
        threads: THREADS,
        stop: None,
        progress: None,
    };
    let report = pipeline::run_scene(&scene, &options)
        .with_context(|| format!("{}: run failed", args.scene.display()))?;
    let (figs, robustness) = figures(&scene, &report)?;
    std::fs::create_dir_all(&args.out_dir)
        .with_context(|| format!("cannot create the output folder {}", args.out_dir.display()))?;
    for f in &figs {
        write(&args.out_dir, &f.file, &f.svg)?;
    }
    let mcap = if args.mcap {
        let stem = args
            .scene
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
        let params = pipeline::plant_params(&scene)?;
        let log = pipeline::log::write(
            &args.out_dir.join(format!("{stem}.mcap")),
            &scene,
            &args.scene,
            &text,
            &params,
            &report,
        )
        .context("cannot write the MCAP log")?;
        Value::String(log.path.display().to_string())
    } else {
        Value::Null
    };
    let html = index_html(&scene, &args.scene, &report, &figs);
    let index = write(&args.out_dir, "index.html", &html)?;
    let doc = json!({
        "scene": args.scene.display().to_string(),
        "backend": backend_name(report.backend),
        "identification": pipeline::identification_json(&report.ident),
        "designs": report.designs.iter().map(pipeline::design_json).collect::<Vec<_>>(),
        "runs": report.runs.iter().map(pipeline::run_json).collect::<Vec<_>>(),
        "expectations": report.expectations.iter().map(pipeline::expectation_json).collect::<Vec<_>>(),
        "robustness": robustness,
        "figures": figs.iter().map(|f| json!({"file": f.file, "section": f.section, "caption": f.caption})).collect::<Vec<_>>(),
        "mcap": mcap,
    });
    write(
        &args.out_dir,
        "report.json",
        &serde_json::to_string_pretty(&doc)?,
    )?;
    println!("report: {} ({} figures)", index.display(), figs.len());
    Ok(if report.all_ok() {
        EXIT_OK
    } else {
        EXIT_EXPECTATION_FAILED
    })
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
