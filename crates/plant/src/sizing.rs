//! Sizing an arm from modal targets: [`OneSegmentTargets`] / [`BeamTargets`] → [`ArmParams`].
//!
//! ```text
//! OneSegmentTargets (K, ω̃, ω, ζ, L) ──closed form──────────────────────────▶ ArmParams (hub + 1 rod)
//! BeamTargets (J, hub fraction, ω1, ζ1, L, n) ──linear::free_undamped_frequencies──▶ ArmParams (n rods)
//! ```
//! This is modal analysis of the chain, so it sits above [`crate::linear`]
//! (`sizing → linear → params`); [`crate::params`] holds only the parameter types and their
//! validation. The default arm ([`ArmParams::default`]) is [`OneSegmentTargets::paper`].

use crate::error::{Error, Result, check_positive};
use crate::linear;
use crate::params::{ArmParams, SegmentParams};

/// Targets for a hub and one segment (a uniform rod): the paper's `K`, `ω̃1`, `ω1`, `ζ1`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct OneSegmentTargets {
    /// Integrator gain K = 1/(J_hub + J_link) (rad/s² per N·m), > 0.
    pub gain: f64,
    /// Anti-resonance ω̃ (rad/s), `0 < ω̃ < ω`.
    pub antiresonance_rad_s: f64,
    /// Resonance ω (rad/s).
    pub resonance_rad_s: f64,
    /// Resonance damping ζ, in `[0, 1)`. The anti-resonance damping follows as
    /// `ζ̃ = ζ·ω̃/ω` (one joint damper fixes both).
    pub resonance_damping: f64,
    /// Length of the segment (m), > 0. Only the pose (visualisation) depends on it.
    pub length_m: f64,
}

impl OneSegmentTargets {
    /// The paper-sized arm: K = 20, ω̃ = 115, ω = 125, ζ = 0.06, length 0.5 m.
    #[must_use]
    pub fn paper() -> Self {
        Self {
            gain: 20.0,
            antiresonance_rad_s: 115.0,
            resonance_rad_s: 125.0,
            resonance_damping: 0.06,
            length_m: 0.5,
        }
    }

    /// The anti-resonance damping that one joint damper produces, `ζ̃ = ζ ω̃/ω`.
    #[must_use]
    pub fn antiresonance_damping(&self) -> f64 {
        self.resonance_damping * self.antiresonance_rad_s / self.resonance_rad_s
    }
}

/// Targets for a uniform beam on a hub, discretised into `segments` equal rigid segments
/// with equal joint stiffness and stiffness-proportional joint damping.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BeamTargets {
    /// Total inertia about the hub axis, hub + beam (kg·m²), > 0 (K = 1/total).
    pub total_inertia_kg_m2: f64,
    /// Fraction of the total inertia in the hub, in (0, 1).
    pub hub_fraction: f64,
    /// First resonance of the free chain (rad/s), > 0.
    pub first_resonance_rad_s: f64,
    /// Damping of the first resonance, in `[0, 1)`. Joint damping `c = β k` with
    /// `β = 2ζ1/ω1`, so every mode `i` (free or clamped) has `ζ = β ωᵢ / 2`.
    pub first_resonance_damping: f64,
    /// Beam length (m), > 0.
    pub length_m: f64,
    /// Number of segments, ≥ 1.
    pub segments: usize,
}

impl BeamTargets {
    /// The paper-sized arm as a beam: J = 0.05 (K = 20), hub fraction (115/125)², ω1 = 125,
    /// ζ1 = 0.06, length 0.5 m, in `segments` segments.
    #[must_use]
    pub fn paper_sized(segments: usize) -> Self {
        Self {
            total_inertia_kg_m2: 0.05,
            hub_fraction: (115.0f64 / 125.0).powi(2),
            first_resonance_rad_s: 125.0,
            first_resonance_damping: 0.06,
            length_m: 0.5,
            segments,
        }
    }
}

impl Default for ArmParams {
    /// The paper-sized arm, [`OneSegmentTargets::paper`].
    fn default() -> Self {
        one_segment(&OneSegmentTargets::paper())
    }
}

fn one_segment(t: &OneSegmentTargets) -> ArmParams {
    let total = 1.0 / t.gain;
    let ratio = (t.resonance_rad_s / t.antiresonance_rad_s).powi(2) - 1.0;
    let hub = total / (1.0 + ratio);
    let link = hub * ratio;
    let k = link * t.antiresonance_rad_s * t.antiresonance_rad_s;
    let j_eff = hub * link / total;
    let c = 2.0 * t.resonance_damping * t.resonance_rad_s * j_eff;
    // Uniform rod: inertia about the joint m L²/3.
    let mass = 3.0 * link / (t.length_m * t.length_m);
    ArmParams {
        hub_inertia_kg_m2: hub,
        hub_radius_m: 0.0,
        hub_friction_nms_per_rad: 0.0,
        segments: vec![SegmentParams::uniform_rod(mass, t.length_m, k, c)],
    }
}

fn check_damping_target(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && (0.0..1.0).contains(&value) {
        Ok(())
    } else {
        Err(Error::invalid(name, value, "in [0, 1)"))
    }
}

impl ArmParams {
    /// The physical parameters of a hub + one uniform rod that give the targets exactly:
    /// `J_h + J_l = 1/K`, `J_l/J_h = (ω/ω̃)² − 1`, `k = J_l ω̃²`, `c = 2ζω J_h J_l/(J_h + J_l)`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `K ≤ 0`, `ω̃ ≤ 0`, `ω̃ ≥ ω` (not physical: a collocated
    /// anti-resonance lies below its resonance), `ζ ∉ [0, 1)`, or a non-positive length.
    pub fn from_one_segment_targets(t: &OneSegmentTargets) -> Result<Self> {
        check_positive("targets.gain", t.gain)?;
        check_positive("targets.antiresonance_rad_s", t.antiresonance_rad_s)?;
        if !(t.resonance_rad_s.is_finite() && t.resonance_rad_s > t.antiresonance_rad_s) {
            return Err(Error::invalid(
                "targets.resonance_rad_s",
                t.resonance_rad_s,
                format!(
                    "> targets.antiresonance_rad_s = {} (the anti-resonance of a hub-driven arm lies below its resonance)",
                    t.antiresonance_rad_s
                ),
            ));
        }
        check_damping_target("targets.resonance_damping", t.resonance_damping)?;
        check_positive("targets.length_m", t.length_m)?;
        let arm = one_segment(t);
        arm.validate()?;
        Ok(arm)
    }

    /// A uniform beam on a hub, discretised into `n` equal segments (uniform rods of length
    /// `L/n`, mass `m/n`) with equal joint stiffness, scaled so that the first free
    /// resonance is `ω1`, and joint damping `c = (2ζ1/ω1) k` (stiffness-proportional, so the
    /// damping ratio of every mode is `ζ1 ωᵢ/ω1`).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-positive inertia, frequency or length, a hub
    /// fraction outside (0, 1), a damping outside [0, 1) or zero segments.
    pub fn from_beam_targets(t: &BeamTargets) -> Result<Self> {
        check_positive("targets.total_inertia_kg_m2", t.total_inertia_kg_m2)?;
        if !(t.hub_fraction.is_finite() && t.hub_fraction > 0.0 && t.hub_fraction < 1.0) {
            return Err(Error::invalid(
                "targets.hub_fraction",
                t.hub_fraction,
                "in (0, 1)",
            ));
        }
        check_positive("targets.first_resonance_rad_s", t.first_resonance_rad_s)?;
        check_damping_target("targets.first_resonance_damping", t.first_resonance_damping)?;
        check_positive("targets.length_m", t.length_m)?;
        if t.segments == 0 {
            return Err(Error::invalid("targets.segments", 0.0, ">= 1"));
        }
        let n = t.segments as f64;
        let hub = t.hub_fraction * t.total_inertia_kg_m2;
        // A uniform beam has inertia m L²/3 about its root; so do n equal uniform rods.
        let beam_mass = 3.0 * (t.total_inertia_kg_m2 - hub) / (t.length_m * t.length_m);
        let seg_len = t.length_m / n;
        let unit = ArmParams {
            hub_inertia_kg_m2: hub,
            hub_radius_m: 0.0,
            hub_friction_nms_per_rad: 0.0,
            segments: vec![
                SegmentParams::uniform_rod(beam_mass / n, seg_len, 1.0, 0.0);
                t.segments
            ],
        };
        let w_unit = linear::free_undamped_frequencies(&unit)?
            .first()
            .copied()
            .ok_or_else(|| Error::NotRepresentable {
                what: "the chain has no flexible mode".into(),
            })?;
        let k = (t.first_resonance_rad_s / w_unit).powi(2);
        let c = 2.0 * t.first_resonance_damping / t.first_resonance_rad_s * k;
        let mut arm = unit;
        for s in &mut arm.segments {
            s.joint_stiffness_nm_per_rad = k;
            s.joint_damping_nms_per_rad = c;
        }
        arm.validate()?;
        Ok(arm)
    }

    /// Total inertia about the hub axis in the straight configuration (kg·m²).
    #[must_use]
    pub fn total_inertia_kg_m2(&self) -> f64 {
        linear::chain_matrices(self).mass[(0, 0)]
    }
}
