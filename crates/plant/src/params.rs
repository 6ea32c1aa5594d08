//! Parameters of the plant, in SI units, with documented defaults.
//!
//! ```text
//! PlantParams
//!  ├─ arm:    ArmParams     hub + n segments (physical), or sized from modal targets in
//!  │                         [`crate::sizing`]: ArmParams::from_one_segment_targets(K, ω̃, ω, ζ),
//!  │                         ArmParams::from_beam_targets(J_total, ω1, ζ1, n)
//!  ├─ motor:  MotorParams   drive pole pair (ω0, ζ0), optional torque limit
//!  ├─ delay:  DelayParams   input (command → motor) and output (sensor → controller) delays
//!  ├─ sensor: SensorParams  seeded Gaussian noise, quantisation
//!  └─ sim:    SimParams     sample time dt, rapier substeps
//! ```
//! [`PlantParams::validate`] checks everything and names the first offending field. This
//! module depends on no model of the arm; sizing from targets (modal analysis) lives in
//! [`crate::sizing`], which also holds `impl Default for ArmParams`.
//! The default is the paper-sized arm: `K = 20`, `ω̃1 = 115`, `ω1 = 125`, `ζ1 = 0.06`,
//! motor `ω0 = 95`, `ζ0 = 0.15`, `Td = 0.1 + 0.1 s`, `dt = 1 ms`, 4 substeps.

use crate::error::{Error, Result, check_non_negative, check_positive};

/// One rigid segment of the chain and the compliant joint at its proximal end.
///
/// The segment's frame has its origin at that joint and its x axis along the segment.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SegmentParams {
    /// Mass (kg), > 0.
    pub mass_kg: f64,
    /// Length (m) from the proximal joint to the distal joint (the next segment's joint), > 0.
    pub length_m: f64,
    /// Distance of the centre of mass from the proximal joint along the segment (m),
    /// in `[0, length_m]`.
    pub com_m: f64,
    /// Moment of inertia about the centre of mass, about the joint axis z (kg·m²), > 0.
    pub inertia_kg_m2: f64,
    /// Stiffness of the proximal joint (N·m/rad), > 0.
    pub joint_stiffness_nm_per_rad: f64,
    /// Viscous damping of the proximal joint (N·m·s/rad), ≥ 0.
    pub joint_damping_nms_per_rad: f64,
}

impl SegmentParams {
    /// A uniform slender rod: centre of mass at `length/2`, inertia `m L²/12`.
    #[must_use]
    pub fn uniform_rod(
        mass_kg: f64,
        length_m: f64,
        joint_stiffness_nm_per_rad: f64,
        joint_damping_nms_per_rad: f64,
    ) -> Self {
        Self {
            mass_kg,
            length_m,
            com_m: 0.5 * length_m,
            inertia_kg_m2: mass_kg * length_m * length_m / 12.0,
            joint_stiffness_nm_per_rad,
            joint_damping_nms_per_rad,
        }
    }

    /// Inertia about the proximal joint, `I + m c²` (kg·m²).
    #[must_use]
    pub fn inertia_about_joint_kg_m2(&self) -> f64 {
        self.inertia_kg_m2 + self.mass_kg * self.com_m * self.com_m
    }
}

/// The arm: a hub on a revolute joint to the ground driving `n ≥ 1` segments chained by
/// compliant revolute joints. Planar motion about z; gravity is off.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ArmParams {
    /// Hub moment of inertia about its axis (kg·m²), > 0. Default: paper arm, 0.042320.
    pub hub_inertia_kg_m2: f64,
    /// Distance from the hub axis to the first segment's joint (m), ≥ 0. Default 0.
    pub hub_radius_m: f64,
    /// Viscous friction of the hub bearing (N·m·s/rad), ≥ 0. Default 0 (a pure integrator).
    pub hub_friction_nms_per_rad: f64,
    /// The segments, from the hub outwards (at least one).
    pub segments: Vec<SegmentParams>,
}

impl ArmParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field and its allowed range.
    pub fn validate(&self) -> Result<()> {
        check_positive("arm.hub_inertia_kg_m2", self.hub_inertia_kg_m2)?;
        check_non_negative("arm.hub_radius_m", self.hub_radius_m)?;
        check_non_negative(
            "arm.hub_friction_nms_per_rad",
            self.hub_friction_nms_per_rad,
        )?;
        if self.segments.is_empty() {
            return Err(Error::invalid("arm.segments (count)", 0.0, ">= 1"));
        }
        for (i, s) in self.segments.iter().enumerate() {
            let name = |f: &str| format!("arm.segments[{i}].{f}");
            check_positive(&name("mass_kg"), s.mass_kg)?;
            check_positive(&name("length_m"), s.length_m)?;
            if !(s.com_m.is_finite() && s.com_m >= 0.0 && s.com_m <= s.length_m) {
                return Err(Error::invalid(
                    name("com_m"),
                    s.com_m,
                    format!("in [0, length_m = {}]", s.length_m),
                ));
            }
            check_positive(&name("inertia_kg_m2"), s.inertia_kg_m2)?;
            check_positive(
                &name("joint_stiffness_nm_per_rad"),
                s.joint_stiffness_nm_per_rad,
            )?;
            check_non_negative(
                &name("joint_damping_nms_per_rad"),
                s.joint_damping_nms_per_rad,
            )?;
        }
        Ok(())
    }
}

/// The drive: torque command → applied torque through `ω0² / (s² + 2ζ0ω0 s + ω0²)`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorParams {
    /// Natural frequency ω0 (rad/s), > 0. Default 95 (the paper's first pole pair).
    pub freq_rad_s: f64,
    /// Damping ratio ζ0, > 0. Default 0.15.
    pub damping: f64,
    /// Optional limit (N·m) on the command entering the drive (the drive's torque-reference
    /// limit; the command is clamped to `±limit` before the drive dynamics, so with ζ0 < 1 the
    /// applied torque can overshoot it transiently). Default `None`.
    pub torque_limit_nm: Option<f64>,
}

impl Default for MotorParams {
    fn default() -> Self {
        Self {
            freq_rad_s: 95.0,
            damping: 0.15,
            torque_limit_nm: None,
        }
    }
}

impl MotorParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("motor.freq_rad_s", self.freq_rad_s)?;
        check_positive("motor.damping", self.damping)?;
        if let Some(l) = self.torque_limit_nm {
            check_positive("motor.torque_limit_nm", l)?;
        }
        Ok(())
    }
}

/// The transport-delay line: whole numbers of samples only (a fractional delay is rejected).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DelayParams {
    /// Delay from the torque command to the motor input (s). Default 0.1.
    pub input_delay_s: f64,
    /// Delay from the sensor to the controller (s). Default 0.1.
    pub output_delay_s: f64,
}

impl Default for DelayParams {
    fn default() -> Self {
        Self {
            input_delay_s: 0.1,
            output_delay_s: 0.1,
        }
    }
}

impl DelayParams {
    /// No delay at all.
    #[must_use]
    pub fn none() -> Self {
        Self {
            input_delay_s: 0.0,
            output_delay_s: 0.0,
        }
    }

    /// Total delay `input + output` (s), the `Td` of the plant model.
    #[must_use]
    pub fn total_s(&self) -> f64 {
        self.input_delay_s + self.output_delay_s
    }

    /// The delays in samples of `dt_s` (input, output).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a negative delay, a non-zero delay shorter than one
    /// sample, or a delay that is not a whole number of samples.
    pub fn samples(&self, dt_s: f64) -> Result<(usize, usize)> {
        Ok((
            delay_samples("delay.input_delay_s", self.input_delay_s, dt_s)?,
            delay_samples("delay.output_delay_s", self.output_delay_s, dt_s)?,
        ))
    }
}

fn delay_samples(name: &str, delay_s: f64, dt_s: f64) -> Result<usize> {
    check_non_negative(name, delay_s)?;
    if delay_s == 0.0 {
        return Ok(0);
    }
    if delay_s < dt_s * (1.0 - 1e-9) {
        return Err(Error::invalid(
            name,
            delay_s,
            format!("0 or >= one sample (dt_s = {dt_s})"),
        ));
    }
    flexarm_control::samples::whole_samples(delay_s, dt_s)
        .map_err(|e| e.invalid_parameter(name).into())
}

/// The hub-rate sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorParams {
    /// Standard deviation of additive white Gaussian noise (rad/s), ≥ 0. Default 0.
    pub noise_std_rad_s: f64,
    /// Quantisation step (rad/s), ≥ 0; 0 = none. Default 0.
    pub quantum_rad_s: f64,
    /// Seed of the noise generator. Default 0.
    pub seed: u64,
}

impl SensorParams {
    /// Whether the measurement is the true rate itself (no noise, no quantisation).
    #[must_use]
    pub fn is_exact(&self) -> bool {
        self.noise_std_rad_s == 0.0 && self.quantum_rad_s == 0.0
    }
}

impl Default for SensorParams {
    fn default() -> Self {
        Self {
            noise_std_rad_s: 0.0,
            quantum_rad_s: 0.0,
            seed: 0,
        }
    }
}

impl SensorParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        check_non_negative("sensor.noise_std_rad_s", self.noise_std_rad_s)?;
        check_non_negative("sensor.quantum_rad_s", self.quantum_rad_s)?;
        Ok(())
    }
}

/// Time stepping.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SimParams {
    /// Sample time of [`crate::Plant::step`] (s), > 0. Default 0.001.
    pub dt_s: f64,
    /// rapier substeps (solver iterations) per sample, ≥ 1. Default 4.
    pub substeps: usize,
}

impl Default for SimParams {
    fn default() -> Self {
        Self {
            dt_s: 1e-3,
            substeps: 4,
        }
    }
}

impl SimParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending field.
    pub fn validate(&self) -> Result<()> {
        check_positive("sim.dt_s", self.dt_s)?;
        if self.substeps == 0 {
            return Err(Error::invalid("sim.substeps", 0.0, ">= 1"));
        }
        Ok(())
    }

    /// The substep `h = dt / substeps` (s).
    #[must_use]
    pub fn substep_s(&self) -> f64 {
        self.dt_s / self.substeps as f64
    }
}

/// Everything that defines a plant.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantParams {
    /// The arm.
    pub arm: ArmParams,
    /// The drive.
    pub motor: MotorParams,
    /// The delay line.
    pub delay: DelayParams,
    /// The sensor.
    pub sensor: SensorParams,
    /// Time stepping.
    pub sim: SimParams,
}

impl PlantParams {
    /// Checks every part.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending field and its allowed range.
    pub fn validate(&self) -> Result<()> {
        self.sim.validate()?;
        self.arm.validate()?;
        self.motor.validate()?;
        self.delay.samples(self.sim.dt_s)?;
        self.sensor.validate()
    }
}

/// The JSON of the plant parameters and of the nominal model is what scene tooling and the
/// runner's output read: a failure here means a key changed for every consumer.
#[cfg(all(test, feature = "serde"))]
mod serde_tests {
    use serde_json::json;

    use super::*;
    use crate::{Backend, LinearModel};

    #[test]
    fn paper_plant_json_is_pinned() {
        let params = PlantParams::default();
        let v = serde_json::to_value(&params).expect("serialise");
        let keys = |v: &serde_json::Value| -> Vec<String> {
            let mut k: Vec<String> = v
                .as_object()
                .map(|o| o.keys().cloned().collect())
                .unwrap_or_default();
            k.sort_unstable();
            k
        };
        assert_eq!(keys(&v), ["arm", "delay", "motor", "sensor", "sim"]);
        assert_eq!(
            v["delay"],
            json!({"input_delay_s": 0.1, "output_delay_s": 0.1})
        );
        assert_eq!(
            keys(&v["arm"]),
            [
                "hub_friction_nms_per_rad",
                "hub_inertia_kg_m2",
                "hub_radius_m",
                "segments"
            ]
        );
        assert_eq!(
            keys(&v["arm"]["segments"][0]),
            [
                "com_m",
                "inertia_kg_m2",
                "joint_damping_nms_per_rad",
                "joint_stiffness_nm_per_rad",
                "length_m",
                "mass_kg"
            ]
        );
        assert_eq!(
            keys(&v["motor"]),
            ["damping", "freq_rad_s", "torque_limit_nm"]
        );
        assert_eq!(
            keys(&v["sensor"]),
            ["noise_std_rad_s", "quantum_rad_s", "seed"]
        );
        assert_eq!(keys(&v["sim"]), ["dt_s", "substeps"]);
        let back: PlantParams = serde_json::from_value(v).expect("deserialise");
        assert_eq!(back, params);

        // The nominal model of the paper-sized arm, in the runner's `model` keys.
        let nominal = LinearModel::new(&params)
            .and_then(|m| m.nominal_model())
            .expect("nominal");
        let m = serde_json::to_value(&nominal).expect("serialise");
        assert_eq!(keys(&m), ["delay_s", "gain", "modes", "motor"]);
        assert!((m["gain"].as_f64().unwrap_or(0.0) - 20.0).abs() < 1e-9);
        assert_eq!(m["delay_s"], json!(0.2));
        assert_eq!(m["motor"], json!({"freq_rad_s": 95.0, "damping": 0.15}));
    }

    #[test]
    fn backend_json_uses_the_names() {
        assert_eq!(
            serde_json::to_value(Backend::Linear).ok(),
            Some(json!("linear"))
        );
        assert_eq!(
            serde_json::from_value::<Backend>(json!("rapier")).ok(),
            Some(Backend::Rapier)
        );
        let e = serde_json::from_value::<Backend>(json!("twin")).expect_err("unknown");
        assert!(e.to_string().contains("rapier"), "{e}");
    }
}
