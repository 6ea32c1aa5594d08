//! The scenario crate's one error type. Each variant's message is complete (context and
//! cause on one line), so a binary prints it once with no repeated causes.

use std::path::PathBuf;

use crate::scene::{FieldPath, SceneError};

/// Everything that can go wrong while planning, running or logging a scene.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The scene file cannot be read or is not a valid scene (file:line:col).
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A control-crate computation failed (design, analysis, discretisation).
    #[error("{context}: {cause}")]
    Control {
        /// What was being done, e.g. "controller\[0\] `proposed`".
        context: String,
        /// The scene field the failure is about, when one is known.
        field: Option<FieldPath>,
        /// The control crate's error.
        cause: flexarm_control::Error,
    },
    /// Tuning a controller failed (an invalid spec or plant, an infeasible request).
    #[error("{context}: {cause}")]
    Tune {
        /// What was being done, e.g. "controller\[0\] `proposed`: tuning".
        context: String,
        /// The scene field the failure is about, when one is known.
        field: Option<FieldPath>,
        /// The tuning crate's error.
        cause: flexarm_tune::Error,
    },
    /// The plant could not be built or stepped.
    #[error("{context}: {cause}")]
    Plant {
        /// What was being done.
        context: String,
        /// The plant crate's error.
        cause: flexarm_plant::Error,
    },
    /// The identification experiment or fit failed.
    #[error("{context}: {cause}")]
    Ident {
        /// What was being done.
        context: String,
        /// The identification crate's error.
        cause: flexarm_ident::Error,
    },
    /// The identification experiment's response is not the arm's: the simulation diverged,
    /// or its hub does not follow the torque (see `pipeline::identify::DIVERGED_RATIO`).
    #[error(
        "identification experiment: the simulated arm {}: its measured response is {} × its \
         linear model's at the excited lines (median; a sound simulation agrees within a few \
         per cent){}",
        if *ratio > 1.0 { "diverged" } else { "does not follow the torque" },
        if *ratio == 0.0 || !ratio.is_finite() {
            format!("{ratio}")
        } else {
            format!("{ratio:.3e}")
        },
        if matches!(backend, flexarm_plant::Backend::Rapier) {
            format!("; rapier's integrator fails on this arm at `sim.substeps` = {substeps}: \
                     raise it (stiff, fine chains need more)")
        } else {
            String::new()
        }
    )]
    Diverged {
        /// The backend that ran the experiment.
        backend: flexarm_plant::Backend,
        /// Median over the lines of |measured| / |model|.
        ratio: f64,
        /// The scene's `sim.substeps`.
        substeps: usize,
    },
    /// The MCAP log could not be written.
    #[error("{}: cannot write the log: {cause}", path.display())]
    Log {
        /// The log file.
        path: PathBuf,
        /// The writer's error (the log's `McapLogError`, boxed: the scenario's error type does
        /// not depend on the log).
        cause: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A file or folder could not be read or written.
    #[error("{}: {what}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done ("cannot create the folder").
        what: &'static str,
        /// The I/O error.
        cause: std::io::Error,
    },
    /// A simulation thread panicked (a bug): its run has no result.
    #[error("a simulation thread panicked; its run has no result")]
    ThreadPanicked,
    /// A simulation ended without completing or being interrupted.
    #[error("a simulation did not complete")]
    Incomplete,
    /// A scene's external controller needs the user's permission to start a program.
    #[error(
        "controller `{controller}` is kind = \"external\": it starts the program `{command}`; a scene file never starts a program by itself, pass --allow-external to run it"
    )]
    ExternalNotAllowed {
        /// The controller's name.
        controller: String,
        /// The command it would run.
        command: String,
    },
    /// A controller that cannot be exported, or an export document that cannot be read.
    #[error("export: {message}")]
    Export {
        /// What is wrong.
        message: String,
    },
    /// An external controller failed (message names the controller and the sample).
    #[error("{message}")]
    External {
        /// What happened.
        message: String,
    },
}

/// The export's errors, with the messages they had as this crate's own.
impl From<flexarm_export::Error> for Error {
    fn from(e: flexarm_export::Error) -> Self {
        match e {
            flexarm_export::Error::Control { context, cause } => Self::control(context, cause),
            flexarm_export::Error::Export { message } => Self::Export { message },
            other => Self::Export {
                message: other.to_string(),
            },
        }
    }
}

impl Error {
    /// The scene field this error is about, when known.
    #[must_use]
    pub fn field(&self) -> Option<&FieldPath> {
        match self {
            Self::Control { field, .. } | Self::Tune { field, .. } => field.as_ref(),
            _ => None,
        }
    }

    pub(crate) fn control(context: impl Into<String>, cause: flexarm_control::Error) -> Self {
        Self::Control {
            context: context.into(),
            field: None,
            cause,
        }
    }

    pub(crate) fn plant(context: impl Into<String>, cause: flexarm_plant::Error) -> Self {
        Self::Plant {
            context: context.into(),
            cause,
        }
    }

    pub(crate) fn ident(context: impl Into<String>, cause: flexarm_ident::Error) -> Self {
        Self::Ident {
            context: context.into(),
            cause,
        }
    }
}

/// `Result` with [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
