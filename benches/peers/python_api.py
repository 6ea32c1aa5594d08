#!/usr/bin/env python3
"""The Python package's costs beside python-control, in one run (not run in CI).

    pip install ./crates/python control      # in a venv
    python benches/peers/python_api.py [--repeat N]

1. Import time: `python -c "import flexarm"` whole-process wall time, beside the same-run
   baselines `python -c "pass"`, `import numpy` (flexarm imports it) and `import control`.
   Medians of N interleaved runs.
2. Per call: `flexarm.design(20, 0.2, 1, 2, 2, 1.5).margins()` (the design and its exact-delay
   margins on the adaptive grid), beside python-control's `margin()` on the Padé(3) model of
   the same loop (plant · C1: every e^{-τs} of its numerator and denominator terms replaced by
   `control.pade(τ, 3)`; the model is built once, outside the timing). Median of N timings of
   `timeit` batches. Also prints both GM/PM: the Padé model's error is the price of its speed.

Measured 2026-12-22 (release wheel from .ci/python's venv, --repeat 9, on the shared 2-core
machine at load average 19–25, so every figure is inflated and noisy; rerun idle):
import: baseline 188 ms, numpy 1656 ms, flexarm 1872 ms (numpy + 216 ms), control 22.8 s;
design()+margins() 6.7 ms/call (min 5.3), margins() alone 8.8 ms (min 7.2; same work, noise),
control.margin(Padé(3)) 34.5 ms/call (min 23.0). GM 2.99348 / PM 46.8887° exact against
GM 2.99414 (+0.02 %) / PM 46.8887° with Padé(3).
"""

import argparse
import statistics
import subprocess
import sys
import time
import timeit

import numpy as np


def whole_process_s(code, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        times.append(time.perf_counter() - t0)
    return times


def pade_rational(terms, order, control):
    """Σ p_i(s) e^{-τ_i s} as one fraction with each delay replaced by Padé(order)."""
    num, den = np.array([0.0]), np.array([1.0])
    for coeffs, tau in terms:
        pn, pd = control.pade(tau, order) if tau > 0 else ([1.0], [1.0])
        tn, td = np.polymul(coeffs, pn), np.asarray(pd, dtype=float)
        num = np.polyadd(np.polymul(num, td), np.polymul(tn, den))
        den = np.polymul(den, td)
    return num, den


def batch_time_s(fn, repeat):
    timer = timeit.Timer(fn)
    n, _ = timer.autorange()
    return [t / n for t in timer.repeat(repeat=repeat, number=n)], n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    import control
    import flexarm

    print(f"python {sys.version.split()[0]}, flexarm {flexarm.__version__}, "
          f"python-control {control.__version__}, numpy {np.__version__}")
    print("\n1. import time (whole process, median of", args.repeat, "interleaved runs)")
    codes = {"pass (baseline)": "pass", "import numpy": "import numpy",
             "import flexarm": "import flexarm", "import control": "import control"}
    results = {k: [] for k in codes}
    for _ in range(args.repeat):
        for k, c in codes.items():
            results[k] += whole_process_s(c, 1)
    base = statistics.median(results["pass (baseline)"])
    for k, v in results.items():
        m = statistics.median(v)
        print(f"  {k:<18} {m * 1e3:8.1f} ms   (+{(m - base) * 1e3:6.1f} ms over the baseline)")

    print("\n2. per call (median of", args.repeat, "timeit batches)")
    d = flexarm.design(20, 0.2, 1, 2, 2, 1.5)
    loop = d.loop
    n3, d3 = pade_rational(loop.num_terms, 3, control)
    m3_num, m3_den = pade_rational(loop.den_terms, 3, control)
    pade3 = control.TransferFunction(np.polymul(n3, m3_den), np.polymul(d3, m3_num))

    def flexarm_call():
        return flexarm.design(20, 0.2, 1, 2, 2, 1.5).margins()

    def control_call():
        return control.margin(pade3)

    rows = [("flexarm design()+margins()", flexarm_call),
            ("flexarm margins() only", d.margins),
            ("control.margin(Padé(3))", control_call)]
    for name, fn in rows:
        times, n = batch_time_s(fn, args.repeat)
        print(f"  {name:<28} {statistics.median(times) * 1e3:9.3f} ms/call "
              f"(min {min(times) * 1e3:.3f}, {n} calls per batch)")
    m = flexarm_call()
    gm, pm = control_call()[:2]
    print(f"\n  flexarm (exact delay): GM {m.gm:.6g}, PM {m.pm_deg:.6g}°, DM {m.dm_s:.6g} s, "
          f"VM {m.vm:.6g}")
    print(f"  control (Padé(3)):     GM {gm:.6g}, PM {pm:.6g}° "
          f"(errors {gm / m.gm - 1:+.2%}, {pm - m.pm_deg:+.3g}°)")


if __name__ == "__main__":
    main()
