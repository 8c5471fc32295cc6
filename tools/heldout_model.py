"""An independent model of a rigid body hung from N elastic catenary cables (numpy only).

Used by ``tools/heldout_equilibria.py``; shares no code with feedtrack's Rust solver. Written
from the equations of docs/physics.md ("One cable", "A body on N cables", "Stiffness"):

* one cable, state (H, V, L0) with H > 0 the horizontal tension and V the vertical force on the
  body (up positive):
      x(L0) = H L0/EA + (H/w) [asinh(q1) - asinh(q0)],          q0 = V/H, q1 = (V + w L0)/H
      z(L0) = (V L0 + w L0^2/2)/EA + L0 (q0 + q1)/(s0 + s1),     s = sqrt(1 + q^2)
  (the last term is (H/w)(s1 - s0) written without cancellation); EA = inf is inextensible.
* ``cable_from_h``: given the span x0, rise h and H, the unique (V, L0): the inextensible
  catenary in closed form (L^2 = h^2 + (2a sinh(x0/2a))^2, a = H/w), then Newton on the elastic
  closure (2x2, analytic derivatives).
* ``cable_from_length``: given x0, h and L0, the unique H > 0 with L0(H) = L0 (L0(H) decreases
  monotonically in H), by a bracketed Newton/bisection in log H; a cable whose chord is longer
  than an inextensible L0 has no solution (NaN).
* the body: attachment P_i = p + R b_i, force f_i = H_i u_i + V_i e_z on the body, balance
  sum f_i - m g e_z = 0, sum (R b_i) x f_i = 0 (static, moments about the centre of mass).
* ``inverse_all``: every all-tension solution of the inverse problem at a pose by many-start
  Newton in y = log H (6 unknowns; V_i and L0_i follow from each cable's closure at its H_i).
* ``forward_many``: equilibria of the forward problem (lengths fixed) by many-start damped
  Newton on the 6 pose unknowns (every cable solved exactly from its length at each pose).
* ``fd_stiffness``: K = -dW/d(dp, dtheta) by central differences of the restoring wrench at
  fixed lengths (rotation vector in world axes, q <- exp(dtheta) q), each perturbed pose solved
  cable by cable. A backstay of length Lb (pulley to locked winch) keeps C = L0 - (Lb/EA) T_anchor
  fixed instead of L0 (the span takes in (Lb/EA) dT_anchor), solved by fixed-point iteration.
"""
import numpy as np

T_MAX = 300.0  # largest x0/(2a) allowed (a = H/w): sinh stays finite, far past any real sag


def rotvec_to_matrix(v):
    """Rotation matrices exp([v]x) for v of shape (..., 3)."""
    v = np.asarray(v, float)
    th = np.linalg.norm(v, axis=-1)[..., None, None]
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = -v[..., 2], v[..., 1]
    k[..., 1, 0], k[..., 1, 2] = v[..., 2], -v[..., 0]
    k[..., 2, 0], k[..., 2, 1] = -v[..., 1], v[..., 0]
    small = th < 1e-8
    ths = np.where(small, 1.0, th)
    a = np.where(small, 1.0 - th**2 / 6, np.sin(ths) / ths)
    b = np.where(small, 0.5 - th**2 / 24, (1 - np.cos(ths)) / ths**2)
    eye = np.broadcast_to(np.eye(3), k.shape)
    return eye + a * k + b * (k @ k)


def quat_to_matrix(q):
    """q = [w, x, y, z] (unit), world-from-body."""
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(r):
    """[w, x, y, z] with w >= 0 (Shepperd's method)."""
    tr = np.trace(r)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return q if q[0] >= 0 else -q


def skew(v):
    """[v]x for v of shape (..., 3)."""
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = -v[..., 2], v[..., 1]
    k[..., 1, 0], k[..., 1, 2] = v[..., 2], -v[..., 0]
    k[..., 2, 0], k[..., 2, 1] = -v[..., 1], v[..., 0]
    return k


class Model:
    """A body on N cables. ``system`` is feedtrack's wire JSON of a system (the fields used:
    gravity_m_s2, body.mass_kg, cables[].anchor_m/attachment_m/weight_n_per_m/ea_n/
    backstay_length_m)."""

    def __init__(self, system):
        self.g = system.get("gravity_m_s2", 9.80665)
        self.m = system["body"]["mass_kg"]
        cs = system["cables"]
        self.A = np.array([c["anchor_m"] for c in cs], float)
        self.B = np.array([c.get("attachment_m", [0, 0, 0]) for c in cs], float)
        self.w = np.array([c["weight_n_per_m"] for c in cs], float)
        self.c = np.array([0.0 if c.get("ea_n") is None else 1.0 / c["ea_n"] for c in cs])
        self.lb = np.array([
            (c.get("backstay_length_m") or 0.0) if c.get("ea_n") is not None else 0.0 for c in cs])
        self.n = len(cs)
        self.ell = max(1.0, float(np.max(np.linalg.norm(self.B, axis=1))))
        self.weight = self.m * self.g

    # ---------------------------------------------------------------- one cable
    def closure(self, H, V, L):
        """x, z and their partials d/d(H, V, L) (arrays broadcast with the cables' axis last)."""
        return self._closure(H, V, L, self.w, self.c)

    def cable_from_h(self, x0, h, H, iters=40):
        """(V, L0, dV/dH, dL0/dH) of every cable at horizontal tension H, span x0, rise h."""
        w = np.broadcast_to(self.w, np.shape(H))
        c = np.broadcast_to(self.c, np.shape(H))
        return self._from_h(x0, h, H, w, c, iters)

    @staticmethod
    def _closure(H, V, L, w, c):
        q0, q1 = V / H, (V + w * L) / H
        s0, s1 = np.sqrt(1 + q0 * q0), np.sqrt(1 + q1 * q1)
        x = H * L * c + (H / w) * (np.arcsinh(q1) - np.arcsinh(q0))
        z = (V * L + 0.5 * w * L * L) * c + L * (q0 + q1) / (s0 + s1)
        xH = L * c + (np.arcsinh(q1) - np.arcsinh(q0) - q1 / s1 + q0 / s0) / w
        xV = (1 / s1 - 1 / s0) / w
        xL = H * c + 1 / s1
        zV = L * c + (q1 / s1 - q0 / s0) / w
        zL = (V + w * L) * c + q1 / s1
        return x, z, (xH, xV, xL), (xV, zV, zL)

    def _from_h(self, x0, h, H, w, c, iters=40):
        a = H / w
        t = np.minimum(x0 / (2 * a), T_MAX)
        S = 2 * a * np.sinh(t)
        L = np.sqrt(h * h + S * S)
        V = H * np.sinh(np.arcsinh(h / S) - t)
        L = L / (1 + H * c)  # the elastic start: stretch ~ H/EA
        if np.any(c > 0):
            # Newton on the elastic closure, on the still unconverged cables only.
            shape = np.shape(L)
            Hf, wf, cf, x0f, hf = (np.broadcast_to(a, shape).ravel() for a in (H, w, c, x0, h))
            Vf, Lf = V.ravel().copy(), L.ravel().copy()
            act = np.nonzero(cf > 0)[0]
            for _ in range(iters):
                if act.size == 0:
                    break
                Ha, Va, La = Hf[act], Vf[act], Lf[act]
                x, z, dx, dz = self._closure(Ha, Va, La, wf[act], cf[act])
                rx, rz = x - x0f[act], z - hf[act]
                det = dx[1] * dz[2] - dx[2] * dz[1]
                dV = -(dz[2] * rx - dx[2] * rz) / det
                dL = -(-dz[1] * rx + dx[1] * rz) / det
                Vf[act], Lf[act] = Va + dV, La + dL
                small = (np.abs(dL) <= 1e-13 * np.abs(La) + 1e-12) & (
                    np.abs(dV) <= 1e-13 * (np.abs(Va) + Ha))
                act = act[~small & np.isfinite(dV) & np.isfinite(dL)]
            V, L = Vf.reshape(shape), Lf.reshape(shape)
        x, z, dx, dz = self._closure(H, V, L, w, c)
        det = dx[1] * dz[2] - dx[2] * dz[1]
        # [xV xL; zV zL] [dV; dL] = -[xH; zH]
        dVdH = -(dz[2] * dx[0] - dx[2] * dz[0]) / det
        dLdH = -(-dz[1] * dx[0] + dx[1] * dz[0]) / det
        return V, L, dVdH, dLdH

    def h_bounds(self, x0):
        """log H from a sag of x0/(2a) = T_MAX to a strain of 20 % (inextensible: 1e12 N): far
        past any real cable (a pose needing more has no solution: NaN)."""
        hi = np.where(self.c > 0, np.log(0.2 / np.where(self.c > 0, self.c, 1.0)), np.log(1e12))
        return np.log(self.w * x0 / (2 * T_MAX)), hi

    def cable_from_length(self, x0, h, L0, y0=None, iters=200):
        """H, V of every cable of unstretched length L0 over span x0 and rise h (NaN: none).
        Arrays of shape (..., N); also returns log H (for a warm start)."""
        shape = np.broadcast_shapes(np.shape(x0), np.shape(L0))
        x0 = np.broadcast_to(x0, shape).reshape(-1, self.n)
        h = np.broadcast_to(h, shape).reshape(-1, self.n)
        L0 = np.broadcast_to(L0, shape).reshape(-1, self.n)
        lo, hi = self.h_bounds(x0)
        hi = np.broadcast_to(hi, lo.shape).copy()
        if y0 is None:
            chord = np.sqrt(x0 * x0 + h * h)
            y = np.log(np.maximum(self.w * chord, self.w * x0 / 10))
        else:
            y = np.broadcast_to(y0, shape).reshape(-1, self.n).copy()
        y = np.clip(np.where(np.isfinite(y), y, lo + 1.0), lo + 1e-9, hi - 1e-9)
        # Work on the flattened cables (each with its own w and 1/EA) still unconverged.
        wf = np.broadcast_to(self.w, lo.shape).ravel()
        cf = np.broadcast_to(self.c, lo.shape).ravel()
        x0f, hf, Lf, lof, hif, yf = (a.ravel().copy() for a in (x0, h, L0, lo, hi, y))
        act = np.arange(x0f.size)
        for _ in range(iters):
            if act.size == 0:
                break
            with np.errstate(all="ignore"):
                V, L, _, dLdH = self._from_h(x0f[act], hf[act], np.exp(yf[act]), wf[act], cf[act])
            g = L - Lf[act]
            done = np.abs(g) <= 1e-13 * Lf[act] + 1e-12
            lof[act] = np.where(g > 0, yf[act], lof[act])
            hif[act] = np.where(g < 0, yf[act], hif[act])
            with np.errstate(all="ignore"):
                yn = yf[act] - g / (dLdH * np.exp(yf[act]))
            bad = ~np.isfinite(yn) | (yn <= lof[act]) | (yn >= hif[act])
            yn = np.where(bad, 0.5 * (lof[act] + hif[act]), yn)
            yf[act] = np.where(done, yf[act], yn)
            act = act[~done & (hif[act] - lof[act] > 1e-15)]
        y = yf.reshape(shape)
        H = np.exp(y)
        with np.errstate(all="ignore"):
            V, L, _, _ = self.cable_from_h(x0.reshape(shape), h.reshape(shape), H)
        ok = np.abs(L - L0.reshape(shape)) <= 1e-9 * L0.reshape(shape)
        return np.where(ok, H, np.nan), np.where(ok, V, np.nan), y

    # ---------------------------------------------------------------- geometry and wrench
    def geometry(self, p, R):
        """p (..., 3), R (..., 3, 3) -> lever r (..., N, 3), u (..., N, 3), x0, h (..., N)."""
        r = np.einsum("...ij,nj->...ni", R, self.B)
        P = p[..., None, :] + r
        d = self.A - P
        x0 = np.hypot(d[..., 0], d[..., 1])
        x0s = np.maximum(x0, 1e-9)
        u = np.zeros_like(d)
        u[..., 0], u[..., 1] = d[..., 0] / x0s, d[..., 1] / x0s
        return r, u, x0s, d[..., 2]

    def wrench(self, r, u, H, V):
        f = H[..., None] * u
        f[..., 2] += V
        F = f.sum(-2)
        F[..., 2] -= self.weight
        M = np.cross(r, f).sum(-2)
        return np.concatenate([F, M], -1), f

    # ---------------------------------------------------------------- inverse
    def inverse_newton(self, p, R, y, iters=100):
        """Batched Newton in y = log H (shape (S, N)) at one pose. Returns y, converged mask."""
        r, u, x0, h = self.geometry(p, R)
        lo, hi = self.h_bounds(x0)
        scale = np.array([1, 1, 1, 1 / self.ell, 1 / self.ell, 1 / self.ell]) / self.weight

        def resid(y):
            H = np.exp(y)
            V, L, dVdH, _ = self.cable_from_h(x0, h, H)
            W, _ = self.wrench(r, u, H, V)
            return W * scale, H, V, L, dVdH

        y = np.clip(y, lo, hi)
        e, H, V, L, dVdH = resid(y)
        merit = np.einsum("si,si->s", e, e)
        for _ in range(iters):
            # dW/dH_i = (u_i + e_z dV_i/dH_i, r_i x (.)), times H_i for log H.
            col = u.copy()[None].repeat(y.shape[0], 0)
            col[..., 2] = dVdH
            jm = np.cross(r[None], col)
            J = np.concatenate([col, jm], -1) * H[..., None] * scale  # (S, N, 6)
            J = np.swapaxes(J, -1, -2)
            with np.errstate(all="ignore"):
                try:
                    dy = -np.linalg.solve(J, e[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    dy = -np.array([np.linalg.lstsq(j, ee, rcond=None)[0] for j, ee in zip(J, e)])
            dy = np.where(np.isfinite(dy), dy, 0.0)
            big = np.max(np.abs(dy), -1, keepdims=True)
            dy = dy * np.minimum(1.0, 1.0 / np.maximum(big, 1e-300))  # |step in log H| <= 1
            alpha = np.ones(y.shape[0])
            acc = np.zeros(y.shape[0], bool)
            ynew = y.copy()
            for _ in range(25):
                yt = np.clip(y + alpha[:, None] * dy, lo, hi)
                with np.errstate(all="ignore"):
                    et, Ht, Vt, Lt, dVt = resid(yt)
                mt = np.einsum("si,si->s", et, et)
                good = ~acc & np.isfinite(mt) & (mt < merit * (1 - 1e-4 * alpha))
                ynew[good] = yt[good]
                acc |= good
                if acc.all():
                    break
                alpha = np.where(acc, alpha, alpha * 0.5)
            y = ynew
            e, H, V, L, dVdH = resid(y)
            merit = np.einsum("si,si->s", e, e)
            if np.all((merit < 1e-26) | ~acc):
                break
        return y, merit < 1e-24

    def inverse_all(self, p, q, n_starts, rng, extra_y=()):
        """Every distinct all-tension inverse solution found from n_starts random starts
        (log H uniform between the bounds below) and the given extra starts."""
        R = quat_to_matrix(q)
        r, u, x0, h = self.geometry(p, R)
        ylo = np.log(self.w * x0 / 20.0)
        yhi = np.log(20.0 * self.weight + 40.0 * self.w * x0)
        y0 = ylo + (yhi - ylo) * rng.random((n_starts, self.n))
        if len(extra_y):
            y0 = np.vstack([np.atleast_2d(extra_y), y0])
        y, ok = self.inverse_newton(p, R, y0)
        sols = []
        for yy in y[ok]:
            H = np.exp(yy)
            V, L, _, _ = self.cable_from_h(x0, h, H)
            if any(np.allclose(L, s["L"], rtol=1e-7, atol=1e-6) for s in sols):
                continue
            sols.append({"H": H, "V": V, "L": L})
        sols.sort(key=lambda s: s["L"].sum())
        return sols, int(ok.sum())

    # ---------------------------------------------------------------- forward
    def cable_k(self, u, x0, H, V, L):
        """3x3 end-force stiffness of every cable at fixed L0 (used only as Newton's Jacobian)."""
        _, _, dx, dz = self.closure(H, V, L)
        F = np.stack([np.stack([dx[0], dx[1]], -1), np.stack([dz[0], dz[1]], -1)], -2)
        Fi = np.linalg.inv(F)
        ue = np.stack([u, np.broadcast_to([0, 0, 1.0], u.shape)], -1)  # (..., 3, 2)
        k = ue @ Fi @ np.swapaxes(ue, -1, -2)
        ez = np.array([0, 0, 1.0])
        perp = np.eye(3) - u[..., :, None] * u[..., None, :] - np.outer(ez, ez)
        return k + (H / x0)[..., None, None] * perp

    def forward_state(self, p, R, L0, y0=None):
        r, u, x0, h = self.geometry(p, R)
        H, V, y = self.cable_from_length(x0, h, L0, y0)
        W, f = self.wrench(r, u, H, V)
        return W, f, r, u, x0, H, V, y

    def forward_newton(self, p, R, L0, iters=80):
        """Batched damped Newton on the pose (p (S,3), R (S,3,3)) at lengths L0 (N,), with a
        backtracking line search on |scaled wrench|^2; each start runs until it converges
        (scaled residual < 1e-12), stalls or diverges. Returns p, R, H, V, converged mask."""
        p, R = p.copy(), R.copy()
        S = p.shape[0]
        scale = np.array([1, 1, 1, 1 / self.ell, 1 / self.ell, 1 / self.ell]) / self.weight
        L0 = np.broadcast_to(np.asarray(L0, float), (S, self.n))

        def state(pp, RR, yy, idx):
            with np.errstate(all="ignore"):
                W, f, r, u, x0, H, V, y = self.forward_state(pp, RR, L0[idx], yy)
            e = W * scale
            m = np.where(np.isfinite(e).all(-1), np.einsum("si,si->s", e, e), np.inf)
            return e, m, f, r, u, x0, H, V, y

        e, merit, f, r, u, x0, H, V, y = state(p, R, None, np.arange(S))
        Hs, Vs = H.copy(), V.copy()
        act = np.nonzero(np.isfinite(merit))[0]
        e, f, r, u, x0, H, V = e[act], f[act], r[act], u[act], x0[act], H[act], V[act]
        conv = np.zeros(S, bool)
        for _ in range(iters):
            fin = merit[act] < 1e-24
            conv[act[fin]] = True
            keep = ~fin
            act, e, f, r, u, x0, H, V = act[keep], e[keep], f[keep], r[keep], u[keep], \
                x0[keep], H[keep], V[keep]
            if act.size == 0:
                break
            with np.errstate(all="ignore"):
                k = self.cable_k(u, x0, H, V, L0[act])
                rx = skew(r)
                J = np.zeros((act.size, 6, 6))
                J[:, :3, :3] = -k.sum(1)
                J[:, :3, 3:] = (k @ rx).sum(1)
                J[:, 3:, :3] = -(rx @ k).sum(1)
                J[:, 3:, 3:] = (rx @ k @ rx + skew(f) @ rx).sum(1)
                J = J * scale[None, :, None]
                d = np.zeros((act.size, 6))
                okj = np.isfinite(J).all((1, 2)) & (np.abs(np.linalg.det(J)) > 1e-300)
                gi = np.nonzero(okj)[0]
                if gi.size:
                    d[gi] = -np.linalg.solve(J[gi], e[gi][..., None])[..., 0]
            d = np.where(np.isfinite(d), d, 0.0)
            # Limit a step to 20 m / 0.3 rad.
            mag = np.maximum(np.linalg.norm(d[:, :3], axis=1) / 20.0,
                             np.linalg.norm(d[:, 3:], axis=1) / 0.3)
            d *= np.minimum(1.0, 1.0 / np.maximum(mag, 1e-300))[:, None]
            alpha = np.ones(act.size)
            acc = np.zeros(act.size, bool)
            for _ in range(20):
                todo = np.nonzero(~acc)[0]
                if todo.size == 0:
                    break
                ia = act[todo]
                pt = p[ia] + alpha[todo, None] * d[todo, :3]
                Rt = rotvec_to_matrix(alpha[todo, None] * d[todo, 3:]) @ R[ia]
                et, mt, *_rest, yt = state(pt, Rt, y[ia], ia)
                okk = mt < merit[ia] * (1 - 1e-4 * alpha[todo])
                sel = ia[okk]
                p[sel], R[sel], y[sel], merit[sel] = pt[okk], Rt[okk], yt[okk], mt[okk]
                acc[todo[okk]] = True
                alpha[todo[~okk]] *= 0.5
            act = act[acc]
            if act.size == 0:
                break
            e, m2, f, r, u, x0, H, V, yy = state(p[act], R[act], y[act], act)
            merit[act], y[act] = m2, yy
            Hs[act], Vs[act] = H, V
        fin = merit[act] < 1e-24
        conv[act[fin]] = True
        # Final forces of every converged start.
        cidx = np.nonzero(conv)[0]
        if cidx.size:
            _, _, _, _, _, _, H, V, _ = state(p[cidx], R[cidx], y[cidx], cidx)
            Hs[cidx], Vs[cidx] = H, V
        return p, R, Hs, Vs, conv

    # ---------------------------------------------------------------- stiffness
    def fd_stiffness(self, p, R, L0, step_m=1e-3):
        """Tangent stiffness at fixed lengths (backstays: C = L0 - (Lb/EA) T_anchor fixed) by
        central differences of the restoring wrench; returns K (6x6, symmetrised) and the
        eigenvalues of S K S, S = diag(1,1,1,1/ell,1/ell,1/ell)."""
        W0, f0, r0, u0, x00, H0, V0, y0 = self.forward_state(p[None], R[None], L0[None])
        T0 = np.hypot(H0, V0 + self.w * L0)[0]
        Cfix = L0 - self.lb * self.c * T0
        steps = np.concatenate([np.full(3, step_m), np.full(3, step_m / self.ell)])
        deltas = []
        for j in range(6):
            for sgn in (1, -1):
                d = np.zeros(6)
                d[j] = sgn * steps[j]
                deltas.append(d)
        deltas = np.array(deltas)
        pp = p[None] + deltas[:, :3]
        RR = rotvec_to_matrix(deltas[:, 3:]) @ R[None]
        r, u, x0, h = self.geometry(pp, RR)
        L = np.broadcast_to(L0, (12, self.n)).copy()
        y = np.broadcast_to(y0, (12, self.n)).copy()
        for _ in range(60):
            H, V, y = self.cable_from_length(x0, h, L, y)
            if not np.any(self.lb > 0):
                break
            Ta = np.hypot(H, V + self.w * L)
            Ln = Cfix + self.lb * self.c * Ta
            if np.max(np.abs(Ln - L)) < 1e-13 * np.max(L0):
                L = Ln
                H, V, y = self.cable_from_length(x0, h, L, y)
                break
            L = Ln
        Wp, _ = self.wrench(r, u, H, V)
        K = np.zeros((6, 6))
        for j in range(6):
            K[:, j] = -(Wp[2 * j] - Wp[2 * j + 1]) / (2 * steps[j])
        K = 0.5 * (K + K.T)
        if not np.all(np.isfinite(K)):
            return K, np.full(6, np.nan)
        S = np.diag([1, 1, 1, 1 / self.ell, 1 / self.ell, 1 / self.ell])
        ev = np.linalg.eigvalsh(S @ K @ S)
        return K, ev
