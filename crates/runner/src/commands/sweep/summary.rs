//! `flexarm sweep-summary FILE|GLOB… [--json] [--merge OUT] [--partial]`: checks that the
//! shards of a study cover every point exactly once, merges them, and prints the stability
//! fraction per (controller, case) and the distribution (count, min, median, mean, max) of
//! each metric.
//!
//! ```text
//! FILE… / GLOB… (`*`, `?`; `-` for stdin) ─ one JSON object per non-blank line
//!   ├─ one study: every line's `study`, `points` and `controllers` agree
//!   ├─ coverage: each index once (a duplicate is an error), every index of 0..points present
//!   │  (missing ones are an error unless --partial; without `points`, 0..max index)
//!   ├─ --merge OUT: the lines by index, written atomically (= the one-process sweep's output)
//!   └─ per (controller, case), in order of first appearance: runs, stable, fraction,
//!      metric → {n, min, median, mean, max} over the points where it is a finite number
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde_json::{Value, json};

use crate::exit::EXIT_OK;

/// The metrics of a sweep line's runs, in output order.
pub const METRICS: [&str; 4] = [
    "settling_time_s",
    "overshoot_pct",
    "disturbance_peak",
    "disturbance_residual",
];

/// Flags of `flexarm sweep-summary`.
#[derive(Debug, Args)]
pub struct SweepSummaryArgs {
    /// Files of `flexarm sweep` lines (`-` reads stdin), e.g. the shards of one study, or
    /// quoted patterns (`'out/shard-*.jsonl'`).
    #[arg(required = true, value_name = "FILE|GLOB")]
    pub files: Vec<PathBuf>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also write the merged lines, by index, to this file (atomically).
    #[arg(long, value_name = "OUT")]
    pub merge: Option<PathBuf>,
    /// Summarise even when points are missing (they are still listed on stderr).
    #[arg(long)]
    pub partial: bool,
    /// Largest input read (bytes, each file or stdin); a larger file, or one that is not a
    /// regular file, is refused.
    #[arg(
        long = "max-input-bytes",
        value_name = "BYTES",
        default_value_t = crate::commands::diff::DEFAULT_MAX_INPUT_BYTES
    )]
    pub max_input_bytes: u64,
}

/// Most missing indices an error message lists.
pub const MISSING_SHOWN: usize = 10;

/// Distribution of one metric.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Number of finite values.
    pub n: usize,
    /// Smallest value.
    pub min: f64,
    /// Median (mean of the two middle values for an even count).
    pub median: f64,
    /// Arithmetic mean.
    pub mean: f64,
    /// Largest value.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values` (`None` when empty).
    #[must_use]
    pub fn of(values: &[f64]) -> Option<Self> {
        let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let median = if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        };
        Some(Self {
            n,
            min: v[0],
            median,
            mean: v.iter().sum::<f64>() / n as f64,
            max: v[n - 1],
        })
    }

    fn json(s: Option<Self>) -> Value {
        s.map_or(
            Value::Null,
            |s| json!({"n": s.n, "min": s.min, "median": s.median, "mean": s.mean, "max": s.max}),
        )
    }
}

/// The summary of one (controller, case).
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Controller name.
    pub controller: String,
    /// Case name.
    pub case: String,
    /// Points with this run.
    pub runs: usize,
    /// Of which stable.
    pub stable: usize,
    /// Per metric of [`METRICS`]: its distribution (`None` when never a number).
    pub metrics: Vec<Option<Stats>>,
}

impl Group {
    /// `stable / runs`.
    #[must_use]
    pub fn stable_fraction(&self) -> f64 {
        if self.runs == 0 {
            0.0
        } else {
            self.stable as f64 / self.runs as f64
        }
    }
}

/// The summary of a set of sweep lines.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Number of points (lines).
    pub points: usize,
    /// The study's number of points (the lines' `points`; without it, the largest index + 1).
    pub total: usize,
    /// The indices of `0..total` that no line has.
    pub missing: Vec<u64>,
    /// The lines' `controllers` (`"frozen"` or `"redesigned"`), when they say.
    pub controllers: Option<String>,
    /// The lines' `study` fingerprint, when they carry one.
    pub study: Option<String>,
    /// The lines by index (trimmed), for `--merge`.
    pub lines: BTreeMap<u64, String>,
    /// Points whose line has an `error` (no runs).
    pub errors: usize,
    /// Per (controller, case), in order of first appearance.
    pub groups: Vec<Group>,
}

/// Summarises sweep lines given as `(source, line number, text)`.
///
/// # Errors
/// A line that is not a sweep object (naming the source and line), an index given twice, a
/// line of another study (other `study`, `points` or `controllers` than the first line), or
/// an index outside `0..points`. Missing points are not an error here (see
/// [`Summary::missing`] and [`check_coverage`]).
pub fn summarize<'a>(
    lines: impl IntoIterator<Item = (&'a str, usize, &'a str)>,
) -> Result<Summary> {
    let mut seen: BTreeMap<u64, String> = BTreeMap::new();
    // (study, points, controllers) of the first line, and where it came from.
    let mut first: Option<(String, [Option<Value>; 3])> = None;
    let mut keys: Vec<(String, String)> = Vec::new();
    let mut runs: Vec<(usize, usize, Vec<Vec<f64>>)> = Vec::new();
    let mut points = 0;
    let mut errors = 0;
    for (source, no, text) in lines {
        if text.trim().is_empty() {
            continue;
        }
        let at = || format!("{source}:{no}");
        let v: Value =
            serde_json::from_str(text).with_context(|| format!("{}: not a JSON line", at()))?;
        let index = v
            .get("index")
            .and_then(Value::as_u64)
            .ok_or_else(|| anyhow!("{}: no `index` (not a `flexarm sweep` line)", at()))?;
        super::output::check_digest(&v, &at())?;
        let identity = ["study", "points", "controllers"].map(|k| v.get(k).cloned());
        match &first {
            None => first = Some((at(), identity)),
            Some((where_, want)) => {
                for (k, (a, b)) in ["study", "points", "controllers"]
                    .iter()
                    .zip(want.iter().zip(&identity))
                {
                    if a != b {
                        let show =
                            |x: &Option<Value>| x.as_ref().map_or("none".into(), Value::to_string);
                        bail!(
                            "{}: `{k}` is {} but {where_} has {}: the files are not one study",
                            at(),
                            show(b),
                            show(a)
                        );
                    }
                }
            }
        }
        if seen.insert(index, text.trim().to_string()).is_some() {
            bail!(
                "{}: index {index} appears twice (the same shard given twice?)",
                at()
            );
        }
        let list = v
            .get("runs")
            .and_then(Value::as_array)
            .ok_or_else(|| anyhow!("{}: no `runs` array", at()))?;
        points += 1;
        if v.get("error").is_some() {
            errors += 1;
        }
        for r in list {
            let name = |k: &str| {
                r.get(k)
                    .and_then(Value::as_str)
                    .map(str::to_string)
                    .ok_or_else(|| anyhow!("{}: a run without `{k}`", at()))
            };
            let key = (name("controller")?, name("case")?);
            let g = match keys.iter().position(|k| *k == key) {
                Some(g) => g,
                None => {
                    keys.push(key);
                    runs.push((0, 0, vec![Vec::new(); METRICS.len()]));
                    keys.len() - 1
                }
            };
            let stable = r
                .get("stable")
                .and_then(Value::as_bool)
                .ok_or_else(|| anyhow!("{}: a run without a boolean `stable`", at()))?;
            let entry = &mut runs[g];
            entry.0 += 1;
            entry.1 += usize::from(stable);
            for (m, values) in METRICS.iter().zip(entry.2.iter_mut()) {
                if let Some(x) = r.get(*m).and_then(Value::as_f64) {
                    values.push(x);
                }
            }
        }
    }
    let groups = keys
        .into_iter()
        .zip(runs)
        .map(|((controller, case), (n, stable, values))| Group {
            controller,
            case,
            runs: n,
            stable,
            metrics: values.iter().map(|v| Stats::of(v)).collect(),
        })
        .collect();
    let ident = first.map(|(_, id)| id);
    let field = |k: usize| ident.as_ref().and_then(|id| id[k].clone());
    let total = match field(1) {
        Some(n) => n
            .as_u64()
            .ok_or_else(|| anyhow!("`points` is {n}, not a whole number"))?,
        None => seen.keys().next_back().map_or(0, |m| m + 1),
    };
    if let Some((&max, _)) = seen.iter().next_back()
        && max >= total
    {
        bail!("index {max} is outside the study's {total} points");
    }
    let missing = (0..total).filter(|i| !seen.contains_key(i)).collect();
    Ok(Summary {
        points,
        total: usize::try_from(total).unwrap_or(usize::MAX),
        missing,
        controllers: field(2).and_then(|v| v.as_str().map(str::to_string)),
        study: field(0).and_then(|v| v.as_str().map(str::to_string)),
        lines: seen,
        errors,
        groups,
    })
}

/// Refuses a summary with missing points, listing the first [`MISSING_SHOWN`].
///
/// # Errors
/// Some index of `0..total` has no line.
pub fn check_coverage(s: &Summary) -> Result<()> {
    if s.missing.is_empty() {
        return Ok(());
    }
    bail!("{}", missing_message(s))
}

fn missing_message(s: &Summary) -> String {
    let shown: Vec<String> = s
        .missing
        .iter()
        .take(MISSING_SHOWN)
        .map(u64::to_string)
        .collect();
    let more = if s.missing.len() > MISSING_SHOWN {
        ", …"
    } else {
        ""
    };
    format!(
        "{} of the study's {} points are missing: {}{more} (a shard not given, or not finished?)",
        s.missing.len(),
        s.total,
        shown.join(", ")
    )
}

/// The summary as a JSON object: `points`, `total`, `missing` (a count), `controllers`,
/// `study`, `errors`, `groups[]` with `controller`, `case`, `runs`,
/// `stable`, `stable_fraction` and `metrics` {name: {n, min, median, mean, max} | null}.
#[must_use]
pub fn to_json(s: &Summary) -> Value {
    json!({
        "points": s.points,
        "total": s.total,
        "missing": s.missing.len(),
        "controllers": s.controllers,
        "study": s.study,
        "errors": s.errors,
        "groups": s.groups.iter().map(|g| {
            let metrics: serde_json::Map<String, Value> = METRICS
                .iter()
                .zip(&g.metrics)
                .map(|(m, st)| ((*m).to_string(), Stats::json(*st)))
                .collect();
            json!({
                "controller": g.controller,
                "case": g.case,
                "runs": g.runs,
                "stable": g.stable,
                "stable_fraction": g.stable_fraction(),
                "metrics": metrics,
            })
        }).collect::<Vec<_>>(),
    })
}

fn read_all(files: &[PathBuf], max_bytes: u64) -> Result<Vec<(String, String)>> {
    files
        .iter()
        .map(|f| {
            let text = crate::files::read_capped(
                f,
                max_bytes,
                "sweep-summary",
                Some("--max-input-bytes"),
            )?;
            Ok((f.display().to_string(), text))
        })
        .collect()
}

/// Runs `flexarm sweep-summary`.
///
/// # Errors
/// A pattern that matches nothing, a file that cannot be read, a line that is not a sweep
/// line, lines of several studies, a duplicate or (without `--partial`) a missing point.
pub fn run(args: &SweepSummaryArgs) -> Result<u8> {
    let files = super::glob::expand_all(&args.files)?;
    let texts = read_all(&files, args.max_input_bytes)?;
    let summary = summarize(texts.iter().flat_map(|(name, text)| {
        text.lines()
            .enumerate()
            .map(move |(i, l)| (name.as_str(), i + 1, l))
    }))?;
    if args.partial {
        if !summary.missing.is_empty() {
            crate::errln!("warning: {}", missing_message(&summary));
        }
    } else {
        check_coverage(&summary)?;
    }
    if let Some(out) = &args.merge {
        let mut text = String::new();
        for line in summary.lines.values() {
            text.push_str(line);
            text.push('\n');
        }
        super::output::write_atomic(out, &text)?;
    }
    if args.json {
        crate::outln!("{}", serde_json::to_string(&to_json(&summary))?);
        return Ok(EXIT_OK);
    }
    let mode = summary
        .controllers
        .as_deref()
        .map_or_else(String::new, |c| format!(", controllers {c}"));
    crate::outln!(
        "{} points ({} failed{mode})",
        summary.points,
        summary.errors
    );
    for g in &summary.groups {
        crate::outln!();
        crate::outln!(
            "{} / {}: stable {}/{} ({:.1} %)",
            g.controller,
            g.case,
            g.stable,
            g.runs,
            100.0 * g.stable_fraction()
        );
        crate::outln!(
            "  {:<22} {:>6} {:>12} {:>12} {:>12} {:>12}",
            "metric",
            "n",
            "min",
            "median",
            "mean",
            "max"
        );
        for (m, st) in METRICS.iter().zip(&g.metrics) {
            match st {
                Some(s) => crate::outln!(
                    "  {:<22} {:>6} {:>12.6} {:>12.6} {:>12.6} {:>12.6}",
                    m,
                    s.n,
                    s.min,
                    s.median,
                    s.mean,
                    s.max
                ),
                None => crate::outln!("  {m:<22} {:>6} {:>12}", 0, "—"),
            }
        }
    }
    Ok(EXIT_OK)
}

#[cfg(test)]
mod tests {
    use super::super::output::seal;
    use super::*;

    #[test]
    fn stats_median_even_and_odd() {
        let s = Stats::of(&[3.0, 1.0, 2.0]).expect("stats");
        assert_eq!(
            (s.n, s.min, s.median, s.mean, s.max),
            (3, 1.0, 2.0, 2.0, 3.0)
        );
        let s = Stats::of(&[4.0, 1.0, 2.0, 3.0]).expect("stats");
        assert_eq!((s.median, s.mean), (2.5, 2.5));
        assert!(Stats::of(&[]).is_none());
    }

    #[test]
    fn duplicate_index_is_an_error() {
        let line = seal(json!({"index": 0, "params": {}, "stable": true, "runs": []}));
        let e = summarize([("a", 1, line.as_str()), ("b", 1, line.as_str())]).expect_err("twice");
        assert!(e.to_string().contains("index 0 appears twice"), "{e}");
    }

    fn line(index: u64, study: &str) -> String {
        seal(
            json!({"index": index, "points": 4, "study": study, "controllers": "frozen",
            "params": {}, "stable": true, "runs": []}),
        )
    }

    #[test]
    fn an_edited_or_unsealed_line_is_refused_by_line_number() {
        let (a, b) = (line(0, "s"), line(1, "s"));
        for edit in [
            b.replace("\"index\":1", "\"index\":2"),
            b.replace("\"stable\":true", "\"stable\":false"),
            b.replace("\"params\":{}", "\"params\":{\"arm.gain\":3.0}"),
            r#"{"index":1,"points":4,"study":"s","controllers":"frozen","params":{},"stable":true,"runs":[]}"#.to_string(),
        ] {
            let e = summarize([("a", 1, a.as_str()), ("b", 3, edit.as_str())])
                .expect_err("edited");
            assert!(e.to_string().starts_with("b:3: "), "{e}");
            assert!(e.to_string().contains("digest"), "{e}");
        }
    }

    #[test]
    fn missing_points_and_other_studies_are_reported() {
        let (a, b, c) = (line(0, "s"), line(3, "s"), line(1, "s"));
        let s = summarize([
            ("a", 1, a.as_str()),
            ("b", 1, b.as_str()),
            ("c", 1, c.as_str()),
        ])
        .expect("summary");
        assert_eq!((s.total, s.missing.clone()), (4, vec![2]));
        assert_eq!(s.controllers.as_deref(), Some("frozen"));
        let e = check_coverage(&s).expect_err("missing");
        assert!(
            e.to_string()
                .contains("1 of the study's 4 points are missing: 2"),
            "{e}"
        );
        let other = line(2, "t");
        let e = summarize([("a", 1, a.as_str()), ("x", 7, other.as_str())]).expect_err("study");
        assert!(e.to_string().contains("x:7: `study`"), "{e}");
        let outside = line(9, "s");
        assert!(summarize([("a", 1, outside.as_str())]).is_err());
    }
}
