//! Running an excitation on a plant and recording what happened.
//!
//! ```text
//! Multisine ──▶ Plant::reset, then Plant::step(u[k]) for every sample ──▶ Record { u, y }
//! ```
//! Any [`flexarm_control::Plant`] works: the rapier arm or the linear twin of `flexarm-plant`. The record keeps
//! the torque *command* `u[k]` and the *measured* rate `y[k]` returned by the same `step`
//! call, so the plant's delays, sampling and sensor are all inside the estimate.
//!
//! The record starts from rest, so its first periods carry the free response of the plant's
//! slowest pole: [`transient_periods`] says how many to drop for a plant near a given model.

use flexarm_control::{FlexMode, Plant, PlantModel, PolePair};

use crate::error::{Error, Result, check_finite};
use crate::excitation::Multisine;

/// A periodic experiment: input, output and the excitation layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sample time (s).
    pub dt_s: f64,
    /// Torque commands (N·m), one per sample.
    pub torque_nm: Vec<f64>,
    /// Measured hub rate (rad/s), one per sample.
    pub rate_rad_s: Vec<f64>,
    /// Samples per excitation period.
    pub period_samples: usize,
    /// Leading periods to discard as transient.
    pub transient_periods: usize,
    /// Harmonic indices of the excited lines.
    pub harmonics: Vec<usize>,
}

impl Record {
    /// A record from raw data (e.g. loaded from a file).
    ///
    /// # Errors
    /// [`Error::Inconsistent`] for signals of different lengths or a zero period,
    /// [`Error::NonFinite`] for NaN/∞ samples, [`Error::InvalidParameter`] for a bad `dt_s`.
    pub fn new(
        dt_s: f64,
        torque_nm: Vec<f64>,
        rate_rad_s: Vec<f64>,
        period_samples: usize,
        transient_periods: usize,
        harmonics: Vec<usize>,
    ) -> Result<Self> {
        let r = Self {
            dt_s,
            torque_nm,
            rate_rad_s,
            period_samples,
            transient_periods,
            harmonics,
        };
        r.validate()?;
        Ok(r)
    }

    /// Checks lengths, finiteness and the line layout.
    ///
    /// # Errors
    /// As [`Record::new`].
    pub fn validate(&self) -> Result<()> {
        crate::error::check_positive("dt_s", self.dt_s)?;
        if self.torque_nm.len() != self.rate_rad_s.len() {
            return Err(Error::Inconsistent {
                what: format!(
                    "{} torque samples but {} rate samples",
                    self.torque_nm.len(),
                    self.rate_rad_s.len()
                ),
            });
        }
        if self.period_samples < 4 {
            return Err(Error::invalid(
                "period_samples",
                self.period_samples as f64,
                ">= 4",
            ));
        }
        if self.harmonics.is_empty() {
            return Err(Error::Inconsistent {
                what: "no excited lines".into(),
            });
        }
        if let Some(&k) = self
            .harmonics
            .iter()
            .find(|&&k| k == 0 || 2 * k >= self.period_samples)
        {
            return Err(Error::invalid(
                "harmonics",
                k as f64,
                format!(
                    "in [1, {}) (between DC and the Nyquist frequency)",
                    self.period_samples.div_ceil(2)
                ),
            ));
        }
        check_finite("torque_nm", &self.torque_nm)?;
        check_finite("rate_rad_s", &self.rate_rad_s)?;
        Ok(())
    }

    /// Whole periods available after the transient.
    #[must_use]
    pub fn usable_periods(&self) -> usize {
        (self.torque_nm.len() / self.period_samples).saturating_sub(self.transient_periods)
    }
}

/// Resets `plant`, applies the whole multisine record and returns the data.
///
/// # Errors
/// [`Error::Inconsistent`] when the plant's sample time differs from the excitation's;
/// [`Error::NonFinite`] when the plant returns NaN/∞ (the run stops there).
pub fn run<P: Plant + ?Sized>(plant: &mut P, excitation: &Multisine) -> Result<Record> {
    // The predicate never stops, so `None` cannot come back; it is still an error, not a panic.
    run_until(plant, excitation, |_| false)?.ok_or_else(|| Error::Inconsistent {
        what: "the experiment stopped without a stop request".into(),
    })
}

/// [`run`], asking `stop(k)` before every sample but the first whether to end the
/// experiment early (e.g. on a signal): then `Ok(None)`, and the partial data is dropped.
/// Every sample, not every thousandth: a stiff arm's samples can be slow, and a signal must
/// be honoured within one of them.
///
/// # Errors
/// As [`run`].
pub fn run_until<P: Plant + ?Sized>(
    plant: &mut P,
    excitation: &Multisine,
    mut stop: impl FnMut(usize) -> bool,
) -> Result<Option<Record>> {
    let dt = plant.dt_s();
    if !(dt.is_finite() && (dt - excitation.dt_s()).abs() <= 1e-9 * excitation.dt_s()) {
        return Err(Error::Inconsistent {
            what: format!(
                "plant dt_s = {dt} but the excitation was designed for dt_s = {}",
                excitation.dt_s()
            ),
        });
    }
    plant.reset();
    let torque_nm = excitation.signal();
    let mut rate_rad_s = Vec::with_capacity(torque_nm.len());
    for (k, &u) in torque_nm.iter().enumerate() {
        if k > 0 && stop(k) {
            return Ok(None);
        }
        let y = plant.step(u);
        if !y.is_finite() {
            return Err(Error::NonFinite {
                signal: "rate_rad_s (plant output)".into(),
                index: k,
            });
        }
        rate_rad_s.push(y);
    }
    Record::new(
        dt,
        torque_nm,
        rate_rad_s,
        excitation.period_samples(),
        excitation.spec().transient_periods,
        excitation.harmonics().to_vec(),
    )
    .map(Some)
}

/// The factor by which the slowest pole's free response must have decayed before the
/// measured periods start (see [`transient_periods`]).
pub const TRANSIENT_DECAY: f64 = 1e-12;

/// The most leading periods [`transient_periods`] drops.
pub const MAX_TRANSIENT_PERIODS: usize = 8;

/// The decay rate (1/s) of the slowest pole of `model` apart from the integrator: the
/// smallest `ζω` of the drive pair and the modes' resonances, or for an over-damped pair the
/// magnitude of its slow real root. `None` without such a pole.
#[must_use]
pub fn slowest_decay_rate_per_s(model: &PlantModel) -> Option<f64> {
    std::iter::once(model.motor)
        .chain(model.modes.iter().map(FlexMode::resonance))
        .map(|p: PolePair| match p.real_roots() {
            Some((slow, fast)) => slow.abs().min(fast.abs()),
            None => p.damping * p.freq_rad_s,
        })
        .filter(|r| r.is_finite() && *r > 0.0)
        .reduce(f64::min)
}

/// Leading periods of `period_s` to drop as transient when identifying a plant near
/// `model` (the prior knowledge an experimenter has): enough for the delay plus the time
/// the slowest pole's free response needs to decay by [`TRANSIENT_DECAY`], at least one and
/// at most [`MAX_TRANSIENT_PERIODS`]. The excitation starts from rest, so its first periods
/// carry that free response, which is not periodic: it leaks into every line and is only
/// partly visible in the period-to-period spread (it biases the average; e.g. a mode of
/// `ζω = 1/s` left `e^{-10}` of its transient in the second 10 s period, a bias on a sharp
/// anti-resonance's damping of 14 standard errors on the rapier arm; `e^{-20}` still gave
/// 16 standard errors of a noise-free fit on the exact linear twin, whose σ is ~1e-9
/// relative). The decay is that of a noise-free simulation, far below any sensor noise.
#[must_use]
pub fn transient_periods(model: &PlantModel, period_s: f64) -> usize {
    let Some(rate) = slowest_decay_rate_per_s(model) else {
        return 1;
    };
    let t_s = model.delay_s.max(0.0) + (1.0 / TRANSIENT_DECAY).ln() / rate;
    let n = (t_s / period_s).ceil();
    if n.is_finite() && n >= 1.0 {
        (n as usize).min(MAX_TRANSIENT_PERIODS)
    } else {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transient_covers_the_slowest_pole() {
        // The paper plant: the resonance ζω = 7.5/s is the slowest; 0.2 s + 27.6/7.5 s.
        let paper = PlantModel::paper();
        assert!((slowest_decay_rate_per_s(&paper).expect("rate") - 7.5).abs() < 1e-12);
        assert_eq!(transient_periods(&paper, 10.0), 1);
        assert_eq!(transient_periods(&paper, 1.0), 4);
        // A slow lightly damped mode: ζω = 1/s needs 27.6 s.
        let mut slow = paper.clone();
        slow.modes[0].resonance_damping = 1.0 / 125.0;
        assert_eq!(transient_periods(&slow, 10.0), 3);
        // Capped.
        slow.modes[0].resonance_damping = 1e-4;
        assert_eq!(transient_periods(&slow, 10.0), MAX_TRANSIENT_PERIODS);
        // An over-damped pair decays with its slow real root.
        let mut od = paper;
        od.motor = PolePair::from_real_roots(-2.0, -50.0);
        assert!((slowest_decay_rate_per_s(&od).expect("rate") - 2.0).abs() < 1e-9);
    }
}
