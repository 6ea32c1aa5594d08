//! # flexarm-control
//!
//! Pure control mathematics for flexarm — no rapier, no I/O. The flow:
//!
//! ```text
//! PlantModel (K, Td, motor pair, flexible modes)          ← plant crate / identification
//!     │
//!     ├─ design::SmithDesign  (a, e, f, ωd, K̂, T̂d, R̂0, ε) → Q(s), C0(s), C1(s), T0(s), H(s)
//!     ├─ baseline::Baseline   (Mataušek–Micić reconstruction)
//!     │
//!     ├─ analysis  open loop G(jω) with exact e^{-jωT}: crossings, GM/PM/DM/VM,
//!     │            closed-loop stability verdict, robust-stability test (23), VM map
//!     │
//!     └─ realtime  discrete C1 (with H) and baseline at a fixed sample time
//!                  → sim::LinearLoop checks them on an exact-ZOH plant with a delay line
//! ```
//!
//! Building blocks: [`poly::Poly`], [`tf::Tf`], [`ss::StateSpace`] (realisation, exact ZOH,
//! Tustin), [`quasi`] (rational functions with pure delays, evaluated exactly), and
//! [`rng::SplitMix64`], the seeded generator behind every random number in the workspace.

pub mod analysis;
pub mod baseline;
pub mod design;
pub mod error;
pub mod metrics;
pub mod plant_model;
pub mod poly;
pub mod quasi;
pub mod realtime;
pub mod rng;
pub mod sim;
pub mod ss;
pub mod tf;

pub use analysis::{FreqGrid, Margins, OpenLoop, Stability};
pub use baseline::BaselineTuning;
pub use design::{DesignParams, Prefilter, PrefilterRule, R0Hat, SmithDesign};
pub use error::{Error, Result};
pub use plant_model::{FlexMode, PlantModel, PolePair, RigidModel};
pub use poly::Poly;
pub use quasi::{DelayTerm, DelayTf, QuasiPoly};
pub use rng::SplitMix64;
pub use ss::{DiscreteSs, StateSpace};
pub use tf::{Tf, Zpk};
