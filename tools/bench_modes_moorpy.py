#!/usr/bin/env python3
"""Speed of the tangent stiffness: feedtrack's `fast-like-modes` bench case (stiffness, mass
matrix and all six modes at a solved pose) against MoorPy's analytic `getSystemStiffnessA`
(stiffness only) on the same fast-like body, as a ratio.

    pip install moorpy==1.3.0 && cargo build --release && python3 tools/bench_modes_moorpy.py

The two are timed in alternating rounds (MoorPy in this Python process, feedtrack by its own
`feedtrack bench`, the median of 10 ms batches), so that both see the machine in the same state;
each round gives a ratio, and the median round is reported with the spread. `--rounds N` and
`--seconds S` (per side and round) change the defaults (9 rounds of 0.5 s).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from stiffness_moorpy import build  # noqa: E402

ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
ap.add_argument("--rounds", type=int, default=9)
ap.add_argument("--seconds", type=float, default=0.5)
args = ap.parse_args()

ms, _, _, _ = build(30000.0, 9.0, 1.8e8, [318.0, 322.0, 325.0, 321.0, 317.0, 319.0], -150.0)
ms.getSystemStiffnessA()
exe = os.environ.get("FEEDTRACK", "target/release/feedtrack")


def moorpy_us(seconds):
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        ms.getSystemStiffnessA()
        n += 1
    return (time.perf_counter() - t0) / n * 1e6


def feedtrack_us(seconds):
    line = subprocess.run(
        [exe, "bench", "--case", "fast-like-modes", "--json", "--seconds", str(seconds)],
        capture_output=True, text=True, check=True).stdout
    return json.loads(line)["median_ns"] / 1e3


rounds = []
for _ in range(args.rounds):
    m, f = moorpy_us(args.seconds), feedtrack_us(args.seconds)
    rounds.append((m / f, m, f))
rounds.sort()
ratio, m, f = rounds[len(rounds) // 2]
print(f"MoorPy getSystemStiffnessA (stiffness only)      {m:10.1f} µs  (median round)")
print(f"feedtrack fast-like-modes (stiffness + 6 modes)  {f:10.3f} µs  (same round)")
print(f"ratio                                            {ratio:10.0f} ×  "
      f"(rounds {rounds[0][0]:.0f}–{rounds[-1][0]:.0f} ×, {args.rounds} rounds)")
print(f"fastest of each: MoorPy {min(r[1] for r in rounds):.1f} µs, "
      f"feedtrack {min(r[2] for r in rounds):.3f} µs")
