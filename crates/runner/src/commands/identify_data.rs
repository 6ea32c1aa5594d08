//! `flexarm identify --data FILE`: identification from a measured record (a real arm's
//! torque and hub rate), without a scene.
//!
//! ```text
//! FILE ─ data::read_csv (streaming, progress bar on a terminal) ─▶ MeasuredRecord
//!      ─ data::identify_record: periodic or H1 estimate on Δy ─ fit_order ─ (H1: leakage
//!        at the delay found corrected, refit) ─ resolution check
//!      ─▶ table (identified, σ, σ/|value|; per band: lines, coherence, SNR) | --json
//!      ─▶ --write-scene OUT.toml: the identified model as `[arm]` + `[[arm.mode]]`, the
//!         delay rounded to whole samples, the paper's controllers designed on it
//! ```
//! Exit 2 when the record cannot be read, or the model is not identified (a fit that
//! fails, a mode not resolved, a parameter the data do not determine).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};
use serde_json::{Value, json};

use flexarm_control::PlantModel;
use flexarm_ident::data::{EstimateOptions, Estimator, RecordIdentification, identify_record};
use flexarm_ident::{CsvColumns, FitOptions, ModelOrder, OrderRule, read_csv};
use flexarm_scenario::pipeline;

use crate::exit::{EXIT_ERROR, EXIT_OK};

/// The record's file format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DataFormat {
    /// Comma (or `;`, tab) separated values with a header line; `#` lines are comments.
    Csv,
}

/// Which non-parametric estimate to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum EstimatorChoice {
    /// Periodic when the torque repeats, H1 otherwise.
    Auto,
    /// Lines averaged over periods (refused if the torque does not repeat).
    Periodic,
    /// Windowed, overlapped H1 with coherence.
    H1,
}

/// The flags of `flexarm identify` for a measured record.
#[derive(Debug, Args)]
pub struct DataArgs {
    /// A measured record to identify from, instead of a scene's experiment.
    #[arg(long, value_name = "FILE", conflicts_with = "backend")]
    pub data: Option<PathBuf>,
    /// The record's format.
    #[arg(long, value_enum, default_value = "csv", requires = "data")]
    pub format: DataFormat,
    /// The column of time stamps (s).
    #[arg(long, value_name = "NAME", default_value = "time_s", requires = "data")]
    pub time_column: String,
    /// The column of the torque (N·m), the arm's input.
    #[arg(
        long,
        value_name = "NAME",
        default_value = "torque_nm",
        requires = "data"
    )]
    pub input_column: String,
    /// The column of the hub rate (rad/s), the arm's output.
    #[arg(
        long,
        value_name = "NAME",
        default_value = "hub_rate_rad_s",
        requires = "data"
    )]
    pub output_column: String,
    /// The sample time (s): the grid the time stamps must lie on (default: their median
    /// step), or the rows' spacing when the file has no time column.
    #[arg(long, value_name = "S", requires = "data")]
    pub dt: Option<f64>,
    /// Flexible modes to fit: a number, or `auto` (0 to 4, chosen from the data).
    #[arg(long, value_name = "N|auto", default_value = "auto", requires = "data")]
    pub modes: String,
    /// The estimate: `auto`, `periodic` or `h1`.
    #[arg(long, value_enum, default_value = "auto", requires = "data")]
    pub estimator: EstimatorChoice,
    /// The H1 window (samples, a power of two ≥ 256; default: the longest giving 15
    /// overlapping windows, at most 65536).
    #[arg(long, value_name = "N", requires = "data")]
    pub window_samples: Option<usize>,
    /// Write a scene whose arm is the identified model, with the paper's controllers
    /// designed on it (`flexarm run/tune/report/export` take it).
    #[arg(long, value_name = "OUT.toml", requires = "data")]
    pub write_scene: Option<PathBuf>,
}

fn order(text: &str) -> Result<ModelOrder> {
    if text == "auto" {
        return Ok(ModelOrder::Auto { max_modes: 4 });
    }
    match text.parse::<usize>() {
        Ok(n) if n <= 8 => Ok(ModelOrder::Fixed(n)),
        _ => bail!("--modes is `{text}`: must be a number of modes in 0..=8, or `auto`"),
    }
}

/// Runs `flexarm identify --data FILE`.
///
/// # Errors
/// A record that cannot be read or used (the line and the reason), a model that is not
/// identified, a scene that cannot be written.
pub fn run(path: &Path, args: &DataArgs, json_out: bool) -> Result<u8> {
    let order = order(&args.modes)?;
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open the record {}", path.display()))?;
    let size = file.metadata().map(|m| m.len()).unwrap_or(0);
    let bar = read_progress(path, size);
    let columns = CsvColumns {
        time: Some(args.time_column.clone()),
        input: args.input_column.clone(),
        output: args.output_column.clone(),
    };
    let stop = super::stop_flag();
    let reader = std::io::BufReader::with_capacity(1 << 20, file);
    let record = read_csv(reader, &columns, args.dt, Some(size), &mut |bytes| {
        bar.set_position(bytes);
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            bar.abandon();
        }
    })
    .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    bar.finish_and_clear();
    let (rows, dt_s, missing) = (record.rows, record.dt_s, record.missing_samples());
    let estimate = EstimateOptions {
        periodic: match args.estimator {
            EstimatorChoice::Auto => None,
            EstimatorChoice::Periodic => Some(true),
            EstimatorChoice::H1 => Some(false),
        },
        window_samples: args.window_samples,
        ..EstimateOptions::default()
    };
    let id = identify_record(record, &estimate, &FitOptions::default(), order)
        .map_err(|e| anyhow!("{}: the model is not identified: {e}", path.display()))?;
    let undetermined: Vec<String> = flexarm_ident::estimates(&id.selection.identified)
        .into_iter()
        .filter(|e| !e.std_err.is_finite())
        .map(|e| e.name)
        .collect();
    let header = Header {
        path,
        rows,
        dt_s,
        missing,
    };
    if json_out {
        let mut v = to_json(&header, &id);
        v["undetermined"] = json!(undetermined);
        v["identified_ok"] = json!(undetermined.is_empty());
        crate::outln!("{}", serde_json::to_string(&v)?);
    } else {
        crate::out!("{}", table(&header, &id));
        if !undetermined.is_empty() {
            crate::outln!(
                "error: the data do not determine {} (σ = ∞); the model is not identified",
                undetermined.join(", ")
            );
        }
    }
    if !undetermined.is_empty() {
        return Ok(EXIT_ERROR);
    }
    if let Some(out) = &args.write_scene {
        let text = scene_text(&header, &id)?;
        crate::files::write_atomic(out, text.as_bytes())?;
        if !json_out {
            crate::outln!("wrote {}", out.display());
        } else {
            crate::errln!("wrote {}", out.display());
        }
    }
    Ok(EXIT_OK)
}

fn read_progress(path: &Path, size: u64) -> indicatif::ProgressBar {
    // Only for files worth a bar (≥ 16 MB, about half a million rows) on a terminal.
    if !std::io::stderr().is_terminal() || size < (16 << 20) {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(size);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{prefix} [{bar:30}] {percent:>3}% {binary_bytes}/{binary_total_bytes} ({elapsed}, eta {eta})",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(format!("reading {}", path.display()));
    bar
}

struct Header<'a> {
    path: &'a Path,
    rows: u64,
    dt_s: f64,
    missing: usize,
}

fn estimator_text(e: &Estimator) -> String {
    match e {
        Estimator::Periodic {
            period_samples,
            periods_used,
            periods_skipped,
        } => format!(
            "periodic: {periods_used} period(s) of {period_samples} samples averaged \
             (the first dropped as transient{})",
            if *periods_skipped > 0 {
                format!(", {periods_skipped} touching missing samples left out")
            } else {
                String::new()
            }
        ),
        Estimator::H1 {
            window_samples,
            windows_used,
            windows_skipped,
            delay_factor,
        } => format!(
            "h1: {windows_used} Hann window(s) of {window_samples} samples, 50 % overlap{}, \
             leakage at the delay corrected (×1/{delay_factor:.6})",
            if *windows_skipped > 0 {
                format!(", {windows_skipped} touching missing samples left out")
            } else {
                String::new()
            }
        ),
    }
}

/// Per log-spaced band: lines, mean coherence, median SNR `|Ĝ|/σ̂` (dB).
fn bands(id: &RecordIdentification) -> Vec<(f64, f64, usize, f64, f64)> {
    let frf = &id.frf.frf;
    let (lo, hi) = (frf.freq_rad_s[0], frf.freq_rad_s[frf.len() - 1]);
    let count = 8usize;
    let edges: Vec<f64> = (0..=count)
        .map(|i| lo * (hi / lo).powf(i as f64 / count as f64))
        .collect();
    let mut out = Vec::new();
    for b in 0..count {
        let (a, z) = (edges[b], edges[b + 1]);
        let idx: Vec<usize> = (0..frf.len())
            .filter(|&i| {
                let w = frf.freq_rad_s[i];
                w >= a && (w < z || (b + 1 == count && w <= z))
            })
            .collect();
        if idx.is_empty() {
            continue;
        }
        let coh = idx.iter().map(|&i| id.frf.coherence[i]).sum::<f64>() / idx.len() as f64;
        let mut snr: Vec<f64> = idx
            .iter()
            .map(|&i| {
                let s = frf.std_err[i];
                if s > 0.0 {
                    20.0 * (frf.response[i].norm() / s).log10()
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        snr.sort_by(f64::total_cmp);
        out.push((a, z, idx.len(), coh, snr[snr.len() / 2]));
    }
    out
}

fn table(h: &Header<'_>, id: &RecordIdentification) -> String {
    let mut s = String::new();
    let sel = &id.selection;
    let _ = writeln!(
        s,
        "Identification of {} ({} rows, dt {} s, {} missing sample(s))",
        h.path.display(),
        h.rows,
        h.dt_s,
        h.missing
    );
    let _ = writeln!(s, "estimator: {}", estimator_text(&id.frf.estimator));
    let _ = writeln!(
        s,
        "{:<34} {:>14} {:>11} {:>10}",
        "parameter", "identified", "σ", "σ/|value|"
    );
    for e in flexarm_ident::estimates(&sel.identified) {
        let _ = writeln!(
            s,
            "{:<34} {:>14.6} {:>11.3e} {:>10.3e}",
            e.name,
            e.value,
            e.std_err,
            e.std_err / e.value.abs()
        );
    }
    let _ = writeln!(
        s,
        "{:<22} {:>6} {:>14} {:>18}",
        "band (rad/s)", "lines", "coherence γ²", "SNR |Ĝ|/σ̂ median"
    );
    for (a, z, n, coh, snr) in bands(id) {
        let _ = writeln!(
            s,
            "{:<22} {:>6} {:>14.4} {:>15.1} dB",
            format!("{a:.3}–{z:.3}"),
            n,
            coh,
            snr
        );
    }
    let _ = writeln!(
        s,
        "order: {} flexible mode(s), {}",
        sel.n_modes,
        rule_text(sel.rule)
    );
    for t in &sel.tried {
        let f = |x: Option<f64>| x.map_or_else(|| "—".to_string(), |v| format!("{v:.4e}"));
        let _ = writeln!(
            s,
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
    let q = &sel.identified.quality;
    let _ = writeln!(
        s,
        "fit: χ²/dof {:.3}, rms relative error {:.3e}, max {:.3e}, {} iterations",
        q.reduced_chi2, q.rms_rel_error, q.max_rel_error, q.iterations
    );
    for n in id.frf.notes.iter().chain(&sel.warnings) {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

fn rule_text(rule: OrderRule) -> &'static str {
    match rule {
        OrderRule::Fixed => "fixed by --modes",
        OrderRule::NoiseFloor => "the smallest order at the noise floor",
        OrderRule::NoiseFloorBic => {
            "at the noise floor, past the smallest such order: each added mode lowered the BIC \
             by more than 10"
        }
        OrderRule::Bic => "no order at the noise floor: the smallest BIC",
    }
}

fn to_json(h: &Header<'_>, id: &RecordIdentification) -> Value {
    let sel = &id.selection;
    let est = &id.frf.estimator;
    let estimator = match est {
        Estimator::Periodic {
            period_samples,
            periods_used,
            periods_skipped,
        } => json!({
            "name": "periodic",
            "period_samples": period_samples,
            "periods_used": periods_used,
            "periods_skipped": periods_skipped,
        }),
        Estimator::H1 {
            window_samples,
            windows_used,
            windows_skipped,
            delay_factor,
        } => json!({
            "name": "h1",
            "window_samples": window_samples,
            "windows_used": windows_used,
            "windows_skipped": windows_skipped,
            "delay_factor": delay_factor,
        }),
    };
    let q = &sel.identified.quality;
    json!({
        "source": h.path.display().to_string(),
        "rows": h.rows,
        "dt_s": h.dt_s,
        "missing_samples": h.missing,
        "estimator": estimator,
        "identified": pipeline::model_json(&sel.identified.model),
        "parameters": flexarm_ident::estimates(&sel.identified).into_iter().map(|e| json!({
            "name": e.name,
            "value": e.value,
            "std_err": if e.std_err.is_finite() { json!(e.std_err) } else { Value::Null },
        })).collect::<Vec<_>>(),
        "bands": bands(id).into_iter().map(|(a, z, n, coh, snr)| json!({
            "lo_rad_s": a,
            "hi_rad_s": z,
            "lines": n,
            "coherence": coh,
            "snr_median_db": if snr.is_finite() { json!(snr) } else { Value::Null },
        })).collect::<Vec<_>>(),
        "order": {
            "n_modes": sel.n_modes,
            "rule": match sel.rule {
                OrderRule::Fixed => "fixed",
                OrderRule::NoiseFloor => "noise_floor",
                OrderRule::NoiseFloorBic => "noise_floor_bic",
                OrderRule::Bic => "bic",
            },
        },
        "fit": {
            "chi2": q.chi2,
            "reduced_chi2": q.reduced_chi2,
            "rms_rel_error": q.rms_rel_error,
            "max_rel_error": q.max_rel_error,
            "iterations": q.iterations,
        },
        "notes": id.frf.notes.iter().chain(&sel.warnings).collect::<Vec<_>>(),
    })
}

/// The delay split into whole samples of the input and output lines (the plant's delay
/// line takes whole samples only): `(input_s, output_s, total samples)`.
fn delay_split(delay_s: f64, dt_s: f64) -> (f64, f64, i64) {
    let n = (delay_s / dt_s).round().max(0.0) as i64;
    let input = n - n / 2;
    (input as f64 * dt_s, (n / 2) as f64 * dt_s, n)
}

/// The scene of the identified model: the transfer-function `[arm]`, `[motor]`, `[delay]`
/// and the paper's proposed and baseline controllers designed on it (`model = "nominal"`:
/// the scene's arm is the identified model).
fn scene_text(h: &Header<'_>, id: &RecordIdentification) -> Result<String> {
    let m: &PlantModel = &id.selection.identified.model;
    if m.modes.is_empty() {
        bail!(
            "--write-scene: the identified model has no flexible mode; the scene's \
             transfer-function arm needs at least one (fit with --modes 1)"
        );
    }
    let (input_s, output_s, n) = delay_split(m.delay_s, h.dt_s);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "description = \"The arm identified from {} ({}): K = {:.6}, Td = {:.6} s, {} \
         flexible mode(s); the proposed and the baseline controller designed on it.\"\n",
        h.path.file_name().map_or_else(
            || h.path.display().to_string(),
            |f| f.to_string_lossy().into_owned()
        ),
        id.frf.estimator.name(),
        m.gain,
        m.delay_s,
        m.modes.len()
    );
    let _ = writeln!(
        s,
        "# Written by `flexarm identify --data`; the transfer-function form runs on the linear \
         backend only.\n[sim]\ndt_s = {}\nsubsteps = 4\nduration_s = 60.0\nseed = 1\nbackend = \
         \"linear\"\n",
        h.dt_s
    );
    let _ = writeln!(s, "[arm]\ngain = {:?}\n", m.gain);
    for mode in &m.modes {
        let _ = writeln!(
            s,
            "[[arm.mode]]\nantiresonance_rad_s = {:?}\nantiresonance_damping = {:?}\n\
             resonance_rad_s = {:?}\nresonance_damping = {:?}\n",
            mode.antiresonance_rad_s,
            mode.antiresonance_damping,
            mode.resonance_rad_s,
            mode.resonance_damping
        );
    }
    let _ = writeln!(
        s,
        "[motor]\nfreq_rad_s = {:?}\ndamping = {:?}\n",
        m.motor.freq_rad_s, m.motor.damping
    );
    let _ = writeln!(
        s,
        "# Td = {} s identified, {n} whole samples of dt_s (the delay lines take whole \
         samples).\n[delay]\ninput_s = {input_s:?}\noutput_s = {output_s:?}\n",
        m.delay_s
    );
    s.push_str(SCENE_REST);
    // The written scene must load as it is.
    flexarm_scenario::LoadedScene::from_text(s.clone(), Path::new("(written scene)"))
        .map_err(|e| anyhow!("--write-scene: the written scene does not load: {e}"))?;
    Ok(s)
}

const SCENE_REST: &str = r#"[[controller]]
kind = "proposed"
name = "proposed"
model = "nominal"
a = 1.0
e = 2.0
f = 2.0
disturbance_freq_rad_s = 1.5
prefilter = "auto"

[[controller]]
kind = "baseline"
name = "baseline"
model = "nominal"
tr_s = 3.3

[[case]]
name = "step"
kind = "step"

[[case]]
name = "constant_disturbance"
kind = "constant_disturbance"

[[case]]
name = "sine_disturbance"
kind = "sine_disturbance"
freq_rad_s = 1.5

[[expect]]
stable = true
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_delay_is_split_into_whole_samples() {
        assert_eq!(delay_split(0.199_96, 1e-3), (0.1, 0.1, 200));
        assert_eq!(delay_split(0.2014, 1e-3), (0.101, 0.1, 201));
    }

    #[test]
    fn modes_is_a_count_or_auto() {
        assert_eq!(
            order("auto").expect("auto"),
            ModelOrder::Auto { max_modes: 4 }
        );
        assert_eq!(order("2").expect("2"), ModelOrder::Fixed(2));
        assert_eq!(
            order("x").expect_err("x").to_string(),
            "--modes is `x`: must be a number of modes in 0..=8, or `auto`"
        );
    }
}
