//! Fine bar chains with the proposed controller (issue 26, item 4): a steel strip cut into 16
//! and 32 bars, with a tip mass and a hub radius, has over-damped top modes far above the
//! Nyquist frequency; the analysed loop leaves them out with a note, so `check`, `identify`
//! and `run --backend linear` exit 0 and print it (and `run --json` writes it with its
//! small-gain certificate). A scene whose analysed dynamics stay out of range is still
//! refused with the admissibility message: the same beam sampled 1000 times faster (its modes
//! then below Nyquist), and a lightly damped mode just above Nyquist that changes the loop
//! below it.

use serde_json::Value;

use crate::common;

use common::{flexarm, write};

/// A 0.8 m × 25 mm × 3 mm steel strip (EI = 11.25 N·m², ρA = 0.58875 kg/m) on a 0.05 kg·m²
/// hub at 20 mm, 50 g tip mass with 1e-5 kg·m², in `segments` bars; the paper's drive pair and
/// delays; the proposed controller on `model`.
fn steel_strip(segments: usize, dt_s: f64, model: &str, identification: &str) -> String {
    format!(
        "description = \"steel strip, {segments} bars\"\n\
         [sim]\ndt_s = {dt_s}\nsubsteps = 4\nduration_s = 4.0\nseed = 3\nbackend = \"linear\"\n\
         [arm.beam]\nlength_m = 0.8\nflexural_rigidity_nm2 = 11.25\n\
         mass_per_length_kg_m = 0.58875\nsegments = {segments}\ntip_mass_kg = 0.05\n\
         tip_inertia_kg_m2 = 1e-5\nhub_inertia_kg_m2 = 0.05\nhub_radius_m = 0.02\n\
         damping_ratio = 0.02\n\
         [motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n\
         [delay]\ninput_s = 0.1\noutput_s = 0.1\n\
         {identification}\
         [[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"{model}\"\n\
         [[case]]\nname = \"step\"\nkind = \"step\"\namplitude = 1.0\n"
    )
}

const IDENTIFICATION: &str = "[identification]\nmode = \"experiment\"\nband_rad_s = [0.5, 300.0]\n\
     lines = 120\nperiods = 3\namplitude_nm = 0.05\nmodes = 2\nseed = 7\n";

fn text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn assert_noted(what: &str, o: &std::process::Output) {
    let t = text(o);
    assert_eq!(o.status.code(), Some(0), "{what}: {t}");
    assert!(
        t.contains("note:")
            && t.contains("above the Nyquist frequency π/dt = 3141.6 rad/s")
            && t.contains("omitted from the analysed loop"),
        "{what}: {t}"
    );
}

#[test]
fn sixteen_and_thirty_two_bar_beams_pass_check_and_run_with_the_proposed_controller() {
    let dir = tempfile::tempdir().expect("tempdir");
    for n in [16usize, 32] {
        let p = write(
            dir.path(),
            &format!("steel{n}.toml"),
            &steel_strip(n, 0.001, "nominal", ""),
        );
        let p = p.to_str().expect("utf-8");
        assert_noted(&format!("check, {n} bars"), &flexarm(&["check", p]));
        let out = dir.path().join("out").to_string_lossy().into_owned();
        let run = flexarm(&["run", p, "--backend", "linear", "--out", &out]);
        assert_noted(&format!("run, {n} bars"), &run);
        assert!(
            text(&run).contains("hold for the full plant by small gain"),
            "{}",
            text(&run)
        );
        let json = flexarm(&["run", p, "--backend", "linear", "--out", &out, "--json"]);
        assert_eq!(json.status.code(), Some(0), "{}", text(&json));
        let v: Value = serde_json::from_slice(&json.stdout).expect("JSON");
        let d = &v["designs"][0];
        assert_eq!(d["stable"], Value::Bool(true), "{d}");
        let o = &d["analysis_omitted_modes"];
        let certificate = o["certificate"].as_f64().expect("certificate");
        assert!(certificate < 1.0, "{o}");
        let modes = o["modes"].as_array().expect("omitted modes");
        let nominal = v["identification"]["nominal"]["modes"]
            .as_array()
            .expect("nominal modes");
        assert!(!modes.is_empty(), "{o}");
        // The omitted modes are a tail of the nominal model, every one above Nyquist.
        let first = modes[0].as_u64().expect("index") as usize;
        assert_eq!(modes.len(), nominal.len() - first, "{o}");
        let nyquist = std::f64::consts::PI / 1e-3;
        for m in &nominal[first..] {
            assert!(m["antiresonance_rad_s"].as_f64().expect("ω̃") >= nyquist);
        }
        assert!(o["max_magnitude_effect"].as_f64().expect("effect") <= 1e-2);
        assert!(o["note"].as_str().expect("note").contains("small gain"));
        assert_eq!(v["runs"][0]["stable"], Value::Bool(true), "{}", v["runs"]);
    }
}

#[test]
fn a_thirty_two_bar_beam_passes_identify_with_the_proposed_controller() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(
        dir.path(),
        "steel32_id.toml",
        &steel_strip(32, 0.001, "identified", IDENTIFICATION),
    );
    let p = p.to_str().expect("utf-8");
    assert_noted("check", &flexarm(&["check", p]));
    assert_noted(
        "identify",
        &flexarm(&["identify", p, "--backend", "linear"]),
    );
    let o = flexarm(&["identify", p, "--backend", "linear", "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let notes = v["notes"].as_array().expect("notes");
    assert!(
        notes.len() == 1
            && notes[0]
                .as_str()
                .is_some_and(|n| n.contains("above the Nyquist frequency")),
        "{notes:?}"
    );
}

#[test]
fn analysed_dynamics_out_of_range_are_still_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    // Sampled every 1 µs, the 32-bar beam's top modes lie below Nyquist (3.1e6 rad/s): the
    // loop resolves them, and their 5e5 rad/s times 0.2 s is refused as before.
    let p = write(
        dir.path(),
        "fast.toml",
        &steel_strip(32, 1e-6, "nominal", "").replace("duration_s = 4.0", "duration_s = 0.5"),
    );
    let o = flexarm(&["check", p.to_str().expect("utf-8")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("`max_freq_rad_s * max_delay_s`")
            && t.contains("must be <= 3e4")
            && t.contains("outside the range the exact-delay analysis resolves")
            && !t.contains("note:"),
        "{t}"
    );
    // A lightly damped mode just above Nyquist (ω̃ = 4000, ω = 4100 rad/s) changes |P| below
    // it by ≈ 7 %: not omitted, and 4100 rad/s × 10 s is refused.
    let p = write(
        dir.path(),
        "felt.toml",
        "[sim]\ndt_s = 0.001\nsubsteps = 4\nduration_s = 30.0\nseed = 1\nbackend = \"linear\"\n\
         [arm]\ngain = 20.0\n\
         [[arm.mode]]\nantiresonance_rad_s = 115.0\nantiresonance_damping = 0.05\n\
         resonance_rad_s = 125.0\nresonance_damping = 0.06\n\
         [[arm.mode]]\nantiresonance_rad_s = 4000.0\nantiresonance_damping = 0.01\n\
         resonance_rad_s = 4100.0\nresonance_damping = 0.01\n\
         [motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n\
         [delay]\ninput_s = 5.0\noutput_s = 5.0\n\
         [[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"nominal\"\n\
         [[case]]\nname = \"step\"\nkind = \"step\"\n",
    );
    let o = flexarm(&["check", p.to_str().expect("utf-8")]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("`max_freq_rad_s * max_delay_s`") && t.contains("must be <= 3e4"),
        "{t}"
    );
}
