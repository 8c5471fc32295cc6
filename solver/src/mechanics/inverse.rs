//! The inverse problem (the paper's section 2.2, "tracking control"): pose and motion given,
//! every cable's `(H, V, L0)` unknown.
//!
//! Equations: the `dof` balance equations (3 for a point mass, 6 for a rigid body)
//!
//! ```text
//! Σ f_i + m (g − a) = 0,      Σ (R b_i) × f_i − (I_w α + ω × I_w ω) = 0,      f_i = (H_i u_i, V_i)
//! ```
//!
//! and the two closures `x_i(L0_i) = span_i`, `z_i(L0_i) = rise_i` of every cable: `dof + 2N`
//! equations in `3N` unknowns, square when `N = dof`. Newton's method on all of them, with the
//! per-cable 2×2 blocks eliminated (a Schur complement), so each step solves one `dof × dof`
//! system in the `dH_i`: the balance is linear in `(H, V)`, and each cable's linearised closure
//! gives `dV_i, dL0_i` as affine functions of `dH_i`. Steps keep every `H_i` and `L0_i` positive
//! and are halved until a scaled residual decreases.
//!
//! Cold search: the straight-chord estimate (each cable a straight line carrying half its weight
//! at each end), then a slack-branch start, then continuation from the home pose; a pose is
//! refused only when all fail (see [`InverseSolver::solve`]). Warm start: the previous solution.

use nalgebra::Vector3;

use crate::error::{Result, SolverError};
use crate::mechanics::body::{CableGeometry, cable_geometry, eliminate, external_load};
use crate::mechanics::cable::{VERTICAL_SPAN_M, closure, inextensible_from_h};
use crate::mechanics::linalg::{M6, V6};
use crate::mechanics::solution::{Solution, assemble};
use crate::system::{Motion, Pose, System};

const MAX_ITER: usize = 60;
/// Relative tolerance of the converged residuals.
pub(crate) const TOL: f64 = 1e-11;
/// A Newton step smaller than this (relative) is the last one: the residual after it is of the
/// order of its square.
pub(crate) const STEP_TOL: f64 = 1e-9;

/// `(H, V, L0)` of one cable.
pub(crate) type CableState = (f64, f64, f64);

/// Solves the inverse problem pose after pose, warm-starting from the previous solution.
#[derive(Debug, Clone)]
pub struct InverseSolver {
    system: System,
    /// The last three solutions and their poses (for the warm start and the predictor).
    history: [(Vec<CableState>, Pose); 3],
    /// How many entries of `history` are valid (0…3); `history[0]` is the latest.
    history_len: usize,
    lever_scale: f64,
    geo: Vec<CableGeometry>,
    state: Vec<(f64, f64, f64)>,
    trial: Vec<(f64, f64, f64)>,
    eval: Vec<Eval>,
    trial_eval: Vec<Eval>,
}

#[derive(Debug, Clone, Copy, Default)]
struct Eval {
    fx: f64,
    fz: f64,
    dx: [f64; 3],
    dz: [f64; 3],
}

impl InverseSolver {
    /// A solver for `system` (validated here). The inverse problem needs as many cables as the
    /// body has degrees of freedom: 3 for a point mass, 6 for a rigid body.
    pub fn new(system: System) -> Result<Self> {
        system.validate()?;
        let dof = system.body.dof();
        if system.cables.len() != dof {
            return Err(SolverError::invalid(
                "cables",
                format!(
                    "the inverse problem needs exactly {dof} cables for a {} (got {}); with more \
                     cables the tensions are not determined by equilibrium alone",
                    if dof == 3 { "point mass" } else { "rigid body" },
                    system.cables.len()
                ),
            ));
        }
        let n = system.cables.len();
        let lever_scale = system
            .cables
            .iter()
            .map(|c| c.attachment_m.norm())
            .fold(1.0, f64::max);
        let blank = (vec![(0.0, 0.0, 0.0); n], Pose::at(Vector3::zeros()));
        Ok(Self {
            system,
            history: [blank.clone(), blank.clone(), blank],
            history_len: 0,
            lever_scale,
            geo: Vec::with_capacity(n),
            state: vec![(0.0, 0.0, 0.0); n],
            trial: vec![(0.0, 0.0, 0.0); n],
            eval: vec![Eval::default(); n],
            trial_eval: vec![Eval::default(); n],
        })
    }

    /// The system solved.
    pub fn system(&self) -> &System {
        &self.system
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.history_len = 0;
    }

    /// Warm start: the last solutions extrapolated to the new pose. The pose-space distances
    /// between the last poses parametrise a quadratic (three solutions) or linear (two)
    /// Lagrange extrapolation, used only when the new pose continues their motion roughly in
    /// the same direction and at a similar pace; otherwise the last solution as it is.
    fn predict(&mut self, pose: &Pose) {
        self.state.copy_from_slice(&self.history[0].0);
        if self.history_len < 2 {
            return;
        }
        let diff = |a: &Pose, b: &Pose| {
            let dp = a.position_m - b.position_m;
            let dr = (a.orientation * b.orientation.inverse()).scaled_axis() * self.lever_scale;
            V6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
        };
        let d1 = diff(&self.history[0].1, &self.history[1].1);
        let d_new = diff(pose, &self.history[0].1);
        let a = d1.norm();
        if a == 0.0 {
            return;
        }
        let t = d_new.dot(&d1) / a;
        if !(0.0..=4.0 * a).contains(&t) || (d_new - d1 * (t / a)).norm() > 0.5 * d_new.norm() {
            return;
        }
        // Nodes along the path: latest at 0, the one before at −a, the one before that at −a−b.
        let weights = if self.history_len >= 3 {
            let d2 = diff(&self.history[1].1, &self.history[2].1);
            let b = d2.norm();
            if b > 0.0 && d2.dot(&d1) > 0.5 * a * b {
                let (x0, x1, x2) = (0.0, -a, -a - b);
                [
                    (t - x1) * (t - x2) / ((x0 - x1) * (x0 - x2)),
                    (t - x0) * (t - x2) / ((x1 - x0) * (x1 - x2)),
                    (t - x0) * (t - x1) / ((x2 - x0) * (x2 - x1)),
                ]
            } else {
                [1.0 + t / a, -t / a, 0.0]
            }
        } else {
            [1.0 + t / a, -t / a, 0.0]
        };
        for (k, s) in self.state.iter_mut().enumerate() {
            let mut acc = (0.0, 0.0, 0.0);
            for (j, wj) in weights.iter().enumerate() {
                if *wj != 0.0 {
                    let h = self.history[j].0[k];
                    acc = (acc.0 + wj * h.0, acc.1 + wj * h.1, acc.2 + wj * h.2);
                }
            }
            *s = acc;
        }
    }

    fn remember(&mut self, pose: &Pose) {
        self.history.rotate_right(1);
        self.history[0].0.copy_from_slice(&self.state);
        self.history[0].1 = pose.clone();
        self.history_len = (self.history_len + 1).min(3);
    }

    /// Solves at `pose` with `motion`, warm from the previous call when there was one.
    pub fn solve(&mut self, pose: &Pose, motion: &Motion) -> Result<Solution> {
        let iterations = self.solve_state(pose, motion)?;
        Ok(assemble(
            &self.system,
            pose,
            motion,
            &self.state,
            iterations,
        ))
    }

    /// The first attempt of a cold solve alone: Newton from the straight-chord estimate, when
    /// that estimate needs no cable to push. `Ok(None)` when it does not converge (then only
    /// [`InverseSolver::solve`], with its whole search, can say whether the pose holds). Its
    /// cost is bounded by one Newton loop, so a front end may run it where a longer solve must
    /// not (the server's request thread).
    pub fn solve_first_attempt(
        &mut self,
        pose: &Pose,
        motion: &Motion,
    ) -> Result<Option<Solution>> {
        pose.validate("pose")?;
        motion.validate("motion")?;
        self.reset();
        self.set_geometry(pose)?;
        let load = external_load(&self.system, pose, motion);
        let Some(h) = self.chord_estimate(load) else {
            return Ok(None);
        };
        if h.iter().take(self.geo.len()).any(|x| *x <= 0.0) || self.start_from(&h).is_err() {
            self.reset();
            return Ok(None);
        }
        match self.newton(load) {
            Ok(iterations) => {
                self.remember(pose);
                Ok(Some(assemble(
                    &self.system,
                    pose,
                    motion,
                    &self.state,
                    iterations,
                )))
            }
            Err(_) => {
                self.reset();
                Ok(None)
            }
        }
    }

    /// Solves and keeps the result only as internal state (the bench's hot path);
    /// returns the iterations. [`InverseSolver::solve`] builds the full [`Solution`].
    pub fn solve_state(&mut self, pose: &Pose, motion: &Motion) -> Result<usize> {
        pose.validate("pose")?;
        motion.validate("motion")?;
        self.set_geometry(pose)?;
        let load = external_load(&self.system, pose, motion);
        if self.history_len > 0 {
            self.predict(pose);
            if let Ok(it) = self.newton(load) {
                self.remember(pose);
                return Ok(it);
            }
            self.reset();
        }
        let it = self.search(pose, motion, load)?;
        self.remember(pose);
        Ok(it)
    }

    fn set_geometry(&mut self, pose: &Pose) -> Result<()> {
        self.geo.clear();
        for k in 0..self.system.cables.len() {
            let g = cable_geometry(&self.system, pose, k);
            if g.span <= VERTICAL_SPAN_M {
                return Err(SolverError::CableGeometry {
                    index: Some(k),
                    reason: "the cable is vertical at this pose (its horizontal direction is \
                             undefined); move the pose slightly"
                        .into(),
                });
            }
            self.geo.push(g);
        }
        Ok(())
    }

    /// The cold search, in order (physics.md, "Verdicts"): Newton from the straight-chord
    /// estimate; from a slack-branch start (every cable whose chord tension is not positive
    /// started sagging, at `H = w·chord/10`); continuation along a straight path from the
    /// system's home pose in 8, then 32 steps. Refused as infeasible only when all of them
    /// fail, with what each did.
    fn search(
        &mut self,
        pose: &Pose,
        motion: &Motion,
        load: (Vector3<f64>, Vector3<f64>),
    ) -> Result<usize> {
        let mut evidence: Vec<String> = Vec::new();
        let mut blame: Vec<(usize, f64)> = Vec::new();
        match self.chord_estimate(load) {
            Some(h) => {
                let push: Vec<(usize, f64)> = self
                    .geo
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| h[*k] <= 0.0)
                    .map(|(k, g)| (k, h[k] * g.span.hypot(g.rise) / g.span))
                    .collect();
                if push.is_empty() {
                    if self.start_from(&h).is_ok() {
                        match self.newton(load) {
                            Ok(it) => return Ok(it),
                            Err(e) => evidence
                                .push(format!("Newton from the straight-chord estimate: {e}")),
                        }
                    }
                } else {
                    evidence.push(format!(
                        "the straight-chord (massless) estimate needs {} to push",
                        push.iter()
                            .map(|(k, _)| format!("cable {}", k + 1))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ));
                    blame = push;
                }
                let mut h2 = h;
                let mut slack = 0;
                for (k, g) in self.geo.iter().enumerate() {
                    let floor =
                        0.1 * self.system.cables[k].params.weight_n_per_m * g.span.hypot(g.rise);
                    if h2[k] <= floor {
                        h2[k] = floor;
                        slack += 1;
                    }
                }
                if slack > 0 {
                    match self.start_from(&h2).and_then(|_| self.newton(load)) {
                        Ok(it) => return Ok(it),
                        Err(e) => evidence.push(format!(
                            "Newton from a slack-branch start ({slack} cables sagging): {e}"
                        )),
                    }
                }
            }
            None => {
                // The massless equilibrium matrix is singular: some motion of the body is not
                // resisted by straight cables at all. Its condition number is the evidence.
                let cond = self.chord_condition();
                let cond = if cond.is_finite() {
                    format!("condition number {cond:.1e}")
                } else {
                    "its condition number overflows".into()
                };
                return Err(SolverError::NoConvergence {
                    reason: format!(
                        "the equilibrium matrix is singular at this pose ({cond}): the cables \
                         cannot resist some motion of the body"
                    ),
                    residual: f64::NAN,
                    iterations: 0,
                });
            }
        }
        // Continuation from the home pose.
        let home = self.system.default_pose();
        let target_geo = self.geo.clone();
        let mut home_solver = self.clone();
        home_solver.reset();
        let home_state = if home_solver.set_geometry(&home).is_ok()
            && home != *pose
            && let Some(h) = home_solver.chord_estimate(external_load(&self.system, &home, motion))
            && h.iter().take(self.geo.len()).all(|x| *x > 0.0)
            && home_solver.start_from(&h).is_ok()
            && home_solver
                .newton(external_load(&self.system, &home, motion))
                .is_ok()
        {
            Some(home_solver.state.clone())
        } else {
            None
        };
        match home_state {
            None => evidence.push("no continuation: the home pose itself did not solve".into()),
            Some(start) => {
                for steps in [8usize, 32] {
                    self.state.copy_from_slice(&start);
                    let mut reached = 0;
                    let mut last = None;
                    for j in 1..=steps {
                        let t = j as f64 / steps as f64;
                        let p = Pose {
                            position_m: home.position_m.lerp(&pose.position_m, t),
                            // `try_slerp`: `slerp` panics for opposite orientations.
                            orientation: home
                                .orientation
                                .try_slerp(&pose.orientation, t, 1e-9)
                                .unwrap_or(pose.orientation),
                        };
                        let step = self
                            .set_geometry(&p)
                            .and_then(|_| self.newton(external_load(&self.system, &p, motion)));
                        match step {
                            Ok(it) => {
                                reached = j;
                                if j == steps {
                                    self.geo = target_geo.clone();
                                    return Ok(it);
                                }
                            }
                            Err(e) => {
                                last = Some(e);
                                break;
                            }
                        }
                    }
                    evidence.push(format!(
                        "continuation from the home pose in {steps} steps stopped at {:.0} % of \
                         the way ({})",
                        100.0 * reached as f64 / steps as f64,
                        last.map(|e| e.to_string()).unwrap_or_default()
                    ));
                    if blame.is_empty() {
                        blame = self.weak_cables();
                    }
                }
            }
        }
        self.geo = target_geo;
        Err(SolverError::Infeasible {
            cables: blame,
            evidence: format!("searched: {}", evidence.join("; ")),
        })
    }

    /// Cables whose `H` collapsed in the last iterate (the pose needs them to push).
    fn weak_cables(&self) -> Vec<(usize, f64)> {
        let hmean = self.state.iter().map(|s| s.0).sum::<f64>() / self.state.len() as f64;
        self.state
            .iter()
            .enumerate()
            .filter(|(_, s)| s.0 < 1e-3 * hmean)
            .map(|(k, s)| (k, s.0))
            .collect()
    }

    /// Straight-chord estimate: cable k is straight, carries `H_k` horizontally and hangs half
    /// its weight on the body. Linear in `H`; `None` when the chord matrix is singular.
    fn chord_estimate(&self, (f_ext, m_ext): (Vector3<f64>, Vector3<f64>)) -> Option<V6> {
        let dof = self.system.body.dof();
        let mut a = M6::identity();
        let mut rhs = V6::zeros();
        for i in 0..3 {
            rhs[i] = -f_ext[i];
            if dof == 6 {
                rhs[3 + i] = -m_ext[i];
            }
        }
        for (k, g) in self.geo.iter().enumerate() {
            let w = self.system.cables[k].params.weight_n_per_m;
            let chord = g.span.hypot(g.rise);
            let dir = g.u + Vector3::z() * (g.rise / g.span);
            let half_weight = Vector3::z() * (0.5 * w * chord);
            let col = column(dof, &dir, &g.lever);
            a.set_column(k, &col);
            rhs += column(dof, &half_weight, &g.lever);
        }
        crate::mechanics::linalg::solve6(&a, &rhs)
    }

    /// Condition number (2-norm) of the straight-chord equilibrium matrix at the current
    /// geometry, columns scaled to unit length.
    fn chord_condition(&self) -> f64 {
        let dof = self.system.body.dof();
        let n = self.geo.len();
        let mut a = nalgebra::DMatrix::<f64>::zeros(dof, n);
        for (k, g) in self.geo.iter().enumerate() {
            let dir = g.u + Vector3::z() * (g.rise / g.span);
            let col = column(dof, &dir, &g.lever);
            let norm = col.norm().max(f64::MIN_POSITIVE);
            for i in 0..dof {
                a[(i, k)] = col[i] / norm;
            }
        }
        let sv = a.singular_values();
        let max = sv.iter().copied().fold(0.0, f64::max);
        let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
        if min > 0.0 { max / min } else { f64::INFINITY }
    }

    /// Every cable's state from its horizontal tension `h[k] > 0` at the current geometry.
    fn start_from(&mut self, h: &V6) -> Result<()> {
        for (k, g) in self.geo.iter().enumerate() {
            let p = &self.system.cables[k].params;
            let (v, mut l0) = inextensible_from_h(g.span, g.rise, p.weight_n_per_m, h[k])
                .map_err(|e| e.for_cable(k))?;
            if let Some(ea) = p.ea_n {
                l0 /= 1.0 + h[k].hypot(v) / ea;
            }
            self.state[k] = (h[k], v, l0);
        }
        Ok(())
    }

    /// Exact winch speeds `dL0/dt` at the last solution (implicit function theorem on the
    /// Newton system): the pose moving with `motion`'s velocity and angular velocity, and the
    /// external load changing at `load_rate` (force, moment per second; zero for a steady load).
    /// `None` before a solve or where the equilibrium matrix is singular.
    pub fn length_rates(
        &self,
        motion: &Motion,
        load_rate: (Vector3<f64>, Vector3<f64>),
    ) -> Option<Vec<f64>> {
        if self.history_len == 0 {
            return None;
        }
        let dof = self.system.body.dof();
        let n = self.state.len();
        let v = motion.velocity_m_s;
        let w = if dof == 6 {
            motion.angular_velocity_rad_s
        } else {
            Vector3::zeros()
        };
        let mut a = M6::identity();
        let mut rhs = V6::zeros();
        for i in 0..3 {
            rhs[i] = -load_rate.0[i];
            if dof == 6 {
                rhs[3 + i] = -load_rate.1[i];
            }
        }
        let mut cl0 = [0.0f64; 6];
        let mut dldh = [0.0f64; 6];
        for k in 0..n {
            let g = &self.geo[k];
            let (h, vk, l0) = self.state[k];
            let cl = closure(&self.system.cables[k].params, h, vk, l0);
            let pdot = v + w.cross(&g.lever);
            let span_dot = -g.u.dot(&pdot);
            let rise_dot = -pdot.z;
            // (V̇, L̇0) affine in Ḣ: the closure's residual is minus the span's and rise's rates.
            let el = eliminate(
                (cl.dx[1], cl.dx[2], cl.dz[1], cl.dz[2]),
                (cl.dx[0], cl.dz[0]),
                (-span_dot, -rise_dot),
            )?;
            let (cv, dvdh) = (el.offset.0, el.slope.0);
            (cl0[k], dldh[k]) = (el.offset.1, el.slope.1);
            let dir = g.u + Vector3::z() * dvdh;
            a.set_column(k, &column(dof, &dir, &g.lever));
            // Known parts of d/dt Σ f: H u̇ + cv e_z, and the lever turning (ω × r) × f.
            let ph = Vector3::new(pdot.x, pdot.y, 0.0);
            let udot = -(ph - g.u * g.u.dot(&ph)) / g.span;
            let known = udot * h + Vector3::z() * cv;
            rhs -= column(dof, &known, &g.lever);
            if dof == 6 {
                let f = g.u * h + Vector3::z() * vk;
                let m = w.cross(&g.lever).cross(&f);
                for i in 0..3 {
                    rhs[3 + i] -= m[i];
                }
            }
        }
        let hdot = crate::mechanics::linalg::solve6(&a, &rhs)?;
        let out: Vec<f64> = (0..n).map(|k| cl0[k] + dldh[k] * hdot[k]).collect();
        out.iter().all(|x| x.is_finite()).then_some(out)
    }

    /// Evaluates closures and balance at `states`, filling `evals`; returns (balance, merit, done).
    fn evaluate(
        system: &System,
        geo: &[CableGeometry],
        (f_ext, m_ext): (Vector3<f64>, Vector3<f64>),
        states: &[(f64, f64, f64)],
        evals: &mut [Eval],
    ) -> (V6, f64, bool) {
        let dof = system.body.dof();
        let w_scale = system.force_scale();
        let mut force = f_ext;
        let mut moment = m_ext;
        let mut merit = 0.0;
        let mut done = true;
        let mut lever_scale: f64 = 1.0;
        for (k, (g, &(h, v, l0))) in geo.iter().zip(states).enumerate() {
            let cl = closure(&system.cables[k].params, h, v, l0);
            let fx = cl.x - g.span;
            let fz = cl.z - g.rise;
            let scale = l0.max(1.0);
            let m = (fx * fx + fz * fz) / (scale * scale);
            merit += m;
            if m > TOL * TOL {
                done = false;
            }
            evals[k] = Eval {
                fx,
                fz,
                dx: cl.dx,
                dz: cl.dz,
            };
            let f = g.u * h + Vector3::z() * v;
            force += f;
            if dof == 6 {
                moment += g.lever.cross(&f);
                lever_scale = lever_scale.max(g.lever.norm());
            }
        }
        let fe = force.norm_squared() / (w_scale * w_scale);
        let me = if dof == 6 {
            moment.norm_squared() / (w_scale * w_scale * lever_scale * lever_scale)
        } else {
            0.0
        };
        if fe > TOL * TOL || me > TOL * TOL {
            done = false;
        }
        merit += fe + me;
        let mut e = V6::zeros();
        for i in 0..3 {
            e[i] = force[i];
            if dof == 6 {
                e[3 + i] = moment[i];
            }
        }
        (e, merit.sqrt(), done)
    }

    fn newton(&mut self, load: (Vector3<f64>, Vector3<f64>)) -> Result<usize> {
        let dof = self.system.body.dof();
        let n = self.state.len();
        let (mut e, mut merit, mut done) =
            Self::evaluate(&self.system, &self.geo, load, &self.state, &mut self.eval);
        let mut dvdh = [0.0f64; 6];
        let mut dldh = [0.0f64; 6];
        let mut cv = [0.0f64; 6];
        let mut cl0 = [0.0f64; 6];
        for it in 0..MAX_ITER {
            if done {
                return Ok(it);
            }
            if !merit.is_finite() {
                break;
            }
            let mut a = M6::identity();
            let mut rhs = -e;
            for k in 0..n {
                let ev = &self.eval[k];
                // [xV xL; zV zL] (dV, dL) = −F − [xH; zH] dH
                let Some(el) = eliminate(
                    (ev.dx[1], ev.dx[2], ev.dz[1], ev.dz[2]),
                    (ev.dx[0], ev.dz[0]),
                    (ev.fx, ev.fz),
                ) else {
                    return Err(SolverError::NoConvergence {
                        reason: format!("cable {} closure is singular", k + 1),
                        residual: merit,
                        iterations: it,
                    });
                };
                (cv[k], cl0[k]) = el.offset;
                (dvdh[k], dldh[k]) = el.slope;
                let g = &self.geo[k];
                let dir = g.u + Vector3::z() * dvdh[k];
                a.set_column(k, &column(dof, &dir, &g.lever));
                rhs -= column(dof, &(Vector3::z() * cv[k]), &g.lever);
            }
            let Some(dh) = crate::mechanics::linalg::solve6(&a, &rhs) else {
                return Err(SolverError::NoConvergence {
                    reason: "the equilibrium matrix is singular at this pose (the cables cannot \
                             resist some motion of the body)"
                        .into(),
                    residual: merit,
                    iterations: it,
                });
            };
            // A step this small leaves a residual of its square: apply it and stop.
            let mut rel: f64 = 0.0;
            for k in 0..n {
                let (h, v, l) = self.state[k];
                let d = dh[k];
                rel = rel
                    .max(d.abs() / h)
                    .max((cv[k] + dvdh[k] * d).abs() / (h * h + v * v).sqrt())
                    .max((cl0[k] + dldh[k] * d).abs() / l);
            }
            if rel < STEP_TOL {
                for k in 0..n {
                    let (h, v, l) = self.state[k];
                    let d = dh[k];
                    self.state[k] = (h + d, v + cv[k] + dvdh[k] * d, l + cl0[k] + dldh[k] * d);
                }
                return Ok(it + 1);
            }
            // Step limit: keep H and L0 above a tenth of their current values.
            let mut alpha: f64 = 1.0;
            for k in 0..n {
                let (h, _, l) = self.state[k];
                let d_l = cl0[k] + dldh[k] * dh[k];
                if h + alpha * dh[k] < 0.1 * h {
                    alpha = 0.9 * h / -dh[k];
                }
                if l + alpha * d_l < 0.1 * l {
                    alpha = 0.9 * l / -d_l;
                }
            }
            let mut accepted = false;
            for _ in 0..40 {
                for k in 0..n {
                    let (h, v, l) = self.state[k];
                    let d = dh[k];
                    self.trial[k] = (
                        h + alpha * d,
                        v + alpha * (cv[k] + dvdh[k] * d),
                        l + alpha * (cl0[k] + dldh[k] * d),
                    );
                }
                let (e2, m2, d2) = Self::evaluate(
                    &self.system,
                    &self.geo,
                    load,
                    &self.trial,
                    &mut self.trial_eval,
                );
                if m2.is_finite() && (m2 < merit * (1.0 - 1e-4 * alpha) || d2) {
                    std::mem::swap(&mut self.state, &mut self.trial);
                    std::mem::swap(&mut self.eval, &mut self.trial_eval);
                    (e, merit, done) = (e2, m2, d2);
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                if merit < 1e-8 {
                    // Stalled at rounding level, well inside any practical tolerance.
                    return Ok(it + 1);
                }
                return Err(SolverError::NoConvergence {
                    reason: "line search failed".into(),
                    residual: merit,
                    iterations: it + 1,
                });
            }
        }
        if done {
            return Ok(MAX_ITER);
        }
        Err(SolverError::NoConvergence {
            reason: "too many iterations".into(),
            residual: merit,
            iterations: MAX_ITER,
        })
    }
}

/// The balance-equation column of a force `f` applied at lever `r`: `(f, r × f)` (or `f` alone
/// for a point mass; the unused rows are left for the identity block).
#[inline]
pub(crate) fn column(dof: usize, f: &Vector3<f64>, r: &Vector3<f64>) -> V6 {
    let m = if dof == 6 {
        r.cross(f)
    } else {
        Vector3::zeros()
    };
    V6::new(f.x, f.y, f.z, m.x, m.y, m.z)
}

/// One-shot inverse solve (cold start).
pub fn solve_inverse(system: &System, pose: &Pose, motion: &Motion) -> Result<Solution> {
    InverseSolver::new(system.clone())?.solve(pose, motion)
}
