//! `[arm]` → [`ArmParams`]: the physical form is copied (with `com_m` defaulted), the target
//! forms are sized by the plant crate (one segment exactly; several as a uniform beam whose
//! first free resonance is `resonance_rad_s`). The transfer-function form (`gain` and
//! `[[arm.mode]]`) has no arm: [`transfer_function`] gives its modes, and [`arm_params`] a
//! one-segment stand-in of the same gain and first mode that nothing simulates.

use flexarm_control::FlexMode;
use flexarm_plant::{
    ArmParams, BeamParams, BeamTargets, ContinuumModes, OneSegmentTargets, SegmentParams,
};

use super::budget::at_most;
use super::checks::{in_range, non_negative, positive, required};
use crate::scene::{Arm, BeamSpec, FieldPath, Issue};

const PHYSICAL_FIELDS: &str =
    "hub_inertia_kg_m2, hub_radius_m, hub_friction_nms_per_rad, [[arm.segment]]";
const TARGET_FIELDS: &str =
    "gain, antiresonance_rad_s, resonance_rad_s, resonance_damping, segments, length_m";
const TF_FIELDS: &str = "gain, [[arm.mode]]";

/// Why a damping of 0 is refused (appended to the range in the messages).
pub(crate) const UNDAMPED_WHY: &str = " (> 0: with no damping the arm's modes are undamped, \
     and the design inverts the model's R0, whose undamped anti-resonances would become \
     undamped, marginally stable poles of the controller; small values such as 0.001 work)";

/// `[arm.beam] damping_ratio` when the scene omits it: the shipped aluminium link's (a
/// lightly damped metal strip; 0 is refused, see [`UNDAMPED_WHY`]).
pub(crate) const DEFAULT_BEAM_DAMPING_RATIO: f64 = 0.02;

/// `[arm] length_m` of the target form when the scene omits it (only the drawing depends
/// on it).
pub(crate) const DEFAULT_TARGET_LENGTH_M: f64 = 0.5;

/// The transfer-function form's `(K, modes)`, `None` for the other forms.
///
/// # Errors
/// An [`Issue`] naming the field: a field of another form mixed in, a missing gain, a
/// frequency that is not positive or a damping that is not positive.
pub(crate) fn transfer_function(arm: &Arm) -> Result<Option<(f64, Vec<FlexMode>)>, Issue> {
    if arm.mode.is_empty() {
        return Ok(None);
    }
    let p = |f: &str| FieldPath::key("arm").then(f);
    let other = set_fields(arm)
        .into_iter()
        .filter(|(name, _)| !matches!(*name, "gain" | "mode"));
    if let Some((field, _)) = other.into_iter().find(|(_, set)| *set) {
        return Err(Issue::new(
            p(field),
            format!(
                "the transfer-function form ({TF_FIELDS}) takes no field of the physical \
                 ({PHYSICAL_FIELDS}) or target form; use one"
            ),
        ));
    }
    let gain = required(arm.gain, p("gain"))?;
    positive(gain, p("gain"))?;
    let mut modes = Vec::with_capacity(arm.mode.len());
    for (i, m) in arm.mode.iter().enumerate() {
        let q = |f: &str| FieldPath::key("arm").then("mode").index(i).then(f);
        positive(m.antiresonance_rad_s, q("antiresonance_rad_s"))?;
        positive(m.antiresonance_damping, q("antiresonance_damping"))?;
        positive(m.resonance_rad_s, q("resonance_rad_s"))?;
        positive(m.resonance_damping, q("resonance_damping"))?;
        modes.push(FlexMode {
            antiresonance_rad_s: m.antiresonance_rad_s,
            antiresonance_damping: m.antiresonance_damping,
            resonance_rad_s: m.resonance_rad_s,
            resonance_damping: m.resonance_damping,
        });
    }
    Ok(Some((gain, modes)))
}

/// The arm's parameters from whichever form `[arm]` uses, with defaults filled in and ranges
/// checked; the target forms are sized by the plant crate.
///
/// # Errors
/// An [`Issue`] naming the field: both forms mixed, neither given, a missing field, a value
/// out of range, or targets the plant crate cannot realise.
pub(crate) fn arm_params(arm: &Arm, backend: flexarm_plant::Backend) -> Result<ArmParams, Issue> {
    let this = arm;
    if let Some(spec) = &this.beam {
        return beam_params(this, spec, backend)?
            .bar_chain()
            .map_err(beam_issue);
    }
    if let Some((gain, modes)) = transfer_function(arm)? {
        // A stand-in only (the drawing code's type): the plan simulates the transfer
        // function itself, on the linear backend.
        let first = modes[0];
        return Ok(ArmParams::from_one_segment_targets(&OneSegmentTargets {
            gain,
            antiresonance_rad_s: first.antiresonance_rad_s,
            resonance_rad_s: first.resonance_rad_s,
            resonance_damping: first.resonance_damping.min(0.99),
            length_m: 0.5,
        })
        .unwrap_or_default());
    }
    {
        let physical = this.hub_inertia_kg_m2.is_some()
            || this.hub_radius_m.is_some()
            || this.hub_friction_nms_per_rad.is_some()
            || !this.segment.is_empty();
        let target = this.gain.is_some()
            || this.antiresonance_rad_s.is_some()
            || this.resonance_rad_s.is_some()
            || this.resonance_damping.is_some()
            || this.segments.is_some()
            || this.length_m.is_some();
        let p = |f: &str| FieldPath::key("arm").then(f);
        match (physical, target) {
            (true, true) => {
                let field = [
                    ("gain", this.gain.is_some()),
                    ("antiresonance_rad_s", this.antiresonance_rad_s.is_some()),
                    ("resonance_rad_s", this.resonance_rad_s.is_some()),
                    ("resonance_damping", this.resonance_damping.is_some()),
                    ("segments", this.segments.is_some()),
                    ("length_m", this.length_m.is_some()),
                ]
                .iter()
                .find(|(_, set)| *set)
                .map_or("gain", |(f, _)| *f);
                Err(Issue::new(
                    p(field),
                    format!(
                        "the physical form ({PHYSICAL_FIELDS}) and the target form ({TARGET_FIELDS}) are mixed; use one"
                    ),
                ))
            }
            (false, false) => Err(Issue::new(
                FieldPath::key("arm"),
                format!(
                    "give either the physical form ({PHYSICAL_FIELDS}) or the target form ({TARGET_FIELDS})"
                ),
            )),
            (true, false) => {
                let hub = required(this.hub_inertia_kg_m2, p("hub_inertia_kg_m2"))?;
                positive(hub, p("hub_inertia_kg_m2"))?;
                let radius = this.hub_radius_m.unwrap_or(0.0);
                non_negative(radius, p("hub_radius_m"))?;
                let friction = this.hub_friction_nms_per_rad.unwrap_or(0.0);
                non_negative(friction, p("hub_friction_nms_per_rad"))?;
                at_most(
                    this.segment.len() as f64,
                    super::budget::max_segments(backend) as f64,
                    p("segment"),
                    &super::budget::on_backend("the number of [[arm.segment]] tables", backend),
                )?;
                if this.segment.is_empty() {
                    return Err(Issue::new(
                        p("segment"),
                        "the physical form needs at least one [[arm.segment]]",
                    ));
                }
                let mut segments = Vec::with_capacity(this.segment.len());
                for (i, s) in this.segment.iter().enumerate() {
                    let q = |f: &str| FieldPath::key("arm").then("segment").index(i).then(f);
                    positive(s.mass_kg, q("mass_kg"))?;
                    positive(s.length_m, q("length_m"))?;
                    positive(s.inertia_kg_m2, q("inertia_kg_m2"))?;
                    positive(
                        s.joint_stiffness_nm_per_rad,
                        q("joint_stiffness_nm_per_rad"),
                    )?;
                    non_negative(s.joint_damping_nms_per_rad, q("joint_damping_nms_per_rad"))?;
                    let com = s.com_m.unwrap_or(0.5 * s.length_m);
                    in_range(com, 0.0, s.length_m, q("com_m"), "in [0, length_m]")?;
                    segments.push(SegmentParams {
                        mass_kg: s.mass_kg,
                        length_m: s.length_m,
                        com_m: com,
                        inertia_kg_m2: s.inertia_kg_m2,
                        joint_stiffness_nm_per_rad: s.joint_stiffness_nm_per_rad,
                        joint_damping_nms_per_rad: s.joint_damping_nms_per_rad,
                    });
                }
                Ok(ArmParams {
                    hub_inertia_kg_m2: hub,
                    hub_radius_m: radius,
                    hub_friction_nms_per_rad: friction,
                    segments,
                })
            }
            (false, true) => {
                let gain = required(this.gain, p("gain"))?;
                positive(gain, p("gain"))?;
                let anti = required(this.antiresonance_rad_s, p("antiresonance_rad_s"))?;
                positive(anti, p("antiresonance_rad_s"))?;
                let res = required(this.resonance_rad_s, p("resonance_rad_s"))?;
                if !(res.is_finite() && res > anti) {
                    return Err(Issue::new(
                        p("resonance_rad_s"),
                        format!(
                            "is {}; must be > antiresonance_rad_s = {}",
                            flexarm_control::check::Num(res),
                            flexarm_control::check::Num(anti)
                        ),
                    ));
                }
                let zeta = required(this.resonance_damping, p("resonance_damping"))?;
                if !(zeta.is_finite() && zeta > 0.0 && zeta < 1.0) {
                    return Err(Issue::new(
                        p("resonance_damping"),
                        format!("is {zeta}; must be in (0, 1){}", UNDAMPED_WHY),
                    ));
                }
                let segments = this.segments.unwrap_or(1);
                if segments < 1 {
                    return Err(Issue::new(p("segments"), "is 0; must be ≥ 1"));
                }
                at_most(
                    f64::from(segments),
                    super::budget::max_segments(backend) as f64,
                    p("segments"),
                    &super::budget::on_backend("the number of segments", backend),
                )?;
                let length_m = this.length_m.unwrap_or(DEFAULT_TARGET_LENGTH_M);
                positive(length_m, p("length_m"))?;
                let sized = if segments <= 1 {
                    ArmParams::from_one_segment_targets(&OneSegmentTargets {
                        gain,
                        antiresonance_rad_s: anti,
                        resonance_rad_s: res,
                        resonance_damping: zeta,
                        length_m,
                    })
                } else {
                    // Several segments: a uniform beam with the hub share of one segment's
                    // sizing, `(ω̃/ω)²`, and the first free resonance at `resonance_rad_s`.
                    ArmParams::from_beam_targets(&BeamTargets {
                        total_inertia_kg_m2: 1.0 / gain,
                        hub_fraction: (anti / res).powi(2),
                        first_resonance_rad_s: res,
                        first_resonance_damping: zeta,
                        length_m,
                        segments: segments as usize,
                    })
                };
                sized.map_err(|e| {
                    Issue::new(
                        FieldPath::key("arm"),
                        format!("the plant cannot realise these targets: {e}"),
                    )
                })
            }
        }
    }
}

/// Modes of the continuum link listed beside the chain's (the beam form only).
const CONTINUUM_MODES: usize = 4;

/// The `[arm.beam]` link's own modes (the frequency equation), `None` for the other forms.
///
/// # Errors
/// As [`arm_params`] for the beam's fields.
pub(crate) fn continuum_modes(
    arm: &Arm,
    backend: flexarm_plant::Backend,
) -> Result<Option<ContinuumModes>, Issue> {
    let Some(spec) = &arm.beam else {
        return Ok(None);
    };
    let beam = beam_params(arm, spec, backend)?;
    let count = CONTINUUM_MODES.min(beam.segments);
    beam.continuum_modes(count).map(Some).map_err(beam_issue)
}

/// Every `[arm]` field outside `[arm.beam]`, in the order errors name them, and whether the
/// scene sets it (the transfer-function and beam forms refuse the others' fields).
fn set_fields(arm: &Arm) -> [(&'static str, bool); 11] {
    [
        ("hub_inertia_kg_m2", arm.hub_inertia_kg_m2.is_some()),
        ("hub_radius_m", arm.hub_radius_m.is_some()),
        (
            "hub_friction_nms_per_rad",
            arm.hub_friction_nms_per_rad.is_some(),
        ),
        ("segment", !arm.segment.is_empty()),
        ("mode", !arm.mode.is_empty()),
        ("gain", arm.gain.is_some()),
        ("antiresonance_rad_s", arm.antiresonance_rad_s.is_some()),
        ("resonance_rad_s", arm.resonance_rad_s.is_some()),
        ("resonance_damping", arm.resonance_damping.is_some()),
        ("segments", arm.segments.is_some()),
        ("length_m", arm.length_m.is_some()),
    ]
}

/// `[arm.beam]` → [`BeamParams`]: the form alone in `[arm]`, ranges checked by field.
fn beam_params(
    arm: &Arm,
    spec: &BeamSpec,
    backend: flexarm_plant::Backend,
) -> Result<BeamParams, Issue> {
    let other = set_fields(arm);
    if let Some((field, _)) = other.iter().find(|(_, set)| *set) {
        return Err(Issue::new(
            FieldPath::key("arm").then(field),
            "[arm.beam] describes the whole arm (its hub included): remove the other [arm] fields or the [arm.beam] table",
        ));
    }
    let p = |f: &str| FieldPath::key("arm").then("beam").then(f);
    positive(spec.length_m, p("length_m"))?;
    positive(spec.flexural_rigidity_nm2, p("flexural_rigidity_nm2"))?;
    positive(spec.mass_per_length_kg_m, p("mass_per_length_kg_m"))?;
    if spec.segments < 1 {
        return Err(Issue::new(p("segments"), "is 0; must be ≥ 1"));
    }
    at_most(
        f64::from(spec.segments),
        super::budget::max_segments(backend) as f64,
        p("segments"),
        &super::budget::on_backend("the number of bars", backend),
    )?;
    let tip_mass_kg = spec.tip_mass_kg.unwrap_or(0.0);
    non_negative(tip_mass_kg, p("tip_mass_kg"))?;
    let tip_inertia_kg_m2 = spec.tip_inertia_kg_m2.unwrap_or(0.0);
    non_negative(tip_inertia_kg_m2, p("tip_inertia_kg_m2"))?;
    if tip_inertia_kg_m2 > 0.0 && tip_mass_kg == 0.0 {
        return Err(Issue::new(
            p("tip_inertia_kg_m2"),
            format!(
                "is {tip_inertia_kg_m2}; a tip inertia needs a tip mass: set tip_mass_kg > 0 (or the inertia to 0)"
            ),
        ));
    }
    positive(spec.hub_inertia_kg_m2, p("hub_inertia_kg_m2"))?;
    let hub_radius_m = spec.hub_radius_m.unwrap_or(0.0);
    non_negative(hub_radius_m, p("hub_radius_m"))?;
    let damping_ratio = spec.damping_ratio.unwrap_or(DEFAULT_BEAM_DAMPING_RATIO);
    if !(damping_ratio.is_finite() && damping_ratio > 0.0 && damping_ratio < 1.0) {
        return Err(Issue::new(
            p("damping_ratio"),
            format!("is {damping_ratio}; must be in (0, 1){UNDAMPED_WHY}"),
        ));
    }
    Ok(BeamParams {
        length_m: spec.length_m,
        flexural_rigidity_nm2: spec.flexural_rigidity_nm2,
        mass_per_length_kg_m: spec.mass_per_length_kg_m,
        segments: spec.segments as usize,
        tip_mass_kg,
        tip_inertia_kg_m2,
        hub_inertia_kg_m2: spec.hub_inertia_kg_m2,
        hub_radius_m,
        damping_ratio,
    })
}

/// A plant-crate error on checked beam data (the field named in it, under `arm.beam`).
fn beam_issue(e: flexarm_plant::Error) -> Issue {
    match &e {
        flexarm_plant::Error::InvalidParameter { name, .. } if name.starts_with("beam.") => {
            let field = name.trim_start_matches("beam.");
            Issue::new(
                FieldPath::key("arm").then("beam").then(field),
                format!("the plant refuses it: {e}"),
            )
        }
        _ => Issue::new(
            FieldPath::key("arm").then("beam"),
            format!("the plant cannot realise this link: {e}"),
        ),
    }
}
