#!/usr/bin/env python3
"""Generates solver/tests/data/clearance_exact.json: the exact smallest gap of every cable (and
the cabin) of the fast-like cabin to the reflector and the ground, for systems whose ground plane
is raised above the reflector's rim (and one with a smaller aperture), where the gap jumps where a
cable crosses the aperture's edge (issue 20).

    pip install numpy scipy moorpy
    python3 tools/clearance_exact.py --ref /tmp/feedtrack-ref > solver/tests/data/clearance_exact.json

What comes from feedtrack and what does not:

* The system is the fast-like preset (`feedtrack presets fast-like`) with `reflector.ground_z_m`
  and `reflector.aperture_m` changed (the JSON gives both, so the Rust test builds it from
  `presets::fast_like()`).
* Inverse cases give a pose; forward cases give unstretched lengths. feedtrack's CLI is run only
  to get the unstretched lengths (inverse) or the pose (forward) that the references are computed
  at. Everything else is computed here, independently: each cable's (H, V) from its unstretched
  length by our own Newton solve of the elastic catenary (checked against MoorPy's
  `Catenary.catenary`), the body's balance with those forces (force and moment residuals are
  recorded, so a wrong pose or length would show), the stretched curve and its gap.
* The gap is feedtrack's documented definition (docs/physics.md, "Verdicts (verdict.rs)";
  `verdict::surface_gap`): C the centre, R the radius, a = aperture/2, d = P - C, rho = |d_xy|;
  inside the cap's cone (d_z < 0 and rho R <= a |d|) the gap is R - |d|, otherwise the distance
  to the rim circle, hypot(rho - a, d_z + sqrt(R^2 - a^2)); where rho > a and a ground plane z_g
  is given the gap is min(that, P_z - z_g). The cabin's gap is surface_gap(centre of mass) less
  its largest attachment radius.
* The exact minimum along a cable: 20 001 points evenly spaced in unstretched arc length s, the
  arc split where rho crosses a and where the cone test changes (both found by brentq to 1e-12 m
  of s), each piece's own branch minimised by scipy's bounded minimisation around its best sample
  and evaluated at both ends of its closed interval. The gap is discontinuous at the aperture's
  edge; the reported minimum is then the infimum, the limit of the outside branch at the
  crossing (the crossing point itself, rho = a, is inside by feedtrack's `rho > a`), and the
  point is the crossing point.
"""
import argparse
import json
import math
import subprocess
import sys

import numpy as np
from scipy.optimize import brentq, minimize_scalar

N_SAMPLES = 20001


# ---------------------------------------------------------------- elastic catenary (our own)

def curve(h, v, s, w, ea):
    """(x, z) of the point at unstretched arc length s from the body end."""
    s = np.asarray(s, dtype=float)
    c = 1.0 / ea
    x = h * s * c + (h / w) * (np.arcsinh((v + w * s) / h) - np.arcsinh(v / h))
    z = (v * s + 0.5 * w * s * s) * c + (np.hypot(h, v + w * s) - math.hypot(h, v)) / w
    return x, z


def jac(h, v, l0, w, ea):
    a, b = v / h, (v + w * l0) / h
    sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
    t0, t1 = math.hypot(h, v), math.hypot(h, v + w * l0)
    xh = l0 / ea + (math.asinh(b) - math.asinh(a)) / w - (b / sb - a / sa) / w
    xv = (1 / sb - 1 / sa) / w
    zh = (h / t1 - h / t0) / w
    zv = l0 / ea + ((v + w * l0) / t1 - v / t0) / w
    return np.array([[xh, xv], [zh, zv]])


def solve_hv(span, rise, l0, w, ea, h0, v0):
    """(H, V) closing the cable of unstretched length l0 over (span, rise), Newton."""
    h, v = h0, v0
    for _ in range(100):
        x, z = curve(h, v, l0, w, ea)
        r = np.array([x - span, z - rise])
        if abs(r).max() < 1e-11:
            break
        d = np.linalg.solve(jac(h, v, l0, w, ea), -r)
        # keep H positive
        while h + d[0] <= 0.1 * h:
            d *= 0.5
        h, v = h + d[0], v + d[1]
    x, z = curve(h, v, l0, w, ea)
    assert abs(x - span) < 1e-9 and abs(z - rise) < 1e-9, (x - span, z - rise)
    return h, v


def quat_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


# ---------------------------------------------------------------- the gap (feedtrack's definition)

class Surface:
    def __init__(self, refl):
        self.c = np.array(refl["center_m"], dtype=float)
        self.r = refl["radius_m"]
        self.a = 0.5 * refl["aperture_m"]
        self.zg = refl.get("ground_z_m")
        self.rim_depth = math.sqrt(max(self.r ** 2 - self.a ** 2, 0.0))

    def parts(self, p):
        """rho, |d|, in-cone flag, cone gap, rim gap, ground gap (vectorised over rows of p)."""
        d = np.atleast_2d(p) - self.c
        rho = np.hypot(d[:, 0], d[:, 1])
        dist = np.linalg.norm(d, axis=1)
        cone = (d[:, 2] < 0) & (rho * self.r <= self.a * dist)
        g_cone = self.r - dist
        g_rim = np.hypot(rho - self.a, d[:, 2] + self.rim_depth)
        g_ground = np.atleast_2d(p)[:, 2] - self.zg if self.zg is not None else np.full(len(d), np.inf)
        return rho, cone, g_cone, g_rim, g_ground

    def gap(self, p):
        rho, cone, g_cone, g_rim, g_ground = self.parts(p)
        g = np.where(cone, g_cone, g_rim)
        if self.zg is not None:
            g = np.where(rho > self.a, np.minimum(g, g_ground), g)
        return g

    def branch(self, p, cone, outside):
        """The gap on a piece where the cone test and the aperture test are fixed."""
        rho, _, g_cone, g_rim, g_ground = self.parts(p)
        g = g_cone if cone else g_rim
        if outside and self.zg is not None:
            g = np.minimum(g, g_ground)
        return g


def exact_min(surf, pos):
    """Exact smallest gap along s in [0, L0] of the curve pos(s) (rows of world points)."""
    l0 = pos.l0
    s = np.linspace(0.0, l0, N_SAMPLES)
    p = pos(s)
    rho, cone, *_ = surf.parts(p)
    outside = rho > surf.a
    # breakpoints
    cuts = [0.0]
    kinds = []
    for k in range(N_SAMPLES - 1):
        if outside[k] != outside[k + 1]:
            f = lambda t: surf.parts(pos(np.array([t])))[0][0] - surf.a
            cuts.append(brentq(f, s[k], s[k + 1], xtol=1e-12, rtol=1e-15))
            kinds.append("aperture_edge")
        elif cone[k] != cone[k + 1]:
            def f(t):
                pp = pos(np.array([t]))
                d = pp[0] - surf.c
                rh = math.hypot(d[0], d[1])
                return rh * surf.r - surf.a * np.linalg.norm(d) if d[2] < 0 else 1.0
            cuts.append(brentq(f, s[k], s[k + 1], xtol=1e-12, rtol=1e-15))
            kinds.append("cone_edge")
    cuts.append(l0)
    best = []
    for i in range(len(cuts) - 1):
        a, b = cuts[i], cuts[i + 1]
        mid = 0.5 * (a + b)
        pm = pos(np.array([mid]))
        rh, cn, *_ = surf.parts(pm)
        cn, out = bool(cn[0]), bool(rh[0] > surf.a)
        fb = lambda t: float(surf.branch(pos(np.array([t])), cn, out)[0])
        inside = (s > a) & (s < b)
        cand = [(fb(a), a), (fb(b), b)]
        if inside.any():
            idx = np.nonzero(inside)[0]
            gs = surf.branch(p[idx], cn, out)
            j = idx[int(np.argmin(gs))]
            lo, hi = max(a, s[max(j - 1, 0)]), min(b, s[min(j + 1, N_SAMPLES - 1)])
            r = minimize_scalar(fb, bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-10, "maxiter": 500})
            cand.append((float(r.fun), float(r.x)))
            cand.append((float(surf.branch(p[j:j + 1], cn, out)[0]), float(s[j])))
        g, t = min(cand)
        best.append((g, t, i))
    best.sort()
    g, t, piece = best[0]
    # how the minimum is reached: at a jump (an edge crossing) or at an interior/end point
    at = "interior"
    if t in (0.0, l0):
        at = "body_end" if t == 0.0 else "anchor_end"
    for c, kind in zip(cuts[1:-1], kinds):
        if abs(t - c) < 1e-9:
            at = kind
    # the second best local minimum of another piece (if the point is ambiguous)
    second = best[1][0] if len(best) > 1 else math.inf
    return {
        "gap_m": g,
        "s_m": t,
        "point_m": pos(np.array([t]))[0].tolist(),
        "at": at,
        "edge_crossings_s_m": [c for c, k in zip(cuts[1:-1], kinds) if k == "aperture_edge"],
        "second_piece_gap_m": second if math.isfinite(second) else None,
        "dense_min_gap_m": float(surf.gap(p).min()),
    }


class CablePos:
    """World position of the cable's point at unstretched arc length s."""

    def __init__(self, att, anchor, h, v, l0, w, ea):
        d = anchor - att
        self.u = np.array([d[0], d[1], 0.0]) / math.hypot(d[0], d[1])
        self.att, self.h, self.v, self.l0, self.w, self.ea = att, h, v, l0, w, ea

    def __call__(self, s):
        x, z = curve(self.h, self.v, s, self.w, self.ea)
        return self.att[None, :] + np.outer(x, self.u) + np.outer(z, [0.0, 0.0, 1.0])


# ---------------------------------------------------------------- feedtrack (poses and lengths only)

def run(ref, kind, req):
    out = subprocess.run([ref, "solve", kind], input=json.dumps(req), capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out)


def focal_pose(refl, az_deg, zen_deg):
    """Reflector::focal_pose: C - (R - f) s, tilted toward s by at most max_tilt."""
    az, zen = math.radians(az_deg), math.radians(zen_deg)
    s = np.array([math.sin(zen) * math.sin(az), math.sin(zen) * math.cos(az), math.cos(zen)])
    pos = np.array(refl["center_m"]) - s * refl["radius_m"] * (1 - refl["focal_ratio"])
    tilt = min(zen, math.radians(refl["max_tilt_deg"]))
    axis = np.cross([0, 0, 1.0], s)
    if np.linalg.norm(axis) < 1e-12:
        q = [1.0, 0.0, 0.0, 0.0]
    else:
        axis = axis / np.linalg.norm(axis)
        q = [math.cos(tilt / 2), *(axis * math.sin(tilt / 2))]
    return pos.tolist(), [float(x) for x in q]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", default="/tmp/feedtrack-ref")
    args = ap.parse_args()
    base = json.loads(subprocess.run([args.ref, "presets", "fast-like"], capture_output=True,
                                     text=True, check=True).stdout)["system"]
    rim_z = -math.sqrt(300.0 ** 2 - 250.0 ** 2)
    variants = [
        # name, ground_z_m, aperture_m
        ("ground_at_rim", rim_z, 500.0),
        ("ground_-120", -120.0, 500.0),
        ("ground_-90", -90.0, 500.0),
        ("ground_-70", -70.0, 500.0),
        ("ground_-50", -50.0, 500.0),
        ("aperture_440_ground_-80", -80.0, 440.0),
    ]
    poses = [(0, 0), (0, 20), (90, 20), (210, 30), (0, 40), (150, 40), (270, 35)]
    cases = []
    for vname, zg, aperture in variants:
        sysj = json.loads(json.dumps(base))
        sysj["name"] = "fast-like/" + vname
        sysj["reflector"]["ground_z_m"] = zg
        sysj["reflector"]["aperture_m"] = aperture
        refl = sysj["reflector"]
        todo = []
        for az, zen in poses:
            p, q = focal_pose(refl, az, zen)
            todo.append(("inverse", f"{vname} focal az {az} zen {zen}",
                         {"pose": {"position_m": p, "orientation": {"quaternion_wxyz": q}}}))
        # a forward case: lengths of the zenith pose, perturbed (an off-cap equilibrium)
        z0 = run(args.ref, "inverse", {"system": sysj, "pose": todo[0][2]["pose"]})
        l_base = [c["unstretched_length_m"] for c in z0["cables"]]
        for j, dl in enumerate([[-3, 2, 4, -1, 0, 3], [6, -4, -2, 5, -6, 1],
                                 [12, -5, -3, 10, -8, 4]]):
            todo.append(("forward", f"{vname} forward {j}",
                         {"unstretched_lengths_m": [l + d for l, d in zip(l_base, dl)]}))
        for kind, name, extra in todo:
            req = {"system": sysj, **extra}
            ans = run(args.ref, kind, req)
            cases.append(build_case(sysj, kind, name, vname, zg, aperture, extra, ans))
            print(name, [round(c["gap_m"], 3) for c in cases[-1]["cables"]],
                  [round(c["feedtrack_gap_m"], 3) for c in cases[-1]["cables"]],
                  file=sys.stderr)
    moorpy_check = moorpy_cross_check(cases)
    out = {
        "description": (
            "Exact smallest gap of each catenary (and the cabin) to the reflector sphere (inside "
            "the aperture), the rim circle and the ground plane (outside it), feedtrack's "
            "documented definition (verdict::surface_gap), for the fast-like preset with its "
            "ground plane raised above the rim and one smaller aperture. Made by "
            "tools/clearance_exact.py from our own elastic catenary (Newton on (H, V) from the "
            "unstretched length; checked against MoorPy), 20 001 samples in unstretched arc "
            "length, split at the aperture-edge crossings, and scipy bounded minimisation. At "
            "an edge crossing the gap jumps; the minimum reported is its infimum (the outside "
            "branch's limit at the crossing) with the crossing point."),
        "system_from": "presets::fast_like() with reflector.ground_z_m and reflector.aperture_m set",
        "samples_per_cable": N_SAMPLES,
        "tolerances": {"gap_m": 1e-3, "point_m": 1e-2},
        "moorpy_check": moorpy_check,
        "cases": cases,
    }
    dump_compact(out, sys.stdout)


def sample(cp, surf, t):
    p = cp(np.array([t]))
    return [float(t), *map(float, p[0]), float(surf.gap(p)[0])]


def build_case(sysj, kind, name, vname, zg, aperture, extra, ans):
    refl = sysj["reflector"]
    surf = Surface(refl)
    pos = np.array(ans["pose"]["position_m"])
    q = ans["pose"]["orientation"]["quaternion_wxyz"]
    rot = quat_matrix(q)
    g = sysj["gravity_m_s2"]
    force = np.array([0.0, 0.0, -sysj["body"]["mass_kg"] * g])
    moment = np.zeros(3)
    cables = []
    for k, (cs, ca) in enumerate(zip(sysj["cables"], ans["cables"])):
        b = np.array(cs["attachment_m"])
        att = pos + rot @ b
        anchor = np.array(cs["anchor_m"])
        d = anchor - att
        span, rise = math.hypot(d[0], d[1]), d[2]
        w, ea = cs["weight_n_per_m"], cs["ea_n"]
        l0 = ca["unstretched_length_m"]
        # our own (H, V) from the length (started from the straight estimate, not feedtrack's)
        h, v = solve_hv(span, rise, l0, w, ea, 1e5, 0.5 * w * l0)
        cp = CablePos(att, anchor, h, v, l0, w, ea)
        f = cp.u * h + np.array([0, 0, v])
        force += f
        moment += np.cross(att - pos, f)
        m = exact_min(surf, cp)
        ss = np.linspace(0, l0, 5)
        cables.append({
            "cable": k,
            "unstretched_length_m": l0,
            "horizontal_tension_n": h,
            "vertical_force_body_n": v,
            "span_m": span,
            "rise_m": rise,
            **m,
            "feedtrack_gap_m": ca["clearance_m"],
            # [s, x, y, z, gap]: the curve at 5 points evenly spaced in s, and either side of
            # each aperture-edge crossing (1e-6 m of s)
            "curve_samples": [sample(cp, surf, t) for t in ss],
            "edge_samples": [sample(cp, surf, x + d) for x in m["edge_crossings_s_m"]
                             for d in (-1e-6, 1e-6)],
        })
    radius = max(np.linalg.norm(c["attachment_m"]) for c in sysj["cables"])
    cabin_gap = float(surf.gap(pos)[0]) - radius
    case = {
        "name": name,
        "variant": vname,
        "ground_z_m": zg,
        "aperture_m": aperture,
        "kind": kind,
        "pose": {"position_m": pos.tolist(), "quaternion_wxyz": list(q)},
        "balance_residual_n": float(np.linalg.norm(force)),
        "moment_residual_n_m": float(np.linalg.norm(moment)),
        "cables": cables,
        "cabin": {"gap_m": cabin_gap, "point_m": pos.tolist(), "radius_m": float(radius),
                  "feedtrack_gap_m": ans["body_clearance_m"]},
    }
    if kind == "forward":
        case["unstretched_lengths_m"] = extra["unstretched_lengths_m"]
    assert case["balance_residual_n"] < 1e-3 and case["moment_residual_n_m"] < 1e-2, case["name"]
    return case


def moorpy_cross_check(cases):
    """Our (H, V) against MoorPy's catenary for the first cable of every case."""
    from moorpy.Catenary import catenary
    worst = 0.0
    n = 0
    for c in cases:
        for cab in c["cables"][:2]:
            r = catenary(cab["span_m"], cab["rise_m"], cab["unstretched_length_m"], 1.8e8,
                         88.25985, Tol=1e-12, MaxIter=500)
            worst = max(worst, abs(r[0] - cab["horizontal_tension_n"]) / r[0],
                        abs(r[1] - cab["vertical_force_body_n"]) / abs(r[0]))
            n += 1
    return {"cables": n, "max_rel_diff_hv": worst}


def dump_compact(obj, out):
    """JSON with indent 1, lists of numbers (and of such lists) on one line."""
    import re
    text = json.dumps(obj, indent=1)
    num = r"-?[0-9][0-9.eE+-]*|null|true|false"
    flat = re.compile(r"\[\s*((?:" + num + r")(?:,\s*(?:" + num + r"))*)\s*\]")
    for _ in range(3):
        text = flat.sub(lambda m: "[" + re.sub(r",\s*", ", ", m.group(1)) + "]", text)
        text = re.sub(r"\[\s*((?:\[[^\[\]]*\])(?:,\s*\[[^\[\]]*\])*)\s*\]",
                      lambda m: "[" + re.sub(r"\],\s*\[", "], [", m.group(1)) + "]", text)
    out.write(text + "\n")


if __name__ == "__main__":
    main()
