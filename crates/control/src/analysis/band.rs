//! The plant a sampled loop resolves: the modes above the Nyquist frequency left out of the
//! analysed loop, each omission measured below Nyquist and certified for the verdict.
//!
//! ```text
//! PlantModel (every mode), dt
//!   └─ sampled_band(plant, dt) ─▶ SampledBand { model: the modes kept, omitted (a tail of
//!        modes with ω̃ ≥ π/dt), their effect on |P| and ∠P over (0, π/dt] }
//! controller C, L_r = P_r·C ─ omission_certificate(band, C) ─▶ max_ω |T_r(jω)|·|F(jω) − 1|
//!   (< 1: the full plant's closed loop has exactly the reduced loop's unstable poles)
//! ```
//! A loop sampled every `dt` cannot act on dynamics above `π/dt`. A fine bar chain has its top
//! modes far above it (a 32-bar beam: over-damped pairs at 1e5–1e6 rad/s whose slow real
//! poles and zeros nearly cancel): they change `P(jω)` below Nyquist by parts per million,
//! yet carried into the exact-delay analysis they push the fastest dynamics times the delay
//! past [`super::MAX_FREQ_DELAY_PRODUCT_RAD`]. So the analysis uses the plant without them
//! when, and only when, (1) every omitted mode has its anti-resonance (its lower frequency)
//! at or above `π/dt`; (2) together they change `|P|` by at most
//! [`OMISSION_MAX_MAGNITUDE_EFFECT`] and `∠P` by at most [`OMISSION_MAX_PHASE_EFFECT_DEG`]
//! anywhere in `(0, π/dt]`; and (3) per loop, the small-gain certificate of
//! [`omission_certificate`] is below 1 (the homotopy argument of the module `reduced`: with
//! `P = P_r·F`, `F` stable, `|T_r|·|F − 1| < 1` on the whole jω axis keeps the count of
//! unstable closed-loop poles). A mode straddling Nyquist (anti-resonance below it) stays,
//! and so does everything above it: the analysis admissibility limits then apply to it as
//! before.

use std::fmt;

use num_complex::Complex64;

use crate::error::{Result, check_positive};
use crate::plant_model::{FlexMode, PlantModel};
use crate::poly::Poly;
use crate::quasi::DelayTf;

/// Largest `| |F(jω)| − 1 |` over `(0, π/dt]` of the omitted modes' factor `F` together.
pub const OMISSION_MAX_MAGNITUDE_EFFECT: f64 = 1e-2;
/// Largest `|∠F(jω)|` (degrees) over `(0, π/dt]` of the omitted modes' factor together.
pub const OMISSION_MAX_PHASE_EFFECT_DEG: f64 = 1.0;
/// Most grid points of the certificate (it then reports "not certified", never a hang).
const MAX_CERTIFICATE_POINTS: usize = 1_000_000;

/// The plant the analysis uses at a sample time, and what it leaves out.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledBand {
    /// The plant without the omitted modes (gain, delay and drive pair unchanged).
    pub model: PlantModel,
    /// `π/dt` (rad/s).
    pub nyquist_rad_s: f64,
    /// Indices (in the full plant) of the omitted modes, ascending (a tail: the highest
    /// modes).
    pub omitted: Vec<usize>,
    /// The omitted modes themselves.
    pub omitted_modes: Vec<FlexMode>,
    /// Highest frequency of the full plant (rad/s): where the certificate's grid ends (× 100).
    pub full_max_freq_rad_s: f64,
    /// `max | |F(jω)| − 1 |` over `(0, π/dt]` of the omitted factors together (relative).
    pub max_magnitude_effect: f64,
    /// `max |∠F(jω)|` over `(0, π/dt]` (degrees).
    pub max_phase_effect_deg: f64,
}

impl SampledBand {
    /// Whether any mode is omitted.
    #[must_use]
    pub fn omits(&self) -> bool {
        !self.omitted.is_empty()
    }
}

/// `F_k(jω)` with unit DC gain.
fn factor(m: &FlexMode, s: Complex64) -> Complex64 {
    Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping).eval(s)
        / Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping).eval(s)
}

/// The effect of the modes `tail` together on `(0, nyquist]`: `(max | |F| − 1 |, max |∠F|°)`
/// on 100 log-spaced points per decade from `nyquist·1e-6`.
fn band_effect(tail: &[FlexMode], nyquist: f64) -> (f64, f64) {
    let points = 601;
    let (mut mag, mut phase) = (0.0f64, 0.0f64);
    for i in 0..points {
        let w = nyquist * 10f64.powf(-6.0 + 6.0 * i as f64 / (points - 1) as f64);
        let s = Complex64::new(0.0, w);
        let f = tail
            .iter()
            .fold(Complex64::new(1.0, 0.0), |acc, m| acc * factor(m, s));
        mag = mag.max((f.norm() - 1.0).abs());
        phase = phase.max(f.arg().to_degrees().abs());
    }
    (mag, phase)
}

/// The plant the analysis of a loop sampled every `dt_s` uses (module docs): the longest
/// tail of modes whose anti-resonances lie at or above `π/dt_s` and whose factor changes
/// `P(jω)` below Nyquist by at most [`OMISSION_MAX_MAGNITUDE_EFFECT`] and
/// [`OMISSION_MAX_PHASE_EFFECT_DEG`] is omitted; nothing is when no such tail exists.
///
/// # Errors
/// [`crate::Error::InvalidParameter`] for an invalid plant or `dt_s ≤ 0`.
pub fn sampled_band(plant: &PlantModel, dt_s: f64) -> Result<SampledBand> {
    plant.validate()?;
    check_positive("dt_s", dt_s)?;
    let nyquist = std::f64::consts::PI / dt_s;
    let first_above = plant
        .modes
        .iter()
        .position(|m| m.antiresonance_rad_s >= nyquist)
        .unwrap_or(plant.modes.len());
    // The longest admissible tail: from the first mode above Nyquist up, the first start
    // whose tail together stays within the tolerances.
    let mut start = plant.modes.len();
    let mut effect = (0.0, 0.0);
    for k in first_above..plant.modes.len() {
        let (mag, phase) = band_effect(&plant.modes[k..], nyquist);
        if mag <= OMISSION_MAX_MAGNITUDE_EFFECT && phase <= OMISSION_MAX_PHASE_EFFECT_DEG {
            start = k;
            effect = (mag, phase);
            break;
        }
    }
    Ok(SampledBand {
        model: PlantModel {
            modes: plant.modes[..start].to_vec(),
            ..plant.clone()
        },
        nyquist_rad_s: nyquist,
        omitted: (start..plant.modes.len()).collect(),
        omitted_modes: plant.modes[start..].to_vec(),
        full_max_freq_rad_s: plant.max_freq_rad_s(),
        max_magnitude_effect: effect.0,
        max_phase_effect_deg: effect.1,
    })
}

/// The small-gain certificate `max_ω |T_r(jω)|·|F(jω) − 1|` of the band's omission for the
/// loop of `controller` with `band.model` (`L_r = P_r·C`, evaluated factor by factor: the
/// grid reaches 100 × the full plant's top mode, where an expanded loop polynomial would
/// overflow): below 1, the closed loop with the full plant has exactly the unstable poles of
/// the reduced one. `0` when nothing is omitted; `∞` when it cannot be evaluated (a
/// non-finite value, or a grid above its cap).
#[must_use]
pub fn omission_certificate(band: &SampledBand, controller: &DelayTf) -> f64 {
    if !band.omits() {
        return 0.0;
    }
    small_gain(
        |w| band.model.freq_response(w) * controller.freq_response(w),
        &band.omitted_modes,
        band.full_max_freq_rad_s,
    )
}

/// `max_ω |T_r(jω)|·|F(jω) − 1|` for the reduced loop `L_r(jω) = reduced(ω)` on a log grid
/// (200 points per decade from 1e-3 rad/s to 100 × `top_rad_s`) refined around every factor
/// of `replaced` (±5 dampings, 201 points each side); `∞` for a non-finite value or more
/// than [`MAX_CERTIFICATE_POINTS`] points.
pub(super) fn small_gain(
    reduced: impl Fn(f64) -> Complex64,
    replaced: &[FlexMode],
    top_rad_s: f64,
) -> f64 {
    let top = top_rad_s.max(1.0);
    let (lo, hi) = (1e-3_f64, 100.0 * top);
    let decades = (hi / lo).log10();
    let n = (200.0 * decades).ceil();
    if !n.is_finite() || n as usize + 403 * 2 * replaced.len() > MAX_CERTIFICATE_POINTS {
        return f64::INFINITY;
    }
    let n = n as usize;
    let mut freqs: Vec<f64> = (0..=n)
        .map(|i| lo * 10f64.powf(decades * i as f64 / n as f64))
        .collect();
    for m in replaced {
        for (w, z) in [
            (m.resonance_rad_s, m.resonance_damping),
            (m.antiresonance_rad_s, m.antiresonance_damping),
        ] {
            let half = 5.0 * z.clamp(1e-3, 0.2) * w;
            freqs.extend((0..=402).map(|i| (w - half + half * i as f64 / 201.0).max(lo)));
        }
    }
    let mut worst = 0.0_f64;
    for w in freqs {
        let s = Complex64::new(0.0, w);
        let l = reduced(w);
        let t = l / (1.0 + l);
        let f = replaced
            .iter()
            .fold(Complex64::new(1.0, 0.0), |acc, m| acc * factor(m, s));
        let v = t.norm() * (f - 1.0).norm();
        if !v.is_finite() {
            return f64::INFINITY;
        }
        worst = worst.max(v);
    }
    worst
}

/// One sentence: "modes 17–32 (anti-resonances from 3549 rad/s) lie above the Nyquist
/// frequency π/dt = 3141.6 rad/s: omitted from the analysed loop; together they change |P|
/// below Nyquist by < 1.2e-4 % (phase < 3.0e-3°)".
impl fmt::Display for SampledBand {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (Some(first), Some(last)) = (self.omitted.first(), self.omitted.last()) else {
            return write!(
                f,
                "every mode lies below the Nyquist frequency π/dt = {:.1} rad/s or affects the \
                 loop there: the analysed loop has the whole plant",
                self.nyquist_rad_s
            );
        };
        let from = self
            .omitted_modes
            .first()
            .map_or(f64::NAN, |m| m.antiresonance_rad_s);
        let (names, verb, they) = if first == last {
            (
                format!("mode {} (anti-resonance {from:.0} rad/s)", first + 1),
                "lies",
                "it changes",
            )
        } else {
            (
                format!(
                    "modes {}–{} (anti-resonances from {from:.0} rad/s)",
                    first + 1,
                    last + 1
                ),
                "lie",
                "together they change",
            )
        };
        write!(
            f,
            "{names} {verb} above the Nyquist frequency π/dt = {:.1} rad/s: omitted from the \
             analysed loop (margins, stability verdict, admissibility); {they} |P| below \
             Nyquist by < {:.3e} % (phase < {:.3e}°)",
            self.nyquist_rad_s,
            100.0 * self.max_magnitude_effect,
            self.max_phase_effect_deg
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::{DesignParams, SmithDesign};

    /// The paper's plant with a tail of over-damped, nearly cancelling modes above 3 krad/s.
    fn chain_tail() -> PlantModel {
        let mut p = PlantModel::paper();
        for k in 0..4 {
            let w = 4000.0 * 3f64.powi(k);
            let z = 2.0 + k as f64;
            p.modes.push(FlexMode {
                antiresonance_rad_s: w,
                antiresonance_damping: z,
                resonance_rad_s: w * 1.0001,
                resonance_damping: z * 1.0001,
            });
        }
        p
    }

    #[test]
    fn the_tail_above_nyquist_is_omitted_with_its_effect() {
        let p = chain_tail();
        let band = sampled_band(&p, 1e-3).expect("band");
        assert_eq!(band.omitted, vec![1, 2, 3, 4]);
        assert_eq!(band.model.modes, vec![p.modes[0]]);
        // Independent: at Nyquist the tail's factor is the product of its four factors.
        let w = std::f64::consts::PI / 1e-3;
        let s = Complex64::new(0.0, w);
        let f: Complex64 = p.modes[1..].iter().map(|m| factor(m, s)).product();
        assert!(band.max_magnitude_effect >= (f.norm() - 1.0).abs() * 0.999_999);
        assert!(band.max_magnitude_effect < 1e-3, "{band:?}");
        let text = band.to_string();
        assert!(
            text.contains("modes 2–5") && text.contains("3141.6 rad/s"),
            "{text}"
        );
        let d = SmithDesign::new(&DesignParams::for_plant(&band.model)).expect("design");
        let c = omission_certificate(&band, &d.c1());
        assert!(c < 1e-2, "certificate {c}");
    }

    #[test]
    fn a_mode_straddling_or_felt_below_nyquist_stays() {
        // Anti-resonance below Nyquist, resonance far above: kept (and so is what follows).
        let mut p = PlantModel::paper();
        p.modes[0].resonance_rad_s = 1e5;
        let band = sampled_band(&p, 1e-3).expect("band");
        assert!(!band.omits());
        assert_eq!(band.model, p);
        // Above Nyquist but lightly damped and close to it: 2.6 % on |P| at Nyquist, kept.
        let mut p = PlantModel::paper();
        p.modes.push(FlexMode {
            antiresonance_rad_s: 5000.0,
            antiresonance_damping: 0.01,
            resonance_rad_s: 5100.0,
            resonance_damping: 0.01,
        });
        let band = sampled_band(&p, 1e-3).expect("band");
        assert!(!band.omits(), "{band:?}");
        assert!(band.to_string().contains("whole plant"));
        // At a shorter sample time the same tail lies below Nyquist.
        assert!(!sampled_band(&chain_tail(), 1e-6).expect("band").omits());
    }
}
