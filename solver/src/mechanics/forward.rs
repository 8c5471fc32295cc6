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
/// Most Gauss–Newton steps of [`ForwardSolver::reachable`].
const PROJECTION_STEPS: usize = 60;
/// Most energy-descent steps of the recovery ([`ForwardSolver::release`]).
const DESCENT_STEPS: usize = 200;

/// Solves the forward problem, warm-starting from the previous solution.
#[derive(Debug, Clone)]
pub struct ForwardSolver {
    system: System,
    warm: Option<(Pose, Vec<(f64, f64)>)>,
}

/// The forward problem's unknowns: the pose and every cable's `(H, V)`.
#[derive(Debug, Clone)]
pub(crate) struct State {
    pub(crate) pose: Pose,
    pub(crate) hv: Vec<(f64, f64)>,
}

/// Largest scale of a deflated Newton step (`β` of [`ForwardSolver::newton_with`]): next to a
/// known root `β` grows without bound, and the step limits would then hide the direction.
const MAX_DEFLATED_SCALE: f64 = 1e3;

/// Farrell's deflation operator for the known equilibria `x_j`:
/// `M(x) = Π_j (‖x − x_j‖^−p + σ)` with `p = 2`, `σ = 1` and the pose distance
/// `‖x − x_j‖² = |p − p_j|²/ℓ² + θ_j²` (`θ_j` the angle between the orientations, `ℓ` the
/// largest attachment radius): infinite at every known root, 1 far from them, so Newton on
/// `M F` converges to roots of `F` other than the `x_j` (Farrell, Birkisson and Funke,
/// *Deflation techniques for finding distinct solutions of nonlinear PDEs*, SIAM J. Sci. Comput.
/// 37(4), 2015).
#[derive(Debug, Clone)]
pub(crate) struct Deflation {
    pub(crate) roots: Vec<Pose>,
    pub(crate) ell: f64,
    pub(crate) point_mass: bool,
}

impl Deflation {
    /// `(‖x − x_j‖², ∂‖x − x_j‖²/∂(δp, δθ))` for root `j`.
    fn distance(&self, pose: &Pose, root: &Pose) -> (f64, Vector3<f64>, Vector3<f64>) {
        let dx = (pose.position_m - root.position_m) / self.ell;
        let phi = if self.point_mass {
            Vector3::zeros()
        } else {
            (pose.orientation * root.orientation.inverse()).scaled_axis()
        };
        (
            dx.norm_squared() + phi.norm_squared(),
            dx * (2.0 / self.ell),
            phi * 2.0,
        )
    }

    /// `M(pose)`.
    pub(crate) fn factor(&self, pose: &Pose) -> f64 {
        self.roots
            .iter()
            .map(|r| 1.0 / self.distance(pose, r).0.max(1e-300) + 1.0)
            .product()
    }

    /// `∇ln M · (δp, δθ)`.
    fn log_slope(&self, pose: &Pose, dp: &Vector3<f64>, dth: &Vector3<f64>) -> f64 {
        self.roots
            .iter()
            .map(|r| {
                let (d2, gp, gr) = self.distance(pose, r);
                let d2 = d2.max(1e-300);
                // m = 1/d² + 1;  ∇ln m = −(1/d⁴) ∇d² / m
                let m = 1.0 / d2 + 1.0;
                -(gp.dot(dp) + gr.dot(dth)) / (d2 * d2 * m)
            })
            .sum()
    }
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
        // Newton from the start pose, then continuation in the lengths with finer and finer steps.
        let mut last_err = None;
        match self.start_state(&start, lengths_m) {
            Ok((st0, l_start)) => {
                for steps in [1usize, 8, 64] {
                    let mut st = st0.clone();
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
            }
            Err(e) => last_err = Some(e),
        }
        // Recovery: release the body from the nearest pose where every cable can span its chord.
        match self.release(&start, lengths_m) {
            Ok((st, it)) => Ok(self.finish(st, lengths_m, it)),
            Err(e) => Err(SolverError::NoConvergence {
                reason: format!(
                    "from the start pose: {}; released from the nearest reachable pose: {e}",
                    last_err.map_or_else(|| "no start".to_string(), |e| e.to_string())
                ),
                residual: f64::NAN,
                iterations: 0,
            }),
        }
    }

    /// A start pose moved onto the set where every cable can span its chord: while some chord
    /// is longer than [`Self::span_limit`] (an inextensible cable: 0.995 `L0`; an elastic
    /// one: `L0 (1 + min(0.01, m g / EA))`, beyond which the stretch alone would hold more than
    /// the body's weight), a Gauss–Newton step of the least norm (rotations weighted by the
    /// attachment radius ℓ) shortens the violated chords to 98 % of their limits, each step at
    /// most a tenth of the mean span. Up to [`PROJECTION_STEPS`] steps; an error when the
    /// lengths cannot be reached from there (e.g. cables too short for any pose).
    pub(crate) fn reachable(&self, start: &Pose, lengths: &[f64]) -> Result<Pose> {
        let sys = &self.system;
        let n = sys.cables.len();
        let ell = crate::mechanics::stiffness::length_scale_m(sys);
        let rigid = !sys.body.is_point_mass();
        let mut pose = start.clone();
        for _ in 0..PROJECTION_STEPS {
            let mut rows: Vec<([f64; 6], f64)> = Vec::with_capacity(n);
            let mut mean_span = 0.0;
            for k in 0..n {
                let g = cable_geometry(sys, &pose, k);
                let d = sys.cables[k].anchor_m - g.attachment_world;
                let chord = d.norm();
                mean_span += g.span / n as f64;
                let limit = self.span_limit(k, lengths[k]);
                if chord > limit && chord > 0.0 {
                    let e = d / chord;
                    let re = if rigid {
                        g.lever.cross(&e) / ell
                    } else {
                        Vector3::zeros()
                    };
                    rows.push((
                        [-e.x, -e.y, -e.z, -re.x, -re.y, -re.z],
                        chord - 0.98 * limit,
                    ));
                }
            }
            if rows.is_empty() {
                return Ok(pose);
            }
            // δ = −Jᵀ (J Jᵀ + μ I)⁻¹ c
            let m = rows.len();
            let j = nalgebra::DMatrix::from_fn(m, 6, |r, c| rows[r].0[c]);
            let c = nalgebra::DVector::from_fn(m, |r, _| rows[r].1);
            let jjt = &j * j.transpose() + nalgebra::DMatrix::identity(m, m) * 1e-9;
            let Some(y) = jjt.lu().solve(&c) else {
                break;
            };
            let mut delta = -(j.transpose() * y);
            let cap = 0.1 * mean_span.max(1.0);
            if delta.norm() > cap {
                delta *= cap / delta.norm();
            }
            if !delta.iter().all(|x| x.is_finite()) {
                break;
            }
            pose.position_m += Vector3::new(delta[0], delta[1], delta[2]);
            if rigid {
                let th = Vector3::new(delta[3], delta[4], delta[5]) / ell;
                pose.orientation = UnitQuaternion::from_scaled_axis(th) * pose.orientation;
            }
        }
        Err(SolverError::NoConvergence {
            reason: format!(
                "no pose near the start lets every cable span its chord within \
                 {PROJECTION_STEPS} projection steps"
            ),
            residual: f64::NAN,
            iterations: 0,
        })
    }

    /// The longest chord the start of a search lets cable `k` of unstretched length `l0` span.
    fn span_limit(&self, k: usize, l0: f64) -> f64 {
        match self.system.cables[k].params.ea_n {
            None => 0.995 * l0,
            Some(ea) => l0 * (1.0 + (self.system.force_scale() / ea).min(0.01)),
        }
    }

    /// Every cable solved on its own at `pose` with its length (`guess`: the previous `(H, V)`).
    fn cables_at(
        &self,
        pose: &Pose,
        lengths: &[f64],
        guess: Option<&[(f64, f64)]>,
    ) -> Result<Vec<(f64, f64)>> {
        let floor = 1e-3 * self.system.force_scale();
        (0..lengths.len())
            .map(|k| {
                let g = cable_geometry(&self.system, pose, k);
                let c = solve_from_length(
                    g.span,
                    g.rise,
                    &self.system.cables[k].params,
                    lengths[k],
                    guess.map(|h| h[k]),
                )
                .map_err(|e| e.for_cable(k))?;
                Ok((c.horizontal_tension_n.max(floor), c.vertical_force_body_n))
            })
            .collect()
    }

    /// A start for a search from `start`: the nearest reachable pose ([`Self::reachable`]) with
    /// every cable closed at its length.
    pub(crate) fn closed_start(&self, start: &Pose, lengths: &[f64]) -> Result<State> {
        let pose = self.reachable(start, lengths)?;
        let hv = self.cables_at(&pose, lengths, None)?;
        Ok(State { pose, hv })
    }

    /// The recovery of a cold start: the body is *released* from the nearest reachable pose and
    /// descends its potential energy `Π(pose)` (every cable closed exactly at each pose, so
    /// `∇Π = −wrench` and `∇²Π = K`, the tangent stiffness) to a stable equilibrium: each step is
    /// `δ = S |S K S|⁻¹ S · wrench` (`|·|` flips negative eigenvalues and floors small ones at
    /// 10⁻⁶ of the largest: a descent direction also where `K` is indefinite), at most 0.1 rad and
    /// a tenth of the mean span, shortened by half while a cable cannot close and cut to the
    /// secant zero of the slope `−wrench · δ` when the energy starts to rise along it. Once the
    /// residual is below 10⁻⁶ (relative), Newton finishes. Up to [`DESCENT_STEPS`] steps.
    fn release(&self, start: &Pose, lengths: &[f64]) -> Result<(State, usize)> {
        let sys = &self.system;
        let n = sys.cables.len();
        let ell = crate::mechanics::stiffness::length_scale_m(sys);
        let mut st = self.closed_start(start, lengths)?;
        let mut a_k = vec![[0.0f64; 2]; n];
        let mut b_k = vec![M26::zeros(); n];
        let mut steps = 0;
        let slope = |ev: &Evaluation, d: &V6| -(ev.e.dot(d));
        let mut ev = self.evaluate(&st, lengths)?;
        while steps < DESCENT_STEPS && ev.merit > 1e-6 {
            steps += 1;
            let (a, _) = self.linearise(&st, &ev, &mut a_k, &mut b_k, steps)?;
            let mut s_k_s = [[0.0f64; 6]; 6];
            let sc = |i: usize| if i < 3 { 1.0 } else { 1.0 / ell };
            for (i, row) in s_k_s.iter_mut().enumerate() {
                for (j, x) in row.iter_mut().enumerate() {
                    *x = -0.5 * (a[(i, j)] + a[(j, i)]) * sc(i) * sc(j);
                }
            }
            let eig = crate::mechanics::eigen::sym_eigen(&s_k_s, true);
            let top = eig.values.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if !(top > 0.0 && top.is_finite()) {
                break;
            }
            let se: [f64; 6] = std::array::from_fn(|i| ev.e[i] * sc(i));
            let mut d = V6::zeros();
            for (val, vec) in eig.values.iter().zip(&eig.vectors) {
                let c: f64 =
                    (0..6).map(|i| vec[i] * se[i]).sum::<f64>() / val.abs().max(1e-6 * top);
                for i in 0..6 {
                    d[i] += c * vec[i] * sc(i);
                }
            }
            let dp = Vector3::new(d[0], d[1], d[2]);
            let dth = Vector3::new(d[3], d[4], d[5]);
            let mean_span = ev.geo.iter().map(|g| g.span).sum::<f64>() / n as f64;
            let mut alpha: f64 = 1.0;
            if dth.norm() > 0.1 {
                alpha = alpha.min(0.1 / dth.norm());
            }
            if dp.norm() > 0.1 * mean_span {
                alpha = alpha.min(0.1 * mean_span / dp.norm());
            }
            let s0 = slope(&ev, &d);
            if s0.is_nan() || s0 >= 0.0 {
                break;
            }
            let moved = |alpha: f64, st: &State| -> Option<(State, Evaluation)> {
                let pose = Pose {
                    position_m: st.pose.position_m + dp * alpha,
                    orientation: UnitQuaternion::from_scaled_axis(dth * alpha)
                        * st.pose.orientation,
                };
                let hv = self.cables_at(&pose, lengths, Some(&st.hv)).ok()?;
                let trial = State { pose, hv };
                let e = self.evaluate(&trial, lengths).ok()?;
                e.merit.is_finite().then_some((trial, e))
            };
            let mut next = None;
            for _ in 0..30 {
                if let Some(t) = moved(alpha, &st) {
                    next = Some(t);
                    break;
                }
                alpha *= 0.5;
            }
            let Some((mut t, mut e1)) = next else {
                break;
            };
            let s1 = slope(&e1, &d);
            if s1 > 0.0 {
                // The energy rises again before α: cut at the slope's secant zero.
                let a2 = alpha * s0 / (s0 - s1);
                if let Some(t2) = moved(a2, &st) {
                    (t, e1) = t2;
                }
            }
            st = t;
            ev = e1;
        }
        let it = self.newton(&mut st, lengths)?;
        Ok((st, steps + it))
    }

    pub(crate) fn finish(&mut self, st: State, lengths_m: &[f64], iterations: usize) -> Solution {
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

    /// The Newton system with every cable's 2×2 closure block eliminated: `a δq = rhs` for the
    /// pose step; `(δH, δV)_k = a_k + b_k δq`. With closed cables (`a_k = 0`) `a` is `−K`, the
    /// tangent stiffness's negative (not symmetrised).
    #[inline]
    fn linearise(
        &self,
        st: &State,
        ev: &Evaluation,
        a_k: &mut [[f64; 2]],
        b_k: &mut [M26],
        it: usize,
    ) -> Result<(M6, V6)> {
        let dof = self.system.body.dof();
        let n = self.system.cables.len();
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
        Ok((a, rhs))
    }

    fn newton(&self, st: &mut State, lengths: &[f64]) -> Result<usize> {
        self.newton_with(st, lengths, None, MAX_ITER)
    }

    /// Plain Newton from `st` (e.g. to polish a root found deflated).
    pub(crate) fn polish(&self, st: &mut State, lengths: &[f64]) -> Result<usize> {
        self.newton(st, lengths)
    }

    /// Newton's method on the closures and the balance; with `deflation`, on the deflated
    /// residual `M(pose) F` (see [`Deflation`]), whose Newton step is the plain one scaled by
    /// `1 / (1 − ∇ln M · δ)` and whose line search compares `M · merit`.
    pub(crate) fn newton_with(
        &self,
        st: &mut State,
        lengths: &[f64],
        deflation: Option<&Deflation>,
        max_iter: usize,
    ) -> Result<usize> {
        let sys = &self.system;
        let n = sys.cables.len();
        let mut ev = self.evaluate(st, lengths)?;
        let deflated = |ev: &Evaluation, pose: &Pose| match deflation {
            Some(d) => ev.merit * d.factor(pose),
            None => ev.merit,
        };
        let mut merit = deflated(&ev, &st.pose);
        let mut a_k = vec![[0.0f64; 2]; n];
        let mut b_k = vec![M26::zeros(); n];
        let typical_span = ev.geo.iter().map(|g| g.span).sum::<f64>() / n as f64;
        for it in 0..max_iter {
            if ev.done {
                return Ok(it);
            }
            if !merit.is_finite() {
                break;
            }
            let (a, rhs) = self.linearise(st, &ev, &mut a_k, &mut b_k, it)?;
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
            if let Some(d) = deflation {
                // Farrell's deflated step: β δ with β = 1 / (1 − ∇ln M · δ); β < 0 turns the
                // step away from a known root it was heading for.
                let beta = 1.0 / (1.0 - d.log_slope(&st.pose, &dp, &dth));
                if !beta.is_finite() {
                    break;
                }
                alpha = beta.clamp(-MAX_DEFLATED_SCALE, MAX_DEFLATED_SCALE);
            }
            for k in 0..n {
                let h = st.hv[k].0;
                if h + alpha * dhv[k].0 < 0.1 * h {
                    alpha = 0.9 * h / -dhv[k].0;
                }
            }
            if alpha.abs() * dth.norm() > 0.3 {
                alpha = 0.3 / dth.norm() * alpha.signum();
            }
            if alpha.abs() * dp.norm() > 0.25 * typical_span {
                alpha = 0.25 * typical_span / dp.norm() * alpha.signum();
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
                if let Ok(e2) = self.evaluate(&trial, lengths) {
                    let m2 = deflated(&e2, &trial.pose);
                    if m2.is_finite() && (m2 < merit * (1.0 - 1e-4 * alpha.abs()) || e2.done) {
                        *st = trial;
                        ev = e2;
                        merit = m2;
                        accepted = true;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            if !accepted {
                if ev.merit < 1e-8 && deflation.is_none() {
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
            return Ok(max_iter);
        }
        Err(SolverError::NoConvergence {
            reason: "too many iterations".into(),
            residual: ev.merit,
            iterations: max_iter,
        })
    }
}

/// One-shot forward solve from `initial_pose` (or the system's default pose).
pub fn solve_forward(
    system: &System,
    lengths_m: &[f64],
    initial_pose: Option<&Pose>,
) -> Result<Solution> {
    ForwardSolver::new(system.clone())?.solve(lengths_m, initial_pose)
}
