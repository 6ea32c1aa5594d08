//! `flexarm identify` as a real binary: on the linear twin without noise the fit recovers the
//! nominal model (relative errors below 1e-3), the JSON has `nominal`, `identified` and
//! `relative_error` of the same shape, and per parameter the simulated plant's value, σ and
//! err/σ; the measurement's SNR follows the sensor noise; a scene without an experiment exits 2; the transfer-function form refuses
//! `--backend rapier` with the located field.

use serde_json::Value;

use crate::common;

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

/// The paper's plant in the transfer-function form with a second mode `MODE2` and the
/// identification `IDENT` (linear twin, noise-free unless the scene adds a sensor).
fn two_mode_scene(mode2: &str, ident: &str) -> String {
    format!(
        "description = \"two modes\"\n[sim]\ndt_s = 0.001\nduration_s = 5.0\nseed = 1\n\
         backend = \"linear\"\n[arm]\ngain = 20.0\n[[arm.mode]]\nantiresonance_rad_s = 115.0\n\
         antiresonance_damping = 0.05\nresonance_rad_s = 125.0\nresonance_damping = 0.06\n\
         [[arm.mode]]\n{mode2}\n[motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n[delay]\n\
         input_s = 0.1\noutput_s = 0.1\n[identification]\nmode = \"experiment\"\n{ident}\n\
         [[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"identified\"\n\
         [[case]]\nname = \"step\"\nkind = \"step\"\n"
    )
}

/// A mode above the band the sample rate allows (2800 rad/s at dt 1 ms: above
/// 0.8·π/dt = 2513 rad/s) is reported, left out of the order and never fitted: `modes = 2`
/// fits one mode, exit 0, and the design from the identified model uses that one.
#[test]
fn a_mode_the_sample_rate_cannot_excite_is_left_out_with_a_note() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("above.toml");
    let text = two_mode_scene(
        "antiresonance_rad_s = 2700.0\nantiresonance_damping = 0.05\nresonance_rad_s = 2800.0\n\
         resonance_damping = 0.05",
        "band_rad_s = [0.5, 400.0]\nlines = 80\nperiods = 3\namplitude_nm = 0.05\nmodes = 2\n",
    );
    std::fs::write(&p, text).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for w in [
        "note: mode 2 (zeros ω 2700.000 rad/s, ζ 0.0500, poles ω 2800.000 rad/s, ζ 0.0500) \
         cannot be excited at dt_s = 0.001",
        "left out of the order, never fitted, and the design does not model it",
        "order: 1 flexible mode(s), fixed by the scene",
        "mode 2: resonant; zeros ω 2700.000 rad/s, ζ 0.0500; poles ω 2800.000 rad/s, ζ 0.0500; not fitted",
        "design model, from the identified model: every mode (1) is used for design",
    ] {
        assert!(out.contains(w), "`{w}` missing in\n{out}");
    }
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    assert_eq!(
        v["identified"]["modes"].as_array().map(Vec::len),
        Some(1),
        "{v}"
    );
    assert!(
        v["notes"][0].as_str().is_some_and(|n| n.contains("mode 2")),
        "{v}"
    );
}

/// A fixed order whose fit ends with a parameter at its bound is refused: exit 2, naming
/// the mode (here mode 1 of the paper arm lies below the band, so the fit cannot place it:
/// its damping ends at the fit's bound), and `run` designs nothing from it.
#[test]
fn a_fixed_order_at_a_bound_exits_2_naming_the_mode() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("bound.toml");
    let text = two_mode_scene(
        "antiresonance_rad_s = 600.0\nantiresonance_damping = 0.05\nresonance_rad_s = 650.0\n\
         resonance_damping = 0.05",
        "band_rad_s = [200.0, 1000.0]\nlines = 80\nperiods = 3\namplitude_nm = 0.05\nmodes = 2\n",
    );
    std::fs::write(&p, text).expect("write");
    for cmd in ["identify", "run"] {
        let o = flexarm(&[cmd, p.to_str().expect("utf-8")]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{cmd}: {err}{}",
            String::from_utf8_lossy(&o.stdout)
        );
        assert!(
            err.contains("the 2-mode fit did not identify mode 1")
                && err.contains("at the lower bound")
                && err.contains("the model at this order is not identified"),
            "{cmd}: {err}"
        );
    }
}

/// The table's σ column shows the round-off floor, marked, where the fit's σ is below it
/// (noise-free twin), so `err/σ` is the ratio of the printed columns.
#[test]
fn the_round_off_floor_is_shown_as_such() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("id.toml");
    std::fs::write(&p, scene()).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{out}");
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    let rows = v["parameters"].as_array().expect("parameters");
    let floored = rows.iter().filter(|r| r["sigma_floored"] == true).count();
    if floored > 0 {
        assert!(
            out.contains("ʳ the fit's σ is below the reference's round-off"),
            "{out}"
        );
        // Every floored row: the printed σ is the floor, err/σ = |err|/floor.
        for r in rows.iter().filter(|r| r["sigma_floored"] == true) {
            let floor = 1e-10 * r["reference"].as_f64().expect("reference").abs();
            let e = r["err"].as_f64().expect("err").abs();
            let s = r["err_sigmas"].as_f64().expect("err/σ");
            assert!((s - e / floor).abs() <= 1e-9 * s.max(1.0), "{r}");
        }
    } else {
        assert!(!out.contains('ʳ'), "{out}");
    }
}

/// A mode the data do not resolve is refused by name: the paper arm with a second pair
/// nearly cancelled (zero and pole 0.05 % apart) under sensor noise. `modes = 2` exits 2
/// naming mode 2 (removing it does not raise χ² significantly); `modes = "auto"` exits 0
/// with one mode and a note naming the refused mode.
#[test]
fn a_mode_the_data_do_not_resolve_is_refused_by_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mode2 = "antiresonance_rad_s = 300.0\nantiresonance_damping = 0.02\n\
                 resonance_rad_s = 300.15\nresonance_damping = 0.02";
    let ident = |modes: &str| {
        format!(
            "band_rad_s = [0.5, 400.0]\nlines = 120\nperiods = 3\namplitude_nm = 0.05\n\
             modes = {modes}\n"
        )
    };
    let noisy = |text: String| format!("{text}[sensor]\nnoise_std_rad_s = 1e-4\n");
    let fixed = dir.path().join("fixed.toml");
    std::fs::write(&fixed, noisy(two_mode_scene(mode2, &ident("2")))).expect("write");
    let o = flexarm(&["identify", fixed.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{err}{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(
        err.contains("the 2-mode fit did not resolve mode 2")
            && err.contains("removing it raises χ² only")
            && err.contains("the model at this order is not identified"),
        "{err}"
    );
    let auto = dir.path().join("auto.toml");
    std::fs::write(&auto, noisy(two_mode_scene(mode2, &ident("\"auto\"")))).expect("write");
    let v = common::success_json(&["identify", auto.to_str().expect("utf-8"), "--json"]);
    assert_eq!(v["order"]["n_modes"], 1, "{}", v["order"]);
    let notes = v["notes"].as_array().expect("notes");
    assert!(
        notes.iter().any(|n| {
            n.as_str().is_some_and(|n| {
                n.contains("chose 1 mode(s)") && n.contains("did not resolve mode 2")
            })
        }),
        "{notes:?}"
    );
}

/// With sensor noise, `err/σ` is the ratio of the printed `err` and `σ` columns on every row
/// (none at the round-off floor), and the noise-free diagnosis is not given.
#[test]
fn a_noisy_records_err_over_sigma_is_the_ratio_of_its_columns() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("noisy.toml");
    std::fs::write(
        &p,
        format!("{}\n[sensor]\nnoise_std_rad_s = 1e-4\n", scene()),
    )
    .expect("write");
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    let rows = v["parameters"].as_array().expect("parameters");
    assert_eq!(rows.len(), 8, "{v}");
    for r in rows {
        assert_eq!(r["sigma_floored"], false, "{r}");
        let e = r["err"].as_f64().expect("err").abs();
        let s = r["std_err"].as_f64().expect("σ");
        let ratio = r["err_sigmas"].as_f64().expect("err/σ");
        assert!(
            s > 0.0 && (ratio - e / s).abs() <= 1e-9 * ratio.max(1.0),
            "{r}"
        );
    }
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("noise-free") && !out.contains('ʳ'), "{out}");
}

/// The 4-segment chain (drive pair below the modes, 240 lines, noise-free on the
/// twin): its fourth pair (zero and pole 0.06 % apart) is below the σ floor of a noise-free
/// record, so the 3-mode fit is "at the noise floor"; the 4-mode fit is exact and lowers the
/// BIC far more than 10: `"auto"` returns all four modes, within 1e-3 of the simulated arm.
#[test]
fn auto_returns_every_mode_of_a_noise_free_four_segment_chain() {
    let dir = tempfile::tempdir().expect("tempdir");
    let segment = |k: f64, c: f64| {
        format!(
            "[[arm.segment]]\nmass_kg = 0.1\nlength_m = 0.2\ninertia_kg_m2 = 0.000333\n\
             joint_stiffness_nm_per_rad = {k}\njoint_damping_nms_per_rad = {c}\n"
        )
    };
    let text = format!(
        "[sim]\ndt_s = 0.001\nsubsteps = 4\nduration_s = 5.0\nseed = 3\nbackend = \"linear\"\n\
         [arm]\nhub_inertia_kg_m2 = 0.01\n{}{}{}{}\
         [motor]\nfreq_rad_s = 30.0\ndamping = 0.3\n[delay]\ninput_s = 0.02\noutput_s = 0.03\n\
         [identification]\nmode = \"experiment\"\nband_rad_s = [1.0, 500.0]\nlines = 240\n\
         periods = 3\namplitude_nm = 0.002\nmodes = \"auto\"\nseed = 11\n\
         [[controller]]\nkind = \"proposed\"\nname = \"proposed\"\nmodel = \"identified\"\n\
         [[case]]\nname = \"step\"\nkind = \"step\"\n",
        segment(30.0, 0.018),
        segment(20.0, 0.012),
        segment(15.0, 0.009),
        segment(10.0, 0.006),
    );
    let p = dir.path().join("chain4.toml");
    std::fs::write(&p, text).expect("write");
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    let order = &v["order"];
    assert_eq!(order["n_modes"], 4, "{order}");
    assert_eq!(order["rule"], "noise_floor_bic", "{order}");
    let tried = order["tried"].as_array().expect("tried");
    assert_eq!(tried[3]["at_noise_floor"], true, "{order}");
    let bic = |k: usize| tried[k]["bic"].as_f64().expect("bic");
    assert!(bic(4) < bic(3) - 10.0, "{order}");
    let (sim, id) = (&v["simulated"], &v["identified"]);
    assert!(rel_err(&id["gain"], &sim["gain"]) < 1e-3, "{id} {sim}");
    for m in 0..4 {
        for f in [
            "antiresonance_rad_s",
            "antiresonance_damping",
            "resonance_rad_s",
            "resonance_damping",
        ] {
            let e = rel_err(&id["modes"][m][f], &sim["modes"][m][f]);
            assert!(e < 1e-3, "modes[{m}].{f}: {e:e}");
        }
    }
}

/// The steel strip (0.8 m × 25 mm × 3 mm, 16 bars, hub 0.05 kg·m²) with
/// `modes = 3`: the third pair was fitted 373.6 rad/s, ζ̃3 0.98 (at the bound) against
/// 422.5 rad/s, ζ̃3 0.21. Now it exits 0 with every frequency within 1 % and every damping
/// within 10 % of the simulated arm.
#[test]
fn the_steel_strip_reproducer_fits_its_third_mode() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = steel_strip("linear", 4, 16, 0.05, 120, 3);
    let p = dir.path().join("steel16.toml");
    std::fs::write(&p, text).expect("write");
    let v = common::success_json(&["identify", p.to_str().expect("utf-8"), "--json"]);
    let (sim, id) = (&v["simulated"], &v["identified"]);
    for m in 0..3 {
        for (f, tol) in [
            ("antiresonance_rad_s", 0.01),
            ("resonance_rad_s", 0.01),
            ("antiresonance_damping", 0.1),
            ("resonance_damping", 0.1),
        ] {
            let e = rel_err(&id["modes"][m][f], &sim["modes"][m][f]);
            assert!(e < tol, "modes[{m}].{f}: {e:e} ({id} {sim})");
        }
    }
    assert!(rel_err(&id["gain"], &sim["gain"]) < 5e-3, "{id} {sim}");
}

/// A stiff 8-bar steel strip on a light hub, on rapier at one substep: the integrator
/// diverges (the record reaches ~1e180 rad/s, finite). The fit used to fail on it with an
/// optimiser message; now the experiment is refused as a diverged simulation, naming the
/// field to raise.
#[test]
fn a_diverged_rapier_experiment_is_named_with_the_field_to_raise() {
    let dir = tempfile::tempdir().expect("tempdir");
    let text = steel_strip("rapier", 1, 8, 0.005, 40, 1);
    let p = dir.path().join("diverges.toml");
    std::fs::write(&p, text).expect("write");
    let o = flexarm(&["identify", p.to_str().expect("utf-8")]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("identification experiment: the simulated arm diverged")
            && err.contains("× its linear model's at the excited lines")
            && err.contains("`sim.substeps` = 1: raise it"),
        "{err}"
    );
}

/// The steel strip (0.8 m × 25 mm × 3 mm: EI 11.25 N·m², ρA 0.58875 kg/m) as a bar
/// chain of `bars` on a hub of `hub_kg_m2`, identified with `lines` lines and `modes` modes.
fn steel_strip(
    backend: &str,
    substeps: u32,
    bars: usize,
    hub_kg_m2: f64,
    lines: usize,
    modes: usize,
) -> String {
    format!(
        "[sim]\ndt_s = 0.001\nsubsteps = {substeps}\nduration_s = 4.0\nseed = 3\n\
         backend = \"{backend}\"\n[arm.beam]\nlength_m = 0.8\nflexural_rigidity_nm2 = 11.25\n\
         mass_per_length_kg_m = 0.58875\nsegments = {bars}\nhub_inertia_kg_m2 = {hub_kg_m2}\n\
         damping_ratio = 0.02\n[motor]\nfreq_rad_s = 95.0\ndamping = 0.15\n\
         [delay]\ninput_s = 0.1\noutput_s = 0.1\n[identification]\n\
         mode = \"experiment\"\nband_rad_s = [0.5, 300.0]\nlines = {lines}\nperiods = 3\n\
         amplitude_nm = 0.05\nmodes = {modes}\nseed = 7\n[[controller]]\nkind = \"proposed\"\n\
         name = \"proposed\"\nmodel = \"identified\"\n[[case]]\nname = \"step\"\n\
         kind = \"step\"\namplitude = 1.0\n"
    )
}

/// `|a / b − 1|` of two JSON numbers.
fn rel_err(a: &Value, b: &Value) -> f64 {
    (a.as_f64().expect("number") / b.as_f64().expect("number") - 1.0).abs()
}
