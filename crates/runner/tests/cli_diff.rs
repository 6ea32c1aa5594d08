//! `flexarm diff` on real `run --json` output: a run against itself exits 0; against a run
//! whose baseline settles slower (a longer set-point time constant) exits 1 and names the
//! settling time as regressed; a large enough tolerance accepts it; `--json` is one object.

use std::path::Path;

use serde_json::Value;

use crate::common;

use common::{flexarm, write};

fn scene(tr_s: f64) -> String {
    common::paper_scene(
        "linear",
        40.0,
        3,
        None,
        &format!(
            "[[controller]]\nkind = \"proposed\"\nname = \"proposed\"\n\
             [[controller]]\nkind = \"baseline\"\nname = \"baseline\"\ntr_s = {tr_s:?}\n\
             [[case]]\nname = \"step\"\nkind = \"step\"\n[[expect]]\nstable = true\n"
        ),
    )
}

/// Runs a scene with `--json` and writes its stdout to `name`.
fn run_to(dir: &Path, name: &str, text: &str) -> String {
    let s = write(dir, &format!("{name}.toml"), text);
    let out = dir.join(format!("{name}-out"));
    let o = flexarm(&[
        "run",
        s.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, &o.stdout).expect("write");
    p.to_str().expect("utf-8").to_owned()
}

#[test]
fn a_run_against_itself_passes_and_against_a_slower_one_fails() {
    let dir = tempfile::tempdir().expect("tempdir");
    let a = run_to(dir.path(), "a", &scene(3.3));
    let b = run_to(dir.path(), "b", &scene(6.0));

    let same = flexarm(&["diff", &a, &a]);
    assert_eq!(
        same.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&same.stderr)
    );
    let table = String::from_utf8_lossy(&same.stdout);
    assert!(table.contains("settling_time_s"), "{table}");
    assert!(table.contains("No regression"), "{table}");

    let worse = flexarm(&["diff", &a, &b]);
    assert_eq!(
        worse.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&worse.stderr)
    );
    let table = String::from_utf8_lossy(&worse.stdout);
    let line = table
        .lines()
        .find(|l| l.contains("baseline/step") && l.contains("settling_time_s"))
        .expect("the baseline's settling-time row");
    assert!(line.contains("REGRESSED"), "{line}");

    let json = flexarm(&["diff", &a, &b, "--json"]);
    assert_eq!(json.status.code(), Some(1));
    let text = String::from_utf8(json.stdout).expect("utf-8");
    assert_eq!(text.lines().count(), 1, "one compact object");
    let v: Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(v["regressed"], Value::Bool(true));
    let row = v["metrics"]
        .as_array()
        .expect("metrics[]")
        .iter()
        .find(|r| r["item"] == "baseline/step" && r["metric"] == "settling_time_s")
        .expect("row");
    assert_eq!(row["status"], "regressed");
    assert_eq!(row["direction"], "lower_is_better");
    let (ta, tb) = (row["a"].as_f64().expect("a"), row["b"].as_f64().expect("b"));
    assert!(tb > ta, "the slower set-point settles later: {ta} → {tb}");
    let change = row["change_rel"].as_f64().expect("change");
    assert!((change - (tb - ta) / ta).abs() < 1e-12);

    // The other direction improves the settling time.
    let back: Value =
        serde_json::from_slice(&flexarm(&["diff", &b, &a, "--json"]).stdout).expect("JSON");
    let row_back = back["metrics"]
        .as_array()
        .expect("metrics[]")
        .iter()
        .find(|r| r["item"] == "baseline/step" && r["metric"] == "settling_time_s")
        .expect("row");
    assert_eq!(row_back["status"], "better");

    // A tolerance above every relative worsening accepts the change.
    let changes: Vec<Option<f64>> = v["metrics"]
        .as_array()
        .expect("metrics[]")
        .iter()
        .filter(|r| r["status"] == "regressed")
        .map(|r| r["change_rel"].as_f64())
        .collect();
    if let Some(max) = changes
        .iter()
        .map(|c| c.map(f64::abs))
        .collect::<Option<Vec<f64>>>()
        .and_then(|c| c.into_iter().reduce(f64::max))
    {
        let tolerance = format!("{}", 1.5 * max);
        assert_eq!(
            flexarm(&["diff", &a, &b, "--tolerance", &tolerance])
                .status
                .code(),
            Some(0)
        );
    }
    let bad = flexarm(&["diff", &a, &b, "--tolerance", "-1"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn a_file_that_is_not_run_output_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let junk = write(dir.path(), "junk.json", "{\"points\": 3}\n");
    let p = junk.to_str().expect("utf-8");
    let o = flexarm(&["diff", p, p]);
    assert_eq!(o.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("flexarm run --json"), "{stderr}");
}
