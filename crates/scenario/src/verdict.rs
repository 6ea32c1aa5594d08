//! Margins beside the closed-loop verdict: the one rule every table, JSON object and figure
//! follows, so that an unstable loop never looks robust.
//!
//! ```text
//! Stability (unstable_poles) ─▶ LoopVerdict ─┬ margin(v, fmt)        table cell: v, or "—"
//!                                            ├ margin_or_note(v, fmt) v, or "— (unstable: 2 poles …)"
//!                                            ├ word() / note()       "stable" | "UNSTABLE" + why
//!                                            └ margins_json(obj)     obj + closed_loop_stable
//! ```
//!
//! Gain, phase, delay and vector margins measure the distance to instability of a loop
//! that is *stable*: for an unstable closed loop they are numbers about the Nyquist curve
//! with no robustness meaning (a GM of 1.5 beside two right-half-plane poles says nothing
//! about how far the loop is from instability). Tables and figure labels therefore print
//! them as not meaningful, with the count of unstable poles; JSON keeps the numbers (they
//! are what the curve gives) and puts `closed_loop_stable` beside them.

use flexarm_control::analysis::Stability;
use serde_json::{Value, json};

/// The closed-loop verdict that governs how a loop's margins read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LoopVerdict {
    /// Closed-loop poles outside the stable region (`None`: no verdict, e.g. not analysed).
    pub unstable_poles: Option<usize>,
    /// The sampled loop of a discrete controller (poles outside the unit circle) rather than
    /// a continuous one (poles in the right half-plane).
    pub sampled: bool,
}

impl LoopVerdict {
    /// The verdict of a continuous (`sampled = false`) or sampled loop.
    #[must_use]
    pub fn of(stability: &Stability, sampled: bool) -> Self {
        Self {
            unstable_poles: Some(stability.unstable_poles),
            sampled,
        }
    }

    /// From a count of unstable poles (`None`: no verdict) of a continuous loop.
    #[must_use]
    pub fn continuous(unstable_poles: Option<usize>) -> Self {
        Self {
            unstable_poles,
            sampled: false,
        }
    }

    /// Whether the closed loop is stable (`None`: no verdict).
    #[must_use]
    pub fn stable(&self) -> Option<bool> {
        self.unstable_poles.map(|n| n == 0)
    }

    /// Whether the margins mean what their names say: only for a loop known to be stable.
    #[must_use]
    pub fn margins_meaningful(&self) -> bool {
        self.stable() == Some(true)
    }

    /// `"2 poles in the right half-plane"` (or `… outside the unit circle` for a sampled
    /// loop) for an unstable loop, else `None`.
    #[must_use]
    pub fn poles(&self) -> Option<String> {
        match self.unstable_poles {
            Some(n) if n > 0 => Some(format!(
                "{n} pole{} {}",
                if n == 1 { "" } else { "s" },
                if self.sampled {
                    "outside the unit circle"
                } else {
                    "in the right half-plane"
                }
            )),
            _ => None,
        }
    }

    /// `"unstable: 2 poles in the right half-plane"` (see [`Self::poles`]), `"no stability
    /// verdict"` without a verdict; `None` for a stable loop.
    #[must_use]
    pub fn note(&self) -> Option<String> {
        match self.unstable_poles {
            Some(0) => None,
            Some(_) => self.poles().map(|p| format!("unstable: {p}")),
            None => Some("no stability verdict".into()),
        }
    }

    /// `"stable"`, `"UNSTABLE"` or `"not analysed"`.
    #[must_use]
    pub fn word(&self) -> &'static str {
        match self.stable() {
            Some(true) => "stable",
            Some(false) => "UNSTABLE",
            None => "not analysed",
        }
    }

    /// A table's verdict cell: `"stable"`, or `"UNSTABLE (2 poles in the right half-plane;
    /// margins not meaningful)"`, or `"not analysed"`.
    #[must_use]
    pub fn verdict_text(&self) -> String {
        match self.poles() {
            Some(p) => format!("UNSTABLE ({p}; margins not meaningful)"),
            None => self.word().into(),
        }
    }

    /// A margin in a table column: `fmt(v)` for a stable loop, `—` otherwise (and for no
    /// value); the row's verdict cell ([`Self::verdict_text`]) says why.
    #[must_use]
    pub fn margin(&self, value: Option<f64>, fmt: impl FnOnce(f64) -> String) -> String {
        match value {
            Some(v) if v.is_finite() && self.margins_meaningful() => fmt(v),
            _ => "—".into(),
        }
    }

    /// A margin standing on its own (a label, a line of its own): `fmt(v)` for a stable
    /// loop, else `— (unstable: 2 poles in the right half-plane)`.
    #[must_use]
    pub fn margin_or_note(&self, value: Option<f64>, fmt: impl FnOnce(f64) -> String) -> String {
        match self.note() {
            None => self.margin(value, fmt),
            Some(note) => format!("— ({note})"),
        }
    }

    /// A JSON margins object with `closed_loop_stable` (and `unstable_poles`) inserted
    /// beside the numbers, which stay as computed; a non-object is returned unchanged.
    #[must_use]
    pub fn margins_json(&self, margins: Value) -> Value {
        let mut margins = margins;
        if let Value::Object(map) = &mut margins {
            map.insert("closed_loop_stable".into(), json!(self.stable()));
            map.insert("unstable_poles".into(), json!(self.unstable_poles));
        }
        margins
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_decimals(v: f64) -> String {
        format!("{v:.2}")
    }

    #[test]
    fn a_stable_loop_shows_its_margins() {
        let v = LoopVerdict::continuous(Some(0));
        assert_eq!(v.margin(Some(1.5012), two_decimals), "1.50");
        assert_eq!(v.margin_or_note(Some(1.5012), two_decimals), "1.50");
        assert_eq!(v.margin(None, two_decimals), "—");
        assert_eq!(v.verdict_text(), "stable");
        assert_eq!(v.note(), None);
    }

    #[test]
    fn an_unstable_loop_never_shows_a_margin() {
        let v = LoopVerdict::continuous(Some(2));
        assert_eq!(v.margin(Some(1.5012), two_decimals), "—");
        assert_eq!(
            v.margin_or_note(Some(1.5012), two_decimals),
            "— (unstable: 2 poles in the right half-plane)"
        );
        assert_eq!(
            v.verdict_text(),
            "UNSTABLE (2 poles in the right half-plane; margins not meaningful)"
        );
        let z = LoopVerdict {
            unstable_poles: Some(1),
            sampled: true,
        };
        assert_eq!(
            z.note().as_deref(),
            Some("unstable: 1 pole outside the unit circle")
        );
        let none = LoopVerdict::continuous(None);
        assert_eq!(none.margin(Some(2.0), two_decimals), "—");
        assert_eq!(none.word(), "not analysed");
    }

    #[test]
    fn json_keeps_the_numbers_and_adds_the_verdict() {
        let m = json!({"gain": 1.5, "vector": 0.32});
        let v = LoopVerdict::continuous(Some(2)).margins_json(m);
        assert_eq!(v["gain"], json!(1.5));
        assert_eq!(v["vector"], json!(0.32));
        assert_eq!(v["closed_loop_stable"], json!(false));
        assert_eq!(v["unstable_poles"], json!(2));
        let s = LoopVerdict::continuous(Some(0)).margins_json(json!({"gain": 3.0}));
        assert_eq!(s["closed_loop_stable"], json!(true));
        assert_eq!(
            LoopVerdict::continuous(Some(0)).margins_json(Value::Null),
            Value::Null
        );
    }
}
