//! The crate's one error type.

/// Why an external controller could not be started.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The program cannot start, or does not answer the hello (the message names the
    /// controller, the command and the program's last standard-error lines).
    #[error("{message}")]
    Start {
        /// What happened.
        message: String,
    },
}
