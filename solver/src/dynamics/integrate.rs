//! Time integration of the lumped model: the generalised-α method (Chung & Hulbert 1993) with a
//! Newton iteration on every step, the axial stiffness implicit, so that steps of the motion of
//! interest (hundredths of a second) stay stable although the segments' axial modes are at kHz.
//! Second order; `ρ∞` (the spectral radius at infinite frequency) damps what the steps cannot
//! resolve (`ρ∞ = 1`: the trapezoidal rule, no numerical damping). The step is controlled by the
//! local error of the body's motion (Zienkiewicz & Xie's estimate `(β − 1/6) h² (aₙ₊₁ − aₙ)`).
//! The body's rotation within a step is a rotation vector `θ` about its attitude at the step's
//! start (`q = exp(θ) qₙ`, `ω ≈ θ̇` within the step: an error of order `h² |ω|²`).
//!
//! The static equilibrium of the same model (what a run starts from, and what the linearised
//! modes expand about) is Newton's method on the same residual without inertia.

use nalgebra::{UnitQuaternion, Vector3, Vector6};

use crate::dynamics::arrow::{Arrow, ArrowVec, Factor};
use crate::dynamics::lumped::{Config, Lumped, TangentCoefficients};

/// What drives the model: the winches' commanded unstretched lengths and an external load.
pub trait Drive {
    /// Commanded unstretched length of every cable at `t` (with a backstay: the span's length
    /// at the start's anchor tension), m, into `lengths`.
    fn winches(&self, t: f64, lengths: &mut [f64]);
    /// External force and moment (about the centre of mass) on the body at `t`, world, N and N·m.
    fn load(&self, t: f64) -> Vector6<f64>;
}

/// The generalised-α parameters for a spectral radius `ρ∞ ∈ [0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alpha {
    /// `α_m`.
    pub am: f64,
    /// `α_f`.
    pub af: f64,
    /// Newmark's `β`.
    pub beta: f64,
    /// Newmark's `γ`.
    pub gamma: f64,
    /// The spectral radius it was built from.
    pub rho_inf: f64,
}

impl Alpha {
    /// Chung & Hulbert's second-order, unconditionally stable choice.
    pub fn new(rho_inf: f64) -> Alpha {
        let r = rho_inf.clamp(0.0, 1.0);
        let am = (2.0 * r - 1.0) / (r + 1.0);
        let af = r / (r + 1.0);
        let gamma = 0.5 - am + af;
        let beta = 0.25 * (1.0 - am + af).powi(2);
        Alpha {
            am,
            af,
            beta,
            gamma,
            rho_inf: r,
        }
    }
}

/// Why a step failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepFailure {
    /// Newton did not converge (or met a singular matrix) within its iterations.
    NoConvergence,
    /// The state left the finite numbers.
    NotFinite,
}

/// What one accepted step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// Newton iterations.
    pub iterations: usize,
    /// The local error estimate, scaled by the tolerances (≤ 1 accepted).
    pub error: f64,
}

/// Scratch space for the steps (sized on first use).
#[derive(Debug, Default)]
pub struct Work {
    arrow: Arrow,
    factor: Factor,
    lengths: Vec<f64>,
}

/// Tolerances of the step control: the body's local position and rotation error per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// m.
    pub position_m: f64,
    /// rad.
    pub rotation_rad: f64,
}

/// Newton iterations per step at most.
const NEWTON_MAX: usize = 25;
/// Convergence of a step: every increment below this, m (rad for the rotation).
const NEWTON_TOL: f64 = 1e-9;

/// Sets every cable's anchor segment to the commanded length at `t` (the other segments keep
/// theirs).
fn apply_winches(model: &mut Lumped, drive: &impl Drive, t: f64, work: &mut Work) {
    let n = model.cables.len();
    work.lengths.resize(n, 0.0);
    drive.winches(t, &mut work.lengths);
    for (c, &l) in model.cables.iter_mut().zip(&work.lengths) {
        let k = c.seg.len() - 1;
        let others: f64 = c.seg[..k].iter().sum();
        // A cable hauled in past its other segments keeps a sliver (the remesh merges it).
        c.seg[k] = (l - others).max(1e-3 * c.nominal_m);
    }
}

/// One generalised-α step of length `h` from `t`. Accepted (`error ≤ 1`): the model holds the
/// state at `t + h`; rejected (`error > 1`) or failed: the model is unchanged.
#[allow(clippy::too_many_arguments)]
pub fn step(
    model: &mut Lumped,
    t: f64,
    h: f64,
    alpha: &Alpha,
    drive: &impl Drive,
    damping: bool,
    tol: &Tolerance,
    work: &mut Work,
) -> Result<StepReport, StepFailure> {
    let old = model.clone();
    let r = step_inner(model, &old, t, h, alpha, drive, damping, tol, work);
    if !matches!(r, Ok(rep) if rep.error <= 1.0) {
        *model = old;
    }
    r
}

#[allow(clippy::too_many_arguments)]
fn step_inner(
    model: &mut Lumped,
    old: &Lumped,
    t: f64,
    h: f64,
    al: &Alpha,
    drive: &impl Drive,
    damping: bool,
    tol: &Tolerance,
    work: &mut Work,
) -> Result<StepReport, StepFailure> {
    let Alpha {
        am,
        af,
        beta,
        gamma,
        ..
    } = *al;
    let tf = t + (1.0 - af) * h;
    let h2 = h * h;
    // Newmark: acc(x) = (x − xₙ − h vₙ − h² (½ − β) aₙ)/(β h²), vel = vₙ + h((1 − γ) aₙ + γ acc).
    let acc_of = |x: Vector3<f64>, x0: Vector3<f64>, v0: Vector3<f64>, a0: Vector3<f64>| {
        (x - x0 - v0 * h - a0 * (h2 * (0.5 - beta))) / (beta * h2)
    };
    let vel_of = |acc: Vector3<f64>, v0: Vector3<f64>, a0: Vector3<f64>| {
        v0 + (a0 * (1.0 - gamma) + acc * gamma) * h
    };
    // The winch at the intermediate time (its masses and rest lengths there).
    apply_winches(model, drive, tf, work);
    let load = drive.load(tf);
    // Predictor: constant acceleration.
    let b0 = old.body;
    let mut p1 = b0.p + b0.v * h + b0.a * (0.5 * h2);
    let mut th1 = b0.w * h + b0.alpha * (0.5 * h2);
    let mut xs: Vec<Vec<Vector3<f64>>> = old
        .cables
        .iter()
        .map(|c| {
            c.x.iter()
                .zip(&c.v)
                .zip(&c.a)
                .map(|((x, v), a)| x + v * h + a * (0.5 * h2))
                .collect()
        })
        .collect();
    let coeff = TangentCoefficients {
        cm: (1.0 - am) / (beta * h2),
        ck: 1.0 - af,
        cc: (1.0 - af) * gamma / (beta * h),
    };
    let rigid = model.rigid();
    let mut iterations = 0;
    let mut converged = false;
    let mut cfg = Config {
        p: b0.p,
        q: b0.q,
        v: b0.v,
        w: b0.w,
        x: xs.clone(),
        xv: xs.clone(),
    };
    while iterations < NEWTON_MAX {
        iterations += 1;
        // The intermediate configuration.
        let a_p = acc_of(p1, b0.p, b0.v, b0.a);
        let a_th = acc_of(th1, Vector3::zeros(), b0.w, b0.alpha);
        let v_p = vel_of(a_p, b0.v, b0.a);
        let v_th = vel_of(a_th, b0.w, b0.alpha);
        cfg.p = b0.p * af + p1 * (1.0 - af);
        cfg.q = UnitQuaternion::from_scaled_axis(th1 * (1.0 - af)) * b0.q;
        cfg.v = b0.v * af + v_p * (1.0 - af);
        cfg.w = b0.w * af + v_th * (1.0 - af);
        let mut node_acc = Vec::with_capacity(xs.len());
        for (ci, c) in old.cables.iter().enumerate() {
            let mut accs = Vec::with_capacity(c.x.len());
            for j in 0..c.x.len() {
                let acc = acc_of(xs[ci][j], c.x[j], c.v[j], c.a[j]);
                let vel = vel_of(acc, c.v[j], c.a[j]);
                cfg.x[ci][j] = c.x[j] * af + xs[ci][j] * (1.0 - af);
                cfg.xv[ci][j] = c.v[j] * af + vel * (1.0 - af);
                accs.push(acc);
            }
            node_acc.push(accs);
        }
        let forces = model.evaluate(&cfg, damping, Some((coeff, &mut work.arrow)));
        // Residual M a_m + gyro − F − load.
        let mut res = model.zeros();
        let mut acc_b = Vector6::zeros();
        acc_b
            .fixed_rows_mut::<3>(0)
            .copy_from(&(b0.a * am + a_p * (1.0 - am)));
        acc_b
            .fixed_rows_mut::<3>(3)
            .copy_from(&(b0.alpha * am + a_th * (1.0 - am)));
        let m6 = model.body_mass(&cfg.q);
        res.body = m6 * acc_b + model.body_gyro(&cfg.q, &cfg.w) - forces.body - load;
        for (ci, c) in model.cables.iter().enumerate() {
            for j in 0..c.x.len() {
                let acc_m = old.cables[ci].a[j] * am + node_acc[ci][j] * (1.0 - am);
                res.nodes[ci][j] = acc_m * c.node_mass(j + 1) - forces.nodes[ci][j];
            }
        }
        if !rigid {
            pin_rotation(&mut work.arrow, &mut res);
        }
        res.scale(-1.0);
        if work.factor.refactor(&work.arrow, false).is_none() {
            return Err(StepFailure::NoConvergence);
        }
        let dx = work
            .factor
            .solve(&work.arrow, &res)
            .ok_or(StepFailure::NoConvergence)?;
        p1 += dx.body.fixed_rows::<3>(0);
        th1 += dx.body.fixed_rows::<3>(3);
        for (ci, d) in dx.nodes.iter().enumerate() {
            for (x, dd) in xs[ci].iter_mut().zip(d) {
                *x += dd;
            }
        }
        let step = dx.max_abs();
        if !step.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        if step < NEWTON_TOL {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(StepFailure::NoConvergence);
    }
    // Accept: the state at t + h.
    let a_p = acc_of(p1, b0.p, b0.v, b0.a);
    let a_th = acc_of(th1, Vector3::zeros(), b0.w, b0.alpha);
    let e_p = (a_p - b0.a).norm() * (beta - 1.0 / 6.0).abs() * h2;
    let e_th = (a_th - b0.alpha).norm() * (beta - 1.0 / 6.0).abs() * h2;
    let error = (e_p / tol.position_m).max(if rigid { e_th / tol.rotation_rad } else { 0.0 });
    {
        let b = &mut model.body;
        b.p = p1;
        b.v = vel_of(a_p, b0.v, b0.a);
        b.a = a_p;
        b.q = UnitQuaternion::from_scaled_axis(th1) * b0.q;
        b.w = vel_of(a_th, b0.w, b0.alpha);
        b.alpha = a_th;
    }
    for (ci, c) in model.cables.iter_mut().enumerate() {
        let o = &old.cables[ci];
        for j in 0..c.x.len() {
            let acc = acc_of(xs[ci][j], o.x[j], o.v[j], o.a[j]);
            c.v[j] = vel_of(acc, o.v[j], o.a[j]);
            c.a[j] = acc;
            c.x[j] = xs[ci][j];
        }
    }
    apply_winches(model, drive, t + h, work);
    remesh(model);
    if !(model.body.p.amax().is_finite() && error.is_finite()) {
        return Err(StepFailure::NotFinite);
    }
    Ok(StepReport { iterations, error })
}

/// A point mass has no rotation: its three rotation unknowns are pinned at zero.
fn pin_rotation(arrow: &mut Arrow, res: &mut ArrowVec) {
    for i in 3..6 {
        for j in 0..6 {
            arrow.body[(i, j)] = if i == j { 1.0 } else { 0.0 };
            arrow.body[(j, i)] = if i == j { 1.0 } else { 0.0 };
        }
        res.body[i] = 0.0;
    }
    for c in &mut arrow.chains {
        for r in 0..3 {
            for j in 3..6 {
                c.couple[(r, j)] = 0.0;
            }
        }
    }
}

/// Splits the anchor segment past 1.5 nominal lengths (a node at one nominal length from the
/// last node, on the straight line to the anchor, moving with the last node in proportion) and
/// merges it into its neighbour below 0.5.
pub fn remesh(model: &mut Lumped) {
    for c in &mut model.cables {
        loop {
            let n = c.seg.len();
            let last = c.seg[n - 1];
            if last > 1.5 * c.nominal_m {
                let frac = c.nominal_m / last;
                let (x0, v0, a0) = if n >= 2 {
                    (c.x[n - 2], c.v[n - 2], c.a[n - 2])
                } else {
                    // Only a body segment: the new node between the attachment and the anchor
                    // is placed from the anchor side (the attachment is not stored here).
                    break;
                };
                c.x.push(x0 + (c.anchor - x0) * frac);
                c.v.push(v0 * (1.0 - frac));
                c.a.push(a0 * (1.0 - frac));
                c.seg[n - 1] = c.nominal_m;
                c.seg.push(last - c.nominal_m);
            } else if last < 0.5 * c.nominal_m && n >= 3 {
                c.x.pop();
                c.v.pop();
                c.a.pop();
                let l = c.seg.pop().unwrap_or(0.0);
                c.seg[n - 2] += l;
            } else {
                break;
            }
        }
    }
}

/// Why the static solve failed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoEquilibrium;

/// Newton's method on the static balance of every node and the body, from the model's current
/// configuration (the lengths as they are); velocities and accelerations are left zero.
/// Returns the iterations.
pub fn settle(model: &mut Lumped) -> Result<usize, NoEquilibrium> {
    let coeff = TangentCoefficients {
        cm: 0.0,
        ck: 1.0,
        cc: 0.0,
    };
    let mut arrow = Arrow::default();
    let mut factor = Factor::default();
    let rigid = model.rigid();
    let residual = |model: &Lumped, arrow: &mut Arrow| -> (ArrowVec, f64) {
        let cfg = model.config();
        let f = model.evaluate(&cfg, false, Some((coeff, arrow)));
        let mut r = model.zeros();
        r.body = f.body;
        r.nodes = f.nodes;
        if !rigid {
            pin_rotation(arrow, &mut r);
        }
        // r = F; Newton solves K δ = F (K = −∂F/∂x).
        let norm = r.max_abs();
        (r, norm)
    };
    let mut it = 0;
    let (mut r, mut norm) = residual(model, &mut arrow);
    let scale = model.mass * model.g;
    while it < 200 {
        it += 1;
        if factor.refactor(&arrow, false).is_none() {
            return Err(NoEquilibrium);
        }
        let dx = factor.solve(&arrow, &r).ok_or(NoEquilibrium)?;
        let mut f = 1.0;
        let saved = model.clone();
        loop {
            apply_increment(model, &dx, f);
            let (r2, n2) = residual(model, &mut arrow);
            if n2 < norm || f < 1e-3 {
                r = r2;
                norm = n2;
                break;
            }
            *model = saved.clone();
            f *= 0.5;
        }
        if dx.max_abs() * f < 1e-11 || norm < 1e-10 * scale {
            break;
        }
    }
    for c in &mut model.cables {
        c.v.iter_mut().for_each(|v| *v = Vector3::zeros());
        c.a.iter_mut().for_each(|v| *v = Vector3::zeros());
    }
    let b = &mut model.body;
    b.v = Vector3::zeros();
    b.w = Vector3::zeros();
    b.a = Vector3::zeros();
    b.alpha = Vector3::zeros();
    if norm < 1e-7 * scale {
        Ok(it)
    } else {
        Err(NoEquilibrium)
    }
}

/// Moves the configuration by `f · dx` (the body's rotation as a rotation vector).
fn apply_increment(model: &mut Lumped, dx: &ArrowVec, f: f64) {
    model.body.p += dx.body.fixed_rows::<3>(0) * f;
    if model.rigid() {
        let th: Vector3<f64> = dx.body.fixed_rows::<3>(3) * f;
        model.body.q = UnitQuaternion::from_scaled_axis(th) * model.body.q;
    }
    for (c, d) in model.cables.iter_mut().zip(&dx.nodes) {
        for (x, dd) in c.x.iter_mut().zip(d) {
            *x += dd * f;
        }
    }
}
