//! A flexible link from material data: an Euler–Bernoulli beam on a hub, discretised into the
//! plant's bar chain, and the beam's own (continuum) modes from its frequency equation.
//!
//! ```text
//! BeamParams (L, EI, ρA, n, tip mass/inertia, hub, ζ1)
//!   ├─ bar_chain()        ─▶ ArmParams: n rigid bars, Hencky springs ─▶ LinearModel / RapierArm
//!   └─ continuum_modes()  ─▶ ContinuumModes: roots of the beam's frequency equation
//!                             (hub clamped → anti-resonances, hub free → resonances)
//! ```
//!
//! # The discretisation (a Hencky bar chain, masses at the bar centres, a half bar at the tip)
//!
//! The link of length `L` is cut into `n` rigid bars: `n − 1` of length `a = L/(n − ½)` and a
//! half bar of length `a/2` at the tip. Each bar carries the mass of its piece of beam,
//! `ρA·a` (`ρA·a/2` for the half bar), at its centre, with (almost) no rotary inertia of its
//! own: the Euler–Bernoulli beam has no rotary inertia, and giving each bar a uniform rod's
//! `m a²/12` makes every error about four times larger (measured at n = 4…32). The bending
//! stiffness becomes rotational springs at the joints: `EI/a` between two bars (Hencky's
//! chain), and `2EI/a` at the clamp. A tip mass is added at the distal end of the half bar
//! (the tip) and a tip inertia to the half bar.
//!
//! Why the half bar: read the chain as a quadrature of the beam's energies. A bar's angle is
//! the beam's slope at one point: the first `n − 1` at their centres `(i − ½)a`, the half bar
//! at the tip `x = L = (n − ½)a`; with the clamp's slope 0 at `x = 0` these points are spaced
//! `a/2, a, …, a`, and every spring is `EI/h` for the spacing `h` of the two slopes it joins:
//! `½ EI/h (Δφ)²` is the midpoint rule for `½∫EI w''²` over that cell, so the strain energy
//! of all of `[0, L]` is integrated to `O(a²)`. The masses at the bar centres are the
//! midpoint rule for `½∫ρA ẇ²`; the tip mass moves with the tip, and the tip inertia rotates
//! with the half bar, i.e. with the slope at the tip: `½ M_t ẇ(L)² + ½ J_t ẇ'(L)²`, both to
//! `O(a²)`. Every term of the Lagrangian being second order, so are the frequencies
//! (Rayleigh's quotient is stationary at the modes). With `n` equal bars (this crate before
//! issue 26) the last slope point is `L − a/2`: the tip inertia rotated with `w'(L − a/2)`
//! and the strain energy of `[L − a/2, L]` was missing, two `O(a)` errors proportional to
//! the tip curvature `w''(L)`, which is zero at a free tip but not under a tip inertia
//! (`EI w''(L) = J_t ω² w'(L)`): first order with a tip inertia (third anti-resonance
//! +4.97e-3, +2.05e-3, +1.07e-3, +5.49e-4 at n = 8, 16, 32, 64 for the third beam below,
//! order ≈ 1). A separate zero-length tip body on a `2EI/a` spring is second order too, but
//! adds a stiff degree of freedom (`√(2EI/(a J_t))`, 1e4–1e6 rad/s for small payloads) and
//! an (n + 1)-th mode.
//!
//! Measured convergence (test `beam_converges`; the reference is the continuum's frequency
//! equation, solved there in its own form): the largest relative error of `ω̃1..3` (hub
//! clamped) and `ω1..3` (hub free) of a 0.6 m link (EI = 1.38 N·m², ρA = 0.162 kg/m, hub
//! 0.01 kg·m²), and the smallest observed order `log2(e_n / e_2n)` over those six
//! frequencies between successive refinements:
//!
//! | beam | n = 8 | n = 16 | n = 32 | n = 64 | order 8→16, 16→32, 32→64 |
//! |---|---|---|---|---|---|
//! | no tip mass | 8.08e-3 | 1.66e-3 | 4.93e-4 | 1.35e-4 | 1.88, 1.74, 1.87 |
//! | tip mass 0.02 kg, hub radius 0.02 m | 1.28e-2 | 2.82e-3 | 6.56e-4 | 1.58e-4 | 2.12, 2.06, 2.03 |
//! | the same with a tip inertia 2e-5 kg·m² | 1.27e-2 | 2.79e-3 | 6.49e-4 | 1.56e-4 | 2.12, 2.06, 2.03 |
//! | tip mass 0.1 kg, tip inertia 1e-3 kg·m², hub 0.05 kg·m² | 7.90e-3 | 1.78e-3 | 4.20e-4 | 1.02e-4 | 1.96, 2.04, 2.03 |
//!
//! The smallest orders without a payload are the third mode's, not yet asymptotic (1.94 from
//! 64 to 128 bars). The equal-bar chain on the last beam: third anti-resonance +1.52e-1,
//! +7.44e-2, +3.68e-2, +1.83e-2 at n = 8…64 (order 1.03, 1.02, 1.01).
//!
//! With a tip mass, tip inertia and hub, the n = 16 chain is within 0.3 % of a 160-element
//! cubic-Hermite finite-element beam for the first three anti-resonances and resonances. For
//! comparison, equal uniform rods with equal springs (what [`crate::BeamTargets`] builds; it
//! is sized to a target frequency, not to material data) converge only as `O(1/n)` (−5.9 %
//! at n = 16). See H. Hencky (1920), "Über die angenäherte Lösung von Stabilitätsproblemen
//! im Raum mittels der elastischen Gelenkkette", *Der Eisenbau* 11, and C. M. Wang, H. Zhang,
//! R. P. Gao, W. H. Duan, N. Challamel (2015), "Hencky bar-chain model for buckling and
//! vibration of beams with elastic end restraints", *Int. J. Struct. Stab. Dyn.* 15.
//!
//! # Damping
//!
//! `damping_ratio` is the continuum link's first-resonance damping `ζ1`, applied as
//! stiffness-proportional (material, Kelvin–Voigt) damping: every joint damper is `c = β k`
//! with `β = 2ζ1/ω1` (`ω1` the continuum's first resonance), so every mode — resonance or
//! anti-resonance, of the chain or of the continuum — has `ζ = β ω / 2`, growing with `ω`.
//!
//! # The continuum modes
//!
//! `W(x) = c1 cos βx + c2 sin βx + c3 cosh βx + c4 sinh βx`, `β⁴ = ω² ρA/EI`, with the
//! boundary conditions from Hamilton's principle: at the tip `EI W''(L) = J_t ω² W'(L)` and
//! `EI W'''(L) = −M_t ω² W(L)`; at the root, clamped (`W = W' = 0`, the anti-resonances), or
//! on the free hub (`W(0) = r θ`, `W'(0) = θ`, `−J_h ω² θ = EI W''(0) − r EI W'''(0)`, the
//! resonances). The roots of the 4×4 (5×5) determinant are bracketed on a fine scan of `βL`
//! and refined by bisection.

use nalgebra::{Matrix4, SMatrix};

use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::params::{ArmParams, SegmentParams};

/// Rotary inertia of each bar about its centre, as a fraction of `m a²`: small but positive
/// (the chain needs a positive-definite inertia per body); its effect on the modes is below
/// 2e-6 relative.
const BAR_INERTIA_FRACTION: f64 = 1e-4;

/// Most bars a beam may be cut into here (the scene's work budget may allow fewer).
pub const MAX_BEAM_SEGMENTS: usize = 256;

/// A uniform Euler–Bernoulli link on a hub, from material data (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BeamParams {
    /// Length `L` of the link (m), > 0.
    pub length_m: f64,
    /// Flexural rigidity `EI` (N·m²), > 0 (e.g. `E b h³/12` for a strip bending across `h`).
    pub flexural_rigidity_nm2: f64,
    /// Mass per length `ρA` (kg/m), > 0.
    pub mass_per_length_kg_m: f64,
    /// Number of rigid bars `n` of the chain, in `1..=256`: `n − 1` bars of `L/(n − ½)` and a
    /// half bar at the tip (module docs).
    pub segments: usize,
    /// Payload mass at the tip (kg), ≥ 0.
    pub tip_mass_kg: f64,
    /// Payload rotary inertia about its centre at the tip (kg·m²), ≥ 0; needs a tip mass.
    pub tip_inertia_kg_m2: f64,
    /// Hub inertia about its axis (kg·m²), > 0.
    pub hub_inertia_kg_m2: f64,
    /// Distance from the hub axis to the link's root (m), ≥ 0.
    pub hub_radius_m: f64,
    /// First-resonance damping ratio `ζ1` of the link, in `[0, 1)`, applied as
    /// stiffness-proportional damping (module docs).
    pub damping_ratio: f64,
}

/// The undamped frequencies and dampings of the continuum link, lowest first.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ContinuumModes {
    /// Anti-resonances `ω̃k` (rad/s): the link clamped at the hub.
    pub antiresonances_rad_s: Vec<f64>,
    /// Resonances `ωk` (rad/s): the link on the free hub (rigid-body mode excluded).
    pub resonances_rad_s: Vec<f64>,
    /// The stiffness-proportional coefficient `β = 2ζ1/ω1` (s); each mode's damping is `β ω/2`.
    pub beta_s: f64,
}

impl ContinuumModes {
    /// Damping ratio of a mode at `freq_rad_s` under the link's material damping.
    #[must_use]
    pub fn damping_at(&self, freq_rad_s: f64) -> f64 {
        0.5 * self.beta_s * freq_rad_s
    }
}

/// The clamped-free roots `βk L` of `1 + cos βL cosh βL = 0` (no tip mass), k = 1, 2, 3.
pub const CANTILEVER_BETA_L: [f64; 3] = [1.875_104_068_7, 4.694_091_132_9, 7.854_757_438_2];

impl BeamParams {
    /// Checks every field, naming the first one out of range.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] with the field (`beam.<name>`) and its allowed range.
    pub fn validate(&self) -> Result<()> {
        check_positive("beam.length_m", self.length_m)?;
        check_positive("beam.flexural_rigidity_nm2", self.flexural_rigidity_nm2)?;
        check_positive("beam.mass_per_length_kg_m", self.mass_per_length_kg_m)?;
        if self.segments == 0 || self.segments > MAX_BEAM_SEGMENTS {
            return Err(Error::invalid(
                "beam.segments",
                self.segments as f64,
                format!("a whole number in 1..={MAX_BEAM_SEGMENTS}"),
            ));
        }
        check_non_negative("beam.tip_mass_kg", self.tip_mass_kg)?;
        check_non_negative("beam.tip_inertia_kg_m2", self.tip_inertia_kg_m2)?;
        if self.tip_inertia_kg_m2 > 0.0 && self.tip_mass_kg == 0.0 {
            return Err(Error::invalid(
                "beam.tip_inertia_kg_m2",
                self.tip_inertia_kg_m2,
                "0 without a tip mass (a payload's inertia needs its mass: set beam.tip_mass_kg)",
            ));
        }
        check_positive("beam.hub_inertia_kg_m2", self.hub_inertia_kg_m2)?;
        check_non_negative("beam.hub_radius_m", self.hub_radius_m)?;
        if !(self.damping_ratio.is_finite() && (0.0..1.0).contains(&self.damping_ratio)) {
            return Err(Error::invalid(
                "beam.damping_ratio",
                self.damping_ratio,
                "in [0, 1)",
            ));
        }
        Ok(())
    }

    /// `√(EI / (ρA L⁴))` (rad/s): the clamped-free frequencies are `(βk L)²` times this.
    #[must_use]
    pub fn frequency_scale_rad_s(&self) -> f64 {
        (self.flexural_rigidity_nm2 / (self.mass_per_length_kg_m * self.length_m.powi(4))).sqrt()
    }

    /// The bar chain of the module docs, with joint damping `c = β k`.
    ///
    /// # Errors
    /// As [`Self::validate`]; [`Error::NotRepresentable`] if the continuum's first resonance
    /// cannot be found (needed for `β`).
    pub fn bar_chain(&self) -> Result<ArmParams> {
        self.validate()?;
        let beta = if self.damping_ratio > 0.0 {
            self.continuum_modes(1)?.beta_s
        } else {
            0.0
        };
        let n = self.segments;
        // n − 1 bars of length a and a half bar at the tip: (n − 1/2) a = L (module docs).
        let a = self.length_m / (n as f64 - 0.5);
        let ei = self.flexural_rigidity_nm2;
        let mut segments: Vec<SegmentParams> = (0..n)
            .map(|i| {
                let len = if i + 1 == n { 0.5 * a } else { a };
                let m = self.mass_per_length_kg_m * len;
                let k = if i == 0 { 2.0 * ei / a } else { ei / a };
                SegmentParams {
                    mass_kg: m,
                    length_m: len,
                    com_m: 0.5 * len,
                    inertia_kg_m2: BAR_INERTIA_FRACTION * m * len * len,
                    joint_stiffness_nm_per_rad: k,
                    joint_damping_nms_per_rad: beta * k,
                }
            })
            .collect();
        if self.tip_mass_kg > 0.0 {
            let last = segments.last_mut().ok_or_else(|| Error::NotRepresentable {
                what: "a beam of zero bars".into(),
            })?;
            let mt = self.tip_mass_kg;
            let len = last.length_m;
            let total = last.mass_kg + mt;
            let com = (last.mass_kg * last.com_m + mt * len) / total;
            let inertia = last.inertia_kg_m2
                + last.mass_kg * (last.com_m - com).powi(2)
                + mt * (len - com).powi(2)
                + self.tip_inertia_kg_m2;
            last.mass_kg = total;
            last.com_m = com;
            last.inertia_kg_m2 = inertia;
        }
        let arm = ArmParams {
            hub_inertia_kg_m2: self.hub_inertia_kg_m2,
            hub_radius_m: self.hub_radius_m,
            hub_friction_nms_per_rad: 0.0,
            segments,
        };
        arm.validate()?;
        Ok(arm)
    }

    /// The first `count` anti-resonances and resonances of the continuum link (module docs).
    ///
    /// # Errors
    /// As [`Self::validate`]; [`Error::NotRepresentable`] if fewer than `count` roots are
    /// found in the scanned range (should not happen: the scan covers `βL ≤ (count + 2) π`).
    pub fn continuum_modes(&self, count: usize) -> Result<ContinuumModes> {
        self.validate()?;
        let anti = self.roots(count, Root::Clamped)?;
        let res = self.roots(count, Root::Hub)?;
        let beta_s = match res.first() {
            Some(&w1) => 2.0 * self.damping_ratio / w1,
            None => 0.0,
        };
        Ok(ContinuumModes {
            antiresonances_rad_s: anti,
            resonances_rad_s: res,
            beta_s,
        })
    }

    fn roots(&self, count: usize, root: Root) -> Result<Vec<f64>> {
        if count == 0 {
            return Ok(Vec::new());
        }
        let l = self.length_m;
        let to_w = |bl: f64| {
            (bl / l).powi(2) * (self.flexural_rigidity_nm2 / self.mass_per_length_kg_m).sqrt()
        };
        let det = |bl: f64| self.determinant(to_w(bl), root);
        let max_bl = (count as f64 + 2.0) * std::f64::consts::PI;
        let step = 2e-3;
        let mut out = Vec::with_capacity(count);
        let mut lo = 1e-3;
        let mut d_lo = det(lo);
        while lo < max_bl && out.len() < count {
            let hi = lo + step;
            let d_hi = det(hi);
            if d_lo == 0.0 {
                out.push(to_w(lo));
            } else if d_lo.signum() != d_hi.signum() {
                let (mut a, mut b, mut da) = (lo, hi, d_lo);
                for _ in 0..80 {
                    let mid = 0.5 * (a + b);
                    let dm = det(mid);
                    if dm.signum() == da.signum() {
                        a = mid;
                        da = dm;
                    } else {
                        b = mid;
                    }
                }
                out.push(to_w(0.5 * (a + b)));
            }
            lo = hi;
            d_lo = d_hi;
        }
        if out.len() < count {
            return Err(Error::NotRepresentable {
                what: format!(
                    "found {} of {count} beam frequencies below βL = {max_bl:.1}",
                    out.len()
                ),
            });
        }
        Ok(out)
    }

    /// The frequency determinant at `w` (rad/s), scaled by `1/cosh²(βL)` to stay finite.
    fn determinant(&self, w: f64, root: Root) -> f64 {
        let ei = self.flexural_rigidity_nm2;
        let l = self.length_m;
        let b = (w * w * self.mass_per_length_kg_m / ei).sqrt().sqrt();
        let w2 = w * w;
        let (w_l, d1_l, d2_l, d3_l) = basis(b, l);
        let tip_moment: [f64; 4] =
            std::array::from_fn(|i| ei * d2_l[i] - self.tip_inertia_kg_m2 * w2 * d1_l[i]);
        let tip_shear: [f64; 4] =
            std::array::from_fn(|i| ei * d3_l[i] + self.tip_mass_kg * w2 * w_l[i]);
        let (w_0, d1_0, d2_0, d3_0) = basis(b, 0.0);
        let scale = (b * l).cosh().powi(-2);
        match root {
            Root::Clamped => {
                let m = Matrix4::from_fn(|r, c| match r {
                    0 => w_0[c],
                    1 => d1_0[c],
                    2 => tip_moment[c],
                    _ => tip_shear[c],
                });
                m.determinant() * scale
            }
            Root::Hub => {
                let r0 = self.hub_radius_m;
                let m = SMatrix::<f64, 5, 5>::from_fn(|r, c| match (r, c) {
                    (0, 4) => -r0,
                    (1, 4) => -1.0,
                    (2, 4) => self.hub_inertia_kg_m2 * w2,
                    (3 | 4, 4) => 0.0,
                    (0, c) => w_0[c],
                    (1, c) => d1_0[c],
                    (2, c) => ei * d2_0[c] - r0 * ei * d3_0[c],
                    (3, c) => tip_moment[c],
                    (_, c) => tip_shear[c],
                });
                m.determinant() * scale
            }
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Root {
    Clamped,
    Hub,
}

type Row = [f64; 4];

/// `W, W', W'', W'''` of the four basis functions `cos, sin, cosh, sinh (βx)`.
fn basis(b: f64, x: f64) -> (Row, Row, Row, Row) {
    let (s, c) = (b * x).sin_cos();
    let (sh, ch) = ((b * x).sinh(), (b * x).cosh());
    (
        [c, s, ch, sh],
        [-b * s, b * c, b * sh, b * ch],
        [-b * b * c, -b * b * s, b * b * ch, b * b * sh],
        [
            b.powi(3) * s,
            -b.powi(3) * c,
            b.powi(3) * sh,
            b.powi(3) * ch,
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strip() -> BeamParams {
        BeamParams {
            length_m: 1.0,
            flexural_rigidity_nm2: 1.0,
            mass_per_length_kg_m: 1.0,
            segments: 16,
            tip_mass_kg: 0.0,
            tip_inertia_kg_m2: 0.0,
            hub_inertia_kg_m2: 1.0,
            hub_radius_m: 0.0,
            damping_ratio: 0.0,
        }
    }

    #[test]
    fn clamped_roots_are_the_cantilever_values() {
        let m = strip().continuum_modes(3).expect("roots");
        for (w, bl) in m.antiresonances_rad_s.iter().zip(CANTILEVER_BETA_L) {
            assert!((w / (bl * bl) - 1.0).abs() < 1e-9, "{w} vs {}", bl * bl);
        }
    }

    #[test]
    fn a_tip_mass_equal_to_the_link_mass_gives_the_classical_root() {
        // Clamped-free beam with a tip mass equal to its own mass: β1 L = 1.24792.
        let mut p = strip();
        p.tip_mass_kg = 1.0;
        let m = p.continuum_modes(1).expect("roots");
        let bl = m.antiresonances_rad_s[0].sqrt();
        assert!((bl - 1.247_92).abs() < 2e-5, "{bl}");
    }

    #[test]
    fn a_huge_hub_makes_resonances_tend_to_antiresonances() {
        let mut p = strip();
        p.hub_inertia_kg_m2 = 1e9;
        let m = p.continuum_modes(3).expect("roots");
        for (a, r) in m.antiresonances_rad_s.iter().zip(&m.resonances_rad_s) {
            assert!(r > a && (r / a - 1.0) < 1e-6, "{a} {r}");
        }
    }

    #[test]
    fn bad_data_is_named() {
        type Edit = fn(&mut BeamParams);
        let cases: [(Edit, &str); 4] = [
            (
                |p| p.flexural_rigidity_nm2 = 0.0,
                "beam.flexural_rigidity_nm2",
            ),
            (|p| p.segments = 0, "beam.segments"),
            (|p| p.tip_inertia_kg_m2 = 1e-3, "beam.tip_inertia_kg_m2"),
            (|p| p.damping_ratio = 1.0, "beam.damping_ratio"),
        ];
        for (edit, field) in cases {
            let mut p = strip();
            edit(&mut p);
            match p.bar_chain() {
                Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
