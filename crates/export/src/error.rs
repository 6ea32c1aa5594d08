//! The crate's one error type. The messages read as the scenario layer's did before the
//! export had its own crate (`export: …`, `context: cause`).

/// A controller that cannot be written, or a document that cannot be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A controller that cannot be exported, or an export document that cannot be read.
    #[error("export: {message}")]
    Export {
        /// What is wrong.
        message: String,
    },
    /// The control crate refused a controller's coefficients (discretisation, PID).
    #[error("{context}: {cause}")]
    Control {
        /// What was being done ("export").
        context: String,
        /// The control crate's error.
        cause: flexarm_control::Error,
    },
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
