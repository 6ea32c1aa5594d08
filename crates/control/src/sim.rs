//! A linear closed-loop simulator: exact-ZOH plant, delay line, discrete controller.
//!
//! ```text
//!  r(t_k) ─▶ controller.step(r, y) ─ u[k] ─▶(+)─▶ delay line (N = Td/dt samples) ─▶ ZOH K/s·R0 ─┬─▶ y
//!                    ▲                 d(t_k)┘                                                 │
//!                    └─────────────────────────────── y[k] = C x[k] ◀────────────────────────────┘
//! ```
//!
//! **Sample timing.** At `t_k = k·dt` the plant output `y[k] = C x[k]` is measured (the
//! delay-free part `K/s·R0` is strictly proper, so it does not depend on the current input),
//! the controller computes `u[k]` from `r(t_k)` and `y[k]` with no computation delay, and
//! `u[k] + d(t_k)` is held constant over `[t_k, t_{k+1})`. The input disturbance is added to
//! the torque at the plant input and travels through the plant's delay with it, i.e.
//! `y = P0 (u + d)` with `P0 = K/s · R0 · e^{−Td s}`. The delay is an exact
//! `N`-sample shift, so `Td/dt` must be a whole number ([`crate::samples::whole_samples`]). The
//! delay-free plant is realised in series form (integrator, motor pair, one section per
//! flexible mode) and discretised with the exact ZOH of the whole series.
//!
//! [`run_closed_loop`] is the one closed loop of the workspace: any [`Plant`] (this
//! module's [`LinearLoop`], or the rapier arm and linear twin of `flexarm-plant`) with any
//! [`RealTimeController`], with a per-sample callback for logging, progress and stopping.
//! A divergence guard ends a run at the first sample whose `|y|` or `|u|` exceeds a bound or
//! is not finite, or whose controller signals are not finite; that sample is not kept (see
//! [`Outcome`]).

use std::ops::ControlFlow;

use crate::delay::DelayLine;
use crate::error::{Error, Result, check_non_negative, check_positive};
use crate::plant_model::PlantModel;
use crate::poly::Poly;
use crate::realtime::RealTimeController;
use crate::realtime::sections::realise_factors;
use crate::samples::whole_samples;
use crate::ss::DiscreteSs;
use crate::tf::Tf;

/// One stepping interface for every plant: the rapier arm and the linear twin of
/// `flexarm-plant`, and [`LinearLoop`] here.
///
/// A closed loop calls [`Plant::step`] once per sample: the torque command goes in (through
/// the input delay and whatever actuator the plant models), the plant advances by
/// [`Plant::dt_s`], and the measured output (output-delayed, noisy, quantised if the plant
/// models that) at the end of the step comes out. After [`Plant::reset`] a plant is at rest
/// and its measured output is 0.
pub trait Plant {
    /// Sample time (s).
    fn dt_s(&self) -> f64;
    /// Advances one sample with torque command `torque_cmd_nm` (N·m) held over the sample and
    /// returns the measured output at the end of it (for the arm: hub rate, rad/s).
    fn step(&mut self, torque_cmd_nm: f64) -> f64;
    /// Back to the initial state (time 0, zero state, delay lines empty, noise re-seeded).
    fn reset(&mut self);
    /// Simulated time (s) since the last reset.
    fn time_s(&self) -> f64;
    /// The true output that the last [`Plant::step`]'s measurement was taken of: the same
    /// sample of the same (output-delayed) signal without the sensor's noise and
    /// quantisation, i.e. what an ideal sensor would have returned (0 after a reset).
    /// `None`, the default, for a plant whose measurement is exact (then it is its own true
    /// output). Closed-loop metrics are computed on this signal ([`Sample::y_true`]).
    fn true_output(&self) -> Option<f64> {
        None
    }
}

/// A test signal of time: reference or input disturbance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Signal {
    /// Identically zero.
    Zero,
    /// `amplitude` for `t ≥ start_s`, zero before.
    Step {
        /// Switch-on time (s).
        start_s: f64,
        /// Level after the step.
        amplitude: f64,
    },
    /// `amplitude · sin(freq_rad_s · (t − start_s))` for `t ≥ start_s`, zero before.
    Sine {
        /// Switch-on time (s).
        start_s: f64,
        /// Amplitude.
        amplitude: f64,
        /// Angular frequency (rad/s).
        freq_rad_s: f64,
    },
}

impl Signal {
    /// A unit step at `t = 0`.
    #[must_use]
    pub fn unit_step() -> Self {
        Self::Step {
            start_s: 0.0,
            amplitude: 1.0,
        }
    }

    /// The value at time `t_s`.
    #[must_use]
    pub fn eval(&self, t_s: f64) -> f64 {
        match *self {
            Self::Zero => 0.0,
            Self::Step { start_s, amplitude } => {
                if t_s >= start_s {
                    amplitude
                } else {
                    0.0
                }
            }
            Self::Sine {
                start_s,
                amplitude,
                freq_rad_s,
            } => {
                if t_s >= start_s {
                    amplitude * (freq_rad_s * (t_s - start_s)).sin()
                } else {
                    0.0
                }
            }
        }
    }

    fn validate(&self, name: &str) -> Result<()> {
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::invalid(format!("{name}.{field}"), v, "finite"))
            }
        };
        match *self {
            Self::Zero => Ok(()),
            Self::Step { start_s, amplitude } => {
                finite("start_s", start_s)?;
                finite("amplitude", amplitude)
            }
            Self::Sine {
                start_s,
                amplitude,
                freq_rad_s,
            } => {
                finite("start_s", start_s)?;
                finite("amplitude", amplitude)?;
                finite("freq_rad_s", freq_rad_s)
            }
        }
    }
}

/// What to simulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Simulated time (s); samples at `0, dt, …` up to and including `duration_s`.
    pub duration_s: f64,
    /// Reference `r(t)`.
    pub reference: Signal,
    /// Input disturbance `d(t)` added to the torque (N·m).
    pub disturbance: Signal,
    /// Divergence bound on `|y|` and `|u|` (default 1e6).
    pub divergence_bound: f64,
}

impl Scenario {
    /// Default divergence bound on `|y|` and `|u|`.
    pub const DEFAULT_BOUND: f64 = 1e6;

    /// A unit set-point step at `t = 0`, no disturbance.
    #[must_use]
    pub fn setpoint_step(duration_s: f64) -> Self {
        Self {
            duration_s,
            reference: Signal::unit_step(),
            disturbance: Signal::Zero,
            divergence_bound: Self::DEFAULT_BOUND,
        }
    }

    /// A constant input disturbance of `amplitude` from `t = 0`, zero reference.
    #[must_use]
    pub fn input_step(duration_s: f64, amplitude: f64) -> Self {
        Self {
            duration_s,
            reference: Signal::Zero,
            disturbance: Signal::Step {
                start_s: 0.0,
                amplitude,
            },
            divergence_bound: Self::DEFAULT_BOUND,
        }
    }

    /// A sinusoidal input disturbance `amplitude · sin(ω t)` from `t = 0`, zero reference.
    #[must_use]
    pub fn input_sine(duration_s: f64, amplitude: f64, freq_rad_s: f64) -> Self {
        Self {
            duration_s,
            reference: Signal::Zero,
            disturbance: Signal::Sine {
                start_s: 0.0,
                amplitude,
                freq_rad_s,
            },
            divergence_bound: Self::DEFAULT_BOUND,
        }
    }

    /// The checks [`run_closed_loop`] makes of a scenario before it starts, at step `dt_s`
    /// (a plan can refuse a scenario the loop would refuse, before any work); returns the
    /// sample count ([`sample_count`]).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a divergence bound that is not finite and > 0 (a
    /// huge amplitude scales it past `f64`), a non-finite signal parameter, or a duration
    /// [`sample_count`] refuses.
    pub fn check(&self, dt_s: f64) -> Result<usize> {
        check_positive("divergence_bound", self.divergence_bound)?;
        self.reference.validate("reference")?;
        self.disturbance.validate("disturbance")?;
        sample_count(self.duration_s, dt_s)
    }
}

/// How a run ended.
///
/// **Divergence convention** (one for the workspace): at each sample the measurement `y[k]`,
/// the controller output `u[k]` and the controller's internal signals are checked *before*
/// the sample is kept. A sample whose `y` or `u` is non-finite or exceeds
/// [`Scenario::divergence_bound`] in magnitude, or whose internal signals are not all
/// finite, is **not** kept: the run ends with [`Outcome::Diverged`] naming it, and every
/// kept sample is finite (so logs built from a [`SimResult`] never hold NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Outcome {
    /// The whole duration was simulated.
    Completed,
    /// The divergence guard stopped the run; the offending sample is not in the result.
    Diverged {
        /// Time of the offending sample (s), one `dt` after the last kept sample.
        time_s: f64,
        /// `"y"`, `"u"`, or the name of the controller's internal signal that was not
        /// finite (as in [`SimResult::signal_names`]).
        signal: &'static str,
        /// Its value (possibly non-finite).
        value: f64,
    },
    /// The per-sample callback of [`run_closed_loop`] asked to stop; the sample at
    /// `time_s` is the last one kept (the plant was not stepped past it).
    Stopped {
        /// Time of the last kept sample (s).
        time_s: f64,
    },
}

/// Sampled signals of one run (all vectors have the same length).
#[derive(Debug, Clone, PartialEq)]
pub struct SimResult {
    /// Sample times (s).
    pub t_s: Vec<f64>,
    /// Reference.
    pub r: Vec<f64>,
    /// Measured output (rad/s).
    pub y: Vec<f64>,
    /// Controller torque (N·m, after its limit).
    pub u: Vec<f64>,
    /// Input disturbance (N·m).
    pub d: Vec<f64>,
    /// Names of the controller's internal signals.
    pub signal_names: Vec<&'static str>,
    /// The controller's internal signals, one vector per name.
    pub signals: Vec<Vec<f64>>,
    /// How the run ended.
    pub outcome: Outcome,
}

impl SimResult {
    /// Keeps every other sample (the even ones).
    fn halve(&mut self) {
        fn even(v: &mut Vec<f64>) {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                i % 2 == 1
            });
        }
        for v in [
            &mut self.t_s,
            &mut self.r,
            &mut self.y,
            &mut self.u,
            &mut self.d,
        ] {
            even(v);
        }
        for v in &mut self.signals {
            even(v);
        }
    }

    /// Whether the divergence guard stopped the run.
    #[must_use]
    pub fn diverged(&self) -> bool {
        matches!(self.outcome, Outcome::Diverged { .. })
    }

    /// Whether the per-sample callback stopped the run early.
    #[must_use]
    pub fn stopped(&self) -> bool {
        matches!(self.outcome, Outcome::Stopped { .. })
    }

    /// The internal signal called `name`, if the controller reports it.
    #[must_use]
    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        self.signal_names
            .iter()
            .position(|n| *n == name)
            .map(|i| self.signals[i].as_slice())
    }
}

/// The plant `K/s · R0 · e^{−Td s}` as an exact-ZOH system plus an integer delay line.
#[derive(Debug, Clone)]
pub struct LinearLoop {
    plant: DiscreteSs,
    delay: DelayLine,
    dt_s: f64,
    steps: u64,
}

impl LinearLoop {
    /// Discretises `plant` at sample time `dt_s`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for an invalid plant, a non-positive `dt_s`, or a delay
    /// that is not a whole number of samples ([`whole_samples`]: 1e-9 relative, at most 1e8).
    pub fn new(plant: &PlantModel, dt_s: f64) -> Result<Self> {
        plant.validate()?;
        check_positive("dt_s", dt_s)?;
        let delay_samples = whole_samples(plant.delay_s, dt_s)
            .map_err(|e| Error::from(e.invalid_parameter("delay_s")))?;
        let mut factors = vec![Tf::integrator().scale(plant.gain)];
        factors.push(Tf {
            num: Poly::one(),
            den: Poly::second_order_normalised(plant.motor.freq_rad_s, plant.motor.damping),
        });
        for m in &plant.modes {
            factors.push(Tf {
                num: Poly::second_order_normalised(m.antiresonance_rad_s, m.antiresonance_damping),
                den: Poly::second_order_normalised(m.resonance_rad_s, m.resonance_damping),
            });
        }
        let plant = realise_factors(&factors)?.zoh(dt_s)?;
        Ok(Self {
            plant,
            delay: DelayLine::new(delay_samples),
            dt_s,
            steps: 0,
        })
    }

    /// Sample time (s).
    #[must_use]
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The plant delay in samples.
    #[must_use]
    pub fn delay_samples(&self) -> usize {
        self.delay.samples()
    }

    /// Zeroes the plant state and the delay line.
    pub fn reset(&mut self) {
        self.plant.reset();
        self.delay.reset();
        self.steps = 0;
    }

    /// The current measurement `y[k] = C x[k]`.
    #[must_use]
    pub fn output(&self) -> f64 {
        self.plant.output_free()
    }

    /// Holds the torque `input` (controller torque plus disturbance) for one sample:
    /// it enters the delay line, and the sample that leaves it drives the plant.
    pub fn advance(&mut self, input: f64) {
        let delayed = self.delay.push(input);
        self.plant.advance(delayed);
        self.steps += 1;
    }

    /// Runs `scenario` in closed loop with `controller`: a thin call of
    /// [`run_closed_loop`] with no per-sample callback. The loop and the controller are
    /// reset first, so repeated runs are identical.
    ///
    /// # Errors
    /// As [`run_closed_loop`].
    pub fn run<C: RealTimeController + ?Sized>(
        &mut self,
        controller: &mut C,
        scenario: &Scenario,
    ) -> Result<SimResult> {
        run_closed_loop(self, controller, scenario, |_, _| ControlFlow::Continue(()))
    }
}

impl Plant for LinearLoop {
    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// [`LinearLoop::advance`], then [`LinearLoop::output`].
    fn step(&mut self, torque_cmd_nm: f64) -> f64 {
        self.advance(torque_cmd_nm);
        self.output()
    }

    fn reset(&mut self) {
        LinearLoop::reset(self);
    }

    fn time_s(&self) -> f64 {
        self.steps as f64 * self.dt_s
    }
}

/// The number of samples of a run of `duration_s` at `dt_s`: `floor(duration/dt + 1e-9) + 1`
/// (samples at `0, dt, …` up to and including `duration_s`, tolerating rounding noise).
///
/// # Errors
/// [`Error::InvalidParameter`] for a negative or non-finite duration, a non-positive `dt_s`,
/// or more than 1e9 samples.
pub fn sample_count(duration_s: f64, dt_s: f64) -> Result<usize> {
    check_positive("dt_s", dt_s)?;
    check_non_negative("duration_s", duration_s)?;
    let steps = (duration_s / dt_s + 1e-9).floor();
    if steps > 1e9 {
        return Err(Error::invalid(
            "duration_s",
            duration_s,
            "at most 1e9 samples",
        ));
    }
    // Cast is exact: a non-negative integer ≤ 1e9.
    Ok(steps as usize + 1)
}

/// The one closed loop of the workspace: any [`Plant`] with any [`RealTimeController`].
///
/// `plant` and `controller` are reset first. Then for `k = 0, 1, …` (see
/// [`sample_count`]), at `t_k = k·dt`: the controller gets `r(t_k)` and the measurement
/// `y_k` (`y_0 = 0`, the output of a plant at rest after reset; `y_{k+1}` is what
/// [`Plant::step`] returned) and returns `u_k`; the sample is checked (see [`Outcome`] for
/// the divergence convention) and kept; `on_sample(plant, k)` is called (the plant still at
/// `t_k`, not yet stepped: a caller records poses, reports progress or polls a stop flag
/// here); then `u_k + d(t_k)` is held over `[t_k, t_{k+1})` by [`Plant::step`].
/// [`ControlFlow::Break`] from `on_sample` ends the run with [`Outcome::Stopped`] after
/// sample `k`.
///
/// # Errors
/// [`Error::InvalidParameter`] when the controller's sample time differs from the
/// plant's (1e-12 relative), or for a negative duration, more than 1e9 samples, a
/// non-positive bound or a non-finite signal parameter. A divergence is a result, not an
/// error.
pub fn run_closed_loop<P: Plant + ?Sized, C: RealTimeController + ?Sized>(
    plant: &mut P,
    controller: &mut C,
    scenario: &Scenario,
    mut on_sample: impl FnMut(&P, usize) -> ControlFlow<()>,
) -> Result<SimResult> {
    run_closed_loop_observed(plant, controller, scenario, Keep::All, |p, s| {
        on_sample(p, s.k)
    })
}

/// Which samples a [`SimResult`] keeps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// Every sample.
    All,
    /// At most this many (≥ 2), evenly spaced: every sample while they fit, then every 2nd,
    /// 4th, … (whenever the buffer is full every other kept sample is dropped and the stride
    /// doubles), so memory stays bounded whatever the duration. The first sample is kept;
    /// the callback still sees every sample.
    AtMost(usize),
}

/// One kept sample of [`run_closed_loop_observed`], as stored in the [`SimResult`].
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Sample index.
    pub k: usize,
    /// Time `t_k = k·dt` (s).
    pub t_s: f64,
    /// Reference `r(t_k)`.
    pub r: f64,
    /// Measurement `y_k`.
    pub y: f64,
    /// The true output `y_k` was measured from ([`Plant::true_output`]; `y` itself for a
    /// plant with an exact measurement).
    pub y_true: f64,
    /// Controller output `u_k` (after its limit).
    pub u: f64,
    /// Input disturbance `d(t_k)`.
    pub d: f64,
    /// The controller's internal signals (same order as [`SimResult::signal_names`]).
    pub signals: &'a [f64],
}

/// [`run_closed_loop`] whose callback also sees the values of the sample just kept (e.g. to
/// stream them to a log or to fold them into metrics while the loop runs), and which keeps
/// only the samples `keep` says in the result.
///
/// # Errors
/// As [`run_closed_loop`].
pub fn run_closed_loop_observed<P: Plant + ?Sized, C: RealTimeController + ?Sized>(
    plant: &mut P,
    controller: &mut C,
    scenario: &Scenario,
    keep: Keep,
    mut on_sample: impl FnMut(&P, &Sample<'_>) -> ControlFlow<()>,
) -> Result<SimResult> {
    let dt = plant.dt_s();
    if !(dt.is_finite() && (controller.dt_s() - dt).abs() <= 1e-12 * dt) {
        return Err(Error::invalid(
            "controller dt_s",
            controller.dt_s(),
            format!("equal to the plant's dt_s = {dt}"),
        ));
    }
    let samples = scenario.check(dt)?;
    let (cap, mut stride) = match keep {
        Keep::All => (samples, 1usize),
        Keep::AtMost(n) => (n.max(2).min(samples), 1usize),
    };
    plant.reset();
    controller.reset();
    let names = controller.signal_names();
    let mut out = SimResult {
        t_s: Vec::with_capacity(cap),
        r: Vec::with_capacity(cap),
        y: Vec::with_capacity(cap),
        u: Vec::with_capacity(cap),
        d: Vec::with_capacity(cap),
        signal_names: names.to_vec(),
        signals: vec![Vec::with_capacity(cap); names.len()],
        outcome: Outcome::Completed,
    };
    let mut scratch = vec![0.0; names.len()];
    let bound = scenario.divergence_bound;
    let bad = |v: f64| !v.is_finite() || v.abs() > bound;
    let mut y = 0.0;
    let mut y_true = 0.0;
    for k in 0..samples {
        let t = k as f64 * dt;
        let r = scenario.reference.eval(t);
        let d = scenario.disturbance.eval(t);
        let u = controller.step(r, y);
        controller.signals(&mut scratch);
        let offending = if bad(y) {
            Some(("y", y))
        } else if bad(u) {
            Some(("u", u))
        } else {
            scratch
                .iter()
                .zip(names)
                .find(|(v, _)| !v.is_finite())
                .map(|(v, n)| (*n, *v))
        };
        if let Some((signal, value)) = offending {
            out.outcome = Outcome::Diverged {
                time_s: t,
                signal,
                value,
            };
            break;
        }
        if k % stride == 0 {
            if keep != Keep::All && out.t_s.len() == cap {
                out.halve();
                stride *= 2;
            }
            if k % stride == 0 {
                out.t_s.push(t);
                out.r.push(r);
                out.y.push(y);
                out.u.push(u);
                out.d.push(d);
                for (s, v) in out.signals.iter_mut().zip(&scratch) {
                    s.push(*v);
                }
            }
        }
        let sample = Sample {
            k,
            t_s: t,
            r,
            y,
            y_true,
            u,
            d,
            signals: &scratch,
        };
        if on_sample(plant, &sample).is_break() {
            out.outcome = Outcome::Stopped { time_s: t };
            break;
        }
        y = plant.step(u + d);
        y_true = plant.true_output().unwrap_or(y);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_keep_is_evenly_strided_and_the_callback_sees_every_sample() {
        let tuning = crate::baseline::BaselineTuning::default_for(20.0, 0.2).expect("tuning");
        let mut c = crate::realtime::DiscreteBaseline::new(&tuning, 1e-3, None).expect("ctrl");
        let mut p = PlantModel::paper();
        p.modes.clear();
        let mut lp = LinearLoop::new(&p, 1e-3).expect("valid");
        let scenario = Scenario::setpoint_step(2.0);
        let full = lp.run(&mut c, &scenario).expect("full");
        let mut seen = Vec::new();
        let kept =
            run_closed_loop_observed(&mut lp, &mut c, &scenario, Keep::AtMost(300), |_, s| {
                seen.push(s.y);
                ControlFlow::Continue(())
            })
            .expect("bounded");
        assert_eq!(seen, full.y, "the callback sees every sample's values");
        // 2001 samples into at most 300: stride 8 → samples 0, 8, …, 2000.
        assert_eq!(kept.t_s.len(), 251);
        for (i, (t, y)) in kept.t_s.iter().zip(&kept.y).enumerate() {
            assert_eq!(*t, full.t_s[8 * i]);
            assert_eq!(*y, full.y[8 * i]);
        }
        assert_eq!(kept.signals[0].len(), 251);
        assert_eq!(kept.signals[0][3], full.signals[0][24]);
    }

    #[test]
    fn open_loop_step_matches_the_integrator_after_the_delay() {
        // Plant without flexible modes; motor pair fast: y ≈ K·(t − Td) for t ≫ 1/ω0.
        let mut p = PlantModel::paper();
        p.modes.clear();
        let mut lp = LinearLoop::new(&p, 1e-3).expect("valid");
        assert_eq!(lp.delay_samples(), 200);
        for _ in 0..1000 {
            lp.advance(1.0);
        }
        // t = 1 s: the input has acted for 0.8 s; the motor pair lags by 2ζ/ω0.
        let want = 20.0 * (0.8 - 2.0 * 0.15 / 95.0);
        assert!((lp.output() - want).abs() < 1e-4, "{}", lp.output());
    }

    #[test]
    fn fractional_delay_is_an_error() {
        let mut p = PlantModel::paper();
        p.delay_s = 0.2005;
        let err = LinearLoop::new(&p, 1e-3).expect_err("not whole");
        assert!(err.to_string().contains("delay_s"), "{err}");
        p.delay_s = 0.2 + 1e-14;
        assert!(LinearLoop::new(&p, 1e-3).is_ok());
    }

    #[test]
    fn signals_evaluate() {
        assert_eq!(Signal::Zero.eval(3.0), 0.0);
        let s = Signal::Step {
            start_s: 1.0,
            amplitude: 2.0,
        };
        assert_eq!(s.eval(0.999), 0.0);
        assert_eq!(s.eval(1.0), 2.0);
        let w = Signal::Sine {
            start_s: 0.0,
            amplitude: 1.0,
            freq_rad_s: 1.5,
        };
        assert!((w.eval(1.0) - 1.5f64.sin()).abs() < 1e-15);
    }
}
