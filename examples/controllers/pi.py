#!/usr/bin/env python3
"""A PI controller for flexarm's external-controller protocol, version 1 (standard library only).

    u[k]   = kp (b r[k] - y[k]) + I[k]
    I[k+1] = I[k] + ki dt (r[k] - y[k])

the same discretisation as flexarm's `kind = "pid"` with kd = 0 and no limit, so both give
the same torques to the last bit.  Protocol (docs/external-controllers.md):

    < flexarm 1 dt_s=<dt> controller=<name> inputs=t_s,r,y outputs=u
    > flexarm-controller 1
    < <t_s> <r> <y>        > <u>          (one line per sample)
    < reset                > ok
    < end                  (exit 0)

Usage: python3 pi.py [--kp KP] [--ki KI] [--b B]
"""
import argparse
import sys


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kp", type=float, default=0.1)
    ap.add_argument("--ki", type=float, default=0.05)
    ap.add_argument("--b", type=float, default=1.0)
    args = ap.parse_args()

    hello = sys.stdin.readline().split()
    if len(hello) < 2 or hello[0] != "flexarm" or hello[1] != "1":
        print(f"pi.py: unsupported hello {hello!r}", file=sys.stderr)
        return 1
    fields = dict(f.split("=", 1) for f in hello[2:] if "=" in f)
    dt = float(fields["dt_s"])
    kp, kp_b, ki_dt = args.kp, args.kp * args.b, args.ki * dt
    sys.stdout.write("flexarm-controller 1\n")
    sys.stdout.flush()

    integral = 0.0
    for line in sys.stdin:
        words = line.split()
        if words == ["end"]:
            return 0
        if words == ["reset"]:
            integral = 0.0
            sys.stdout.write("ok\n")
            sys.stdout.flush()
            continue
        _t, r, y = (float(w) for w in words)
        u = kp_b * r - kp * y + integral
        integral = integral + ki_dt * (r - y)
        sys.stdout.write(repr(u) + "\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
