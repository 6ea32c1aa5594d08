//! `flexarm design`: the paper's controller for `K̂/s · R̂0 · e^{-T̂d s}`, its exact-delay
//! analysis on a plant `K/s · R0 · e^{-Td s}`, and the set-point step of the discrete closed
//! loop on the linear (exact-ZOH) plant.
//!
//! ```text
//! flags ──validate──▶ DesignParams ──SmithDesign::new──▶ Q, C0, H
//!                                        │
//!        plant (K, Td, R0 of the paper) ─┼─▶ OpenLoop: crossings, GM/PM/DM/VM (adaptive grid),
//!                                        │            stability verdict
//!                                        └─▶ DiscreteSmith at dt on LinearLoop: settling, overshoot
//! ```

use anyhow::{Context, Result, bail};
use clap::Args;
use num_complex::Complex64;
use serde_json::{Value, json};

use flexarm_control::PlantModel;
use flexarm_control::analysis::{Margins, Stability, loop_analysis};
use flexarm_control::design::{DesignParams, Prefilter, R0Hat, SmithDesign};
use flexarm_control::metrics;
use flexarm_control::realtime::{DiscreteSmith, SmithSpec};
use flexarm_control::sim::{LinearLoop, Scenario};
use flexarm_scenario::verdict::LoopVerdict;

use crate::exit::EXIT_OK;

/// Default roll-off ε (s): [`flexarm_control::design::DEFAULT_EPSILON_S`].
pub const DEFAULT_EPSILON_S: f64 = flexarm_control::design::DEFAULT_EPSILON_S;

/// Phase crossings listed in the table before the rest are summarised (JSON lists all).
const TABLE_PHASE_CROSSINGS: usize = 6;

/// Flags of `flexarm design`.
#[derive(Debug, Args)]
#[command(allow_negative_numbers = true)]
pub struct DesignArgs {
    /// Model gain K̂ of the controller (> 0).
    #[arg(long = "gain", value_name = "K_HAT")]
    pub gain_hat: f64,
    /// Model delay T̂d of the controller (s, > 0).
    #[arg(long = "delay", value_name = "TD_HAT_S")]
    pub delay_hat_s: f64,
    /// Design parameter a (> 0): closed-loop double pole at −a.
    #[arg(long)]
    pub a: f64,
    /// Design parameter e (> 0) of the closed-loop pair s² + es + f.
    #[arg(long)]
    pub e: f64,
    /// Design parameter f (> 0) of the closed-loop pair s² + es + f.
    #[arg(long)]
    pub f: f64,
    /// Frequency ωd of the sinusoidal disturbance to reject (rad/s, > 0).
    #[arg(long = "disturbance-frequency", value_name = "RAD_S")]
    pub disturbance_freq_rad_s: f64,
    /// Plant gain K (default: K̂).
    #[arg(long)]
    pub plant_gain: Option<f64>,
    /// Plant delay Td (s; default: T̂d). Must be a whole number of samples of --dt.
    #[arg(long = "plant-delay", value_name = "TD_S")]
    pub plant_delay_s: Option<f64>,
    /// Prefilter time constant τ of H = 1/(1 + τs) (s, > 0; default: automatic, cancelling
    /// the fastest negative real zero of N_T).
    #[arg(
        long = "prefilter-tau",
        value_name = "TAU_S",
        conflicts_with = "no_prefilter"
    )]
    pub prefilter_tau_s: Option<f64>,
    /// No prefilter (H = 1).
    #[arg(long)]
    pub no_prefilter: bool,
    /// Ignore the flexible modes in the controller (R̂ε = 1); the plant keeps the paper's R0.
    #[arg(long)]
    pub ignore_flexible_modes: bool,
    /// Roll-off ε of the approximate inverse R̂0⁻¹/(1 + εs)² (s, in (0, 1/ω_max)). The paper
    /// analyses ε → 0; the default 0.1 ms keeps every margin within the paper's tolerances
    /// while the discrete controller stays realisable.
    #[arg(long = "epsilon", value_name = "EPSILON_S", default_value_t = DEFAULT_EPSILON_S)]
    pub epsilon_s: f64,
    /// Sample time of the discrete controller and the linear plant (s, > 0).
    #[arg(long = "dt", value_name = "DT_S", default_value_t = 0.001)]
    pub dt_s: f64,
    /// Length of the simulated set-point step (s, > 0; at most 1e7 samples of --dt).
    #[arg(long = "duration", value_name = "DURATION_S", default_value_t = 40.0)]
    pub duration_s: f64,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    pub json: bool,
}

/// The computed design and its analysis, everything the command prints.
#[derive(Debug)]
pub struct DesignReport {
    /// The design.
    pub design: SmithDesign,
    /// The plant it was analysed on.
    pub plant: PlantModel,
    /// Margins of the loop on that plant.
    pub margins: Margins,
    /// Closed-loop stability verdict.
    pub stability: Stability,
    /// 2 % settling time of the discrete set-point step (s), `None` if it never settles.
    pub settling_time_s: Option<f64>,
    /// Overshoot of that step (%).
    pub overshoot_pct: f64,
    /// Whether the discrete simulation diverged.
    pub diverged: bool,
}

/// Runs `flexarm design`.
///
/// # Errors
/// Invalid flags (with the field and its allowed range) or a failed design/analysis.
pub fn run(args: &DesignArgs) -> Result<u8> {
    let report = compute(args)?;
    if args.json {
        crate::outln!("{}", serde_json::to_string(&to_json(&report)?)?);
    } else {
        print_table(&report)?;
    }
    Ok(EXIT_OK)
}

/// Validates the flags and computes the design, its analysis and its set-point step.
///
/// # Errors
/// See [`run`].
pub fn compute(args: &DesignArgs) -> Result<DesignReport> {
    let nominal = PlantModel::paper();
    let r0_hat = (!args.ignore_flexible_modes).then(|| R0Hat::from_model(&nominal));
    let epsilon_s = args.epsilon_s;
    if r0_hat.is_some() && epsilon_s <= 0.0 {
        bail!(
            "--epsilon = {epsilon_s}: must be > 0 when the controller models the flexible modes \
             (the discrete controller needs a proper approximate inverse)"
        );
    }
    let prefilter = if args.no_prefilter {
        Prefilter::None
    } else if let Some(tau_s) = args.prefilter_tau_s {
        Prefilter::TimeConstant { tau_s }
    } else {
        Prefilter::Auto
    };
    let params = DesignParams {
        a: args.a,
        e: args.e,
        f: args.f,
        disturbance_freq_rad_s: args.disturbance_freq_rad_s,
        gain_hat: args.gain_hat,
        delay_hat_s: args.delay_hat_s,
        r0_hat,
        epsilon_s,
        prefilter,
    };
    let design = SmithDesign::new(&params).map_err(|e| flag_error(&e))?;
    let plant = PlantModel {
        gain: args.plant_gain.unwrap_or(args.gain_hat),
        delay_s: args.plant_delay_s.unwrap_or(args.delay_hat_s),
        ..nominal
    };
    plant.validate().map_err(|e| match &e {
        flexarm_control::Error::InvalidParameter { name, .. } if name == "gain" => {
            anyhow::anyhow!("--plant-gain: {e}")
        }
        _ => anyhow::anyhow!("--plant-delay: {e}"),
    })?;

    // The one sequence of every continuous loop: margins on the adaptive grid, then the verdict.
    let analysis = loop_analysis(&plant, &design.c1())
        .map_err(|(step, e)| anyhow::Error::new(e).context(step.to_string()))?;
    let margins = analysis.margins;
    let stability = analysis.verdict.stability;

    let mut controller = DiscreteSmith::new(&SmithSpec::from_design(&design), args.dt_s)
        .map_err(|e| anyhow::anyhow!("--dt: {e}"))?;
    let mut linear = LinearLoop::new(&plant, args.dt_s)
        .map_err(|e| anyhow::anyhow!("linear plant at --dt {}: {e}", args.dt_s))?;
    if !(args.duration_s.is_finite() && args.duration_s > 0.0) {
        bail!("--duration = {}: must be finite and > 0", args.duration_s);
    }
    // The scene's default closed-loop budget: every sample is kept (1e7 samples ≈ 1 GB).
    let max = flexarm_scenario::plan::budget::DEFAULT_MAX_SAMPLES;
    let samples = (args.duration_s / args.dt_s).ceil();
    if samples > max as f64 {
        bail!(
            "--duration = {} s at --dt = {} s is {samples:.3e} samples; at most {max} \
             (shorten --duration or lengthen --dt)",
            args.duration_s,
            args.dt_s
        );
    }
    let sim = linear
        .run(&mut controller, &Scenario::setpoint_step(args.duration_s))
        .context("set-point simulation")?;
    let diverged = sim.diverged();
    let (settling_time_s, overshoot_pct) = if diverged {
        (None, f64::NAN)
    } else {
        (
            metrics::settling_time_s(&sim.t_s, &sim.y, 1.0, 0.02)?,
            metrics::overshoot_pct(&sim.y, 0.0, 1.0)?,
        )
    };
    Ok(DesignReport {
        design,
        plant,
        margins,
        stability,
        settling_time_s,
        overshoot_pct,
        diverged,
    })
}

/// Names the command-line flag of a design parameter in its error.
fn flag_error(e: &flexarm_control::Error) -> anyhow::Error {
    let flag = match e {
        flexarm_control::Error::InvalidParameter { name, .. } => match name.as_str() {
            "gain_hat" => "--gain",
            "delay_hat_s" => "--delay",
            "a" => "--a",
            "e" => "--e",
            "f" => "--f",
            "disturbance_freq_rad_s" => "--disturbance-frequency",
            "epsilon_s" => "--epsilon",
            "prefilter.tau_s" => "--prefilter-tau",
            _ => "design",
        },
        _ => "design",
    };
    anyhow::anyhow!("{flag}: {e}")
}

fn complex_list(values: &[Complex64]) -> Value {
    Value::Array(values.iter().map(|z| json!([z.re, z.im])).collect())
}

/// `None` and non-finite values become JSON `null`.
fn num(x: Option<f64>) -> Value {
    match x {
        Some(v) if v.is_finite() => json!(v),
        _ => Value::Null,
    }
}

/// The report as the JSON object of `design --json`.
///
/// # Errors
/// Root-finding failures for the zeros/poles of `C0`.
pub fn to_json(r: &DesignReport) -> Result<Value> {
    let c0 = r.design.c0().zpk()?;
    let m = &r.margins;
    let mut crossings: Vec<(f64, Value)> = m
        .gain_crossings
        .iter()
        .map(|c| {
            (
                c.freq_rad_s,
                json!({"kind": "gain", "freq_rad_s": c.freq_rad_s, "margin": c.phase_margin_deg,
                       "margin_unit": "deg", "delay_margin_s": c.delay_margin_s}),
            )
        })
        .chain(m.phase_crossings.iter().map(|c| {
            (
                c.freq_rad_s,
                json!({"kind": "phase", "freq_rad_s": c.freq_rad_s, "margin": c.gain_margin,
                       "margin_unit": "ratio"}),
            )
        }))
        .collect();
    crossings.sort_by(|a, b| a.0.total_cmp(&b.0));
    let p = r.design.params();
    let verdict = LoopVerdict::of(&r.stability, false);
    Ok(json!({
        "params": {
            "gain_hat": p.gain_hat, "delay_hat_s": p.delay_hat_s, "a": p.a, "e": p.e, "f": p.f,
            "disturbance_freq_rad_s": p.disturbance_freq_rad_s, "epsilon_s": p.epsilon_s,
            "models_flexible_modes": p.r0_hat.is_some(),
        },
        "plant": {"gain": r.plant.gain, "delay_s": r.plant.delay_s},
        "q": {"b": r.design.b(), "c": r.design.c(), "d": r.design.d()},
        "c0": {"zeros": complex_list(&c0.zeros), "poles": complex_list(&c0.poles), "gain": c0.gain},
        "prefilter_tau_s": num(r.design.prefilter_tau_s()),
        "margins": verdict.margins_json(json!({
            "gain": num(m.gm()),
            "gain_db": num(m.gm_db()),
            "gain_freq_rad_s": num(m.gain_margin.map(|c| c.freq_rad_s)),
            "phase_deg": num(m.pm_deg()),
            "phase_freq_rad_s": num(m.phase_margin.map(|c| c.freq_rad_s)),
            "delay_s": num(m.dm_s()),
            "vector": m.vector_margin,
            "vector_freq_rad_s": m.vector_margin_freq_rad_s,
            "crossings": crossings.into_iter().map(|(_, v)| v).collect::<Vec<_>>(),
        })),
        "stable": r.stability.is_stable(),
        "unstable_poles": r.stability.unstable_poles,
        "setpoint": {
            "settling_time_s": num(r.settling_time_s),
            "overshoot_pct": num(Some(r.overshoot_pct)),
            "diverged": r.diverged,
        },
    }))
}

fn fmt_opt(x: Option<f64>, unit: &str) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.4}{unit}"),
        _ => "—".to_string(),
    }
}

fn fmt_roots(values: &[Complex64]) -> String {
    values
        .iter()
        .map(|z| {
            if z.im.abs() < 1e-12 {
                format!("{:.5}", z.re)
            } else {
                format!("{:.5}{:+.5}j", z.re, z.im)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn print_table(r: &DesignReport) -> Result<()> {
    let p = r.design.params();
    let c0 = r.design.c0().zpk()?;
    let m = &r.margins;
    crate::outln!(
        "Design  K̂ = {}, T̂d = {} s, a = {}, e = {}, f = {}, ωd = {} rad/s, ε = {} s, R̂0: {}",
        p.gain_hat,
        p.delay_hat_s,
        p.a,
        p.e,
        p.f,
        p.disturbance_freq_rad_s,
        p.epsilon_s,
        if p.r0_hat.is_some() {
            "paper's modes"
        } else {
            "ignored (R̂ε = 1)"
        }
    );
    crate::outln!(
        "Plant   K = {}, Td = {} s, R0 of the paper (eq. 18)",
        r.plant.gain,
        r.plant.delay_s
    );
    crate::outln!();
    crate::outln!(
        "  Q(s) = (b s² + c s + d)/(s² + e s + f)   b = {:.6}  c = {:.6}  d = {:.6}",
        r.design.b(),
        r.design.c(),
        r.design.d()
    );
    crate::outln!("  C0 zeros  {}", fmt_roots(&c0.zeros));
    crate::outln!("  C0 poles  {}", fmt_roots(&c0.poles));
    crate::outln!("  C0 gain   {:.6}", c0.gain);
    crate::outln!(
        "  prefilter τ = {}",
        fmt_opt(r.design.prefilter_tau_s(), " s")
    );
    crate::outln!();
    // An unstable loop's margins read "— (unstable: …)" (crate `verdict`).
    let v = LoopVerdict::of(&r.stability, false);
    let value = |x: Option<f64>| v.margin_or_note(x, |x| fmt_opt(Some(x), ""));
    crate::outln!("  {:<16} {:>14} {:>14}", "margin", "value", "at (rad/s)");
    crate::outln!(
        "  {:<16} {:>14} {:>14}",
        "gain",
        value(m.gm()),
        fmt_opt(m.gain_margin.map(|c| c.freq_rad_s), "")
    );
    crate::outln!("  {:<16} {:>14} {:>14}", "gain (dB)", value(m.gm_db()), "");
    crate::outln!(
        "  {:<16} {:>14} {:>14}",
        "phase (deg)",
        value(m.pm_deg()),
        fmt_opt(m.phase_margin.map(|c| c.freq_rad_s), "")
    );
    crate::outln!(
        "  {:<16} {:>14} {:>14}",
        "delay (s)",
        value(m.dm_s()),
        fmt_opt(m.delay_margin.map(|c| c.freq_rad_s), "")
    );
    crate::outln!(
        "  {:<16} {:>14} {:>14.4}",
        "vector",
        value(Some(m.vector_margin)),
        m.vector_margin_freq_rad_s
    );
    crate::outln!();
    match v.note() {
        None => crate::outln!("  crossings:"),
        Some(note) => {
            crate::outln!("  crossings ({note}: the margins at them are not meaningful):")
        }
    }
    for c in &m.gain_crossings {
        crate::outln!(
            "    gain   at {:>10.4} rad/s   PM {:>8.3}°   DM {:.4} s",
            c.freq_rad_s,
            c.phase_margin_deg,
            c.delay_margin_s
        );
    }
    for c in m.phase_crossings.iter().take(TABLE_PHASE_CROSSINGS) {
        crate::outln!(
            "    phase  at {:>10.4} rad/s   GM {:>8.4}",
            c.freq_rad_s,
            c.gain_margin
        );
    }
    let rest = &m.phase_crossings[m.phase_crossings.len().min(TABLE_PHASE_CROSSINGS)..];
    if let Some(lowest) = rest.iter().map(|c| c.gain_margin).reduce(f64::min) {
        crate::outln!(
            "    … {} more phase crossings up to {:.0} rad/s, all with GM ≥ {lowest:.3} (see --json)",
            rest.len(),
            rest.iter().map(|c| c.freq_rad_s).fold(0.0, f64::max)
        );
    }
    crate::outln!();
    crate::outln!(
        "  closed loop: {} ({} unstable pole(s))",
        if r.stability.is_stable() {
            "stable"
        } else {
            "UNSTABLE"
        },
        r.stability.unstable_poles
    );
    if r.diverged {
        crate::outln!("  set-point step (discrete, linear plant): diverged");
    } else {
        crate::outln!(
            "  set-point step (discrete, linear plant): 2 % settling {}, overshoot {:.2} %",
            fmt_opt(r.settling_time_s, " s"),
            r.overshoot_pct
        );
    }
    Ok(())
}
