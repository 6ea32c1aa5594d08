//! The two backends behind [`Plant`]: the rapier arm and the exact-ZOH linear twin.
//!
//! ```text
//! step(cmd[k]):
//!   u  = input_delay.push(cmd[k])              (d_in samples)
//!   u  = clamp(u, ±torque_limit)               (drive reference limit)
//!   motor + arm advance over [t_k, t_k + dt] with u held
//!   y  = hub rate at t_k + dt                  (true, undelayed)
//!   y  = sensor(y)                             (noise, quantisation)
//!   return output_delay.push(y)                (d_out samples)
//!   true_output() = output_delay'.push(hub rate)  (the same sample without the sensor)
//! ```
//! Sampled-data timing: the value returned by call `k` is the rate at `(k + 1 − d_out)·dt`,
//! driven by commands held from `(j + d_in)·dt`. As a discrete system this is
//! `z^{-(d_in + d_out)} · z · ZOH{P}(z)`, i.e. the continuous `P(s)` with delay
//! `Td = (d_in + d_out)·dt` and the usual half-sample ZOH timing.
//!
//! * [`RapierPlant`]: motor discretised exactly (its mean torque over each sample goes to the
//!   rapier multibody, see [`crate::motor`]).
//! * [`LinearTwin`]: motor + linear chain as one exact-ZOH [`flexarm_control::DiscreteSs`];
//!   or ([`LinearTwin::from_model`]) a state-space realisation of a given `K/s · R0(s)` (the
//!   paper's transfer function, no physical arm behind it) with the same delay lines.
//!
//! Both are deterministic: the same parameters and seed give bit-identical trajectories.

use flexarm_control::DiscreteSs;
use nalgebra::Isometry3;

use crate::Plant;
use crate::arm::{RapierArm, planar_poses};
use crate::error::Result;
use crate::linear::{LinearModel, StateLayout};
use crate::motor::Motor;
use crate::params::PlantParams;
use crate::sensor::Sensor;
use flexarm_control::delay::DelayLine;

/// The true (undelayed, noise-free) state of the arm at the current sample instant.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmState {
    /// Hub angle (rad).
    pub hub_angle_rad: f64,
    /// Hub rate (rad/s).
    pub hub_rate_rad_s: f64,
    /// Joint angles `φ_1 … φ_n` (rad), each relative to the previous body.
    pub joint_angles_rad: Vec<f64>,
    /// Joint rates (rad/s).
    pub joint_rates_rad_s: Vec<f64>,
    /// Torque the drive applies at this instant (N·m).
    pub applied_torque_nm: f64,
}

/// Delay lines, sensor and clock shared by both backends.
#[derive(Debug, Clone, PartialEq)]
struct Io {
    input: DelayLine,
    output: DelayLine,
    /// The true rate through the same output delay: the sample the last measurement was
    /// taken of, without the sensor ([`Plant::true_output`]).
    true_output: DelayLine,
    last_true: f64,
    sensor: Sensor,
    steps: u64,
    dt_s: f64,
}

impl Io {
    fn new(params: &PlantParams) -> Result<Self> {
        params.validate()?;
        let (d_in, d_out) = params.delay.samples(params.sim.dt_s)?;
        Ok(Self {
            input: DelayLine::new(d_in),
            output: DelayLine::new(d_out),
            true_output: DelayLine::new(d_out),
            last_true: 0.0,
            sensor: Sensor::new(params.sensor),
            steps: 0,
            dt_s: params.sim.dt_s,
        })
    }

    fn finish(&mut self, true_rate: f64) -> f64 {
        self.steps += 1;
        let y = self.sensor.measure(true_rate);
        self.last_true = self.true_output.push(true_rate);
        self.output.push(y)
    }

    fn reset(&mut self) {
        self.input.reset();
        self.output.reset();
        self.true_output.reset();
        self.last_true = 0.0;
        self.sensor.reset();
        self.steps = 0;
    }

    fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }
}

/// The plant simulated by rapier: delay line, motor, multibody arm, sensor.
#[derive(Debug)]
pub struct RapierPlant {
    params: PlantParams,
    arm: RapierArm,
    motor: Motor,
    io: Io,
}

impl RapierPlant {
    /// Builds the plant.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] naming the first invalid field (non-positive inertia,
    /// stiffness, dt or substeps, a delay shorter than a sample or not a whole number of
    /// samples, …); [`crate::Error::Engine`] if rapier rejects the chain.
    pub fn new(params: &PlantParams) -> Result<Self> {
        let io = Io::new(params)?;
        Ok(Self {
            params: params.clone(),
            arm: RapierArm::new(&params.arm, &params.sim)?,
            motor: Motor::new(&params.motor, params.sim.dt_s)?,
            io,
        })
    }

    /// The parameters.
    #[must_use]
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// The rapier arm (poses, coordinates).
    #[must_use]
    pub fn arm(&self) -> &RapierArm {
        &self.arm
    }

    /// The true state at the current sample instant.
    #[must_use]
    pub fn true_state(&self) -> ArmState {
        let q = self.arm.angles_rad();
        let v = self.arm.rates_rad_s();
        ArmState {
            hub_angle_rad: q[0],
            hub_rate_rad_s: v[0],
            joint_angles_rad: q[1..].to_vec(),
            joint_rates_rad_s: v[1..].to_vec(),
            applied_torque_nm: self.motor.torque_nm(),
        }
    }

    /// World pose of the hub and of every segment (frame at its proximal joint).
    #[must_use]
    pub fn world_from_bodies(&self) -> Vec<Isometry3<f64>> {
        self.arm.world_from_bodies()
    }
}

impl Plant for RapierPlant {
    fn dt_s(&self) -> f64 {
        self.params.sim.dt_s
    }

    fn true_output(&self) -> Option<f64> {
        Some(self.io.last_true)
    }

    fn step(&mut self, torque_cmd_nm: f64) -> f64 {
        let u = self.io.input.push(torque_cmd_nm);
        let torque = self.motor.step(u);
        self.arm.step(torque);
        let y = self.arm.hub_rate_rad_s();
        self.io.finish(y)
    }

    /// Rebuilds the multibody at rest (deterministic; the parameters were accepted once, so
    /// the rebuild cannot fail — if it ever did, the arm would be left as it was).
    fn reset(&mut self) {
        if let Ok(arm) = RapierArm::new(&self.params.arm, &self.params.sim) {
            self.arm = arm;
        }
        self.motor.reset();
        self.io.reset();
    }

    fn time_s(&self) -> f64 {
        self.io.time_s()
    }
}

/// The same plant as one exact-ZOH state-space system (motor + linear chain) with the same
/// delay lines, limit and sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearTwin {
    params: PlantParams,
    sys: DiscreteSs,
    /// `None` for a twin of a transfer function (no arm coordinates in its state).
    layout: Option<StateLayout>,
    limit_nm: Option<f64>,
    io: Io,
}

impl LinearTwin {
    /// Builds the twin.
    ///
    /// # Errors
    /// As [`RapierPlant::new`] (except for rapier).
    pub fn new(params: &PlantParams) -> Result<Self> {
        let io = Io::new(params)?;
        let lm = LinearModel::new(params)?;
        let sys = lm.state_space()?.zoh(params.sim.dt_s)?;
        Ok(Self {
            params: params.clone(),
            sys,
            layout: Some(lm.state_layout()),
            limit_nm: params.motor.torque_limit_nm,
            io,
        })
    }

    /// The twin of a given transfer function `K/s · R0(s)` (`model`'s gain, drive pair and
    /// modes; its delay is ignored): a controllable-canonical realisation of
    /// `model.delay_free()`, exact ZOH at `params.sim.dt_s`, with the delay lines, torque
    /// limit and sensor of `params` (whose arm and drive are not used). There is no arm
    /// behind it: [`Self::true_state`] has the hub rate only and
    /// [`Self::world_from_bodies`] is empty.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for invalid `params` or `model`;
    /// [`crate::Error::Control`] if the realisation or its discretisation fails.
    pub fn from_model(model: &flexarm_control::PlantModel, params: &PlantParams) -> Result<Self> {
        let io = Io::new(params)?;
        model.validate()?;
        let sys =
            flexarm_control::StateSpace::realise(&model.delay_free())?.zoh(params.sim.dt_s)?;
        Ok(Self {
            params: params.clone(),
            sys,
            layout: None,
            limit_nm: params.motor.torque_limit_nm,
            io,
        })
    }

    /// The discrete system (command → hub rate, without delays or sensor).
    #[must_use]
    pub fn system(&self) -> &DiscreteSs {
        &self.sys
    }

    /// The true state at the current sample instant.
    #[must_use]
    pub fn true_state(&self) -> ArmState {
        let x = self.sys.state();
        let Some(l) = self.layout else {
            return ArmState {
                hub_angle_rad: 0.0,
                hub_rate_rad_s: self.sys.output_free(),
                joint_angles_rad: Vec::new(),
                joint_rates_rad_s: Vec::new(),
                applied_torque_nm: 0.0,
            };
        };
        ArmState {
            hub_angle_rad: x[l.coord(0)],
            hub_rate_rad_s: x[l.rate(0)],
            joint_angles_rad: (1..l.dofs).map(|i| x[l.coord(i)]).collect(),
            joint_rates_rad_s: (1..l.dofs).map(|i| x[l.rate(i)]).collect(),
            applied_torque_nm: l.motor_gain * x[0],
        }
    }

    /// World poses of hub and segments by planar forward kinematics of the twin's state.
    #[must_use]
    pub fn world_from_bodies(&self) -> Vec<Isometry3<f64>> {
        let x = self.sys.state();
        let Some(l) = self.layout else {
            return Vec::new();
        };
        let q: Vec<f64> = (0..l.dofs).map(|i| x[l.coord(i)]).collect();
        planar_poses(&self.params.arm, &q)
    }
}

impl Plant for LinearTwin {
    fn dt_s(&self) -> f64 {
        self.params.sim.dt_s
    }

    fn true_output(&self) -> Option<f64> {
        Some(self.io.last_true)
    }

    fn step(&mut self, torque_cmd_nm: f64) -> f64 {
        let mut u = self.io.input.push(torque_cmd_nm);
        if let Some(l) = self.limit_nm {
            u = u.clamp(-l, l);
        }
        self.sys.advance(u);
        let y = self.sys.output_free();
        self.io.finish(y)
    }

    fn reset(&mut self) {
        self.sys.reset();
        self.io.reset();
    }

    fn time_s(&self) -> f64 {
        self.io.time_s()
    }
}

/// Which backend simulates the arm: the one backend enum of the workspace.
///
/// Names (for [`Backend::as_str`], [`std::fmt::Display`], [`std::str::FromStr`] and, with
/// the `serde` feature, serde): `"rapier"` and `"linear"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Backend {
    /// The rapier3d multibody ([`RapierPlant`]).
    #[default]
    Rapier,
    /// The exact-ZOH linear twin ([`LinearTwin`]).
    Linear,
}

impl Backend {
    /// Every backend, in the order of [`Backend::NAMES`].
    pub const ALL: [Self; 2] = [Self::Rapier, Self::Linear];
    /// The names accepted by [`std::str::FromStr`].
    pub const NAMES: [&'static str; 2] = ["rapier", "linear"];

    /// `"rapier"` or `"linear"`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Rapier => "rapier",
            Self::Linear => "linear",
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A backend name that is none of [`Backend::NAMES`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown backend `{given}`: expected one of `rapier`, `linear`")]
pub struct ParseBackendError {
    /// The name that was given.
    pub given: String,
}

impl std::str::FromStr for Backend {
    type Err = ParseBackendError;

    fn from_str(s: &str) -> std::result::Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|b| b.as_str() == s)
            .ok_or_else(|| ParseBackendError { given: s.into() })
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for Backend {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Backend {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let name = <std::borrow::Cow<'de, str>>::deserialize(d)?;
        name.parse()
            .map_err(|_| serde::de::Error::unknown_variant(&name, &Self::NAMES))
    }
}

/// Either backend, selected at run time.
#[derive(Debug)]
pub enum AnyPlant {
    /// The rapier plant.
    Rapier(Box<RapierPlant>),
    /// The linear twin.
    Twin(Box<LinearTwin>),
}

impl AnyPlant {
    /// Builds the plant with `backend`.
    ///
    /// # Errors
    /// As [`RapierPlant::new`].
    pub fn new(params: &PlantParams, backend: Backend) -> Result<Self> {
        Ok(match backend {
            Backend::Rapier => Self::Rapier(Box::new(RapierPlant::new(params)?)),
            Backend::Linear => Self::Twin(Box::new(LinearTwin::new(params)?)),
        })
    }

    /// The linear twin of a given transfer function (see [`LinearTwin::from_model`]).
    ///
    /// # Errors
    /// As [`LinearTwin::from_model`].
    pub fn from_model(model: &flexarm_control::PlantModel, params: &PlantParams) -> Result<Self> {
        Ok(Self::Twin(Box::new(LinearTwin::from_model(model, params)?)))
    }

    /// The true state.
    #[must_use]
    pub fn true_state(&self) -> ArmState {
        match self {
            Self::Rapier(p) => p.true_state(),
            Self::Twin(p) => p.true_state(),
        }
    }

    /// World poses of hub and segments.
    #[must_use]
    pub fn world_from_bodies(&self) -> Vec<Isometry3<f64>> {
        match self {
            Self::Rapier(p) => p.world_from_bodies(),
            Self::Twin(p) => p.world_from_bodies(),
        }
    }
}

impl Plant for AnyPlant {
    fn dt_s(&self) -> f64 {
        match self {
            Self::Rapier(p) => p.dt_s(),
            Self::Twin(p) => p.dt_s(),
        }
    }

    fn true_output(&self) -> Option<f64> {
        match self {
            Self::Rapier(p) => p.true_output(),
            Self::Twin(p) => p.true_output(),
        }
    }

    fn step(&mut self, torque_cmd_nm: f64) -> f64 {
        match self {
            Self::Rapier(p) => p.step(torque_cmd_nm),
            Self::Twin(p) => p.step(torque_cmd_nm),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::Rapier(p) => p.reset(),
            Self::Twin(p) => p.reset(),
        }
    }

    fn time_s(&self) -> f64 {
        match self {
            Self::Rapier(p) => p.time_s(),
            Self::Twin(p) => p.time_s(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The twin of the paper arm's transfer function steps like the twin of the arm itself
    /// (same delays, same output), and has no bodies to draw.
    #[test]
    fn twin_of_the_transfer_function_matches_the_arm_twin() {
        let params = PlantParams::default();
        let model = LinearModel::new(&params)
            .and_then(|m| m.nominal_model())
            .expect("model");
        let mut arm = LinearTwin::new(&params).expect("twin");
        let mut tf = AnyPlant::from_model(&model, &params).expect("tf twin");
        let mut worst = 0.0f64;
        let mut peak = 0.0f64;
        for k in 0..3000 {
            let u = (0.013 * k as f64).sin() + if k > 500 { 0.5 } else { 0.0 };
            let (a, b) = (arm.step(u), tf.step(u));
            worst = worst.max((a - b).abs());
            peak = peak.max(a.abs());
        }
        assert!(peak > 1.0 && worst < 1e-9 * peak, "{worst:e} of {peak}");
        assert!(tf.world_from_bodies().is_empty());
    }

    #[test]
    fn backend_names_round_trip() {
        for b in Backend::ALL {
            assert_eq!(b.as_str().parse::<Backend>(), Ok(b));
            assert_eq!(b.to_string(), b.as_str());
        }
        let e = "twin".parse::<Backend>().expect_err("unknown");
        assert!(e.to_string().contains("`rapier`, `linear`"), "{e}");
    }
}
