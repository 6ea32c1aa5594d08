//! # flexarm-python
//!
//! The extension module `flexarm._flexarm` behind the Python package `flexarm`
//! (`python/flexarm/`). It is glue only: every number comes from the Rust crates.
//!
//! ```text
//! Python (flexarm/__init__.py: classes, NumPy arrays, to_control)
//!   └─ _flexarm (this crate)
//!        design.rs  design / margins / stable   → flexarm_control (SmithDesign, OpenLoop)
//!        ident.rs   identify (multisine record) → flexarm_ident (estimate, fit_order)
//!        scene.rs   run_scene / read_log        → flexarm_scenario (LoadedScene, run_scene,
//!                                                 log::write) and the mcap crate
//! ```
//! Every entry point releases the GIL while the Rust crates work ([`Python::detach`]) and
//! catches panics there ([`std::panic::catch_unwind`]): a failure reaches Python as a
//! `flexarm.FlexarmError` carrying the message the command-line tool prints, never as a panic.

use std::panic::{AssertUnwindSafe, catch_unwind};

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

mod design;
mod ident;
mod scene;

create_exception!(
    _flexarm,
    FlexarmError,
    PyException,
    "An error of flexarm: bad input (naming the argument and its allowed range), a scene \
     file's error (file:line:col) or a failed computation."
);

/// Runs `work` without the GIL and with panics caught: its error, or a panic's message,
/// becomes a [`FlexarmError`].
pub(crate) fn guarded<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> Result<T, String> + Send,
{
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(work)));
    match outcome {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(msg)) => Err(FlexarmError::new_err(msg)),
        Err(panic) => {
            let what = panic
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(FlexarmError::new_err(format!(
                "internal error (a bug in flexarm, please report it): {what}"
            )))
        }
    }
}

/// Checks that every value of `values` (argument `name`) is finite.
pub(crate) fn check_finite(name: &str, values: &[f64]) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(format!(
            "{name}[{i}] = {}: must be finite (no NaN or infinity)",
            values[i]
        )),
        None => Ok(()),
    }
}

/// The extension module `flexarm._flexarm`.
#[pymodule]
fn _flexarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FlexarmError", m.py().get_type::<FlexarmError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    design::register(m)?;
    ident::register(m)?;
    scene::register(m)?;
    Ok(())
}
