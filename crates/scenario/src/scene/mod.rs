//! Scene files (`scenes/*.toml`): the serde format only. Checking ranges, cross-references and
//! the model-level conditions, and filling in every default, is [`crate::plan`]'s job; where a
//! field sits in the text is [`location`]'s.
//!
//! ```text
//! Scene::load(path) ─ read ─ Scene::parse(text, path) ─ toml → Scene (unknown fields refused)
//! any syntax or type error → SceneError::Invalid: "<file>:<line>:<col>: `<field>`: <message>"
//! ```
//!
//! Sections: `[sim]`, `[arm]` (physical form with `[[arm.segment]]` tables, or target form
//! with `gain`, `antiresonance_rad_s`, `resonance_rad_s`, `resonance_damping`, `segments = n`),
//! `[motor]`, `[delay]`, optional `[sensor]`, optional `[identification]` (default: use the
//! nominal model), one or more `[[controller]]`, one or more `[[case]]`, and optional
//! `[[expect]]` rules, each selecting a controller and/or case by name.
//!
//! Example (abridged; see `scenes/paper.toml`):
//! ```toml
//! [sim]
//! dt_s = 0.001
//! duration_s = 40.0
//! [arm]
//! gain = 20.0
//! antiresonance_rad_s = 115.0
//! resonance_rad_s = 125.0
//! resonance_damping = 0.06
//! [motor]
//! freq_rad_s = 95.0
//! damping = 0.15
//! [delay]
//! input_s = 0.1
//! output_s = 0.1
//! [[controller]]
//! kind = "proposed"
//! name = "proposed"
//! model = "nominal"
//! [[case]]
//! name = "step"
//! kind = "step"
//! ```

pub mod location;
mod log;
mod pair;
mod schema_with;
pub mod tune;

use std::path::{Path, PathBuf};

use schemars::JsonSchema;
use serde::Deserialize;

use location::toml_error;
pub use location::{FieldPath, Issue, PathStep};
pub use log::{LogCompression, SignalEncoding};

/// A scene file that could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read the scene file: {cause}", path.display())]
    Io {
        /// The scene file.
        path: PathBuf,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// The file is not a valid scene: one line with file:line:col, the field and the reason.
    #[error("{}:{line}:{column}: `{field}`: {message}", file.display())]
    Invalid {
        /// The scene file (as given for messages).
        file: PathBuf,
        /// 1-based line of the offending key or value.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
        /// Dotted path of the field (e.g. `controller[1].disturbance_freq_rad_s`).
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
}

/// Simulation back end: the plant crate's one enum (`"rapier"`, `"linear"`).
pub use flexarm_plant::Backend;

/// `[sim]`: time step, sub-steps, duration, seed and back end. The limits that protect the
/// machine are set on the command line of every command that plans a scene, never here:
/// `--max-samples` (closed-loop samples over every run, default 1e7; `max_samples` below
/// may only lower it) and `--max-rapier-cpu-s` (the estimated rapier CPU time, segments ×
/// sub-steps × samples of the experiment and the runs × 3 µs, default 3600 s).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sim {
    /// Control/sample period (s), > 0.
    pub dt_s: f64,
    /// Physics sub-steps per control step, ≥ 1 (default 4).
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Default duration of every case (s), > `dt_s`.
    pub duration_s: f64,
    /// Seed of every random source (default 0).
    #[serde(default)]
    pub seed: u64,
    /// `"rapier"` (default) or `"linear"`.
    #[serde(default)]
    #[schemars(schema_with = "crate::scene::schema_with::backend_schema")]
    pub backend: Backend,
    /// A lower work budget: closed-loop samples over every (controller, case) run, ≥ 1. A
    /// scene may only lower the command line's cap (`--max-samples`, default 1e7, about
    /// 1 GB of kept signals), never raise it; a value above the cap has no effect.
    pub max_samples: Option<u64>,
}

fn default_substeps() -> u32 {
    4
}

/// One `[[arm.segment]]` of the physical arm form (field names as in the plant crate).
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Mass (kg), > 0.
    pub mass_kg: f64,
    /// Length (m), > 0.
    pub length_m: f64,
    /// Centre of mass from the proximal joint (m), in `[0, length_m]` (default `length_m/2`).
    pub com_m: Option<f64>,
    /// Inertia about the centre of mass (kg·m²), > 0.
    pub inertia_kg_m2: f64,
    /// Stiffness of the proximal joint (N·m/rad), > 0.
    pub joint_stiffness_nm_per_rad: f64,
    /// Viscous damping of the proximal joint (N·m·s/rad), ≥ 0; not every joint 0 (each mode
    /// of the nominal model needs damping > 0: the design inverts its anti-resonances).
    pub joint_damping_nms_per_rad: f64,
}

/// `[arm.beam]`: a uniform flexible link from material data (Euler–Bernoulli beam), cut into
/// a bar chain by the plant crate (`flexarm_plant::beam`: masses at the bar centres, springs
/// `EI/a` and `2EI/a` at the clamp, a half bar at the tip carrying the payload, material
/// damping). Used alone: no other `[arm]` field.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BeamSpec {
    /// Length L (m), > 0.
    pub length_m: f64,
    /// Flexural rigidity EI (N·m²), > 0 (a strip of width b, thickness h: `E b h³/12`).
    pub flexural_rigidity_nm2: f64,
    /// Mass per length ρA (kg/m), > 0.
    pub mass_per_length_kg_m: f64,
    /// Number of rigid bars n of the chain (n − 1 equal bars and a half bar at the tip), ≥ 1
    /// (at most the backend's segment budget).
    pub segments: u32,
    /// Payload mass at the tip (kg), ≥ 0 (default 0).
    pub tip_mass_kg: Option<f64>,
    /// Payload rotary inertia at the tip (kg·m²), ≥ 0 (default 0); needs `tip_mass_kg`.
    pub tip_inertia_kg_m2: Option<f64>,
    /// Hub inertia (kg·m²), > 0.
    pub hub_inertia_kg_m2: f64,
    /// Hub axis to link root (m), ≥ 0 (default 0).
    pub hub_radius_m: Option<f64>,
    /// The link's first-resonance damping ratio ζ1, in (0, 1) (default 0.02, the shipped
    /// aluminium link's; 0 is refused as for `resonance_damping`), applied as
    /// stiffness-proportional damping: every mode has `ζ = ζ1 ω/ω1`.
    pub damping_ratio: Option<f64>,
}

/// `[arm]` as written: the fields of both forms; the plan tells which one is used and sizes the arm.
#[derive(Debug, Clone, PartialEq, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Arm {
    /// Physical form: hub inertia (kg·m²), > 0.
    pub hub_inertia_kg_m2: Option<f64>,
    /// Physical form: hub radius (m), ≥ 0 (default 0).
    pub hub_radius_m: Option<f64>,
    /// Physical form: hub viscous friction (N·m·s/rad), ≥ 0 (default 0).
    pub hub_friction_nms_per_rad: Option<f64>,
    /// Physical form: the segments, from the hub outwards (`[[arm.segment]]`).
    #[serde(default)]
    pub segment: Vec<SegmentSpec>,
    /// Target form: integrator gain K (rad/s² per N·m), > 0.
    pub gain: Option<f64>,
    /// Target form: first anti-resonance ω̃1 (rad/s), in `(0, resonance_rad_s)`.
    pub antiresonance_rad_s: Option<f64>,
    /// Target form: first resonance ω1 (rad/s).
    pub resonance_rad_s: Option<f64>,
    /// Target form: first resonance damping ζ1, in `(0, 1)` (0 is refused: the design inverts
    /// the model's anti-resonances, which an undamped arm leaves undamped).
    pub resonance_damping: Option<f64>,
    /// Target form: number of equal segments, ≥ 1 (default 1); with more than one, the higher
    /// modes exist in the plant but are not targeted.
    pub segments: Option<u32>,
    /// Target form: total length (m), > 0 (default 0.5; only the drawing depends on it).
    pub length_m: Option<f64>,
    /// Material form: `[arm.beam]` (alone in `[arm]`).
    pub beam: Option<BeamSpec>,
    /// Transfer-function form (linear backend only): the flexible modes of `R0` as given,
    /// `[[arm.mode]]` tables, with `gain` (the drive pair is `[motor]`, the delay `[delay]`).
    #[serde(default)]
    pub mode: Vec<ModeSpec>,
}

/// `[motor]`: the drive's pole pair (the paper's ω0, ζ0) and torque limit.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Motor {
    /// ω0 (rad/s), > 0.
    pub freq_rad_s: f64,
    /// ζ0, in (0, 1).
    pub damping: f64,
    /// Saturation of the commanded torque (N·m), > 0; none if absent.
    pub torque_limit_nm: Option<f64>,
}

/// `[delay]`: input (actuation) and output (measurement) delays; each a whole number of samples.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Delay {
    /// Input delay (s), ≥ 0.
    pub input_s: f64,
    /// Output delay (s), ≥ 0.
    pub output_s: f64,
}

impl Delay {
    /// Total delay Td (s).
    #[must_use]
    pub fn total_s(&self) -> f64 {
        self.input_s + self.output_s
    }
}

/// `[sensor]`: measurement noise and quantisation of the hub rate. The controller sees the
/// measured (noisy, quantised) rate; the run's metrics (settling, overshoot, rise, IAE, peak,
/// recovery, residual) and the `[[expect]]` limits are of the true hub rate (the same
/// delayed sample before the sensor), the measured output's are beside them (`run --json`:
/// `runs[].measured`; the run table's `measured` rows).
#[derive(Debug, Clone, PartialEq, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// White-noise standard deviation (rad/s), ≥ 0 (default 0).
    #[serde(default)]
    pub noise_std_rad_s: f64,
    /// Quantisation step (rad/s), > 0; none if absent.
    pub quantum_rad_s: Option<f64>,
}

/// How the model used by `model = "identified"` controllers is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum IdentMode {
    /// Run the multisine experiment on the plant and fit the model.
    Experiment,
    /// Skip the experiment; use the plant's nominal model (default).
    #[default]
    Nominal,
}

/// `[identification]`: the experiment (multisine) and fit.
#[derive(Debug, Clone, PartialEq, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Identification {
    /// `"experiment"` or `"nominal"` (default).
    #[serde(default)]
    pub mode: IdentMode,
    /// Excited band `[lo, hi]` (rad/s), `0 < lo < hi`.
    #[serde(default, deserialize_with = "pair::option_pair")]
    #[schemars(with = "Option<[f64; 2]>", transform = pair::no_null_default)]
    pub band_rad_s: Option<[f64; 2]>,
    /// Number of excited lines, ≥ 1: log-spaced over the band, a quarter each placed densely
    /// around the nominal drive pair and first mode when they lie inside the band; lines
    /// that round to the same harmonic of the period are one line (`check` counts the
    /// distinct ones against what `modes` needs).
    pub lines: Option<u32>,
    /// Number of periods, ≥ 3: `periods − 1` are measured after the transient (one period,
    /// or as many as the nominal arm's slowest pole needs to decay by 1e-12, at most 8), and
    /// the noise estimate needs two measured periods.
    pub periods: Option<u32>,
    /// Torque amplitude (N·m), > 0.
    pub amplitude_nm: Option<f64>,
    /// Number of flexible modes to fit, ≥ 0, or `"auto"` (the default): chosen from the
    /// measured response (see [`FitModes`]).
    #[serde(default)]
    #[schemars(schema_with = "crate::scene::schema_with::fit_modes_schema")]
    pub modes: FitModes,
    /// Seed of the phases and the noise (default: `sim.seed`).
    pub seed: Option<u64>,
}

/// `[identification] modes`: a number of flexible modes, or `"auto"` (the default): the
/// number of modes the excited band shows, chosen from the measured frequency response
/// (the smallest order whose fit reaches the noise floor, else the smallest BIC).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FitModes {
    /// Chosen from the data.
    #[default]
    Auto,
    /// Exactly this many.
    Count(u32),
}

impl<'de> Deserialize<'de> for FitModes {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de;
        struct V;
        impl de::Visitor<'_> for V {
            type Value = FitModes;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number of flexible modes (an integer ≥ 0) or \"auto\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<FitModes, E> {
                if v == "auto" {
                    Ok(FitModes::Auto)
                } else {
                    Err(E::invalid_value(de::Unexpected::Str(v), &self))
                }
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<FitModes, E> {
                u32::try_from(v)
                    .map(FitModes::Count)
                    .map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<FitModes, E> {
                u32::try_from(v)
                    .map(FitModes::Count)
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(v), &self))
            }
        }
        d.deserialize_any(V)
    }
}

/// Controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's Smith-predictor design.
    Proposed,
    /// The reconstructed Mataušek–Micić baseline.
    Baseline,
    /// A PID in the Åström–Hägglund form (`kp`, `ki`, `kd`, `tf_s`, `b`, `c`, `tt_s`).
    Pid,
    /// A transfer function `num`/`den` (continuous, or `discrete = true` in `z⁻¹`).
    TransferFunction,
    /// A state space `a`, `b`, `c`, `d` (continuous, or `discrete = true`).
    StateSpace,
    /// A program started by flexarm (`command`), one line per sample over a pipe; needs
    /// `--allow-external`.
    External,
}

/// A number, a vector or a matrix: `a`, `b` and `c` are numbers for the proposed design
/// and the PID, matrices (`a = [[…], …]`, `b`, `c` vectors) for a state space.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(untagged)]
pub enum Numbers {
    /// One number.
    Scalar(f64),
    /// A vector.
    Vector(Vec<f64>),
    /// A matrix, row by row.
    Matrix(Vec<Vec<f64>>),
}

impl Numbers {
    /// The number, when it is one.
    #[must_use]
    pub fn scalar(&self) -> Option<f64> {
        match self {
            Self::Scalar(v) => Some(*v),
            _ => None,
        }
    }
}

/// How a continuous `transfer_function` or `state_space` controller is discretised.
pub use flexarm_control::realtime::Discretisation;

/// Which model a controller is designed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ModelSource {
    /// The identified model (needs `[identification] mode = "experiment"`).
    Identified,
    /// The plant's nominal model (default).
    #[default]
    Nominal,
    /// Explicit values: `gain_hat`, `delay_hat_s` and optionally `motor_*`, `flexible_modes`.
    Explicit,
}

/// The prefilter `H(s)` of the proposed design: the control crate's own type, written in a
/// scene as `"auto"` (default), `"none"` or a time constant τ (s, a number).
pub use flexarm_control::design::Prefilter;

/// One flexible mode of an explicit model.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ModeSpec {
    /// ω̃ (rad/s).
    pub antiresonance_rad_s: f64,
    /// ζ̃.
    pub antiresonance_damping: f64,
    /// ω (rad/s).
    pub resonance_rad_s: f64,
    /// ζ.
    pub resonance_damping: f64,
}

/// One `[[controller]]`: kind, name, model source, overrides and tuning.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// `"proposed"`, `"baseline"`, `"pid"`, `"transfer_function"`, `"state_space"` or
    /// `"external"`.
    pub kind: ControllerKind,
    /// Unique name (used by `[[expect]]` and in logs).
    pub name: String,
    /// `"identified"`, `"nominal"` (default) or `"explicit"`.
    #[serde(default)]
    pub model: ModelSource,
    /// Override of the model gain K̂, > 0 (required for `model = "explicit"`).
    pub gain_hat: Option<f64>,
    /// Override of the model delay T̂d (s), ≥ 0, and > 0 for the proposed and baseline designs
    /// (required for `model = "explicit"`).
    pub delay_hat_s: Option<f64>,
    /// Design with `R̂ = 1` (ignore motor pair and flexible modes; default false).
    #[serde(default)]
    pub ignore_flexible_modes: bool,
    /// Explicit model: ω0 (rad/s), > 0 (default: the nominal model's, `motor.freq_rad_s`).
    pub motor_freq_rad_s: Option<f64>,
    /// Explicit model: ζ0, in (0, 1) (default: the nominal model's, `motor.damping`).
    pub motor_damping: Option<f64>,
    /// Explicit model: the flexible modes.
    pub flexible_modes: Option<Vec<ModeSpec>>,
    /// Proposed: pole `a` > 0 (default 1). State space: the matrix `A` (rows).
    pub a: Option<Numbers>,
    /// Proposed: `e` > 0 of `s² + e s + f` (default 2).
    pub e: Option<f64>,
    /// Proposed: `f` > 0 (default 2).
    pub f: Option<f64>,
    /// Proposed: rejected disturbance frequency ωd (rad/s), > 0 (default 1.5).
    pub disturbance_freq_rad_s: Option<f64>,
    /// Proposed: ε of `1/(1 + ε s)²` in `R̂ε⁻¹` (s), ≥ 0.
    pub epsilon_s: Option<f64>,
    /// Proposed: `"auto"` (default), `"none"` or τ (s) > 0.
    #[serde(default)]
    #[schemars(schema_with = "crate::scene::schema_with::prefilter_schema")]
    pub prefilter: Prefilter,
    /// Torque limit applied by the controller (N·m), > 0.
    pub torque_limit_nm: Option<f64>,
    /// Proposed: tune `a`, `e`, `f` (and τ) before the run (`tune = { objective = "settling",
    /// vm_min = 0.6, … }`, the fields of `flexarm tune`'s flags).
    pub tune: Option<tune::TuneScene>,
    /// Baseline: set-point time constant Tr (s), > 0 (default 3.3).
    pub tr_s: Option<f64>,
    /// Baseline: disturbance-loop gain K0, > 0 (default `0.5/(Kv θ)`).
    pub k0: Option<f64>,
    /// Baseline: derivative time (s), > 0 (default `θ/2`).
    pub td_s: Option<f64>,
    /// Baseline: derivative filter ratio N, > 0 (default 10).
    pub n: Option<f64>,
    /// PID: proportional gain, ≥ 0.
    pub kp: Option<f64>,
    /// PID: integral gain, ≥ 0.
    pub ki: Option<f64>,
    /// PID: derivative gain, ≥ 0.
    pub kd: Option<f64>,
    /// PID: derivative filter time constant (s), ≥ 0 (default `kd/(10 kp)`, 0 without kp).
    pub tf_s: Option<f64>,
    /// PID: proportional set-point weight (default 1). State space: the vector `B`.
    pub b: Option<Numbers>,
    /// PID: derivative set-point weight (default 0). State space: the vector `C`.
    pub c: Option<Numbers>,
    /// State space: the feed-through `D` (default 0).
    pub d: Option<f64>,
    /// PID: back-calculation time constant (s), > 0 (default √(Ti·Td), or Ti without kd).
    pub tt_s: Option<f64>,
    /// Transfer function: numerator, highest power first (of `s`; of `z⁰, z⁻¹, …` when
    /// `discrete`, i.e. ascending powers of `z⁻¹`).
    pub num: Option<Vec<f64>>,
    /// Transfer function: denominator, same convention as `num`.
    pub den: Option<Vec<f64>>,
    /// Transfer function / state space: prefilter numerator on the reference (same form).
    pub prefilter_num: Option<Vec<f64>>,
    /// Transfer function / state space: prefilter denominator.
    pub prefilter_den: Option<Vec<f64>>,
    /// Transfer function / state space: delay in front of the controller (s), ≥ 0, a whole
    /// number of samples.
    pub delay_s: Option<f64>,
    /// Transfer function / state space: the coefficients are discrete-time, at `sim.dt_s`.
    #[serde(default)]
    pub discrete: bool,
    /// Continuous transfer function / state space: `"zoh"` (default) or `"tustin"`.
    #[serde(default)]
    #[schemars(schema_with = "crate::scene::schema_with::discretisation_schema")]
    pub discretisation: Option<Discretisation>,
    /// External: the program and its arguments, run in the scene file's folder.
    pub command: Option<Vec<String>>,
    /// External: time the program has to answer one sample (s), in (0, 4] (default 1).
    pub timeout_s: Option<f64>,
}

/// Test-case kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum CaseKind {
    /// Reference step of `amplitude` (rad/s) at `start_s`.
    Step,
    /// Constant input (torque) disturbance of `amplitude` (N·m) from `start_s`.
    ConstantDisturbance,
    /// Input disturbance `amplitude · sin(freq_rad_s (t − start_s))` from `start_s`.
    SineDisturbance,
}

/// One `[[case]]`.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Unique name.
    pub name: String,
    /// `"step"`, `"constant_disturbance"` or `"sine_disturbance"`.
    pub kind: CaseKind,
    /// Amplitude (rad/s for a step, N·m for a disturbance; default 1).
    #[serde(default = "one")]
    pub amplitude: f64,
    /// Start time (s), ≥ 0 (default 0).
    #[serde(default)]
    pub start_s: f64,
    /// Sine frequency (rad/s), > 0 (sine disturbance only).
    pub freq_rad_s: Option<f64>,
    /// Duration (s), default `sim.duration_s`.
    pub duration_s: Option<f64>,
}

fn one() -> f64 {
    1.0
}

/// One `[[expect]]` rule: limits for the runs it selects (every controller and/or case when
/// the selector is absent). The limits judge the metrics of the true hub rate (before the
/// sensor's noise and quantisation, see `[sensor]`), not those of the measured output.
#[derive(Debug, Clone, PartialEq, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Select this controller (by name); all when absent.
    pub controller: Option<String>,
    /// Select this case (by name); all when absent.
    pub case: Option<String>,
    /// The run must be stable (true) or must diverge (false).
    pub stable: Option<bool>,
    /// 2 % settling time at most (s), > 0.
    pub settling_time_max_s: Option<f64>,
    /// Overshoot at most (%), ≥ 0.
    pub overshoot_max_pct: Option<f64>,
    /// Peak deviation under a disturbance at most, > 0.
    pub peak_max: Option<f64>,
    /// Residual amplitude over the last window at most, > 0.
    pub residual_max: Option<f64>,
    /// Residual at most this fraction of `relative_to`'s residual in the same case, > 0.
    pub residual_ratio_max: Option<f64>,
    /// The controller that `residual_ratio_max` compares with.
    pub relative_to: Option<String>,
    /// Settles faster than this controller in the same case.
    pub faster_than: Option<String>,
}

/// A scene file, parsed and validated.
#[derive(Debug, Clone, PartialEq, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Optional description.
    pub description: Option<String>,
    /// `[sim]`.
    pub sim: Sim,
    /// `[arm]`.
    pub arm: Arm,
    /// `[motor]`.
    pub motor: Motor,
    /// `[delay]`.
    pub delay: Delay,
    /// `[sensor]` (default: no noise).
    #[serde(default)]
    pub sensor: Sensor,
    /// `[identification]` (default: `mode = "nominal"`).
    #[serde(default)]
    pub identification: Identification,
    /// `[[controller]]`, at least one.
    #[serde(default)]
    pub controller: Vec<Controller>,
    /// `[[case]]`, at least one.
    #[serde(default)]
    pub case: Vec<Case>,
    /// `[[expect]]` rules.
    #[serde(default)]
    pub expect: Vec<Expect>,
    /// `[log]` (default: loop signals at 200 Hz, poses at 50 Hz, JSON).
    #[serde(default)]
    pub log: LogSection,
}

/// `[log]`: what the MCAP log records.
#[derive(Debug, Clone, PartialEq, Deserialize, Default, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LogSection {
    /// Loop-signal rate (Hz), in (0, 1/dt_s] (default 200).
    pub signal_rate_hz: Option<f64>,
    /// Arm-pose rate (Hz), in (0, 1/dt_s] (default 50).
    pub pose_rate_hz: Option<f64>,
    /// Encoding of the loop signals, identification samples and arm poses: `protobuf`
    /// (default) or `json`.
    pub encoding: Option<SignalEncoding>,
    /// Compression of the log's chunks: `none` (default) or `zstd`.
    pub compression: Option<LogCompression>,
}

impl Scene {
    /// Reads and parses a scene file (the format only; [`crate::plan::ScenePlan`] checks it).
    ///
    /// # Errors
    /// [`SceneError::Io`] if it cannot be read, [`SceneError::Invalid`] (file:line:col) if it
    /// is not valid TOML of the scene format.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = read_scene_text(path)?;
        Self::parse(&text, path)
    }

    /// Parses scene text; `path` is used in messages only.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] with the file, line and column of the offending key or value.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        toml::from_str(text).map_err(|e| toml_error(&e, text, path))
    }
}

/// Largest scene file read (bytes): a scene is a page of text, not a data file (one limit
/// of the plan's work budget, `plan::budget`, kept where the file is read).
pub const MAX_SCENE_BYTES: u64 = 1 << 20;

/// Opens `path` for reading without blocking on a FIFO, and refuses anything but a regular
/// file (naming its type and the limit, `limit` bytes).
fn open_regular(path: &Path, limit: u64) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt as _;
        // Without it, opening a FIFO waits for a writer; on a regular file it changes nothing.
        options.custom_flags(rustix::fs::OFlags::NONBLOCK.bits() as i32);
    }
    let file = options.open(path)?;
    let kind = file.metadata()?.file_type();
    if kind.is_file() {
        return Ok(file);
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!(
            "not a regular file ({}); a scene file is a regular file no larger than {limit} \
             bytes",
            file_kind(&kind)
        ),
    ))
}

/// The name of a file type in messages (`a FIFO`, `a directory`, …).
pub(crate) fn file_kind(kind: &std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
        if kind.is_char_device() {
            return "a character device";
        }
        if kind.is_block_device() {
            return "a block device";
        }
    }
    if kind.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// Reads a scene file as UTF-8 text.
///
/// Only a regular file is read: a FIFO, socket or device is refused before any read (a FIFO
/// is opened without waiting for a writer, which would block forever and deaf to signals;
/// an endless device such as `/dev/zero` would only end at the size limit). At most
/// [`MAX_SCENE_BYTES`] are read: a larger file is refused, as is text
/// that is not UTF-8 (with the byte offset).
///
/// # Errors
/// [`SceneError::Io`] naming the file.
pub fn read_scene_text(path: &Path) -> Result<String, SceneError> {
    use std::io::Read as _;
    let limit = MAX_SCENE_BYTES;
    let io = |cause| SceneError::Io {
        path: path.to_path_buf(),
        cause,
    };
    let file = open_regular(path, limit).map_err(io)?;
    let mut bytes = Vec::new();
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("larger than {limit} bytes; a scene file is a page of TOML"),
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        ))
    })
}
