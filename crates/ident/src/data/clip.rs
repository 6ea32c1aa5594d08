//! The clipping check of a measured record: a run of samples flat at the signal's extreme
//! is a saturated drive or sensor, refused with its lines.

use super::{CLIP_RUN_SAMPLES, MeasuredRecord};
use crate::error::{Error, Result};

/// A run of at least [`CLIP_RUN_SAMPLES`] samples flat at the signal's extreme, refused
/// (a two-level torque, e.g. a PRBS, is flat by design and not checked).
pub(super) fn check_clipping(record: &MeasuredRecord, torque: bool) -> Result<()> {
    let (x, name) = if torque {
        (&record.torque_nm, "torque")
    } else {
        (&record.rate_rad_s, "rate")
    };
    let valid = |k: usize| !record.touches_missing(&(k..k + 1));
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (k, &v) in x.iter().enumerate() {
        if valid(k) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::record(
            None,
            format!("the {name} is constant ({lo}): there is nothing to identify from"),
        ));
    }
    let tol = 1e-9 * (hi - lo);
    if torque {
        let at_levels = x
            .iter()
            .filter(|&&v| (v - lo).abs() <= tol || (v - hi).abs() <= tol)
            .count();
        if at_levels * 10 >= 9 * x.len() {
            return Ok(());
        }
    }
    for level in [hi, lo] {
        let mut run = 0usize;
        for (k, &v) in x.iter().enumerate() {
            if valid(k) && (v - level).abs() <= tol {
                run += 1;
                continue;
            }
            if run >= CLIP_RUN_SAMPLES {
                let start = k - run;
                return Err(clipped(record, name, level, start, k - 1, run));
            }
            run = 0;
        }
        if run >= CLIP_RUN_SAMPLES {
            let start = x.len() - run;
            return Err(clipped(record, name, level, start, x.len() - 1, run));
        }
    }
    Ok(())
}

fn clipped(
    record: &MeasuredRecord,
    name: &str,
    level: f64,
    first: usize,
    last: usize,
    run: usize,
) -> Error {
    let unit = if name == "torque" { "N·m" } else { "rad/s" };
    let what = if name == "torque" {
        "the drive saturated"
    } else {
        "the sensor saturated"
    };
    Error::record(
        Some(record.line_of(first)),
        format!(
            "the {name} is clipped at {level} {unit} for {run} samples (lines {}–{}): {what}, \
             and a clipped record is not the linear plant; lower the excitation's amplitude, \
             or cut the record before this line",
            record.line_of(first),
            record.line_of(last)
        ),
    )
}
