//! `flexarm analyze`: robustness studies of the paper's controller on the linear model, with
//! exact delays, printed as tables or JSON and drawn as SVG figures.
//!
//! ```text
//! analyze vm-map       controller (K̂, T̂d, a, e, f, ωd) fixed; plant K/s·R0·e^{-Td s} on a K × Td grid
//!                      ─▶ control::analysis::vm_map (VM, unstable poles) ─▶ boundary re-checked by
//!                         OpenLoop::stability at every point next to it; nominal VM by
//!                         OpenLoop::margins ─▶ table | JSON, CSV, SVG heat map with contours
//! analyze uncertainty  ±v on each of K, Td, ω0, ζ0, ω̃1, ζ̃1, ω1, ζ1 (+ seeded random mixes)
//!                      ─▶ Δm = P/P0 − 1 vs 1/|T0|, test (23) (Fig. 10); Fig. 12: modes
//!                         unmodelled, K and Td + 25 %, proposed vs baseline ─▶ table | JSON, SVG
//! ```

pub mod uncertainty;
pub mod vm_map;

use anyhow::{Result, anyhow};
use clap::{Args, Subcommand};

use flexarm_control::design::{DesignParams, Prefilter, R0Hat, SmithDesign};
use flexarm_control::{Error, PlantModel};

use flexarm_control::design::DEFAULT_EPSILON_S;

pub use uncertainty::UncertaintyArgs;
pub use vm_map::VmMapArgs;

/// Flags of `flexarm analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The study.
    #[command(subcommand)]
    pub study: Study,
}

/// The studies of `flexarm analyze`.
#[derive(Debug, Subcommand)]
pub enum Study {
    /// Vector margin over a (K, Td) grid of plants for a fixed controller (the paper's Fig. 7).
    VmMap(VmMapArgs),
    /// Multiplicative perturbations of each plant parameter against 1/|T0| (Figs. 10 and 12).
    Uncertainty(UncertaintyArgs),
}

/// Runs `flexarm analyze`.
///
/// # Errors
/// Invalid flags (naming the flag and its allowed range), a failed analysis, or a file that
/// cannot be written.
pub fn run(args: &AnalyzeArgs) -> Result<u8> {
    match &args.study {
        Study::VmMap(a) => vm_map::run(a),
        Study::Uncertainty(a) => uncertainty::run(a),
    }
}

/// The controller's design flags, shared by the studies (defaults: the paper's design).
#[derive(Debug, Clone, Args)]
pub struct ControllerArgs {
    /// Model gain K̂ of the controller (> 0).
    #[arg(long = "gain-hat", value_name = "K_HAT", default_value_t = 20.0)]
    pub gain_hat: f64,
    /// Model delay T̂d of the controller (s, > 0).
    #[arg(long = "delay-hat", value_name = "TD_HAT_S", default_value_t = 0.2)]
    pub delay_hat_s: f64,
    /// Design parameter a (> 0): closed-loop double pole at −a.
    #[arg(long, default_value_t = 1.0)]
    pub a: f64,
    /// Design parameter e (> 0) of the closed-loop pair s² + es + f.
    #[arg(long, default_value_t = 2.0)]
    pub e: f64,
    /// Design parameter f (> 0) of the closed-loop pair s² + es + f.
    #[arg(long, default_value_t = 2.0)]
    pub f: f64,
    /// Frequency ωd of the sinusoidal disturbance to reject (rad/s, > 0).
    #[arg(
        long = "disturbance-frequency",
        value_name = "RAD_S",
        default_value_t = 1.5
    )]
    pub disturbance_freq_rad_s: f64,
    /// Roll-off ε of the approximate inverse R̂0⁻¹/(1 + εs)² (s, in [0, 1/ω_max)); the same
    /// default as `flexarm design`, so that the margins agree with it.
    #[arg(long = "epsilon", value_name = "EPSILON_S", default_value_t = DEFAULT_EPSILON_S)]
    pub epsilon_s: f64,
}

impl ControllerArgs {
    /// The proposed controller, modelling the paper's flexible modes or not.
    ///
    /// # Errors
    /// A design parameter out of range, reported with its flag.
    pub fn design(&self, models_flexible_modes: bool) -> Result<SmithDesign> {
        let params = DesignParams {
            a: self.a,
            e: self.e,
            f: self.f,
            disturbance_freq_rad_s: self.disturbance_freq_rad_s,
            gain_hat: self.gain_hat,
            delay_hat_s: self.delay_hat_s,
            r0_hat: models_flexible_modes.then(|| R0Hat::from_model(&PlantModel::paper())),
            epsilon_s: self.epsilon_s,
            // The prefilter is outside the feedback loop: it changes no margin.
            prefilter: Prefilter::None,
        };
        SmithDesign::new(&params).map_err(|e| flag_error(&e))
    }

    /// As JSON.
    #[must_use]
    pub fn to_json(&self, models_flexible_modes: bool) -> serde_json::Value {
        serde_json::json!({
            "gain_hat": self.gain_hat, "delay_hat_s": self.delay_hat_s,
            "a": self.a, "e": self.e, "f": self.f,
            "disturbance_freq_rad_s": self.disturbance_freq_rad_s,
            "epsilon_s": self.epsilon_s,
            "models_flexible_modes": models_flexible_modes,
        })
    }
}

/// Names the flag of a control-crate parameter error (design parameters and grids).
fn flag_error(e: &Error) -> anyhow::Error {
    let Error::InvalidParameter { name, .. } = e else {
        return anyhow!("{e}");
    };
    let flag = match name.as_str() {
        "gain_hat" => "--gain-hat",
        "delay_hat_s" => "--delay-hat",
        "a" => "--a",
        "e" => "--e",
        "f" => "--f",
        "disturbance_freq_rad_s" => "--disturbance-frequency",
        "epsilon_s" => "--epsilon",
        "gain_min" => "--k-min",
        "gain_max" => "--k-max",
        "gain_points" => "--k-points",
        "delay_min_s" => "--td-min",
        "delay_max_s" => "--td-max",
        "delay_points" => "--td-points",
        "min_rad_s" => "--freq-min",
        "max_rad_s" => "--freq-max",
        "points" => "--freq-points",
        "gain" => "--plant-gain",
        "delay_s" => "--plant-delay",
        _ => return anyhow!("{e}"),
    };
    anyhow!("{flag}: {e}")
}

/// Writes a text file whole or not at all ([`crate::files::write_atomic`]), naming the flag
/// in the error.
fn write_file(flag: &str, path: &std::path::Path, text: &str) -> Result<()> {
    crate::files::write_atomic(path, text.as_bytes()).map_err(|e| anyhow!("{flag}: {e:#}"))
}

/// `Some(v)` if finite, else JSON `null`.
fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}
