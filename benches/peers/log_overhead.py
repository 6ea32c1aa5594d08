#!/usr/bin/env python3
"""What the MCAP log costs `flexarm run` on the linear backend (whole-process wall times; not
run in CI).

    cargo build --release -p flexarm
    python3 benches/peers/log_overhead.py scenes/paper.toml --runs 15
    python3 benches/peers/log_overhead.py scenes/paper.toml --runs 5 --duration-s 600

Runs the scene with `--no-log` (the same-run baseline: the simulation alone, which keeps
every sample in memory instead of streaming it) and with each log variant, interleaved run by
run so that a change of machine load hits every variant alike. The output folder of each
variant is emptied before each run (outside the timing), so replacing last run's file is not
counted. Prints per variant the median and minimum wall time, the ratio of the medians to
`--no-log` and the size of the MCAP file. `--duration-s` runs a copy of the scene with its
`[sim] duration_s` replaced.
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
    "protobuf, none (default)": [],
    "protobuf, zstd": ["--log-compression", "zstd"],
    "json, none": ["--log-encoding", "json"],
    "json, zstd": ["--log-encoding", "json", "--log-compression", "zstd"],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("--runs", type=int, default=9)
    ap.add_argument("--flexarm", default="target/release/flexarm")
    ap.add_argument("--duration-s", type=float, help="replace the scene's [sim] duration_s")
    args = ap.parse_args()
    if not os.path.exists(args.flexarm):
        sys.exit(f"{args.flexarm} not found: cargo build --release -p flexarm")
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
    times = {k: [] for k in VARIANTS}
    sizes = {}
    try:
        for _ in range(args.runs):
            for i, (name, flags) in enumerate(VARIANTS.items()):
                out = os.path.join(root, str(i))
                shutil.rmtree(out, ignore_errors=True)
                cmd = [args.flexarm, "run", scene, "--backend", "linear", "--out", out]
                t = time.perf_counter()
                subprocess.run(cmd + flags, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
                times[name].append(time.perf_counter() - t)
                logs = [f for f in os.listdir(out) if f.endswith(".mcap")] if os.path.isdir(out) else []
                if logs:
                    sizes[name] = sum(os.path.getsize(os.path.join(out, f)) for f in logs)
    finally:
        shutil.rmtree(root, ignore_errors=True)
    base = statistics.median(times["no-log"])
    print(f"{'variant':26s} {'median':>9s} {'min':>9s} {'vs no-log':>10s} {'file':>9s}")
    for name, ts in times.items():
        med = statistics.median(ts)
        size = f"{sizes[name] / 1e6:.2f} MB" if name in sizes else "-"
        print(f"{name:26s} {med * 1e3:7.1f}ms {min(ts) * 1e3:7.1f}ms {med / base:9.2f}x {size:>9s}")


if __name__ == "__main__":
    main()
