#!/usr/bin/env python3
"""Baseline for `feedtrack bench`: the same fast-like inverse problem solved with scipy's fsolve.

It takes the fast-like system and the bench's tracking arc from the feedtrack binary itself
(`feedtrack presets fast-like`, `feedtrack solve trajectory`), solves the same 18 equations per
sample (6 balance + 2 closures per cable, unknowns H, V, L0 of 6 elastic cables) with
scipy.optimize.fsolve warm-started from the previous sample, checks that both agree, then runs
`feedtrack bench --case fast-like-inverse` in the same run and prints the ratio.

    pip install numpy scipy
    cargo build --release
    python3 bench/fsolve_baseline.py [--binary target/release/feedtrack] [--samples 300]
"""
import argparse
import json
import subprocess
import time

import numpy as np
from scipy.optimize import fsolve


def closure(h, v, l, w, c):
    """x(L0), z(L0) of an elastic catenary (physics.md)."""
    v1 = v + w * l
    x = h * l * c + h / w * (np.arcsinh(v1 / h) - np.arcsinh(v / h))
    z = (v * l + 0.5 * w * l * l) * c + (np.hypot(h, v1) - np.hypot(h, v)) / w
    return x, z


def quat_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--binary", default="target/release/feedtrack")
    ap.add_argument("--samples", type=int, default=300)
    args = ap.parse_args()

    preset = json.loads(subprocess.run([args.binary, "presets", "fast-like"], check=True,
                                       capture_output=True, text=True).stdout)
    sysj = preset["system"]
    # The bench's arc: azimuth 150°, zenith 5° → 35° at 15°/h, one sample per second.
    req = {"preset": "fast-like", "trajectory": {"type": "focal_arc", "azimuth_deg": 150,
           "zenith_start_deg": 5, "zenith_end_deg": 35, "duration_s": args.samples - 1, "step_s": 1}}
    # (duration shortened to the samples timed; the rate is set by the full arc below)
    req["trajectory"]["zenith_end_deg"] = 5 + 30 * (args.samples - 1) / 7200
    traj = json.loads(subprocess.run([args.binary, "solve", "trajectory"], input=json.dumps(req),
                                     check=True, capture_output=True, text=True).stdout)

    g = sysj["gravity_m_s2"]
    m = sysj["body"]["mass_kg"]
    inertia = np.array(sysj["body"]["inertia_kg_m2"])
    cables = sysj["cables"]
    anchors = np.array([c["anchor_m"] for c in cables])
    attach = np.array([c["attachment_m"] for c in cables])
    w = np.array([c["weight_n_per_m"] for c in cables])
    comp = np.array([1.0 / c["ea_n"] for c in cables])

    def equations(xx, p, rot, acc, om, alpha):
        h, v, l = xx[0:6], xx[6:12], xx[12:18]
        r = attach @ rot.T
        pts = p + r
        d = anchors - pts
        span = np.hypot(d[:, 0], d[:, 1])
        u = np.column_stack([d[:, 0] / span, d[:, 1] / span, np.zeros(6)])
        f = u * h[:, None] + np.outer(v, [0, 0, 1])
        iw = rot @ inertia @ rot.T
        force = f.sum(0) + m * (np.array([0, 0, -g]) - acc)
        moment = np.cross(r, f).sum(0) - (iw @ alpha + np.cross(om, iw @ om))
        x, z = closure(h, v, l, w, comp)
        return np.concatenate([force / (m * g), moment / (m * g), x - span, z - d[:, 2]])

    samples = traj["samples"]
    first = samples[0]["cables"]
    guess = np.array([c["horizontal_tension_n"] for c in first] + [c["vertical_force_body_n"] for c in first]
                     + [c["unstretched_length_m"] for c in first]) * (1 + 1e-3)
    worst = 0.0
    times = []
    for s in samples:
        p = np.array(s["pose"]["position_m"])
        rot = quat_matrix(s["pose"]["orientation"]["quaternion_wxyz"])
        mo = s["motion"]
        args_ = (p, rot, np.array(mo["acceleration_m_s2"]), np.array(mo["angular_velocity_rad_s"]),
                 np.array(mo["angular_acceleration_rad_s2"]))
        t0 = time.perf_counter()
        sol, info, ier, msg = fsolve(equations, guess, args=args_, full_output=True, xtol=1e-12)
        times.append(time.perf_counter() - t0)
        if ier != 1:
            raise SystemExit(f"fsolve failed at t={s['t_s']}: {msg}")
        guess = sol
        ours = np.array([c["unstretched_length_m"] for c in s["cables"]])
        worst = max(worst, float(np.abs(sol[12:18] - ours).max()))
    fs = float(np.median(times))
    bench = json.loads(subprocess.run([args.binary, "bench", "--json", "--case", "fast-like-inverse"],
                                      check=True, capture_output=True, text=True).stdout.splitlines()[0])
    ours_s = 1.0 / bench["solves_per_s"]
    print(json.dumps({
        "case": "fast-like-inverse",
        "samples": len(samples),
        "fsolve_median_s": fs,
        "fsolve_solves_per_s": 1.0 / fs,
        "feedtrack_median_s": ours_s,
        "feedtrack_solves_per_s": bench["solves_per_s"],
        "ratio": fs / ours_s,
        "max_length_difference_m": worst,
    }, indent=1))


if __name__ == "__main__":
    main()
