#!/usr/bin/env python3
"""Speed of MoorDyn on feedtrack's dynamics problem, and (optionally) of feedtrack on the same one.

    pip install moordyn==2.7.2 numpy
    python3 tools/bench_dynamics_moordyn.py
    python3 tools/bench_dynamics_moordyn.py --feedtrack "target/release/feedtrack solve simulate"
    python3 tools/bench_dynamics_moordyn.py --duration 60 --request-out /tmp/req.json

The problem: the fast-like cabin without backstays, in air, at the zenith (the model of
tools/moordyn_reference.py: N = 30 segments per cable, dtM = 1e-4 s, RK2, zeta = 0.8), for
--duration s (600) of simulated time with the winch schedule of the reference's ramp case,
extended: cable 1 (k = 0) hauled in 0.5 m linearly over t = 5..25 s, then held to the end. Body
pose read every 0.1 s (the output step). Prints wall-clock seconds of MoorDyn's Init (its IC
solver; TmaxIC = 120 s) and of the run, and the real-time factor (simulated / wall seconds).

--feedtrack CMD: also runs CMD (split like a shell would, no shell) with this request on stdin
    {"system": <system json>, "duration_s": 600, "output_step_s": 0.1,
     "winches": {"t_s": [...], "unstretched_lengths_m": [[6 numbers], ...]}}
(lengths linear between knots, held after the last) and prints its wall time (stdout discarded,
its size reported) and the ratio MoorDyn run / feedtrack. One process at a time.
"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import moordyn_reference as ref  # noqa: E402


def schedule(L, duration):
    """Knots of the ramp case, held after the last knot (t = 25 s) to the end of the run."""
    L2 = np.array(L, float).copy()
    L2[0] -= 0.5
    return [0.0, 5.0, 25.0], [list(map(float, L)), list(map(float, L)), L2.tolist()]


def request(duration, ts, Ls):
    return {"system": ref.system_wire(), "duration_s": float(duration), "output_step_s": 0.1,
            "winches": {"t_s": ts, "unstretched_lengths_m": Ls}}


def run_moordyn(L, p, R, ts, Ls, duration, dt_out=0.1):
    t0 = time.perf_counter()
    md = ref.MD(L, p, R)
    t_init = time.perf_counter() - t0
    md.t = 0.0
    n = int(round(duration / dt_out))
    t1 = time.perf_counter()
    last = None
    for k in range(n):
        Lk, v = ref.schedule_value(ts, Ls, k * dt_out + 1e-12)
        md.set_lengths(Lk, v)
        md.step(dt_out)
        last = md.pose()
    t_run = time.perf_counter() - t1
    md.close()
    return t_init, t_run, last


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--feedtrack", metavar="CMD", help="command reading the request on stdin")
    ap.add_argument("--request-out", metavar="FILE", help="write the request JSON there")
    ap.add_argument("--skip-moordyn", action="store_true")
    a = ap.parse_args()

    _, p, R = ref.poses()["a"]
    L, _, _ = ref.inverse_lengths(p, R)
    ts, Ls = schedule(L, a.duration)  # noqa
    req = request(a.duration, ts, Ls)
    if a.request_out:
        with open(a.request_out, "w") as f:
            json.dump(req, f)
        print(f"request written to {a.request_out}")

    t_md = None
    if not a.skip_moordyn:
        t_init, t_md, (pos, q) = run_moordyn(L, p, R, ts, Ls, a.duration)
        print(f"MoorDyn 2.7.2 (N = {ref.N_SEG}, dtM = {ref.DT_M:g} s, RK2): init {t_init:.2f} s, "
              f"{a.duration:g} s simulated in {t_md:.2f} s wall: real-time factor "
              f"{a.duration / t_md:.2f}x")
        print(f"  final body position {np.round(pos, 5).tolist()} m")
    if a.feedtrack:
        cmd = shlex.split(a.feedtrack)
        t0 = time.perf_counter()
        try:
            out = subprocess.run(cmd, input=json.dumps(req).encode(), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, check=False)
        except FileNotFoundError as e:
            print(f"feedtrack: cannot run {cmd[0]!r}: {e}")
            return 2
        t_ft = time.perf_counter() - t0
        if out.returncode != 0:
            print(f"feedtrack: exit {out.returncode} after {t_ft:.2f} s: "
                  f"{out.stderr.decode(errors='replace')[-2000:]}")
            return 1
        print(f"feedtrack ({a.feedtrack}): {t_ft:.2f} s wall (incl. process start), "
              f"real-time factor {a.duration / t_ft:.2f}x, {len(out.stdout)} bytes out")
        if t_md is not None:
            print(f"ratio MoorDyn / feedtrack wall time: {t_md / t_ft:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
