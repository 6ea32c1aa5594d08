//! Bode and Nyquist figures of every design's loop on the nominal model (exact delay).

use num_complex::Complex64;

use flexarm_control::{Margins, OpenLoop};
use flexarm_scenario::design::ControllerDesign;
use flexarm_scenario::pipeline::SceneRun;

use super::*;
use crate::error::Result;
use crate::plot::{Axis, LegendPos, LinePlot, Marker, Series};

/// One design's open loop on the nominal model.
struct Loop<'a> {
    design: &'a ControllerDesign,
    open_loop: &'a OpenLoop,
    margins: &'a Margins,
}

/// Every design's loop on the nominal model, as the design built it.
fn loops(report: &SceneRun) -> Result<Vec<Loop<'_>>> {
    Ok(report
        .designs
        .iter()
        .filter_map(|d| {
            d.analysis.as_ref().map(|a| Loop {
                design: d,
                open_loop: &a.open_loop,
                margins: &a.margins,
            })
        })
        .collect())
}

/// Bode magnitude and phase of every controller's open loop on the nominal plant, with the
/// gain crossings (PM) and the phase crossings (GM) marked.
///
/// # Errors
/// A loop that cannot be formed or a figure that cannot be drawn.
pub fn bode_figures(report: &SceneRun) -> Result<Vec<Figure>> {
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
pub fn nyquist_figure(report: &SceneRun) -> Result<Figure> {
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
