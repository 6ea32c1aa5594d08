//! # flexarm-report
//!
//! What users look at: dependency-free SVG figures, the report of a scene run and the
//! robustness studies, on top of [`flexarm_scenario`].
//!
//! ```text
//! plot      Axis, LinePlot, HeatMap (contours, colour bar, markers) ─▶ SVG text
//! study     vm_map (Fig. 7), uncertainty (Figs. 10 and 12): a design's feedback controller
//!           and a nominal model in, numbers and figures out
//! figures   SceneRun ─▶ Figure { file, section, caption, svg } (time responses, Bode,
//!           Nyquist, robustness of the design that ran, identification)
//! html      index.html showing every figure with its caption and the metric tables
//! ```

pub mod error;
pub mod figures;
pub mod html;
pub mod plot;
pub mod study;

pub use error::{Error, Result};
pub use figures::{Figure, figures};
