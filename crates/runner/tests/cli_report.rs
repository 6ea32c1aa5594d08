//! `flexarm report` as a real binary on a short linear-backend scene in a temporary folder:
//! every figure is a well-formed SVG with non-empty path data and its axis labels, the
//! index.html references every SVG (and every referenced file exists), report.json holds the
//! metrics and the robustness verdicts, and a bad scene exits 2 without writing a report.

use std::collections::BTreeSet;

use serde_json::Value;

use crate::common;

use common::{assert_well_formed_svg, flexarm, write};

/// Two controllers, a step and a sinusoidal disturbance, and an identification experiment.
fn scene() -> String {
    common::paper_scene(
        "rapier",
        15.0,
        3,
        Some(40),
        &format!(
            "{}[[case]]\nname = \"step\"\nkind = \"step\"\n[[case]]\nname = \"sine\"\n\
             kind = \"sine_disturbance\"\namplitude = 1.0\nfreq_rad_s = 1.5\n[[expect]]\nstable = true\n",
            common::both_controllers("identified")
        ),
    )
}

/// Values of `attr="…"` on `<tag …>` elements.
fn attrs<'a>(svg: &'a str, tag: &str, attr: &str) -> Vec<&'a str> {
    let open = format!("<{tag} ");
    let key = format!(" {attr}=\"");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find(&open) {
        let end = rest[i..].find('>').map_or(rest.len(), |e| i + e);
        let el = &rest[i..end];
        if let Some(k) = el.find(&key) {
            let v = &el[k + key.len()..];
            out.push(&v[..v.find('"').unwrap_or(v.len())]);
        }
        rest = &rest[end..];
    }
    out
}

/// The text content of every `<text>` element.
fn texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text") {
        let Some(gt) = rest[i..].find('>') else { break };
        let body = &rest[i + gt + 1..];
        let Some(end) = body.find("</text>") else {
            break;
        };
        out.push(body[..end].replace("&amp;", "&"));
        rest = &body[end..];
    }
    out
}

/// Path data with at least one drawing command and two numbers.
fn drawn(d: &str) -> bool {
    d.contains('M')
        && d.split(|c: char| !c.is_ascii_digit())
            .filter(|s| !s.is_empty())
            .count()
            >= 4
}

/// Axis labels each figure must carry (a prefix of the file name → labels).
const LABELS: [(&str, &[&str]); 10] = [
    ("case-", &["time t (s)"]),
    ("bode-magnitude", &["frequency ω (rad/s)", "|G(jω)| (dB)"]),
    ("bode-phase", &["frequency ω (rad/s)", "∠G(jω) (°)"]),
    ("nyquist", &["Re G(jω)", "Im G(jω)", "critical point −1"]),
    (
        "vm-map",
        &["plant gain K (rad/s² per N·m)", "plant delay Td (s)"],
    ),
    ("uncertainty", &["frequency ω (rad/s)", "magnitude (1)"]),
    ("mismatch", &["frequency ω (rad/s)", "magnitude (1)"]),
    (
        "ident-magnitude",
        &["frequency ω (rad/s)", "|P(jω)| (dB, rad/s per N·m)"],
    ),
    ("ident-phase", &["frequency ω (rad/s)", "∠P(jω) + ω·Td (°)"]),
    (
        "case-1-y",
        &[
            "motor rate y (rad/s)",
            "reference r",
            "proposed",
            "baseline",
        ],
    ),
];

#[test]
fn report_writes_parseable_figures_an_index_and_the_metrics() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = write(dir.path(), "scene.toml", &scene());
    let out = dir.path().join("report");
    let o = flexarm(&[
        "report",
        scene.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
        "--backend",
        "linear",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );

    let svgs: BTreeSet<String> = std::fs::read_dir(&out)
        .expect("report folder")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    for expected in [
        "case-1-y.svg",
        "case-1-u.svg",
        "case-2-y.svg",
        "case-2-u.svg",
        "bode-magnitude.svg",
        "bode-phase.svg",
        "nyquist.svg",
        "vm-map.svg",
        "uncertainty.svg",
        "mismatch.svg",
        "ident-magnitude.svg",
        "ident-phase.svg",
    ] {
        assert!(svgs.contains(expected), "missing {expected} in {svgs:?}");
    }
    for name in &svgs {
        let svg = std::fs::read_to_string(out.join(name)).expect("read svg");
        assert_well_formed_svg(name, &svg);
        let paths = attrs(&svg, "path", "d");
        let polylines = attrs(&svg, "polyline", "points");
        assert!(
            paths.iter().chain(&polylines).filter(|d| drawn(d)).count() >= 1,
            "{name}: no drawn path"
        );
        let t = texts(&svg);
        assert!(!t.is_empty(), "{name}: no text");
        for (prefix, labels) in LABELS {
            if name.starts_with(prefix) {
                for l in labels {
                    assert!(
                        t.iter().any(|x| x.contains(l)),
                        "{name}: label `{l}` missing in {t:?}"
                    );
                }
            }
        }
        assert!(!svg.contains("NaN"), "{name}: non-finite coordinates");
    }
    // Every controller's curve is on the case plots (two controllers, reference, axes).
    let y = std::fs::read_to_string(out.join("case-1-y.svg")).expect("read");
    assert!(attrs(&y, "path", "d").iter().filter(|d| drawn(d)).count() >= 3);

    let html = std::fs::read_to_string(out.join("index.html")).expect("index.html");
    let referenced: BTreeSet<String> = attrs(&html, "img", "src")
        .into_iter()
        .map(str::to_string)
        .collect();
    assert_eq!(referenced, svgs, "index.html must show every SVG exactly");
    for r in &referenced {
        assert!(out.join(r).is_file(), "{r} referenced but missing");
    }
    assert_eq!(
        html.matches("<figcaption>").count(),
        svgs.len(),
        "one caption per figure"
    );

    let json: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).expect("json"))
            .expect("report.json parses");
    assert_eq!(json["backend"], "linear");
    assert_eq!(json["designs"].as_array().map(Vec::len), Some(2));
    assert_eq!(json["runs"].as_array().map(Vec::len), Some(4));
    let step = json["runs"]
        .as_array()
        .and_then(|r| {
            r.iter()
                .find(|r| r["controller"] == "proposed" && r["case"] == "step")
        })
        .expect("proposed step run");
    let settle = step["settling_time_s"].as_f64().expect("settling time");
    // The paper's 7.19 s on the linear plant (±0.15 s), here on the rapier arm from the
    // identified model.
    assert!((settle - 7.19).abs() < 0.15, "settling {settle} s");
    assert_eq!(json["figures"].as_array().map(Vec::len), Some(svgs.len()));
    // Every ±20 % perturbation passes test (23); the Fig. 12 mismatch passes for the proposed
    // controller. The study runs on the scene's own R0 (ζ̃1 = ζ1·ω̃1/ω1 = 0.055 for this arm,
    // not the paper's 0.22), where the baseline's verdict differs from the paper's Fig. 12:
    // each verdict must just be its margin's (min ratio > 1).
    let u = &json["robustness"]["uncertainty"];
    assert_eq!(u["perturbations"], u["passed"]);
    assert_eq!(u["perturbations"].as_u64(), Some(16));
    let mismatch = u["mismatch"].as_array().expect("mismatch cases");
    assert_eq!(mismatch.len(), 2);
    assert!(
        mismatch
            .iter()
            .any(|m| m["controller"] == "proposed" && m["passed"] == true)
    );
    for m in mismatch {
        let ratio = m["min_ratio"].as_f64().expect("min ratio");
        assert_eq!(m["passed"] == true, ratio > 1.0, "{m}");
    }
    // The VM of the map at the nominal point is the design's VM.
    let vm = json["robustness"]["vm_map"]["nominal_vm"]
        .as_f64()
        .expect("nominal vm");
    let design_vm = json["designs"][0]["margins"]["vector"]
        .as_f64()
        .expect("design vm");
    assert!(vm > 0.3 && vm < 1.0, "vm {vm}");
    // The study runs on the very controller and nominal model of the run.
    assert!(
        (vm - design_vm).abs() < 1e-9,
        "report VM {vm} vs the run's design VM {design_vm}"
    );
    assert_eq!(json["robustness"]["vm_map"]["boundary_disagreements"], 0);
}

#[test]
fn bad_scene_exits_2_and_writes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene = write(
        dir.path(),
        "bad.toml",
        &scene().replace("dt_s = 0.001", "dt_s = -1.0"),
    );
    let out = dir.path().join("report");
    let o = flexarm(&[
        "report",
        scene.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("dt_s"), "stderr: {err}");
    assert!(!out.exists(), "no report for a bad scene");

    let missing = dir.path().join("missing.toml");
    let o = flexarm(&[
        "report",
        missing.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}

/// The report's robustness figures study the very controller that ran: on the four-segment
/// arm (identified model, higher modes unmodelled) the report's VM equals the VM that
/// `run --json` prints for that design, to 1e-9.
#[test]
fn four_segment_report_shows_the_vm_of_the_design_that_ran() {
    let dir = tempfile::tempdir().expect("tempdir");
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/four_segments.toml");
    let s = scene.to_str().expect("utf-8");
    let out = dir.path().join("report");
    let o = flexarm(&[
        "report",
        s,
        "--out",
        out.to_str().expect("utf-8"),
        "--backend",
        "linear",
    ]);
    assert!(
        o.status.code().is_some_and(|c| c <= 1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json")).expect("report.json"),
    )
    .expect("json");
    let logs = dir.path().join("logs");
    let run = common::success_json(&[
        "run",
        s,
        "--backend",
        "linear",
        "--json",
        "--out",
        logs.to_str().expect("utf-8"),
    ]);
    let name = report["robustness"]["controller"]
        .as_str()
        .expect("studied controller");
    let design = run["designs"]
        .as_array()
        .expect("designs")
        .iter()
        .find(|d| d["name"] == name)
        .expect("the studied design ran");
    let (a, b) = (
        common::num(&report, "robustness.vm_map.nominal_vm"),
        common::num(design, "margins.vector"),
    );
    assert!((a - b).abs() < 1e-9, "report VM {a} vs run VM {b}");
}
