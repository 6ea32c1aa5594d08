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
    /// The MCAP writer (the `mcap` crate) failed.
    #[error("MCAP log {}: {what}: {}", path.display(), describe(cause))]
    Mcap {
        /// The temporary file being written.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The underlying error.
        cause: mcap::McapError,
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

/// The text of a writer error: an I/O error's own message (the `mcap` crate's `Io` variant
/// says only "I/O error from writing, …").
fn describe(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

/// Refuses a string, map or schema whose length MCAP cannot store (a `u32` prefix).
pub(super) fn fits_u32(what: &str, n: usize) -> std::io::Result<()> {
    if u32::try_from(n).is_ok() {
        Ok(())
    } else {
        Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("{what} is {n} bytes; an MCAP record holds at most 4294967295"),
        ))
    }
}

/// `Result` with [`McapLogError`].
pub type Result<T, E = McapLogError> = std::result::Result<T, E>;

#[cfg(test)]
mod tests {
    use super::fits_u32;

    #[test]
    fn a_length_mcap_cannot_store_is_refused_not_saturated() {
        assert!(fits_u32("a topic", 0).is_ok());
        assert!(fits_u32("a topic", u32::MAX as usize).is_ok());
        #[cfg(target_pointer_width = "64")]
        {
            let e = fits_u32("a topic", u32::MAX as usize + 1).expect_err("too long");
            assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
            assert_eq!(
                e.to_string(),
                "a topic is 4294967296 bytes; an MCAP record holds at most 4294967295"
            );
        }
    }
}
