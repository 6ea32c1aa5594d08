"""`run_scene`, `read_log` and `identify` against the command-line tool and each other."""

import json
import subprocess
import threading

import numpy as np
import pytest

import flexarm
from conftest import REPO, SCENES


def cli_json(flexarm_bin, scene, tmp_path):
    out = subprocess.run(
        [str(flexarm_bin), "run", str(scene), "--json", "--backend", "linear", "--out",
         str(tmp_path / "out")],
        capture_output=True, text=True, cwd=REPO)
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout.splitlines()[0])


def without_paths(j):
    return {k: v for k, v in j.items() if k not in ("scene", "mcap")}


def test_run_scene_reproduces_the_cli_bit_for_bit(flexarm_bin, paper_run, tmp_path):
    """Every metric, margin, identified parameter and expectation of `flexarm run --json`:
    the same floats (JSON's shortest round-trip text parses to the same bits)."""
    cli = cli_json(flexarm_bin, SCENES / "paper.toml", tmp_path)
    assert without_paths(paper_run.json) == without_paths(cli)
    assert paper_run.json["runs"] and paper_run.json["designs"]


def test_results_have_numpy_signals_and_plain_attributes(paper_run):
    r = paper_run
    assert r.backend == "linear" and len(r.runs) == 6 and r.all_ok
    step = r.run("proposed", "step")
    assert isinstance(step.t_s, np.ndarray) and step.t_s.dtype == np.float64
    n = len(step.t_s)
    assert n == 60_001  # every sample of 60 s at 1 ms
    for a in (step.reference, step.reference_filtered, step.output, step.control,
              step.disturbance):
        assert a.shape == (n,)
    assert step.t_s[1] - step.t_s[0] == pytest.approx(1e-3)
    assert step.reference[-1] == 1.0
    assert step.output[-1] == pytest.approx(1.0, abs=1e-6)
    # The metrics are attributes, as in the JSON; the margins of each design too.
    assert step.metrics.settling_time_s == step.json["settling_time_s"]
    assert 7.0 < step.metrics.settling_time_s < 7.3
    proposed = next(d for d in r.designs if d.name == "proposed")
    assert proposed.margins.gain == pytest.approx(2.99, abs=0.005)
    assert proposed.margins.phase_deg == pytest.approx(46.9, abs=0.05)
    assert r.identification.identified.gain == pytest.approx(20.0, rel=1e-9)
    with pytest.raises(flexarm.FlexarmError, match="no run of controller 'x'"):
        r.run("x", "step")


def test_read_log_gives_back_the_metrics_and_the_logged_signals(tmp_path):
    log = tmp_path / "paper.mcap"
    r = flexarm.run_scene(SCENES / "paper.toml", log_path=log)
    assert r.json["mcap"] == str(log) and log.is_file()
    back = flexarm.read_log(log)
    assert back.backend == "linear" and len(back.runs) == len(r.runs)
    for run in r.runs:
        logged = back.run(run.controller, run.case)
        # Every scalar of the run's JSON object, bit for bit (the metadata keep JSON text).
        for key, value in run.json.items():
            if isinstance(value, dict):
                for k, v in value.items():
                    assert logged.json[key][k] == v, (key, k)
            else:
                assert logged.json[key] == value, key
        # The logged samples (200 Hz) are the run's samples (1 kHz) at those times.
        idx = np.rint(logged.t_s / 1e-3).astype(int)
        assert len(idx) > 1000
        np.testing.assert_array_equal(logged.t_s, run.t_s[idx])
        np.testing.assert_array_equal(logged.output, run.output[idx])
        np.testing.assert_array_equal(logged.control, run.control[idx])
    assert [e["ok"] for e in back.json["expectations"]] == [
        e["ok"] for e in r.json["expectations"]]
    proposed = next(d for d in back.designs if d.name == "proposed")
    assert proposed.margins.vector == next(
        d for d in r.json["designs"] if d["name"] == "proposed")["margins"]["vector"]


def test_identify_reproduces_the_scenes_identification(paper_run):
    """The scene's own record through `identify`: the pipeline's identified model, bit for
    bit; with the period and the lines found from the torque alone, the same."""
    rec = paper_run.ident_record
    ident = paper_run.json["identification"]
    expected = ident["identified"]
    drive = ident["nominal"]["motor"]["freq_rad_s"]
    args = (rec["t_s"], rec["torque_nm"], rec["rate_rad_s"])
    given = flexarm.identify(*args, modes=1, period_s=rec["period_samples"] * rec["dt_s"],
                             harmonics=rec["harmonics"],
                             transient_periods=rec["transient_periods"],
                             drive_hint_rad_s=drive)
    assert given.gain == expected["gain"] and given.delay_s == expected["delay_s"]
    assert given.motor == (expected["motor"]["freq_rad_s"], expected["motor"]["damping"])
    m = expected["modes"][0]
    assert given.modes == ((m["antiresonance_rad_s"], m["antiresonance_damping"],
                            m["resonance_rad_s"], m["resonance_damping"]),)
    sigmas = {p["name"]: p["std_err"] for p in ident["parameters"]}
    assert given.sigma == sigmas
    found = flexarm.identify(*args, modes=1, transient_periods=rec["transient_periods"],
                             drive_hint_rad_s=drive)
    assert found.period_samples == rec["period_samples"]
    assert (found.gain, found.delay_s, found.modes) == (given.gain, given.delay_s, given.modes)
    auto = flexarm.identify(*args, transient_periods=rec["transient_periods"],
                            drive_hint_rad_s=drive)
    assert len(auto.modes) == 1 and auto.order_rule != "fixed"
    assert auto.gain == pytest.approx(20.0, rel=1e-9)
    # Its transfer function is K/s · R0 · e^{-Td s}: K/(jω) at low frequency, the delay.
    tf = given.transfer_function
    assert tf.delay_s == given.delay_s
    assert abs(tf.freq_response(1e-3) * 1e-3j) == pytest.approx(given.gain, rel=1e-6)
    assert np.angle(tf.freq_response(10.0) * 10j / tf.freq_response(1e-3) / 1e-3j) == \
        pytest.approx(np.angle(np.exp(-10j * given.delay_s)), abs=0.05)
    # The identified model's design has the paper's margins.
    assert auto.design().margins().gm == pytest.approx(2.99, abs=0.005)


def test_identify_with_noise_has_sigma_covering_the_error(tmp_path):
    """A noisy record (the paper's scene with sensor noise, shorter runs) gives σ > 0 of the
    right size: every parameter within 5 σ of the simulated arm's, and the same numbers as
    the scene's own identification."""
    text = (SCENES / "paper.toml").read_text()
    text = text.replace("noise_std_rad_s = 0.0", "noise_std_rad_s = 0.002")
    text = text.replace("duration_s = 60.0", "duration_s = 5.0")
    scene = tmp_path / "noisy.toml"
    scene.write_text(text)
    r = flexarm.run_scene(scene)
    rec, ident = r.ident_record, r.json["identification"]
    got = flexarm.identify(rec["t_s"], rec["torque_nm"], rec["rate_rad_s"], modes=1,
                           transient_periods=rec["transient_periods"],
                           drive_hint_rad_s=ident["nominal"]["motor"]["freq_rad_s"])
    assert got.gain == ident["identified"]["gain"]
    for p in ident["parameters"]:
        name = p["name"]
        assert got.values[name] == p["identified"] and got.sigma[name] == p["std_err"]
        assert got.sigma[name] > 0
        assert abs(got.values[name] - p["simulated"]) < 5 * got.sigma[name], name
    assert got.quality["reduced_chi2"] == pytest.approx(1.0, abs=0.5)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(t=np.arange(5.0)), r"^t, torque, rate: 5, 100 and 100 samples"),
        (dict(t=np.r_[np.arange(99.0), 200.0]), r"^t: not uniformly sampled"),
        (dict(torque=np.zeros(100)), r"^torque: is zero everywhere"),
        (dict(torque=np.random.default_rng(1).normal(size=100)), r"^torque: not periodic"),
        (dict(rate=np.r_[np.nan, np.zeros(99)]), r"^rate\[0\] = NaN: must be finite"),
        (dict(modes="many"), r"^modes = 'many'"),
        (dict(period_s=0.0123), r"^period_s = 0.0123: must be a whole number"),
    ],
)
def test_bad_records_are_errors(kwargs, message):
    k = np.arange(100)
    args = dict(t=k * 1e-3, torque=np.sin(2 * np.pi * k / 10), rate=np.zeros(100))
    args.update(kwargs)
    with pytest.raises(flexarm.FlexarmError, match=message):
        flexarm.identify(**args)


def test_scene_errors_carry_the_clis_message(tmp_path):
    with pytest.raises(flexarm.FlexarmError, match=r"nope\.toml: cannot read the scene file"):
        flexarm.run_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('[sim]\ndt_s = "fast"\n')
    with pytest.raises(flexarm.FlexarmError, match=r"bad\.toml:2:\d+"):
        flexarm.run_scene(bad)
    with pytest.raises(flexarm.FlexarmError, match=r'^backend = "gpu": must be'):
        flexarm.run_scene(SCENES / "paper.toml", backend="gpu")
    with pytest.raises(flexarm.FlexarmError, match=r"cannot read the log"):
        flexarm.read_log(tmp_path / "none.mcap")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file")
    with pytest.raises(flexarm.FlexarmError, match=r"junk\.mcap: not a readable flexarm log"):
        flexarm.read_log(junk)


def test_the_gil_is_released_while_a_scene_runs():
    """Another Python thread keeps running while run_scene works in Rust."""
    done = threading.Event()
    result = {}

    def work():
        result["r"] = flexarm.run_scene(SCENES / "paper.toml")
        done.set()

    worker = threading.Thread(target=work)
    worker.start()
    ticks = 0
    while not done.is_set():
        ticks += 1
        done.wait(0.001)
    worker.join()
    assert result["r"].all_ok
    # With the GIL held for the whole run this loop could not have run in between.
    assert ticks > 50
