//! The scene-wide sections: `[sim]`, `[arm]` (its three forms and `[arm.beam]`), `[log]`, `[motor]`,
//! `[delay]`, `[sensor]`, `[identification]`.

use crate::plan::budget::{
    DEFAULT_MAX_SAMPLES, MAX_EXCITATION_NM, MAX_FIT_MODES, MAX_LINES, MAX_SEGMENTS, MAX_SUBSTEPS,
};
use crate::plan::{
    DEFAULT_BEAM_DAMPING_RATIO, DEFAULT_POSE_RATE_HZ, DEFAULT_SIGNAL_RATE_HZ,
    DEFAULT_TARGET_LENGTH_M, MIN_PERIODS,
};
use crate::schema::fields::FieldDefault::{Number, Serde, Text};
use crate::schema::fields::Range::{
    Any, AtLeast, Between, NonNegative, OpenUnit, Positive, PositiveAtMost, PositiveItems,
};
use crate::schema::fields::{FieldRef, f, with_unit};

/// The top-level description and every field of the scene-wide sections, in section order.
pub(super) const SCENE: &[FieldRef] = &[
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
        "closed-loop samples over all runs; only lowers `--max-samples`",
        "2000000",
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
        "not every joint 0: each nominal mode needs damping > 0",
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
        OpenUnit,
        Serde,
        "target form (required there); 0 is refused (the design inverts the anti-resonances)",
        "0.06",
    ),
    f(
        "arm.segments",
        Between(1.0, MAX_SEGMENTS as f64),
        Number(1.0),
        "target form; at most 32 on the rapier backend",
        "4",
    ),
    f(
        "arm.length_m",
        Positive,
        Number(DEFAULT_TARGET_LENGTH_M),
        "target form",
        "0.5",
    ),
    // [arm], transfer-function form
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
        OpenUnit,
        Number(DEFAULT_BEAM_DAMPING_RATIO),
        "the link's first-resonance damping, stiffness-proportional: every mode has ζ = ζ1·ω/ω1",
        "0.02",
    ),
    // [log]
    with_unit(
        "Hz",
        f(
            "log.signal_rate_hz",
            Positive,
            Number(DEFAULT_SIGNAL_RATE_HZ),
            "at most the sample rate 1/`sim.dt_s`",
            "200.0",
        ),
    ),
    with_unit(
        "Hz",
        f(
            "log.pose_rate_hz",
            Positive,
            Number(DEFAULT_POSE_RATE_HZ),
            "at most the sample rate 1/`sim.dt_s`",
            "50.0",
        ),
    ),
    f(
        "log.encoding",
        Any,
        Text("protobuf"),
        "`protobuf` or `json` (loop signals, identification samples, arm poses)",
        "\"protobuf\"",
    ),
    f(
        "log.compression",
        Any,
        Text("none"),
        "`none` or `zstd` (the log's chunks)",
        "\"none\"",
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
        "a whole number of samples of `sim.dt_s`, at most 1e6 samples; `input_s + output_s` \
         > 0 for a proposed or baseline controller without `delay_hat_s`",
        "0.1",
    ),
    f(
        "delay.output_s",
        NonNegative,
        Serde,
        "a whole number of samples of `sim.dt_s`, at most 1e6 samples; `input_s + output_s` \
         > 0 for a proposed or baseline controller without `delay_hat_s`",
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
        "experiment (required there); the distinct excited lines (lines on one harmonic of \
         the period count once) ≥ 4·`modes` + 4, ≥ 4 for `modes = \"auto\"`",
        "400",
    ),
    f(
        "identification.periods",
        AtLeast(MIN_PERIODS as f64),
        Serde,
        "experiment (required there); one period is dropped as transient and the noise \
         estimate needs two measured ones; the record is at most 1e7 samples",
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
];
