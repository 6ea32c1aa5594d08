#!/usr/bin/env python3
"""Peer of `flexarm analyze vm-map`: the same VM map in numpy (not run in CI).

The loop A(s) = N1(s)/D(s) of the unit plant (K = 1, Td = 0) with the controller comes from
`flexarm analyze vm-map --json` ("loop"), so both programs map the same loop:

    flexarm analyze vm-map --json > /tmp/vm.json          # once, outside the timing
    python3 benches/peers/vm_map_numpy.py /tmp/vm.json    # the peer, timed whole-process

Per delay row (vectorised over the frequencies and the gains, as fast numpy code is written):
    chi(jw) = D(jw) + K * N1(jw) * exp(-j w Td)
    VM = min_w |chi|/|D|, and the unstable poles from the winding of chi over
    w = 0, grid..., w_end (signed crossings of the negative real axis) plus the analytic tail
    of the delay-free highest-degree term of D beyond w_end; VM := 0 where unstable.
Prints the stable fraction, the largest VM and the VM at the grid point nearest the nominal
plant; with --csv FILE also compares with flexarm's CSV (`--csv`). With --vm-only it computes
only VM = min_w |chi|/|D| per cell (no stability count), the cheapest peer.
"""

import json
import sys

import numpy as np


def quasi_response(terms, w):
    """sum_t poly_t(jw) exp(-j w tau_t), coefficients ascending."""
    s = 1j * w
    out = np.zeros_like(s)
    for t in terms:
        c = np.asarray(t["coeffs"], dtype=float)
        out += np.polyval(c[::-1], s) * np.exp(-1j * w * t["delay_s"])
    return out


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: vm_map_numpy.py VM.json [--csv flexarm.csv]")
    with open(sys.argv[1]) as f:
        doc = json.load(f)
    grid, loop = doc["grid"], doc["loop"]
    gains = np.linspace(grid["k_min"], grid["k_max"], grid["k_points"])
    delays = np.linspace(grid["td_min_s"], grid["td_max_s"], grid["td_points"])
    w = np.concatenate(
        ([0.0], np.geomspace(grid["freq_min_rad_s"], grid["freq_max_rad_s"], grid["freq_points"]))
    )
    d = quasi_response(loop["den"], w)
    n1 = quasi_response(loop["num"], w)
    with np.errstate(divide="ignore"):
        inv_d = 1.0 / np.abs(d)  # D(0) = 0: G infinite there, never the minimum
    # The delay-free term of D and its argument change from w_end to infinity.
    p0 = np.asarray(next(t["coeffs"] for t in loop["den"] if t["delay_s"] == 0.0), dtype=float)
    n = len(p0) - 1
    w_end = w[-1]
    roots = np.roots(p0[::-1])
    tail = float(np.sum(np.pi / 2 - np.angle(1j * w_end - roots)))
    p0_end = np.polyval(p0[::-1], 1j * w_end)

    vm = np.zeros((len(delays), len(gains)))
    unstable = np.zeros((len(delays), len(gains)), dtype=int)
    k = gains[:, None]
    vm_only = "--vm-only" in sys.argv
    for j, td in enumerate(delays):
        chi = d[None, :] + k * (n1 * np.exp(-1j * w * td))[None, :]  # gains x freqs
        if vm_only:
            vm[j] = np.min(np.abs(chi[:, 1:]) * inv_d[None, 1:], axis=1)
            continue
        x, y = chi.real, chi.imag
        up = y >= 0
        change = up[:, :-1] != up[:, 1:]
        cross = x[:, :-1] * y[:, 1:] - y[:, :-1] * x[:, 1:]
        plus = change & up[:, :-1] & (cross > 0)
        minus = change & ~up[:, :-1] & (cross < 0)
        crossings = plus.sum(axis=1) - minus.sum(axis=1)
        delta = (
            np.angle(chi[:, -1]) - np.angle(chi[:, 0]) + 2 * np.pi * crossings + tail
            - np.angle(chi[:, -1] / p0_end)
        )
        count = np.maximum(np.round(n / 2 - delta / np.pi), 0).astype(int)
        unstable[j] = count
        vm[j] = np.where(count == 0, np.min(np.abs(chi) * inv_d[None, :], axis=1), 0.0)

    nominal = doc["nominal"]
    ni = int(np.argmin(np.abs(gains - nominal["gain"])))
    nj = int(np.argmin(np.abs(delays - nominal["delay_s"])))
    print(
        json.dumps(
            {
                "points": int(vm.size),
                "stable_fraction": None if vm_only else float(np.mean(unstable == 0)),
                "vm_max": float(vm.max()),
                "nearest_grid_point_vm": float(vm[nj, ni]),
            }
        )
    )
    if "--csv" in sys.argv:
        ref = np.genfromtxt(sys.argv[sys.argv.index("--csv") + 1], delimiter=",", names=True)
        ref_vm = ref["vm"].reshape(len(delays), len(gains))
        ref_un = ref["unstable_poles"].reshape(len(delays), len(gains)).astype(int)
        print(
            json.dumps(
                {
                    "max_abs_vm_difference": float(np.max(np.abs(ref_vm - vm))),
                    "unstable_pole_counts_differ": int(np.sum(ref_un != unstable)),
                }
            )
        )


if __name__ == "__main__":
    main()
