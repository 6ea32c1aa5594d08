"""The paper's design through Python: its numbers, transfer functions, margins and verdict."""

import json
import subprocess
import sys

import numpy as np
import pytest

import flexarm


def test_paper_margins_are_the_papers():
    m = flexarm.design(20, 0.2, 1, 2, 2, 1.5).margins()
    # The paper: GM 2.99, PM 46.9°, DM 0.265 s, VM 0.626.
    assert m.gm == pytest.approx(2.99, abs=0.005)
    assert m.pm_deg == pytest.approx(46.9, abs=0.05)
    assert m.dm_s == pytest.approx(0.265, abs=0.0005)
    assert m.vm == pytest.approx(0.626, abs=0.0005)
    assert len(m.gain_crossings) >= 1 and len(m.phase_crossings) >= 1
    assert m.gm_db == pytest.approx(20 * np.log10(m.gm), rel=1e-12)


def test_the_acceptance_command_prints_the_margins():
    code = "import flexarm; print(flexarm.design(20, 0.2, 1, 2, 2, 1.5).margins())"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    for text in ("GM 2.99 ", "PM 46.9°", "DM 0.265 s", "VM 0.626 "):
        assert text in out, out


def test_design_equals_the_cli(flexarm_bin):
    """b, c, d, τ and every margin are the numbers `flexarm design --json` prints, bit for bit."""
    out = subprocess.run(
        [str(flexarm_bin), "design", "--gain", "20", "--delay", "0.2", "--a", "1", "--e", "2",
         "--f", "2", "--disturbance-frequency", "1.5", "--json"],
        capture_output=True, text=True, check=True).stdout
    cli = json.loads(out)
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    assert (d.b, d.c, d.d) == (cli["q"]["b"], cli["q"]["c"], cli["q"]["d"])
    assert d.prefilter_tau_s == cli["prefilter_tau_s"]
    m, cm = d.margins(), cli["margins"]
    assert (m.gm, m.pm_deg, m.dm_s, m.vm) == (cm["gain"], cm["phase_deg"], cm["delay_s"],
                                              cm["vector"])
    assert len(m.gain_crossings) + len(m.phase_crossings) == len(cm["crossings"])
    s = d.stability()
    assert s.stable is cli["stable"] and s.unstable_poles == cli["unstable_poles"]


def test_transfer_functions_are_the_papers():
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    # Q = (bs² + cs + d)/(s² + es + f).
    np.testing.assert_array_equal(d.q.num, [d.b, d.c, d.d])
    np.testing.assert_array_equal(d.q.den, [1.0, 2.0, 2.0])
    assert d.q.delay_s == 0.0
    # T0 = N_T/((s² + 2s + 2)(s + 1)²) e^{-0.2 s}, unit DC gain.
    assert d.t0.delay_s == pytest.approx(0.2, abs=0)
    np.testing.assert_allclose(d.t0.den, np.polymul([1, 2, 2], [1, 2, 1]), rtol=1e-14)
    assert abs(d.t0(0.0)) == pytest.approx(1.0, rel=1e-12)
    # H = 1/(1 + τs).
    np.testing.assert_allclose(d.h.den, [d.prefilter_tau_s, 1.0])
    # The loop plant·C1 evaluated here equals the product of its factors.
    w = np.array([0.3, 1.0, 3.0, 30.0])
    np.testing.assert_allclose(d.loop.freq_response(w),
                               d.plant.freq_response(w) * d.c1.freq_response(w), rtol=1e-9)
    # 1 + L(jω) at the VM frequency is the vector margin.
    m = d.margins()
    assert abs(1 + d.loop.freq_response(m.vm_freq_rad_s)) == pytest.approx(m.vm, rel=1e-9)


def test_stability_and_detuned_plant():
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    assert d.stability() and d.stability().unstable_poles == 0
    # Three times the gain is beyond GM ≈ 3: the closed loop is unstable.
    far = flexarm.design(20, 0.2, 1, 2, 2, 1.5, plant_gain=20 * 3.2)
    s = far.stability()
    assert not s and s.unstable_poles >= 1


def test_modes_none_and_explicit_prefilter():
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5, modes="none", prefilter=False)
    np.testing.assert_array_equal(d.r_eps_inv.num, [1.0])
    np.testing.assert_array_equal(d.h.num, d.h.den)
    d2 = flexarm.design(20, 0.2, 1, 2, 2, 1.5, prefilter_tau_s=2.5)
    assert d2.prefilter_tau_s == 2.5
    given = flexarm.design(20, 0.2, 1, 2, 2, 1.5, modes=[(115.0, 0.0552, 125.0, 0.06)])
    paper = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    assert given.margins().vm == pytest.approx(paper.margins().vm, rel=1e-9)


def test_to_control_gives_the_rational_part_and_the_delay():
    control = pytest.importorskip("control")
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    tf, delay_s = d.t0.to_control()
    assert isinstance(tf, control.TransferFunction)
    assert delay_s == pytest.approx(0.2, abs=1e-15)
    w = np.array([0.1, 1.0, 10.0])
    np.testing.assert_allclose(tf(1j * w) * np.exp(-1j * w * delay_s),
                               d.t0.freq_response(w), rtol=1e-12)
    with pytest.raises(flexarm.FlexarmError, match="not num/den"):
        d.c1.to_control()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(gain=-1.0), r"^gain: .*gain_hat.* = -1: must be"),
        (dict(delay_s=0.0), r"^delay_s: "),
        (dict(a=float("nan")), r"^a: "),
        (dict(disturbance_freq_rad_s=-2.0), r"^disturbance_freq_rad_s: "),
        (dict(prefilter_tau_s=-1.0), r"^prefilter_tau_s: "),
        (dict(epsilon_s=0.0), r"^epsilon_s = 0"),
        (dict(plant_gain=0.0), r"^plant_gain: "),
        (dict(plant_delay_s=-0.1), r"^plant_delay_s: "),
        (dict(modes="many"), r"^modes = 'many'"),
        (dict(modes=[(1.0, 0.1, 2.0)]), r"^modes: each mode"),
        (dict(modes=[(130.0, 0.05, 125.0, 0.06)]), r"^modes: "),
    ],
)
def test_bad_design_input_is_an_error_naming_the_argument(kwargs, message):
    args = dict(gain=20.0, delay_s=0.2, a=1.0, e=2.0, f=2.0, disturbance_freq_rad_s=1.5)
    args.update(kwargs)
    with pytest.raises(flexarm.FlexarmError, match=message):
        flexarm.design(**args)
