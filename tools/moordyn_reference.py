#!/usr/bin/env python3
"""Independent reference data for feedtrack's lumped-mass cable dynamics, from NREL's MoorDyn.

    pip install moordyn==2.7.2 numpy
    python3 tools/moordyn_reference.py            # -> solver/tests/data/moordyn_reference.json

One process, one core, deterministic (fixed seed for the catenary many-start search; MoorDyn is
deterministic). About 25 min wall on a busy 2-core machine (1512 s); output 0.77 MB.
What MoorDyn does internally (damping formula, winch semantics, IC, mass lumping, tension outputs)
is written up in tools/moordyn_notes.md.

System: the fast-like preset (solver/src/fixtures/presets.rs, FAST_LIKE_GEOMETRY) WITHOUT
backstays, in air: 30 t cabin, inertia diag(m(3r²+h²)/12, same, m r²/2) with r = 6.5, h = 4, centre
of mass at the body reference point; six cables k = 0..5 from anchors (300 cos az, 300 sin az, −20),
az = 90° + 60° k, to body points (6.5 cos az_b, 6.5 sin az_b, 0), az_b = az ± 40° (+ for even k);
9 kg/m, EA = 1.8e8 N. g = 9.80665.

MoorDyn model: one free 6-dof body, six fixed points (anchors = line end A, node 0), six body points
(line end B, node N), N = 30 segments per line, dtM = 1e-4 s (MoorDyn's default RK2 integrator),
internal damping BA = −ζ with ζ = 0.8; in air: WtrDnsty = 0, all drag/added-mass coefficients 0,
body volume/CdA/Ca 0, WtrDpth = 2000 (far below every node), kBot = cBot = 0, no waves/currents.

Unstretched lengths of a pose: the static inverse problem of the elastic catenary model
(tools/heldout_model.py, no backstay; the unique all-tension solution found by a many-start search).

Procedure for every case (all times in the JSON are from the start of the measured run, t = 0):
1. write the input file with the pose's lengths L and the pose as the body's initial pose;
   MoorDyn's Init (its stationary IC solver, TmaxIC = 120 s; the body is FREE during it);
2. settle: T_SETTLE s of dynamics at fixed lengths; the state at the end (body pose/velocity, every
   line node's position/velocity) is stored as `start_state` and is the state at t = 0;
3. the winch schedule: lengths piecewise linear in time, applied exactly (before each outer step of
   DT_OUT the lengths are set to the schedule's value and the rate to its slope, which MoorDyn
   integrates linearly inside the step: Line::updateUnstretchedLength); output every DT_OUT.

Free decay: ramp all six lengths linearly from L to L' over 2 s (t = 0..2), L' = the lengths of the
pose offset by +0.10 m in x (resp. z), same orientation; hold for 120 s. Frequency: see
`frequency_method` in the JSON (and `measure_frequency` below).
Winch ramp: pose (a); cable 1 (k = 0) hauled in by 0.5 m linearly over t = 5..25 s, then held; 60 s.
"""
import ctypes
import json
import os
import sys
import tempfile
import time

import numpy as np
import moordyn

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
OUT = os.path.join(ROOT, "solver", "tests", "data", "moordyn_reference.json")
sys.path.insert(0, HERE)
from heldout_model import Model, matrix_to_quat, quat_to_matrix, rotvec_to_matrix  # noqa: E402

G = 9.80665
MASS, R_CAB, H_CAB = 30000.0, 6.5, 4.0
IXX = MASS * (3 * R_CAB**2 + H_CAB**2) / 12
IZZ = 0.5 * MASS * R_CAB**2
MU, EA = 9.0, 1.8e8
RF = 300.0 * (1 - 0.4611)  # 161.67 m, focal sphere radius
N_SEG, DT_M, ZETA = 30, 1e-4, 0.8
T_IC = 120.0          # MoorDyn TmaxIC (its default)
T_SETTLE = 20.0       # dynamics at fixed lengths after the IC, before t = 0
DT_OUT = 0.05         # outer MoorDyn step = recording interval
DT_STORE = 0.1        # stored time series
RAMP_S, HOLD_S, OFFSET_M = 2.0, 120.0, 0.10
SKIP_AFTER_RAMP = 4.0


# ------------------------------------------------------------------ system and poses
def anchors_attachments():
    A, B = [], []
    for k in range(6):
        az = np.radians(90 + 60 * k)
        azb = az + (1 if k % 2 == 0 else -1) * np.radians(40.0)
        A.append([300 * np.cos(az), 300 * np.sin(az), -20.0])
        B.append([R_CAB * np.cos(azb), R_CAB * np.sin(azb), 0.0])
    return np.array(A), np.array(B)


def system_wire():
    """The system in feedtrack's wire format (fast-like, backstays removed)."""
    A, B = anchors_attachments()
    cables = [{"anchor_m": a.tolist(), "attachment_m": b.tolist(), "weight_n_per_m": MU * G,
               "ea_n": EA, "tension_limits_n": [20000.0, 800000.0], "backstay_length_m": None}
              for a, b in zip(A, B)]
    return {
        "name": "fast-like-no-backstay",
        "description": "the fast-like preset without backstays (each cable ends at its anchor)",
        "gravity_m_s2": G,
        "body": {"mass_kg": MASS, "inertia_kg_m2": [[IXX, 0, 0], [0, IXX, 0], [0, 0, IZZ]]},
        "cables": cables,
        "home_pose": {"position_m": [0.0, 0.0, -RF],
                      "orientation": {"quaternion_wxyz": [1.0, 0.0, 0.0, 0.0]}},
    }


def focal_pose(az, zen, max_tilt=np.radians(14.0)):
    """Reflector::focal_pose: s = (sin z sin A, sin z cos A, cos z), position −RF s, rotation about
    ẑ × s by min(z, 14°)."""
    s = np.array([np.sin(zen) * np.sin(az), np.sin(zen) * np.cos(az), np.cos(zen)])
    p = -s * RF
    axis = np.cross([0, 0, 1.0], s)
    if np.linalg.norm(axis) < 1e-12:
        return p, np.eye(3)
    return p, rotvec_to_matrix(axis / np.linalg.norm(axis) * min(zen, max_tilt))


def poses():
    pa = (np.array([0.0, 0.0, -RF]), np.eye(3))
    # (b) 60 m east of the zenith on the focal sphere = focal pose pointing west (A = 270°) at
    # z = asin(60/RF): position (60, 0, −sqrt(RF² − 60²)), tilted 14° toward the centre.
    pb = focal_pose(np.radians(270.0), np.arcsin(60.0 / RF))
    pc = focal_pose(np.radians(180.0), np.radians(40.0))
    return {
        "a": ("home pose at the zenith: (0, 0, -161.67), identity orientation",) + pa,
        "b": ("60 m east of the zenith on the focal sphere: focal pose at zenith angle "
              "asin(60/161.67) = 21.80 deg, azimuth 270 deg (pointing west), position "
              "(60, 0, -sqrt(161.67^2 - 60^2)), rotated about z x s by 14 deg (tilted toward the "
              "centre of curvature)",) + pb,
        "c": ("focal pose at zenith angle 40 deg toward the south (azimuth 180 deg): position "
              "-161.67 s, s = (sin z sin A, sin z cos A, cos z), rotated about z x s by 14 deg",) + pc,
    }


_MODEL = None


def inverse_lengths(p, R):
    """(L0, H, V) of the taut all-tension catenary solution at pose (p, R): the one with the least
    total length (at pose (c) the many-start search can also find a long branch with a deeply
    sagging cable; it is not the one a winch-controlled cabin uses)."""
    global _MODEL
    if _MODEL is None:
        _MODEL = Model(system_wire())
    sols, _ = _MODEL.inverse_all(np.asarray(p, float), matrix_to_quat(R), 60,
                                 np.random.default_rng(20240601))
    if not sols:
        raise RuntimeError(f"no inverse solution at {p}")
    s = sols[0]
    return s["L"], s["H"], s["V"]


# ------------------------------------------------------------------ MoorDyn
def euler_xyz(R):
    """Angles (a, b, c) with R = Rx(a) Ry(b) Rz(c) (MoorDyn's Euler2Quat / Quat2Euler)."""
    b = np.arcsin(np.clip(R[0, 2], -1, 1))
    a = np.arctan2(-R[1, 2], R[2, 2])
    c = np.arctan2(-R[0, 1], R[0, 0])
    return np.array([a, b, c])


def rot_xyz(ang):
    a, b, c = ang
    rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rz = np.array([[np.cos(c), -np.sin(c), 0], [np.sin(c), np.cos(c), 0], [0, 0, 1]])
    return rx @ ry @ rz


def input_text(L, p, R, n_seg=N_SEG, dt_m=DT_M, zeta=ZETA, t_ic=T_IC):
    A, B = anchors_attachments()
    ang = np.degrees(euler_xyz(R))
    pts, lines = [], []
    for k in range(6):
        pts.append(f"{k + 1} Fixed {A[k, 0]:.12f} {A[k, 1]:.12f} {A[k, 2]:.12f} 0 0 0 0")
    for k in range(6):
        pts.append(f"{k + 7} Body1 {B[k, 0]:.12f} {B[k, 1]:.12f} {B[k, 2]:.12f} 0 0 0 0")
        lines.append(f"{k + 1} cable {k + 1} {k + 7} {L[k]:.12f} {n_seg} -")
    return "\n".join([
        "--------------------- MoorDyn Input File ------------------------------------",
        "feedtrack fast-like cabin without backstays, in air (tools/moordyn_reference.py)",
        "----------------------- LINE TYPES ------------------------------------------",
        "TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx",
        "(name) (m) (kg/m) (N) (N-s/-) (N-m^2) (-) (-) (-) (-)",
        f"cable 0.05 {MU} {EA} {-zeta} 0 0 0 0 0",
        "---------------------- BODIES -----------------------------------",
        "ID Attachment X0 Y0 Z0 r0 p0 y0 Mass CG* I* Volume CdA* Ca*",
        "(#) (word) (m) (m) (m) (deg) (deg) (deg) (kg) (m) (kg-m^2) (m^3) (m^2) (-)",
        f"1 Free {p[0]:.12f} {p[1]:.12f} {p[2]:.12f} {ang[0]:.12f} {ang[1]:.12f} {ang[2]:.12f} "
        f"{MASS} 0 {IXX}|{IXX}|{IZZ} 0 0 0",
        "---------------------- POINTS --------------------------------",
        "ID Type X Y Z Mass Volume CdA Ca",
        "(#) (-) (m) (m) (m) (kg) (m^3) (m^2) (-)",
        *pts,
        "---------------------- LINES --------------------------------------",
        "ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs",
        "(#) (name) (#) (#) (m) (-) (-)",
        *lines,
        "---------------------- OPTIONS -----------------------------------------",
        f"{dt_m} dtM",
        f"{G} g",
        "2000 WtrDpth",
        "0 WtrDnsty",
        "0 kBot",
        "0 cBot",
        f"{t_ic} TmaxIC",
        "0 writeLog",
        "------------------------- need this line -------------------------------------",
        ""])


def _fix_none():
    """moordyn 2.7.2's Python wrapper returns None from SetLineUnstretchedLength[Vel] without
    Py_INCREF (cmoordyn.cpp line_set_ulen/line_set_ulenv: `return Py_None;`): every call steals a
    reference to None, and after some thousands of calls CPython < 3.12 aborts ("none_dealloc").
    Give the reference back."""
    if sys.version_info < (3, 12):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(None))


class Quiet:
    """MoorDyn prints to the C stdout: send file descriptor 1 to /dev/null inside."""

    def __enter__(self):
        sys.stdout.flush()
        self.fd = os.dup(1)
        self.nul = os.open(os.devnull, os.O_WRONLY)
        os.dup2(self.nul, 1)

    def __exit__(self, *a):
        sys.stdout.flush()
        os.dup2(self.fd, 1)
        os.close(self.fd)
        os.close(self.nul)


class MD:
    def __init__(self, L, p, R, n_seg=N_SEG, dt_m=DT_M, zeta=ZETA, t_ic=T_IC):
        self.dir = tempfile.mkdtemp(prefix="moordyn_ref_")
        path = os.path.join(self.dir, "lines.txt")
        with open(path, "w") as f:
            f.write(input_text(L, p, R, n_seg, dt_m, zeta, t_ic))
        self.n = n_seg
        with Quiet():
            self.s = moordyn.Create(path)
            err = moordyn.Init(self.s, [], [])
        if err != 0:
            raise RuntimeError(f"MoorDyn Init: {err}")
        self.body = moordyn.GetBody(self.s, 1)
        self.lines = [moordyn.GetLine(self.s, k + 1) for k in range(6)]
        self.t = 0.0

    def step(self, dt):
        with Quiet():
            moordyn.Step(self.s, [], [], self.t, dt)
        self.t += dt

    def set_lengths(self, L, v):
        for ln, l, vv in zip(self.lines, L, v):
            moordyn.SetLineUnstretchedLength(ln, float(l))
            _fix_none()
            moordyn.SetLineUnstretchedLengthVel(ln, float(vv))
            _fix_none()

    def lengths(self):
        return np.array([moordyn.GetLineUnstretchedLength(ln) for ln in self.lines])

    def pose(self):
        r, _ = moordyn.GetBodyState(self.body)
        return np.array(r[:3]), matrix_to_quat(rot_xyz(r[3:]))

    def body_state(self):
        r, v = moordyn.GetBodyState(self.body)
        return r, v

    def tensions(self):
        """|T + Td| of the end segment at the body end (node N) and at the anchor end (node 0)."""
        tb = [np.linalg.norm(moordyn.GetLineNodeTen(ln, self.n)) for ln in self.lines]
        ta = [np.linalg.norm(moordyn.GetLineNodeTen(ln, 0)) for ln in self.lines]
        return np.array(tb), np.array(ta)

    def node_state(self):
        pos = [[list(moordyn.GetLineNodePos(ln, i)) for i in range(self.n + 1)] for ln in self.lines]
        vel = [[list(moordyn.GetLineNodeVel(ln, i)) for i in range(self.n + 1)] for ln in self.lines]
        return pos, vel

    def close(self):
        with Quiet():
            moordyn.Close(self.s)


def schedule_value(ts, Ls, t):
    """Piecewise-linear schedule (knots ts, lengths Ls (n, 6)): value and slope at t (the slope of
    the segment [t, t + dt) starting at t)."""
    ts = np.asarray(ts)
    Ls = np.asarray(Ls)
    if t >= ts[-1]:
        return Ls[-1], np.zeros(Ls.shape[1])
    if t < ts[0]:
        return Ls[0], np.zeros(Ls.shape[1])
    i = int(np.searchsorted(ts, t, side="right") - 1)
    w = (t - ts[i]) / (ts[i + 1] - ts[i])
    slope = (Ls[i + 1] - Ls[i]) / (ts[i + 1] - ts[i])
    return Ls[i] + w * (Ls[i + 1] - Ls[i]), slope


def run_schedule(md, ts, Ls, t_end, dt_out=DT_OUT, tensions=False):
    """Run the winch schedule from the current state (its t = 0); record every dt_out."""
    n_out = int(round(t_end / dt_out))
    rec = {"t": [], "position_m": [], "quaternion_wxyz": [], "lengths_m": []}
    if tensions:
        rec["tension_body_end_n"], rec["tension_anchor_end_n"] = [], []

    def record(k):
        p, q = md.pose()
        rec["t"].append(k * dt_out)
        rec["position_m"].append(p)
        rec["quaternion_wxyz"].append(q)
        rec["lengths_m"].append(md.lengths())
        if tensions:
            tb, ta = md.tensions()
            rec["tension_body_end_n"].append(tb)
            rec["tension_anchor_end_n"].append(ta)

    record(0)
    for k in range(n_out):
        t = k * dt_out
        L, v = schedule_value(ts, Ls, t + 1e-12)
        md.set_lengths(L, v)
        md.step(dt_out)
        # MoorDyn integrates L0 + v t inside the step; pin the knot values exactly.
        L1, _ = schedule_value(ts, Ls, (k + 1) * dt_out)
        md.set_lengths(L1, np.zeros(6))
        record(k + 1)
    return {k: np.array(v) for k, v in rec.items()}


def settle(md, L, t_settle=T_SETTLE, dt=DT_OUT):
    md.set_lengths(L, np.zeros(6))
    p0, q0 = md.pose()
    for _ in range(int(round(t_settle / dt))):
        md.step(dt)
    md.t = 0.0
    return p0, q0


# ------------------------------------------------------------------ frequency
def zero_crossing_frequency(t, x, t0):
    """Mean frequency from upward zero crossings of x − mean(x) over t >= t0 (see JSON)."""
    sel = t >= t0 - 1e-9
    tt, s = t[sel], x[sel] - np.mean(x[sel])
    i = np.nonzero((s[:-1] <= 0) & (s[1:] > 0))[0]
    tc = tt[i] - s[i] * (tt[i + 1] - tt[i]) / (s[i + 1] - s[i])
    periods = np.diff(tc)
    return {"frequency_hz": float((len(tc) - 1) / (tc[-1] - tc[0])),
            "crossings": int(len(tc)), "window_s": [float(tt[0]), float(tt[-1])],
            "period_spread_rel": float(np.std(periods) / np.mean(periods)),
            "crossing_times_s": tc}


def fit_damped(t, x, freqs0, iters=200):
    """Least squares x(t) ≈ c + Σ_k e^{−σ_k τ}(a_k cos ω_k τ + b_k sin ω_k τ), τ = t − t[0]:
    variable projection (linear a, b, c solved exactly for each (ω, σ)), Levenberg–Marquardt on
    (ω, σ) with numerical derivatives. Returns [(f_hz, zeta, amplitude)], rms residual."""
    tau = t - t[0]
    th = np.concatenate([2 * np.pi * np.asarray(freqs0), np.full(len(freqs0), 0.001)])

    def basis(th):
        nm = len(th) // 2
        cols = [np.ones_like(tau)]
        for k in range(nm):
            e = np.exp(-th[nm + k] * tau)
            cols += [e * np.cos(th[k] * tau), e * np.sin(th[k] * tau)]
        return np.column_stack(cols)

    def resid(th):
        Bm = basis(th)
        coef, *_ = np.linalg.lstsq(Bm, x, rcond=None)
        return x - Bm @ coef, coef

    r, coef = resid(th)
    lam = 1e-3
    for _ in range(iters):
        J = np.empty((len(tau), len(th)))
        for j in range(len(th)):
            h = 1e-7 * max(1.0, abs(th[j]))
            tp = th.copy()
            tp[j] += h
            J[:, j] = (resid(tp)[0] - r) / h
        A = J.T @ J
        gr = J.T @ r
        while True:
            d = -np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-30), gr)
            rn, cn = resid(th + d)
            if rn @ rn < r @ r:
                th, r, coef = th + d, rn, cn
                lam = max(lam / 3, 1e-12)
                break
            lam *= 10
            if lam > 1e12:
                break
        if lam > 1e12 or np.max(np.abs(d) / np.maximum(np.abs(th), 1e-6)) < 1e-12:
            break
    nm = len(th) // 2
    out = []
    for k in range(nm):
        w, sg = th[k], th[nm + k]
        amp = float(np.hypot(coef[1 + 2 * k], coef[2 + 2 * k]))
        wd = w
        out.append({"frequency_hz": float(wd / (2 * np.pi)),
                    "zeta": float(sg / np.hypot(wd, sg)), "amplitude_m": amp})
    out.sort(key=lambda m: -m["amplitude_m"])
    return out, float(np.sqrt(np.mean(r * r)))


def fft_peaks(t, x, n=3, rel_min=0.1, sep_hz=0.03):
    """Spectral peaks of x − mean (Hann window, zero-padded to 2^18 points): local maxima with at
    least rel_min of the largest, each at least sep_hz from every stronger one; up to n, strongest
    first, as (frequency, relative amplitude)."""
    s = x - np.mean(x)
    nfft = 1 << 18
    sp = np.abs(np.fft.rfft(s * np.hanning(len(s)), nfft))
    f = np.fft.rfftfreq(nfft, t[1] - t[0])
    pk = [i for i in range(1, len(sp) - 1) if sp[i] > sp[i - 1] and sp[i] >= sp[i + 1]]
    pk.sort(key=lambda i: -sp[i])
    out = []
    for i in pk:
        if sp[i] < rel_min * sp[pk[0]] or len(out) == n:
            break
        if all(abs(f[i] - fo) >= sep_hz for fo, _ in out):
            out.append((float(f[i]), float(sp[i] / sp[pk[0]])))
    return out


def measure_frequency(t, x, t0):
    """Zero crossings, FFT peaks and the multi-mode damped-sinusoid fit over t >= t0. The primary
    frequency is the fit's largest-amplitude mode."""
    zc = zero_crossing_frequency(t, x, t0)
    sel = t >= t0 - 1e-9
    peaks = fft_peaks(t[sel], x[sel])
    modes, rms = fit_damped(t[sel], x[sel], [p[0] for p in peaks])
    return {"hz": modes[0]["frequency_hz"],
            "primary": "largest-amplitude mode of the fit",
            "fit": {"modes": modes, "rms_residual_m": rms,
                    "seeds_hz": [p[0] for p in peaks]},
            "fft_peaks_hz_relamp": peaks,
            "zero_crossing": {k: v for k, v in zc.items() if k != "crossing_times_s"},
            "beats_or_several_modes": bool(len(peaks) > 1 or zc["period_spread_rel"] > 0.05)}


# ------------------------------------------------------------------ cases
def r6(a, nd):
    return np.round(np.asarray(a, float), nd).tolist()


def free_decay(name, desc, p, R, axis, n_seg=N_SEG, dt_m=DT_M, keep_series=True):
    L, H, V = inverse_lengths(p, R)
    off = np.zeros(3)
    off["xz".index(axis) * 2] = OFFSET_M
    L2, H2, V2 = inverse_lengths(p + off, R)
    T_top = np.hypot(H, V)
    md = MD(L, p, R, n_seg=n_seg, dt_m=dt_m)
    p_ic, q_ic = settle(md, L)
    p_start, q_start = md.pose()
    rb, vb = md.body_state()
    nodes = md.node_state() if keep_series else None
    ts = [0.0, RAMP_S]
    rec = run_schedule(md, ts, [L, L2], RAMP_S + HOLD_S, dt_out=DT_OUT)
    md.close()
    ci = "xyz".index(axis)
    t, x = rec["t"], rec["position_m"][:, ci]
    step = int(round(DT_STORE / DT_OUT))
    ts_t, ts_x = t[::step], x[::step]
    t0 = RAMP_S + SKIP_AFTER_RAMP
    freq = measure_frequency(ts_t, ts_x, t0)
    fine = zero_crossing_frequency(t, x, t0)["frequency_hz"]
    case = {
        "name": name, "pose": desc, "axis": axis,
        "position_m": r6(p, 12), "quaternion_wxyz": r6(matrix_to_quat(R), 15),
        "lengths_m": r6(L, 9), "lengths_after_m": r6(L2, 9),
        "catenary_tension_body_end_n": r6(T_top, 3),
        "catenary_tension_body_end_after_n": r6(np.hypot(H2, V2), 3),
        "winches": {"t_s": ts, "unstretched_lengths_m": [r6(L, 9), r6(L2, 9)],
                    "note": "linear between knots, held after the last"},
        "moordyn_ic_pose": {"position_m": r6(p_ic, 9), "quaternion_wxyz": r6(q_ic, 12),
                            "offset_from_catenary_pose_mm": r6((p_ic - p) * 1e3, 4)},
        "start_state": {
            "note": f"after MoorDyn's IC and {T_SETTLE} s of settling at lengths_m: the state at t = 0",
            "position_m": r6(p_start, 9), "quaternion_wxyz": r6(q_start, 12),
            "body_velocity_6": r6(vb, 9),
            "offset_from_catenary_pose_mm": r6((p_start - p) * 1e3, 4)},
        "frequency": {**freq, "zero_crossing_at_0p05s_sampling_hz": fine},
    }
    if nodes is not None:
        case["start_state"]["line_nodes"] = {
            "note": "per line k (0..5), node 0 = anchor ... node N = body end",
            "position_m": [r6(a, 6) for a in nodes[0]],
            "velocity_m_s": [r6(a, 6) for a in nodes[1]]}
    if keep_series:
        case["series"] = {"t_s": r6(ts_t, 3),
                          "position_m": r6(rec["position_m"][::step], 7),
                          "quaternion_wxyz": r6(rec["quaternion_wxyz"][::step], 9)}
    return case


def winch_ramp():
    desc, p, R = poses()["a"]
    L, H, V = inverse_lengths(p, R)
    L2 = L.copy()
    L2[0] -= 0.5
    md = MD(L, p, R)
    p_ic, q_ic = settle(md, L)
    p_start, q_start = md.pose()
    rb, vb = md.body_state()
    nodes = md.node_state()
    ts = [0.0, 5.0, 25.0, 60.0]
    Ls = [L, L, L2, L2]
    rec = run_schedule(md, ts, Ls, 60.0, dt_out=0.1, tensions=True)
    md.close()
    return {
        "name": "winch_ramp_a", "pose": desc,
        "position_m": r6(p, 12), "quaternion_wxyz": [1.0, 0.0, 0.0, 0.0],
        "lengths_m": r6(L, 9),
        "catenary_tension_body_end_n": r6(np.hypot(H, V), 3),
        "winches": {"t_s": ts, "unstretched_lengths_m": [r6(x, 9) for x in Ls],
                    "note": "cable 1 (k = 0) hauled in 0.5 m over t = 5..25 s; linear between knots"},
        "moordyn_ic_pose": {"position_m": r6(p_ic, 9), "quaternion_wxyz": r6(q_ic, 12),
                            "offset_from_catenary_pose_mm": r6((p_ic - p) * 1e3, 4)},
        "start_state": {
            "note": f"after MoorDyn's IC and {T_SETTLE} s of settling: the state at t = 0",
            "position_m": r6(p_start, 9), "quaternion_wxyz": r6(q_start, 12),
            "body_velocity_6": r6(vb, 9),
            "offset_from_catenary_pose_mm": r6((p_start - p) * 1e3, 4),
            "line_nodes": {"note": "per line k (0..5), node 0 = anchor ... node N = body end",
                           "position_m": [r6(a, 6) for a in nodes[0]],
                           "velocity_m_s": [r6(a, 6) for a in nodes[1]]}},
        "series": {"t_s": r6(rec["t"], 3), "position_m": r6(rec["position_m"], 7),
                   "quaternion_wxyz": r6(rec["quaternion_wxyz"], 9),
                   "tension_body_end_n": r6(rec["tension_body_end_n"], 2),
                   "tension_anchor_end_n": r6(rec["tension_anchor_end_n"], 2)},
    }


def convergence(cases, hold=60.0):
    """Pose (a), x and z: N = 60 segments with dtM/2 (hold `hold` s) against the N = 30 / dtM case
    truncated to the same time span; same frequency method."""
    global HOLD_S
    desc, p, R = poses()["a"]
    out = []
    for axis in "xz":
        base = next(c for c in cases if c["name"] == f"free_decay_a_{axis}")
        t = np.array(base["series"]["t_s"])
        x = np.array(base["series"]["position_m"])[:, "xyz".index(axis)]
        keep = t <= RAMP_S + hold + 1e-9
        f30 = measure_frequency(t[keep], x[keep], RAMP_S + SKIP_AFTER_RAMP)
        saved, HOLD_S = HOLD_S, hold
        try:
            c60 = free_decay("conv", desc, p, R, axis, n_seg=2 * N_SEG, dt_m=DT_M / 2,
                             keep_series=False)
        finally:
            HOLD_S = saved
        f60 = c60["frequency"]
        row = {"axis": axis, "window_s": [RAMP_S + SKIP_AFTER_RAMP, RAMP_S + hold],
               "N30_dtM1e-4": {"hz": f30["hz"], "modes": f30["fit"]["modes"]},
               "N60_dtM5e-5": {"hz": f60["hz"], "modes": f60["fit"]["modes"]},
               "rel_diff": (f30["hz"] - f60["hz"]) / f60["hz"],
               "N60_ic_offset_mm": c60["moordyn_ic_pose"]["offset_from_catenary_pose_mm"]}
        print(f"  convergence {axis}: N30 {f30['hz']:.5f} Hz, N60 {f60['hz']:.5f} Hz "
              f"({row['rel_diff']:+.3%})", flush=True)
        out.append(row)
    return out


def main():
    t_start = time.time()
    cases = []
    for name, (desc, p, R) in poses().items():
        for axis in "xz":
            t0 = time.time()
            c = free_decay(f"free_decay_{name}_{axis}", desc, p, R, axis)
            fr = c["frequency"]
            extra = " modes: " + ", ".join(
                f"{m['frequency_hz']:.4f} Hz (A {m['amplitude_m'] * 1e3:.1f} mm, "
                f"zeta {m['zeta']:.4f})" for m in fr["fit"]["modes"])
            print(f"{c['name']}: {fr['hz']:.5f} Hz; zero crossings "
                  f"{fr['zero_crossing']['frequency_hz']:.4f} Hz (spread "
                  f"{fr['zero_crossing']['period_spread_rel']:.1%}); IC offset "
                  f"{c['moordyn_ic_pose']['offset_from_catenary_pose_mm']} mm;{extra} "
                  f"[{time.time() - t0:.0f} s]", flush=True)
            cases.append(c)
    t0 = time.time()
    ramp = winch_ramp()
    print(f"winch_ramp_a: start offset {ramp['start_state']['offset_from_catenary_pose_mm']} mm "
          f"[{time.time() - t0:.0f} s]", flush=True)
    conv = convergence(cases)
    doc = {
        "generator": "tools/moordyn_reference.py",
        "moordyn_version": "2.7.2",
        "units": "SI: m, s, N, kg; quaternion [w, x, y, z] world-from-body",
        "system": system_wire(),
        "model": {
            "code": "MoorDyn-C 2.7.2 (pip moordyn), lines = lumped masses, body = free 6-dof Body",
            "segments": N_SEG, "dtM_s": DT_M, "integrator": "RK2 (MoorDyn's default tScheme)",
            "zeta": ZETA,
            "damping_formula": (
                "BA = -zeta given; MoorDyn sets c = zeta * (L0/N) * sqrt(EA * mu) [N s] once at "
                "initialisation (L0 = the input length; not updated when the length changes); "
                "segment i damping force Td_i = c * (dl_i/dt) / l_i along the segment, dl_i/dt = "
                "q_i . (v_{i+1} - v_i) (rate of the stretched length), l_i = current unstretched "
                "segment length; applied even when the segment is slack. As a dashpot on the stretch "
                "rate: c/l_i = zeta sqrt(EA mu) (at l_i = L0/N); zeta is the damping ratio of the "
                "highest axial mode (adjacent nodes out of phase)"),
            "tension_output": "|T_i + Td_i| of the end segment (GetLineNodeTen at node N = body end, "
                              "node 0 = anchor end): elastic plus internal damping, no node weight",
            "mass_lumping": "node mass mu (l_{i-1} + l_i)/2, end nodes mu l/2; the body-end node's "
                            "mass and weight are added to the body (as point masses at the "
                            "attachment points); the anchor-end node is fixed",
            "winches": "SetLineUnstretchedLength(L): every segment l_i = L/N (uniform; node count "
                        "fixed, nodes not moved); with SetLineUnstretchedLengthVel(v) MoorDyn sets "
                        "L0 + v t_local in every integrator stage of the next Step call",
            "water_density_kg_m3": 0.0, "water_depth_m": 2000.0,
            "drag_added_mass": "all 0 (lines and body); no seabed (kBot = cBot = 0, far below)",
            "gravity_m_s2": G,
            "ic": f"MoorDyn's stationary IC solver (TmaxIC = {T_IC} s, the body free), then "
                  f"{T_SETTLE} s of dynamics at fixed lengths; start_state = the state after that",
            "assumed": "cable diameter 0.05 m (enters nothing: no water); body CG at its "
                       "reference point; no bending stiffness; point masses 0",
        },
        "frequency_method": (
            "signal = the body's x (resp. z) coordinate of the stored series (every 0.1 s), window "
            f"t >= {RAMP_S + SKIP_AFTER_RAMP} s (4 s after the ramp ends) to the end "
            f"({RAMP_S + HOLD_S} s). PRIMARY (frequency.hz): least-squares fit over the window of "
            "x(t) = c + sum_k exp(-s_k tau) (a_k cos w_k tau + b_k sin w_k tau), tau = t - t_first, "
            "one term per spectral peak (below), seeded at the peak frequencies with s_k = 0.001; "
            "c, a_k, b_k solved linearly for each (w, s) (variable projection), (w, s) by "
            "Levenberg-Marquardt; hz = w_k/(2 pi) of the term with the largest amplitude "
            "sqrt(a_k^2 + b_k^2); zeta_k = s_k/sqrt(w_k^2 + s_k^2). Spectral peaks: |rfft| of "
            "(x - mean) times a Hann window, zero-padded to 2^18 points; local maxima >= 10 % of "
            "the largest, each >= 0.03 Hz from every stronger one, at most 3. ALSO: zero_crossing: "
            "s = x - mean(x); upward crossings s_i <= 0 < s_{i+1} at t_i - s_i (t_{i+1} - t_i)/"
            "(s_{i+1} - s_i); frequency = (n - 1)/(t_last - t_first); meaningless when "
            "period_spread_rel (std/mean of the crossing intervals) is large, i.e. when several "
            "modes are present (beats_or_several_modes)."),
        "cases": cases,
        "winch_ramp": ramp,
        "convergence": {"note": "pose (a); primary frequency by the same method over t = 6..62 s; N = 60 "
                                "with dtM = 5e-5 s vs N = 30 with dtM = 1e-4 s",
                        "rows": conv},
        "runtime_s": round(time.time() - t_start, 1),
    }
    with open(OUT, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
    print(f"wrote {OUT} ({os.path.getsize(OUT) / 1e6:.2f} MB) in {time.time() - t_start:.0f} s")


if __name__ == "__main__":
    main()
