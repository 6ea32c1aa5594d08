//! Identified vs nominal frequency response with the FRF estimate at the excited lines.
//!
//! The phase is drawn with the nominal delay's lag removed, ∠P(jω) + ω·Td (the same Td for
//! every curve), so the whole excited band fits one readable axis: the delay alone turns the
//! phase by −ω·Td (−1432° at 125 rad/s for Td = 0.2 s), which would push the drive pair and
//! the modes far below any axis that still shows the low band. A difference between the
//! identified and the nominal delay shows as a slope between the curves.

use flexarm_control::PlantModel;
use flexarm_scenario::pipeline::SceneRun;

use super::*;
use crate::error::{Error, Result};
use crate::plot::{Axis, LinePlot, Series};

/// Identified vs nominal frequency response (magnitude and phase) with the FRF estimate at
/// the excited lines, when the scene ran an identification experiment.
///
/// # Errors
/// An FRF estimate, model response or figure that fails.
pub fn ident_figures(report: &SceneRun) -> Result<Vec<Figure>> {
    let (Some(record), Some(identified)) = (&report.ident.record, &report.ident.identified) else {
        return Ok(Vec::new());
    };
    let frf =
        flexarm_ident::estimate(record, &flexarm_ident::FrfOptions::default()).map_err(|e| {
            Error::Ident {
                context: "FRF estimate".into(),
                cause: e,
            }
        })?;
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
    // The nominal delay's phase, removed from every phase curve and estimate (radians).
    let td = report.ident.nominal.delay_s;
    let undelay = |w: f64, p: f64| p + w * td;
    for (name, m, c, dash) in models {
        let g = flexarm_ident::model::response(m, &ws, frf.dt_s).map_err(|e| Error::Ident {
            context: format!("{name} response"),
            cause: e,
        })?;
        let p: Vec<f64> = unwrap(&g)
            .into_iter()
            .zip(&ws)
            .map(|(p, &w)| undelay(w, p))
            .collect();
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
    // The estimate at each excited line, on the branch nearest the nominal curve (both
    // without the delay's lag).
    let est: Vec<(f64, f64, f64)> = frf
        .freq_rad_s
        .iter()
        .zip(&frf.response)
        .map(|(&w, &v)| {
            let i = ws.partition_point(|&x| x < w).min(ws.len() - 1);
            let p = nearest_branch(undelay(w, v.arg()), nominal_phase[i]).to_degrees();
            (w, db(v), p)
        })
        .collect();
    let range = |curves: &[Series], values: &mut dyn Iterator<Item = f64>, lim: f64| {
        padded_range(
            curves
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .chain(values)
                .map(|v| v.clamp(-lim, lim)),
        )
    };
    let (mlo, mhi) = range(&mag, &mut est.iter().map(|e| e.1), 200.0);
    let (plo, phi) = range(&ph, &mut est.iter().map(|e| e.2), 1e5);
    // Each estimate as a small cross, 2.4 % of the axis tall (inside the 5 % padding);
    // NaN breaks the polyline.
    let nan = (f64::NAN, f64::NAN);
    let cross = |w: f64, v: f64, half: f64| {
        [
            (w / 1.03, v),
            (w * 1.03, v),
            nan,
            (w, v - half),
            (w, v + half),
            nan,
        ]
    };
    let line = |points| Series {
        label: Some(format!("FRF estimate at the {} excited lines", frf.len())),
        points,
        color: "#1f77b4".into(),
        width: 1.4,
        dash: None,
    };
    mag.push(line(
        est.iter()
            .flat_map(|e| cross(e.0, e.1, 0.012 * (mhi - mlo)))
            .collect(),
    ));
    ph.push(line(
        est.iter()
            .flat_map(|e| cross(e.0, e.2, 0.012 * (phi - plo)))
            .collect(),
    ));
    let mut mag_plot = LinePlot::new(
        "Plant frequency response: identified vs nominal (magnitude)",
        Axis::log10("frequency ω (rad/s)", w_lo, w_hi),
        Axis::linear("|P(jω)| (dB, rad/s per N·m)", mlo, mhi),
    );
    mag_plot.series = mag;
    let mut ph_plot = LinePlot::new(
        format!(
            "Plant frequency response: identified vs nominal (phase + ω·Td, Td = {} s)",
            sig(td)
        ),
        Axis::log10("frequency ω (rad/s)", w_lo, w_hi),
        Axis::degrees("∠P(jω) + ω·Td (°)", plo, phi),
    );
    ph_plot.series = ph;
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
                 excited multisine lines ({}–{} rad/s, crosses), the identified model (fit \
                 rms relative error {}) and the nominal model (dashed){sampled}. Identified \
                 K = {}, Td = {} s vs nominal K = {}, Td = {} s.",
                frf.len(),
                sig(lo),
                sig(hi),
                crate::plot::fmt_sig(q.rms_rel_error, 3),
                sig(identified.model.gain),
                sig(identified.model.delay_s),
                sig(report.ident.nominal.gain),
                sig(report.ident.nominal.delay_s)
            ),
            svg: mag_plot.to_svg()?,
        },
        Figure {
            file: "ident-phase.svg".into(),
            section,
            caption: format!(
                "Phase of the same responses with the nominal delay's lag removed: \
                 ∠P(jω) + ω·Td with Td = {} s for every curve, so that the whole excited band \
                 ({}–{} rad/s) with the drive pair and the modes fits the axis (the delay \
                 alone turns the phase by {}° at {} rad/s). Unwrapped; each estimate on the \
                 branch nearest the nominal curve; a delay error shows as a slope.",
                sig(td),
                sig(lo),
                sig(hi),
                sig(-(hi * td).to_degrees()),
                sig(hi)
            ),
            svg: ph_plot.to_svg()?,
        },
    ])
}
