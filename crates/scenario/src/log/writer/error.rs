//! The writer's error type.

use std::path::PathBuf;

/// Everything that can go wrong while writing an MCAP log.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum McapLogError {
    /// A file-system operation failed.
    #[error("MCAP log {}: {what}: {cause}", path.display())]
    Io {
        /// The file concerned (the temporary or the final path).
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// The MCAP writer failed.
    #[error("MCAP log {}: {what}: {cause}", path.display())]
    Mcap {
        /// The temporary file being written.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The underlying error.
        cause: std::io::Error,
    },
    /// A message holds a non-finite number (or a `null`, which is how NaN/inf arrive).
    #[error(
        "message on `{topic}` at t = {time_ns} ns: field `{field}` is not a finite number (NaN, inf and null cannot be logged)"
    )]
    NonFinite {
        /// Topic of the refused message.
        topic: String,
        /// Log time of the refused message.
        time_ns: u64,
        /// Path of the offending field (e.g. `transforms[0].translation.x`).
        field: String,
    },
    /// A message is earlier than a time that has already been written.
    #[error(
        "message on `{topic}` at t = {time_ns} ns is earlier than {flushed_ns} ns, which has already been written (log times must not decrease)"
    )]
    OutOfOrder {
        /// Topic of the refused message.
        topic: String,
        /// Its log time.
        time_ns: u64,
        /// The time up to which the log has been flushed.
        flushed_ns: u64,
    },
    /// A topic or schema name is registered twice with different contents.
    #[error("conflicting registration of {what} `{name}`: {reason}")]
    Conflict {
        /// `topic` or `schema`.
        what: &'static str,
        /// The topic or schema name.
        name: String,
        /// What differs.
        reason: String,
    },
    /// A consumer of the log stream (e.g. a live viewer connection) failed.
    #[error("log sink `{sink}`: {cause}")]
    Sink {
        /// Which sink.
        sink: String,
        /// The underlying error.
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A JSON schema is not valid JSON, or a message cannot be serialised.
    #[error("{what}: {cause}")]
    Json {
        /// What was being converted.
        what: String,
        /// The underlying error.
        cause: serde_json::Error,
    },
    /// A [`ChannelId`](super::ChannelId) that this log did not hand out, or a record of the wrong shape.
    #[error("invalid argument `{name}`: {reason}")]
    Invalid {
        /// The argument.
        name: &'static str,
        /// Why it is refused.
        reason: String,
    },
}

/// `Result` with [`McapLogError`].
pub type Result<T, E = McapLogError> = std::result::Result<T, E>;
