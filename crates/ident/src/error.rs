//! The one error type of `flexarm-ident`.

/// Everything that can go wrong while exciting, estimating or fitting.
///
/// Bad input (a record too short, a band above Nyquist, no excitation, a NaN) and numerical
/// failure (a fit that does not converge) are values, never panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside the range it is allowed to take.
    #[error("invalid parameter `{name}` = {}: must be {allowed}", flexarm_control::check::Num(*value))]
    InvalidParameter {
        /// Name of the parameter (with its unit suffix, e.g. `band_hi_rad_s`).
        name: String,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The record does not hold enough whole excitation periods.
    #[error(
        "record too short: {samples} samples hold {periods} usable period(s) of {period_samples} samples; at least {needed} are needed"
    )]
    RecordTooShort {
        /// Samples in the record.
        samples: usize,
        /// Samples per excitation period.
        period_samples: usize,
        /// Usable periods found (after the discarded transient).
        periods: usize,
        /// Periods needed.
        needed: usize,
    },
    /// A signal contains NaN or an infinity.
    #[error("non-finite value in `{signal}` at sample {index}")]
    NonFinite {
        /// Which signal.
        signal: String,
        /// Index of the first non-finite sample.
        index: usize,
    },
    /// The input carries no energy at (some of) the lines to estimate.
    #[error("zero excitation: {what}")]
    ZeroExcitation {
        /// Where the excitation is missing.
        what: String,
    },
    /// The data and the request do not fit together (lengths, sample times, counts).
    #[error("inconsistent data: {what}")]
    Inconsistent {
        /// What disagrees.
        what: String,
    },
    /// The parametric fit did not converge.
    #[error(
        "fit did not converge after {iterations} iterations (weighted cost {cost:.6e}): {reason}"
    )]
    NotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Weighted cost `Σ r²` reached.
        cost: f64,
        /// Why it stopped.
        reason: String,
    },
    /// A linear system that had to be solved is singular.
    #[error("singular problem: {what}")]
    Singular {
        /// What was being solved.
        what: String,
    },
    /// The best optimum of a fit has a parameter at the bound of its range (a damping at
    /// the transform's limit, a mode's frequency outside the excited lines): the data did
    /// not fix it, so the model at this order is not identified.
    #[error(
        "the {n_modes}-mode fit did not identify {}: {} (χ² {chi2:.4e}); the model at this order is not identified",
        modes_text(modes),
        parameters.join(", ")
    )]
    AtBound {
        /// Flexible modes fitted.
        n_modes: usize,
        /// The modes (1-based, as in the table's `mode k`) with a parameter at its bound
        /// (`0` for the drive pair).
        modes: Vec<usize>,
        /// Each parameter at its bound, with its value and the bound, in words.
        parameters: Vec<String>,
        /// The weighted cost of that optimum.
        chi2: f64,
    },
    /// The best optimum is free of bounds, but the data do not resolve some of its modes
    /// (`crate::fit::mode_significance`: removing the mode does not raise χ² significantly,
    /// or its frequency's σ is too large): the model at this order is not identified.
    #[error(
        "the {n_modes}-mode fit did not resolve {}: {}; the model at this order is not identified",
        modes_text(modes),
        reasons.join("; ")
    )]
    NotResolved {
        /// Flexible modes fitted.
        n_modes: usize,
        /// The modes (1-based) the data do not resolve.
        modes: Vec<usize>,
        /// Per mode, why (`mode k: …`).
        reasons: Vec<String>,
    },
    /// A measured record (a file read by [`crate::data`]) that cannot be used as it is:
    /// a row (its 1-based line in the file), or the whole record (`line` is `None`).
    #[error("{}{reason}", line.map_or_else(String::new, |l| format!("line {l}: ")))]
    BadRecord {
        /// The 1-based line of the file, when one row is at fault.
        line: Option<u64>,
        /// What is wrong, and what to do about it.
        reason: String,
    },
    /// An error from the control crate (model validation, polynomial roots, …).
    #[error(transparent)]
    Control(#[from] flexarm_control::Error),
}

/// `mode 3`, `modes 2 and 3`, `the drive pair and mode 1` (`0` is the drive pair).
fn modes_text(modes: &[usize]) -> String {
    let names: Vec<String> = modes
        .iter()
        .map(|&k| {
            if k == 0 {
                "the drive pair".to_owned()
            } else {
                format!("mode {k}")
            }
        })
        .collect();
    match names.as_slice() {
        [] => "every mode".to_owned(),
        [one] => one.clone(),
        [init @ .., last] => format!("{} and {last}", init.join(", ")),
    }
}

impl Error {
    /// A [`Error::BadRecord`] at `line` (or of the whole record).
    pub(crate) fn record(line: Option<u64>, reason: impl Into<String>) -> Self {
        Self::BadRecord {
            line,
            reason: reason.into(),
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) use flexarm_control::check::check_positive;

flexarm_control::impl_invalid_parameter!(Error);

/// Index of the first non-finite sample, as an error.
pub(crate) fn check_finite(signal: &str, data: &[f64]) -> Result<()> {
    match data.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(Error::NonFinite {
            signal: signal.into(),
            index,
        }),
        None => Ok(()),
    }
}
