//! `flexarm diff A.json B.json [--tolerance REL] [--json]`: compares the `run --json` output
//! of two runs (JSON Lines, one object per scene; a pretty-printed object or an array of them
//! is read too), e.g. before and after a change: every metric with both values and its
//! relative change, and every expectation that flipped. A regression gate:
//!
//! ```text
//! flexarm run scenes/paper.toml --json > before.json      # on main
//! flexarm run scenes/paper.toml --json > after.json       # on the branch
//! flexarm diff before.json after.json --tolerance 0.02    # exit 1: something got worse
//! ```
//!
//! Directions: every run metric (`settling_time_s`, `overshoot_pct`, `rise_time_s`, `iae`,
//! `disturbance_peak`, `recovery_time_s`, `residual`) is worse when larger; every design
//! margin (`margins.gain`, `margins.phase_deg`, `margins.delay_s`, `margins.vector`) is worse
//! when smaller. A missing value (`null`: a run that never settles, a margin without a
//! crossing) counts as +∞. `stable` is worse from true to false.
//!
//! A metric *regressed* when it moved in its worse direction by more than `REL × |A|` (and by
//! more than 1e-12 absolute, rounding noise); an expectation regressed when it held in A and
//! fails in B; a run or scene of A missing from B regressed. Exit 0: nothing regressed ·
//! 1: something did · 2: error (a file that cannot be read or is not `run --json` output).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use serde_json::{Value, json};

use crate::exit::{EXIT_EXPECTATION_FAILED, EXIT_OK};

/// Flags of `flexarm diff`.
#[derive(Debug, Args)]
pub struct DiffArgs {
    /// The reference run (`flexarm run … --json` output).
    #[arg(value_name = "A.json")]
    pub a: PathBuf,
    /// The run compared with it.
    #[arg(value_name = "B.json")]
    pub b: PathBuf,
    /// Relative tolerance: a metric regressed when it got worse by more than this fraction
    /// of its value in A (settling time, overshoot, rise time, IAE, peak, recovery time and
    /// residual are worse when larger; the margins when smaller).
    #[arg(long, value_name = "REL", default_value_t = 0.01)]
    pub tolerance: f64,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Largest input read (bytes, each of A and B): a `run --json` output is far smaller;
    /// a larger file, or one that is not a regular file, is refused.
    #[arg(long = "max-input-bytes", value_name = "BYTES", default_value_t = DEFAULT_MAX_INPUT_BYTES)]
    pub max_input_bytes: u64,
}

/// Default of `--max-input-bytes` of `diff` and `sweep-summary`: 256 MiB.
pub const DEFAULT_MAX_INPUT_BYTES: u64 = 256 << 20;

/// Which way a metric gets worse.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Larger is worse (times, overshoot, peaks, residuals).
    LowerIsBetter,
    /// Smaller is worse (margins).
    HigherIsBetter,
}

impl Direction {
    fn as_str(self) -> &'static str {
        match self {
            Self::LowerIsBetter => "lower_is_better",
            Self::HigherIsBetter => "higher_is_better",
        }
    }
}

/// The run metrics compared (keys of `runs[]`), all worse when larger.
pub const RUN_METRICS: [&str; 7] = [
    "settling_time_s",
    "overshoot_pct",
    "rise_time_s",
    "iae",
    "disturbance_peak",
    "recovery_time_s",
    "residual",
];

/// The design margins compared (keys of `designs[].margins`), all worse when smaller.
pub const MARGINS: [&str; 4] = ["gain", "phase_deg", "delay_s", "vector"];

/// How a compared value changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Equal (to 1e-12).
    Same,
    /// Moved in its better direction.
    Better,
    /// Moved in its worse direction, within the tolerance.
    Worse,
    /// Moved in its worse direction beyond the tolerance (exit 1).
    Regressed,
}

impl Status {
    fn as_str(self) -> &'static str {
        match self {
            Self::Same => "same",
            Self::Better => "better",
            Self::Worse => "worse",
            Self::Regressed => "REGRESSED",
        }
    }
}

/// One compared metric.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The scene (`scene` of the JSON).
    pub scene: String,
    /// `controller/case` for a run, `controller` for a design.
    pub item: String,
    /// The metric's key (`settling_time_s`, `margins.vector`, `stable`, …).
    pub metric: String,
    /// Value in A (`None`: null).
    pub a: Option<f64>,
    /// Value in B.
    pub b: Option<f64>,
    /// `(b − a)/|a|` when both are finite and `a ≠ 0`.
    pub change_rel: Option<f64>,
    /// Its direction.
    pub direction: Direction,
    /// The verdict.
    pub status: Status,
}

/// One expectation present in A or B.
#[derive(Debug, Clone, PartialEq)]
pub struct ExpectationRow {
    /// The scene.
    pub scene: String,
    /// The expectation's name.
    pub name: String,
    /// Whether it held in A (`None`: absent).
    pub a_ok: Option<bool>,
    /// Whether it holds in B.
    pub b_ok: Option<bool>,
}

impl ExpectationRow {
    /// Held in A, fails (or is gone) in B.
    #[must_use]
    pub fn regressed(&self) -> bool {
        self.a_ok == Some(true) && self.b_ok != Some(true)
    }

    fn status(&self) -> &'static str {
        match (self.a_ok, self.b_ok) {
            (Some(a), Some(b)) if a == b => "same",
            (Some(true), Some(false)) => "FLIPPED to fail",
            (Some(false), Some(true)) => "flipped to ok",
            (Some(_), None) => "only in A",
            _ => "only in B",
        }
    }
}

/// The comparison of two runs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Diff {
    /// Every compared metric.
    pub rows: Vec<Row>,
    /// Every expectation.
    pub expectations: Vec<ExpectationRow>,
    /// Scenes, runs or designs of A that B does not have (a regression), and those only in B.
    pub missing: Vec<String>,
}

impl Diff {
    /// Something regressed: a metric beyond the tolerance, an expectation flipped to fail, or
    /// a scene, run or design of A missing from B.
    #[must_use]
    pub fn regressed(&self) -> bool {
        self.rows.iter().any(|r| r.status == Status::Regressed)
            || self.expectations.iter().any(ExpectationRow::regressed)
            || self.missing.iter().any(|m| m.starts_with("only in A"))
    }
}

/// Reads `run --json` output: JSON Lines, or one JSON object or array, of at most
/// `max_bytes` ([`crate::files::read_capped`]).
///
/// # Errors
/// The file cannot be read, is larger than `max_bytes` or not a regular file, or holds
/// something other than scene objects.
pub fn read_runs(path: &Path, max_bytes: u64) -> Result<Vec<Value>> {
    let text = crate::files::read_capped(path, max_bytes, "diff", Some("--max-input-bytes"))?;
    let values: Vec<Value> = match serde_json::from_str::<Value>(&text) {
        Ok(Value::Array(items)) => items,
        Ok(v) => vec![v],
        Err(_) => text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| {
                serde_json::from_str(l)
                    .with_context(|| format!("{}:{}: not a JSON line", path.display(), i + 1))
            })
            .collect::<Result<_>>()?,
    };
    if values.is_empty() {
        bail!("{}: no run in the file", path.display());
    }
    for (i, v) in values.iter().enumerate() {
        if !(v.get("scene").is_some_and(Value::is_string)
            && v.get("runs").is_some_and(Value::is_array))
        {
            bail!(
                "{}: entry {} is not the output of `flexarm run --json` (no `scene` and `runs[]`)",
                path.display(),
                i + 1
            );
        }
    }
    Ok(values)
}

/// Compares how `a` moved to `b` for a metric of `direction`; `None` counts as +∞.
#[must_use]
pub fn judge(a: Option<f64>, b: Option<f64>, direction: Direction, tolerance: f64) -> Status {
    let inf = |x: Option<f64>| x.filter(|v| v.is_finite()).unwrap_or(f64::INFINITY);
    let (x, y) = (inf(a), inf(b));
    if x == y || (x - y).abs() <= 1e-12 {
        return Status::Same;
    }
    // `worse_by` > 0: how far it moved in the worse direction.
    let worse_by = match direction {
        Direction::LowerIsBetter => y - x,
        Direction::HigherIsBetter => x - y,
    };
    if worse_by < 0.0 {
        return Status::Better;
    }
    let allowed = if x.is_finite() {
        tolerance * x.abs()
    } else {
        0.0
    };
    if worse_by > allowed {
        Status::Regressed
    } else {
        Status::Worse
    }
}

fn change_rel(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a != 0.0 => Some((b - a) / a.abs()),
        (Some(a), Some(b)) if a == b => Some(0.0),
        _ => None,
    }
}

fn name_of(v: &Value, key: &str) -> String {
    v[key].as_str().unwrap_or("?").to_owned()
}

fn find(items: &[Value], pred: impl Fn(&Value) -> bool) -> Option<&Value> {
    items.iter().find(|v| pred(v))
}

fn array(v: &Value, key: &str) -> Vec<Value> {
    v[key].as_array().cloned().unwrap_or_default()
}

/// Pairs the scenes of A and B by their `scene` path; when that pairs none and each side has
/// one, the two are paired (the same scene run from another folder).
fn pair_scenes<'a>(a: &'a [Value], b: &'a [Value]) -> Vec<(Option<&'a Value>, Option<&'a Value>)> {
    if a.len() == 1 && b.len() == 1 {
        return vec![(Some(&a[0]), Some(&b[0]))];
    }
    let mut out: Vec<(Option<&Value>, Option<&Value>)> = a
        .iter()
        .map(|sa| (Some(sa), find(b, |sb| sb["scene"] == sa["scene"])))
        .collect();
    for sb in b {
        if !a.iter().any(|sa| sa["scene"] == sb["scene"]) {
            out.push((None, Some(sb)));
        }
    }
    out
}

/// Compares two runs.
#[must_use]
pub fn diff(a: &[Value], b: &[Value], tolerance: f64) -> Diff {
    let mut d = Diff::default();
    for pair in pair_scenes(a, b) {
        let (sa, sb) = match pair {
            (Some(sa), Some(sb)) => (sa, sb),
            (Some(sa), None) => {
                d.missing
                    .push(format!("only in A: scene {}", name_of(sa, "scene")));
                continue;
            }
            (None, Some(sb)) => {
                d.missing
                    .push(format!("only in B: scene {}", name_of(sb, "scene")));
                continue;
            }
            (None, None) => continue,
        };
        let scene = name_of(sb, "scene");
        compare_runs(&mut d, &scene, sa, sb, tolerance);
        compare_designs(&mut d, &scene, sa, sb, tolerance);
        compare_expectations(&mut d, &scene, sa, sb);
    }
    d
}

fn compare_runs(d: &mut Diff, scene: &str, sa: &Value, sb: &Value, tolerance: f64) {
    let (ra, rb) = (array(sa, "runs"), array(sb, "runs"));
    let id = |r: &Value| format!("{}/{}", name_of(r, "controller"), name_of(r, "case"));
    for run_a in &ra {
        let item = id(run_a);
        let Some(run_b) = find(&rb, |r| id(r) == item) else {
            d.missing.push(format!("only in A: run {item} of {scene}"));
            continue;
        };
        let (st_a, st_b) = (run_a["stable"].as_bool(), run_b["stable"].as_bool());
        let bit = |s: Option<bool>| s.map(|s| if s { 1.0 } else { 0.0 });
        d.rows.push(Row {
            scene: scene.to_owned(),
            item: item.clone(),
            metric: "stable".into(),
            a: bit(st_a),
            b: bit(st_b),
            change_rel: None,
            direction: Direction::HigherIsBetter,
            status: match (st_a, st_b) {
                (Some(x), Some(y)) if x == y => Status::Same,
                (Some(true), _) => Status::Regressed,
                _ => Status::Better,
            },
        });
        for metric in RUN_METRICS {
            let (a, b) = (run_a[metric].as_f64(), run_b[metric].as_f64());
            d.rows.push(Row {
                scene: scene.to_owned(),
                item: item.clone(),
                metric: metric.into(),
                a,
                b,
                change_rel: change_rel(a, b),
                direction: Direction::LowerIsBetter,
                status: judge(a, b, Direction::LowerIsBetter, tolerance),
            });
        }
    }
    for run_b in &rb {
        if find(&ra, |r| id(r) == id(run_b)).is_none() {
            d.missing
                .push(format!("only in B: run {} of {scene}", id(run_b)));
        }
    }
}

fn compare_designs(d: &mut Diff, scene: &str, sa: &Value, sb: &Value, tolerance: f64) {
    let (da, db) = (array(sa, "designs"), array(sb, "designs"));
    for des_a in &da {
        let item = name_of(des_a, "name");
        let Some(des_b) = find(&db, |x| name_of(x, "name") == item) else {
            d.missing
                .push(format!("only in A: design {item} of {scene}"));
            continue;
        };
        for m in MARGINS {
            let (a, b) = (des_a["margins"][m].as_f64(), des_b["margins"][m].as_f64());
            d.rows.push(Row {
                scene: scene.to_owned(),
                item: item.clone(),
                metric: format!("margins.{m}"),
                a,
                b,
                change_rel: change_rel(a, b),
                direction: Direction::HigherIsBetter,
                status: judge(a, b, Direction::HigherIsBetter, tolerance),
            });
        }
    }
}

fn compare_expectations(d: &mut Diff, scene: &str, sa: &Value, sb: &Value) {
    let (ea, eb) = (array(sa, "expectations"), array(sb, "expectations"));
    let ok_of = |list: &[Value], name: &str| {
        find(list, |e| name_of(e, "name") == name).and_then(|e| e["ok"].as_bool())
    };
    let mut names: Vec<String> = ea.iter().map(|e| name_of(e, "name")).collect();
    for e in &eb {
        let n = name_of(e, "name");
        if !names.contains(&n) {
            names.push(n);
        }
    }
    for name in names {
        d.expectations.push(ExpectationRow {
            scene: scene.to_owned(),
            a_ok: ok_of(&ea, &name),
            b_ok: ok_of(&eb, &name),
            name,
        });
    }
}

/// The JSON of a diff (`flexarm diff --json`).
#[must_use]
pub fn to_json(d: &Diff, tolerance: f64) -> Value {
    let num = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or(Value::Null, |v| json!(v))
    };
    json!({
        "tolerance": tolerance,
        "regressed": d.regressed(),
        "metrics": d.rows.iter().map(|r| json!({
            "scene": r.scene,
            "item": r.item,
            "metric": r.metric,
            "a": num(r.a),
            "b": num(r.b),
            "change_rel": num(r.change_rel),
            "direction": r.direction.as_str(),
            "status": r.status.as_str().to_lowercase(),
        })).collect::<Vec<_>>(),
        "expectations": d.expectations.iter().map(|e| json!({
            "scene": e.scene,
            "name": e.name,
            "a_ok": e.a_ok,
            "b_ok": e.b_ok,
            "flipped": matches!((e.a_ok, e.b_ok), (Some(a), Some(b)) if a != b),
            "regressed": e.regressed(),
        })).collect::<Vec<_>>(),
        "missing": d.missing,
    })
}

fn cell(x: Option<f64>) -> String {
    match x {
        Some(v) if v.is_finite() => format!("{v:.6}"),
        _ => "—".into(),
    }
}

fn print_table(d: &Diff, tolerance: f64) {
    let mut scene = "";
    for r in &d.rows {
        if r.scene != scene {
            scene = &r.scene;
            crate::outln!("Scene {scene}");
            crate::outln!(
                "  {:<32} {:<26} {:>14} {:>14} {:>10}  status",
                "run / design",
                "metric",
                "A",
                "B",
                "change"
            );
        }
        crate::outln!(
            "  {:<32} {:<26} {:>14} {:>14} {:>10}  {}",
            r.item,
            r.metric,
            cell(r.a),
            cell(r.b),
            r.change_rel
                .map_or_else(|| "—".into(), |c| format!("{:+.2} %", 100.0 * c)),
            r.status.as_str()
        );
    }
    let flips: Vec<&ExpectationRow> = d.expectations.iter().filter(|e| e.a_ok != e.b_ok).collect();
    crate::outln!();
    if flips.is_empty() {
        crate::outln!(
            "Expectations: none flipped ({} compared)",
            d.expectations.len()
        );
    } else {
        crate::outln!("Expectations that flipped");
        for e in flips {
            crate::outln!("  {:<16} {}  ({})", e.status(), e.name, e.scene);
        }
    }
    for m in &d.missing {
        crate::outln!("{m}");
    }
    let regressed = d
        .rows
        .iter()
        .filter(|r| r.status == Status::Regressed)
        .count()
        + d.expectations.iter().filter(|e| e.regressed()).count()
        + d.missing
            .iter()
            .filter(|m| m.starts_with("only in A"))
            .count();
    crate::outln!();
    if regressed == 0 {
        crate::outln!("No regression (tolerance {tolerance}).");
    } else {
        crate::outln!("{regressed} regression(s) beyond the tolerance {tolerance}.");
    }
}

/// Runs `flexarm diff`.
///
/// # Errors
/// A file that cannot be read or is not `run --json` output, or a negative tolerance.
pub fn run(args: &DiffArgs) -> Result<u8> {
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        bail!(
            "--tolerance is {}; must be a finite fraction ≥ 0 (e.g. 0.02 for 2 %)",
            args.tolerance
        );
    }
    let a = read_runs(&args.a, args.max_input_bytes)?;
    let b = read_runs(&args.b, args.max_input_bytes)?;
    let d = diff(&a, &b, args.tolerance);
    if args.json {
        crate::outln!("{}", serde_json::to_string(&to_json(&d, args.tolerance))?);
    } else {
        print_table(&d, args.tolerance);
    }
    Ok(if d.regressed() {
        EXIT_EXPECTATION_FAILED
    } else {
        EXIT_OK
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(settle: Option<f64>, vm: f64, ok: bool) -> Value {
        json!({
            "scene": "s.toml",
            "runs": [{"controller": "p", "case": "step", "stable": true,
                      "settling_time_s": settle, "overshoot_pct": 1.0, "rise_time_s": 1.0,
                      "iae": 2.0, "disturbance_peak": null, "recovery_time_s": null,
                      "residual": 1e-6}],
            "designs": [{"name": "p", "margins": {"gain": 3.0, "phase_deg": 47.0,
                         "delay_s": 0.27, "vector": vm}}],
            "expectations": [{"name": "p/step: settling_time_s ≤ 7.7", "ok": ok}],
        })
    }

    #[test]
    fn directions_and_tolerance() {
        use Direction::{HigherIsBetter as Hi, LowerIsBetter as Lo};
        assert_eq!(judge(Some(7.0), Some(7.0), Lo, 0.0), Status::Same);
        assert_eq!(judge(Some(7.0), Some(7.05), Lo, 0.01), Status::Worse);
        assert_eq!(judge(Some(7.0), Some(7.2), Lo, 0.01), Status::Regressed);
        assert_eq!(judge(Some(7.0), Some(6.0), Lo, 0.0), Status::Better);
        assert_eq!(
            judge(Some(7.0), None, Lo, 0.5),
            Status::Regressed,
            "never settles"
        );
        assert_eq!(judge(None, Some(7.0), Lo, 0.0), Status::Better);
        assert_eq!(judge(None, None, Lo, 0.0), Status::Same);
        assert_eq!(judge(Some(0.6), Some(0.5), Hi, 0.1), Status::Regressed);
        assert_eq!(judge(Some(0.6), Some(0.7), Hi, 0.0), Status::Better);
        assert_eq!(
            judge(Some(3.0), None, Hi, 0.0),
            Status::Better,
            "no crossing: ∞"
        );
        assert_eq!(
            judge(Some(0.0), Some(1e-13), Lo, 0.0),
            Status::Same,
            "rounding"
        );
    }

    #[test]
    fn a_run_against_itself_has_no_regression_and_a_slower_one_has() {
        let a = [scene(Some(7.1), 0.62, true)];
        let same = diff(&a, &a, 0.0);
        assert!(!same.regressed());
        assert!(same.rows.iter().all(|r| r.status == Status::Same));

        let b = [scene(Some(7.9), 0.62, false)];
        let d = diff(&a, &b, 0.05);
        assert!(d.regressed());
        let settle = d
            .rows
            .iter()
            .find(|r| r.metric == "settling_time_s")
            .expect("row");
        assert_eq!(settle.status, Status::Regressed);
        assert!((settle.change_rel.expect("change") - 0.8 / 7.1).abs() < 1e-12);
        assert!(d.expectations[0].regressed(), "the expectation flipped");
        let v = to_json(&d, 0.05);
        assert_eq!(v["regressed"], json!(true));
        assert_eq!(v["expectations"][0]["flipped"], json!(true));

        // Within the tolerance: reported as worse, not a regression.
        let c = [scene(Some(7.2), 0.62, true)];
        let d = diff(&a, &c, 0.05);
        assert!(!d.regressed());
        // A smaller vector margin is worse.
        let m = [scene(Some(7.1), 0.5, true)];
        assert!(diff(&a, &m, 0.05).regressed());
    }

    #[test]
    fn a_run_missing_from_b_is_a_regression() {
        let a = [scene(Some(7.1), 0.62, true)];
        let mut b = scene(Some(7.1), 0.62, true);
        b["runs"] = json!([]);
        let d = diff(&a, &[b], 0.0);
        assert!(d.regressed());
        assert!(
            d.missing[0].starts_with("only in A: run p/step"),
            "{:?}",
            d.missing
        );
    }
}
