//! Starting an external controller: the public entry, with the crate's error type.

use crate::{Error, ExternalController, ExternalSpec};

impl ExternalController {
    /// Starts the program and exchanges the hello lines.
    ///
    /// # Errors
    /// [`Error::Start`], naming the controller: the program cannot start, or does not answer
    /// the hello with `flexarm-controller 1` within [`START_TIMEOUT_S`](crate::START_TIMEOUT_S).
    pub fn start(name: &str, spec: &ExternalSpec, dt_s: f64) -> Result<Self, Error> {
        Self::open(name, spec, dt_s).map_err(|message| Error::Start { message })
    }
}
