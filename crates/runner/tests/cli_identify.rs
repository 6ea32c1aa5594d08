//! `flexarm identify` as a real binary: on the linear twin without noise the fit recovers the
//! nominal model (relative errors below 1e-3), the JSON has `nominal`, `identified` and
//! `relative_error` of the same shape, and per parameter the simulated plant's value, σ and
//! err/σ; the measurement's SNR follows the sensor noise; a scene without an experiment exits 2; the transfer-function form refuses
//! `--backend rapier` with the located field.

use serde_json::Value;

mod common;

use common::flexarm;

fn scene() -> String {
    common::paper_scene(
        "linear",
        10.0,
        1,
        Some(80),
        "[[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"identified\"\n\
         [[case]]\nname = \"step\"\nkind = \"step\"\n",
    )
}

#[test]
fn identify_json_recovers_the_nominal_model() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("id.toml");
    std::fs::write(&p, scene()).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8"), "--json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let rel = &v["relative_error"];
    let mut values = vec![
        rel["gain"].as_f64(),
        rel["delay_s"].as_f64(),
        rel["motor"]["freq_rad_s"].as_f64(),
        rel["motor"]["damping"].as_f64(),
    ];
    let mode = &rel["modes"][0];
    for f in [
        "antiresonance_rad_s",
        "antiresonance_damping",
        "resonance_rad_s",
        "resonance_damping",
    ] {
        values.push(mode[f].as_f64());
        assert!(v["nominal"]["modes"][0][f].is_number());
        assert!(v["identified"]["modes"][0][f].is_number());
    }
    for x in values {
        let x = x.expect("a number");
        assert!(x.abs() < 1e-3, "relative error {x} in {rel}");
    }
    assert!((v["identified"]["gain"].as_f64().expect("gain") - 20.0).abs() < 0.02);
    assert!((v["identified"]["delay_s"].as_f64().expect("delay") - 0.2).abs() < 1e-4);
}

#[test]
fn identify_table_shows_identified_vs_nominal() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("id.toml");
    std::fs::write(&p, scene()).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    for w in [
        "nominal",
        "simulated",
        "shift",
        "reference",
        "identified",
        "err/σ",
        "modes[0].resonance_rad_s",
        "mode 1: resonant",
        "order: 1 flexible mode(s)",
        "design model, from the nominal model: every mode (1) is used for design",
        "design model, from the identified model: every mode (1) is used for design",
    ] {
        assert!(text.contains(w), "{w} missing in {text}");
    }
}

#[test]
fn a_scene_without_experiment_exits_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("nominal.toml");
    let text = scene()
        .replace("mode = \"experiment\"", "mode = \"nominal\"")
        .replace("model = \"identified\"", "model = \"nominal\"");
    std::fs::write(&p, text).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8"), "--json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("identification.mode"));
}

#[test]
fn identify_json_carries_every_standard_error_and_the_order() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("id.toml");
    std::fs::write(&p, scene()).expect("write");
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    let rows = v["parameters"].as_array().expect("parameters[]");
    assert_eq!(rows.len(), 8, "{v}");
    for r in rows {
        assert!(r["std_err"].as_f64().is_some_and(|s| s > 0.0), "{r}");
        assert!(
            r["simulated"].is_number() && r["err_sigmas"].is_number(),
            "{r}"
        );
    }
    assert_eq!(v["order"]["n_modes"], 1);
    assert!(v["simulated"]["modes"][0]["resonance_rad_s"].is_number());
    assert!(v["design_modes"]["summary"].is_string());
    assert!(v["design_modes_identified"]["summary"].is_string());
}

#[test]
fn the_transfer_function_form_refuses_rapier_with_the_field() {
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/paper_exact.toml");
    let scene = scene.to_str().expect("utf-8");
    for cmd in ["run", "identify"] {
        let o = flexarm(&[cmd, scene, "--backend", "rapier"]);
        assert_eq!(o.status.code(), Some(2), "{cmd}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("paper_exact.toml:15:")
                && err.contains("`arm.mode`")
                && err.contains("linear"),
            "{cmd}: {err}"
        );
    }
}

/// The measurement's SNR (|Ĝ|/σ̂ per line) is printed and in the JSON; it comes from the
/// periods' spread: with the same seed, ten times the sensor noise lowers the lowest, median
/// and highest line by 20 dB (to 0.2 dB while the noise is small beside |G|, which it then
/// barely moves), and the noise-free twin (some lines exact: σ̂ = 0) is far above both.
#[test]
fn the_snr_follows_the_sensor_noise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let snr = |noise: f64| {
        let p = dir.path().join(format!("noise_{noise}.toml"));
        let text = format!("{}\n[sensor]\nnoise_std_rad_s = {noise:e}\n", scene());
        std::fs::write(&p, text).expect("write");
        let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
        let s = v["snr"].clone();
        assert!(s["lines"].as_u64().is_some_and(|n| n > 10), "{s}");
        let min = s["min_db"].as_f64().expect("min");
        let med = s["median_db"].as_f64().expect("median");
        // +∞ (all periods agreeing to the last bit) is `null`.
        let max = s["max_db"].as_f64().unwrap_or(f64::INFINITY);
        assert!(min <= med && med <= max, "{s}");
        (p, [min, med, max])
    };
    let (_, clean) = snr(0.0);
    let (_, low) = snr(1e-5);
    let (p, high) = snr(1e-4);
    assert!(clean[0] > low[2] + 100.0, "{clean:?} vs {low:?}");
    for (a, b) in low.iter().zip(&high) {
        assert!((a - b - 20.0).abs() < 0.2, "{low:?} vs {high:?}");
    }
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("measurement: SNR |Ĝ|/σ̂ over ")
            && text.contains(&format!("min {:.1} dB at ", high[0])),
        "{text}"
    );
}
