//! # flexarm-scenario
//!
//! The scenario layer under the `flexarm` binary: scene files, the typed plan checked once,
//! the pipeline that consumes it, and the glue to the MCAP log (crate `flexarm-log`).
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
//!                                   └ logging          the pipeline's Observer on flexarm-log:
//!                                                      loop signals, poses, identification,
//!                                                      metadata, the scene file (MCAP)
//! ```
//!
//! Imports point down this tree as far as the plan: `scene` imports no other module of the
//! crate (its file-size limit and its `schema_with` helpers are its own); `plan` imports
//! only `scene` and the crate's [`Error`] (whose module imports only `scene`). The plan
//! holds no design; the `[log]` settings' types live in `scene` (`SignalEncoding`,
//! `LogCompression`) and `plan` (`LogSettings`), and `logging` converts them into the log's
//! own options; the crate's `Error` holds the log's error boxed. Above the plan sit `tune` (a
//! planned controller → tuned plan), `design` (which imports `tune` and `verdict`; neither
//! imports it; it starts external programs through `flexarm-external`), `load`, then the
//! pipeline, which reports the runs through its own `pipeline::Observer` trait; `logging` (the
//! only module that imports `flexarm-log`) implements it and replays finished results;
//! `exported` hands a design to `flexarm-export` as plain data. No import circle is left
//! between the folders; the workspace test `import_circles` checks it.
//!
//! `flexarm check` stops after loading, `flexarm run` goes to the log: every error a scene's
//! content can cause is raised while loading.

pub mod design;
pub mod error;
pub mod exported;
pub mod load;
pub mod logging;
pub mod pipeline;
pub mod plan;
pub mod scene;
pub mod schema;
pub mod tune;
pub mod verdict;

pub use error::{Error, Result};
pub use load::{LoadOptions, LoadedScene};
pub use plan::ScenePlan;
