//! # flexarm-scenario
//!
//! The scenario layer under the `flexarm` binary: scene files, the typed plan checked once,
//! the pipeline that consumes it, and the MCAP log.
//!
//! ```text
//! scenes/*.toml ─ scene::Scene (serde format, file:line:col errors)
//!                   └ plan::ScenePlan      every range, cross-reference and model-level check;
//!                                          defaults filled in (plain data)
//!                       └ design           a planned controller → design, margins, verdict
//!                           └ load::LoadedScene, ScenePlan::new
//!                                          the plan, with every controller designed once as
//!                                          a check (kept beside it: RunOptions::designs)
//!                               └ pipeline::run_scene  identify → design → closed loops
//!                                                      → metrics → expectations
//!                                   └ log::write       MCAP: loop signals, poses,
//!                                                      identification, metadata, the scene
//!                                                      file (an observer of the pipeline)
//! ```
//!
//! Imports point down this tree as far as the plan: `plan` imports only `scene` and the
//! crate's [`Error`] (whose module imports only `scene`); `scene` takes its file-size limit
//! from `plan::budget` and its schema helpers from `schema`. The plan
//! holds no design; the `[log]` settings' types live in `scene` (`SignalEncoding`,
//! `LogCompression`) and `plan` (`LogSettings`), where the log reads them; the crate's
//! `Error` holds the log's error boxed. Above the plan sit `design` (with `tune` and
//! `external`, which import the plan), `load`, then the pipeline. Still circular there: the
//! design and `tune` import each other, and so do the pipeline and the log (the pipeline
//! streams into the log's sinks and producers, the log replays the pipeline's results).
//!
//! `flexarm check` stops after loading, `flexarm run` goes to the log: every error a scene's
//! content can cause is raised while loading.

pub mod design;
pub mod error;
pub mod export;
pub mod external;
pub mod load;
pub mod log;
pub mod pipeline;
pub mod plan;
pub mod scene;
pub mod schema;
pub mod tune;
pub mod verdict;

pub use error::{Error, Result};
pub use load::{LoadOptions, LoadedScene};
pub use plan::ScenePlan;
