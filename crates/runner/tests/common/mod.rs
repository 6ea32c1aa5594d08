//! Helpers shared by the runner's integration tests: run the real `flexarm` binary, read the
//! JSON it prints, write scene files, and check that an SVG is a well-formed document.

// `cli_live` (its own test binary) uses a subset of these helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// Runs the `flexarm` binary built for these tests with `args`.
pub fn flexarm(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_flexarm"))
        .args(args)
        .output()
        .expect("the flexarm binary runs")
}

/// Runs `flexarm args`, asserts exit 0 and returns the one JSON object it printed.
pub fn success_json(args: &[&str]) -> Value {
    let out = flexarm(args);
    assert!(
        out.status.success(),
        "{args:?}: exit {:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("one JSON object on stdout")
}

/// The number at the dotted `path` of `v` (panics naming the path if it is not a number).
pub fn num(v: &Value, path: &str) -> f64 {
    path.split('.')
        .fold(v, |v, k| &v[k])
        .as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number in {v}"))
}

/// Every shipped scene `scenes/*.toml`, sorted.
pub fn shipped_scenes() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("scenes/")
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// Writes `text` to `dir/name` and returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write scene");
    p
}

/// Asserts that the SVG document `name` is well formed ([`flexarm_report::plot::well_formed`]).
pub fn assert_well_formed_svg(name: &str, svg: &str) {
    if let Err(e) = flexarm_report::plot::well_formed(svg) {
        panic!("{name}: {e}");
    }
}

/// The one test scene of the runner's tests: the paper's arm (K = 20, modes 115/125 rad/s,
/// motor 95 rad/s, delays 0.1 + 0.1 s) at dt = 1 ms on `backend`, for `duration_s`, seeded
/// with `seed`; with `ident_lines`, an identification experiment of that many lines over
/// [0.5, 400] rad/s (3 periods, 0.05 N·m, one mode, seed 7). `rest` holds the controllers,
/// cases and expectations.
pub fn paper_scene(
    backend: &str,
    duration_s: f64,
    seed: u64,
    ident_lines: Option<u32>,
    rest: &str,
) -> String {
    let ident = ident_lines.map_or_else(String::new, |lines| {
        format!(
            "[identification]\nmode = \"experiment\"\nband_rad_s = [0.5, 400.0]\nlines = {lines}\n\
             periods = 3\namplitude_nm = 0.05\nmodes = 1\nseed = 7\n"
        )
    });
    format!(
        "description = \"flexarm test scene\"\n[sim]\ndt_s = 0.001\nduration_s = {duration_s:?}\n\
         seed = {seed}\nbackend = \"{backend}\"\n[arm]\ngain = 20.0\nantiresonance_rad_s = 115.0\n\
         resonance_rad_s = 125.0\nresonance_damping = 0.06\n[motor]\nfreq_rad_s = 95.0\n\
         damping = 0.15\n[delay]\ninput_s = 0.1\noutput_s = 0.1\n{ident}{rest}"
    )
}

/// `[[controller]]` tables of a proposed and a baseline controller, both `model = MODEL`.
pub fn both_controllers(model: &str) -> String {
    format!(
        "[[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"{model}\"\n\
         [[controller]]\nkind = \"baseline\"\nname = \"baseline\"\nmodel = \"{model}\"\n"
    )
}

/// `flexarm design` with the paper's design (K̂ = 20, T̂d = 0.2 s, a = 1, e = 2, f = 2,
/// ωd = 1.5 rad/s), followed by `extra` flags.
pub fn paper_design_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "design",
        "--gain",
        "20",
        "--delay",
        "0.2",
        "--a",
        "1",
        "--e",
        "2",
        "--f",
        "2",
        "--disturbance-frequency",
        "1.5",
    ];
    args.extend_from_slice(extra);
    args
}

/// The `double` fields of a flat protobuf record (`flexarm.LoopSignals.*`,
/// `flexarm.IdentificationSample`: fields 1, 2, … each a varint tag and 8 little-endian bytes),
/// in field order; `None` if the bytes are not such a record.
#[allow(dead_code)]
pub fn protobuf_doubles(data: &[u8]) -> Option<Vec<f64>> {
    let mut values = Vec::new();
    let mut rest = data;
    while !rest.is_empty() {
        let tag = varint(&mut rest)?;
        // Field numbers 1, 2, … in order, each a `double` (wire type 1).
        if tag != (((values.len() as u64) + 1) << 3) | 1 || rest.len() < 8 {
            return None;
        }
        let (bytes, tail) = rest.split_at(8);
        values.push(f64::from_le_bytes(bytes.try_into().ok()?));
        rest = tail;
    }
    Some(values)
}

/// Reads one protobuf varint from the front of `data`.
fn varint(data: &mut &[u8]) -> Option<u64> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let (&byte, rest) = data.split_first()?;
        *data = rest;
        value |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Some(value);
        }
    }
    None
}

/// The protobuf `foxglove.FrameTransforms` bytes of a JSON FrameTransforms message (the
/// same frames, numbers and time), encoded by the library's protobuf encoder.
#[allow(dead_code)]
pub fn protobuf_of_json_poses(v: &serde_json::Value) -> Vec<u8> {
    let transforms = v["transforms"].as_array().expect("transforms");
    let num = |x: &serde_json::Value| x.as_f64().expect("number");
    let time_ns = transforms.first().map_or(0, |t| {
        t["timestamp"]["sec"].as_u64().expect("sec") * 1_000_000_000
            + t["timestamp"]["nsec"].as_u64().expect("nsec")
    });
    let poses: Vec<_> = transforms
        .iter()
        .map(|t| {
            let (p, q) = (&t["translation"], &t["rotation"]);
            (
                t["parent_frame_id"].as_str().expect("parent"),
                t["child_frame_id"].as_str().expect("child"),
                [num(&p["x"]), num(&p["y"]), num(&p["z"])],
                [num(&q["x"]), num(&q["y"]), num(&q["z"]), num(&q["w"])],
            )
        })
        .collect();
    let mut out = Vec::new();
    flexarm_log::frame_transforms_protobuf_into(&mut out, time_ns, &poses);
    out
}
