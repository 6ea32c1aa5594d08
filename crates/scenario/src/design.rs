//! Designing a planned controller: the model (identified, nominal or explicit, with the
//! overrides) → the paper's design or the baseline's tuning → the feedback controller's
//! open loop on the plant's nominal model → margins and stability verdict (exact delay).
//!
//! ```text
//! ControllerPlan ─ design_model(nominal, identified) ─▶ PlantModel
//!   ├ Tuning::Proposed ─ DesignParams ─▶ SmithDesign ─ c1() ─┐
//!   └ Tuning::Baseline ─ BaselineTuning ─ feedback_controller() ─┤
//!                          OpenLoop::from_plant(nominal, C) ◀────┘ ─▶ Margins, Stability
//!   ├ Tuning::Pid ─ PidSpec ─ C(s) = kp + ki/s + kd s/(1 + tf s) ───────┘
//!   ├ Tuning::Lti continuous ─ C(s) e^{−delay s} ───────────────────────┘
//!   ├ Tuning::Lti discrete ─ C(q) ─ analysis::discrete_block_loop (sampled loop, exact ZOH;
//!   │                        verdict and spectral radius from the closed-loop matrix)
//!   └ Tuning::External ─ no model of the program: no analysis (runs only)
//! ```

use std::sync::atomic::AtomicBool;

use flexarm_control::analysis::discrete_block_loop;
use flexarm_control::analysis::{
    LoopStep, Margins, OpenLoop, SampledBand, Stability, check_admissible, loop_analysis,
    omission_certificate, sampled_band,
};
use flexarm_control::design::{DesignParams, R0Hat, SmithDesign};
use flexarm_control::realtime::{
    ContinuousLti, DiscreteBaseline, DiscreteLti, DiscretePid, DiscreteSmith, LtiSpec, PidSpec,
    RealTimeController, SmithSpec,
};
use flexarm_control::reduction::{OmittedMode, design_modes};
use flexarm_control::{BaselineTuning, DelayTf, PlantModel};
use flexarm_export::ExportSpec;
use flexarm_external::{ExternalController, ExternalSpec};

use crate::error::{Error, Result};
use crate::plan::{ControllerPlan, DESIGN_BAND_RAD_S, ExternalPlan, LtiPlan, Tuning};
use crate::tune::Tuned;
use crate::verdict::LoopVerdict;

/// What a controller was designed as.
#[derive(Debug, Clone)]
pub enum DesignKind {
    /// The paper's design.
    Proposed(Box<SmithDesign>),
    /// The reconstructed baseline.
    Baseline(BaselineTuning),
    /// A PID.
    Pid(PidSpec),
    /// A continuous transfer function or state space (discretised at the run's `dt`).
    ContinuousLti(ContinuousLti),
    /// A discrete transfer function or state space.
    DiscreteLti(LtiSpec),
    /// A program over a pipe.
    External(ExternalPlan),
}

impl DesignKind {
    /// The scene's name of the kind.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            Self::Proposed(_) => "proposed",
            Self::Baseline(_) => "baseline",
            Self::Pid(_) => "pid",
            Self::ContinuousLti(_) | Self::DiscreteLti(_) => "lti",
            Self::External(_) => "external",
        }
    }
}

/// The feedback loop of a controller on the plant's nominal model (exact delay).
#[derive(Debug, Clone)]
pub struct LoopAnalysis {
    /// The loop: `P·C` for a continuous controller; for a discrete one, the sampled loop
    /// `Pd(q)·C(q)` with `q = e^{−s dt}` (its frequency response is periodic beyond
    /// Nyquist).
    pub open_loop: OpenLoop,
    /// Margins of that loop (for a discrete controller below the Nyquist frequency).
    pub margins: Margins,
    /// Closed-loop stability verdict of that loop.
    pub stability: Stability,
    /// Whether this is the sampled loop of a discrete controller.
    pub sampled: bool,
    /// Modes of the nominal model replaced by 1 for the verdict (plants with many modes;
    /// `flexarm_control::analysis::plant_verdict`), empty when it saw the full plant.
    pub verdict_replaced_modes: Vec<usize>,
    /// The small-gain certificate `max |T_r|·|F − 1|` (< 1) of that replacement.
    pub verdict_certificate: Option<f64>,
    /// The modes above the Nyquist frequency left out of this (continuous) loop's plant, with
    /// the certificate that its verdict holds for the full plant; `None` when the loop has
    /// the whole nominal model.
    pub omitted_above_nyquist: Option<AboveNyquist>,
}

// Here rather than in `verdict.rs`, which knows only the control crate's `Stability`.
impl LoopVerdict {
    /// The verdict of a design's loop on the nominal model.
    #[must_use]
    pub fn of_analysis(a: &LoopAnalysis) -> Self {
        Self::of(&a.stability, a.sampled)
    }
}

/// The nominal modes a loop's analysis left out because they lie above the Nyquist
/// frequency (`flexarm_control::analysis::sampled_band`).
#[derive(Debug, Clone)]
pub struct AboveNyquist {
    /// What was omitted, and its effect below Nyquist.
    pub band: SampledBand,
    /// `max_ω |T_r(jω)|·|F(jω) − 1|` (< 1): the verdict on the reduced plant holds for the
    /// full one.
    pub certificate: f64,
}

impl AboveNyquist {
    /// The note printed by `check`, `identify` and `run` and written to the JSON.
    #[must_use]
    pub fn note(&self) -> String {
        format!(
            "{}; the stability verdict holds for the full plant by small gain (max |T|·|F − 1| \
             = {:.3e} < 1)",
            self.band, self.certificate
        )
    }
}

impl LoopAnalysis {
    /// The sampled loop's spectral radius (largest closed-loop `|z|`) as the tables print
    /// it: enough digits that its distance from 1 shows (at least 6 decimals); `None` for a
    /// continuous loop.
    #[must_use]
    pub fn spectral_radius_text(&self) -> Option<String> {
        self.stability.spectral_radius.map(|r| {
            let gap = (1.0 - r).abs();
            let digits = if gap > 0.0 {
                ((-gap.log10()).ceil() as usize + 2).clamp(6, 15)
            } else {
                15
            };
            format!("{r:.digits$}")
        })
    }
}

/// One designed controller with its analysis on the nominal model.
#[derive(Debug, Clone)]
pub struct ControllerDesign {
    /// Name from the scene.
    pub name: String,
    /// The model it was designed from, after the overrides.
    pub model: PlantModel,
    /// Whether the design ignores the motor pair and the flexible modes (`R̂ = 1`).
    pub ignores_flexible_modes: bool,
    /// Indices (in `model.modes`) of the modes `R̂0` models.
    pub design_modes: Vec<usize>,
    /// The modes `R̂0` leaves out (over-damped), each with its effect on `R0` below
    /// [`DESIGN_BAND_RAD_S`].
    pub omitted_modes: Vec<OmittedMode>,
    /// The design.
    pub kind: DesignKind,
    /// Controller torque limit (N·m).
    pub torque_limit_nm: Option<f64>,
    /// The feedback controller's loop on the plant's nominal model (exact delay): what the
    /// margins, the stability verdict and the report's figures are computed from. `None`
    /// for an external controller (a program has no model to analyse).
    pub analysis: Option<LoopAnalysis>,
    /// When the scene asked for tuning (`tune = { … }`): the search's result.
    pub tuned: Option<Box<Tuned>>,
}

impl ControllerDesign {
    /// A fresh discrete controller at `dt_s`.
    ///
    /// # Errors
    /// [`Error::Control`] for a design that cannot be realised at `dt_s`.
    pub fn controller(&self, dt_s: f64) -> Result<Box<dyn RealTimeController + Send>> {
        self.controller_in(dt_s, None, None)
    }

    /// Whether the analysis says the nominal loop is stable (`true` without an analysis).
    #[must_use]
    pub fn nominally_stable(&self) -> bool {
        self.analysis
            .as_ref()
            .is_none_or(|a| a.stability.is_stable())
    }

    /// A fresh discrete controller at `dt_s`; an external controller's program is started
    /// (in `external_dir`) only when `external_dir` is given, i.e. the user allowed it, and
    /// its waits on the program give up when `stop` is raised.
    ///
    /// # Errors
    /// As [`Self::controller`]; [`Error::ExternalNotAllowed`] for an external controller
    /// without `external_dir`; [`Error::External`] when its program does not start.
    pub fn controller_in<'a>(
        &self,
        dt_s: f64,
        external_dir: Option<&std::path::Path>,
        stop: Option<&'a AtomicBool>,
    ) -> Result<Box<dyn RealTimeController + Send + 'a>> {
        Ok(match &self.kind {
            DesignKind::Proposed(d) => Box::new(self.smith(d, dt_s)?),
            DesignKind::Baseline(t) => Box::new(self.baseline(t, dt_s)?),
            DesignKind::Pid(p) => Box::new(
                DiscretePid::new(p, dt_s).map_err(|e| Error::control(self.context(dt_s), e))?,
            ),
            DesignKind::ContinuousLti(c) => Box::new(
                c.discretise(dt_s)
                    .and_then(|s| DiscreteLti::new(&s))
                    .map_err(|e| Error::control(self.context(dt_s), e))?,
            ),
            DesignKind::DiscreteLti(s) => {
                if (s.dt_s - dt_s).abs() > 1e-12 * dt_s {
                    return Err(Error::control(
                        self.context(dt_s),
                        flexarm_control::Error::invalid(
                            "dt_s",
                            dt_s,
                            format!(
                                "the dt_s = {} its discrete coefficients were given for",
                                s.dt_s
                            ),
                        ),
                    ));
                }
                Box::new(DiscreteLti::new(s).map_err(|e| Error::control(self.context(dt_s), e))?)
            }
            DesignKind::External(x) => {
                let Some(dir) = external_dir else {
                    return Err(Error::ExternalNotAllowed {
                        controller: self.name.clone(),
                        command: x.command_line(),
                    });
                };
                let spec = ExternalSpec {
                    command: x.command.clone(),
                    timeout_s: x.timeout_s,
                    dir: dir.to_path_buf(),
                };
                Box::new(
                    ExternalController::start(&self.name, &spec, dt_s, stop).map_err(|e| {
                        Error::External {
                            message: e.to_string(),
                        }
                    })?,
                )
            }
        })
    }

    /// What an error of the control crate at `dt_s` is about (the controller and `dt_s`).
    fn context(&self, dt_s: f64) -> String {
        format!("controller `{}` at dt_s = {dt_s}", self.name)
    }

    /// The proposed design's discrete controller at `dt_s`, as the run steps it.
    fn smith(&self, d: &SmithDesign, dt_s: f64) -> Result<DiscreteSmith> {
        DiscreteSmith::new(
            &SmithSpec::from_design(d).with_torque_limit(self.torque_limit_nm),
            dt_s,
        )
        .map_err(|e| Error::control(self.context(dt_s), e))
    }

    /// The baseline's discrete controller at `dt_s`, as the run steps it.
    fn baseline(&self, t: &BaselineTuning, dt_s: f64) -> Result<DiscreteBaseline> {
        DiscreteBaseline::new(t, dt_s, self.torque_limit_nm)
            .map_err(|e| Error::control(self.context(dt_s), e))
    }

    /// The discrete controller's specification at `dt_s` (a PID's as its own type, the
    /// built-in designs' block by block): what `flexarm export` writes. `None` for an
    /// external program.
    ///
    /// # Errors
    /// As [`Self::controller`].
    pub fn discrete_spec(&self, dt_s: f64) -> Result<Option<ExportSpec>> {
        Ok(match &self.kind {
            DesignKind::Proposed(d) => {
                Some(ExportSpec::Proposed(self.smith(d, dt_s)?.to_discrete()))
            }
            DesignKind::Baseline(t) => {
                Some(ExportSpec::Baseline(self.baseline(t, dt_s)?.to_discrete()))
            }
            DesignKind::Pid(p) => {
                p.coefficients(dt_s)
                    .map_err(|e| Error::control(self.context(dt_s), e))?;
                Some(ExportSpec::Pid(*p))
            }
            DesignKind::ContinuousLti(c) => Some(ExportSpec::Lti(
                c.discretise(dt_s)
                    .map_err(|e| Error::control(self.context(dt_s), e))?,
            )),
            DesignKind::DiscreteLti(s) => Some(ExportSpec::Lti(s.clone())),
            DesignKind::External(_) => None,
        })
    }

    /// The feedback controller `C(s)` whose loop with the plant is analysed (the proposed
    /// design's `C1`, the baseline's equivalent feedback controller).
    ///
    /// # Errors
    /// [`Error::Control`] when the baseline's feedback controller cannot be formed.
    pub fn feedback(&self) -> Result<DelayTf> {
        let ctx = || format!("controller `{}`", self.name);
        match &self.kind {
            DesignKind::Proposed(d) => Ok(d.c1()),
            DesignKind::Baseline(t) => t.feedback_controller().map_err(|e| Error::control(ctx(), e)),
            DesignKind::Pid(p) => p.feedback().map_err(|e| Error::control(ctx(), e)),
            DesignKind::ContinuousLti(c) => c.feedback().map_err(|e| Error::control(ctx(), e)),
            DesignKind::DiscreteLti(_) | DesignKind::External(_) => Err(Error::control(
                ctx(),
                flexarm_control::Error::Infeasible {
                    reason: "a discrete or external controller has no continuous feedback transfer function".into(),
                },
            )),
        }
    }
}

/// Designs one planned controller from its model and analyses it on `nominal`, as the loop
/// sampled every `dt_s` sees it: a continuous controller's loop without the nominal modes
/// above the Nyquist frequency `π/dt_s` when [`sampled_band`] omits them and the small-gain
/// certificate holds (else on the whole nominal model, as the admissibility check allows).
///
/// # Errors
/// [`Error::Control`] naming the controller and, where known, the scene field: a design the
/// control crate refuses (the exact-delay analysis's admissibility among them), or a failed
/// analysis.
pub fn design_controller(
    c: &ControllerPlan,
    nominal: &PlantModel,
    identified: Option<&PlantModel>,
    dt_s: f64,
) -> Result<ControllerDesign> {
    let ctx = || format!("controller[{}] `{}`", c.index, c.name);
    let fail = |what: &str, e: flexarm_control::Error| Error::Control {
        context: format!("{}{what}", ctx()),
        field: Some(c.field_of(&e)),
        cause: e,
    };
    let model = c.design_model(nominal, identified);
    // The plant the sampled loop resolves: the nominal modes above Nyquist left out.
    let band = sampled_band(nominal, dt_s).map_err(|e| fail(": the sampled band", e))?;
    // Only the proposed design models R0, and only when it does not ignore the modes.
    let models_r0 = matches!(c.tuning, Tuning::Proposed(_)) && !c.ignore_flexible_modes;
    let reduced = if models_r0 {
        Some(design_modes(&model, DESIGN_BAND_RAD_S).map_err(|e| fail(": model", e))?)
    } else {
        None
    };
    let (kind, feedback) = match &c.tuning {
        Tuning::Proposed(p) => {
            let p = *p;
            let params = DesignParams {
                a: p.a,
                e: p.e,
                f: p.f,
                disturbance_freq_rad_s: p.disturbance_freq_rad_s,
                gain_hat: model.gain,
                delay_hat_s: model.delay_s,
                r0_hat: reduced.as_ref().map(|r| R0Hat::from_model(&r.model)),
                epsilon_s: p.epsilon_s,
                prefilter: p.prefilter,
            };
            // Refuse what the exact-delay analysis cannot bound (named parameter and limit),
            // on the plant the analysed loop has.
            check_admissible(&params, &band.model).map_err(|e| fail("", e))?;
            let design = SmithDesign::new(&params).map_err(|e| fail("", e))?;
            let c1 = design.c1();
            (DesignKind::Proposed(Box::new(design)), Some(c1))
        }
        Tuning::Baseline(o) => {
            let o = *o;
            let mut t =
                BaselineTuning::default_for(model.gain, model.delay_s).map_err(|e| fail("", e))?;
            if let Some(v) = o.tr_s {
                t.tr_s = v;
            }
            if let Some(v) = o.k0 {
                t.k0 = v;
            }
            if let Some(v) = o.td_s {
                t.td_s = v;
            }
            if let Some(v) = o.n {
                t.n = v;
            }
            let fb = t.feedback_controller().map_err(|e| fail("", e))?;
            (DesignKind::Baseline(t), Some(fb))
        }
        Tuning::Pid(p) => (
            DesignKind::Pid(*p),
            Some(p.feedback().map_err(|e| fail("", e))?),
        ),
        Tuning::Lti(LtiPlan::Continuous(l)) => (
            DesignKind::ContinuousLti(l.clone()),
            Some(l.feedback().map_err(|e| fail("", e))?),
        ),
        Tuning::Lti(LtiPlan::Discrete(s)) => (DesignKind::DiscreteLti(s.clone()), None),
        Tuning::External(x) => (DesignKind::External(x.clone()), None),
    };
    let analysis = match (&kind, feedback) {
        (_, Some(feedback)) => {
            let reduced = continuous_loop(&band.model, &feedback).map_err(|(w, e)| fail(w, e))?;
            let certificate = omission_certificate(&band, &feedback);
            if !band.omits() {
                Some(reduced)
            } else if certificate < 1.0 {
                Some(LoopAnalysis {
                    omitted_above_nyquist: Some(AboveNyquist {
                        band: band.clone(),
                        certificate,
                    }),
                    ..reduced
                })
            } else {
                // Not certified: the whole plant, within the limits the analysis resolves.
                if let DesignKind::Proposed(d) = &kind {
                    let why = format!(
                        " (its nominal modes above Nyquist stay in the analysed loop: the \
                         small-gain certificate of their omission is {certificate:.3e}, not < 1)"
                    );
                    check_admissible(d.params(), nominal).map_err(|e| fail(&why, e))?;
                }
                Some(continuous_loop(nominal, &feedback).map_err(|(w, e)| fail(w, e))?)
            }
        }
        (DesignKind::DiscreteLti(s), None) => {
            let (open_loop, seeds, stability) =
                discrete_block_loop(nominal, &s.feedback, s.delay_samples, s.dt_s)
                    .map_err(|e| fail(": sampled loop on the nominal model", e))?;
            let (margins, _evaluations) = open_loop
                .margins_adaptive(&seeds)
                .map_err(|e| fail(": margins", e))?;
            Some(LoopAnalysis {
                open_loop,
                margins,
                stability,
                sampled: true,
                verdict_replaced_modes: Vec::new(),
                verdict_certificate: None,
                omitted_above_nyquist: None,
            })
        }
        _ => None,
    };
    Ok(ControllerDesign {
        name: c.name.clone(),
        model,
        ignores_flexible_modes: c.ignore_flexible_modes,
        design_modes: reduced.as_ref().map_or_else(Vec::new, |r| r.kept.clone()),
        omitted_modes: reduced.map_or_else(Vec::new, |r| r.omitted),
        kind,
        torque_limit_nm: c.torque_limit_nm,
        analysis,
        tuned: None,
    })
}

/// The analysis of a continuous controller's loop with `plant`: margins (adaptive grid) and
/// the verdict (reduced and certified for many modes); the error with what failed.
fn continuous_loop(
    plant: &PlantModel,
    feedback: &DelayTf,
) -> std::result::Result<LoopAnalysis, (&'static str, flexarm_control::Error)> {
    let a = loop_analysis(plant, feedback).map_err(|(step, e)| {
        let what = match step {
            LoopStep::OpenLoop => ": open loop on the nominal model",
            LoopStep::Margins => ": margins",
            LoopStep::Verdict => ": stability verdict",
        };
        (what, e)
    })?;
    Ok(LoopAnalysis {
        open_loop: a.open_loop,
        margins: a.margins,
        stability: a.verdict.stability,
        sampled: false,
        verdict_replaced_modes: a.verdict.replaced_modes,
        verdict_certificate: a.verdict.certificate,
        omitted_above_nyquist: None,
    })
}
