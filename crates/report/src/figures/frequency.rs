//! Bode and Nyquist figures of every design's loop on the nominal model (exact delay).
//!
//! The Bode plots draw the margins as `margin` in MATLAB does: the gain margin as a vertical
//! line at the phase crossing ω180 from |G| up to 0 dB, the phase margin as a vertical line
//! at the gain crossing ωc from −180° to ∠G. The Nyquist plot draws the vector-margin circle
//! around −1 and the radius to the nearest point of the curve.

use num_complex::Complex64;

use flexarm_control::{Margins, OpenLoop};
use flexarm_scenario::design::ControllerDesign;
use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::verdict::LoopVerdict;

use super::*;
use crate::error::Result;
use crate::plot::{Axis, LinePlot, Marker, Series};

/// One design's open loop on the nominal model.
struct Loop<'a> {
    design: &'a ControllerDesign,
    open_loop: &'a OpenLoop,
    margins: &'a Margins,
    /// Its closed-loop verdict: an unstable loop gets no margin lines, every crossing
    /// marked instead, and UNSTABLE in the title.
    verdict: LoopVerdict,
}

/// Phase crossings of an unstable loop with a smaller |G| are not marked on the Nyquist
/// plot (they crowd the origin; the Bode phase plot marks every one).
const NYQUIST_MIN_GAIN: f64 = 0.1;

/// Labelled crossings per loop and kind on a figure of an unstable loop; further ones are
/// drawn as unlabelled ticks (the caption counts them).
const LABELLED_CROSSINGS: usize = 12;

/// `" — UNSTABLE: “a” (2 poles in the right half-plane), …"` for the title of a figure
/// showing unstable loops, empty when every loop is stable.
fn unstable_title(ls: &[Loop<'_>]) -> String {
    let bad: Vec<String> = ls
        .iter()
        .filter(|l| !l.verdict.margins_meaningful())
        .map(|l| {
            let why = l.verdict.poles().unwrap_or_else(|| "no verdict".into());
            format!("{} ({why})", quoted(&l.design.name))
        })
        .collect();
    if bad.is_empty() {
        String::new()
    } else {
        format!(" — UNSTABLE: {}", bad.join(", "))
    }
}

/// Every design's loop on the nominal model, as the design built it.
fn loops(report: &SceneRun) -> Vec<Loop<'_>> {
    report
        .designs
        .iter()
        .filter_map(|d| {
            d.analysis.as_ref().map(|a| Loop {
                design: d,
                open_loop: &a.open_loop,
                margins: &a.margins,
                verdict: LoopVerdict::of_analysis(a),
            })
        })
        .collect()
}

fn segment(points: Vec<(f64, f64)>, color: String, width: f64) -> Series {
    Series {
        label: None,
        points,
        color,
        width,
        dash: None,
    }
}

/// Bode magnitude and phase of every controller's open loop on the nominal plant, with the
/// gain margin and the phase margin drawn as vertical margin lines.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn bode_figures(report: &SceneRun) -> Result<Vec<Figure>> {
    let ls = loops(report);
    let ws = log_freqs(BODE_FREQ_RAD_S.0, BODE_FREQ_RAD_S.1, BODE_POINTS);
    let mut mag_series = Vec::new();
    let mut ph_series = Vec::new();
    let mut mag_markers = Vec::new();
    let mut ph_markers = Vec::new();
    let mut ph_all = Vec::new();
    let mut mag_all = Vec::new();
    let mut caption = Vec::new();
    // Lowest frequency at which some phase curve passes the floor.
    let mut leaves_at: Option<f64> = None;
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
        if let Some(k) = ph.iter().position(|p| p.to_degrees() < PHASE_FLOOR_DEG) {
            leaves_at = Some(leaves_at.map_or(ws[k], |w: f64| w.min(ws[k])));
        }
        let m = l.margins;
        if !l.verdict.margins_meaningful() {
            // No margin of an unstable loop: every crossing in the plotted band marked.
            let in_band = |w: f64| (BODE_FREQ_RAD_S.0..=BODE_FREQ_RAD_S.1).contains(&w);
            let gains: Vec<f64> = m
                .gain_crossings
                .iter()
                .map(|c| c.freq_rad_s)
                .filter(|&w| in_band(w))
                .collect();
            let phases: Vec<f64> = m
                .phase_crossings
                .iter()
                .map(|c| c.freq_rad_s)
                .filter(|&w| in_band(w))
                .collect();
            for (k, &w) in gains.iter().enumerate() {
                let v = l.open_loop.freq_response(w);
                let phase = phase_at(&ws, &ph, w, v).to_degrees();
                if k < LABELLED_CROSSINGS {
                    mag_markers.push(Marker {
                        label: format!("{name}: ωc {} rad/s", sig(w)),
                        x: w,
                        y: 0.0,
                        color: color(i),
                    });
                } else {
                    mag_series.push(segment(vec![(w, -3.0), (w, 3.0)], color(i), 1.2));
                }
                ph_series.push(segment(
                    vec![(w, phase - 8.0), (w, phase + 8.0)],
                    color(i),
                    1.2,
                ));
            }
            for (k, &w) in phases.iter().enumerate() {
                let v = l.open_loop.freq_response(w);
                let phase = phase_at(&ws, &ph, w, v).to_degrees();
                if k < LABELLED_CROSSINGS {
                    ph_markers.push(Marker {
                        label: format!("{name}: ω180 {} rad/s", sig(w)),
                        x: w,
                        y: phase,
                        color: color(i),
                    });
                } else {
                    ph_series.push(segment(
                        vec![(w, phase - 8.0), (w, phase + 8.0)],
                        color(i),
                        1.2,
                    ));
                }
                mag_series.push(segment(
                    vec![(w, db(v) - 3.0), (w, db(v) + 3.0)],
                    color(i),
                    1.2,
                ));
            }
            let list = |ws: &[f64]| {
                if ws.is_empty() {
                    "none".to_string()
                } else {
                    ws.iter().map(|&w| sig(w)).collect::<Vec<_>>().join(", ")
                }
            };
            caption.push(format!(
                "{name}: closed loop UNSTABLE ({}), so GM {}, PM {}, DM {}, VM {}; gain \
                 crossings ωc at {} rad/s, phase crossings ω180 at {} rad/s (each marked{})",
                l.verdict.poles().unwrap_or_default(),
                l.verdict.margin(m.gm(), sig),
                l.verdict.margin(m.pm_deg(), sig),
                l.verdict.margin(m.dm_s(), sig),
                l.verdict.margin(Some(m.vector_margin), sig),
                list(&gains),
                list(&phases),
                if gains.len().max(phases.len()) > LABELLED_CROSSINGS {
                    format!("; beyond the first {LABELLED_CROSSINGS} of a kind as a tick")
                } else {
                    String::new()
                }
            ));
            continue;
        }
        if let Some(pm) = &m.phase_margin {
            let w = pm.freq_rad_s;
            let phase = phase_at(&ws, &ph, w, l.open_loop.freq_response(w)).to_degrees();
            // The −180° (+ 360° k) line the margin is measured from.
            let reference = phase - pm.phase_margin_deg;
            ph_series.push(segment(vec![(w, reference), (w, phase)], color(i), 2.6));
            ph_markers.push(Marker {
                label: format!(
                    "{name}: PM {}° at ωc {} rad/s",
                    sig(pm.phase_margin_deg),
                    sig(w)
                ),
                x: w,
                y: phase,
                color: color(i),
            });
            mag_markers.push(Marker {
                label: format!("{name}: ωc {} rad/s", sig(w)),
                x: w,
                y: 0.0,
                color: color(i),
            });
        }
        if let Some(gm) = &m.gain_margin {
            let w = gm.freq_rad_s;
            let v = l.open_loop.freq_response(w);
            mag_series.push(segment(vec![(w, db(v)), (w, 0.0)], color(i), 2.6));
            mag_markers.push(Marker {
                label: format!("{name}: GM {} dB at ω180 {} rad/s", sig(-db(v)), sig(w)),
                x: w,
                y: db(v),
                color: color(i),
            });
            ph_markers.push(Marker {
                label: format!("{name}: ω180 {} rad/s", sig(w)),
                x: w,
                y: phase_at(&ws, &ph, w, v).to_degrees(),
                color: color(i),
            });
        }
        caption.push(format!(
            "{name}: GM {}, PM {}, DM {}, VM {}",
            opt_sig(m.gm(), ""),
            opt_sig(m.pm_deg(), "°"),
            opt_sig(m.dm_s(), " s"),
            sig(m.vector_margin)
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
    let x = Axis::log10("frequency ω (rad/s)", BODE_FREQ_RAD_S.0, BODE_FREQ_RAD_S.1);
    let unstable = unstable_title(&ls);
    let mut mag = LinePlot::new(
        format!("Open loop G(jω) = P0(jω)·C(jω): magnitude{unstable}"),
        x.clone(),
        Axis::linear("|G(jω)| (dB)", mlo.min(-10.0), mhi.max(10.0)),
    );
    mag.series = mag_series;
    mag.markers = mag_markers;
    let mut phase = LinePlot::new(
        format!("Open loop G(jω) = P0(jω)·C(jω): phase{unstable}"),
        x,
        Axis::degrees("∠G(jω) (°)", plo.min(-200.0), phi.max(0.0)),
    );
    phase.series = ph_series;
    phase.markers = ph_markers;
    let section = "Open loop on the nominal plant".to_string();
    let leaves = leaves_at.map_or_else(
        || " (no curve reaches it)".to_string(),
        |w| {
            format!(
                "; the curves leave the axis at ω ≈ {} rad/s, where the delay's −ω·Td dominates",
                sig(w)
            )
        },
    );
    Ok(vec![
        Figure {
            file: "bode-magnitude.svg".into(),
            section: section.clone(),
            caption: format!(
                "Bode magnitude of each controller's open loop on the nominal plant model \
                 (exact delay), 0 dB dashed; the gain crossing ωc marked and the gain margin \
                 drawn as a vertical line at ω180 from |G| to 0 dB. {}.",
                caption.join("; ")
            ),
            svg: mag.to_svg()?,
        },
        Figure {
            file: "bode-phase.svg".into(),
            section,
            caption: format!(
                "Bode phase (unwrapped, drawn down to {}°{leaves}), −180° dashed; the phase \
                 margin drawn as a vertical line at ωc from −180° to ∠G, the phase crossing \
                 ω180 marked.",
                sig(PHASE_FLOOR_DEG)
            ),
            svg: phase.to_svg()?,
        },
    ])
}

/// Nyquist plot near −1: G(jω) for ω > 0 (solid) and ω < 0 (dashed), the critical point,
/// and per controller the circle of radius VM around −1 with its radius to the nearest point.
///
/// # Errors
/// A figure that cannot be drawn.
pub fn nyquist_figure(report: &SceneRun) -> Result<Figure> {
    let ls = loops(report);
    let ws = log_freqs(1e-3, 3e3, 12_000);
    let mut ss = Vec::new();
    let mut markers = vec![Marker {
        label: "critical point −1".into(),
        x: -1.0,
        y: 0.0,
        color: "#000000".into(),
    }];
    // Only the part of a curve near the window (and one point beyond, so that lines still
    // cross the frame) is kept: between two far points the sampled curve may turn by a
    // large angle (near a pole on the axis), and their chord would cross the window.
    let near = |v: &Complex64| (v.re + 1.0).abs() < 8.0 && v.im.abs() < 6.0;
    let window = |g: &[Complex64], sign: f64| -> Vec<(f64, f64)> {
        (0..g.len())
            .map(|k| {
                let keep =
                    near(&g[k]) || (k > 0 && near(&g[k - 1])) || g.get(k + 1).is_some_and(near);
                if keep {
                    (g[k].re, sign * g[k].im)
                } else {
                    (f64::NAN, f64::NAN)
                }
            })
            .collect()
    };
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
        if !l.verdict.margins_meaningful() {
            // No vector margin of an unstable loop: its crossings of the unit circle (ωc)
            // and of the negative real axis (ω180) in the Bode band and inside the window
            // marked instead (phase crossings only from |G| ≥ NYQUIST_MIN_GAIN: the rest
            // crowd the origin; the Bode phase plot marks them).
            let inside = |v: Complex64| (-3.0..=1.0).contains(&v.re) && v.im.abs() <= 1.8;
            let mut marked = 0usize;
            let mut small = 0usize;
            let crossings = l
                .margins
                .gain_crossings
                .iter()
                .map(|c| ("ωc", c.freq_rad_s));
            let crossings = crossings.chain(
                l.margins
                    .phase_crossings
                    .iter()
                    .map(|c| ("ω180", c.freq_rad_s)),
            );
            for (kind, w) in crossings {
                let v = l.open_loop.freq_response(w);
                if w > BODE_FREQ_RAD_S.1 || !inside(v) {
                    continue;
                }
                if kind == "ω180" && v.norm() < NYQUIST_MIN_GAIN {
                    small += 1;
                } else {
                    markers.push(Marker {
                        label: format!("{name}: {kind} {} rad/s", sig(w)),
                        x: v.re,
                        y: v.im,
                        color: color(i),
                    });
                    marked += 1;
                }
            }
            caption.push(format!(
                "{name}: closed loop UNSTABLE ({}), no vector margin; its {marked} crossings \
                 of the unit circle and the negative real axis up to {} rad/s inside the \
                 window marked{}",
                l.verdict.poles().unwrap_or_default(),
                sig(BODE_FREQ_RAD_S.1),
                if small > 0 {
                    format!(
                        " ({small} phase crossings with |G| < {} near the origin: see the \
                         Bode phase plot)",
                        sig(NYQUIST_MIN_GAIN)
                    )
                } else {
                    String::new()
                }
            ));
            continue;
        }
        let vm = l.margins.vector_margin;
        let circle: Vec<(f64, f64)> = (0..=360)
            .map(|k| {
                let a = f64::from(k).to_radians();
                (-1.0 + vm * a.cos(), vm * a.sin())
            })
            .collect();
        ss.push(Series {
            label: Some(format!("{name}: circle |1 + G| = VM = {}", sig(vm))),
            points: circle,
            color: color(i),
            width: 1.0,
            dash: Some("6 4".into()),
        });
        let w = l.margins.vector_margin_freq_rad_s;
        let v = l.open_loop.freq_response(w);
        ss.push(segment(vec![(-1.0, 0.0), (v.re, v.im)], color(i), 1.6));
        markers.push(Marker {
            label: format!("{name}: VM {} at ω {} rad/s", sig(vm), sig(w)),
            x: v.re,
            y: v.im,
            color: color(i),
        });
        caption.push(format!("{name}: VM {} at {} rad/s", sig(vm), sig(w)));
    }
    let mut plot = LinePlot::new(
        format!(
            "Nyquist plot near −1 with the vector-margin circles{}",
            unstable_title(&ls)
        ),
        Axis::linear("Re G(jω)", -3.0, 1.0),
        Axis::linear("Im G(jω)", -1.8, 1.8),
    );
    plot.series = ss;
    plot.markers = markers;
    plot.equal_scales = true;
    Ok(Figure {
        file: "nyquist.svg".into(),
        section: "Open loop on the nominal plant".into(),
        caption: format!(
            "Nyquist plot of each open loop near −1 (equal scales; ω < 0 thin dashed); the \
             dashed circle around −1 has the vector margin min |1 + G(jω)| as radius, the \
             solid radius ends at the nearest point of the curve. {}.",
            caption.join("; ")
        ),
        svg: plot.to_svg()?,
    })
}
