//! # flexarm-plant
//!
//! The simulated flexible arm: a rapier3d multibody (hub + compliant segments), a motor with
//! second-order drive dynamics, input/output transport-delay lines and a sensor; plus its
//! analytic linear model, its nominal modes and a linear twin behind the same [`Plant`]
//! stepping interface.

/// One stepping interface for every backend (rapier arm or linear twin).
///
/// A closed loop calls [`Plant::step`] once per sample: the torque command goes in (through
/// the input delay and the motor), the arm advances by [`Plant::dt_s`], and the measured
/// (output-delayed, noisy, quantised) hub angular velocity comes out.
pub trait Plant {
    /// Sample time (s).
    fn dt_s(&self) -> f64;
    /// Advances one sample with torque command `torque_cmd_nm` (N·m) and returns the
    /// measured hub rate (rad/s).
    fn step(&mut self, torque_cmd_nm: f64) -> f64;
    /// Back to the initial state (time 0, zero state, delay lines empty, noise re-seeded).
    fn reset(&mut self);
    /// Simulated time (s) since the last reset.
    fn time_s(&self) -> f64;
}
