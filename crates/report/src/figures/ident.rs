//! Identified vs nominal frequency response with the FRF estimate at the excited lines.

use flexarm_control::PlantModel;
use flexarm_scenario::pipeline::SceneRun;

use super::*;
use crate::error::{Error, Result};
use crate::plot::{Axis, LegendPos, LinePlot, Series};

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
    for (name, m, c, dash) in models {
        let g = flexarm_ident::model::response(m, &ws, frf.dt_s).map_err(|e| Error::Ident {
            context: format!("{name} response"),
            cause: e,
        })?;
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
