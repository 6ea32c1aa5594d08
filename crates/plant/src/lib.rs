//! # flexarm-plant
//!
//! The simulated flexible arm: a rapier3d multibody (hub + compliant segments), a motor with
//! second-order drive dynamics, input/output transport-delay lines and a sensor; plus its
//! analytic linear model, its nominal modes and a linear twin behind the same [`Plant`]
//! stepping interface.
//!
//! ```text
//! PlantParams ─┬─▶ RapierPlant  (rapier multibody)      ┐
//!              ├─▶ LinearTwin   (exact ZOH state space) ├─ impl Plant: step(cmd) -> measured rate
//!              └─▶ LinearModel  → M, C, K, G(s), nominal PlantModel (K, Td, motor, modes)
//!
//! step(cmd):  cmd ─▶ input delay ─▶ motor (clamp, ω0, ζ0) ─▶ arm ─▶ hub rate
//!                 ─▶ sensor (noise, quantisation) ─▶ output delay ─▶ returned
//! ```
//!
//! Its speed (rapier and the linear twin per step, `cargo bench -p flexarm-plant`) is in the
//! workspace's `benches/README.md`, section *Analysis*.
//!
//! ```
//! use flexarm_plant::{LinearModel, Plant, PlantParams, RapierPlant};
//!
//! # fn main() -> flexarm_plant::Result<()> {
//! let params = PlantParams::default(); // the paper-sized arm, Td = 0.1 + 0.1 s
//! let nominal = LinearModel::new(&params)?.nominal_model()?;
//! assert!((nominal.gain - 20.0).abs() < 1e-9);
//! let mut plant = RapierPlant::new(&params)?;
//! let y = plant.step(0.1);
//! assert_eq!(y, 0.0); // still inside the delay line
//! # Ok(())
//! # }
//! ```

pub mod arm;
pub mod beam;
pub mod error;
pub mod linear;
pub mod motor;
pub mod params;
pub mod sensor;
pub mod sim;
pub mod sizing;

pub use beam::{BeamParams, ContinuumModes};
pub use error::{Error, Result};
pub use linear::{
    CANCELLING_PAIR_TOLERANCE, ChainMatrices, DAMPING_ROUNDOFF, LinearModel, NominalModes,
    SimulatedArm,
};
pub use params::{
    ArmParams, DelayParams, MotorParams, PlantParams, SegmentParams, SensorParams, SimParams,
};
pub use sim::{AnyPlant, ArmState, Backend, LinearTwin, ParseBackendError, RapierPlant};
pub use sizing::{BeamTargets, OneSegmentTargets};

/// One stepping interface for every backend (rapier arm or linear twin); defined in
/// [`flexarm_control::sim`] so that identification and the closed loop need no rapier.
pub use flexarm_control::sim::Plant;
