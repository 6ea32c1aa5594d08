//! `[[controller]]` → [`ControllerPlan`]: names unique, the model source and its overrides,
//! the kind's own parameters with their defaults (from [`flexarm_control::design`] and
//! [`flexarm_control::baseline`]). The designs are checked by the design stage, not here.

use flexarm_control::design::{
    DEFAULT_A, DEFAULT_DISTURBANCE_FREQ_RAD_S, DEFAULT_E, DEFAULT_EPSILON_S, DEFAULT_F,
    Prefilter as DesignPrefilter,
};
use flexarm_control::realtime::{ContinuousLti, LtiSpec, PidSpec};
use flexarm_control::{Error as ControlError, FlexMode, PlantModel, PolePair};

use super::custom::ExternalPlan;

use super::checks::{non_negative, open_unit, opt, positive, required};
use crate::scene::{
    Controller, ControllerKind, FieldPath, IdentMode, Issue, ModelSource, Prefilter, Scene,
};

/// Where a controller's model comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelPlan {
    /// The identified model (the scene runs an experiment).
    Identified,
    /// The plant's nominal model.
    Nominal,
    /// The scene's explicit model (`gain_hat`, `delay_hat_s`, `motor_*`, `flexible_modes`).
    Explicit(PlantModel),
}

/// The proposed design's parameters, defaults filled in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProposedTuning {
    /// Pole `a`.
    pub a: f64,
    /// `e` of `s² + e s + f`.
    pub e: f64,
    /// `f` of `s² + e s + f`.
    pub f: f64,
    /// Rejected disturbance frequency ωd (rad/s).
    pub disturbance_freq_rad_s: f64,
    /// Roll-off ε of `R̂ε⁻¹` (s).
    pub epsilon_s: f64,
    /// The prefilter.
    pub prefilter: DesignPrefilter,
}

/// The baseline's overrides of its default tuning (`None`: the default for the model).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaselineOverrides {
    /// Set-point time constant Tr (s).
    pub tr_s: Option<f64>,
    /// Disturbance-loop gain K0.
    pub k0: Option<f64>,
    /// Derivative time (s).
    pub td_s: Option<f64>,
    /// Derivative filter ratio N.
    pub n: Option<f64>,
}

/// A user's linear controller (`transfer_function`, `state_space`).
#[derive(Debug, Clone, PartialEq)]
pub enum LtiPlan {
    /// Continuous coefficients, discretised at the run's `dt`.
    Continuous(ContinuousLti),
    /// Discrete coefficients at `sim.dt_s`.
    Discrete(LtiSpec),
}

/// What to design.
#[derive(Debug, Clone, PartialEq)]
pub enum Tuning {
    /// The paper's design.
    Proposed(ProposedTuning),
    /// The reconstructed Mataušek–Micić baseline.
    Baseline(BaselineOverrides),
    /// A PID (`kind = "pid"`).
    Pid(PidSpec),
    /// A transfer function or a state space.
    Lti(LtiPlan),
    /// A program over a pipe (`kind = "external"`).
    External(ExternalPlan),
}

/// One controller of the scene, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerPlan {
    /// Its index in the scene (`controller[i]`).
    pub index: usize,
    /// Unique name.
    pub name: String,
    /// Model source.
    pub model: ModelPlan,
    /// Override of the model gain K̂.
    pub gain_hat: Option<f64>,
    /// Override of the model delay T̂d (s).
    pub delay_hat_s: Option<f64>,
    /// Design with `R̂ = 1`.
    pub ignore_flexible_modes: bool,
    /// Controller torque limit (N·m).
    pub torque_limit_nm: Option<f64>,
    /// The kind and its parameters.
    pub tuning: Tuning,
    /// `tune = { … }`: tune the proposed design before the run.
    pub tune: Option<super::TunePlan>,
}

/// The band whose modes the proposed design's `R̂0` models (the design and the tuner reduce
/// the model to it) and over which an omitted (over-damped) mode's effect on `R0` is
/// reported (rad/s): well above every loop crossover of the shipped designs (a few rad/s)
/// and below the arm's first flexible mode of the paper (115 rad/s).
pub const DESIGN_BAND_RAD_S: f64 = 100.0;

impl ControllerPlan {
    /// The model this controller is designed from, given the identified one (or `None` when
    /// no experiment ran): its source, then `gain_hat` / `delay_hat_s`.
    #[must_use]
    pub fn design_model(
        &self,
        nominal: &PlantModel,
        identified: Option<&PlantModel>,
    ) -> PlantModel {
        let mut model = match &self.model {
            ModelPlan::Identified => identified.unwrap_or(nominal).clone(),
            ModelPlan::Nominal => nominal.clone(),
            ModelPlan::Explicit(m) => m.clone(),
        };
        if let Some(k) = self.gain_hat {
            model.gain = k;
        }
        if let Some(td) = self.delay_hat_s {
            model.delay_s = td;
        }
        model
    }

    /// The scene field a control-crate parameter error is about.
    #[must_use]
    pub fn field_of(&self, error: &ControlError) -> FieldPath {
        let p = FieldPath::key("controller").index(self.index);
        let ControlError::InvalidParameter { name, .. } = error else {
            return p;
        };
        let field = match name.as_str() {
            "a"
            | "e"
            | "f"
            | "disturbance_freq_rad_s"
            | "epsilon_s"
            | "tr_s"
            | "k0"
            | "td_s"
            | "n"
            | "torque_limit_nm"
            | "kp"
            | "ki"
            | "kd"
            | "tf_s"
            | "tt_s"
            | "num"
            | "den"
            | "delay_s"
            | "b"
            | "c"
            | "d" => name.as_str(),
            // Not overridden: the model's value, i.e. the plant's (the arm's gain, the delays).
            "gain_hat" | "kv" if self.gain_hat.is_none() => return FieldPath::key("arm"),
            "delay_hat_s" | "theta_s" if self.delay_hat_s.is_none() => {
                return FieldPath::key("delay");
            }
            "gain_hat" | "kv" => "gain_hat",
            "delay_hat_s" | "theta_s" => "delay_hat_s",
            "tau_s" | "prefilter_tau_s" => "prefilter",
            _ => return p,
        };
        p.then(field)
    }
}

fn plan_of(
    c: &Controller,
    index: usize,
    nominal: &PlantModel,
    dt_s: f64,
) -> Result<ControllerPlan, Issue> {
    let model = match c.model {
        ModelSource::Identified => ModelPlan::Identified,
        ModelSource::Nominal => ModelPlan::Nominal,
        ModelSource::Explicit => ModelPlan::Explicit(PlantModel {
            gain: c.gain_hat.unwrap_or(nominal.gain),
            delay_s: c.delay_hat_s.unwrap_or(nominal.delay_s),
            motor: PolePair {
                freq_rad_s: c.motor_freq_rad_s.unwrap_or(nominal.motor.freq_rad_s),
                damping: c.motor_damping.unwrap_or(nominal.motor.damping),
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
        }),
    };
    let tuning = match c.kind {
        ControllerKind::Proposed => Tuning::Proposed(ProposedTuning {
            a: super::custom::proposed_a(c, index)?.unwrap_or(DEFAULT_A),
            e: c.e.unwrap_or(DEFAULT_E),
            f: c.f.unwrap_or(DEFAULT_F),
            disturbance_freq_rad_s: c
                .disturbance_freq_rad_s
                .unwrap_or(DEFAULT_DISTURBANCE_FREQ_RAD_S),
            epsilon_s: c.epsilon_s.unwrap_or(DEFAULT_EPSILON_S),
            prefilter: c.prefilter,
        }),
        ControllerKind::Baseline => Tuning::Baseline(BaselineOverrides {
            tr_s: c.tr_s,
            k0: c.k0,
            td_s: c.td_s,
            n: c.n,
        }),
        _ => super::custom::tuning(c, index, dt_s)?,
    };
    Ok(ControllerPlan {
        index,
        name: c.name.clone(),
        model,
        gain_hat: c.gain_hat,
        delay_hat_s: c.delay_hat_s,
        ignore_flexible_modes: c.ignore_flexible_modes,
        torque_limit_nm: c.torque_limit_nm,
        tuning,
        tune: None,
    })
}

pub(super) fn plans(scene: &Scene, nominal: &PlantModel) -> Result<Vec<ControllerPlan>, Issue> {
    let this = scene;
    let mut out = Vec::with_capacity(this.controller.len());
    if this.controller.is_empty() {
        return Err(Issue::new(
            FieldPath::key("controller"),
            "at least one [[controller]] is required",
        ));
    }
    for (i, c) in this.controller.iter().enumerate() {
        let p = |f: &str| FieldPath::key("controller").index(i).then(f);
        super::checks::name(&c.name, p("name"))?;
        if this.controller[..i].iter().any(|o| o.name == c.name) {
            return Err(Issue::new(
                p("name"),
                format!(
                    "`{}` is used by an earlier controller; names must be unique",
                    c.name
                ),
            ));
        }
        match c.model {
            ModelSource::Identified if this.identification.mode != IdentMode::Experiment => {
                return Err(Issue::new(
                    p("model"),
                    "\"identified\" needs [identification] mode = \"experiment\"; use \"nominal\" or \"explicit\" otherwise",
                ));
            }
            ModelSource::Explicit => {
                // The drive pair defaults to the nominal model's (the scene's [motor]).
                required(c.gain_hat, p("gain_hat"))?;
                required(c.delay_hat_s, p("delay_hat_s"))?;
            }
            _ => {
                for (field, set) in [
                    ("motor_freq_rad_s", c.motor_freq_rad_s.is_some()),
                    ("motor_damping", c.motor_damping.is_some()),
                    ("flexible_modes", c.flexible_modes.is_some()),
                ] {
                    if set {
                        return Err(Issue::new(p(field), "applies to model = \"explicit\" only"));
                    }
                }
            }
        }
        opt(c.gain_hat, p("gain_hat"), positive)?;
        opt(c.delay_hat_s, p("delay_hat_s"), non_negative)?;
        opt(c.motor_freq_rad_s, p("motor_freq_rad_s"), positive)?;
        opt(c.motor_damping, p("motor_damping"), open_unit)?;
        if let Some(modes) = &c.flexible_modes {
            // Anti-resonances and resonances interlace, ω̃1 < ω1 < ω̃2 < ω2 < … (a collocated
            // chain's property); the drive pair may sit anywhere.
            let mut previous = 0.0;
            for (k, md) in modes.iter().enumerate() {
                let q = |f: &str| {
                    FieldPath::key("controller")
                        .index(i)
                        .then("flexible_modes")
                        .index(k)
                        .then(f)
                };
                if !(md.antiresonance_rad_s.is_finite() && md.antiresonance_rad_s > previous) {
                    return Err(Issue::new(
                        q("antiresonance_rad_s"),
                        format!(
                            "is {}; must be > {} (the previous mode's resonance: modes interlace)",
                            flexarm_control::check::Num(md.antiresonance_rad_s),
                            flexarm_control::check::Num(previous)
                        ),
                    ));
                }
                if !(md.resonance_rad_s.is_finite() && md.resonance_rad_s > md.antiresonance_rad_s)
                {
                    return Err(Issue::new(
                        q("resonance_rad_s"),
                        format!(
                            "is {}; must be > its anti-resonance {}",
                            flexarm_control::check::Num(md.resonance_rad_s),
                            flexarm_control::check::Num(md.antiresonance_rad_s)
                        ),
                    ));
                }
                // ζ ≥ 1 is an over-damped pair (two real roots), which the model represents.
                positive(md.antiresonance_damping, q("antiresonance_damping"))?;
                positive(md.resonance_damping, q("resonance_damping"))?;
                previous = md.resonance_rad_s;
            }
        }
        opt(c.torque_limit_nm, p("torque_limit_nm"), positive)?;
        super::custom::refuse_foreign_fields(c, i)?;
        if !matches!(c.kind, ControllerKind::Proposed | ControllerKind::Baseline) {
            out.push(plan_of(c, i, nominal, this.sim.dt_s)?);
            continue;
        }
        let proposed_only = [
            ("a", super::custom::proposed_a(c, i)?),
            ("e", c.e),
            ("f", c.f),
            ("disturbance_freq_rad_s", c.disturbance_freq_rad_s),
            ("epsilon_s", c.epsilon_s),
        ];
        let baseline_only = [("tr_s", c.tr_s), ("k0", c.k0), ("td_s", c.td_s), ("n", c.n)];
        let (own, other, other_kind) = match c.kind {
            ControllerKind::Proposed => (&proposed_only[..], &baseline_only[..], "baseline"),
            _ => (&baseline_only[..], &proposed_only[..], "proposed"),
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
        if let Prefilter::TimeConstant { tau_s } = c.prefilter {
            positive(tau_s, p("prefilter"))?;
        }
        let mut planned = plan_of(c, i, nominal, this.sim.dt_s)?;
        if let Some(t) = &c.tune {
            if c.kind != ControllerKind::Proposed {
                return Err(Issue::new(p("tune"), "applies to kind = \"proposed\" only"));
            }
            planned.tune = Some(super::tune::tune_plan(
                t,
                &p("tune"),
                nominal.delay_s,
                this.sim.dt_s,
            )?);
        }
        out.push(planned);
    }
    Ok(out)
}
