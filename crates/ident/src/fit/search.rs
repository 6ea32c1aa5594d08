//! What makes an optimum acceptable, and where the search goes when the first starts fail.
//!
//! ```text
//! optimum ─▶ at_bound: a damping against its transform's limit (ζ ≤ 2·ζmin or ζ ≥ 0.95),
//!            a mode frequency outside the excited lines  ─▶ that order is not identified
//!
//! continuation (n modes from the fit with n − 1):
//!   q = G / M(n−1)  ─▶ peaks and notches of ln|q| (what the lower model misses: the new
//!                      pair's zero and pole, anywhere in the band)
//!   r = weighted residual of M(n−1) ─▶ its three largest peaks (distinct frequencies)
//!   ─▶ at each: the new pair with ζ ∈ {0.05, 0.2} and its zero and pole 5 % or 0.5 %
//!      either side (a well separated or a nearly cancelling pair), relabelled by
//!      `canonical` so that the modes interlace
//! ```
//! A fit whose optimum has a parameter at a bound found a model that the data do not fix
//! there: a damping at 0.999 or 5e-4, or a mode moved beyond the lines, is how a least
//! squares fit "switches off" a pair it cannot place. Such an optimum is never reported
//! as identified; [`super::fit`] tries the continuation and otherwise refuses the order
//! with [`crate::Error::AtBound`].

use flexarm_control::{FlexMode, PlantModel};
use num_complex::Complex64;

use super::{ZETA_MAX, ZETA_MIN, canonical};
use crate::frf::Frf;
use crate::model;

/// A damping at or above this is at the upper bound of the fit's transform (0.999).
pub const DAMPING_AT_UPPER_BOUND: f64 = 0.95;

/// A damping at or below this is at the lower bound of the fit's transform (5e-4).
pub const DAMPING_AT_LOWER_BOUND: f64 = 2.0 * ZETA_MIN;

/// The parameters of `model` at a bound: `(mode, text)` with `mode` 1-based (0 for the drive
/// pair). A mode's frequencies must lie within the excited lines `[ω_first, ω_last]`
/// (a pair beyond the data is not identified); every damping within
/// `(DAMPING_AT_LOWER_BOUND, DAMPING_AT_UPPER_BOUND)`.
#[must_use]
pub fn at_bound(model: &PlantModel, frf: &Frf) -> Vec<(usize, String)> {
    let (Some(&lo), Some(&hi)) = (frf.freq_rad_s.first(), frf.freq_rad_s.last()) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    let damping = |k: usize, name: String, z: f64, out: &mut Vec<(usize, String)>| {
        if z >= DAMPING_AT_UPPER_BOUND {
            out.push((
                k,
                format!("{name} = {z:.4} at the upper bound (≥ {DAMPING_AT_UPPER_BOUND}, limit {ZETA_MAX})"),
            ));
        } else if z <= DAMPING_AT_LOWER_BOUND {
            out.push((
                k,
                format!("{name} = {z:.2e} at the lower bound (≤ {DAMPING_AT_LOWER_BOUND:.0e}, limit {ZETA_MIN:.0e})"),
            ));
        }
    };
    damping(0, "motor.damping".into(), model.motor.damping, &mut out);
    for (i, m) in model.modes.iter().enumerate() {
        let k = i + 1;
        for (field, w) in [
            ("antiresonance_rad_s", m.antiresonance_rad_s),
            ("resonance_rad_s", m.resonance_rad_s),
        ] {
            if !(lo..=hi).contains(&w) {
                out.push((
                    k,
                    format!(
                        "modes[{i}].{field} = {w:.4} outside the excited lines [{lo:.4}, {hi:.4}] rad/s"
                    ),
                ));
            }
        }
        damping(
            k,
            format!("modes[{i}].antiresonance_damping"),
            m.antiresonance_damping,
            &mut out,
        );
        damping(
            k,
            format!("modes[{i}].resonance_damping"),
            m.resonance_damping,
            &mut out,
        );
    }
    out
}

/// `lower` with one more mode: its zero `za` and pole `pa` (rad/s), both damped `zeta`,
/// relabelled so that the modes interlace (`None` when no labelling does).
fn with_pair(
    lower: &PlantModel,
    za: f64,
    pa: f64,
    zeta: f64,
    hint: Option<f64>,
) -> Option<PlantModel> {
    let mut raw = lower.clone();
    raw.modes.push(FlexMode {
        antiresonance_rad_s: za,
        antiresonance_damping: zeta,
        resonance_rad_s: pa,
        resonance_damping: zeta,
    });
    canonical(&raw, hint)
}

/// Start points for one mode more than `lower` (the module doc), in the order they should
/// be tried: the ratio's features first, then the residual peaks.
pub(super) fn continuation_starts(
    frf: &Frf,
    weight: &[f64],
    lower: &PlantModel,
    hint: Option<f64>,
) -> Vec<PlantModel> {
    let lines = frf.len();
    let mut m = vec![Complex64::new(0.0, 0.0); lines];
    model::response_into(lower, &frf.freq_rad_s, frf.dt_s, &mut m);
    let mut starts: Vec<PlantModel> = Vec::new();
    let push = |s: Option<PlantModel>, starts: &mut Vec<PlantModel>| {
        if let Some(s) = s
            && s.validate().is_ok()
            && !starts.contains(&s)
        {
            starts.push(s);
        }
    };
    // (a) What the lower model misses, from the ratio's shape.
    let l: Vec<f64> = frf
        .response
        .iter()
        .zip(&m)
        .map(|(g, mi)| (g / mi).norm().max(1e-300).ln())
        .collect();
    let thr: Vec<f64> = frf
        .response
        .iter()
        .zip(&frf.std_err)
        .map(|(g, s)| 1e-3 + 3.0 * s / g.norm().max(1e-300))
        .collect();
    if l.iter().all(|v| v.is_finite()) && lines >= 5 {
        let ext = super::features::extrema(&l, &thr);
        let prom = |j: usize| {
            let i = ext[j].0;
            let lo = if j == 0 { l[0] } else { l[ext[j - 1].0] };
            let hi = if j + 1 == ext.len() {
                l[lines - 1]
            } else {
                l[ext[j + 1].0]
            };
            (l[i] - lo).abs().min((l[i] - hi).abs())
        };
        // Adjacent notch–peak pairs, most prominent first.
        let mut pairs: Vec<(f64, usize, usize)> = (0..ext.len().saturating_sub(1))
            .filter(|&j| ext[j].1 != ext[j + 1].1)
            .map(|j| (prom(j).min(prom(j + 1)), j, j + 1))
            .collect();
        pairs.sort_by(|a, b| b.0.total_cmp(&a.0));
        for &(_, a, b) in pairs.iter().take(3) {
            let (wa, wb) = (frf.freq_rad_s[ext[a].0], frf.freq_rad_s[ext[b].0]);
            let (za, pa) = if ext[a].1 { (wb, wa) } else { (wa, wb) };
            for zeta in [0.05, 0.2] {
                push(with_pair(lower, za, pa, zeta, hint), &mut starts);
            }
        }
    }
    // (b) Where the lower model misses the data most.
    let mut order: Vec<(f64, f64)> = m
        .iter()
        .zip(&frf.response)
        .zip(weight)
        .zip(&frf.freq_rad_s)
        .map(|(((mi, g), w), &f)| ((mi - g).norm() * w, f))
        .collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut used: Vec<f64> = Vec::new();
    for &(_, w) in &order {
        if used.len() == 3 {
            break;
        }
        if used.iter().any(|u| (w / u).ln().abs() < 0.1) {
            continue;
        }
        used.push(w);
        for (sep, zeta) in [(1.05, 0.05), (1.05, 0.2), (1.005, 0.2), (1.005, 0.05)] {
            push(with_pair(lower, w / sep, w * sep, zeta, hint), &mut starts);
        }
    }
    starts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dampings_at_the_transform_limits_and_modes_beyond_the_lines_are_at_bound() {
        let w: Vec<f64> = (1..=100).map(|i| f64::from(i) * 5.0).collect();
        let mut m = PlantModel::paper();
        let frf = Frf::from_model(&m, &w, None).expect("frf");
        assert!(at_bound(&m, &frf).is_empty());
        m.modes[0].resonance_damping = 0.98;
        m.motor.damping = 8e-4;
        let b = at_bound(&m, &frf);
        assert_eq!(b.len(), 2, "{b:?}");
        assert_eq!(b[0].0, 0);
        assert!(b[0].1.contains("motor.damping") && b[0].1.contains("lower bound"));
        assert_eq!(b[1].0, 1);
        assert!(
            b[1].1
                .contains("modes[0].resonance_damping = 0.9800 at the upper bound")
        );
        let mut far = PlantModel::paper();
        far.modes[0].resonance_rad_s = 900.0;
        let b = at_bound(&far, &frf);
        assert_eq!(b.len(), 1, "{b:?}");
        assert!(
            b[0].1
                .contains("outside the excited lines [5.0000, 500.0000]")
        );
    }

    #[test]
    fn the_continuation_finds_the_missing_pair_in_the_ratio() {
        // Truth: the paper plant plus a second mode at 300/330 rad/s; lower: the paper plant.
        // The ratio's extrema sit within 2 % of the pair (lines 1.5 rad/s apart).
        let mut truth = PlantModel::paper();
        truth.modes.push(FlexMode {
            antiresonance_rad_s: 300.0,
            antiresonance_damping: 0.03,
            resonance_rad_s: 330.0,
            resonance_damping: 0.03,
        });
        let w: Vec<f64> = (1..=400).map(|i| f64::from(i) * 1.5).collect();
        let frf = Frf::from_model(&truth, &w, Some(1e-3)).expect("frf");
        let weight = vec![1.0; w.len()];
        let starts = continuation_starts(&frf, &weight, &PlantModel::paper(), Some(95.0));
        let first = &starts[0];
        assert_eq!(first.modes.len(), 2);
        let m = first.modes[1];
        assert!(
            (m.antiresonance_rad_s / 300.0 - 1.0).abs() < 0.02
                && (m.resonance_rad_s / 330.0 - 1.0).abs() < 0.02,
            "{first}"
        );
    }
}
