//! Starting an external controller: the public entry, with the crate's error type.

use std::sync::atomic::AtomicBool;

use crate::{Error, ExternalController, ExternalSpec};

impl<'a> ExternalController<'a> {
    /// Starts the program and exchanges the hello lines.
    ///
    /// # Errors
    /// [`Error::Start`], naming the controller: the program cannot start, or does not answer
    /// the hello with `flexarm-controller 1` within [`START_TIMEOUT_S`](crate::START_TIMEOUT_S)
    /// (or `stop` rose: every wait gives up soon after the stop flag is raised).
    pub fn start(
        name: &str,
        spec: &ExternalSpec,
        dt_s: f64,
        stop: Option<&'a AtomicBool>,
    ) -> Result<Self, Error> {
        Self::open(name, spec, dt_s, stop).map_err(|message| Error::Start { message })
    }
}
