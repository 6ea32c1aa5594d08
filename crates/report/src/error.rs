//! The report crate's one error type (each message complete on one line).

/// Everything that can go wrong while computing a study or drawing a figure.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A figure cannot be drawn from its data.
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// A control-crate computation failed.
    #[error("{context}: {cause}")]
    Control {
        /// What was being done.
        context: String,
        /// The control crate's error.
        cause: flexarm_control::Error,
    },
    /// The scenario layer failed (e.g. a design's feedback controller).
    #[error(transparent)]
    Scenario(#[from] flexarm_scenario::Error),
    /// The identification crate failed (FRF estimate of the report).
    #[error("{context}: {cause}")]
    Ident {
        /// What was being done.
        context: String,
        /// The identification crate's error.
        cause: flexarm_ident::Error,
    },
    /// A study parameter out of range.
    #[error("{0}")]
    Invalid(String),
    /// A study was stopped by a signal.
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    pub(crate) fn control(context: impl Into<String>, cause: flexarm_control::Error) -> Self {
        Self::Control {
            context: context.into(),
            cause,
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
