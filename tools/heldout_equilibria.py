#!/usr/bin/env python3
"""Held-out equilibria for issue 20 (refusals, branches, saddles), from an independent model.

    pip install numpy moorpy==1.3.0
    python3 tools/heldout_equilibria.py inverse   # -> solver/tests/data/heldout_inverse.json  (~10 min of CPU; 26 min wall on a busy machine)
    python3 tools/heldout_equilibria.py forward   # -> solver/tests/data/heldout_forward_all.json (~2 min)
    python3 tools/heldout_equilibria.py check     # MoorPy cross-check of the cable model (prints)

One core, numpy only, deterministic (numpy's PCG64 with fixed seeds). The mechanics are in
``tools/heldout_model.py`` (the elastic catenary and the rigid body's static balance, written from
docs/physics.md; no code shared with the Rust solver); the cable closure is checked against NREL
MoorPy's ``Catenary.catenary`` by ``check`` (and the result is stored in each file's ``method``).

Systems (stored in feedtrack's wire format, as ``feedtrack presets fast-like`` prints them):
* ``fast-like``: the preset.
* ``heavy``: ``heavy()`` of solver/tests/verdicts.rs: fast-like with a 690 kg body (inertia
  diag(8e3, 8e3, 1.4e4)), cables 14.6 N/m, EA = 5e7 N, no tension limits, no reflector (backstays
  of 200 m kept, as verdicts.rs keeps them).
* ``heavy-rigid``: ``heavy`` with inextensible cables (``ea_n`` null).

``inverse``: poses, and for each every all-tension inverse solution found by a many-start search:
Newton (backtracking line search, |step in log H| <= 1) on the 6 balance equations in
y_i = log H_i, each cable's (V_i, L0_i) following from its closure at H_i; starts: the source
equilibrium's H (when the pose came from lengths), the straight-chord estimate's H where positive,
and ``INV_STARTS`` starts with log H_i uniform in [log(w x0_i/20), log(20 m g + 40 w x0_i)].
Converged: scaled wrench residual |(F, M/ell)| / (m g) < 1e-12. Solutions are the same when every
L0 agrees to 1e-7 relative (+1e-6 m). Each solution carries L0, H, V at the body, the smallest
tension along each cable (H when V < 0 < V + w L0, else the smaller end tension), stability at fixed
lengths (positive-definite tangent stiffness, by central differences of the restoring wrench,
steps 1e-3 m / 1e-3/ell rad, symmetrised, eigenvalues of S K S with S = diag(1,1,1,1/ell,...),
ell = largest attachment radius; a backstay Lb keeps L0 - (Lb/EA) T_anchor fixed, as feedtrack's
stiffness models it) and ``taut``: the least total L0.
  (a) ``heavy``: lengths (the issue's example tried first) L0_i = U(0.4, 2.2) x home L0_i; the
      forward equilibrium (from 8 starts around the home pose) with the closest stable pose to home
      is kept when stable: up to 81 poses (58 with the stored seed: 58 of
      480 sets had a stable equilibrium reached from home).
  (b) ``fast-like``: 46 poses in a box around the focal cap: focal_pose(az U(0, 360), zenith
      U(0, 42) deg), position offset U(-10, 10) m per axis, extra rotation vector U(-5, 5) deg per
      axis; kept when an all-tension solution exists.
  (c) ``heavy-rigid``: 12 poses (random in x, y U(-120, 120), z U(-230, -90), tilt/yaw U(-8, 8) deg
      per axis) that have at least two all-tension solutions, one of them with a cable longer than
      three times its chord (a long branch).

``forward``: 8 length sets, each with every equilibrium found from ``FWD_STARTS`` random starts
(position in a box around the anchors, yaw U(-180, 180), tilt up to 60 deg; 15 % uniformly random
rotations) plus 48 structured ones (yaw every 15 deg, incl. 150 deg, level and tilted 25 deg), by
damped Newton on the 6 pose unknowns (each cable solved exactly from its length at each pose).
Deduped to 1e-5 m and 1e-6 rad. Each: pose (position, quaternion [w, x, y, z], world-from-body, as
feedtrack's wire ``quaternion_wxyz``), tilt, per-cable H/V/min tension, all_tension (always true:
the catenary model has H > 0), stiffness eigenvalues, negative count, stable/saddle, upright (tilt
< 90 deg: a flipped cabin is also an equilibrium of the model).
"""
import copy
import json
import os
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from heldout_model import Model, matrix_to_quat, quat_to_matrix, rotvec_to_matrix  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "solver", "tests", "data")
INV_STARTS = 150
FWD_STARTS = 1500
ISSUE_HEAVY = [716.6158, 323.2904, 275.8834, 193.1418, 129.2733, 219.0994]


# ------------------------------------------------------------------ systems (wire format)
def fast_like_wire():
    """The fast-like preset, written out from its documented numbers (presets.rs /
    `feedtrack presets fast-like`)."""
    g = 9.80665
    mass, r_cab, h_cab = 30000.0, 6.5, 4.0
    ixx = mass * (3 * r_cab**2 + h_cab**2) / 12
    izz = 0.5 * mass * r_cab**2
    cables = []
    for k in range(6):
        az = np.radians(90 + 60 * k)
        azb = az + (1 if k % 2 == 0 else -1) * np.radians(40.0)
        cables.append({
            "anchor_m": [300 * np.cos(az), 300 * np.sin(az), -20.0],
            "attachment_m": [r_cab * np.cos(azb), r_cab * np.sin(azb), 0.0],
            "weight_n_per_m": 9.0 * g, "ea_n": 1.8e8,
            "tension_limits_n": [20000.0, 800000.0], "backstay_length_m": 200.0})
    rf = 300 * (1 - 0.4611)
    return {
        "name": "fast-like", "description": "the fast-like preset", "gravity_m_s2": g,
        "body": {"mass_kg": mass, "inertia_kg_m2": [[ixx, 0, 0], [0, ixx, 0], [0, 0, izz]]},
        "cables": cables,
        "reflector": {"radius_m": 300.0, "aperture_m": 500.0, "focal_ratio": 0.4611,
                      "center_m": [0.0, 0.0, 0.0], "max_zenith_deg": 40.0, "max_tilt_deg": 14.0,
                      "clearance_m": 5.0, "ground_z_m": -float(np.sqrt(300.0**2 - 250.0**2))},
        "site": {"latitude_deg": 25.6529, "longitude_deg": 106.8566, "height_m": 1110.0},
        "home_pose": {"position_m": [0.0, 0.0, -rf],
                      "orientation": {"quaternion_wxyz": [1.0, 0.0, 0.0, 0.0]}},
    }


def heavy_wire(rigid=False):
    s = copy.deepcopy(fast_like_wire())
    s["name"] = "heavy-rigid" if rigid else "heavy"
    s["description"] = ("heavy() of solver/tests/verdicts.rs" +
                        (", inextensible cables (ea_n null)" if rigid else ""))
    s["body"] = {"mass_kg": 690.0, "inertia_kg_m2": [[8e3, 0, 0], [0, 8e3, 0], [0, 0, 1.4e4]]}
    for c in s["cables"]:
        c["weight_n_per_m"] = 14.6
        c["ea_n"] = None if rigid else 5e7
        del c["tension_limits_n"]
    del s["reflector"]
    return s


def focal_pose(az, zen, rf=300 * (1 - 0.4611), max_tilt=np.radians(14.0)):
    """Reflector::focal_pose: position -rf s, tilt min(zen, 14 deg) about z x s."""
    s = np.array([np.sin(zen) * np.sin(az), np.sin(zen) * np.cos(az), np.cos(zen)])
    p = -s * rf
    axis = np.cross([0, 0, 1.0], s)
    if np.linalg.norm(axis) < 1e-12:
        return p, np.eye(3)
    return p, rotvec_to_matrix(axis / np.linalg.norm(axis) * min(zen, max_tilt))


# ------------------------------------------------------------------ helpers
def tilt_deg(R):
    return float(np.degrees(np.arccos(np.clip(R[2, 2], -1, 1))))


def min_tension(m, H, V, L):
    """Smallest tension along each cable: H when the lowest point is inside the span."""
    va = V + m.w * L
    t_ends = np.minimum(np.hypot(H, V), np.hypot(H, va))
    return np.where((V < 0) & (va > 0), H, t_ends)


def chord_start(m, p, R):
    """log H of the straight-chord estimate (massless cables, half of each cable's weight at each
    end), or None when some H <= 0."""
    r, u, x0, h = m.geometry(p, R)
    d = np.column_stack([u[:, 0] * x0, u[:, 1] * x0, h])
    L = np.linalg.norm(d, axis=1)
    e = d / L[:, None]
    A = np.vstack([e.T, np.cross(r, e).T])
    load = np.concatenate([[0, 0, m.weight + 0.5 * np.sum(m.w * L)], np.zeros(3)])
    # The half weights hang at the attachments: sum r_i x t_i e_i = sum r_i x (0, 0, w L/2).
    load[3:] = np.cross(r, np.column_stack([np.zeros(6), np.zeros(6), 0.5 * m.w * L])).sum(0)
    try:
        t = np.linalg.solve(A, load)
    except np.linalg.LinAlgError:
        return None
    H = t * x0 / L
    return np.log(H) if np.all(H > 0) else None


def stability(m, p, R, L):
    for step in (1e-3, 1e-4, 1e-2):
        K, ev = m.fd_stiffness(p, R, np.asarray(L, float), step_m=step)
        if np.all(np.isfinite(ev)):
            break
    else:
        raise ValueError("no finite stiffness")
    neg = int(np.sum(ev < 0))
    return {"stable": neg == 0, "negative_eigenvalues": neg,
            "eigenvalues_n_per_m": [float(x) for x in ev]}


def solutions_of(m, p, R, rng, source_y=None):
    extra = []
    if source_y is not None:
        extra.append(source_y)
    cy = chord_start(m, p, R)
    if cy is not None:
        extra.append(cy)
    q = matrix_to_quat(R)
    sols, nconv = m.inverse_all(p, q, INV_STARTS, rng, extra_y=np.array(extra) if extra else ())
    out = []
    for k, s in enumerate(sols):
        st = stability(m, p, R, s["L"])
        tmin = min_tension(m, s["H"], s["V"], s["L"])
        out.append({
            "taut": k == 0,
            "total_length_m": float(s["L"].sum()),
            "unstretched_lengths_m": [float(x) for x in s["L"]],
            "horizontal_tension_n": [float(x) for x in s["H"]],
            "vertical_force_body_n": [float(x) for x in s["V"]],
            "tension_min_n": [float(x) for x in tmin],
            "min_tension_n": float(tmin.min()),
            **st,
        })
    return out, nconv


def pose_json(p, R):
    return {"position_m": [float(x) for x in p],
            "orientation": {"quaternion_wxyz": [float(x) for x in matrix_to_quat(R)]}}


def random_rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return np.array([quat_to_matrix(x) for x in q])


# ------------------------------------------------------------------ inverse
def heavy_sources(m, home_p, home_L, rng, n_sets=480, per_set=4):
    """Random length sets (the issue's example first) and, for each, the stable equilibrium
    nearest home among those reached from per_set starts around home (one batched search)."""
    sets = [np.array(ISSUE_HEAVY)] + [home_L * rng.uniform(0.4, 2.2, 6) for _ in range(n_sets - 1)]
    S = n_sets * per_set
    L0 = np.repeat(np.array(sets), per_set, 0)
    p = np.repeat(home_p[None], S, 0) + rng.uniform(-20, 20, (S, 3))
    yaw = rng.uniform(-0.4, 0.4, S)
    p[::per_set], yaw[::per_set] = home_p, 0.0
    R = rotvec_to_matrix(np.column_stack([np.zeros(S), np.zeros(S), yaw]))
    pp, RR, H, V, ok = m.forward_newton(p, R, L0)
    out = []
    for k in range(n_sets):
        idx = [i for i in range(k * per_set, (k + 1) * per_set) if ok[i]]
        idx.sort(key=lambda i: np.linalg.norm(pp[i] - home_p))
        for i in idx:
            try:
                st = stability(m, pp[i], RR[i], sets[k])
            except ValueError:
                continue
            if st["stable"]:
                out.append((sets[k], pp[i], RR[i], H[i]))
                break
    return out


def gen_inverse():
    t0 = time.time()
    rng = np.random.default_rng(20)
    heavy, fast, rigid = heavy_wire(), fast_like_wire(), heavy_wire(True)
    mh, mf, mr = Model(heavy), Model(fast), Model(rigid)
    home = np.array([0, 0, -300 * (1 - 0.4611)])
    home_sols, _ = mh.inverse_all(home, np.array([1, 0, 0, 0.0]), 50, rng)
    home_L = home_sols[0]["L"]
    cases = []

    # (a) heavy, from widely spread random lengths.
    sources = heavy_sources(mh, home, home_L, rng)
    print(f"(a) {len(sources)} stable sources, {time.time() - t0:.0f} s", file=sys.stderr)
    for L0, p, R, H in sources[:81]:
        sols, nconv = solutions_of(mh, p, R, rng, source_y=np.log(H))
        src = [k for k, s in enumerate(sols)
               if np.allclose(s["unstretched_lengths_m"], L0, rtol=1e-7, atol=1e-6)]
        assert src, "the source lengths are not among the inverse solutions"
        cases.append({"group": "heavy-random-lengths", "system": "heavy", "pose": pose_json(p, R),
                      "source_lengths_m": [float(x) for x in L0], "source_solution": src[0],
                      "converged_starts": nconv, "solutions": sols})
    print(f"(a) {time.time() - t0:.0f} s", file=sys.stderr)

    # (b) fast-like, a box around the focal cap.
    while len([c for c in cases if c["group"] == "fast-like-cap-box"]) < 46:
        az, zen = rng.uniform(0, 2 * np.pi), np.radians(rng.uniform(0, 42))
        p, R = focal_pose(az, zen)
        p = p + rng.uniform(-10, 10, 3)
        R = rotvec_to_matrix(np.radians(rng.uniform(-5, 5, 3))) @ R
        sols, nconv = solutions_of(mf, p, R, rng)
        if not sols:
            continue
        cases.append({"group": "fast-like-cap-box", "system": "fast-like", "pose": pose_json(p, R),
                      "box": {"azimuth_deg": float(np.degrees(az)), "zenith_deg": float(np.degrees(zen))},
                      "converged_starts": nconv, "solutions": sols})
    print(f"(b) {time.time() - t0:.0f} s", file=sys.stderr)

    # (c) heavy-rigid: several all-tension solutions, one with a long branch.
    tried = 0
    while len([c for c in cases if c["group"] == "heavy-rigid-branches"]) < 12 and tried < 400:
        tried += 1
        p = np.array([rng.uniform(-120, 120), rng.uniform(-120, 120), rng.uniform(-230, -90)])
        R = rotvec_to_matrix(np.radians(rng.uniform(-8, 8, 3)))
        r, u, x0, h = mr.geometry(p, R)
        chord = np.hypot(x0, h)
        quick, _ = mr.inverse_all(p, matrix_to_quat(R), 40, rng)
        if len(quick) < 2:
            continue
        sols, nconv = solutions_of(mr, p, R, rng)
        if len(sols) < 2 or not any(
                np.any(np.array(s["unstretched_lengths_m"]) > 3 * chord) for s in sols):
            continue
        cases.append({"group": "heavy-rigid-branches", "system": "heavy-rigid",
                      "pose": pose_json(p, R), "converged_starts": nconv, "solutions": sols})
    print(f"(c) {time.time() - t0:.0f} s, {tried} poses tried", file=sys.stderr)

    doc = {
        "about": "Held-out inverse cases for issue 20: every all-tension inverse solution found at "
                 "each pose by an independent many-start search; `taut` marks the least total "
                 "unstretched length. Made by tools/heldout_equilibria.py inverse.",
        "method": {
            "model": "tools/heldout_model.py: elastic catenary (closed-form inextensible start, "
                     "Newton on the elastic closure), rigid-body static balance about the centre "
                     "of mass; numpy only, no code shared with feedtrack",
            "search": f"Newton with backtracking in log H from {INV_STARTS} random starts per pose "
                      "(log H_i uniform in [log(w x0_i/20), log(20 m g + 40 w x0_i)]) plus the "
                      "source equilibrium's H and the straight-chord estimate's H (when positive)",
            "converged": "|(F, M/ell)|/(m g) < 1e-12 (ell = largest attachment radius)",
            "dedupe": "every L0 within 1e-7 relative + 1e-6 m",
            "stability": "central differences of the restoring wrench at fixed lengths (backstay: "
                         "L0 - (Lb/EA) T_anchor fixed), steps 1e-3 m and 1e-3/ell rad, symmetrised; "
                         "eigenvalues of S K S, S = diag(1,1,1,1/ell,1/ell,1/ell), N/m",
            "min_tension": "smallest tension along the cable: H when V < 0 < V + w L0, else the "
                           "smaller end tension",
            "moorpy_check": moorpy_check_summary(),
            "seconds": round(time.time() - t0, 1),
        },
        "systems": {"heavy": heavy, "fast-like": fast, "heavy-rigid": rigid},
        "cases": cases,
    }
    write(os.path.join(DATA, "heldout_inverse.json"), doc)
    n = {g: sum(c["group"] == g for c in cases) for g in
         ("heavy-random-lengths", "fast-like-cap-box", "heavy-rigid-branches")}
    print(f"inverse: {n}, {time.time() - t0:.0f} s", file=sys.stderr)


# ------------------------------------------------------------------ forward
def forward_sets():
    mh = Model(heavy_wire())
    mf = Model(fast_like_wire())
    rng = np.random.default_rng(2020)
    home = np.array([0, 0, -300 * (1 - 0.4611)])
    hl = mh.inverse_all(home, np.array([1, 0, 0, 0.0]), 50, rng)[0][0]["L"]
    p, R = focal_pose(np.radians(200), np.radians(38))
    cap = mf.inverse_all(p, matrix_to_quat(R), 100, rng)[0][0]["L"]
    p2, R2 = focal_pose(np.radians(90), np.radians(20))
    cap2 = mf.inverse_all(p2, matrix_to_quat(R2), 100, rng)[0][0]["L"]
    return [
        ("fast-like", "examples/requests/forward-all.json: six equal lengths", [327.4655] * 6),
        ("fast-like", "examples/requests/forward.json", [320.0, 321.0, 322.0, 323.0, 322.0, 321.0]),
        ("fast-like", "focal pose az 200 deg, zenith 38 deg", list(cap)),
        ("fast-like", "focal pose az 90 deg, zenith 20 deg, lengths +-15 m",
         list(cap2 + rng.uniform(-15, 15, 6))),
        ("heavy", "home pose (six equal lengths)", list(hl)),
        # (The issue's example lengths reach no equilibrium from these starts: its equilibrium,
        # if the rounded lengths have one, lies outside the search's 20 % strain domain.)
        *[("heavy", "home lengths x U(0.4, 2.2), with a stable equilibrium near home",
           list(src[0])) for src in heavy_sources(mh, home, hl, rng, n_sets=40)[:2]],
        ("heavy", "home lengths +- 30 m", list(hl + rng.uniform(-30, 30, 6))),
    ]


def forward_all(m, L0, rng):
    S = FWD_STARTS
    p = np.column_stack([rng.uniform(-120, 120, S), rng.uniform(-120, 120, S),
                         rng.uniform(-280, -60, S)])
    yaw = rng.uniform(-np.pi, np.pi, S)
    tilt = np.radians(rng.uniform(0, 60, S))
    ta = rng.uniform(0, 2 * np.pi, S)
    R = rotvec_to_matrix(np.column_stack([np.cos(ta) * tilt, np.sin(ta) * tilt, np.zeros(S)])) @ \
        rotvec_to_matrix(np.column_stack([np.zeros(S), np.zeros(S), yaw]))
    nrand = int(0.15 * S)
    R[:nrand] = random_rotations(rng, nrand)
    # Structured: yaw every 15 deg (incl. 150), level and tilted 25 deg about x, at the home point.
    ps, Rs = [], []
    for tl in (0.0, 25.0):
        for k in range(24):
            ps.append([0, 0, -161.67])
            Rs.append(rotvec_to_matrix(np.array([0, 0, np.radians(15 * k)])) @
                      rotvec_to_matrix(np.array([np.radians(tl), 0, 0])))
    p = np.vstack([np.array(ps), p])
    R = np.concatenate([np.array(Rs), R])
    pp, RR, H, V, ok = m.forward_newton(p, R, np.asarray(L0, float))
    sols = []
    for i in np.nonzero(ok)[0]:
        same = [s for s in sols if np.linalg.norm(pp[i] - s["p"]) < 1e-5 and
                np.linalg.norm(RR[i] - s["R"]) < 1e-6]
        if same:
            same[0]["hits"] += 1
            continue
        sols.append({"p": pp[i], "R": RR[i], "H": H[i], "V": V[i], "hits": 1})
    return sols, int(ok.sum()), p.shape[0]


def gen_forward():
    t0 = time.time()
    systems = {"heavy": heavy_wire(), "fast-like": fast_like_wire()}
    models = {k: Model(v) for k, v in systems.items()}
    rng = np.random.default_rng(7)
    sets = []
    for name, what, L0 in forward_sets():
        m = models[name]
        sols, nconv, nstarts = forward_all(m, L0, rng)
        eqs = []
        for s in sols:
            st = stability(m, s["p"], s["R"], L0)
            tmin = min_tension(m, s["H"], s["V"], np.asarray(L0))
            eqs.append({
                "pose": pose_json(s["p"], s["R"]),
                "tilt_deg": tilt_deg(s["R"]),
                "upright": tilt_deg(s["R"]) < 90.0,
                "horizontal_tension_n": [float(x) for x in s["H"]],
                "vertical_force_body_n": [float(x) for x in s["V"]],
                "tension_min_n": [float(x) for x in tmin],
                "all_tension": bool(np.all(s["H"] > 0)),
                "starts_reaching_it": s["hits"],
                "kind": "stable" if st["stable"] else "saddle",
                **st,
            })
        eqs.sort(key=lambda e: (not e["stable"], -e["eigenvalues_n_per_m"][0]))
        sets.append({"system": name, "what": what, "unstretched_lengths_m": [float(x) for x in L0],
                     "starts": nstarts, "converged_starts": nconv, "equilibria": eqs})
        print(f"{name} {what}: {len(eqs)} equilibria "
              f"({sum(e['upright'] for e in eqs)} upright, {sum(e['stable'] for e in eqs)} stable), "
              f"{time.time() - t0:.0f} s", file=sys.stderr)
    doc = {
        "about": "Held-out forward cases for issue 20: every equilibrium of each length set found "
                 "by an independent many-start search. Made by tools/heldout_equilibria.py forward.",
        "method": {
            "model": "tools/heldout_model.py (see heldout_inverse.json)",
            "search": f"damped Newton on the pose (every cable solved from its length at each "
                      f"pose) from {FWD_STARTS} random starts (x, y U(-120, 120) m, z U(-280, -60) "
                      "m, yaw U(-180, 180) deg, tilt U(0, 60) deg about a random horizontal axis; "
                      "15 % uniformly random rotations) and 48 structured ones (yaw every 15 deg, "
                      "level and tilted 25 deg, at the home point)",
            "converged": "|(F, M/ell)|/(m g) < 1e-12",
            "dedupe": "positions within 1e-5 m and rotation matrices within 1e-6",
            "stability": "as in heldout_inverse.json; kind: stable (K positive definite) or saddle "
                         "(negative_eigenvalues > 0)",
            "orientation": "quaternion_wxyz, world-from-body (feedtrack's wire convention)",
            "seconds": None,
        },
        "systems": systems,
        "sets": sets,
    }
    doc["method"]["seconds"] = round(time.time() - t0, 1)
    write(os.path.join(DATA, "heldout_forward_all.json"), doc)


# ------------------------------------------------------------------ MoorPy cross-check
def moorpy_check_summary():
    """Largest relative difference of (H, V) against MoorPy's catenary over sample cables."""
    try:
        from moorpy.Catenary import catenary
    except ImportError:
        return "moorpy not installed: not checked"
    rng = np.random.default_rng(5)
    worst = 0.0
    n = 0
    for sysw in (heavy_wire(), fast_like_wire(), heavy_wire(True)):
        m = Model(sysw)
        for _ in range(40):
            x0 = rng.uniform(50, 450, 6)
            h = rng.uniform(-50, 250, 6)
            chord = np.hypot(x0, h)
            L0 = chord * rng.uniform(1.001, 3.0, 6)
            H, V, _ = m.cable_from_length(x0[None], h[None], L0[None])
            for i in range(6):
                ea = 1.0 / m.c[i] if m.c[i] > 0 else 1e15  # inextensible: EA = 1e15 N
                fAH, fAV, fBH, fBV, info = catenary(x0[i], h[i], L0[i], ea, m.w[i], CB=-1e3,
                                                    Tol=1e-12, MaxIter=500)
                # MoorPy's end A is our body end P: fAH = H, fAV = V (checked in both signs'
                # meaning: its fAV is the vertical force at A, up positive, as our V).
                dh = abs(fAH - H[0, i]) / H[0, i]
                dv = abs(fAV - V[0, i]) / max(abs(V[0, i]), H[0, i])
                worst = max(worst, dh, dv)
                n += 1
    return f"{n} cables (random spans, rises, L0 up to 3x the chord; heavy, fast-like, heavy-rigid as EA = 1e15): (H, V) within " \
           f"{worst:.1e} relative of moorpy.Catenary.catenary"


def check():
    print(moorpy_check_summary())


def write(path, doc):
    with open(path, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print(f"wrote {os.path.relpath(path, ROOT)}", file=sys.stderr)


if __name__ == "__main__":
    what = sys.argv[1] if len(sys.argv) > 1 else ""
    {"inverse": gen_inverse, "forward": gen_forward, "check": check}.get(
        what, lambda: sys.exit(__doc__))()
