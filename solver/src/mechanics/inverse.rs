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
//! Cold search (`inverse_search.rs`): every start of a documented list (the straight-chord
//! estimate, a slack-branch start, continuation in the cables' weight from the massless
//! solution, a multi-start over which cables start slack, and as a last resort continuation from
//! the home pose); the answer is the taut equilibrium (least total unstretched length) of those
//! found, and a pose is refused only when none is found, naming every search and the budget.
//! Warm start: the previous solution (the equilibrium continuous with it).

use nalgebra::Vector3;

#[path = "inverse_search.rs"]
mod search;
pub use search::{ITERATION_BUDGET, InverseSet, SearchKind, SearchReport};

use crate::error::{Result, SolverError};
use crate::mechanics::body::CableResult;
use crate::mechanics::body::{CableGeometry, cable_geometry, eliminate, external_load};
use crate::mechanics::cable::{VERTICAL_SPAN_M, closure, inextensible_from_h};
use crate::mechanics::linalg::{M6, V6};
use crate::mechanics::solution::{Solution, Unjudged, assemble, cable_result, unjudged};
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
    /// What the last solve searched.
    last_search: SearchReport,
    /// The d'Alembert load of the last solve.
    load: (Vector3<f64>, Vector3<f64>),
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
            last_search: SearchReport::warm(0),
            load: (Vector3::zeros(), Vector3::zeros()),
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

    /// Solves at `pose` with `motion`, warm from the previous call when there was one (Newton
    /// from the previous solutions' extrapolation: the equilibrium continuous with them). Cold
    /// (the first call, after [`InverseSolver::reset`], or when the warm start fails): the
    /// whole search, answering its taut equilibrium (least total unstretched length); see
    /// [`InverseSolver::last_search`] for which start found it and
    /// [`InverseSolver::solve_all`] for every equilibrium found.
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

    /// [`InverseSolver::solve`] without the verdicts: the same cables and residuals (the same
    /// code, so the same numbers), with no tension-limit, clearance or stability judgement.
    /// A warm solve is then about a microsecond; the verdicts, the exact clearance of every
    /// cable above all, take tens to hundreds of microseconds more.
    pub fn solve_unjudged(&mut self, pose: &Pose, motion: &Motion) -> Result<Unjudged> {
        let iterations = self.solve_state(pose, motion)?;
        Ok(unjudged(
            &self.system,
            pose,
            motion,
            &self.state,
            iterations,
        ))
    }

    /// [`InverseSolver::solve_unjudged`]'s cables written into `cables` (emptied first, its
    /// buffer reused) from the geometry the solve computed, and its force residual: the same
    /// numbers, without the closure residuals and without allocating (the Python batch's hot
    /// path). Returns the iterations and the force residual, N.
    pub fn solve_into(
        &mut self,
        pose: &Pose,
        motion: &Motion,
        cables: &mut Vec<CableResult>,
    ) -> Result<(usize, f64)> {
        let iterations = self.solve_state(pose, motion)?;
        cables.clear();
        let mut force = self.load.0;
        for (k, (g, &state)) in self.geo.iter().zip(&self.state).enumerate() {
            force += g.u * state.0 + Vector3::z() * state.1;
            cables.push(cable_result(&self.system, k, g, state, iterations));
        }
        Ok((iterations, force.norm()))
    }

    /// Solves and keeps the result only as internal state (the bench's hot path);
    /// returns the iterations. [`InverseSolver::solve`] builds the full [`Solution`].
    pub fn solve_state(&mut self, pose: &Pose, motion: &Motion) -> Result<usize> {
        pose.validate("pose")?;
        motion.validate("motion")?;
        self.set_geometry(pose)?;
        let load = external_load(&self.system, pose, motion);
        self.load = load;
        if self.history_len > 0 {
            self.predict(pose);
            if let Ok(it) = self.newton(load) {
                self.remember(pose);
                if self.last_search.kind == SearchKind::Warm {
                    // In place: no allocation on the warm path.
                    self.last_search.iterations = it;
                } else {
                    self.last_search = SearchReport::warm(it);
                }
                return Ok(it);
            }
            self.reset();
        }
        let out = self.full_search(pose, motion, load, false)?;
        let Some(taut) = out.found.first() else {
            return Err(search::refusal(out));
        };
        let it = taut.iterations;
        self.state.copy_from_slice(&taut.state);
        self.last_search = out.report;
        self.remember(pose);
        Ok(it)
    }

    /// What the last solve searched and which start found its answer: [`SearchKind::Warm`]
    /// for a warm solve along a trajectory, else the full cold search with its starts and
    /// budget (see [`InverseSolver::solve`]).
    pub fn last_search(&self) -> &SearchReport {
        &self.last_search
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
