//! The drive: torque command → applied torque through `ω0²/(s² + 2ζ0ω0 s + ω0²)`, discretised
//! exactly for a command held over each sample.
//!
//! ```text
//! cmd (held over dt) ──clamp(±limit)──▶ [x_m, ẋ_m, ∫τ] exact ZOH ──▶ mean torque over the sample
//! ```
//! The rapier arm can only take a torque that is constant over a sample, so the motor hands it
//! the *mean* of its continuous output over that sample (exact, from the integral state),
//! which has no phase lag and a magnitude factor `sinc²(ω dt/2)` relative to the continuous
//! drive (≤ 1.3 % at 400 rad/s for dt = 1 ms).

use flexarm_control::{DiscreteSs, StateSpace};
use nalgebra::{DMatrix, DVector};

use crate::error::Result;
use crate::params::MotorParams;

/// The discretised drive with its state.
#[derive(Debug, Clone, PartialEq)]
pub struct Motor {
    sys: DiscreteSs,
    mean_row: [f64; 2],
    mean_input: f64,
    limit_nm: Option<f64>,
}

impl Motor {
    /// The drive of `params` at sample time `dt_s`.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] for invalid parameters or `dt_s`.
    pub fn new(params: &MotorParams, dt_s: f64) -> Result<Self> {
        params.validate()?;
        let w2 = params.freq_rad_s * params.freq_rad_s;
        let a = DMatrix::from_row_slice(
            3,
            3,
            &[
                0.0,
                1.0,
                0.0,
                -w2,
                -2.0 * params.damping * params.freq_rad_s,
                0.0,
                w2,
                0.0,
                0.0,
            ],
        );
        let b = DVector::from_column_slice(&[0.0, 1.0, 0.0]);
        let c = DVector::from_column_slice(&[w2, 0.0, 0.0]);
        let aug = StateSpace::new(a, b, c, 0.0)?.zoh(dt_s)?;
        let ad = aug.ad();
        let bd = aug.bd();
        let sys = DiscreteSs::new(
            ad.view((0, 0), (2, 2)).into_owned(),
            DVector::from_column_slice(&bd[0..2]),
            DVector::from_column_slice(&[w2, 0.0]),
            0.0,
            dt_s,
        );
        Ok(Self {
            sys,
            mean_row: [ad[(2, 0)] / dt_s, ad[(2, 1)] / dt_s],
            mean_input: bd[2] / dt_s,
            limit_nm: params.torque_limit_nm,
        })
    }

    /// Clamps a command to the torque limit.
    #[must_use]
    pub fn clamp(&self, cmd_nm: f64) -> f64 {
        match self.limit_nm {
            Some(l) => cmd_nm.clamp(-l, l),
            None => cmd_nm,
        }
    }

    /// Advances one sample with command `cmd_nm` (clamped) and returns the mean applied
    /// torque over the sample (N·m).
    pub fn step(&mut self, cmd_nm: f64) -> f64 {
        let u = self.clamp(cmd_nm);
        let x = self.sys.state();
        let mean = self.mean_row[0] * x[0] + self.mean_row[1] * x[1] + self.mean_input * u;
        self.sys.advance(u);
        mean
    }

    /// The instantaneous applied torque at the current sample instant (N·m).
    #[must_use]
    pub fn torque_nm(&self) -> f64 {
        self.sys.output_free()
    }

    /// Frequency response (command → mean torque over the sample) at `freq_rad_s`: the
    /// discrete transfer function of [`Self::step`], `mean_row (zI − Ad)⁻¹ Bd + mean_input`.
    #[must_use]
    pub fn mean_torque_response(&self, freq_rad_s: f64) -> num_complex::Complex64 {
        use nalgebra::Matrix2;
        use num_complex::Complex64 as C;
        let z = C::from_polar(1.0, freq_rad_s * self.sys.dt_s());
        let ad = self.sys.ad();
        let bd = self.sys.bd();
        let m = Matrix2::new(
            z - ad[(0, 0)],
            C::from(-ad[(0, 1)]),
            C::from(-ad[(1, 0)]),
            z - ad[(1, 1)],
        );
        let x = m
            .lu()
            .solve(&nalgebra::Vector2::new(C::from(bd[0]), C::from(bd[1])))
            .unwrap_or_else(|| nalgebra::Vector2::new(C::from(f64::INFINITY), C::from(0.0)));
        x[0] * self.mean_row[0] + x[1] * self.mean_row[1] + self.mean_input
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.sys.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_torque_converges_to_the_command_and_integrates_exactly() {
        let p = MotorParams::default();
        let dt = 1e-3;
        let mut m = Motor::new(&p, dt).expect("valid");
        let mut integral = 0.0;
        for _ in 0..2000 {
            integral += m.step(1.0) * dt;
        }
        assert!((m.torque_nm() - 1.0).abs() < 1e-6);
        // ∫ of a unit-DC-gain second-order step response: t − 2ζ/ω0 (after the transient).
        let want = 2.0 - 2.0 * p.damping / p.freq_rad_s;
        assert!((integral - want).abs() < 1e-9, "{integral} vs {want}");
    }

    #[test]
    fn limit_clamps_the_command() {
        let p = MotorParams {
            torque_limit_nm: Some(0.5),
            ..MotorParams::default()
        };
        let mut m = Motor::new(&p, 1e-3).expect("valid");
        for _ in 0..3000 {
            m.step(10.0);
        }
        assert!((m.torque_nm() - 0.5).abs() < 1e-6);
    }
}
