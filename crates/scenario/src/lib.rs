//! # flexarm-scenario
//!
//! The scenario layer under the `flexarm` binary: scene files, the typed plan checked once,
//! the pipeline that consumes it, and the MCAP log.
//!
//! ```text
//! scenes/*.toml ─ scene::Scene (serde format, file:line:col errors)
//!                   └ plan::ScenePlan::new  every range, cross-reference and model-level check;
//!                                           defaults filled in; preflight designs
//!                       └ pipeline::run_scene  identify → design → closed loops → metrics
//!                                              → expectations
//!                           └ log::write       MCAP: loop signals, poses, identification,
//!                                              metadata, the scene file
//! ```
//!
//! `flexarm check` stops after the plan, `flexarm run` goes to the log: every error a scene's
//! content can cause is raised while planning.

pub mod design;
pub mod error;
pub mod export;
pub mod external;
pub mod log;
pub mod pipeline;
pub mod plan;
pub mod scene;
pub mod schema;
pub mod tune;
pub mod verdict;

pub use error::{Error, Result};
pub use plan::{LoadedScene, ScenePlan};
