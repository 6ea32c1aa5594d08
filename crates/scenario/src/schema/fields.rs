//! The scene reference table: for every field of the scene format, its allowed range (as the
//! plan checks it: [`crate::plan`]), its default when the plan fills one in, its unit when the
//! field name does not carry it, and an example. The field names, types, descriptions (the
//! doc comments) and serde defaults come from the scene structs themselves (schemars); this
//! table adds what only the plan knows. Its ranges are tested against the plan: a value just
//! outside each range must be refused by `ScenePlan::new` naming that very field
//! (`tests/scene_schema.rs`), and every field of the format must have an entry here.
//!
//! Paths: `section.field`, with `[]` for an array of tables (`controller[].a`,
//! `arm.segment[].mass_kg`).

use flexarm_control::baseline::{DEFAULT_N, DEFAULT_TR_S};
use flexarm_control::design::{
    DEFAULT_A, DEFAULT_DISTURBANCE_FREQ_RAD_S, DEFAULT_E, DEFAULT_EPSILON_S, DEFAULT_F,
};

use crate::plan::budget::{
    DEFAULT_MAX_SAMPLES, MAX_EXCITATION_NM, MAX_FIT_MODES, MAX_LINES, MAX_SEGMENTS, MAX_SUBSTEPS,
};

/// The range a number must lie in, as far as one field alone decides it (conditions on other
/// fields are in [`FieldRef::note`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// Any value of the type.
    Any,
    /// `> 0`.
    Positive,
    /// `≥ 0`.
    NonNegative,
    /// `(0, 1)`.
    OpenUnit,
    /// `[0, 1)`.
    UnitFromZero,
    /// `≥ min`.
    AtLeast(f64),
    /// `[min, max]`.
    Between(f64, f64),
    /// `(0, max]`.
    PositiveAtMost(f64),
    /// Every item of the array `> 0`.
    PositiveItems,
}

impl Range {
    /// As text: `> 0`, `[1, 1000]`, …, or `None` for [`Range::Any`].
    #[must_use]
    pub fn text(self) -> Option<String> {
        let n = |x: f64| {
            if x.abs() >= 1e5 {
                format!("{x:e}")
            } else {
                format!("{x}")
            }
        };
        Some(match self {
            Self::Any => return None,
            Self::Positive => "> 0".into(),
            Self::NonNegative => "≥ 0".into(),
            Self::OpenUnit => "(0, 1)".into(),
            Self::UnitFromZero => "[0, 1)".into(),
            Self::AtLeast(min) => format!("≥ {}", n(min)),
            Self::Between(lo, hi) => format!("[{}, {}]", n(lo), n(hi)),
            Self::PositiveAtMost(hi) => format!("(0, {}]", n(hi)),
            Self::PositiveItems => "each > 0".into(),
        })
    }

    /// The JSON Schema keywords of the range (draft 7).
    #[must_use]
    pub fn keywords(self) -> Vec<(&'static str, f64)> {
        match self {
            Self::Any | Self::PositiveItems => Vec::new(),
            Self::Positive => vec![("exclusiveMinimum", 0.0)],
            Self::NonNegative => vec![("minimum", 0.0)],
            Self::OpenUnit => vec![("exclusiveMinimum", 0.0), ("exclusiveMaximum", 1.0)],
            Self::UnitFromZero => vec![("minimum", 0.0), ("exclusiveMaximum", 1.0)],
            Self::AtLeast(min) => vec![("minimum", min)],
            Self::Between(lo, hi) => vec![("minimum", lo), ("maximum", hi)],
            Self::PositiveAtMost(hi) => vec![("exclusiveMinimum", 0.0), ("maximum", hi)],
        }
    }

    /// Values just outside the range (the plan must refuse each), for the tests.
    #[must_use]
    pub fn outside(self) -> Vec<f64> {
        match self {
            Self::Any => Vec::new(),
            Self::Positive | Self::PositiveItems => vec![0.0, -1.0],
            Self::NonNegative => vec![-0.5],
            Self::OpenUnit => vec![0.0, 1.0],
            Self::UnitFromZero => vec![-0.1, 1.0],
            Self::AtLeast(min) => vec![min - 1.0],
            Self::Between(lo, hi) => vec![lo - 1.0, hi + 1.0],
            Self::PositiveAtMost(hi) => vec![0.0, hi * 2.0],
        }
    }
}

/// A default the plan fills in when the field is absent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FieldDefault {
    /// None beyond serde's (shown from the schema), or the field is required.
    Serde,
    /// A number (also written into the JSON Schema's `default`).
    Number(f64),
    /// A rule in words (e.g. `length_m/2`).
    Text(&'static str),
}

/// One row of the reference table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldRef {
    /// The field's path (see the module docs).
    pub path: &'static str,
    /// The unit when the field name does not end in one (see [`super::unit_of`]).
    pub unit: Option<&'static str>,
    /// The range of the value alone.
    pub range: Range,
    /// Conditions involving other fields, or when the field applies.
    pub note: &'static str,
    /// The default the plan fills in.
    pub default: FieldDefault,
    /// An example value, as TOML.
    pub example: &'static str,
}

const fn f(
    path: &'static str,
    range: Range,
    default: FieldDefault,
    note: &'static str,
    example: &'static str,
) -> FieldRef {
    FieldRef {
        path,
        unit: None,
        range,
        note,
        default,
        example,
    }
}

const fn with_unit(unit: &'static str, r: FieldRef) -> FieldRef {
    FieldRef {
        unit: Some(unit),
        ..r
    }
}

use FieldDefault::{Number, Serde, Text};
use Range::{
    Any, AtLeast, Between, NonNegative, OpenUnit, Positive, PositiveAtMost, PositiveItems,
    UnitFromZero,
};

/// Every field of the scene format.
pub const FIELDS: &[FieldRef] = &[
    f("description", Any, Serde, "", "\"my arm, first try\""),
    // [sim]
    f("sim.dt_s", Positive, Serde, "", "0.001"),
    f(
        "sim.substeps",
        Between(1.0, MAX_SUBSTEPS as f64),
        Serde,
        "",
        "4",
    ),
    f("sim.duration_s", Positive, Serde, "> `dt_s`", "40.0"),
    f("sim.seed", Any, Serde, "", "7"),
    f("sim.backend", Any, Serde, "", "\"linear\""),
    f(
        "sim.max_samples",
        AtLeast(1.0),
        Number(DEFAULT_MAX_SAMPLES as f64),
        "closed-loop samples over all runs",
        "20000000",
    ),
    // [arm], physical form
    f(
        "arm.hub_inertia_kg_m2",
        Positive,
        Serde,
        "physical form (required there)",
        "0.05",
    ),
    f(
        "arm.hub_radius_m",
        NonNegative,
        Number(0.0),
        "physical form",
        "0.05",
    ),
    f(
        "arm.hub_friction_nms_per_rad",
        NonNegative,
        Number(0.0),
        "physical form",
        "0.001",
    ),
    f("arm.segment[].mass_kg", Positive, Serde, "", "0.4"),
    f("arm.segment[].length_m", Positive, Serde, "", "0.5"),
    f(
        "arm.segment[].com_m",
        NonNegative,
        Text("`length_m/2`"),
        "≤ `length_m`",
        "0.25",
    ),
    f("arm.segment[].inertia_kg_m2", Positive, Serde, "", "0.0084"),
    f(
        "arm.segment[].joint_stiffness_nm_per_rad",
        Positive,
        Serde,
        "",
        "40.0",
    ),
    f(
        "arm.segment[].joint_damping_nms_per_rad",
        NonNegative,
        Serde,
        "",
        "0.02",
    ),
    // [arm], target form
    with_unit(
        "rad/s² per N·m",
        f(
            "arm.gain",
            Positive,
            Serde,
            "target form (required there)",
            "20.0",
        ),
    ),
    f(
        "arm.antiresonance_rad_s",
        Positive,
        Serde,
        "target form (required there); < `resonance_rad_s`",
        "115.0",
    ),
    f(
        "arm.resonance_rad_s",
        Positive,
        Serde,
        "target form (required there); > `antiresonance_rad_s`",
        "125.0",
    ),
    f(
        "arm.resonance_damping",
        UnitFromZero,
        Serde,
        "target form (required there)",
        "0.06",
    ),
    f(
        "arm.segments",
        Between(1.0, MAX_SEGMENTS as f64),
        Number(1.0),
        "target form; at most 32 on the rapier backend",
        "4",
    ),
    f("arm.length_m", Positive, Number(0.5), "target form", "0.5"),
    // [arm.beam]
    f(
        "arm.beam.length_m",
        Positive,
        Serde,
        "material form (required there)",
        "0.6",
    ),
    f(
        "arm.beam.flexural_rigidity_nm2",
        Positive,
        Serde,
        "material form (required there); E·b·h³/12 for a strip bending across h",
        "1.38",
    ),
    f(
        "arm.beam.mass_per_length_kg_m",
        Positive,
        Serde,
        "material form (required there); ρ·b·h for a strip",
        "0.162",
    ),
    f(
        "arm.beam.segments",
        Between(1.0, MAX_SEGMENTS as f64),
        Serde,
        "material form (required there): the bars of the chain; at most 32 on the rapier backend",
        "6",
    ),
    f("arm.beam.tip_mass_kg", NonNegative, Number(0.0), "", "0.02"),
    f(
        "arm.beam.tip_inertia_kg_m2",
        NonNegative,
        Number(0.0),
        "needs `tip_mass_kg` > 0",
        "2e-6",
    ),
    f(
        "arm.beam.hub_inertia_kg_m2",
        Positive,
        Serde,
        "material form (required there)",
        "0.01",
    ),
    f(
        "arm.beam.hub_radius_m",
        NonNegative,
        Number(0.0),
        "",
        "0.02",
    ),
    f(
        "arm.beam.damping_ratio",
        UnitFromZero,
        Number(0.0),
        "the link's first-resonance damping, stiffness-proportional: every mode has ζ = ζ1·ω/ω1",
        "0.02",
    ),
    // [log]
    with_unit(
        "Hz",
        f(
            "log.signal_rate_hz",
            Positive,
            Number(200.0),
            "at most the sample rate 1/`sim.dt_s`",
            "200.0",
        ),
    ),
    with_unit(
        "Hz",
        f(
            "log.pose_rate_hz",
            Positive,
            Number(50.0),
            "at most the sample rate 1/`sim.dt_s`",
            "50.0",
        ),
    ),
    f(
        "log.encoding",
        Any,
        Text("json"),
        "`json` or `protobuf` (loop signals and identification samples)",
        "\"json\"",
    ),
    // [motor]
    f("motor.freq_rad_s", Positive, Serde, "", "95.0"),
    f("motor.damping", OpenUnit, Serde, "", "0.15"),
    f(
        "motor.torque_limit_nm",
        Positive,
        Text("no saturation"),
        "",
        "5.0",
    ),
    // [delay]
    f(
        "delay.input_s",
        NonNegative,
        Serde,
        "a whole number of samples of `sim.dt_s`, at most 1e6 samples",
        "0.1",
    ),
    f(
        "delay.output_s",
        NonNegative,
        Serde,
        "a whole number of samples of `sim.dt_s`, at most 1e6 samples",
        "0.1",
    ),
    // [sensor]
    f("sensor.noise_std_rad_s", NonNegative, Serde, "", "0.01"),
    f(
        "sensor.quantum_rad_s",
        Positive,
        Text("no quantisation"),
        "",
        "0.001",
    ),
    // [identification]
    f(
        "identification.mode",
        Any,
        Text("`\"nominal\"`"),
        "",
        "\"experiment\"",
    ),
    f(
        "identification.band_rad_s",
        PositiveItems,
        Serde,
        "experiment (required there); `[lo, hi]` with `lo < hi < π/sim.dt_s`",
        "[0.5, 400.0]",
    ),
    f(
        "identification.lines",
        Between(1.0, MAX_LINES as f64),
        Serde,
        "experiment (required there); ≥ 4·`modes` + 4",
        "400",
    ),
    f(
        "identification.periods",
        AtLeast(2.0),
        Serde,
        "experiment (required there); the record is at most 1e7 samples",
        "3",
    ),
    f(
        "identification.amplitude_nm",
        PositiveAtMost(MAX_EXCITATION_NM),
        Serde,
        "experiment (required there)",
        "0.05",
    ),
    f(
        "identification.modes",
        Between(0.0, MAX_FIT_MODES as f64),
        Serde,
        "experiment (required there)",
        "1",
    ),
    f("identification.seed", Any, Text("`sim.seed`"), "", "11"),
    // [[controller]]
    f("controller[].kind", Any, Serde, "", "\"proposed\""),
    f(
        "controller[].name",
        Any,
        Serde,
        "non-empty, unique",
        "\"proposed\"",
    ),
    f(
        "controller[].model",
        Any,
        Text("`\"nominal\"`"),
        "",
        "\"explicit\"",
    ),
    with_unit(
        "rad/s² per N·m",
        f(
            "controller[].gain_hat",
            Positive,
            Text("the model's"),
            "required for `model = \"explicit\"`",
            "18.0",
        ),
    ),
    f(
        "controller[].delay_hat_s",
        NonNegative,
        Text("the model's"),
        "required for `model = \"explicit\"`",
        "0.2",
    ),
    f("controller[].ignore_flexible_modes", Any, Serde, "", "true"),
    f(
        "controller[].motor_freq_rad_s",
        Positive,
        Text("the nominal model's"),
        "`model = \"explicit\"` only",
        "95.0",
    ),
    f(
        "controller[].motor_damping",
        OpenUnit,
        Text("the nominal model's"),
        "`model = \"explicit\"` only",
        "0.15",
    ),
    f(
        "controller[].flexible_modes[].antiresonance_rad_s",
        Positive,
        Serde,
        "> the previous mode's `resonance_rad_s` (modes interlace)",
        "115.0",
    ),
    f(
        "controller[].flexible_modes[].antiresonance_damping",
        Positive,
        Serde,
        "",
        "0.05",
    ),
    f(
        "controller[].flexible_modes[].resonance_rad_s",
        Positive,
        Serde,
        "> `antiresonance_rad_s`",
        "125.0",
    ),
    f(
        "controller[].flexible_modes[].resonance_damping",
        Positive,
        Serde,
        "",
        "0.06",
    ),
    with_unit(
        "rad/s",
        f(
            "controller[].a",
            Positive,
            Number(DEFAULT_A),
            "`kind = \"proposed\"` only",
            "1.0",
        ),
    ),
    with_unit(
        "rad/s",
        f(
            "controller[].e",
            Positive,
            Number(DEFAULT_E),
            "`kind = \"proposed\"` only",
            "2.0",
        ),
    ),
    with_unit(
        "rad²/s²",
        f(
            "controller[].f",
            Positive,
            Number(DEFAULT_F),
            "`kind = \"proposed\"` only",
            "2.0",
        ),
    ),
    f(
        "controller[].disturbance_freq_rad_s",
        Positive,
        Number(DEFAULT_DISTURBANCE_FREQ_RAD_S),
        "`kind = \"proposed\"` only",
        "1.5",
    ),
    f(
        "controller[].epsilon_s",
        NonNegative,
        Number(DEFAULT_EPSILON_S),
        "`kind = \"proposed\"` only",
        "0.005",
    ),
    with_unit(
        "s (τ)",
        f(
            "controller[].prefilter",
            Any,
            Serde,
            "`kind = \"proposed\"` only; `\"auto\"`, `\"none\"` or τ > 0",
            "0.3",
        ),
    ),
    f(
        "controller[].torque_limit_nm",
        Positive,
        Text("none"),
        "",
        "5.0",
    ),
    f(
        "controller[].tr_s",
        Positive,
        Number(DEFAULT_TR_S),
        "`kind = \"baseline\"` only",
        "3.3",
    ),
    f(
        "controller[].k0",
        Positive,
        Text("`0.5/(Kv θ)`"),
        "`kind = \"baseline\"` only",
        "0.1",
    ),
    f(
        "controller[].td_s",
        Positive,
        Text("`θ/2`"),
        "`kind = \"baseline\"` only",
        "0.1",
    ),
    f(
        "controller[].n",
        Positive,
        Number(DEFAULT_N),
        "`kind = \"baseline\"` only",
        "10.0",
    ),
    f(
        "controller[].kp",
        Any,
        Serde,
        "`kind = \"pid\"`: proportional gain, ≥ 0",
        "2.0",
    ),
    f(
        "controller[].ki",
        Any,
        Serde,
        "`kind = \"pid\"`: integral gain, ≥ 0",
        "0.5",
    ),
    f(
        "controller[].kd",
        Any,
        Serde,
        "`kind = \"pid\"`: derivative gain, ≥ 0",
        "0.1",
    ),
    f(
        "controller[].tf_s",
        Any,
        Text("kd/(10 kp)"),
        "`kind = \"pid\"`: derivative filter time constant, ≥ 0",
        "0.02",
    ),
    f(
        "controller[].tt_s",
        Any,
        Text("√(Ti·Td), or Ti without kd"),
        "`kind = \"pid\"`: back-calculation time constant, > 0",
        "1.0",
    ),
    f(
        "controller[].b",
        Any,
        Serde,
        "a number (proposed: the pole `a`'s sibling is `a`; PID: proportional set-point weight, default 1) or, for `kind = \"state_space\"`, the vector B",
        "1.0",
    ),
    f(
        "controller[].c",
        Any,
        Serde,
        "PID: derivative set-point weight (default 0); state space: the vector C",
        "0.0",
    ),
    f(
        "controller[].d",
        Any,
        Text("0"),
        "`kind = \"state_space\"`: feed-through D",
        "0.0",
    ),
    f(
        "controller[].num",
        Any,
        Serde,
        "`kind = \"transfer_function\"`: numerator, highest power of s first (of z⁰, z⁻¹, … when `discrete`)",
        "[1.0, 0.5]",
    ),
    f(
        "controller[].den",
        Any,
        Serde,
        "`kind = \"transfer_function\"`: denominator, same convention",
        "[1.0, 0.0]",
    ),
    f(
        "controller[].prefilter_num",
        Any,
        Text("no prefilter"),
        "transfer function / state space: prefilter numerator on the reference",
        "[1.0]",
    ),
    f(
        "controller[].prefilter_den",
        Any,
        Text("no prefilter"),
        "transfer function / state space: prefilter denominator",
        "[1.0, 1.0]",
    ),
    f(
        "controller[].delay_s",
        Any,
        Text("0"),
        "transfer function / state space: delay in front of the controller, ≥ 0, whole samples of `sim.dt_s`",
        "0.0",
    ),
    f(
        "controller[].discrete",
        Any,
        Serde,
        "transfer function / state space: the coefficients are discrete-time at `sim.dt_s`",
        "false",
    ),
    f(
        "controller[].discretisation",
        Any,
        Text("zoh"),
        "continuous transfer function / state space: `zoh` or `tustin`",
        "\"zoh\"",
    ),
    f(
        "controller[].command",
        Any,
        Serde,
        "`kind = \"external\"`: the program and its arguments (needs `--allow-external`)",
        "[\"python3\", \"pi.py\"]",
    ),
    f(
        "controller[].timeout_s",
        Any,
        Text("1"),
        "`kind = \"external\"`: time to answer one sample, in (0, 4] s",
        "1.0",
    ),
    f(
        "controller[].tune.objective",
        Any,
        Text("settling"),
        "`settling`, `iae`, `disturbance_peak` or `disturbance_recovery`",
        "\"settling\"",
    ),
    f(
        "controller[].tune.vm_min",
        Any,
        Text("0.6"),
        "vector margin at least, in (0, 1)",
        "0.6",
    ),
    f(
        "controller[].tune.gm_min",
        Any,
        Text("2"),
        "gain margin at least, > 1",
        "2.5",
    ),
    f(
        "controller[].tune.pm_min_deg",
        Any,
        Text("40"),
        "phase margin at least (°), in (0, 180)",
        "45.0",
    ),
    f(
        "controller[].tune.dm_min_s",
        Any,
        Text("0"),
        "delay margin at least (s), ≥ 0",
        "0.0",
    ),
    f(
        "controller[].tune.robust_variation",
        Any,
        Text("0.2"),
        "test (23) for ±v on each plant parameter, in [0, 1)",
        "0.2",
    ),
    f(
        "controller[].tune.mismatch",
        Any,
        Text("0.25"),
        "test (23) for K and Td this much larger, ≥ 0",
        "0.25",
    ),
    f(
        "controller[].tune.seed",
        Any,
        Text("sim.seed"),
        "seed of the search",
        "1",
    ),
    f(
        "controller[].tune.max_evaluations",
        Any,
        Text("2000"),
        "design evaluations at most, ≥ 1",
        "600",
    ),
    f(
        "controller[].tune.pareto",
        Any,
        Text("none"),
        "also this many designs from the most robust to the fastest (report figure)",
        "3",
    ),
    f(
        "controller[].tune.bounds.a",
        Any,
        Text("[0.2, 5]"),
        "search range [lo, hi] of `a`",
        "[0.6, 2.0]",
    ),
    f(
        "controller[].tune.bounds.e",
        Any,
        Text("[0.5, 10]"),
        "search range of `e`",
        "[1.0, 4.0]",
    ),
    f(
        "controller[].tune.bounds.f",
        Any,
        Text("[0.5, 20]"),
        "search range of `f`",
        "[1.0, 6.0]",
    ),
    f(
        "controller[].tune.bounds.tau_s",
        Any,
        Text("the prefilter is kept"),
        "search range of the prefilter τ (s)",
        "[0.5, 5.0]",
    ),
    f(
        "arm.mode[].antiresonance_rad_s",
        Any,
        Serde,
        "transfer-function form (linear backend only): ω̃ > 0",
        "115.0",
    ),
    f(
        "arm.mode[].antiresonance_damping",
        Any,
        Serde,
        "transfer-function form: ζ̃ in (0, 1), or ≥ 1 for a real pair",
        "0.22",
    ),
    f(
        "arm.mode[].resonance_rad_s",
        Any,
        Serde,
        "transfer-function form: ω > ω̃, below the next mode's ω̃",
        "125.0",
    ),
    f(
        "arm.mode[].resonance_damping",
        Any,
        Serde,
        "transfer-function form: ζ in (0, 1), or ≥ 1 for a real pair",
        "0.06",
    ),
    // [[case]]
    f("case[].name", Any, Serde, "non-empty, unique", "\"step\""),
    f("case[].kind", Any, Serde, "", "\"sine_disturbance\""),
    with_unit(
        "rad/s (step) or N·m (disturbance)",
        f("case[].amplitude", Any, Serde, "finite", "1.0"),
    ),
    f(
        "case[].start_s",
        NonNegative,
        Serde,
        "< the case's duration",
        "1.0",
    ),
    f(
        "case[].freq_rad_s",
        Positive,
        Serde,
        "`kind = \"sine_disturbance\"` only (required there)",
        "1.5",
    ),
    f(
        "case[].duration_s",
        Positive,
        Text("`sim.duration_s`"),
        "> `sim.dt_s`",
        "20.0",
    ),
    // [[expect]]
    f(
        "expect[].controller",
        Any,
        Text("every controller"),
        "a `[[controller]]` name",
        "\"proposed\"",
    ),
    f(
        "expect[].case",
        Any,
        Text("every case"),
        "a `[[case]]` name",
        "\"step\"",
    ),
    f("expect[].stable", Any, Serde, "", "true"),
    f(
        "expect[].settling_time_max_s",
        Positive,
        Serde,
        "step cases",
        "7.7",
    ),
    with_unit(
        "%",
        f(
            "expect[].overshoot_max_pct",
            NonNegative,
            Serde,
            "step cases",
            "5.0",
        ),
    ),
    with_unit(
        "rad/s",
        f(
            "expect[].peak_max",
            Positive,
            Serde,
            "disturbance cases",
            "12.0",
        ),
    ),
    with_unit(
        "rad/s",
        f("expect[].residual_max", Positive, Serde, "", "0.001"),
    ),
    f(
        "expect[].residual_ratio_max",
        Positive,
        Serde,
        "with `relative_to`",
        "0.01",
    ),
    f(
        "expect[].relative_to",
        Any,
        Serde,
        "a `[[controller]]` name; with `residual_ratio_max`",
        "\"baseline\"",
    ),
    f(
        "expect[].faster_than",
        Any,
        Serde,
        "a `[[controller]]` name; step cases",
        "\"baseline\"",
    ),
];

/// The entry of `path`, if the table has one.
#[must_use]
pub fn find(path: &str) -> Option<&'static FieldRef> {
    FIELDS.iter().find(|f| f.path == path)
}
