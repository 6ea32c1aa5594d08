//! Identification from measured records: a real arm's torque and hub rate, read from a file.
//!
//! ```text
//! CSV (header; time, torque, rate columns) ─ csv::read_csv (streaming; f64 columns only)
//!   ─▶ MeasuredRecord { dt, torque, rate, missing sample ranges, notes }
//!   ─▶ estimate::estimate_record
//!        Δy = y[k] − y[k−1]          (the integrator removed exactly: a torque offset's ramp
//!                                     in rate becomes a constant, a random walk stationary)
//!        clipping check (torque or rate flat at its extreme value: refused, with the lines)
//!        period of the torque found? (normalised autocorrelation ≥ 0.999, then checked
//!                                     sample by sample over the whole record)
//!        ├─ yes: periodic — per clean period FFT, the excited lines, mean and σ per line
//!        │       over the periods (as crate::frf::estimate), linear drift removed exactly
//!        └─ no:  H1 — Hann windows, 50 % overlap, S_yu/S_uu at every second bin,
//!                coherence γ², σ² = S_yy(1 − γ²)/(S_uu·n_eff)
//!        G = H_Δ / (1 − e^{−jωdt})
//!   ─▶ DataFrf { Frf, estimator, coherence per line } ─▶ crate::order::fit_order
//! ```
//!
//! What a messy record gets (each case is tested with its message):
//! - **time stamps** must lie on a uniform grid `t0 + k·dt` (dt from `--dt`, or the median
//!   of the first 1000 steps); a stamp off the grid by more than a tenth of `dt` is refused
//!   naming its line (resample the record first), a stamp that does not increase too;
//! - **missing samples** (a gap in the time stamps, a NaN or empty cell) are marked: the
//!   periods or windows that touch them are left out of the estimate, never interpolated;
//! - **a torque offset or linear drift** is removed (the integrator turns it into a ramp or
//!   a parabola in rate, which `Δy` and the trend removal take out), with a note;
//! - **a clipped segment** (torque or rate flat at its extreme for [`CLIP_RUN_SAMPLES`] or
//!   more samples, unless the torque is a two-level signal such as a PRBS) is refused with
//!   its lines: a saturated drive or sensor is not the linear plant;
//! - **a record too short** for the periods, the windows or a mode's half-power band is
//!   refused with the length it would need.

mod clip;
pub mod csv;
pub mod estimate;

pub use csv::{CsvColumns, read_csv};
pub use estimate::{DataFrf, EstimateOptions, Estimator, estimate_record, h1_delay_factor};

use std::ops::Range;

/// A record read from a file: uniform samples, some of them missing.
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredRecord {
    /// Sample time (s).
    pub dt_s: f64,
    /// Time of the first sample (s).
    pub t0_s: f64,
    /// Torque (N·m), one per sample (0 where missing).
    pub torque_nm: Vec<f64>,
    /// Hub rate (rad/s), one per sample (0 where missing).
    pub rate_rad_s: Vec<f64>,
    /// The file line of each sample is not kept; this maps a sample back to its line for
    /// messages: `(first sample, its line)` at every point the mapping changes (gaps,
    /// skipped lines).
    pub line_marks: Vec<(usize, u64)>,
    /// Sample ranges without data (gaps in the time stamps, NaN or empty cells), sorted and
    /// merged.
    pub missing: Vec<Range<usize>>,
    /// Rows read.
    pub rows: u64,
    /// What the reader did, in words (missing samples, the time grid).
    pub notes: Vec<String>,
}

impl MeasuredRecord {
    /// Samples (including the missing ones).
    #[must_use]
    pub fn len(&self) -> usize {
        self.torque_nm.len()
    }

    /// Whether there are no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.torque_nm.is_empty()
    }

    /// The file line of sample `k` (as read; missing samples of a gap give the line after
    /// the gap).
    #[must_use]
    pub fn line_of(&self, k: usize) -> u64 {
        let i = self.line_marks.partition_point(|&(s, _)| s <= k);
        match i.checked_sub(1).map(|i| self.line_marks[i]) {
            Some((s, l)) => l + (k - s) as u64,
            None => 0,
        }
    }

    /// Marks samples `range` missing (kept sorted and merged).
    pub fn mark_missing(&mut self, range: Range<usize>) {
        if range.is_empty() {
            return;
        }
        if let Some(last) = self.missing.last_mut()
            && range.start <= last.end
        {
            last.end = last.end.max(range.end);
            return;
        }
        self.missing.push(range);
    }

    /// Whether any sample of `range` is missing.
    #[must_use]
    pub fn touches_missing(&self, range: &Range<usize>) -> bool {
        let i = self.missing.partition_point(|m| m.end <= range.start);
        self.missing
            .get(i)
            .is_some_and(|m| m.start < range.end && range.start < m.end)
    }

    /// Missing samples in total.
    #[must_use]
    pub fn missing_samples(&self) -> usize {
        self.missing.iter().map(ExactSizeIterator::len).sum()
    }
}

/// Consecutive samples flat at the signal's extreme that make a clipped segment.
pub const CLIP_RUN_SAMPLES: usize = 5;

/// Most samples a record may hold (two `f64` columns: 800 MB).
pub const MAX_SAMPLES: usize = 50_000_000;

/// Everything [`identify_record`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordIdentification {
    /// The non-parametric estimate the fit used (an H1 one corrected for the delay found).
    pub frf: DataFrf,
    /// The order search and the chosen fit.
    pub selection: crate::OrderSelection,
}

/// Estimates the response of `record` ([`estimate_record`]) and fits it at `order`
/// ([`crate::fit_order`]); an H1 estimate is then divided by the window's leakage at the
/// delay found ([`DataFrf::correct_for_delay`]) and fitted again from that model (the
/// refinement); the model must be resolved by the estimate's lines
/// ([`DataFrf::check_resolution`]).
///
/// # Errors
/// As [`estimate_record`], [`crate::fit_order`] and [`DataFrf::check_resolution`].
pub fn identify_record(
    record: MeasuredRecord,
    estimate: &EstimateOptions,
    fit: &crate::FitOptions,
    order: crate::ModelOrder,
) -> crate::Result<RecordIdentification> {
    let mut frf = estimate_record(record, estimate)?;
    let mut selection = crate::fit_order(&frf.frf, fit, order)?;
    if matches!(frf.estimator, Estimator::H1 { .. }) {
        frf.correct_for_delay(selection.identified.model.delay_s);
        let again = crate::FitOptions {
            initial: Some(selection.identified.model.clone()),
            ..fit.clone()
        };
        selection = crate::fit_order(
            &frf.frf,
            &again,
            crate::ModelOrder::Fixed(selection.n_modes),
        )
        .map(|mut s| {
            s.tried = selection.tried.clone();
            s.rule = selection.rule;
            s.warnings.extend(selection.warnings.iter().cloned());
            s
        })?;
    }
    frf.check_resolution(&selection.identified.model)?;
    Ok(RecordIdentification { frf, selection })
}
