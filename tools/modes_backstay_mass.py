#!/usr/bin/env python3
"""Generates solver/tests/data/modes_backstay_mass.json: the quasi-static (Rayleigh) cable mass of
the fast-like cabin's cables with and without the backstay, by finite differences of our own
elastic catenary solve, and the body's 6x6 mass matrix and lowest natural frequency (issue 20).

    pip install numpy scipy moorpy
    python3 tools/modes_backstay_mass.py --ref /tmp/feedtrack-ref > solver/tests/data/modes_backstay_mass.json

The model (docs/physics.md, "Cable mass in the modes" and "Backstay"). Each cable keeps its
static shape while its end P moves; the material point at unstretched arc length sigma from the
body end moves by G(sigma) dP, and the cable adds M_c = rho * integral_0^L0 G^T G dsigma at its
end. Here G is not taken from any formula: the end is moved by +-h and +-2h along x, y and z
(h = 1 mm; the central differences combined by Richardson's rule), the cable is re-solved (our own Newton on the elastic catenary, checked against MoorPy), and the
world position of the same material point sigma is differenced. The integral is Gauss-Legendre
(64 nodes, checked against 128).

* Without the backstay: L0 is held (the winch at the anchor). G(L0) = 0.
* With the backstay (length L_b behind the anchor pulley, EA the same, no friction, no sag):
  the re-solve enforces L0' = L0 + (L_b/EA) (T_anchor' - T_anchor), T_anchor = |(H, V + w L0)|
  (the first-order law feedtrack's stiffness uses). The material at the anchor end then moves
  too (G(L0) != 0). sigma is the material coordinate from the body end, so the span's material
  is sigma in [0, L0] at the static state.
* The backstay's own material: with the winch locked and the tension uniform along it, the point
  at distance tau from the winch moves along the backstay by tau dT/EA, linearly from 0 at the
  winch to (L_b/EA) dT = dL0 at the pulley. Its kinetic energy is 1/2 rho (L_b/3) (dL0/dt)^2, a
  rank-one end mass rho (L_b/3) g g^T, g = dL0/dP. We count it (it is the same cable material,
  moving quasi-statically by a known amount); the JSON gives the mass matrix with and without it
  ("with_backstay" includes it, "with_backstay_span_only" does not).

The body: M = diag(m I, R I_body R^T) + sum_i T_i^T M_c,i T_i, T_i = [I  -[r_i]x], r_i = R b_i.
The lowest frequency solves K phi = w^2 M phi with feedtrack's stiffness K (from `solve modes`,
backstay included); we also difference the body's wrench ourselves (the same re-solves, the
backstay law enforced) and record our K beside feedtrack's as a check.

feedtrack's CLI gives only the poses' unstretched lengths (inverse), its stiffness and, for
comparison, its mass matrix and modes. The fast-like system is printed by
`feedtrack presets fast-like`; the no-backstay system is the same with every
backstay_length_m removed.
"""
import argparse
import json
import math
import subprocess
import sys

import numpy as np
from scipy.linalg import eigh

H_FD = 1e-3
N_GAUSS = 64


# ---------------------------------------------------------------- elastic catenary (our own)

def curve(h, v, s, w, ea):
    s = np.asarray(s, dtype=float)
    x = h * s / ea + (h / w) * (np.arcsinh((v + w * s) / h) - np.arcsinh(v / h))
    z = (v * s + 0.5 * w * s * s) / ea + (np.hypot(h, v + w * s) - math.hypot(h, v)) / w
    return x, z


def jac3(h, v, l0, w, ea):
    """d(x, z)(L0) / d(H, V, L0)."""
    a, b = v / h, (v + w * l0) / h
    sa, sb = math.sqrt(1 + a * a), math.sqrt(1 + b * b)
    t0, t1 = math.hypot(h, v), math.hypot(h, v + w * l0)
    xh = l0 / ea + (math.asinh(b) - math.asinh(a)) / w - (b / sb - a / sa) / w
    xv = (1 / sb - 1 / sa) / w
    zh = (h / t1 - h / t0) / w
    zv = l0 / ea + ((v + w * l0) / t1 - v / t0) / w
    xl = h / ea + h / t1
    zl = (v + w * l0) / ea + (v + w * l0) / t1
    return np.array([[xh, xv, xl], [zh, zv, zl]])


def solve_cable(span, rise, w, ea, h, v, l0, backstay=None):
    """(H, V, L0) closing the cable. Without a backstay L0 is held; with one, (l0_ref, ta_ref,
    L_b) gives the law L0 = l0_ref + (L_b/EA)(T_anchor - ta_ref)."""
    polish = 0
    for _ in range(100):
        x, z = curve(h, v, l0, w, ea)
        j = jac3(h, v, l0, w, ea)
        if backstay is None:
            r = np.array([x - span, z - rise])
            polish += abs(r).max() < 1e-11
            if polish > 2:
                break
            d = np.linalg.solve(j[:, :2], -r)
            d = np.array([d[0], d[1], 0.0])
        else:
            l_ref, ta_ref, lb = backstay
            v1 = v + w * l0
            ta = math.hypot(h, v1)
            r = np.array([x - span, z - rise, l0 - l_ref - lb / ea * (ta - ta_ref)])
            polish += abs(r).max() < 1e-11
            if polish > 2:
                break
            c = lb / ea
            row = np.array([-c * h / ta, -c * v1 / ta, 1.0 - c * w * v1 / ta])
            d = np.linalg.solve(np.vstack([j, row]), -r)
        while h + d[0] <= 0.1 * h:
            d = 0.5 * d
        h, v, l0 = h + d[0], v + d[1], l0 + d[2]
    x, z = curve(h, v, l0, w, ea)
    assert abs(x - span) < 1e-9 and abs(z - rise) < 1e-9
    return h, v, l0


def quat_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def rotvec(t):
    a = np.linalg.norm(t)
    if a == 0:
        return np.eye(3)
    k = skew(t / a)
    return np.eye(3) + math.sin(a) * k + (1 - math.cos(a)) * k @ k


class Cable:
    def __init__(self, spec, state, g):
        self.anchor = np.array(spec["anchor_m"], dtype=float)
        self.b = np.array(spec["attachment_m"], dtype=float)
        self.w = spec["weight_n_per_m"]
        self.rho = self.w / g
        self.ea = spec["ea_n"]
        self.lb = spec.get("backstay_length_m") or 0.0
        self.l0 = state["unstretched_length_m"]
        self.h0 = state["horizontal_tension_n"]
        self.v0 = state["vertical_force_body_n"]

    def at(self, p, backstay):
        """Re-solved (H, V, L0, u) with the end at p."""
        d = self.anchor - p
        span = math.hypot(d[0], d[1])
        u = np.array([d[0], d[1], 0.0]) / span
        bs = None
        if backstay:
            ta = math.hypot(self.h, self.v + self.w * self.l0)
            bs = (self.l0, ta, self.lb)
        h, v, l0 = solve_cable(span, d[2], self.w, self.ea, self.h, self.v, self.l0, bs)
        return h, v, l0, u

    def settle(self, p):
        """Our own (H, V) at the static state from feedtrack's L0 (started from a straight guess)."""
        self.p = p
        self.h, self.v = 1e5, 0.5 * self.w * self.l0
        self.h, self.v, _, self.u = self.at(p, False)

    def world(self, p, h, v, u, sig):
        x, z = curve(h, v, sig, self.w, self.ea)
        return p[None, :] + np.outer(x, u) + np.outer(z, [0, 0, 1.0])

    def end_mass(self, backstay, n_gauss=N_GAUSS, hfd=H_FD, richardson=True):
        """3x3 quasi-static end mass over the span, dL0/dP, and the end-force stiffness:
        central differences at h and 2h combined by Richardson's rule (error O(h^4))."""
        xi, wq = np.polynomial.legendre.leggauss(n_gauss)
        sig = 0.5 * self.l0 * (xi + 1)
        wq = 0.5 * self.l0 * wq

        def central(step):
            gmat = np.zeros((n_gauss, 3, 3))
            dl = np.zeros(3)
            k = np.zeros((3, 3))
            for j in range(3):
                e = np.zeros(3)
                e[j] = step
                out = []
                for sgn in (1, -1):
                    p = self.p + sgn * e
                    h, v, l0, u = self.at(p, backstay)
                    out.append((self.world(p, h, v, u, sig), l0, u * h + np.array([0, 0, v])))
                gmat[:, :, j] = (out[0][0] - out[1][0]) / (2 * step)
                dl[j] = (out[0][1] - out[1][1]) / (2 * step)
                k[:, j] = -(out[0][2] - out[1][2]) / (2 * step)
            return gmat, dl, k

        d1 = central(hfd)
        if richardson:
            d2 = central(2 * hfd)
            d1 = tuple((4 * a - b) / 3 for a, b in zip(d1, d2))
        gmat, dl, k = d1
        m = self.rho * np.einsum("q,qki,qkj->ij", wq, gmat, gmat)
        return m, dl, k


def body_mass(sysj, rot, cables, levers, per_cable):
    m = np.zeros((6, 6))
    m[:3, :3] = np.eye(3) * sysj["body"]["mass_kg"]
    ib = np.array(sysj["body"]["inertia_kg_m2"])
    m[3:, 3:] = rot @ ib @ rot.T
    for r, mc in zip(levers, per_cable):
        t = np.hstack([np.eye(3), -skew(r)])
        m += t.T @ mc @ t
    return m


def wrench_stiffness(sysj, pos, rot, cables, backstay, hfd=H_FD):
    """K = -dW/d(dp, dtheta) of W = (sum f, sum r x f) by central differences of our solves."""
    def wrench(dp, dth):
        rr = rotvec(dth) @ rot
        p0 = pos + dp
        f_tot, m_tot = np.zeros(3), np.zeros(3)
        for c in cables:
            r = rr @ c.b
            h, v, _, u = c.at(p0 + r, backstay)
            f = u * h + np.array([0, 0, v])
            f_tot += f
            m_tot += np.cross(r, f)
        return np.concatenate([f_tot, m_tot])

    k = np.zeros((6, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = hfd if j < 3 else hfd / 6.5
        wp = wrench(e[:3], e[3:])
        wm = wrench(-e[:3], -e[3:])
        k[:, j] = -(wp - wm) / (2 * e[j])
    return k


def lowest(k, m):
    lam = eigh(0.5 * (k + k.T), m, eigvals_only=True)
    return float(math.sqrt(lam[0]) / (2 * math.pi)), [float(x) for x in lam]


def focal_pose(refl, az_deg, zen_deg):
    az, zen = math.radians(az_deg), math.radians(zen_deg)
    s = np.array([math.sin(zen) * math.sin(az), math.sin(zen) * math.cos(az), math.cos(zen)])
    pos = np.array(refl["center_m"]) - s * refl["radius_m"] * (1 - refl["focal_ratio"])
    tilt = min(zen, math.radians(refl["max_tilt_deg"]))
    axis = np.cross([0, 0, 1.0], s)
    if np.linalg.norm(axis) < 1e-12:
        return pos.tolist(), [1.0, 0.0, 0.0, 0.0]
    axis = axis / np.linalg.norm(axis)
    return pos.tolist(), [math.cos(tilt / 2), *(axis * math.sin(tilt / 2)).tolist()]


def run(ref, kind, req):
    out = subprocess.run([ref, "solve", kind], input=json.dumps(req), capture_output=True,
                         text=True, check=True).stdout
    return json.loads(out)


def mat(a):
    return [[float(x) for x in row] for row in np.asarray(a)]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", default="/tmp/feedtrack-ref")
    args = ap.parse_args()
    sysj = json.loads(subprocess.run([args.ref, "presets", "fast-like"], capture_output=True,
                                     text=True, check=True).stdout)["system"]
    nob = json.loads(json.dumps(sysj))
    for c in nob["cables"]:
        c.pop("backstay_length_m", None)
    g = sysj["gravity_m_s2"]
    poses = [(0, 0), (0, 20), (90, 20), (0, 40), (210, 40)]
    cases = []
    for az, zen in poses:
        p, q = focal_pose(sysj["reflector"], az, zen)
        pose = {"position_m": p, "orientation": {"quaternion_wxyz": q}}
        inv = run(args.ref, "inverse", {"system": sysj, "pose": pose})
        mod_b = run(args.ref, "modes", {"system": sysj, "pose": pose, "cable_model": "quasi_static"})
        mod_n = run(args.ref, "modes", {"system": nob, "pose": pose, "cable_model": "quasi_static"})
        pos = np.array(inv["pose"]["position_m"])
        qq = inv["pose"]["orientation"]["quaternion_wxyz"]
        rot = quat_matrix(qq)
        cables = [Cable(s, st, g) for s, st in zip(sysj["cables"], inv["cables"])]
        levers = []
        force = np.array([0, 0, -sysj["body"]["mass_kg"] * g])
        moment = np.zeros(3)
        for c in cables:
            r = rot @ c.b
            levers.append(r)
            c.settle(pos + r)
            f = c.u * c.h + np.array([0, 0, c.v])
            force += f
            moment += np.cross(r, f)
        from moorpy.Catenary import catenary
        moorpy_rel = 0.0
        for c in cables:
            d = c.anchor - c.p
            r = catenary(math.hypot(d[0], d[1]), d[2], c.l0, c.ea, c.w, Tol=1e-12, MaxIter=500)
            moorpy_rel = max(moorpy_rel, abs(r[0] - c.h) / c.h, abs(r[1] - c.v) / c.h)
        per = []
        m_n, m_bs, m_b = [], [], []
        quad_check = 0.0
        fd_check = 0.0
        for c in cables:
            mn, _, kn = c.end_mass(False)
            mb, dl, kb = c.end_mass(True)
            # checks: quadrature (128 nodes) and step (h = 1 cm)
            mb2, _, _ = c.end_mass(True, n_gauss=2 * N_GAUSS)
            mb3, _, _ = c.end_mass(True, hfd=5e-3)
            quad_check = max(quad_check, abs(mb2 - mb).max() / abs(mb).max())
            fd_check = max(fd_check, abs(mb3 - mb).max() / abs(mb).max())
            mback = c.rho * c.lb / 3.0 * np.outer(dl, dl)
            m_n.append(mn)
            m_bs.append(mb)
            m_b.append(mb + mback)
            per.append({
                "unstretched_length_m": c.l0,
                "horizontal_tension_n": c.h,
                "vertical_force_body_n": c.v,
                "end_mass_without_backstay_kg": mat(mn),
                "end_mass_with_backstay_span_only_kg": mat(mb),
                "end_mass_with_backstay_kg": mat(mb + mback),
                "dl0_dp": dl.tolist(),
                "end_stiffness_with_backstay_n_per_m": mat(kb),
                "end_stiffness_without_backstay_n_per_m": mat(kn),
            })
        mw = {
            "without_backstay": body_mass(sysj, rot, cables, levers, m_n),
            "with_backstay_span_only": body_mass(sysj, rot, cables, levers, m_bs),
            "with_backstay": body_mass(sysj, rot, cables, levers, m_b),
        }
        k_ft = np.array(mod_b["stiffness"])
        k_ft_n = np.array(mod_n["stiffness"])
        k_fd = wrench_stiffness(sysj, pos, rot, cables, True)
        k_fd_n = wrench_stiffness(sysj, pos, rot, cables, False)
        m_ft = np.array(mod_b["mass_matrix"])
        f = {
            "with_backstay": lowest(k_ft, mw["with_backstay"]),
            "with_backstay_span_only": lowest(k_ft, mw["with_backstay_span_only"]),
            # feedtrack today: backstay stiffness, no-backstay mass
            "stiffness_with_backstay_mass_without": lowest(k_ft, mw["without_backstay"]),
            "without_backstay": lowest(k_ft_n, mw["without_backstay"]),
        }
        rel = lambda a, b: float(abs(a - b).max() / abs(b).max())
        case = {
            "name": f"fast-like focal az {az} zen {zen}",
            "azimuth_deg": az,
            "zenith_deg": zen,
            "pose": {"position_m": pos.tolist(), "quaternion_wxyz": list(qq)},
            "balance_residual_n": float(np.linalg.norm(force)),
            "moment_residual_n_m": float(np.linalg.norm(moment)),
            "cables": per,
            "mass_matrix_kg": {k: mat(v) for k, v in mw.items()},
            "lowest_frequency_hz": {k: v[0] for k, v in f.items()},
            "eigenvalues_s2": {k: v[1] for k, v in f.items()},
            "feedtrack": {
                "stiffness": mat(k_ft),
                "stiffness_without_backstay": mat(k_ft_n),
                "mass_matrix_kg": mat(m_ft),
                "mass_matrix_without_backstay_system_kg": mat(mod_n["mass_matrix"]),
                "lowest_frequency_hz": mod_b["modes"][0]["frequency_hz"],
                "lowest_frequency_without_backstay_system_hz": mod_n["modes"][0]["frequency_hz"],
            },
            "our_wrench_stiffness": mat(k_fd),
            "checks": {
                "mass_without_backstay_vs_feedtrack_rel": rel(m_ft, mw["without_backstay"]),
                "stiffness_with_backstay_vs_feedtrack_rel": rel(k_fd, k_ft),
                "stiffness_without_backstay_vs_feedtrack_rel": rel(k_fd_n, k_ft_n),
                "hv_vs_moorpy_rel": moorpy_rel,
                "quadrature_64_vs_128_rel": quad_check,
                "fd_richardson_1mm_vs_5mm_rel": fd_check,
            },
        }
        cases.append(case)
        print(case["name"], "M00", [round(v[0][0], 1) for v in case["mass_matrix_kg"].values()],
              "ft", round(m_ft[0][0], 1), "f", {k: round(v, 5) for k, v in
                                                  case["lowest_frequency_hz"].items()},
              "ft f", round(mod_b["modes"][0]["frequency_hz"], 5), case["checks"],
              file=sys.stderr)
    out = {
        "description": (
            "Quasi-static (Rayleigh) cable mass of the fast-like cables with and without the "
            "200 m backstay, by central differences (1 mm and 2 mm, Richardson) of our own elastic catenary solve "
            "(the backstay law L0' = L0 + (L_b/EA)(T_anchor' - T_anchor) enforced), Gauss-Legendre "
            "over the span's material; 'with_backstay' adds the backstay's own axial motion "
            "(rho L_b/3 g g^T, g = dL0/dP). Body mass matrix m I, R I R^T plus sum T^T M_c T. "
            "Lowest frequency of K phi = w^2 M phi with feedtrack's stiffness. Made by "
            "tools/modes_backstay_mass.py."),
        "system_from": "presets::fast_like() (backstay 200 m); 'without_backstay' is the same "
                       "with every backstay_length_m = None",
        "fd_step_m": H_FD,
        "gauss_nodes": N_GAUSS,
        "tolerance_rel": 1e-4,
        "cases": cases,
    }
    dump_compact(out, sys.stdout)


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
