//! `flexarm identify SCENE`: runs the scene's identification experiment and prints the
//! identified model against the plant's nominal one (`flexarm identify --data FILE`, a
//! measured record: [`super::identify_data`]).
//!
//! ```text
//! SCENE ─ LoadedScene::load (plan) ─ pipeline::identify (fresh plant, multisine, FRF, fit) ─▶ Comparison
//!       ─▶ table (parameter, nominal, identified, σ, errors) | --json {nominal, identified, relative_error}
//! ```

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use flexarm_plant::Backend;
use flexarm_scenario::{LoadedScene, pipeline};

use crate::exit::EXIT_OK;

/// Flags of `flexarm identify`.
#[derive(Debug, Args)]
pub struct IdentifyArgs {
    /// The scene file (its `[identification]` must have `mode = "experiment"`); not with
    /// `--data`.
    #[arg(
        value_name = "SCENE",
        required_unless_present = "data",
        conflicts_with = "data"
    )]
    pub scene: Option<PathBuf>,
    /// Simulation backend (default: the scene's `sim.backend`).
    #[arg(long, value_name = "rapier|linear")]
    pub backend: Option<Backend>,
    /// The limits that protect the machine (`--max-samples`, `--max-rapier-cpu-s`).
    #[command(flatten)]
    pub limits: super::LimitArgs,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// A measured record instead of a scene (`--data FILE` and its flags).
    #[command(flatten)]
    pub data: super::identify_data::DataArgs,
}

/// Runs `flexarm identify`.
///
/// # Errors
/// An invalid scene (file:line:col), a scene without experiment, or a failed experiment/fit.
pub fn run(args: &IdentifyArgs) -> Result<u8> {
    let scene = match (&args.scene, &args.data.data) {
        (_, Some(data)) => return super::identify_data::run(data, &args.data, args.json),
        (Some(scene), None) => scene,
        (None, None) => bail!("give a SCENE or --data FILE"),
    };
    let loaded = LoadedScene::load_with(scene, &args.limits.options(args.backend)?)?;
    if loaded.plan.ident.is_none() {
        bail!(
            "{}: `identification.mode` is \"nominal\": nothing to identify; set \
             [identification] mode = \"experiment\" with band_rad_s, lines, periods, amplitude_nm, modes",
            scene.display()
        );
    }
    let backend = args.backend.unwrap_or(loaded.plan.sim.backend);
    let stop = super::stop_flag();
    let Some(ident) = pipeline::identify(&loaded.plan, backend, Some(stop))? else {
        bail!("interrupted: the experiment was stopped");
    };
    if args.json {
        let mut v = pipeline::identification_json(&ident);
        // The experiment's notes (modes left out of the fit), then the plan's (modes left
        // out of the analysed loop).
        let notes: Vec<String> = ident
            .notes
            .iter()
            .cloned()
            .chain(loaded.plan.notes())
            .collect();
        v["notes"] = serde_json::json!(notes);
        crate::outln!("{}", serde_json::to_string(&v)?);
        return Ok(EXIT_OK);
    }
    crate::outln!(
        "Identification of {} ({} backend)",
        scene.display(),
        backend.as_str()
    );
    print_identification(&ident);
    for note in loaded.plan.notes() {
        crate::outln!("note: {note}");
    }
    Ok(EXIT_OK)
}

/// Whether the measurement's noise is negligible: every line's SNR at least
/// [`NOISE_FREE_SNR_DB`] (σ̂ at round-off, or zero), as on a noise-free record.
fn noise_free(s: &flexarm_ident::Snr) -> bool {
    s.exact_lines == s.lines || s.min_db >= NOISE_FREE_SNR_DB
}

/// An SNR above which the per-line noise estimate is round-off, not noise (a double's
/// relative precision is about 2e-16, −313 dB; a noisy record is far below 120 dB).
const NOISE_FREE_SNR_DB: f64 = 120.0;

/// The identification table (nominal, simulated plant, shift, identified, σ, err/σ against
/// the simulated plant), every mode, the measurement's SNR, the order chosen with the alternatives tried, the fit's
/// quality and which modes a design uses.
pub(crate) fn print_identification(ident: &pipeline::IdentOutcome) {
    crate::out!("{}", ident.table);
    if let Some(s) = &ident.snr {
        let db = |v: f64| {
            if v.is_finite() {
                format!("{v:.1} dB")
            } else {
                "∞ dB".to_owned()
            }
        };
        let exact = if s.exact_lines > 0 {
            format!(" ({} line(s) noise-free: σ̂ = 0)", s.exact_lines)
        } else {
            String::new()
        };
        crate::outln!(
            "measurement: SNR |Ĝ|/σ̂ over {} lines: min {} at {:.3} rad/s, median {}, max {}{exact}",
            s.lines,
            db(s.min_db),
            s.min_freq_rad_s,
            db(s.median_db),
            db(s.max_db)
        );
    }
    if let Some(o) = &ident.order {
        let rule = match o.rule {
            flexarm_ident::OrderRule::Fixed => "fixed by the scene",
            flexarm_ident::OrderRule::NoiseFloor => "the smallest order at the noise floor",
            flexarm_ident::OrderRule::NoiseFloorBic => {
                "at the noise floor, past the smallest such order: each added mode lowered \
                 the BIC by more than 10"
            }
            flexarm_ident::OrderRule::Bic => "no order at the noise floor: the smallest BIC",
        };
        crate::outln!("order: {} flexible mode(s), {rule}", o.n_modes);
        for t in &o.tried {
            let f = |x: Option<f64>| x.map_or_else(|| "—".to_string(), |v| format!("{v:.4e}"));
            crate::outln!(
                "  {} mode(s): χ² {}, χ²/dof {}, BIC {}{}{}",
                t.n_modes,
                f(t.chi2),
                f(t.reduced_chi2),
                f(t.bic),
                if t.at_noise_floor {
                    ", at the noise floor"
                } else {
                    ""
                },
                t.error
                    .as_ref()
                    .map_or_else(String::new, |e| format!(", failed: {e}"))
            );
        }
    }
    if let Some(id) = &ident.identified {
        crate::outln!(
            "fit: rms relative error {:.3e}, max {:.3e}, {} iterations",
            id.quality.rms_rel_error,
            id.quality.max_rel_error,
            id.quality.iterations
        );
    }
    for note in &ident.notes {
        crate::outln!("note: {note}");
    }
    let undetermined = ident.table.undetermined();
    if !undetermined.is_empty() {
        let cause = if ident.snr.as_ref().is_some_and(noise_free) {
            "the records are noise-free, so noise is not the cause: the model at this order \
             does not fit the arm there (a mode the order leaves out, or a pair the data do not \
             show in the band); change identification.modes, or widen band_rad_s to where that \
             mode responds"
        } else {
            "the experiment is probably too weak for this noise: raise identification.periods \
             or lines first (more averaging), or narrow band_rad_s to where the arm responds; \
             raise amplitude_nm only on the linear backend (on rapier the chain's nonlinearity \
             biases the fit by the square of the amplitude)"
        };
        crate::outln!(
            "warning: the data do not determine {} (σ = ∞: the fit ended where the residuals \
             do not depend on it); {cause}",
            undetermined.join(", ")
        );
    }
    if let Some(summary) = pipeline::design_modes_json(&ident.nominal)["summary"].as_str() {
        crate::outln!("design model, from the nominal model: {summary}");
    }
    if ident.identified.is_some()
        && let Some(summary) =
            pipeline::design_modes_json(ident.identified_model())["summary"].as_str()
    {
        crate::outln!("design model, from the identified model: {summary}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn snr(lines: usize, exact_lines: usize, min_db: f64) -> flexarm_ident::Snr {
        flexarm_ident::Snr {
            lines,
            exact_lines,
            min_db,
            min_freq_rad_s: 1.0,
            median_db: min_db + 10.0,
            max_db: min_db + 20.0,
        }
    }

    /// "Too weak for this noise" is only said where there is noise: a record whose every
    /// line is exact or at round-off (the noise-free twin: 261–312 dB) is noise-free, one at
    /// 30–60 dB is not.
    #[test]
    fn noise_free_records_are_told_apart_from_noisy_ones() {
        assert!(noise_free(&snr(88, 0, 261.4)));
        assert!(noise_free(&snr(88, 88, f64::INFINITY)));
        assert!(!noise_free(&snr(88, 0, 30.0)));
        assert!(!noise_free(&snr(88, 40, 60.0)));
    }
}
