//! One elastic catenary cable (physics.md, "One cable").
//!
//! The cable runs from the body attachment `P` (arc length `s = 0`) to the anchor `A`
//! (`s = L0`, unstretched). Its state is `H > 0`, the horizontal tension, and `V`, the vertical
//! force the cable exerts on the body (up positive). With `w` the weight per unstretched metre and
//! `EA` the axial stiffness (`1/EA = 0` for an inextensible cable), the anchor's position relative
//! to `P` is
//!
//! ```text
//! x(s) = H s / EA + (H / w) [asinh((V + w s)/H) − asinh(V/H)]
//! z(s) = (V s + w s²/2) / EA + (1 / w) [hypot(H, V + w s) − hypot(H, V)]
//! ```
//!
//! evaluated here in forms that do not cancel and do not overflow for tensions up to about
//! 1e100 N (the closure's shared reciprocal `1/((T0 + T1) T0 T1)` sets that bound):
//! `asinh(b) − asinh(a)` by [`asinh_diff`] and
//! `hypot(H, V + wL) − hypot(H, V) = wL (2V + wL) / (T0 + T1)`.
//! No `cosh(x0/a)` is ever formed, so long light spans (the paper's overflow-prone form) are safe.
//!
//! A cable closes when `x(L0) = span` and `z(L0) = rise`: two equations in `(H, V, L0)`. Given `L0`
//! we solve for `(H, V)` ([`solve_from_length`]); given `H` for `(V, L0)`
//! ([`solve_from_horizontal_tension`], closed form when inextensible). [`closure`] gives both
//! closure functions and their analytic partial derivatives, which the multi-cable solvers use.
//!
//! A vertical cable (span below [`VERTICAL_SPAN_M`]) has `H = 0`; there `z(V)` is piecewise linear
//! and solved in closed form (including the folded, "U" state whose limit the catenary reaches as
//! the span shrinks).

use crate::error::{Result, SolverError, finite, non_negative, positive};

/// Below this horizontal span (m) a cable is treated as vertical (`H = 0`, closed form).
pub const VERTICAL_SPAN_M: f64 = 1e-9;

pub use crate::system::CableParams;

/// `sqrt(a² + b²)`: a plain square root (much faster than `hypot`) unless that would overflow.
#[inline]
pub(crate) fn hyp(a: f64, b: f64) -> f64 {
    let (a, b) = (a.abs(), b.abs());
    if a < 1e150 && b < 1e150 {
        (a * a + b * b).sqrt()
    } else {
        a.hypot(b)
    }
}

/// `asinh(a + d) − asinh(a)` for `d ≥ 0`, without cancellation when `a` is large or `d` small.
#[inline]
pub fn asinh_diff(a: f64, d: f64) -> f64 {
    let b = a + d;
    if a >= 0.0 {
        let sa = hyp(1.0, a);
        let sb = hyp(1.0, b);
        (d * (1.0 + (a + b) / (sa + sb)) / (a + sa)).ln_1p()
    } else if b <= 0.0 {
        asinh_diff(-b, d)
    } else {
        b.asinh() - a.asinh()
    }
}

/// The closure functions `x(L0)`, `z(L0)` at a state, with their partial derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Closure {
    /// Horizontal distance from `P` to the cable's far end, m.
    pub x: f64,
    /// Height of the far end above `P`, m.
    pub z: f64,
    /// `[∂x/∂H, ∂x/∂V, ∂x/∂L0]`.
    pub dx: [f64; 3],
    /// `[∂z/∂H, ∂z/∂V, ∂z/∂L0]`.
    pub dz: [f64; 3],
}

/// What the closure and its Jacobian share: the end point and the tensions at both ends.
struct Shape {
    x: f64,
    z: f64,
    t0: f64,
    t1: f64,
    v1: f64,
    d: f64,
    c: f64,
    /// `T0·T1`.
    t01: f64,
    /// `1 / (T0·T1·(T0 + T1))`: the one division the closure's terms share.
    inv: f64,
}

#[inline(always)]
fn shape(params: &CableParams, h_n: f64, v_n: f64, t0: f64, l0_m: f64) -> Shape {
    let w = params.weight_n_per_m;
    let c = params.compliance();
    let wl = w * l0_m;
    let v1 = v_n + wl;
    let t1 = hyp(h_n, v1);
    let t01 = t0 * t1;
    let inv = 1.0 / ((t0 + t1) * t01);
    // (V + V1) / (T0 + T1)
    let mean_slope = (v_n + v1) * t01 * inv;
    // asinh(V1/H) − asinh(V/H), reusing T0 = H·sqrt(1 + (V/H)²) and T1 (see `asinh_diff`).
    // The reciprocals of quantities fixed along a cable are written as such, so that the
    // points of one cable share them.
    let d = if v_n >= 0.0 {
        (wl * (1.0 + mean_slope) * (1.0 / (v_n + t0))).ln_1p()
    } else if v1 <= 0.0 {
        (wl * (1.0 - mean_slope) / (t1 - v1)).ln_1p()
    } else {
        ((v1 + t1) / h_n).ln() + ((t0 - v_n) / h_n).ln()
    };
    let x = h_n * l0_m * c + h_n / w * d;
    let z = (v_n * l0_m + 0.5 * w * l0_m * l0_m) * c + l0_m * mean_slope;
    Shape {
        x,
        z,
        t0,
        t1,
        v1,
        d,
        c,
        t01,
        inv,
    }
}

/// Evaluates the closure at `(H, V, L0)` with its analytic Jacobian. `H` must be > 0.
#[inline]
pub fn closure(params: &CableParams, h_n: f64, v_n: f64, l0_m: f64) -> Closure {
    closure_from(params, h_n, v_n, hyp(h_n, v_n), l0_m)
}

/// [`closure`] with the tension at `P`, `T0 = √(H² + V²)`, given: it does not depend on `L0`,
/// so one value serves every point along a cable (the quasi-static mass integrates over them).
#[inline(always)]
pub(crate) fn closure_from(
    params: &CableParams,
    h_n: f64,
    v_n: f64,
    t0: f64,
    l0_m: f64,
) -> Closure {
    let w = params.weight_n_per_m;
    let Shape {
        x,
        z,
        t0,
        t1,
        v1,
        d,
        c,
        t01,
        inv,
    } = shape(params, h_n, v_n, t0, l0_m);
    // T0·T1 − V·V1 without cancellation.
    let vv = v_n * v1;
    let q = if vv > 0.0 {
        let h2 = h_n * h_n;
        h2 * (v_n * v_n + v1 * v1 + h2) / (t01 + vv)
    } else {
        t01 - vv
    };
    // (1/w)(V1/T1 − V/T0)
    let dslope = l0_m * (h_n * h_n + q) * inv;
    let x_v = -h_n * l0_m * (v_n + v1) * inv;
    let z_v = l0_m * c + dslope;
    let x_h = l0_m * c + d * (1.0 / w) - dslope;
    // 1/T1 = T0·(T0 + T1)·inv
    let inv_t1 = t0 * (t0 + t1) * inv;
    let x_l = h_n * c + h_n * inv_t1;
    let z_l = v1 * c + v1 * inv_t1;
    Closure {
        x,
        z,
        dx: [x_h, x_v, x_l],
        dz: [x_v, z_v, z_l],
    }
}

/// Position `(x, z)` of the point at unstretched arc length `s` from `P`, relative to `P`.
/// Valid for `H ≥ 0` (`H = 0`: vertical cable).
pub fn point_at(params: &CableParams, h_n: f64, v_n: f64, s_m: f64) -> (f64, f64) {
    if s_m <= 0.0 {
        return (0.0, 0.0);
    }
    if h_n <= 0.0 {
        return (0.0, vertical_z(params, v_n, s_m));
    }
    let c = shape(params, h_n, v_n, hyp(h_n, v_n), s_m);
    (c.x, c.z)
}

/// `z(L0)` of a vertical cable (`H = 0`): piecewise linear and non-decreasing in `V`.
fn vertical_z(params: &CableParams, v_n: f64, l0_m: f64) -> f64 {
    let w = params.weight_n_per_m;
    (v_n * l0_m + 0.5 * w * l0_m * l0_m) * params.compliance()
        + ((v_n + w * l0_m).abs() - v_n.abs()) / w
}

/// Where a cable is lowest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowestPoint {
    /// Horizontal distance from the body attachment `P`, m.
    pub span_m: f64,
    /// Height relative to `P` (negative: below it), m.
    pub rise_m: f64,
    /// Unstretched arc length from `P`, m.
    pub arc_length_m: f64,
    /// Which part of the cable: the body end, the anchor end or between them (a sag below both).
    pub location: LowestLocation,
}

/// Where along the cable its lowest point lies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LowestLocation {
    /// At the body attachment.
    Body,
    /// At the anchor.
    Anchor,
    /// Between the ends: the sag dips below both.
    Interior,
}

impl LowestLocation {
    /// Lower-case name used on the wire.
    pub fn as_str(&self) -> &'static str {
        match self {
            LowestLocation::Body => "body",
            LowestLocation::Anchor => "anchor",
            LowestLocation::Interior => "interior",
        }
    }
}

/// A solved cable: its geometry, material and state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CableSolution {
    /// Horizontal span from `P` to `A`, m.
    pub span_m: f64,
    /// Height of `A` above `P`, m.
    pub rise_m: f64,
    /// Material.
    pub params: CableParams,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Horizontal tension, N (0 for a vertical cable).
    pub horizontal_tension_n: f64,
    /// Vertical force of the cable on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Newton iterations used (0 for a closed form).
    pub iterations: usize,
}

impl CableSolution {
    /// Vertical force of the cable on the anchor, down positive: `V + w L0`.
    pub fn vertical_force_anchor_n(&self) -> f64 {
        self.vertical_force_body_n + self.params.weight_n_per_m * self.unstretched_length_m
    }
    /// Tension at the body end.
    pub fn tension_body_n(&self) -> f64 {
        hyp(self.horizontal_tension_n, self.vertical_force_body_n)
    }
    /// Tension at the anchor end.
    pub fn tension_anchor_n(&self) -> f64 {
        hyp(self.horizontal_tension_n, self.vertical_force_anchor_n())
    }
    /// Largest tension along the cable (always at one of the ends).
    pub fn tension_max_n(&self) -> f64 {
        self.tension_body_n().max(self.tension_anchor_n())
    }
    /// Smallest tension along the cable: `H` where the lowest point lies between the ends
    /// (`V < 0 < V + w L0`), else the smaller end tension.
    pub fn tension_min_n(&self) -> f64 {
        let v = self.vertical_force_body_n;
        if v < 0.0 && self.vertical_force_anchor_n() > 0.0 {
            self.horizontal_tension_n
        } else {
            self.tension_body_n().min(self.tension_anchor_n())
        }
    }
    /// The lowest point of the cable.
    pub fn lowest_point(&self) -> LowestPoint {
        let w = self.params.weight_n_per_m;
        let v = self.vertical_force_body_n;
        let s_star = -v / w;
        if s_star > 0.0 && s_star < self.unstretched_length_m {
            let (x, z) = point_at(&self.params, self.horizontal_tension_n, v, s_star);
            LowestPoint {
                span_m: x,
                rise_m: z,
                arc_length_m: s_star,
                location: LowestLocation::Interior,
            }
        } else if self.rise_m >= 0.0 {
            LowestPoint {
                span_m: 0.0,
                rise_m: 0.0,
                arc_length_m: 0.0,
                location: LowestLocation::Body,
            }
        } else {
            LowestPoint {
                span_m: self.span_m,
                rise_m: self.rise_m,
                arc_length_m: self.unstretched_length_m,
                location: LowestLocation::Anchor,
            }
        }
    }
    /// `n ≥ 2` points `(x, z)` along the cable relative to `P`, evenly spaced in arc length, for
    /// drawing. The last point is the anchor (to solver precision).
    pub fn curve(&self, n: usize) -> Vec<(f64, f64)> {
        let n = n.max(2);
        (0..n)
            .map(|k| {
                let s = self.unstretched_length_m * k as f64 / (n - 1) as f64;
                point_at(
                    &self.params,
                    self.horizontal_tension_n,
                    self.vertical_force_body_n,
                    s,
                )
            })
            .collect()
    }
    /// Closure residual `(x(L0) − span, z(L0) − rise)`, m.
    pub fn closure_residual_m(&self) -> (f64, f64) {
        let (x, z) = point_at(
            &self.params,
            self.horizontal_tension_n,
            self.vertical_force_body_n,
            self.unstretched_length_m,
        );
        (x - self.span_m, z - self.rise_m)
    }
}

fn check_geometry(span_m: f64, rise_m: f64) -> Result<()> {
    non_negative("span_m", span_m)?;
    finite("rise_m", rise_m)?;
    Ok(())
}

fn geometry_error(reason: String) -> SolverError {
    SolverError::CableGeometry {
        index: None,
        reason,
    }
}

const MAX_ITER: usize = 100;

/// Solves a cable of given unstretched length: `(span, rise, L0) → (H, V)`.
///
/// `guess` (e.g. the previous time step's `(H, V)`) speeds it up; without one the
/// Peyrot–Goulois estimate is used. Errors: invalid inputs, an inextensible cable shorter than
/// its chord, or (never seen in tests) no convergence.
pub fn solve_from_length(
    span_m: f64,
    rise_m: f64,
    params: &CableParams,
    unstretched_length_m: f64,
    guess: Option<(f64, f64)>,
) -> Result<CableSolution> {
    check_geometry(span_m, rise_m)?;
    let l0 = positive("unstretched_length_m", unstretched_length_m)?;
    let c = params.compliance();
    let chord = span_m.hypot(rise_m);
    let mut sol = CableSolution {
        span_m,
        rise_m,
        params: *params,
        unstretched_length_m: l0,
        horizontal_tension_n: 0.0,
        vertical_force_body_n: 0.0,
        iterations: 0,
    };
    if c == 0.0 && l0 <= chord * (1.0 + 1e-14) && span_m > VERTICAL_SPAN_M {
        return Err(geometry_error(format!(
            "an inextensible cable of {l0} m cannot span the {chord} m chord between its ends"
        )));
    }
    if span_m <= VERTICAL_SPAN_M {
        sol.vertical_force_body_n = solve_vertical(params, rise_m, l0)?;
        return Ok(sol);
    }
    let (mut h, mut v) = match guess {
        Some((h, v)) if h.is_finite() && v.is_finite() && h > 0.0 => (h, v),
        _ => initial_guess(span_m, rise_m, params, l0),
    };
    let scale = span_m.max(rise_m.abs()).max(l0);
    let tol = 1e-13 * scale;
    let residual = |h: f64, v: f64| {
        let cl = closure(params, h, v, l0);
        (cl, cl.x - span_m, cl.z - rise_m)
    };
    let (mut cl, mut rx, mut rz) = residual(h, v);
    let mut norm = rx.hypot(rz);
    for it in 0..MAX_ITER {
        if norm <= tol {
            sol.horizontal_tension_n = h;
            sol.vertical_force_body_n = v;
            sol.iterations = it;
            return Ok(sol);
        }
        let (a, b, cc, d) = (cl.dx[0], cl.dx[1], cl.dz[0], cl.dz[1]);
        let det = a * d - b * cc;
        if !det.is_finite() || det == 0.0 {
            break;
        }
        let dh = -(d * rx - b * rz) / det;
        let dv = -(-cc * rx + a * rz) / det;
        if dh.abs() < 1e-9 * h && dv.abs() < 1e-9 * h.hypot(v) {
            // The residual after a step this small is of the order of its square.
            sol.horizontal_tension_n = h + dh;
            sol.vertical_force_body_n = v + dv;
            sol.iterations = it + 1;
            return Ok(sol);
        }
        // Keep H positive: never shrink it by more than a factor of 10 in one step.
        let mut alpha: f64 = 1.0;
        if h + dh < 0.1 * h {
            alpha = 0.9 * h / -dh;
        }
        let mut accepted = false;
        for _ in 0..60 {
            let (hn, vn) = (h + alpha * dh, v + alpha * dv);
            let (cn, rxn, rzn) = residual(hn, vn);
            let nn = rxn.hypot(rzn);
            if nn.is_finite() && nn < norm * (1.0 - 1e-4 * alpha) || nn <= tol {
                (h, v, cl, rx, rz, norm) = (hn, vn, cn, rxn, rzn, nn);
                accepted = true;
                break;
            }
            alpha *= 0.5;
        }
        if !accepted {
            // Stalled at rounding level: accept if close enough for any practical purpose.
            if norm <= 1e-9 * scale {
                sol.horizontal_tension_n = h;
                sol.vertical_force_body_n = v;
                sol.iterations = it + 1;
                return Ok(sol);
            }
            return Err(SolverError::NoConvergence {
                reason: "line search failed for one cable".into(),
                residual: norm,
                iterations: it + 1,
            });
        }
    }
    if norm <= 1e-9 * scale {
        sol.horizontal_tension_n = h;
        sol.vertical_force_body_n = v;
        sol.iterations = MAX_ITER;
        return Ok(sol);
    }
    Err(SolverError::NoConvergence {
        reason: "one cable did not converge".into(),
        residual: norm,
        iterations: MAX_ITER,
    })
}

/// Peyrot–Goulois starting point (or a stretched straight cable when `L0` ≤ chord).
fn initial_guess(span_m: f64, rise_m: f64, params: &CableParams, l0: f64) -> (f64, f64) {
    let w = params.weight_n_per_m;
    let chord = span_m.hypot(rise_m);
    let ratio = (l0 * l0 - rise_m * rise_m) / (span_m * span_m) - 1.0;
    if ratio <= 1e-12 {
        // Taut or shorter than the chord (only possible when elastic): straight stretched cable.
        let ea = params.ea_n.unwrap_or(1e12 * w * chord);
        let t = (ea * (chord / l0 - 1.0)).max(w * l0);
        return (t * span_m / chord, t * rise_m / chord - 0.5 * w * l0);
    }
    let lambda = (3.0 * ratio).sqrt().max(1e-6);
    let h = w * span_m / (2.0 * lambda);
    let coth = 1.0 / lambda.tanh();
    (h, 0.5 * w * (rise_m * coth - l0))
}

/// `V` of a vertical cable (`H = 0`) from its length: `z(V) = rise` (piecewise linear).
fn solve_vertical(params: &CableParams, rise_m: f64, l0: f64) -> Result<f64> {
    let w = params.weight_n_per_m;
    let c = params.compliance();
    let base = 0.5 * w * l0 * l0 * c; // stretch from the cable's own weight
    // Folded region −wL ≤ V ≤ 0: z = V L c + base + (2V + wL)/w.
    let slope_fold = l0 * c + 2.0 / w;
    let z_at0 = base + l0; // V = 0
    let z_at_minus = -w * l0 * l0 * c + base - l0; // V = −wL
    if rise_m >= z_at0 {
        if c == 0.0 {
            return if rise_m <= z_at0 * (1.0 + 1e-12) {
                Err(geometry_error(
                    "the tension of a vertical inextensible cable whose length equals the height \
                     difference is not determined by its length"
                        .into(),
                ))
            } else {
                Err(geometry_error(format!(
                    "an inextensible vertical cable of {l0} m cannot reach {rise_m} m"
                )))
            };
        }
        Ok((rise_m - z_at0) / (l0 * c))
    } else if rise_m <= z_at_minus {
        if c == 0.0 {
            return if rise_m >= z_at_minus * (1.0 + 1e-12) {
                Err(geometry_error(
                    "the tension of a vertical inextensible cable whose length equals the height \
                     difference is not determined by its length"
                        .into(),
                ))
            } else {
                Err(geometry_error(format!(
                    "an inextensible vertical cable of {l0} m cannot reach {rise_m} m"
                )))
            };
        }
        Ok(-w * l0 + (rise_m - z_at_minus) / (l0 * c))
    } else {
        Ok(-w * l0 + (rise_m - z_at_minus) / slope_fold)
    }
}

/// Solves a cable of given horizontal tension: `(span, rise, H) → (V, L0)` — what the inverse
/// problem needs per cable. Closed form when inextensible:
/// `L0 = hypot(rise, 2(H/w) sinh k)`, `V = (w/2)(rise·coth k − L0)`, `k = span·w/(2H)`;
/// Newton on `(V, L0)` from there when elastic.
pub fn solve_from_horizontal_tension(
    span_m: f64,
    rise_m: f64,
    params: &CableParams,
    horizontal_tension_n: f64,
) -> Result<CableSolution> {
    check_geometry(span_m, rise_m)?;
    let h = positive("horizontal_tension_n", horizontal_tension_n)?;
    if span_m <= VERTICAL_SPAN_M {
        return Err(geometry_error(
            "a vertical cable carries no horizontal tension; give its unstretched length instead"
                .into(),
        ));
    }
    let (v0, l0) = inextensible_from_h(span_m, rise_m, params.weight_n_per_m, h)?;
    let mut sol = CableSolution {
        span_m,
        rise_m,
        params: *params,
        unstretched_length_m: l0,
        horizontal_tension_n: h,
        vertical_force_body_n: v0,
        iterations: 0,
    };
    if params.ea_n.is_none() {
        return Ok(sol);
    }
    let (mut v, mut l) = (v0, l0);
    let scale = span_m.max(rise_m.abs()).max(l0);
    let tol = 1e-13 * scale;
    for it in 0..MAX_ITER {
        let cl = closure(params, h, v, l);
        let (rx, rz) = (cl.x - span_m, cl.z - rise_m);
        if rx.hypot(rz) <= tol || it == MAX_ITER - 1 {
            if rx.hypot(rz) > 1e-9 * scale {
                return Err(SolverError::NoConvergence {
                    reason: "one cable (from H) did not converge".into(),
                    residual: rx.hypot(rz),
                    iterations: it,
                });
            }
            sol.vertical_force_body_n = v;
            sol.unstretched_length_m = l;
            sol.iterations = it;
            return Ok(sol);
        }
        let (a, b, c, d) = (cl.dx[1], cl.dx[2], cl.dz[1], cl.dz[2]);
        let det = a * d - b * c;
        let dv = -(d * rx - b * rz) / det;
        let mut dl = -(-c * rx + a * rz) / det;
        if !dv.is_finite() || !dl.is_finite() {
            break;
        }
        if l + dl < 0.1 * l {
            dl = -0.9 * l;
        }
        v += dv;
        l += dl;
    }
    Err(SolverError::NoConvergence {
        reason: "one cable (from H) did not converge".into(),
        residual: f64::NAN,
        iterations: MAX_ITER,
    })
}

/// The inextensible closed form `(span, rise, w, H) → (V, L0)`.
pub(crate) fn inextensible_from_h(span_m: f64, rise_m: f64, w: f64, h: f64) -> Result<(f64, f64)> {
    let k = 0.5 * span_m * w / h;
    // sinh overflows at k ≈ 710; long before that the cable is absurdly long. Refuse past
    // k = 300 (a cable e^300 times its span) as slack rather than return inf.
    if k > 300.0 {
        return Err(geometry_error(format!(
            "horizontal tension {h} N is far too small for a {span_m} m span of {w} N/m: \
             the cable would hang slack (span·w/2H = {k:.1})"
        )));
    }
    let s = 2.0 * h / w * k.sinh();
    let l0 = rise_m.hypot(s);
    let coth = 1.0 / k.tanh();
    let v = 0.5 * w * (rise_m * coth - l0);
    Ok((v, l0))
}
