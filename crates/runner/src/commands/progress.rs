//! The progress bar of `flexarm run` (on stderr, only when it is a terminal): the phase in
//! progress (identification, design, each run, log) and the closed-loop samples done, with a
//! time estimate from the rate measured since the first sample, shown only once a second of
//! closed loop has been measured (before that no estimate is honest: the start-up of a run
//! is not its pace).
//!
//! ```text
//! scenes/paper.toml [=========>          ]  45% run 3/6: proposed × sine (3s, eta 4s)
//! ```

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressState, ProgressStyle};

use flexarm_scenario::pipeline::Phase;

/// How long the rate is measured before a time estimate is shown.
pub const MEASURE_FIRST: Duration = Duration::from_secs(1);

/// The estimated time left: `None` until [`MEASURE_FIRST`] of measurement has passed and
/// some work is done; then `(total − done) / (done / measured)`.
#[must_use]
pub fn eta(done: u64, total: u64, measured: Duration) -> Option<Duration> {
    if measured < MEASURE_FIRST || done == 0 {
        return None;
    }
    let rate = done as f64 / measured.as_secs_f64();
    let left = total.saturating_sub(done) as f64 / rate;
    left.is_finite().then(|| Duration::from_secs_f64(left))
}

fn eta_text(done: u64, total: u64, measured: Option<Duration>) -> String {
    match measured.and_then(|m| eta(done, total, m)) {
        Some(left) => format!("eta {}s", left.as_secs_f64().ceil()),
        None => "eta …".into(),
    }
}

/// The bar of one scene.
pub struct SceneProgress {
    bar: ProgressBar,
    /// When the first closed-loop sample was reported.
    loop_start: Arc<Mutex<Option<Instant>>>,
}

impl SceneProgress {
    /// A bar over `total` closed-loop samples named `prefix`; hidden unless stderr is a
    /// terminal.
    #[must_use]
    pub fn new(prefix: String, total: u64) -> Self {
        let bar = if std::io::stderr().is_terminal() {
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
        } else {
            ProgressBar::hidden()
        };
        let loop_start: Arc<Mutex<Option<Instant>>> = Arc::new(Mutex::new(None));
        let start = Arc::clone(&loop_start);
        if let Ok(style) = ProgressStyle::with_template(
            "{prefix} [{bar:30}] {percent:>3}% {msg} ({elapsed}, {measured_eta})",
        ) {
            let style = style.with_key(
                "measured_eta",
                move |state: &ProgressState, w: &mut dyn std::fmt::Write| {
                    let measured = start.lock().ok().and_then(|s| s.map(|t| t.elapsed()));
                    let _ = w.write_str(&eta_text(state.pos(), state.len().unwrap_or(0), measured));
                },
            );
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(prefix);
        Self { bar, loop_start }
    }

    /// Shows the phase that started.
    pub fn phase(&self, phase: Phase<'_>) {
        let mut text = String::new();
        let _ = write!(text, "{phase}");
        self.bar.set_message(text);
    }

    /// Shows a phase of the command itself (e.g. writing the log).
    pub fn message(&self, text: &'static str) {
        self.bar.set_message(text);
    }

    /// Adds `n` closed-loop samples (the first call starts the rate measurement).
    pub fn tick(&self, n: u64) {
        if let Ok(mut start) = self.loop_start.lock()
            && start.is_none()
        {
            *start = Some(Instant::now());
        }
        self.bar.inc(n);
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_estimate_before_a_second_of_measurement_then_the_measured_rate() {
        assert_eq!(eta(1000, 10_000, Duration::from_millis(999)), None);
        assert_eq!(eta(0, 10_000, Duration::from_secs(5)), None);
        // 1000 samples in 2 s: 500 samples/s, 9000 left → 18 s.
        let left = eta(1000, 10_000, Duration::from_secs(2)).expect("an estimate");
        assert!((left.as_secs_f64() - 18.0).abs() < 1e-9, "{left:?}");
        assert_eq!(
            eta(10_000, 10_000, Duration::from_secs(3)),
            Some(Duration::ZERO)
        );
        assert_eq!(eta_text(1, 2, None), "eta …");
        assert_eq!(eta_text(500, 1000, Some(Duration::from_secs(4))), "eta 4s");
    }
}
