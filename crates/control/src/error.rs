//! The one error type of `flexarm-control`.

/// Everything that can go wrong in `flexarm-control`.
///
/// Numerical failure is a value: an infeasible design, a singular interpolation or a
/// parameter outside its range is reported here, never as a panic.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside the range it is allowed to take.
    #[error("invalid parameter `{name}` = {}: must be {allowed}", crate::check::Num(*value))]
    InvalidParameter {
        /// Name of the parameter (with its unit suffix, e.g. `delay_s`).
        name: String,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words (e.g. `> 0`, `in (0, 1)`).
        allowed: String,
    },
    /// A linear system that had to be solved is singular (or numerically so).
    #[error("singular problem: {what}")]
    Singular {
        /// What was being solved.
        what: String,
    },
    /// The requested design or analysis cannot be carried out for these inputs.
    #[error("infeasible: {reason}")]
    Infeasible {
        /// Why.
        reason: String,
    },
    /// A transfer function is improper where a proper one is needed.
    #[error(
        "transfer function is improper (numerator degree {num_degree} > denominator degree {den_degree}): {what}"
    )]
    Improper {
        /// What needed a proper transfer function.
        what: String,
        /// Degree of the numerator.
        num_degree: usize,
        /// Degree of the denominator.
        den_degree: usize,
    },
    /// A numerical procedure did not reach its tolerance.
    #[error("numerical failure: {what}")]
    Numerical {
        /// What failed.
        what: String,
    },
    /// A stop flag (a signal handler's) was raised: the computation ended early, with no
    /// result (e.g. [`crate::analysis::vm_map_checked_with_stop`]).
    #[error("interrupted: {what} was stopped")]
    Interrupted {
        /// What was stopped.
        what: String,
    },
    /// An iterative procedure hit its iteration, evaluation or size cap before finishing
    /// (the inputs are outside the range the analysis can resolve; see
    /// [`crate::analysis::check_admissible`]).
    #[error("did not converge: {what} (cap: {limit})")]
    NotConverged {
        /// What was being computed, with the quantity that made it too expensive.
        what: String,
        /// The cap that was reached (iterations, evaluations or points).
        limit: usize,
    },
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) use crate::check::{check_non_negative, check_positive};

crate::impl_invalid_parameter!(Error);
