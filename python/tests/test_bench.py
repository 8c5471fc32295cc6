"""Speed of `feedtrack.inverse` on 100 000 poses, printed (a benchmark, not a timed test:
nothing here asserts a time), beside MoorPy in the same run.

MoorPy has no inverse problem (pose → unstretched lengths that balance the body): what it can
do at a pose is evaluate the cable forces on the body for given lengths (each line's catenary,
`Body.getForces`), which is one residual evaluation of an inverse Newton loop — a lower bound
on any MoorPy-based inverse solver. It is timed on the same fast-like cabin at feedtrack's
answers, and the net force it finds there is checked (MoorPy's catenary agrees that the
lengths hold the cabin). Skipped with a note when MoorPy is not installed.
"""

import os
import time

import numpy as np
import pytest

import feedtrack as ft
from test_identities import cap

N = 100_000


def report(capsys, text):
    with capsys.disabled():
        print(f"\n[bench] {text}")


def cpu_s():
    t = os.times()
    return t.user + t.system


def best_of(f, rounds=3):
    """(best wall s, median wall s, the answer); the CPU seconds of every thread of the best
    round in LAST_CPU_S (on a machine shared with other builds, wall time includes waiting)."""
    global LAST_CPU_S
    times = []
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), cpu_s()
        out = f()
        times.append((time.perf_counter() - t0, cpu_s() - c0))
    LAST_CPU_S = min(times)[1]
    walls = sorted(t for t, _ in times)
    return walls[0], walls[len(walls) // 2], out


LAST_CPU_S = 0.0


def cpu_bound():
    """What the best round's CPU time allows on this machine's cores were they all free
    (cores / CPU seconds a pose over all threads): a bound derived from the measured CPU time,
    not a wall time (on a shared machine the wall time includes waiting for the cores)."""
    cores = os.cpu_count() or 1
    return f"{cores / (LAST_CPU_S / N) / 1e3:.0f} k/s CPU-bound on {cores} free cores"


# 100 000 poses over the focal cap to 30° from the zenith, raster ordered: every one has an
# equilibrium (beyond ~35° some have none, and a refusal is only given after the whole cold
# search, tens of ms each).
POSES = cap(250, 400, 30.0)


def test_bench_inverse_100k(capsys):
    assert len(POSES) == N
    best, median, out = best_of(lambda: ft.inverse("fast-like", POSES, verdicts=False))
    assert (out["status"] == "solved").all()
    report(capsys, f"feedtrack.inverse fast-like, {N} poses, verdicts=False (lengths, tensions, "
                   f"anchor forces): best {best * 1e3:.0f} ms = {N / best / 1e3:.0f} k solves/s, "
                   f"median {median * 1e3:.0f} ms = {N / median / 1e3:.0f} k/s; CPU {LAST_CPU_S / N * 1e6:.2f} "
                   f"µs a pose over all threads ({cpu_bound()}), load average "
                   f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    best, median, judged = best_of(lambda: ft.inverse("fast-like", POSES))
    np.testing.assert_array_equal(judged["unstretched_length_m"], out["unstretched_length_m"])
    ok = int((judged["status"] == "ok").sum())
    report(capsys, f"feedtrack.inverse fast-like, {N} poses, every verdict (as POST /inverse): "
                   f"best {best * 1e3:.0f} ms = {N / best / 1e3:.0f} k solves/s, median "
                   f"{median * 1e3:.0f} ms = {N / median / 1e3:.0f} k/s; CPU "
                   f"{LAST_CPU_S / N * 1e6:.2f} µs a pose over all threads ({cpu_bound()}; {ok} ok, {N - ok} "
                   f"with a verdict broken), load average {os.getloadavg()[0]:.1f}")


def test_bench_beside_moorpy(capsys):
    mp = pytest.importorskip("moorpy")
    sysd = ft.system("fast-like")
    pos = cap(10, 20, 30.0)
    inv = ft.inverse("fast-like", pos)
    g = sysd["gravity_m_s2"]
    ms = mp.System(depth=2000, g=g)
    c0 = sysd["cables"][0]
    rho = c0["weight_n_per_m"] / g
    ms.lineTypes["c"] = dict(name="c", d_vol=0.0, w=c0["weight_n_per_m"], m=rho, EA=c0["ea_n"],
                             material="steel", d_nom=0.04, MBL=1e7, Cd=1.2, CdAx=0.2, Ca=1,
                             CaAx=0)
    ms.addBody(0, [0, 0, pos[0][2], 0, 0, 0], m=sysd["body"]["mass_kg"], v=0)
    body = ms.bodyList[0]
    for c in sysd["cables"]:
        ms.addPoint(1, c["anchor_m"])
        ms.addPoint(1, [0, 0, 0])
        pid = len(ms.pointList)
        body.attachPoint(pid, c["attachment_m"])
        ms.addLine(300.0, "c", pointA=pid - 1, pointB=pid)
    ms.initialize()

    def moorpy_forces(i, tol):
        for line, length in zip(ms.lineList, inv["unstretched_length_m"][i]):
            line.setL(length)
        body.setPosition([*pos[i], 0, 0, 0])
        for line in ms.lineList:
            line.staticSolve(tol=tol)
        return body.getForces()

    weight = sysd["body"]["mass_kg"] * g
    worst = max(np.linalg.norm(moorpy_forces(i, 1e-8)[:3]) for i in range(len(pos)))
    # MoorPy's catenary at feedtrack's lengths: the cabin is in balance to a small fraction of
    # its weight (the two catenaries agree to 1e-6, README).
    assert worst < 1e-4 * weight, worst
    # Timed at MoorPy's default catenary tolerance (1e-4 m), its usual setting.
    reps = 3
    t0 = time.perf_counter()
    for _ in range(reps):
        for i in range(len(pos)):
            moorpy_forces(i, 1e-4)
    m_us = (time.perf_counter() - t0) / (reps * len(pos)) * 1e6
    best, _, _ = best_of(lambda: ft.inverse("fast-like", POSES, verdicts=False))
    f_us = best / N * 1e6
    report(capsys, f"MoorPy one force "
                   f"evaluation at a pose (6 catenaries at its default 1e-4 m + Body.getForces): {m_us:.0f} µs; "
                   f"feedtrack.inverse whole solve (verdicts=False, 100 000 poses): {f_us:.2f} µs "
                   f"per pose (wall, every core) "
                   f"— ratio {m_us / f_us:.0f}× (worst MoorPy net force at feedtrack's lengths "
                   f"{worst:.2e} N of a {weight:.0f} N weight)")
