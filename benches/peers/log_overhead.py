#!/usr/bin/env python3
"""What the MCAP log costs `flexarm run` on the linear backend (whole-process wall times and
peak RSS; not run in CI).

    cargo build --release -p flexarm
    python3 benches/peers/log_overhead.py scenes/paper.toml --runs 15
    python3 benches/peers/log_overhead.py scenes/paper.toml --runs 5 --duration-s 600
    python3 benches/peers/log_overhead.py scenes/paper.toml --flexarm old=/tmp/flexarm-old \\
        --flexarm new=target/release/flexarm --variants no-log,default,zstd

Runs the scene with `--no-log` (the same-run baseline: the simulation alone, which keeps
every sample in memory instead of streaming it) and with each log variant, interleaved run by
run so that a change of machine load hits every variant alike. With several `--flexarm
NAME=PATH` binaries (e.g. two builds of the writer), every variant runs with each of them in
the same interleaving; `--no-log` runs with each too. The output folder of each variant is
emptied before each run (outside the timing), so replacing last run's file is not counted.
Prints per variant the median and minimum wall time, the ratio of the medians to the same
binary's `--no-log`, the median peak RSS (the child's own, from wait4) and the size of the MCAP
file. `--duration-s` runs a copy of the scene with its `[sim] duration_s` replaced.
"""

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

VARIANTS = {
    "no-log": ["--no-log"],
    "default": [],
    "zstd": ["--log-compression", "zstd"],
    "json": ["--log-encoding", "json"],
    "json-zstd": ["--log-encoding", "json", "--log-compression", "zstd"],
}
LABELS = {
    "no-log": "--no-log",
    "default": "protobuf, none (default)",
    "zstd": "protobuf, zstd",
    "json": "json, none",
    "json-zstd": "json, zstd",
}


def timed(cmd):
    """Wall time (s) and peak RSS (MB) of one run of `cmd`."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed with exit code {p.returncode}")
    return wall, usage.ru_maxrss / 1024.0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--flexarm", action="append", metavar="[NAME=]PATH",
                    help="a binary to time (repeat to compare builds); default target/release/flexarm")
    ap.add_argument("--variants", default=",".join(VARIANTS),
                    help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--duration-s", type=float, help="replace the scene's [sim] duration_s")
    args = ap.parse_args()
    binaries = []
    for spec in args.flexarm or ["target/release/flexarm"]:
        name, _, path = spec.rpartition("=")
        binaries.append((name or os.path.basename(path), path))
        if not os.path.exists(path):
            sys.exit(f"{path} not found: cargo build --release -p flexarm")
    variants = [v for v in args.variants.split(",") if v]
    for v in variants:
        if v not in VARIANTS:
            sys.exit(f"unknown variant {v!r} (expected one of {', '.join(VARIANTS)})")
    if "no-log" not in variants:
        variants.insert(0, "no-log")
    root = tempfile.mkdtemp(prefix="flexarm-log-overhead-")
    scene = args.scene
    if args.duration_s is not None:
        with open(scene, encoding="utf-8") as f:
            text = f.read()
        text, n = re.subn(r"(?m)^duration_s\s*=.*$", f"duration_s = {args.duration_s!r}", text, count=1)
        if n != 1:
            sys.exit(f"{scene}: no `duration_s = ...` line to replace")
        scene = os.path.join(root, os.path.basename(args.scene))
        with open(scene, "w", encoding="utf-8") as f:
            f.write(text)
    keys = [(b, v) for b in binaries for v in variants]
    times = {k: [] for k in keys}
    rss = {k: [] for k in keys}
    sizes = {}
    try:
        for _ in range(args.runs):
            for i, key in enumerate(keys):
                (_, path), variant = key
                out = os.path.join(root, str(i))
                shutil.rmtree(out, ignore_errors=True)
                cmd = [path, "run", scene, "--backend", "linear", "--out", out] + VARIANTS[variant]
                wall, peak = timed(cmd)
                times[key].append(wall)
                rss[key].append(peak)
                logs = [f for f in os.listdir(out) if f.endswith(".mcap")] if os.path.isdir(out) else []
                if logs:
                    sizes[key] = sum(os.path.getsize(os.path.join(out, f)) for f in logs)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"{'binary':10s} {'variant':26s} {'median':>9s} {'min':>9s} {'vs no-log':>10s} {'RSS':>8s} {'file':>9s}")
    for key in keys:
        (name, _), variant = key
        base = statistics.median(times[((name, key[0][1]), "no-log")])
        med = statistics.median(times[key])
        size = f"{sizes[key] / 1e6:.2f} MB" if key in sizes else "-"
        print(f"{name:10s} {LABELS[variant]:26s} {med * 1e3:7.1f}ms {min(times[key]) * 1e3:7.1f}ms "
              f"{med / base:9.2f}x {statistics.median(rss[key]):6.1f}MB {size:>9s}")


if __name__ == "__main__":
    main()
