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
//!                  → sim::run_closed_loop on any Plant (sim::LinearLoop: exact-ZOH plant
//!                    with a delay line; flexarm-plant: the rapier arm and its linear twin)
//! ```
//!
//!
//! The paper's main flow, end to end: design for the paper's plant, check the margins with
//! exact delays, discretise at 1 ms and close the loop on the exact-ZOH linear plant.
//!
//! ```
//! use flexarm_control::design::{DEFAULT_EPSILON_S, DesignParams, SmithDesign};
//! use flexarm_control::metrics::settling_time_s;
//! use flexarm_control::realtime::DiscreteSmith;
//! use flexarm_control::sim::{LinearLoop, Scenario};
//! use flexarm_control::{FreqGrid, OpenLoop, PlantModel};
//!
//! # fn main() -> flexarm_control::Result<()> {
//! let plant = PlantModel::paper(); // K = 20, Td = 0.2 s, motor pair, one flexible mode
//! // a = 1, e = 2, f = 2, ωd = 1.5 rad/s; K̂, T̂d, R̂0 from the plant; ε = 0 (exact inverse).
//! let params = DesignParams::for_plant(&plant);
//! let design = SmithDesign::new(&params)?;
//!
//! // Margins of the nominal loop with exact e^{-jωTd}: GM ≈ 3, PM ≈ 47°, VM ≈ 0.626.
//! let m = OpenLoop::from_plant(&plant, &design.c1())?.margins(&FreqGrid::default())?;
//! let gm = m.gm().unwrap_or(f64::NAN);
//! let pm = m.pm_deg().unwrap_or(f64::NAN);
//! assert!((gm - 2.996).abs() < 0.01 * 2.996, "GM {gm}");
//! assert!((pm - 46.92).abs() < 0.3, "PM {pm}°");
//! assert!((m.vector_margin - 0.6263).abs() < 0.002, "VM {}", m.vector_margin);
//!
//! // A real-time controller needs a proper inverse: ε = DEFAULT_EPSILON_S (0.1 ms), with the
//! // automatic prefilter H(s) = 1/(1 + τs) that cancels the slow closed-loop zero.
//! let realtime = SmithDesign::new(&DesignParams { epsilon_s: DEFAULT_EPSILON_S, ..params })?;
//! let mut controller = DiscreteSmith::from_design(&realtime, 1e-3, None)?;
//! let mut lp = LinearLoop::new(&plant, 1e-3)?; // the 0.2 s delay is 200 samples
//! let run = lp.run(&mut controller, &Scenario::setpoint_step(30.0))?;
//! assert!(!run.diverged());
//!
//! // 2 % settling of the unit set-point step: 7.11 s with the automatic prefilter
//! // (τ = 1/0.35724, the exact zero; the paper's rounded τ = 1/0.355 gives 7.19 s; paper: 7.1 s).
//! let ts = settling_time_s(&run.t_s, &run.y, 1.0, 0.02)?.unwrap_or(f64::INFINITY);
//! assert!((ts - 7.11).abs() <= 0.15, "settling {ts} s");
//! # Ok(())
//! # }
//! ```
//!
//! Building blocks: [`poly::Poly`], [`tf::Tf`], [`ss::StateSpace`] (realisation, exact ZOH,
//! Tustin), [`quasi`] (rational functions with pure delays, evaluated exactly), and
//! [`rng::SplitMix64`], the seeded generator behind every random number in the workspace.
//! Shared by every flexarm crate: the [`Plant`] stepping trait and the one closed loop
//! [`sim::run_closed_loop`], the [`delay::DelayLine`], the whole-samples rule
//! [`samples::whole_samples`] and the parameter checks of [`check`].

pub mod analysis;
pub mod baseline;
pub mod check;
pub mod delay;
pub mod design;
pub mod error;
pub mod metrics;
pub mod plant_model;
pub mod poly;
pub mod quasi;
pub mod realtime;
pub mod reduction;
pub mod rng;
pub mod samples;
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
pub use reduction::{DesignModes, OmitReason, OmittedMode, design_modes};
pub use rng::SplitMix64;
pub use sim::Plant;
pub use ss::{DiscreteSs, StateSpace};
pub use tf::{Tf, Zpk};
