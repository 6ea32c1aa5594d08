//! The parameter ranges inside which the exact-delay analysis is guaranteed to finish within
//! its caps, checked up front by [`check_admissible`].
//!
//! ```text
//! every pole/zero frequency of the design and the plant  ≤ MAX_DYNAMICS_FREQ_RAD_S
//! every delay (plant Td, controller T̂d)                  ≤ MAX_DELAY_S
//! fastest dynamics × largest delay                        ≤ MAX_FREQ_DELAY_PRODUCT_RAD
//! ```
//! Why: the stability verdict sweeps `χ(jω)` in steps of at most `0.3/τ` up to where its
//! delay-free term dominates (beyond the fastest dynamics), and the margin grids step by a
//! fraction of `1/τ` over the band `[1e-3, 3e3]` rad/s; inside these limits both stay well
//! below [`super::MAX_VERDICT_EVALUATIONS`], [`super::MAX_ADAPTIVE_EVALUATIONS`] and
//! [`super::MAX_GRID_POINTS`]. Outside them the analysis still terminates (every loop is
//! capped and returns [`Error::NotConverged`]), but may not produce an answer.
//!
//! The plant checked is the one the analysis evaluates. For a loop sampled every `dt`, the
//! scenario layer analyses the plant without the modes [`super::sampled_band`] omits (a tail
//! of modes above `π/dt` that changes `P` below Nyquist by at most 1 % / 1°, each loop's
//! verdict transferred to the full plant by a small-gain certificate), so those modes do not
//! count here; every mode the analysed loop keeps does, with the limits above unchanged.

use crate::design::DesignParams;
use crate::error::{Error, Result};
use crate::plant_model::PlantModel;

/// Largest frequency (rad/s) of any pole or zero of the controller or plant.
pub const MAX_DYNAMICS_FREQ_RAD_S: f64 = 1e6;
/// Largest delay (s) of the plant or the controller's model.
pub const MAX_DELAY_S: f64 = 50.0;
/// Largest product of the fastest dynamics (rad/s) and the largest delay (s).
pub const MAX_FREQ_DELAY_PRODUCT_RAD: f64 = 3e4;

fn too_large(name: &str, value: f64, limit: f64, what: &str) -> Result<()> {
    if value.is_finite() && value <= limit {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            value,
            format!("<= {limit:e} ({what}: outside the range the exact-delay analysis resolves)"),
        ))
    }
}

/// Checks that a design and a plant are inside the analysis ranges (module docs); the
/// error names the parameter, its value and the limit.
///
/// # Errors
/// [`Error::InvalidParameter`] for the first parameter out of range (`a`, `e`, `f`,
/// `disturbance_freq_rad_s`, `epsilon_s`, `delay_hat_s`, `r0_hat.…`, `plant.…`), or for the
/// product of the fastest dynamics and the largest delay.
pub fn check_admissible(params: &DesignParams, plant: &PlantModel) -> Result<()> {
    params.validate()?;
    plant.validate()?;
    let cap = MAX_DYNAMICS_FREQ_RAD_S;
    too_large("a", params.a, cap, "pole of the target loop at -a rad/s")?;
    // Roots of s² + e s + f: magnitudes at most e (real pair) or √f (complex pair).
    too_large("e", params.e, cap, "roots of s² + e s + f reach e rad/s")?;
    too_large(
        "f",
        params.f,
        cap * cap,
        "roots of s² + e s + f reach √f rad/s",
    )?;
    too_large(
        "disturbance_freq_rad_s",
        params.disturbance_freq_rad_s,
        cap,
        "controller poles at ±jωd",
    )?;
    if params.epsilon_s > 0.0 {
        too_large(
            "1/epsilon_s",
            1.0 / params.epsilon_s,
            cap,
            "roll-off poles at -1/ε rad/s",
        )?;
    }
    let mut fastest = params
        .a
        .max(params.e)
        .max(params.f.sqrt())
        .max(params.disturbance_freq_rad_s);
    if params.epsilon_s > 0.0 {
        fastest = fastest.max(1.0 / params.epsilon_s);
    }
    if let Some(r0) = &params.r0_hat {
        too_large(
            "r0_hat.max_freq_rad_s",
            r0.max_freq_rad_s(),
            cap,
            "modes of R̂0",
        )?;
        fastest = fastest.max(r0.max_freq_rad_s());
    }
    too_large(
        "plant.max_freq_rad_s",
        plant.max_freq_rad_s(),
        cap,
        "modes of the plant",
    )?;
    fastest = fastest.max(plant.max_freq_rad_s());
    too_large(
        "delay_hat_s",
        params.delay_hat_s,
        MAX_DELAY_S,
        "controller delay model",
    )?;
    too_large("plant.delay_s", plant.delay_s, MAX_DELAY_S, "plant delay")?;
    let delay = params.delay_hat_s.max(plant.delay_s);
    too_large(
        "max_freq_rad_s * max_delay_s",
        fastest * delay,
        MAX_FREQ_DELAY_PRODUCT_RAD,
        &format!("fastest dynamics {fastest:e} rad/s times largest delay {delay:e} s"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_is_admissible_and_limits_are_named() {
        check_admissible(&DesignParams::paper(), &PlantModel::paper()).expect("paper");
        let mut p = DesignParams::paper();
        p.e = 1e9;
        let err = check_admissible(&p, &PlantModel::paper()).expect_err("e too large");
        let msg = err.to_string();
        assert!(
            msg.contains("`e`") && msg.contains("1000000000") && msg.contains("1e6"),
            "{msg}"
        );
        let mut p = DesignParams::paper();
        p.delay_hat_s = 4.29e9;
        let msg = check_admissible(&p, &PlantModel::paper())
            .expect_err("delay")
            .to_string();
        assert!(msg.contains("delay_hat_s") && msg.contains("5e1"), "{msg}");
    }
}
