//! Scene files (`scenes/*.toml`): the serde format and its validation, with errors that name
//! the file, line and column, the field and the allowed values.
//!
//! ```text
//! Scene::load(path) ─ read ─ Scene::parse(text, path) ─ toml → Scene (unknown fields refused)
//!                                                     └ validate() ranges, cross-references
//! any error → SceneError::Invalid: "<file>:<line>:<col>: `<field>`: <what is allowed>"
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

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde::de::{self, Visitor};

/// A scene file that could not be read, parsed or validated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("{}: cannot read the scene file: {source}", path.display())]
    Io {
        /// The scene file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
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

/// Simulation back end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Backend {
    /// The rapier3d multibody arm (default).
    #[default]
    Rapier,
    /// The exact discretised linear model.
    Linear,
}

/// `[sim]`: time step, sub-steps, duration, seed and back end.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
    pub backend: Backend,
}

fn default_substeps() -> u32 {
    4
}

/// One `[[arm.segment]]` of the physical arm form (field names as in the plant crate).
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
    /// Viscous damping of the proximal joint (N·m·s/rad), ≥ 0.
    pub joint_damping_nms_per_rad: f64,
}

/// `[arm]` as written: the fields of both forms; [`Arm::form`] tells which one is used.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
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
    /// Target form: first resonance damping ζ1, in `[0, 1)`.
    pub resonance_damping: Option<f64>,
    /// Target form: number of equal segments, ≥ 1 (default 1); with more than one, the higher
    /// modes exist in the plant but are not targeted.
    pub segments: Option<u32>,
    /// Target form: total length (m), > 0 (default 0.5; only the drawing depends on it).
    pub length_m: Option<f64>,
}

/// The physical arm form, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct PhysicalArm {
    /// Hub inertia (kg·m²).
    pub hub_inertia_kg_m2: f64,
    /// Hub radius (m).
    pub hub_radius_m: f64,
    /// Hub viscous friction (N·m·s/rad).
    pub hub_friction_nms_per_rad: f64,
    /// Segments with `com_m` filled in.
    pub segments: Vec<SegmentSpec>,
}

/// The target arm form, checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetArm {
    /// K (rad/s² per N·m).
    pub gain: f64,
    /// ω̃1 (rad/s).
    pub antiresonance_rad_s: f64,
    /// ω1 (rad/s).
    pub resonance_rad_s: f64,
    /// ζ1.
    pub resonance_damping: f64,
    /// Number of segments.
    pub segments: u32,
    /// Total length (m).
    pub length_m: f64,
}

/// Which form `[arm]` uses.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmForm {
    /// Hub and segments given physically.
    Physical(PhysicalArm),
    /// Targets K, ω̃1, ω1, ζ1 and a segment count.
    Target(TargetArm),
}

const PHYSICAL_FIELDS: &str =
    "hub_inertia_kg_m2, hub_radius_m, hub_friction_nms_per_rad, [[arm.segment]]";
const TARGET_FIELDS: &str =
    "gain, antiresonance_rad_s, resonance_rad_s, resonance_damping, segments, length_m";

impl Arm {
    /// The form in use, with defaults filled in and ranges checked.
    ///
    /// # Errors
    /// An [`Issue`] naming the field: both forms mixed, neither given, a missing field, a value
    /// out of range.
    pub fn form(&self) -> Result<ArmForm, Issue> {
        let physical = self.hub_inertia_kg_m2.is_some()
            || self.hub_radius_m.is_some()
            || self.hub_friction_nms_per_rad.is_some()
            || !self.segment.is_empty();
        let target = self.gain.is_some()
            || self.antiresonance_rad_s.is_some()
            || self.resonance_rad_s.is_some()
            || self.resonance_damping.is_some()
            || self.segments.is_some()
            || self.length_m.is_some();
        let p = |f: &str| Path1::key("arm").then(f);
        match (physical, target) {
            (true, true) => {
                let field = [
                    ("gain", self.gain.is_some()),
                    ("antiresonance_rad_s", self.antiresonance_rad_s.is_some()),
                    ("resonance_rad_s", self.resonance_rad_s.is_some()),
                    ("resonance_damping", self.resonance_damping.is_some()),
                    ("segments", self.segments.is_some()),
                    ("length_m", self.length_m.is_some()),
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
                Path1::key("arm"),
                format!(
                    "give either the physical form ({PHYSICAL_FIELDS}) or the target form ({TARGET_FIELDS})"
                ),
            )),
            (true, false) => {
                let hub = required(self.hub_inertia_kg_m2, p("hub_inertia_kg_m2"))?;
                positive(hub, p("hub_inertia_kg_m2"))?;
                let radius = self.hub_radius_m.unwrap_or(0.0);
                non_negative(radius, p("hub_radius_m"))?;
                let friction = self.hub_friction_nms_per_rad.unwrap_or(0.0);
                non_negative(friction, p("hub_friction_nms_per_rad"))?;
                if self.segment.is_empty() {
                    return Err(Issue::new(
                        p("segment"),
                        "the physical form needs at least one [[arm.segment]]",
                    ));
                }
                let mut segments = Vec::with_capacity(self.segment.len());
                for (i, s) in self.segment.iter().enumerate() {
                    let q = |f: &str| Path1::key("arm").then("segment").index(i).then(f);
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
                    segments.push(SegmentSpec {
                        com_m: Some(com),
                        ..s.clone()
                    });
                }
                Ok(ArmForm::Physical(PhysicalArm {
                    hub_inertia_kg_m2: hub,
                    hub_radius_m: radius,
                    hub_friction_nms_per_rad: friction,
                    segments,
                }))
            }
            (false, true) => {
                let gain = required(self.gain, p("gain"))?;
                positive(gain, p("gain"))?;
                let anti = required(self.antiresonance_rad_s, p("antiresonance_rad_s"))?;
                positive(anti, p("antiresonance_rad_s"))?;
                let res = required(self.resonance_rad_s, p("resonance_rad_s"))?;
                if !(res.is_finite() && res > anti) {
                    return Err(Issue::new(
                        p("resonance_rad_s"),
                        format!("is {res}; must be > antiresonance_rad_s = {anti}"),
                    ));
                }
                let zeta = required(self.resonance_damping, p("resonance_damping"))?;
                if !(zeta.is_finite() && (0.0..1.0).contains(&zeta)) {
                    return Err(Issue::new(
                        p("resonance_damping"),
                        format!("is {zeta}; must be in [0, 1)"),
                    ));
                }
                let segments = self.segments.unwrap_or(1);
                if segments < 1 {
                    return Err(Issue::new(p("segments"), "is 0; must be ≥ 1"));
                }
                let length_m = self.length_m.unwrap_or(0.5);
                positive(length_m, p("length_m"))?;
                Ok(ArmForm::Target(TargetArm {
                    gain,
                    antiresonance_rad_s: anti,
                    resonance_rad_s: res,
                    resonance_damping: zeta,
                    segments,
                    length_m,
                }))
            }
        }
    }
}

/// `[motor]`: the drive's pole pair (the paper's ω0, ζ0) and torque limit.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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

/// `[sensor]`: measurement noise and quantisation of the hub rate.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// White-noise standard deviation (rad/s), ≥ 0 (default 0).
    #[serde(default)]
    pub noise_std_rad_s: f64,
    /// Quantisation step (rad/s), > 0; none if absent.
    pub quantum_rad_s: Option<f64>,
}

/// How the model used by `model = "identified"` controllers is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum IdentMode {
    /// Run the multisine experiment on the plant and fit the model.
    Experiment,
    /// Skip the experiment; use the plant's nominal model (default).
    #[default]
    Nominal,
}

/// `[identification]`: the experiment (multisine) and fit.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Identification {
    /// `"experiment"` or `"nominal"` (default).
    #[serde(default)]
    pub mode: IdentMode,
    /// Excited band `[lo, hi]` (rad/s), `0 < lo < hi`.
    pub band_rad_s: Option<[f64; 2]>,
    /// Number of excited lines, ≥ 1.
    pub lines: Option<u32>,
    /// Number of periods, ≥ 2 (the first is dropped).
    pub periods: Option<u32>,
    /// Torque amplitude (N·m), > 0.
    pub amplitude_nm: Option<f64>,
    /// Number of flexible modes to fit, ≥ 0.
    pub modes: Option<u32>,
    /// Seed of the phases and the noise (default: `sim.seed`).
    pub seed: Option<u64>,
}

/// Controller kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// The paper's Smith-predictor design.
    Proposed,
    /// The reconstructed Mataušek–Micić baseline.
    Baseline,
}

/// Which model a controller is designed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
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

/// The prefilter `H(s)` of the proposed design.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Prefilter {
    /// `H = 1/(1 + τ s)` with τ cancelling the fastest real zero of `T0` (default).
    #[default]
    Auto,
    /// `H = 1`.
    None,
    /// `H = 1/(1 + τ s)` with this τ (s).
    TauS(f64),
}

impl<'de> Deserialize<'de> for Prefilter {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Prefilter;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"auto\", \"none\" or a time constant tau_s > 0 (a number)")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Prefilter, E> {
                match v {
                    "auto" => Ok(Prefilter::Auto),
                    "none" => Ok(Prefilter::None),
                    _ => Err(E::invalid_value(de::Unexpected::Str(v), &self)),
                }
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Prefilter, E> {
                Ok(Prefilter::TauS(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Prefilter, E> {
                Ok(Prefilter::TauS(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Prefilter, E> {
                Ok(Prefilter::TauS(v as f64))
            }
        }
        d.deserialize_any(V)
    }
}

/// One flexible mode of an explicit model.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    /// `"proposed"` or `"baseline"`.
    pub kind: ControllerKind,
    /// Unique name (used by `[[expect]]` and in logs).
    pub name: String,
    /// `"identified"`, `"nominal"` (default) or `"explicit"`.
    #[serde(default)]
    pub model: ModelSource,
    /// Override of the model gain K̂, > 0 (required for `model = "explicit"`).
    pub gain_hat: Option<f64>,
    /// Override of the model delay T̂d (s), ≥ 0 (required for `model = "explicit"`).
    pub delay_hat_s: Option<f64>,
    /// Design with `R̂ = 1` (ignore motor pair and flexible modes; default false).
    #[serde(default)]
    pub ignore_flexible_modes: bool,
    /// Explicit model: ω0 (rad/s), > 0.
    pub motor_freq_rad_s: Option<f64>,
    /// Explicit model: ζ0, in (0, 1).
    pub motor_damping: Option<f64>,
    /// Explicit model: the flexible modes.
    pub flexible_modes: Option<Vec<ModeSpec>>,
    /// Proposed: pole `a` > 0 (default 1).
    pub a: Option<f64>,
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
    pub prefilter: Prefilter,
    /// Torque limit applied by the controller (N·m), > 0.
    pub torque_limit_nm: Option<f64>,
    /// Baseline: set-point time constant Tr (s), > 0 (default 3.3).
    pub tr_s: Option<f64>,
    /// Baseline: disturbance-loop gain K0, > 0 (default `0.5/(Kv θ)`).
    pub k0: Option<f64>,
    /// Baseline: derivative time (s), > 0 (default `θ/2`).
    pub td_s: Option<f64>,
    /// Baseline: derivative filter ratio N, > 0 (default 10).
    pub n: Option<f64>,
}

/// Test-case kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
/// the selector is absent).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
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
#[derive(Debug, Clone, PartialEq, Deserialize)]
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
}

impl Scene {
    /// Reads, parses and validates a scene file.
    ///
    /// # Errors
    /// [`SceneError::Io`] if it cannot be read, [`SceneError::Invalid`] (file:line:col) if it
    /// is not a valid scene.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scene text; `path` is used in messages only.
    ///
    /// # Errors
    /// [`SceneError::Invalid`] with the file, line and column of the offending key or value.
    pub fn parse(text: &str, path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let scene: Scene = toml::from_str(text).map_err(|e| toml_error(&e, text, path))?;
        scene.validate().map_err(|issue| issue.locate(text, path))?;
        Ok(scene)
    }

    /// Checks ranges and cross-references (see each field's documentation).
    ///
    /// # Errors
    /// The first [`Issue`] found, naming the field.
    pub fn validate(&self) -> Result<(), Issue> {
        let s = &self.sim;
        let sim = |f: &str| Path1::key("sim").then(f);
        positive(s.dt_s, sim("dt_s"))?;
        if s.substeps < 1 {
            return Err(Issue::new(sim("substeps"), "is 0; must be ≥ 1"));
        }
        if !(s.duration_s.is_finite() && s.duration_s > s.dt_s) {
            return Err(Issue::new(
                sim("duration_s"),
                format!("is {}; must be > dt_s = {}", s.duration_s, s.dt_s),
            ));
        }
        self.arm.form()?;
        let m = |f: &str| Path1::key("motor").then(f);
        positive(self.motor.freq_rad_s, m("freq_rad_s"))?;
        open_unit(self.motor.damping, m("damping"))?;
        opt(self.motor.torque_limit_nm, m("torque_limit_nm"), positive)?;
        for (field, value) in [
            ("input_s", self.delay.input_s),
            ("output_s", self.delay.output_s),
        ] {
            whole_samples(value, s.dt_s, Path1::key("delay").then(field))?;
        }
        let se = |f: &str| Path1::key("sensor").then(f);
        non_negative(self.sensor.noise_std_rad_s, se("noise_std_rad_s"))?;
        opt(self.sensor.quantum_rad_s, se("quantum_rad_s"), positive)?;
        self.validate_identification()?;
        self.validate_controllers()?;
        self.validate_cases()?;
        self.validate_expectations()
    }

    fn validate_identification(&self) -> Result<(), Issue> {
        let id = &self.identification;
        let p = |f: &str| Path1::key("identification").then(f);
        if id.mode == IdentMode::Experiment {
            let band = required(id.band_rad_s, p("band_rad_s"))?;
            if !(band[0].is_finite() && band[1].is_finite() && 0.0 < band[0] && band[0] < band[1]) {
                return Err(Issue::new(
                    p("band_rad_s"),
                    format!(
                        "is [{}, {}]; must be [lo, hi] with 0 < lo < hi",
                        band[0], band[1]
                    ),
                ));
            }
            let nyquist = std::f64::consts::PI / self.sim.dt_s;
            if band[1] >= nyquist {
                return Err(Issue::new(
                    p("band_rad_s"),
                    format!(
                        "upper edge {} must be below the Nyquist frequency π/dt_s = {nyquist:.1} rad/s",
                        band[1]
                    ),
                ));
            }
            if required(id.lines, p("lines"))? < 1 {
                return Err(Issue::new(p("lines"), "is 0; must be ≥ 1"));
            }
            if required(id.periods, p("periods"))? < 2 {
                return Err(Issue::new(
                    p("periods"),
                    "must be ≥ 2 (the first period is dropped as transient)",
                ));
            }
            positive(
                required(id.amplitude_nm, p("amplitude_nm"))?,
                p("amplitude_nm"),
            )?;
            required(id.modes, p("modes"))?;
        }
        Ok(())
    }

    fn validate_controllers(&self) -> Result<(), Issue> {
        if self.controller.is_empty() {
            return Err(Issue::new(
                Path1::key("controller"),
                "at least one [[controller]] is required",
            ));
        }
        for (i, c) in self.controller.iter().enumerate() {
            let p = |f: &str| Path1::key("controller").index(i).then(f);
            if c.name.trim().is_empty() {
                return Err(Issue::new(p("name"), "must not be empty"));
            }
            if self.controller[..i].iter().any(|o| o.name == c.name) {
                return Err(Issue::new(
                    p("name"),
                    format!(
                        "`{}` is used by an earlier controller; names must be unique",
                        c.name
                    ),
                ));
            }
            match c.model {
                ModelSource::Identified if self.identification.mode != IdentMode::Experiment => {
                    return Err(Issue::new(
                        p("model"),
                        "\"identified\" needs [identification] mode = \"experiment\"; use \"nominal\" or \"explicit\" otherwise",
                    ));
                }
                ModelSource::Explicit => {
                    required(c.gain_hat, p("gain_hat"))?;
                    required(c.delay_hat_s, p("delay_hat_s"))?;
                    if !c.ignore_flexible_modes {
                        required(c.motor_freq_rad_s, p("motor_freq_rad_s"))?;
                        required(c.motor_damping, p("motor_damping"))?;
                    }
                }
                _ => {
                    for (field, set) in [
                        ("motor_freq_rad_s", c.motor_freq_rad_s.is_some()),
                        ("motor_damping", c.motor_damping.is_some()),
                        ("flexible_modes", c.flexible_modes.is_some()),
                    ] {
                        if set {
                            return Err(Issue::new(
                                p(field),
                                "applies to model = \"explicit\" only",
                            ));
                        }
                    }
                }
            }
            opt(c.gain_hat, p("gain_hat"), positive)?;
            opt(c.delay_hat_s, p("delay_hat_s"), non_negative)?;
            opt(c.motor_freq_rad_s, p("motor_freq_rad_s"), positive)?;
            opt(c.motor_damping, p("motor_damping"), open_unit)?;
            if let Some(modes) = &c.flexible_modes {
                let mut previous = c.motor_freq_rad_s.unwrap_or(0.0);
                for (k, md) in modes.iter().enumerate() {
                    let q = |f: &str| {
                        Path1::key("controller")
                            .index(i)
                            .then("flexible_modes")
                            .index(k)
                            .then(f)
                    };
                    if !(md.antiresonance_rad_s.is_finite() && md.antiresonance_rad_s > previous) {
                        return Err(Issue::new(
                            q("antiresonance_rad_s"),
                            format!(
                                "is {}; must be > {previous} (the previous frequency)",
                                md.antiresonance_rad_s
                            ),
                        ));
                    }
                    if !(md.resonance_rad_s.is_finite()
                        && md.resonance_rad_s > md.antiresonance_rad_s)
                    {
                        return Err(Issue::new(
                            q("resonance_rad_s"),
                            format!(
                                "is {}; must be > its anti-resonance {}",
                                md.resonance_rad_s, md.antiresonance_rad_s
                            ),
                        ));
                    }
                    open_unit(md.antiresonance_damping, q("antiresonance_damping"))?;
                    open_unit(md.resonance_damping, q("resonance_damping"))?;
                    previous = md.resonance_rad_s;
                }
            }
            opt(c.torque_limit_nm, p("torque_limit_nm"), positive)?;
            let proposed_only = [
                ("a", c.a),
                ("e", c.e),
                ("f", c.f),
                ("disturbance_freq_rad_s", c.disturbance_freq_rad_s),
                ("epsilon_s", c.epsilon_s),
            ];
            let baseline_only = [("tr_s", c.tr_s), ("k0", c.k0), ("td_s", c.td_s), ("n", c.n)];
            let (own, other, other_kind) = match c.kind {
                ControllerKind::Proposed => (&proposed_only[..], &baseline_only[..], "baseline"),
                ControllerKind::Baseline => (&baseline_only[..], &proposed_only[..], "proposed"),
            };
            for (field, value) in other {
                if value.is_some() {
                    return Err(Issue::new(
                        p(field),
                        format!("applies to kind = \"{other_kind}\" only"),
                    ));
                }
            }
            if c.kind == ControllerKind::Baseline && c.prefilter != Prefilter::Auto {
                return Err(Issue::new(
                    p("prefilter"),
                    "applies to kind = \"proposed\" only",
                ));
            }
            for (field, value) in own {
                if *field == "epsilon_s" {
                    opt(*value, p(field), non_negative)?;
                } else {
                    opt(*value, p(field), positive)?;
                }
            }
            if let Prefilter::TauS(tau) = c.prefilter {
                positive(tau, p("prefilter"))?;
            }
        }
        Ok(())
    }

    fn validate_cases(&self) -> Result<(), Issue> {
        if self.case.is_empty() {
            return Err(Issue::new(
                Path1::key("case"),
                "at least one [[case]] is required",
            ));
        }
        for (i, c) in self.case.iter().enumerate() {
            let p = |f: &str| Path1::key("case").index(i).then(f);
            if c.name.trim().is_empty() {
                return Err(Issue::new(p("name"), "must not be empty"));
            }
            if self.case[..i].iter().any(|o| o.name == c.name) {
                return Err(Issue::new(
                    p("name"),
                    format!(
                        "`{}` is used by an earlier case; names must be unique",
                        c.name
                    ),
                ));
            }
            if !c.amplitude.is_finite() {
                return Err(Issue::new(p("amplitude"), "must be a finite number"));
            }
            let duration = c.duration_s.unwrap_or(self.sim.duration_s);
            if !(duration.is_finite() && duration > self.sim.dt_s) {
                return Err(Issue::new(
                    p("duration_s"),
                    format!("is {duration}; must be > sim.dt_s = {}", self.sim.dt_s),
                ));
            }
            if !(c.start_s.is_finite() && c.start_s >= 0.0 && c.start_s < duration) {
                return Err(Issue::new(
                    p("start_s"),
                    format!("is {}; must be in [0, duration_s = {duration})", c.start_s),
                ));
            }
            match (c.kind, c.freq_rad_s) {
                (CaseKind::SineDisturbance, None) => {
                    return Err(Issue::new(
                        p("freq_rad_s"),
                        "is required for kind = \"sine_disturbance\"",
                    ));
                }
                (CaseKind::SineDisturbance, Some(w)) => positive(w, p("freq_rad_s"))?,
                (_, Some(_)) => {
                    return Err(Issue::new(
                        p("freq_rad_s"),
                        "applies to kind = \"sine_disturbance\" only",
                    ));
                }
                (_, None) => {}
            }
        }
        Ok(())
    }

    fn validate_expectations(&self) -> Result<(), Issue> {
        let controller_names = || {
            self.controller
                .iter()
                .map(|c| format!("\"{}\"", c.name))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (i, x) in self.expect.iter().enumerate() {
            let p = |f: &str| Path1::key("expect").index(i).then(f);
            for (field, name) in [
                ("controller", &x.controller),
                ("faster_than", &x.faster_than),
                ("relative_to", &x.relative_to),
            ] {
                if let Some(name) = name
                    && !self.controller.iter().any(|c| &c.name == name)
                {
                    return Err(Issue::new(
                        p(field),
                        format!(
                            "no controller named \"{name}\"; one of {}",
                            controller_names()
                        ),
                    ));
                }
            }
            if let Some(name) = &x.case
                && !self.case.iter().any(|c| &c.name == name)
            {
                let names: Vec<String> = self
                    .case
                    .iter()
                    .map(|c| format!("\"{}\"", c.name))
                    .collect();
                return Err(Issue::new(
                    p("case"),
                    format!("no case named \"{name}\"; one of {}", names.join(", ")),
                ));
            }
            opt(x.settling_time_max_s, p("settling_time_max_s"), positive)?;
            opt(x.overshoot_max_pct, p("overshoot_max_pct"), non_negative)?;
            opt(x.peak_max, p("peak_max"), positive)?;
            opt(x.residual_max, p("residual_max"), positive)?;
            opt(x.residual_ratio_max, p("residual_ratio_max"), positive)?;
            if x.residual_ratio_max.is_some() != x.relative_to.is_some() {
                let field = if x.relative_to.is_some() {
                    "residual_ratio_max"
                } else {
                    "relative_to"
                };
                return Err(Issue::new(
                    p(field),
                    "residual_ratio_max and relative_to go together",
                ));
            }
        }
        Ok(())
    }

    /// The case's duration (s): its own `duration_s` or `sim.duration_s`.
    #[must_use]
    pub fn case_duration_s(&self, case: &Case) -> f64 {
        case.duration_s.unwrap_or(self.sim.duration_s)
    }

    /// Delays in whole samples of `sim.dt_s`: `(input, output)`.
    #[must_use]
    pub fn delay_samples(&self) -> (usize, usize) {
        let n = |x: f64| (x / self.sim.dt_s).round() as usize;
        (n(self.delay.input_s), n(self.delay.output_s))
    }
}

// ---- field paths, issues and locating them in the text ----

/// One step of a field path.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Segment {
    /// A table key.
    Key(String),
    /// An array index.
    Index(usize),
}

/// A field path such as `controller[1].disturbance_freq_rad_s`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Path1(pub Vec<Segment>);

impl Path1 {
    /// A path of one key.
    #[must_use]
    pub fn key(k: &str) -> Self {
        Self(vec![Segment::Key(k.into())])
    }

    /// This path followed by a key.
    #[must_use]
    pub fn then(mut self, k: &str) -> Self {
        self.0.push(Segment::Key(k.into()));
        self
    }

    /// This path followed by an index.
    #[must_use]
    pub fn index(mut self, i: usize) -> Self {
        self.0.push(Segment::Index(i));
        self
    }
}

impl fmt::Display for Path1 {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, s) in self.0.iter().enumerate() {
            match s {
                Segment::Key(k) if i == 0 => write!(f, "{k}")?,
                Segment::Key(k) => write!(f, ".{k}")?,
                Segment::Index(n) => write!(f, "[{n}]")?,
            }
        }
        Ok(())
    }
}

/// A validation problem: the field and what is allowed (located in the text by
/// [`Scene::parse`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Issue {
    /// The offending field.
    pub field: Path1,
    /// What is wrong and what is allowed.
    pub message: String,
}

impl Issue {
    /// An issue with `field`.
    #[must_use]
    pub fn new(field: Path1, message: impl Into<String>) -> Self {
        Self {
            field,
            message: message.into(),
        }
    }

    /// Turns the issue into a [`SceneError::Invalid`] pointing at the field's value in `text`
    /// (or the nearest enclosing table that exists).
    #[must_use]
    pub fn locate(self, text: &str, file: &Path) -> SceneError {
        let offset = toml::de::DeTable::parse(text)
            .ok()
            .map_or(0, |doc| offset_of(doc.get_ref(), &self.field.0));
        let (line, column) = line_col(text, offset);
        SceneError::Invalid {
            file: file.to_path_buf(),
            line,
            column,
            field: self.field.to_string(),
            message: self.message,
        }
    }
}

impl fmt::Display for Issue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "`{}`: {}", self.field, self.message)
    }
}

/// Byte offset of the deepest existing part of `path` in the parsed document: the key of the
/// last table entry found (so a wrong value points at its key), else 0.
fn offset_of(table: &toml::de::DeTable<'_>, path: &[Segment]) -> usize {
    let mut best = 0;
    let mut current: Option<&toml::de::DeValue<'_>> = None;
    let mut current_table = Some(table);
    for seg in path {
        match seg {
            Segment::Key(k) => {
                let Some(t) = current_table else { break };
                let Some((key, value)) = t.get_key_value(k.as_str()) else {
                    break;
                };
                best = key.span().start;
                current = Some(value.get_ref());
            }
            Segment::Index(i) => {
                let Some(toml::de::DeValue::Array(a)) = current else {
                    break;
                };
                let Some(item) = a.get(*i) else { break };
                best = item.span().start;
                current = Some(item.get_ref());
            }
        }
        current_table = match current {
            Some(toml::de::DeValue::Table(t)) => Some(t),
            _ => None,
        };
    }
    best
}

/// The path of the deepest key whose key or value span contains `offset`.
fn path_at(table: &toml::de::DeTable<'_>, offset: usize, path: &mut Path1) {
    for (key, value) in table {
        let in_key = key.span().contains(&offset);
        let in_value = value.span().contains(&offset);
        if in_key || in_value {
            path.0.push(Segment::Key(key.get_ref().to_string()));
            if in_value {
                descend(value.get_ref(), offset, path);
            }
            return;
        }
    }
    // Tables (`[x]` headers) may have spans that do not cover their entries: look inside.
    for (key, value) in table {
        if matches!(
            value.get_ref(),
            toml::de::DeValue::Table(_) | toml::de::DeValue::Array(_)
        ) {
            let mut sub = Path1::key(key.get_ref());
            descend(value.get_ref(), offset, &mut sub);
            if sub.0.len() > 1 {
                path.0.extend(sub.0);
                return;
            }
        }
    }
}

fn descend(value: &toml::de::DeValue<'_>, offset: usize, path: &mut Path1) {
    match value {
        toml::de::DeValue::Table(t) => path_at(t, offset, path),
        toml::de::DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                let inside = item.span().contains(&offset)
                    || matches!(item.get_ref(), toml::de::DeValue::Table(t) if table_contains(t, offset));
                if inside {
                    path.0.push(Segment::Index(i));
                    descend(item.get_ref(), offset, path);
                    return;
                }
            }
        }
        _ => {}
    }
}

fn table_contains(t: &toml::de::DeTable<'_>, offset: usize) -> bool {
    t.iter().any(|(k, v)| {
        k.span().contains(&offset)
            || v.span().contains(&offset)
            || matches!(v.get_ref(), toml::de::DeValue::Table(s) if table_contains(s, offset))
    })
}

/// 1-based line and column (in characters) of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = text.get(..offset).unwrap_or(text);
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = before.get(line_start..).map_or(0, |s| s.chars().count()) + 1;
    (line, column)
}

/// A toml/serde error as one line with file:line:col and the field path.
fn toml_error(err: &toml::de::Error, text: &str, file: &Path) -> SceneError {
    let message = err
        .message()
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let offset = err.span().map_or(0, |s| s.start);
    let mut field = Path1::default();
    // A missing top-level field is reported with the whole document's span.
    let whole_document = err
        .span()
        .is_some_and(|s| s.start == 0 && (s.end == 0 || s.end >= text.trim_end().len()));
    if err.span().is_some()
        && !whole_document
        && let Ok(doc) = toml::de::DeTable::parse(text)
    {
        path_at(doc.get_ref(), offset, &mut field);
    }
    // "missing field `x`" and "unknown field `x`" name the key themselves.
    if let Some(name) = quoted_after(&message, "missing field ") {
        if field.0.last() != Some(&Segment::Key(name.clone())) {
            field.0.push(Segment::Key(name));
        }
    } else if let Some(name) = quoted_after(&message, "unknown field ")
        && field.0.last() != Some(&Segment::Key(name.clone()))
    {
        field.0.push(Segment::Key(name));
    }
    let (line, column) = line_col(text, offset);
    SceneError::Invalid {
        file: file.to_path_buf(),
        line,
        column,
        field: if field.0.is_empty() {
            "(document)".into()
        } else {
            field.to_string()
        },
        message,
    }
}

fn quoted_after(message: &str, prefix: &str) -> Option<String> {
    let rest = &message[message.find(prefix)? + prefix.len()..];
    let rest = rest.strip_prefix('`')?;
    Some(rest[..rest.find('`')?].to_string())
}

// ---- range checks ----

fn required<T>(value: Option<T>, field: Path1) -> Result<T, Issue> {
    value.ok_or_else(|| Issue::new(field, "is required here"))
}

fn positive(value: f64, field: Path1) -> Result<(), Issue> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(Issue::new(
            field,
            format!("is {value}; must be finite and > 0"),
        ))
    }
}

fn non_negative(value: f64, field: Path1) -> Result<(), Issue> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(Issue::new(
            field,
            format!("is {value}; must be finite and ≥ 0"),
        ))
    }
}

fn open_unit(value: f64, field: Path1) -> Result<(), Issue> {
    if value.is_finite() && value > 0.0 && value < 1.0 {
        Ok(())
    } else {
        Err(Issue::new(field, format!("is {value}; must be in (0, 1)")))
    }
}

fn in_range(value: f64, lo: f64, hi: f64, field: Path1, allowed: &str) -> Result<(), Issue> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(Issue::new(field, format!("is {value}; must be {allowed}")))
    }
}

fn opt(
    value: Option<f64>,
    field: Path1,
    check: fn(f64, Path1) -> Result<(), Issue>,
) -> Result<(), Issue> {
    value.map_or(Ok(()), |v| check(v, field))
}

/// A delay must be ≥ 0 and a whole number of samples of `dt_s` (to 1e-9 relative).
fn whole_samples(value: f64, dt_s: f64, field: Path1) -> Result<(), Issue> {
    non_negative(value, field.clone())?;
    let samples = value / dt_s;
    if (samples - samples.round()).abs() > 1e-9 * samples.max(1.0) {
        return Err(Issue::new(
            field,
            format!(
                "is {value} s = {samples:.4} samples of dt_s = {dt_s}; must be a whole number of samples (e.g. {} s)",
                samples.round() * dt_s
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one_in_characters() {
        let text = "a = 1\nbé = 2\n";
        assert_eq!(line_col(text, 0), (1, 1));
        assert_eq!(line_col(text, 6), (2, 1));
        assert_eq!(line_col(text, text.find('=').map_or(0, |i| i)), (1, 3));
        let second_eq = text.rfind('=').unwrap_or(0);
        assert_eq!(line_col(text, second_eq), (2, 4));
    }

    #[test]
    fn whole_samples_accepts_rounding_noise_only() {
        let f = || Path1::key("delay").then("input_s");
        assert!(whole_samples(0.1, 0.001, f()).is_ok());
        assert!(whole_samples(0.3, 0.001, f()).is_ok());
        assert!(whole_samples(0.0, 0.001, f()).is_ok());
        assert!(whole_samples(0.1005, 0.001, f()).is_err());
        assert!(whole_samples(-0.1, 0.001, f()).is_err());
    }

    #[test]
    fn path_display() {
        let p = Path1::key("controller").index(1).then("a");
        assert_eq!(p.to_string(), "controller[1].a");
    }

    #[test]
    fn quoted_names() {
        assert_eq!(
            quoted_after("missing field `sim`", "missing field ").as_deref(),
            Some("sim")
        );
        assert_eq!(quoted_after("something else", "missing field "), None);
    }
}
