//! `flexarm excitation SCENE --out FILE [--format csv|json] [--offset-nm X]`: the
//! identification experiment the scene plans, as samples to play on a real drive.
//!
//! ```text
//! SCENE ─ LoadedScene::load (plan) ─ plan.ident.excitation ─ Multisine::new
//!       ─▶ csv:  `#` lines (dt, samples per period, periods, lines, amplitude, offset),
//!                the header `time_s,torque_nm`, one row per sample
//!       ─▶ json: the same fields, `torque_nm` as one array
//!       ─▶ FILE.tmp ─ rename ─▶ FILE (a reader never sees half a file)
//! ```
//! The record is `transient_periods` periods (the drive starting from rest) followed by
//! `periods` measured ones; `flexarm identify --data` finds the period in the recorded
//! torque itself, so the `#` lines are for people (and any CSV reader that skips
//! comments), not needed to identify.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};

use flexarm_ident::Multisine;
use flexarm_scenario::LoadedScene;

use crate::exit::EXIT_OK;

/// Output format of `flexarm excitation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExcitationFormat {
    /// `#` comment lines, the header `time_s,torque_nm`, one row per sample.
    Csv,
    /// One JSON object with the plan's fields and `torque_nm` as an array.
    Json,
}

/// Flags of `flexarm excitation`.
#[derive(Debug, Args)]
pub struct ExcitationArgs {
    /// The scene file (its `[identification]` must have `mode = "experiment"`).
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// The file to write (replaced atomically).
    #[arg(long = "out", value_name = "FILE")]
    pub out: PathBuf,
    /// `csv` or `json`.
    #[arg(long, value_enum, default_value = "csv")]
    pub format: ExcitationFormat,
    /// A constant torque added to every sample (N·m), e.g. a drive's bias; the multisine
    /// itself has zero mean.
    #[arg(
        long,
        value_name = "NM",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub offset_nm: f64,
}

/// What the file says about the experiment, besides the samples.
struct Header<'a> {
    scene: &'a Path,
    ms: &'a Multisine,
    offset_nm: f64,
}

impl Header<'_> {
    fn lines(&self) -> Vec<(&'static str, String)> {
        let s = self.ms.spec();
        let w = self.ms.freq_rad_s();
        vec![
            ("dt_s", format!("{}", s.dt_s)),
            ("period_samples", self.ms.period_samples().to_string()),
            ("transient_periods", s.transient_periods.to_string()),
            ("periods", s.periods.to_string()),
            ("samples", self.ms.total_samples().to_string()),
            ("lines", self.ms.harmonics().len().to_string()),
            (
                "band_rad_s",
                format!(
                    "[{}, {}]",
                    w.first().unwrap_or(&0.0),
                    w.last().unwrap_or(&0.0)
                ),
            ),
            ("peak_torque_nm", format!("{}", s.peak_torque_nm)),
            ("offset_nm", format!("{}", self.offset_nm)),
        ]
    }

    fn csv(&self) -> String {
        let mut text = format!(
            "# flexarm excitation of {}: a periodic multisine (zero mean, every line a \
             harmonic of the period)\n",
            self.scene.display()
        );
        for (k, v) in self.lines() {
            let _ = writeln!(text, "# {k} = {v}");
        }
        text.push_str("time_s,torque_nm\n");
        text
    }

    fn json(&self) -> serde_json::Value {
        let s = self.ms.spec();
        let torque: Vec<f64> = self
            .ms
            .signal()
            .iter()
            .map(|u| u + self.offset_nm)
            .collect();
        serde_json::json!({
            "format": "flexarm-excitation/1",
            "scene": self.scene.display().to_string(),
            "kind": "multisine",
            "dt_s": s.dt_s,
            "period_samples": self.ms.period_samples(),
            "transient_periods": s.transient_periods,
            "periods": s.periods,
            "samples": self.ms.total_samples(),
            "harmonics": self.ms.harmonics(),
            "freq_rad_s": self.ms.freq_rad_s(),
            "amplitudes_nm": self.ms.amplitudes_nm(),
            "peak_torque_nm": s.peak_torque_nm,
            "offset_nm": self.offset_nm,
            "torque_nm": torque,
        })
    }
}

/// Runs `flexarm excitation`.
///
/// # Errors
/// An invalid scene, a scene without an experiment, a non-finite offset, or a file that
/// cannot be written.
pub fn run(args: &ExcitationArgs) -> Result<u8> {
    let loaded = LoadedScene::load(&args.scene)?;
    let Some(ident) = &loaded.plan.ident else {
        bail!(
            "{}: `identification.mode` is \"nominal\": no experiment is planned; set \
             [identification] mode = \"experiment\" with band_rad_s, lines, periods, amplitude_nm",
            args.scene.display()
        );
    };
    if !args.offset_nm.is_finite() {
        bail!(
            "--offset-nm is {}: must be a finite torque (N·m)",
            args.offset_nm
        );
    }
    let ms = Multisine::new(ident.excitation.clone())
        .with_context(|| format!("{}: the excitation", args.scene.display()))?;
    let header = Header {
        scene: &args.scene,
        ms: &ms,
        offset_nm: args.offset_nm,
    };
    match args.format {
        ExcitationFormat::Csv => {
            let mut text = header.csv();
            let dt = ms.dt_s();
            for (k, u) in ms.signal().iter().enumerate() {
                let _ = writeln!(text, "{},{}", k as f64 * dt, u + args.offset_nm);
            }
            crate::files::write_atomic(&args.out, text.as_bytes())?;
        }
        ExcitationFormat::Json => {
            let text = serde_json::to_string(&header.json())? + "\n";
            crate::files::write_atomic(&args.out, text.as_bytes())?;
        }
    }
    crate::outln!(
        "wrote {}: {} samples ({} transient + {} measured periods of {} samples at dt_s = {}), \
         {} lines, peak {} N·m",
        args.out.display(),
        ms.total_samples(),
        ms.spec().transient_periods,
        ms.spec().periods,
        ms.period_samples(),
        ms.dt_s(),
        ms.harmonics().len(),
        ms.spec().peak_torque_nm
    );
    Ok(EXIT_OK)
}
