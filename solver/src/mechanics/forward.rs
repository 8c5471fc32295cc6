//! The forward problem (the paper's section 2.1, with its count corrected): the unstretched
//! lengths `L0_i` are given (e.g. from winch encoders); unknown are the pose (`dof` = 3 or 6)
//! and every cable's `(H_i, V_i)`: `dof + 2N` equations (balance, and two closures per cable)
//! in as many unknowns, for any number of cables.
//!
//! Newton's method with the per-cable 2×2 closure blocks eliminated: each cable's linearised
//! closure gives `(dH_i, dV_i)` as an affine function of the pose step, leaving one `dof × dof`
//! system per step. Pose steps are applied as `p += dp`, `q ← exp(δθ) q`.
//!
//! **Several solutions or none.** Cable-suspended bodies can have more than one equilibrium for
//! the same lengths (e.g. an upright and a flipped body, or unstable states). This solver returns
//! the equilibrium *connected to the start pose*: Newton from the start pose (the previous
//! solution when warm, else the given `initial_pose`, else the system's home pose), and if that
//! fails, a continuation that moves the lengths in small steps from those of the start pose to
//! the requested ones, re-converging at each step. If no equilibrium is reached it is an error
//! (`NoConvergence`, with the residual), never a made-up pose.
//! The static case is solved (no inertial load): encoders tell lengths, not accelerations.

use nalgebra::{Matrix2, Matrix3, SMatrix, UnitQuaternion, Vector3};

use crate::error::{Result, SolverError, positive};
use crate::mechanics::body::{CableGeometry, cable_geometry, external_load, inverse2};
use crate::mechanics::cable::{VERTICAL_SPAN_M, closure, solve_from_length};
use crate::mechanics::inverse::{InverseSolver, TOL, column};
use crate::mechanics::linalg::{M6, V6};
use crate::mechanics::solution::{Solution, assemble};
use crate::system::{Motion, Pose, System};

type M26 = SMatrix<f64, 2, 6>;

const MAX_ITER: usize = 80;

/// Solves the forward problem, warm-starting from the previous solution.
#[derive(Debug, Clone)]
pub struct ForwardSolver {
    system: System,
    warm: Option<(Pose, Vec<(f64, f64)>)>,
}

struct State {
    pose: Pose,
    hv: Vec<(f64, f64)>,
}

struct Evaluation {
    geo: Vec<CableGeometry>,
    f: Vec<(f64, f64)>,
    cl: Vec<crate::mechanics::cable::Closure>,
    e: V6,
    merit: f64,
    done: bool,
}

impl ForwardSolver {
    /// A solver for `system` (validated here).
    pub fn new(system: System) -> Result<Self> {
        system.validate()?;
        Ok(Self { system, warm: None })
    }

    /// Forgets the warm start.
    pub fn reset(&mut self) {
        self.warm = None;
    }

    /// The system solved.
    pub fn system(&self) -> &System {
        &self.system
    }

    /// Finds the pose and cable forces for the unstretched lengths `lengths_m` (one per cable).
    /// `initial_pose` overrides the warm start.
    pub fn solve(&mut self, lengths_m: &[f64], initial_pose: Option<&Pose>) -> Result<Solution> {
        let n = self.system.cables.len();
        if lengths_m.len() != n {
            return Err(SolverError::invalid(
                "unstretched_lengths_m",
                format!("needs one length per cable: {n}, got {}", lengths_m.len()),
            ));
        }
        for (k, &l) in lengths_m.iter().enumerate() {
            if !(l.is_finite() && l > 0.0) {
                positive(crate::FieldPath::new("unstretched_lengths_m").at(k), l)?;
            }
        }
        if let Some(p) = initial_pose {
            p.validate("initial_pose")?;
        }
        // Warm start.
        if let (None, Some((pose, hv))) = (initial_pose, self.warm.take()) {
            let mut st = State { pose, hv };
            if let Ok(it) = self.newton(&mut st, lengths_m) {
                return Ok(self.finish(st, lengths_m, it));
            }
        }
        let start = initial_pose
            .cloned()
            .unwrap_or_else(|| self.system.default_pose());
        let (st0, l_start) = self.start_state(&start, lengths_m)?;
        // Newton from the start pose, then continuation in the lengths with finer and finer steps.
        let mut last_err = None;
        for steps in [1usize, 8, 64] {
            let mut st = State {
                pose: st0.pose.clone(),
                hv: st0.hv.clone(),
            };
            let mut total = 0;
            let mut ok = true;
            for j in 1..=steps {
                let lam = j as f64 / steps as f64;
                let l: Vec<f64> = l_start
                    .iter()
                    .zip(lengths_m)
                    .map(|(a, b)| a + lam * (b - a))
                    .collect();
                match self.newton(&mut st, &l) {
                    Ok(it) => total += it,
                    Err(e) => {
                        last_err = Some(e);
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                return Ok(self.finish(st, lengths_m, total));
            }
        }
        Err(last_err.unwrap_or(SolverError::NoConvergence {
            reason: "no equilibrium reached from the start pose".into(),
            residual: f64::NAN,
            iterations: 0,
        }))
    }

    fn finish(&mut self, st: State, lengths_m: &[f64], iterations: usize) -> Solution {
        let states: Vec<(f64, f64, f64)> = st
            .hv
            .iter()
            .zip(lengths_m)
            .map(|(&(h, v), &l)| (h, v, l))
            .collect();
        let sol = assemble(
            &self.system,
            &st.pose,
            &Motion::default(),
            &states,
            iterations,
        );
        self.warm = Some((st.pose, st.hv));
        sol
    }

    /// Cable forces at the start pose, and the lengths the continuation starts from.
    fn start_state(&self, start: &Pose, lengths_m: &[f64]) -> Result<(State, Vec<f64>)> {
        if self.system.cables.len() == self.system.body.dof()
            && let Ok(sol) = InverseSolver::new(self.system.clone())
                .and_then(|mut s| s.solve(start, &Motion::default()))
        {
            let hv = sol
                .cables
                .iter()
                .map(|c| (c.cable.horizontal_tension_n, c.cable.vertical_force_body_n))
                .collect();
            return Ok((
                State {
                    pose: start.clone(),
                    hv,
                },
                sol.unstretched_lengths_m(),
            ));
        }
        // Each cable on its own at the start geometry with its requested length.
        let mut hv = Vec::with_capacity(lengths_m.len());
        for (k, &l) in lengths_m.iter().enumerate() {
            let g = cable_geometry(&self.system, start, k);
            let c = solve_from_length(g.span, g.rise, &self.system.cables[k].params, l, None)
                .map_err(|e| SolverError::NoConvergence {
                    reason: format!(
                        "cannot start from the given pose ({}); give an initial_pose nearer \
                             the solution",
                        e.for_cable(k)
                    ),
                    residual: f64::NAN,
                    iterations: 0,
                })?;
            hv.push((
                c.horizontal_tension_n.max(1e-3 * self.system.force_scale()),
                c.vertical_force_body_n,
            ));
        }
        Ok((
            State {
                pose: start.clone(),
                hv,
            },
            lengths_m.to_vec(),
        ))
    }

    fn evaluate(&self, st: &State, lengths: &[f64]) -> Result<Evaluation> {
        let sys = &self.system;
        let dof = sys.body.dof();
        let (f_ext, m_ext) = external_load(sys, &st.pose, &Motion::default());
        let w_scale = sys.force_scale();
        let n = sys.cables.len();
        let mut ev = Evaluation {
            geo: Vec::with_capacity(n),
            f: Vec::with_capacity(n),
            cl: Vec::with_capacity(n),
            e: V6::zeros(),
            merit: 0.0,
            done: true,
        };
        let mut force = f_ext;
        let mut moment = m_ext;
        let mut lever_scale: f64 = 1.0;
        for k in 0..n {
            let g = cable_geometry(sys, &st.pose, k);
            if g.span <= VERTICAL_SPAN_M {
                return Err(SolverError::CableGeometry {
                    index: Some(k),
                    reason: "the cable became vertical during the forward solve".into(),
                });
            }
            let (h, v) = st.hv[k];
            let l0 = lengths[k];
            let cl = closure(&sys.cables[k].params, h, v, l0);
            let fx = cl.x - g.span;
            let fz = cl.z - g.rise;
            let scale = l0.max(1.0);
            let m = (fx * fx + fz * fz) / (scale * scale);
            ev.merit += m;
            if m > TOL * TOL {
                ev.done = false;
            }
            let f = g.u * h + Vector3::z() * v;
            force += f;
            if dof == 6 {
                moment += g.lever.cross(&f);
                lever_scale = lever_scale.max(g.lever.norm());
            }
            ev.geo.push(g);
            ev.f.push((fx, fz));
            ev.cl.push(cl);
        }
        let fe = force.norm_squared() / (w_scale * w_scale);
        let me = if dof == 6 {
            moment.norm_squared() / (w_scale * lever_scale).powi(2)
        } else {
            0.0
        };
        if fe > TOL * TOL || me > TOL * TOL {
            ev.done = false;
        }
        ev.merit = (ev.merit + fe + me).sqrt();
        for i in 0..3 {
            ev.e[i] = force[i];
            if dof == 6 {
                ev.e[3 + i] = moment[i];
            }
        }
        Ok(ev)
    }

    fn newton(&self, st: &mut State, lengths: &[f64]) -> Result<usize> {
        let sys = &self.system;
        let dof = sys.body.dof();
        let n = sys.cables.len();
        let mut ev = self.evaluate(st, lengths)?;
        let mut a_k = vec![[0.0f64; 2]; n];
        let mut b_k = vec![M26::zeros(); n];
        let typical_span = ev.geo.iter().map(|g| g.span).sum::<f64>() / n as f64;
        for it in 0..MAX_ITER {
            if ev.done {
                return Ok(it);
            }
            if !ev.merit.is_finite() {
                break;
            }
            let mut a = M6::zeros();
            let mut rhs = -ev.e;
            for k in 0..n {
                let g = &ev.geo[k];
                let cl = &ev.cl[k];
                // [xH xV; zH zV] (dH, dV) = −F − D dq
                let Some(m) = inverse2(cl.dx[0], cl.dx[1], cl.dz[0], cl.dz[1]) else {
                    return Err(SolverError::NoConvergence {
                        reason: format!("cable {} closure is singular", k + 1),
                        residual: ev.merit,
                        iterations: it,
                    });
                };
                let (fx, fz) = ev.f[k];
                a_k[k] = [
                    -(m[0][0] * fx + m[0][1] * fz),
                    -(m[1][0] * fx + m[1][1] * fz),
                ];
                // D: dF = Jc d(H,V) + D dq;  rows (u, r×u), (e_z, r×e_z).
                let ru = g.lever.cross(&g.u);
                let rz = g.lever.cross(&Vector3::z());
                let d = M26::new(
                    g.u.x, g.u.y, 0.0, ru.x, ru.y, ru.z, //
                    0.0, 0.0, 1.0, rz.x, rz.y, rz.z,
                );
                // B = −Jc⁻¹ D
                let jinv = Matrix2::new(m[0][0], m[0][1], m[1][0], m[1][1]);
                let b = -(jinv * d);
                b_k[k] = b;
                let (h, v) = st.hv[k];
                let gcol = column(dof, &g.u, &g.lever);
                let kcol = column(dof, &Vector3::z(), &g.lever);
                // Balance: direct pose dependence of the force direction u(P).
                let hs = h / g.span;
                let nmat = Matrix3::new(
                    1.0 - g.u.x * g.u.x,
                    -g.u.x * g.u.y,
                    0.0,
                    -g.u.x * g.u.y,
                    1.0 - g.u.y * g.u.y,
                    0.0,
                    0.0,
                    0.0,
                    0.0,
                );
                let rx = g.lever.cross_matrix();
                let mut jp = SMatrix::<f64, 3, 6>::zeros();
                jp.fixed_view_mut::<3, 3>(0, 0)
                    .copy_from(&Matrix3::identity());
                if dof == 6 {
                    jp.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-rx));
                }
                let df_dq = -(nmat * jp) * hs;
                let mut de = M6::zeros();
                de.fixed_view_mut::<3, 6>(0, 0).copy_from(&df_dq);
                if dof == 6 {
                    let f = g.u * h + Vector3::z() * v;
                    let mut dm = rx * df_dq;
                    {
                        // (δθ × r) × f = [f]× [r]× δθ
                        let mut rot = dm.fixed_view_mut::<3, 3>(0, 3);
                        rot += f.cross_matrix() * rx;
                    }
                    de.fixed_view_mut::<3, 6>(3, 0).copy_from(&dm);
                }
                a += de;
                a += gcol * b.row(0) + kcol * b.row(1);
                rhs -= gcol * a_k[k][0] + kcol * a_k[k][1];
            }
            if dof == 3 {
                a.fixed_view_mut::<3, 3>(3, 3)
                    .copy_from(&Matrix3::identity());
            }
            let Some(dq) = crate::mechanics::linalg::solve6(&a, &rhs) else {
                return Err(SolverError::NoConvergence {
                    reason: "the equilibrium is singular (the cables cannot hold some motion \
                             of the body)"
                        .into(),
                    residual: ev.merit,
                    iterations: it,
                });
            };
            let dhv: Vec<(f64, f64)> = (0..n)
                .map(|k| {
                    let d = b_k[k] * dq;
                    (a_k[k][0] + d[0], a_k[k][1] + d[1])
                })
                .collect();
            let dp = Vector3::new(dq[0], dq[1], dq[2]);
            let dth = Vector3::new(dq[3], dq[4], dq[5]);
            let mut alpha: f64 = 1.0;
            for k in 0..n {
                let h = st.hv[k].0;
                if h + alpha * dhv[k].0 < 0.1 * h {
                    alpha = 0.9 * h / -dhv[k].0;
                }
            }
            if alpha * dth.norm() > 0.3 {
                alpha = 0.3 / dth.norm();
            }
            if alpha * dp.norm() > 0.25 * typical_span {
                alpha = 0.25 * typical_span / dp.norm();
            }
            let mut accepted = false;
            for _ in 0..40 {
                let trial = State {
                    pose: Pose {
                        position_m: st.pose.position_m + dp * alpha,
                        orientation: UnitQuaternion::from_scaled_axis(dth * alpha)
                            * st.pose.orientation,
                    },
                    hv: st
                        .hv
                        .iter()
                        .zip(&dhv)
                        .map(|(&(h, v), &(dh, dv))| (h + alpha * dh, v + alpha * dv))
                        .collect(),
                };
                if let Ok(e2) = self.evaluate(&trial, lengths)
                    && e2.merit.is_finite()
                    && (e2.merit < ev.merit * (1.0 - 1e-4 * alpha) || e2.done)
                {
                    *st = trial;
                    ev = e2;
                    accepted = true;
                    break;
                }
                alpha *= 0.5;
            }
            if !accepted {
                if ev.merit < 1e-8 {
                    return Ok(it + 1);
                }
                return Err(SolverError::NoConvergence {
                    reason: "line search failed".into(),
                    residual: ev.merit,
                    iterations: it + 1,
                });
            }
        }
        if ev.done {
            return Ok(MAX_ITER);
        }
        Err(SolverError::NoConvergence {
            reason: "too many iterations".into(),
            residual: ev.merit,
            iterations: MAX_ITER,
        })
    }
}

/// Starts of [`solve_forward_all`]: 12 yaws × (level, tilted 25°) for a rigid body, the home
/// point and 8 points around it for a point mass.
pub const MULTI_STARTS: usize = 24;

/// Every distinct equilibrium reached from [`MULTI_STARTS`] starts around the system's home pose
/// (stable ones first, then by decreasing smallest stiffness eigenvalue). Two equilibria are
/// the same when their positions agree to 1 µm and orientations to 1 µrad. Errors only when
/// no start reaches an equilibrium (the last start's error).
pub fn solve_forward_all(system: &System, lengths_m: &[f64]) -> Result<Vec<Solution>> {
    let mut solver = ForwardSolver::new(system.clone())?;
    let home = system.default_pose();
    let mut starts = Vec::with_capacity(MULTI_STARTS);
    if system.body.is_point_mass() {
        let spread = system
            .cables
            .iter()
            .map(|c| (c.anchor_m - home.position_m).norm())
            .fold(0.0, f64::max)
            * 0.2;
        starts.push(home.clone());
        for k in 0..8 {
            let a = k as f64 * std::f64::consts::FRAC_PI_4;
            let dz = if k % 2 == 0 { 0.5 } else { -0.5 };
            starts.push(Pose::at(
                home.position_m + Vector3::new(a.cos(), a.sin(), dz) * spread,
            ));
        }
    } else {
        for tilt in [0.0f64, 25.0] {
            for k in 0..12 {
                let yaw =
                    UnitQuaternion::from_scaled_axis(Vector3::z() * (k as f64 * 30.0).to_radians());
                let t = UnitQuaternion::from_scaled_axis(Vector3::x() * tilt.to_radians());
                starts.push(Pose {
                    position_m: home.position_m,
                    orientation: yaw * t * home.orientation,
                });
            }
        }
    }
    let mut found: Vec<Solution> = Vec::new();
    let mut last_err = None;
    for start in &starts {
        solver.reset();
        match solver.solve(lengths_m, Some(start)) {
            Ok(s) => {
                let same = found.iter().any(|f| {
                    (f.pose.position_m - s.pose.position_m).norm() < 1e-6
                        && (system.body.is_point_mass()
                            || f.pose.orientation.angle_to(&s.pose.orientation) < 1e-6)
                });
                if !same {
                    found.push(s);
                }
            }
            Err(e) => last_err = Some(e),
        }
    }
    if found.is_empty() {
        return Err(last_err.unwrap_or(SolverError::NoConvergence {
            reason: "no start reached an equilibrium".into(),
            residual: f64::NAN,
            iterations: 0,
        }));
    }
    found.sort_by(|a, b| {
        b.stable().cmp(&a.stable()).then(
            b.stability()
                .min_eigenvalue_n_per_m
                .total_cmp(&a.stability().min_eigenvalue_n_per_m),
        )
    });
    Ok(found)
}

/// One-shot forward solve from `initial_pose` (or the system's default pose).
pub fn solve_forward(
    system: &System,
    lengths_m: &[f64],
    initial_pose: Option<&Pose>,
) -> Result<Solution> {
    ForwardSolver::new(system.clone())?.solve(lengths_m, initial_pose)
}
