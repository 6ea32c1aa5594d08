//! The scenario pipeline: a validated [`Scene`] → plant → identification → designs →
//! closed-loop runs → metrics → expectations (→ MCAP log, see [`log`]).
//!
//! ```text
//! Scene ──plant_params──▶ PlantParams ──LinearModel──▶ nominal PlantModel
//!   │                         │
//!   │   [identification]      └─ fresh plant ─ multisine experiment ─ FRF ─ fit ─▶ Identified
//!   │                                                                   Comparison (vs nominal)
//!   ├─ [[controller]] ─ model (identified | nominal | explicit) + overrides
//!   │        ─▶ SmithDesign / BaselineTuning ─▶ margins + stability on the nominal model
//!   ├─ [[case]] × [[controller]] ─ fresh plant, closed loop at dt (2 threads, ordered):
//!   │        y ─▶ controller.step(r, y) ─▶ u ─(+ d)─▶ plant.step ─▶ y   (divergence guard)
//!   │        ─▶ Metrics (settling, overshoot, rise, IAE | peak, recovery, residual; stability)
//!   └─ [[expect]] ─▶ Expectation { name, limit, value, ok }
//! ```
//!
//! **Timing.** At `t_k = k·dt` the controller gets `r(t_k)` and the measurement `y_k` (the
//! plant's output of the previous step, `y_0 = 0`), returns `u_k`, and `u_k + d(t_k)` goes
//! into [`Plant::step`], which returns `y_{k+1}` — the timing of
//! [`flexarm_control::sim::LinearLoop`], so the linear twin reproduces it exactly.
//!
//! **Stability** of a run: the exact-delay verdict of the loop on the nominal model
//! ([`Designed::stability`]) and no divergence (every value finite and below
//! [`DIVERGENCE_BOUND`]) and no growing oscillation (the deviation over the last window is
//! not more than [`GROWTH_FACTOR`] times the one over the window before).
//!
//! **Determinism.** Every random source is seeded from the scene; each run has its own plant
//! and controller, so the parallel schedule does not change any number.

pub mod log;

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use anyhow::{Context, Result, anyhow, bail};
use serde_json::{Value, json};

use flexarm_control::analysis::{FreqGrid, Margins, OpenLoop, Stability};
use flexarm_control::design::{DesignParams, Prefilter as DesignPrefilter, R0Hat, SmithDesign};
use flexarm_control::metrics;
use flexarm_control::realtime::{DiscreteBaseline, DiscreteSmith, RealTimeController, SmithSpec};
use flexarm_control::{BaselineTuning, FlexMode, PlantModel, PolePair};
use flexarm_ident::{
    Comparison, DenseBand, FitOptions, FrfOptions, Identified, Multisine, MultisineSpec, Record,
};
use flexarm_plant::{
    AnyPlant, ArmParams, BeamTargets, DelayParams, LinearModel, MotorParams, OneSegmentTargets,
    Plant, PlantParams, SegmentParams, SensorParams, SimParams,
};

use crate::scene::{
    ArmForm, Backend, Case, CaseKind, Controller, ControllerKind, IdentMode, ModelSource,
    Prefilter, Scene,
};

/// Default roll-off ε of `R̂ε⁻¹` when a scene does not give one (s), as `flexarm design`.
pub const DEFAULT_EPSILON_S: f64 = crate::commands::design::DEFAULT_EPSILON_S;

/// A run ends as diverged when `|y|` or `|u|` exceeds this bound (or is not finite).
pub const DIVERGENCE_BOUND: f64 = 1e6;

/// A run is "growing" when its deviation over the last window exceeds this factor times the
/// deviation over the window before (and [`GROWTH_FLOOR`] times the case amplitude).
pub const GROWTH_FACTOR: f64 = 1.25;

/// Deviations below this fraction of the case amplitude never count as growth.
pub const GROWTH_FLOOR: f64 = 1e-3;

/// Length of the "last window" of residual and growth metrics (s), at most a quarter of the run.
pub const RESIDUAL_WINDOW_S: f64 = 10.0;

/// Rate at which arm poses are kept for the log (Hz).
pub const POSE_RATE_HZ: f64 = 50.0;

/// How often (in samples) a run looks at the stop flag and reports progress.
const TICK_SAMPLES: usize = 1000;

/// Options of [`run_scene`] beyond the scene itself.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Backend override (`--backend`); the scene's `sim.backend` otherwise.
    pub backend: Option<Backend>,
    /// Worker threads for the (controller, case) runs (0 or 1: sequential).
    pub threads: usize,
    /// When set (Ctrl-C), running loops stop at the next tick and no new run starts.
    pub stop: Option<&'a AtomicBool>,
    /// Called with the number of samples just simulated (progress bar).
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions")
            .field("backend", &self.backend)
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

/// The plant crate's backend for a scene backend.
#[must_use]
pub fn plant_backend(b: Backend) -> flexarm_plant::Backend {
    match b {
        Backend::Rapier => flexarm_plant::Backend::Rapier,
        Backend::Linear => flexarm_plant::Backend::Linear,
    }
}

/// The plant parameters of a scene (arm, motor, delays, sensor seeded with `sim.seed`, sim).
///
/// # Errors
/// A scene whose arm targets the plant crate cannot realise (named by the plant crate).
pub fn plant_params(scene: &Scene) -> Result<PlantParams> {
    let arm = match scene.arm.form().map_err(|i| anyhow!("{i}"))? {
        ArmForm::Physical(p) => ArmParams {
            hub_inertia_kg_m2: p.hub_inertia_kg_m2,
            hub_radius_m: p.hub_radius_m,
            hub_friction_nms_per_rad: p.hub_friction_nms_per_rad,
            segments: p
                .segments
                .iter()
                .map(|s| SegmentParams {
                    mass_kg: s.mass_kg,
                    length_m: s.length_m,
                    com_m: s.com_m.unwrap_or(0.5 * s.length_m),
                    inertia_kg_m2: s.inertia_kg_m2,
                    joint_stiffness_nm_per_rad: s.joint_stiffness_nm_per_rad,
                    joint_damping_nms_per_rad: s.joint_damping_nms_per_rad,
                })
                .collect(),
        },
        ArmForm::Target(t) if t.segments <= 1 => {
            ArmParams::from_one_segment_targets(&OneSegmentTargets {
                gain: t.gain,
                antiresonance_rad_s: t.antiresonance_rad_s,
                resonance_rad_s: t.resonance_rad_s,
                resonance_damping: t.resonance_damping,
                length_m: t.length_m,
            })
            .context("arm (target form)")?
        }
        // Several segments: a uniform beam with the hub share of one segment's sizing,
        // `(ω̃/ω)²`, and the first free resonance at `resonance_rad_s`.
        ArmForm::Target(t) => ArmParams::from_beam_targets(&BeamTargets {
            total_inertia_kg_m2: 1.0 / t.gain,
            hub_fraction: (t.antiresonance_rad_s / t.resonance_rad_s).powi(2),
            first_resonance_rad_s: t.resonance_rad_s,
            first_resonance_damping: t.resonance_damping,
            length_m: t.length_m,
            segments: t.segments as usize,
        })
        .context("arm (target form, several segments)")?,
    };
    let params = PlantParams {
        arm,
        motor: MotorParams {
            freq_rad_s: scene.motor.freq_rad_s,
            damping: scene.motor.damping,
            torque_limit_nm: scene.motor.torque_limit_nm,
        },
        delay: DelayParams {
            input_delay_s: scene.delay.input_s,
            output_delay_s: scene.delay.output_s,
        },
        sensor: SensorParams {
            noise_std_rad_s: scene.sensor.noise_std_rad_s,
            quantum_rad_s: scene.sensor.quantum_rad_s.unwrap_or(0.0),
            seed: scene.sim.seed,
        },
        sim: SimParams {
            dt_s: scene.sim.dt_s,
            substeps: scene.sim.substeps as usize,
        },
    };
    params.validate().context("plant parameters")?;
    Ok(params)
}

/// The nominal model and, with `[identification] mode = "experiment"`, the identified one.
#[derive(Debug, Clone)]
pub struct IdentOutcome {
    /// The plant's nominal (analytic linear) model.
    pub nominal: PlantModel,
    /// The fit, when an experiment was run.
    pub identified: Option<Identified>,
    /// Identified vs nominal, when an experiment was run.
    pub comparison: Option<Comparison>,
    /// The experiment's torque and rate, when one was run.
    pub record: Option<Record>,
}

impl IdentOutcome {
    /// The model `model = "identified"` controllers use (the nominal one without experiment).
    #[must_use]
    pub fn identified_model(&self) -> &PlantModel {
        self.identified.as_ref().map_or(&self.nominal, |i| &i.model)
    }
}

/// The multisine of a scene's `[identification]`: the scene's band, lines, periods (the
/// first one dropped), peak torque and seed; the period is at least 10 s and long enough for
/// the lower band edge; half of the lines are placed densely (±25 % and ±15 %) around the
/// nominal motor pair and first mode, the prior knowledge an experimenter has.
///
/// # Errors
/// An experiment section the excitation refuses.
pub fn excitation(scene: &Scene, nominal: &PlantModel) -> Result<Multisine> {
    let id = &scene.identification;
    let band = id.band_rad_s.unwrap_or([1.0, 400.0]);
    let lines = id.lines.unwrap_or(120) as usize;
    let mut dense = vec![DenseBand {
        center_rad_s: nominal.motor.freq_rad_s,
        half_width_rel: 0.25,
        n_lines: lines / 4,
    }];
    if let Some(m) = nominal.modes.first() {
        dense.push(DenseBand {
            center_rad_s: 0.5 * (m.antiresonance_rad_s + m.resonance_rad_s),
            half_width_rel: 0.15,
            n_lines: lines / 4,
        });
    }
    dense.retain(|d| d.n_lines > 0 && d.center_rad_s < band[1]);
    let spec = MultisineSpec {
        dt_s: scene.sim.dt_s,
        // Slightly longer than 2π/lo so that rounding to whole samples keeps lo excited.
        period_s: (1.001 * 2.0 * std::f64::consts::PI / band[0]).max(10.0),
        band_lo_rad_s: band[0],
        band_hi_rad_s: band[1],
        n_lines: lines - dense.iter().map(|d| d.n_lines).sum::<usize>(),
        dense,
        peak_torque_nm: id.amplitude_nm.unwrap_or(1.0),
        periods: id.periods.unwrap_or(5).saturating_sub(1) as usize,
        transient_periods: 1,
        seed: id.seed.unwrap_or(scene.sim.seed),
        ..MultisineSpec::default()
    };
    Multisine::new(spec).context("identification excitation")
}

/// Builds the nominal model and runs the identification experiment (on a fresh plant whose
/// sensor is seeded with the identification seed) when the scene asks for one.
///
/// # Errors
/// Plant, experiment or fit failures.
pub fn identify(scene: &Scene, backend: Backend) -> Result<IdentOutcome> {
    let params = plant_params(scene)?;
    let mut nominal = LinearModel::new(&params)
        .and_then(|m| m.nominal_model())
        .context("nominal model of the plant")?;
    // Stiffness-proportional joint damping over-damps the highest modes of a long chain
    // (ζ ≥ 1: real poles, not a pole pair the model type accepts); they sit far above the
    // loop's bandwidth, so the nominal model keeps the modes below the first over-damped one.
    if let Some(k) = nominal
        .modes
        .iter()
        .position(|m| m.antiresonance_damping >= 1.0 || m.resonance_damping >= 1.0)
    {
        nominal.modes.truncate(k);
    }
    if scene.identification.mode != IdentMode::Experiment {
        return Ok(IdentOutcome {
            nominal,
            identified: None,
            comparison: None,
            record: None,
        });
    }
    let ms = excitation(scene, &nominal)?;
    let seed = scene.identification.seed.unwrap_or(scene.sim.seed);
    let mut exp_params = params;
    exp_params.sensor.seed = seed;
    let mut plant =
        AnyPlant::new(&exp_params, plant_backend(backend)).context("identification plant")?;
    let record = flexarm_ident::run(&mut plant, &ms).context("identification experiment")?;
    let frf = flexarm_ident::estimate(&record, &FrfOptions::default()).context("FRF estimate")?;
    let n_modes = scene.identification.modes.unwrap_or(1) as usize;
    let identified = flexarm_ident::fit(
        &frf,
        &FitOptions {
            n_modes,
            ..FitOptions::default()
        },
    )
    .context("model fit")?;
    let comparison = Comparison::new(&identified, &nominal);
    Ok(IdentOutcome {
        nominal,
        identified: Some(identified),
        comparison: Some(comparison),
        record: Some(record),
    })
}

/// What a controller was designed as.
#[derive(Debug, Clone)]
pub enum DesignKind {
    /// The paper's design.
    Proposed(Box<SmithDesign>),
    /// The reconstructed baseline.
    Baseline(BaselineTuning),
}

/// One designed controller with its analysis on the nominal model.
#[derive(Debug, Clone)]
pub struct Designed {
    /// Name from the scene.
    pub name: String,
    /// The model it was designed from, after the overrides.
    pub model: PlantModel,
    /// Whether the design ignores the motor pair and the flexible modes (`R̂ = 1`).
    pub ignores_flexible_modes: bool,
    /// The design.
    pub kind: DesignKind,
    /// Controller torque limit (N·m).
    pub torque_limit_nm: Option<f64>,
    /// Margins of the loop on the plant's nominal model (exact delay).
    pub margins: Margins,
    /// Closed-loop stability verdict on the nominal model.
    pub stability: Stability,
}

impl Designed {
    /// A fresh discrete controller at `dt_s`.
    ///
    /// # Errors
    /// A design that cannot be realised at `dt_s`.
    pub fn controller(&self, dt_s: f64) -> Result<Box<dyn RealTimeController + Send>> {
        Ok(match &self.kind {
            DesignKind::Proposed(d) => Box::new(
                DiscreteSmith::new(
                    &SmithSpec::from_design(d).with_torque_limit(self.torque_limit_nm),
                    dt_s,
                )
                .with_context(|| format!("controller `{}` at dt_s = {dt_s}", self.name))?,
            ),
            DesignKind::Baseline(t) => Box::new(
                DiscreteBaseline::new(t, dt_s, self.torque_limit_nm)
                    .with_context(|| format!("controller `{}` at dt_s = {dt_s}", self.name))?,
            ),
        })
    }
}

/// The model a controller is designed from: its source, then `gain_hat` / `delay_hat_s`.
fn controller_model(c: &Controller, ident: &IdentOutcome) -> PlantModel {
    let mut model = match c.model {
        ModelSource::Identified => ident.identified_model().clone(),
        ModelSource::Nominal => ident.nominal.clone(),
        ModelSource::Explicit => PlantModel {
            gain: c.gain_hat.unwrap_or(1.0),
            delay_s: c.delay_hat_s.unwrap_or(0.0),
            motor: PolePair {
                freq_rad_s: c.motor_freq_rad_s.unwrap_or(ident.nominal.motor.freq_rad_s),
                damping: c.motor_damping.unwrap_or(ident.nominal.motor.damping),
            },
            modes: c
                .flexible_modes
                .iter()
                .flatten()
                .map(|m| FlexMode {
                    antiresonance_rad_s: m.antiresonance_rad_s,
                    antiresonance_damping: m.antiresonance_damping,
                    resonance_rad_s: m.resonance_rad_s,
                    resonance_damping: m.resonance_damping,
                })
                .collect(),
        },
    };
    if let Some(k) = c.gain_hat {
        model.gain = k;
    }
    if let Some(td) = c.delay_hat_s {
        model.delay_s = td;
    }
    model
}

/// Designs one `[[controller]]` (index `i`) and analyses it on the nominal model.
///
/// # Errors
/// A design the control crate refuses (named with the controller), or a failed analysis.
pub fn design_controller(c: &Controller, i: usize, ident: &IdentOutcome) -> Result<Designed> {
    let ctx = || format!("controller[{i}] `{}`", c.name);
    let model = controller_model(c, ident);
    let (kind, feedback) = match c.kind {
        ControllerKind::Proposed => {
            let params = DesignParams {
                a: c.a.unwrap_or(1.0),
                e: c.e.unwrap_or(2.0),
                f: c.f.unwrap_or(2.0),
                disturbance_freq_rad_s: c.disturbance_freq_rad_s.unwrap_or(1.5),
                gain_hat: model.gain,
                delay_hat_s: model.delay_s,
                r0_hat: (!c.ignore_flexible_modes).then(|| R0Hat::from_model(&model)),
                epsilon_s: c.epsilon_s.unwrap_or(DEFAULT_EPSILON_S),
                prefilter: match c.prefilter {
                    Prefilter::Auto => DesignPrefilter::Auto,
                    Prefilter::None => DesignPrefilter::None,
                    Prefilter::TauS(tau_s) => DesignPrefilter::TimeConstant { tau_s },
                },
            };
            let design = SmithDesign::new(&params).with_context(ctx)?;
            let c1 = design.c1();
            (DesignKind::Proposed(Box::new(design)), c1)
        }
        ControllerKind::Baseline => {
            let mut t = BaselineTuning::default_for(model.gain, model.delay_s).with_context(ctx)?;
            if let Some(v) = c.tr_s {
                t.tr_s = v;
            }
            if let Some(v) = c.k0 {
                t.k0 = v;
            }
            if let Some(v) = c.td_s {
                t.td_s = v;
            }
            if let Some(v) = c.n {
                t.n = v;
            }
            let fb = t.feedback_controller().with_context(ctx)?;
            (DesignKind::Baseline(t), fb)
        }
    };
    let open_loop = OpenLoop::from_plant(&ident.nominal, &feedback)
        .with_context(|| format!("{}: open loop on the nominal model", ctx()))?;
    let margins = open_loop
        .margins(&FreqGrid::default())
        .with_context(|| format!("{}: margins", ctx()))?;
    let stability = open_loop
        .stability()
        .with_context(|| format!("{}: stability verdict", ctx()))?;
    Ok(Designed {
        name: c.name.clone(),
        model,
        ignores_flexible_modes: c.ignore_flexible_modes,
        kind,
        torque_limit_nm: c.torque_limit_nm,
        margins,
        stability,
    })
}

/// Closed-loop metrics of one run (`None`: not applicable, or not reached).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Metrics {
    /// Step: 2 % settling time after the step (s).
    pub settling_time_s: Option<f64>,
    /// Step: overshoot (%).
    pub overshoot_pct: Option<f64>,
    /// Step: 10–90 % rise time (s).
    pub rise_time_s: Option<f64>,
    /// Integral of `|y − target|` over the run (target: the reference after the step).
    pub iae: Option<f64>,
    /// Disturbance: peak `|y|`.
    pub disturbance_peak: Option<f64>,
    /// Disturbance: time of that peak (s).
    pub disturbance_peak_time_s: Option<f64>,
    /// Disturbance: time after which `|y|` stays within 2 % of its peak (s, from the start).
    pub recovery_time_s: Option<f64>,
    /// Disturbance: residual amplitude over the last window (constant: max `|y|`; sine: half
    /// the peak-to-peak); step: max `|y − amplitude|` over the last window.
    pub residual: Option<f64>,
}

/// One (controller, case) run: the samples and what came out of them.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// Controller name.
    pub controller: String,
    /// Case name.
    pub case: String,
    /// Case kind.
    pub kind: CaseKind,
    /// Case amplitude.
    pub amplitude: f64,
    /// Stable: verdict, no divergence, no growth (see the module docs).
    pub stable: bool,
    /// When and on which signal the divergence guard stopped the run.
    pub diverged: Option<(f64, &'static str)>,
    /// The deviation grew over the last two windows.
    pub growing: bool,
    /// Stopped early by Ctrl-C.
    pub interrupted: bool,
    /// The metrics.
    pub metrics: Metrics,
    /// Sample times (s).
    pub t_s: Vec<f64>,
    /// Reference.
    pub r: Vec<f64>,
    /// Measured hub rate.
    pub y: Vec<f64>,
    /// Torque command.
    pub u: Vec<f64>,
    /// Input disturbance.
    pub d: Vec<f64>,
    /// Names of the controller's internal signals.
    pub signal_names: Vec<&'static str>,
    /// The controller's internal signals, one vector per name.
    pub signals: Vec<Vec<f64>>,
    /// Arm poses at [`POSE_RATE_HZ`]: `(t_s, [x, y, z, qx, qy, qz, qw] per body)`.
    pub poses: Vec<(f64, Vec<[f64; 7]>)>,
}

impl RunResult {
    /// The reference after the prefilter (the proposed controller's `r_filtered`, else `r`).
    #[must_use]
    pub fn r_filtered(&self) -> &[f64] {
        self.signal("r_filtered").unwrap_or(&self.r)
    }

    /// An internal signal by name.
    #[must_use]
    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        let i = self.signal_names.iter().position(|n| *n == name)?;
        self.signals.get(i).map(Vec::as_slice)
    }
}

fn eval_reference(case: &Case, t: f64) -> f64 {
    match case.kind {
        CaseKind::Step if t >= case.start_s => case.amplitude,
        _ => 0.0,
    }
}

fn eval_disturbance(case: &Case, t: f64) -> f64 {
    if t < case.start_s {
        return 0.0;
    }
    match case.kind {
        CaseKind::Step => 0.0,
        CaseKind::ConstantDisturbance => case.amplitude,
        CaseKind::SineDisturbance => {
            case.amplitude * (case.freq_rad_s.unwrap_or(0.0) * (t - case.start_s)).sin()
        }
    }
}

fn pose7(iso: &nalgebra::Isometry3<f64>) -> [f64; 7] {
    let t = iso.translation.vector;
    let q = iso.rotation.coords; // [i, j, k, w]
    [t[0], t[1], t[2], q[0], q[1], q[2], q[3]]
}

/// Runs one case with one controller on a fresh plant.
///
/// # Errors
/// Plant or controller construction failures (never a divergence: that is a result).
pub fn run_case(
    scene: &Scene,
    params: &PlantParams,
    backend: Backend,
    designed: &Designed,
    case: &Case,
    options: &RunOptions<'_>,
) -> Result<RunResult> {
    let dt = scene.sim.dt_s;
    let duration = scene.case_duration_s(case);
    let mut plant = AnyPlant::new(params, plant_backend(backend)).context("plant")?;
    let mut controller = designed.controller(dt)?;
    plant.reset();
    controller.reset();
    // The same sample count as LinearLoop: floor(duration/dt) + 1.
    let samples = (duration / dt + 1e-9).floor() as usize + 1;
    let names = controller.signal_names().to_vec();
    let mut out = RunResult {
        controller: designed.name.clone(),
        case: case.name.clone(),
        kind: case.kind,
        amplitude: case.amplitude,
        stable: false,
        diverged: None,
        growing: false,
        interrupted: false,
        metrics: Metrics::default(),
        t_s: Vec::with_capacity(samples),
        r: Vec::with_capacity(samples),
        y: Vec::with_capacity(samples),
        u: Vec::with_capacity(samples),
        d: Vec::with_capacity(samples),
        signal_names: names.clone(),
        signals: vec![Vec::with_capacity(samples); names.len()],
        poses: Vec::new(),
    };
    let pose_stride = ((1.0 / (POSE_RATE_HZ * dt)).round() as usize).max(1);
    let mut scratch = vec![0.0; names.len()];
    let mut y = 0.0;
    let mut since_tick = 0usize;
    let mut reported = 0usize;
    for k in 0..samples {
        let t = k as f64 * dt;
        if k % pose_stride == 0 {
            out.poses.push((
                t,
                plant
                    .world_from_bodies()
                    .iter()
                    .map(pose7)
                    .collect::<Vec<_>>(),
            ));
        }
        let r = eval_reference(case, t);
        let d = eval_disturbance(case, t);
        let u = controller.step(r, y);
        controller.signals(&mut scratch);
        let bad = |v: f64| !v.is_finite() || v.abs() > DIVERGENCE_BOUND;
        if bad(y) || bad(u) || scratch.iter().any(|&v| !v.is_finite()) {
            // Finite values only are kept (and ever logged): the run ends before this sample.
            let signal = if bad(y) {
                "y"
            } else if bad(u) {
                "u"
            } else {
                "controller signal"
            };
            out.diverged = Some((t, signal));
            break;
        }
        out.t_s.push(t);
        out.r.push(r);
        out.y.push(y);
        out.u.push(u);
        out.d.push(d);
        for (s, v) in out.signals.iter_mut().zip(&scratch) {
            s.push(*v);
        }
        y = plant.step(u + d);
        since_tick += 1;
        if since_tick == TICK_SAMPLES {
            if let Some(p) = options.progress {
                p(since_tick as u64);
            }
            reported += since_tick;
            since_tick = 0;
            if options.stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                out.interrupted = true;
                break;
            }
        }
    }
    if let Some(p) = options.progress {
        // Report the rest (also what a diverged or interrupted run skips).
        p(samples.saturating_sub(reported) as u64);
    }
    // Poses only for the samples kept.
    let t_last = out.t_s.last().copied().unwrap_or(-1.0);
    out.poses
        .retain(|(t, p)| *t <= t_last && p.iter().flatten().all(|v| v.is_finite()));
    compute_metrics(&mut out, case)?;
    out.stable = designed.stability.is_stable() && out.diverged.is_none() && !out.growing;
    Ok(out)
}

/// Fills the metrics and the growth flag of a run from its samples.
fn compute_metrics(run: &mut RunResult, case: &Case) -> Result<()> {
    let n = run.t_s.len();
    if n < 2 {
        return Ok(());
    }
    let t = &run.t_s;
    let y = &run.y;
    let start = t.partition_point(|&ti| ti < case.start_s);
    let duration = t[n - 1] - t[0];
    let window = RESIDUAL_WINDOW_S.min(0.25 * duration);
    let (target, scale) = match case.kind {
        CaseKind::Step => (case.amplitude, case.amplitude.abs()),
        _ => (0.0, case.amplitude.abs()),
    };
    let m = &mut run.metrics;
    m.iae = Some(metrics::iae(t, y, target)?);
    if window > 0.0 {
        // Growth: deviation over the last window vs the window before.
        let dev = |from: f64, to: f64| {
            t.iter()
                .zip(y)
                .filter(|(ti, _)| **ti > from && **ti <= to)
                .map(|(_, v)| (v - target).abs())
                .fold(0.0, f64::max)
        };
        let end = t[n - 1];
        let (last, before) = (
            dev(end - window, end),
            dev(end - 2.0 * window, end - window),
        );
        run.growing = last > GROWTH_FACTOR * before && last > GROWTH_FLOOR * scale.max(1e-12);
    }
    let diverged = run.diverged.is_some();
    let (ts, ys) = (&t[start..], &y[start..]);
    if ts.len() < 2 || scale == 0.0 {
        return Ok(());
    }
    match case.kind {
        CaseKind::Step => {
            let t0 = ts[0];
            if !diverged {
                m.settling_time_s = metrics::settling_time_s(ts, ys, target, 0.02)?.map(|v| v - t0);
                m.rise_time_s = metrics::rise_time_s(ts, ys, 0.0, target)?;
                if window > 0.0 {
                    m.residual = Some(metrics::residual_max_abs(t, y, target, window)?);
                }
            }
            m.overshoot_pct = Some(metrics::overshoot_pct(ys, 0.0, target)?);
        }
        CaseKind::ConstantDisturbance | CaseKind::SineDisturbance => {
            let peak = metrics::peak_deviation(ts, ys, 0.0)?;
            m.disturbance_peak = Some(peak.value);
            m.disturbance_peak_time_s = Some(peak.time_s);
            if !diverged {
                if peak.value > 0.0 {
                    m.recovery_time_s = metrics::recovery_time_s(ts, ys, 0.0, 0.02 * peak.value)?
                        .map(|v| v - ts[0]);
                }
                if window > 0.0 {
                    m.residual = Some(if case.kind == CaseKind::SineDisturbance {
                        metrics::residual_half_peak_to_peak(t, y, window)?
                    } else {
                        metrics::residual_max_abs(t, y, 0.0, window)?
                    });
                }
            }
        }
    }
    Ok(())
}

/// One checked `[[expect]]` limit on one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Expectation {
    /// What was checked, e.g. `proposed/step: settling_time_s ≤ 7.7`.
    pub name: String,
    /// The limit (a number, or a boolean for `stable`).
    pub limit: Value,
    /// The measured value (`null` when there is none, e.g. a run that never settled).
    pub value: Value,
    /// Whether it holds.
    pub ok: bool,
}

fn num(x: Option<f64>) -> Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => Value::Null,
    }
}

/// Checks every `[[expect]]` rule against the runs.
#[must_use]
pub fn check_expectations(scene: &Scene, runs: &[RunResult]) -> Vec<Expectation> {
    let mut out = Vec::new();
    for (i, rule) in scene.expect.iter().enumerate() {
        let selected: Vec<&RunResult> = runs
            .iter()
            .filter(|r| rule.controller.as_ref().is_none_or(|c| *c == r.controller))
            .filter(|r| rule.case.as_ref().is_none_or(|c| *c == r.case))
            .collect();
        let before = out.len();
        let other =
            |name: &str, case: &str| runs.iter().find(|o| o.controller == name && o.case == case);
        for r in &selected {
            let id = format!("{}/{}", r.controller, r.case);
            let mut push = |what: String, limit: Value, value: Value, ok: bool| {
                out.push(Expectation {
                    name: format!("{id}: {what}"),
                    limit,
                    value,
                    ok,
                });
            };
            let m = &r.metrics;
            let is_step = r.kind == CaseKind::Step;
            if let Some(want) = rule.stable {
                push(
                    format!("stable = {want}"),
                    json!(want),
                    json!(r.stable),
                    r.stable == want,
                );
            }
            if let Some(lim) = rule.settling_time_max_s
                && is_step
            {
                let v = m.settling_time_s;
                push(
                    format!("settling_time_s ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim),
                );
            }
            if let Some(lim) = rule.overshoot_max_pct
                && is_step
            {
                let v = m.overshoot_pct;
                push(
                    format!("overshoot_pct ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim) && r.diverged.is_none(),
                );
            }
            if let Some(lim) = rule.peak_max
                && !is_step
            {
                let v = m.disturbance_peak;
                push(
                    format!("disturbance_peak ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim) && r.diverged.is_none(),
                );
            }
            if let Some(lim) = rule.residual_max {
                let v = m.residual;
                push(
                    format!("residual ≤ {lim}"),
                    json!(lim),
                    num(v),
                    v.is_some_and(|v| v <= lim),
                );
            }
            if let (Some(lim), Some(rel)) = (rule.residual_ratio_max, &rule.relative_to) {
                let ratio = match (
                    m.residual,
                    other(rel, &r.case).and_then(|o| o.metrics.residual),
                ) {
                    (Some(a), Some(b)) if b > 0.0 => Some(a / b),
                    _ => None,
                };
                push(
                    format!("residual / residual of {rel} ≤ {lim}"),
                    json!(lim),
                    num(ratio),
                    ratio.is_some_and(|v| v <= lim),
                );
            }
            if let Some(rel) = &rule.faster_than
                && is_step
            {
                let theirs = other(rel, &r.case).and_then(|o| {
                    if o.stable {
                        o.metrics.settling_time_s
                    } else {
                        None
                    }
                });
                let mine = m.settling_time_s;
                // Faster than a run that never settles counts as faster.
                let ok = match (mine, theirs) {
                    (Some(a), Some(b)) => a < b,
                    (Some(_), None) => true,
                    _ => false,
                };
                push(
                    format!("settling_time_s < settling_time_s of {rel}"),
                    num(theirs),
                    num(mine),
                    ok,
                );
            }
        }
        if out.len() == before {
            out.push(Expectation {
                name: format!("expect[{i}]: selects at least one applicable run"),
                limit: json!(1),
                value: json!(0),
                ok: false,
            });
        }
    }
    out
}

/// Everything a scene run produced.
#[derive(Debug, Clone)]
pub struct SceneReport {
    /// Nominal and identified models.
    pub ident: IdentOutcome,
    /// The designed controllers, in scene order.
    pub designs: Vec<Designed>,
    /// The runs, controller-major (every case of the first controller, then the next …).
    pub runs: Vec<RunResult>,
    /// The checked expectations.
    pub expectations: Vec<Expectation>,
    /// The backend used.
    pub backend: Backend,
    /// Ctrl-C stopped the run early.
    pub interrupted: bool,
}

impl SceneReport {
    /// Every expectation holds (and the run was not interrupted).
    #[must_use]
    pub fn all_ok(&self) -> bool {
        !self.interrupted && self.expectations.iter().all(|e| e.ok)
    }
}

/// Samples one scene simulates in closed loop (for a progress bar).
#[must_use]
pub fn total_samples(scene: &Scene) -> u64 {
    let per_controller: u64 = scene
        .case
        .iter()
        .map(|c| (scene.case_duration_s(c) / scene.sim.dt_s + 1e-9).floor() as u64 + 1)
        .sum();
    per_controller * scene.controller.len() as u64
}

/// Designs every controller of a scene from an identification outcome.
///
/// # Errors
/// As [`design_controller`].
pub fn design_all(scene: &Scene, ident: &IdentOutcome) -> Result<Vec<Designed>> {
    scene
        .controller
        .iter()
        .enumerate()
        .map(|(i, c)| design_controller(c, i, ident))
        .collect()
}

/// Runs a whole scene: identify, design, every (controller, case) in closed loop, metrics,
/// expectations. Writing the log is [`log::write`].
///
/// # Errors
/// Plant, identification, design or construction failures (a diverging loop is a result).
pub fn run_scene(scene: &Scene, options: &RunOptions<'_>) -> Result<SceneReport> {
    let backend = options.backend.unwrap_or(scene.sim.backend);
    let ident = identify(scene, backend)?;
    let designs = design_all(scene, &ident)?;
    let params = plant_params(scene)?;
    let jobs: Vec<(usize, usize)> = (0..designs.len())
        .flat_map(|c| (0..scene.case.len()).map(move |k| (c, k)))
        .collect();
    let results: Vec<Mutex<Option<Result<RunResult>>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let stopped = || options.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let worker = || {
        loop {
            let j = next.fetch_add(1, Ordering::Relaxed);
            let Some(&(c, k)) = jobs.get(j) else { break };
            if stopped() {
                break;
            }
            let r = run_case(
                scene,
                &params,
                backend,
                &designs[c],
                &scene.case[k],
                options,
            );
            if let Ok(mut slot) = results[j].lock() {
                *slot = Some(r);
            }
        }
    };
    let threads = options.threads.clamp(1, jobs.len().max(1));
    if threads == 1 {
        worker();
    } else {
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(worker);
            }
        });
    }
    let mut runs = Vec::with_capacity(jobs.len());
    let mut interrupted = false;
    for slot in results {
        let value = slot
            .into_inner()
            .map_err(|_| anyhow!("a simulation thread panicked"))?;
        match value {
            Some(r) => {
                let r = r?;
                interrupted |= r.interrupted;
                runs.push(r);
            }
            None => interrupted = true,
        }
    }
    if interrupted && !stopped() {
        bail!("a simulation did not complete");
    }
    let expectations = check_expectations(scene, &runs);
    Ok(SceneReport {
        ident,
        designs,
        runs,
        expectations,
        backend,
        interrupted,
    })
}

/// A model as the JSON object of `identify --json`: `gain`, `delay_s`, `motor`, `modes[]`.
#[must_use]
pub fn model_json(m: &PlantModel) -> Value {
    json!({
        "gain": m.gain,
        "delay_s": m.delay_s,
        "motor": {"freq_rad_s": m.motor.freq_rad_s, "damping": m.motor.damping},
        "modes": m.modes.iter().map(|f| json!({
            "antiresonance_rad_s": f.antiresonance_rad_s,
            "antiresonance_damping": f.antiresonance_damping,
            "resonance_rad_s": f.resonance_rad_s,
            "resonance_damping": f.resonance_damping,
        })).collect::<Vec<_>>(),
    })
}

/// `(identified − nominal)/|nominal|` in the shape of [`model_json`] (the first
/// `min(len)` modes; a zero nominal value gives `null`).
#[must_use]
pub fn relative_error_json(identified: &PlantModel, nominal: &PlantModel) -> Value {
    let rel = |a: f64, b: f64| num(Some((a - b) / b.abs()).filter(|_| b != 0.0));
    json!({
        "gain": rel(identified.gain, nominal.gain),
        "delay_s": rel(identified.delay_s, nominal.delay_s),
        "motor": {
            "freq_rad_s": rel(identified.motor.freq_rad_s, nominal.motor.freq_rad_s),
            "damping": rel(identified.motor.damping, nominal.motor.damping),
        },
        "modes": identified.modes.iter().zip(&nominal.modes).map(|(a, b)| json!({
            "antiresonance_rad_s": rel(a.antiresonance_rad_s, b.antiresonance_rad_s),
            "antiresonance_damping": rel(a.antiresonance_damping, b.antiresonance_damping),
            "resonance_rad_s": rel(a.resonance_rad_s, b.resonance_rad_s),
            "resonance_damping": rel(a.resonance_damping, b.resonance_damping),
        })).collect::<Vec<_>>(),
    })
}

/// `nominal`, `identified` (the nominal model when no experiment ran) and `relative_error`.
#[must_use]
pub fn identification_json(ident: &IdentOutcome) -> Value {
    let identified = ident.identified_model();
    json!({
        "nominal": model_json(&ident.nominal),
        "identified": model_json(identified),
        "relative_error": relative_error_json(identified, &ident.nominal),
        "experiment": ident.identified.is_some(),
    })
}

/// A design as JSON: the model, `b`, `c`, `d`, prefilter / tuning, margins, stability.
#[must_use]
pub fn design_json(d: &Designed) -> Value {
    let m = &d.margins;
    let specific = match &d.kind {
        DesignKind::Proposed(s) => json!({
            "kind": "proposed",
            "a": s.params().a, "e": s.params().e, "f": s.params().f,
            "disturbance_freq_rad_s": s.disturbance_freq_rad_s(),
            "epsilon_s": s.epsilon_s(),
            "b": s.b(), "c": s.c(), "d": s.d(),
            "prefilter_tau_s": num(s.prefilter_tau_s()),
        }),
        DesignKind::Baseline(t) => json!({
            "kind": "baseline",
            "kv": t.kv, "theta_s": t.theta_s, "tr_s": t.tr_s, "k0": t.k0, "td_s": t.td_s, "n": t.n,
        }),
    };
    json!({
        "name": d.name,
        "design": specific,
        "model": model_json(&d.model),
        "ignore_flexible_modes": d.ignores_flexible_modes,
        "torque_limit_nm": num(d.torque_limit_nm),
        "margins": {
            "gain": num(m.gm()),
            "gain_db": num(m.gm_db()),
            "phase_deg": num(m.pm_deg()),
            "delay_s": num(m.dm_s()),
            "vector": num(Some(m.vector_margin)),
        },
        "stable": d.stability.is_stable(),
        "unstable_poles": d.stability.unstable_poles,
    })
}

/// A run as the JSON object of `run --json` (`runs[]`).
#[must_use]
pub fn run_json(r: &RunResult) -> Value {
    let m = &r.metrics;
    json!({
        "controller": r.controller,
        "case": r.case,
        "stable": r.stable,
        "settling_time_s": num(m.settling_time_s),
        "overshoot_pct": num(m.overshoot_pct),
        "rise_time_s": num(m.rise_time_s),
        "iae": num(m.iae),
        "disturbance_peak": num(m.disturbance_peak),
        "disturbance_peak_time_s": num(m.disturbance_peak_time_s),
        "recovery_time_s": num(m.recovery_time_s),
        "disturbance_residual": if r.kind == CaseKind::Step { Value::Null } else { num(m.residual) },
        "residual": num(m.residual),
        "diverged": r.diverged.is_some(),
        "diverged_at_s": num(r.diverged.map(|d| d.0)),
        "growing": r.growing,
        "interrupted": r.interrupted,
    })
}

/// An expectation as JSON (`name`, `limit`, `value`, `ok`).
#[must_use]
pub fn expectation_json(e: &Expectation) -> Value {
    json!({"name": e.name, "limit": e.limit, "value": e.value, "ok": e.ok})
}
