"""`margins` and `stable` of random rational loops with an exact delay, against an
independent evaluation written here with NumPy (margins) and python-control's Padé(10)
closed-loop poles (verdict)."""

import numpy as np
import pytest

import flexarm


def random_loop(rng):
    """A proper random loop num/den · e^{-Ts}: 1–3 stable real or complex poles, maybe an
    integrator, at most one (possibly right-half-plane) zero, a gain putting the crossing
    near ω_c, and a delay of 0.05–1.2 rad of phase at ω_c."""
    den = np.array([1.0])
    n_poles = int(rng.integers(1, 4))
    k = 0
    while k < n_poles:
        if k + 2 <= n_poles and rng.random() < 0.4:
            w, z = 10 ** rng.uniform(-0.5, 1.0), rng.uniform(0.1, 0.9)
            den = np.polymul(den, [1.0, 2 * z * w, w * w])
            k += 2
        else:
            den = np.polymul(den, [1.0, 10 ** rng.uniform(-1.0, 1.0)])
            k += 1
    if rng.random() < 0.5:
        den = np.polymul(den, [1.0, 0.0])
    num = np.array([1.0])
    if rng.random() < 0.5 and len(den) > 2:
        zero = 10 ** rng.uniform(-1.0, 1.0) * (1 if rng.random() < 0.8 else -1)
        num = np.polymul(num, [1.0 / zero, 1.0])
    wc = 10 ** rng.uniform(-0.5, 0.5)
    gain = 1.0 / abs(np.polyval(num, 1j * wc) / np.polyval(den, 1j * wc))
    num = gain * num
    delay_s = rng.uniform(0.05, 1.2) / wc
    return num, den, delay_s


def response(num, den, delay_s, w):
    return np.polyval(num, 1j * w) / np.polyval(den, 1j * w) * np.exp(-1j * w * delay_s)


def bisect(f, a, b, iters=80):
    """A root of f in [a, b] (f(a), f(b) of opposite signs), in log ω."""
    la, lb = np.log(a), np.log(b)
    fa = f(a)
    for _ in range(iters):
        lm = 0.5 * (la + lb)
        fm = f(np.exp(lm))
        if (fm > 0) == (fa > 0):
            la, fa = lm, fm
        else:
            lb = lm
    return np.exp(0.5 * (la + lb))


def golden_min(f, a, b, iters=120):
    g = (np.sqrt(5) - 1) / 2
    c, d = b - g * (b - a), a + g * (b - a)
    for _ in range(iters):
        if f(c) < f(d):
            b = d
        else:
            a = c
        c, d = b - g * (b - a), a + g * (b - a)
    return 0.5 * (a + b)


def exact_margins(num, den, delay_s):
    """GM, PM, DM, VM by the definitions (docs: the summary GM has the smallest |ln GM|, the
    summary PM the smallest |PM|, DM the least extra lag over ω at the gain crossings, VM the
    least |1 + G|), from 400,000 log-spaced samples refined by bisection / golden section."""
    w = np.logspace(-4, 3, 400_000)
    g = response(num, den, delay_s, w)
    mag = np.log(np.abs(g))
    pms, dms = [], []
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = bisect(lambda x: np.log(abs(response(num, den, delay_s, x))), w[i], w[i + 1])
        ang = np.angle(response(num, den, delay_s, wc))
        pm = np.degrees(ang + np.pi)
        pm = (pm + 180.0) % 360.0 - 180.0
        if pm == -180.0:
            pm = 180.0
        pms.append(pm)
        dms.append(((ang + np.pi) % (2 * np.pi)) / wc)
    gms = []
    im = g.imag
    for i in np.nonzero((np.sign(im[:-1]) != np.sign(im[1:])) & (g.real[:-1] < 0))[0]:
        wp = bisect(lambda x: response(num, den, delay_s, x).imag, w[i], w[i + 1])
        gp = response(num, den, delay_s, wp)
        if gp.real < 0:
            gms.append(1.0 / abs(gp))
    dist = np.abs(1 + g)
    i = int(np.argmin(dist))
    lo, hi = np.log(w[max(i - 1, 0)]), np.log(w[min(i + 1, len(w) - 1)])
    wv = np.exp(golden_min(lambda lx: abs(1 + response(num, den, delay_s, np.exp(lx))), lo, hi))
    vm = min(abs(1 + response(num, den, delay_s, wv)), dist[i])
    gm = min(gms, key=lambda x: abs(np.log(x))) if gms else None
    pm = min(pms, key=abs) if pms else None
    dm = min(dms) if dms else None
    return gm, pm, dm, vm


LOOPS = [random_loop(np.random.default_rng(seed)) for seed in range(50)]


@pytest.mark.parametrize("index", range(len(LOOPS)))
def test_margins_agree_with_an_exact_delay_evaluation(index):
    num, den, delay_s = LOOPS[index]
    m = flexarm.margins(num, den, delay_s)
    gm, pm, dm, vm = exact_margins(num, den, delay_s)
    assert (m.gm is None) == (gm is None)
    if gm is not None:
        assert m.gm == pytest.approx(gm, rel=1e-6)
    assert m.pm_deg == pytest.approx(pm, rel=1e-6, abs=1e-7)
    assert m.dm_s == pytest.approx(dm, rel=1e-6)
    assert m.vm == pytest.approx(vm, rel=1e-6)
    # Each reported crossing is one: |G| = 1 at the gain crossings, ∠G = −180° at the phase
    # crossings.
    for c in m.gain_crossings:
        assert abs(response(num, den, delay_s, c.freq_rad_s)) == pytest.approx(1.0, rel=1e-8)
    for c in m.phase_crossings[:20]:
        gp = response(num, den, delay_s, c.freq_rad_s)
        assert gp.real < 0 and abs(gp.imag) <= 1e-7 * abs(gp)
        assert c.gain_margin == pytest.approx(1 / abs(gp), rel=1e-8)


def pade_verdict(num, den, delay_s, order=10):
    """Unstable closed-loop poles of the Padé model, whether Padé is accurate where the loop
    matters, and whether the poles are clear of the imaginary axis."""
    control = pytest.importorskip("control")
    pn, pd = control.pade(delay_s, order)
    chi = np.polyadd(np.polymul(den, pd), np.polymul(num, pn))
    poles = np.roots(chi)
    # Accurate: up to the frequency where |G| falls below 0.01 (and at least 3× every gain
    # crossing), the Padé approximant is within 1e-4 of e^{-jωT}.
    w = np.logspace(-4, 3, 20_000)
    g = np.abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w))
    above = w[g >= 0.01]
    w_max = 3 * above.max() if above.size else w[0]
    band = w[w <= w_max]
    err = np.abs(np.polyval(pn, 1j * band) / np.polyval(pd, 1j * band)
                 - np.exp(-1j * band * delay_s))
    accurate = band.size > 0 and err.max() < 1e-4 and w_max < 1e3
    clear = np.all(np.abs(poles.real) > 1e-6 * np.maximum(1.0, np.abs(poles)))
    return int(np.sum(poles.real > 0)), accurate and clear


VERDICT_LOOPS = [random_loop(np.random.default_rng(1000 + seed)) for seed in range(200)]


def test_verdicts_agree_with_pade_closed_loop_poles():
    compared, stable, unstable = 0, 0, 0
    for num, den, delay_s in VERDICT_LOOPS:
        # Scale some loops beyond their gain margin so that both verdicts occur.
        for scale in (1.0, 4.0):
            n = scale * num
            count, ok = pade_verdict(n, den, delay_s)
            if not ok:
                continue
            s = flexarm.stable(n, den, delay_s)
            assert s.unstable_poles == count, (n, den, delay_s)
            assert bool(s) == (count == 0)
            compared += 1
            stable += count == 0
            unstable += count > 0
    # 80 of the 400 candidates are compared (the rest: Padé inaccurate over the band, or a
    # pole within 1e-6 of the axis), 26 stable and 54 unstable.
    assert compared >= 60 and stable >= 20 and unstable >= 20, (compared, stable, unstable)


@pytest.mark.parametrize(
    "num, den, delay_s, message",
    [
        ([1.0], [0.0, 0.0], 0.1, r"^den: is zero"),
        ([0.0], [1.0, 1.0], 0.1, r"^num: is zero"),
        ([1.0, 0.0, 0.0], [1.0, 1.0], 0.1, r"^num: degree 2 > den's degree 1"),
        ([1.0], [1.0, 1.0], -0.5, r"^delay_s = -0.5: must be finite and >= 0"),
        ([np.nan], [1.0, 1.0], 0.1, r"^num\[0\] = NaN: must be finite"),
        ([1.0], [1.0, np.inf], 0.1, r"^den\[1\] = inf: must be finite"),
    ],
)
def test_bad_loops_are_errors(num, den, delay_s, message):
    with pytest.raises(flexarm.FlexarmError, match=message):
        flexarm.margins(num, den, delay_s)
    with pytest.raises(flexarm.FlexarmError, match=message):
        flexarm.stable(num, den, delay_s)
