#!/usr/bin/env python3
"""Speed of the tangent stiffness: feedtrack's `fast-like-modes` bench case (stiffness, mass
matrix and all six modes at a solved pose) against MoorPy's analytic `getSystemStiffnessA`
(stiffness only) on the same fast-like body, in one run, as a ratio.

    pip install moorpy==1.3.0 && cargo build --release && python3 tools/bench_modes_moorpy.py

Timing is wall-clock on this machine; MoorPy is timed in this Python process, feedtrack by its
own `feedtrack bench` (the median of 10 ms batches).
"""
import json
import os
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from stiffness_moorpy import build  # noqa: E402

ms, _, _, _ = build(30000.0, 9.0, 1.8e8, [318.0, 322.0, 325.0, 321.0, 317.0, 319.0], -150.0)
ms.getSystemStiffnessA()
n, t0 = 0, time.perf_counter()
while time.perf_counter() - t0 < 2.0:
    ms.getSystemStiffnessA()
    n += 1
moorpy_us = (time.perf_counter() - t0) / n * 1e6
exe = os.environ.get("FEEDTRACK", "target/release/feedtrack")
line = subprocess.run([exe, "bench", "--case", "fast-like-modes", "--json", "--seconds", "2"],
                      capture_output=True, text=True, check=True).stdout
ours_us = json.loads(line)["median_ns"] / 1e3
print(f"MoorPy getSystemStiffnessA (stiffness only)      {moorpy_us:10.1f} µs")
print(f"feedtrack fast-like-modes (stiffness + 6 modes)  {ours_us:10.3f} µs")
print(f"ratio                                            {moorpy_us / ours_us:10.0f} ×")
