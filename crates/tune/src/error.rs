//! The one error type of `flexarm-tune`.

/// Everything that can go wrong while tuning.
///
/// A bad spec or problem is reported by name with its allowed range; an infeasible request
/// is a value of the outcome ([`crate::TuneOutcome::feasible`]), an error only where a
/// result needs a feasible design (the trade-off curve). Nothing here panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter of the spec or the problem is outside the range it is allowed to take.
    #[error("invalid parameter `{name}` = {}: must be {allowed}", flexarm_control::check::Num(*value))]
    InvalidParameter {
        /// Name of the parameter (the scene field / flag, e.g. `neighbourhood_gain`, `a.lo`).
        name: String,
        /// The value that was given.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// The request cannot be met (the trade-off curve of an infeasible spec).
    #[error("infeasible: {reason}")]
    Infeasible {
        /// Why.
        reason: String,
    },
    /// The stop flag was raised ([`crate::tune_with_stop`]): the search ended early, with no
    /// result.
    #[error("interrupted: the tuning was stopped")]
    Interrupted,
    /// An error from the control crate (the plant's validation, its discretisation).
    #[error(transparent)]
    Control(#[from] flexarm_control::Error),
}

impl Error {
    /// The name of the invalid parameter, whether this crate or the control crate refused
    /// it (`None` for any other error).
    #[must_use]
    pub fn parameter(&self) -> Option<&str> {
        match self {
            Self::InvalidParameter { name, .. }
            | Self::Control(flexarm_control::Error::InvalidParameter { name, .. }) => Some(name),
            _ => None,
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) use flexarm_control::check::check_positive;

flexarm_control::impl_invalid_parameter!(Error);

#[cfg(test)]
mod tests {
    use super::Error;

    #[test]
    fn messages_match_the_control_crate_and_name_the_parameter() {
        let own = Error::invalid("neighbourhood_gain", 0.75, "in [0, 0.5]");
        let control = flexarm_control::Error::invalid("neighbourhood_gain", 0.75, "in [0, 0.5]");
        // The same text as the control crate's error (what the tuner printed before it was
        // its own crate).
        assert_eq!(
            own.to_string(),
            "invalid parameter `neighbourhood_gain` = 0.75: must be in [0, 0.5]"
        );
        assert_eq!(own.to_string(), control.to_string());
        assert_eq!(own.parameter(), Some("neighbourhood_gain"));
        let wrapped = Error::from(flexarm_control::Error::invalid("dt_s", 0.0, "> 0"));
        assert_eq!(wrapped.parameter(), Some("dt_s"));
        assert_eq!(
            wrapped.to_string(),
            "invalid parameter `dt_s` = 0: must be > 0"
        );
        let infeasible = Error::Infeasible {
            reason: "tuning: vm_min cannot be met".into(),
        };
        assert_eq!(infeasible.parameter(), None);
        assert_eq!(
            infeasible.to_string(),
            flexarm_control::Error::Infeasible {
                reason: "tuning: vm_min cannot be met".into()
            }
            .to_string()
        );
    }
}
