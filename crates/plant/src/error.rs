//! The one error type of `flexarm-plant`.

/// Everything that can go wrong in `flexarm-plant`.
///
/// Bad parameters are reported by name with their allowed range; nothing in this crate
/// panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is outside the range it is allowed to take.
    #[error("invalid parameter `{name}` = {}: must be {allowed}", flexarm_control::check::Num(*value))]
    InvalidParameter {
        /// Name of the parameter (with its path and unit suffix, e.g. `delay.input_delay_s`).
        name: String,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The model cannot be expressed in the requested form (e.g. a hub with viscous friction
    /// has no pure integrator, so it has no `K/s · R0(s)` form).
    #[error("not representable: {what}")]
    NotRepresentable {
        /// What could not be represented, and why.
        what: String,
    },
    /// The physics engine rejected the model (should not happen for validated parameters).
    #[error("physics engine: {what}")]
    Engine {
        /// What failed.
        what: String,
    },
    /// An error from the control toolkit (discretisation, transfer functions).
    #[error(transparent)]
    Control(#[from] flexarm_control::Error),
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) use flexarm_control::check::{check_non_negative, check_positive};

flexarm_control::impl_invalid_parameter!(Error);
