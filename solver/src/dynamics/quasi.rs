//! The quasi-static cable model in motion (physics.md, "The quasi-static model in motion"): the
//! cabin a rigid body (Newton–Euler, quaternion attitude) on cables that keep, at every instant,
//! the static catenary of their ends and unstretched lengths; each cable adds Rayleigh's
//! quasi-static mass at its attachment (the mass `POST /modes` with `cable_model:
//! "quasi_static"` uses). No state of its own in the cables, so no stiff axial modes: an
//! explicit Runge–Kutta method (Dormand–Prince 5(4)) with step control on the cabin's local
//! position and rotation error integrates it.
//!
//! What it leaves out (stated in every answer): the cables' own transverse and axial dynamics
//! (their modes sit near the cabin's: the dynamic model is the one to trust for the band
//! 0.1–1 Hz), any damping, and the rate of change of the added mass (it is evaluated at each
//! step's start and held within the step).

use nalgebra::{Matrix3, Matrix6, SVector, UnitQuaternion, Vector3, Vector6};

use crate::mechanics::body::{AtPose, CableResult, cable_geometry};
use crate::mechanics::cable::{CableSolution, solve_from_length};
use crate::mechanics::solution::Solution;
use crate::mechanics::stiffness::mass6;
use crate::system::{Pose, System};

use super::integrate::{Drive, StepFailure, StepReport, Tolerance};

/// The stated approximations of the quasi-static model (for answers).
pub const QUASI_STATIC_APPROXIMATIONS: [&str; 4] = [
    "cables keep at every instant the static catenary of their ends and unstretched lengths \
     (elastic, heavy; no transverse or axial dynamics of their own, no air drag)",
    "each cable adds Rayleigh's quasi-static mass at its attachment (as POST /modes with \
     cable_model \"quasi_static\"), evaluated at each step's start and held within it",
    "no damping (damping.structural_ratio and numerical_rho_inf apply to the dynamic model \
     only)",
    "a backstay is an elastic span in series: a commanded length is the span's unstretched \
     length at the start's anchor tension",
];

/// The integrator, as the answers name it.
pub const QUASI_STATIC_INTEGRATOR: &str = "Dormand–Prince 5(4) (explicit Runge–Kutta) with step \
                                           control on the cabin's local error";

/// The state: position, attitude (w, i, j, k), velocity, angular velocity (world).
type State = SVector<f64, 13>;

/// One cable of the model: its warm start and backstay.
#[derive(Debug, Clone)]
struct QsCable {
    /// The last solution's `(H, V)` (a warm start).
    guess: (f64, f64),
    /// The span's unstretched length at the last evaluation, m.
    span_m: f64,
    /// Backstay `(L_b/EA, T₀)`.
    backstay: Option<(f64, f64)>,
}

/// The quasi-static model's state and what its steps share.
#[derive(Debug, Clone)]
pub struct QuasiStatic {
    system: System,
    /// Position of the centre of mass, m.
    pub p: Vector3<f64>,
    /// Attitude.
    pub q: UnitQuaternion<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Angular velocity (world), rad/s.
    pub w: Vector3<f64>,
    cables: Vec<QsCable>,
    lengths: Vec<f64>,
}

/// The cables' forces on the body at a state: per cable its solution, and the total force and
/// moment (about the centre of mass).
struct Pull {
    cables: Vec<CableResult>,
    wrench: Vector6<f64>,
}

// Dormand & Prince (1980), the RK5(4)7M pair.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// The fifth-order weights minus the embedded fourth-order ones.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl QuasiStatic {
    /// At rest in the catenary equilibrium `solution` of `system` (its anchor tensions are the
    /// backstays' `T₀`).
    pub fn at_rest(system: &System, solution: &Solution) -> QuasiStatic {
        let cables = system
            .cables
            .iter()
            .zip(&solution.cables)
            .map(|(spec, c)| QsCable {
                guess: (c.cable.horizontal_tension_n, c.cable.vertical_force_body_n),
                span_m: c.cable.unstretched_length_m,
                backstay: spec
                    .backstay_length_m
                    .map(|lb| (lb * spec.params.compliance(), c.cable.tension_anchor_n())),
            })
            .collect();
        QuasiStatic {
            system: system.clone(),
            p: solution.pose.position_m,
            q: solution.pose.orientation,
            v: Vector3::zeros(),
            w: Vector3::zeros(),
            lengths: vec![0.0; system.cables.len()],
            cables,
        }
    }

    /// True for a rigid body (a point mass has no rotation).
    pub fn rigid(&self) -> bool {
        !self.system.body.is_point_mass()
    }

    /// Every cable's backstay `(L_b/EA, T₀)`.
    pub fn backstays(&self) -> Vec<Option<(f64, f64)>> {
        self.cables.iter().map(|c| c.backstay).collect()
    }

    /// The pose now.
    pub fn pose(&self) -> Pose {
        Pose {
            position_m: self.p,
            orientation: self.q,
        }
    }

    fn state(&self) -> State {
        let mut y = State::zeros();
        y.fixed_rows_mut::<3>(0).copy_from(&self.p);
        let q = self.q.quaternion();
        y[3] = q.w;
        y[4] = q.i;
        y[5] = q.j;
        y[6] = q.k;
        y.fixed_rows_mut::<3>(7).copy_from(&self.v);
        y.fixed_rows_mut::<3>(10).copy_from(&self.w);
        y
    }

    fn pose_of(y: &State) -> Option<Pose> {
        let q = nalgebra::Quaternion::new(y[3], y[4], y[5], y[6]);
        if !y.iter().all(|x| x.is_finite()) || q.norm() <= 0.0 {
            return None;
        }
        Some(Pose {
            position_m: y.fixed_rows::<3>(0).into_owned(),
            orientation: UnitQuaternion::from_quaternion(q),
        })
    }

    /// The cables at `pose` for the commanded lengths `self.lengths` (each a catenary; with a
    /// backstay, the span's length `L + (L_b/EA)(T_anchor − T₀)` by the secant method).
    fn pull(&mut self, pose: &Pose) -> Option<Pull> {
        let mut cables = Vec::with_capacity(self.cables.len());
        let mut wrench = Vector6::<f64>::zeros();
        for k in 0..self.cables.len() {
            let g = cable_geometry(&self.system, pose, k);
            let params = &self.system.cables[k].params;
            let cmd = self.lengths[k];
            let c = &mut self.cables[k];
            let solve = |l: f64, guess: (f64, f64)| -> Option<CableSolution> {
                if l.is_nan() || l <= 0.0 {
                    return None;
                }
                solve_from_length(g.span, g.rise, params, l, Some(guess)).ok()
            };
            let sol = match c.backstay {
                None => solve(cmd, c.guess)?,
                Some((cb, t0)) => {
                    // g(L) = L − cmd − c_b (T_a(L) − T₀) = 0.
                    let mut l0 = c.span_m;
                    let mut s0 = solve(l0, c.guess)?;
                    let mut g0 = l0 - cmd - cb * (s0.tension_anchor_n() - t0);
                    let mut l1 = cmd + cb * (s0.tension_anchor_n() - t0);
                    let mut out = s0;
                    for _ in 0..30 {
                        if g0.abs() <= 1e-10 * cmd.max(1.0) {
                            out = s0;
                            break;
                        }
                        let s1 = solve(l1, (s0.horizontal_tension_n, s0.vertical_force_body_n))?;
                        let g1 = l1 - cmd - cb * (s1.tension_anchor_n() - t0);
                        out = s1;
                        let slope = (g1 - g0) / (l1 - l0);
                        let next = if slope.is_finite() && slope != 0.0 {
                            l1 - g1 / slope
                        } else {
                            cmd + cb * (s1.tension_anchor_n() - t0)
                        };
                        (l0, s0, g0) = (l1, s1, g1);
                        if (next - l1).abs() <= 1e-12 * cmd.max(1.0) {
                            break;
                        }
                        l1 = next;
                    }
                    c.span_m = out.unstretched_length_m;
                    out
                }
            };
            c.guess = (sol.horizontal_tension_n, sol.vertical_force_body_n);
            let f = g.u * sol.horizontal_tension_n + Vector3::z() * sol.vertical_force_body_n;
            let m = g.lever.cross(&f);
            for i in 0..3 {
                wrench[i] += f[i];
                wrench[3 + i] += m[i];
            }
            cables.push(CableResult {
                index: k,
                anchor_m: self.system.cables[k].anchor_m,
                attachment_world_m: g.attachment_world,
                direction: g.u,
                cable: sol,
            });
        }
        if !wrench.iter().all(|x| x.is_finite()) {
            return None;
        }
        Some(Pull { cables, wrench })
    }

    /// The cables at the current state for the commands of `drive` at `t`.
    pub fn cables_at(&mut self, t: f64, drive: &impl Drive) -> Option<Vec<CableResult>> {
        drive.winches(t, &mut self.lengths);
        let pose = self.pose();
        self.pull(&pose).map(|p| p.cables)
    }

    /// The body's own world inertia at `q` (zero for a point mass).
    fn inertia(&self, q: &UnitQuaternion<f64>) -> Matrix3<f64> {
        match &self.system.body.inertia_kg_m2 {
            Some(ib) => {
                let r = q.to_rotation_matrix();
                r.matrix() * ib * r.matrix().transpose()
            }
            None => Matrix3::zeros(),
        }
    }

    /// `ẏ` at `(t, y)` with the mass's inverse `minv` (held over the step).
    fn rate(
        &mut self,
        t: f64,
        y: &State,
        minv: &Matrix6<f64>,
        drive: &impl Drive,
    ) -> Option<State> {
        let pose = Self::pose_of(y)?;
        drive.winches(t, &mut self.lengths);
        let pull = self.pull(&pose)?;
        let v: Vector3<f64> = y.fixed_rows::<3>(7).into_owned();
        let w: Vector3<f64> = y.fixed_rows::<3>(10).into_owned();
        let mut wrench = pull.wrench + drive.load(t);
        wrench[2] -= self.system.body.mass_kg * self.system.gravity_m_s2;
        if self.rigid() {
            let iw = self.inertia(&pose.orientation);
            let gyro = w.cross(&(iw * w));
            for i in 0..3 {
                wrench[3 + i] -= gyro[i];
            }
        } else {
            wrench.fixed_rows_mut::<3>(3).fill(0.0);
        }
        let acc = minv * wrench;
        let mut dy = State::zeros();
        dy.fixed_rows_mut::<3>(0).copy_from(&v);
        // q̇ = ½ (0, ω) ⊗ q, ω in the world.
        let q = nalgebra::Quaternion::new(y[3], y[4], y[5], y[6]);
        let qd = nalgebra::Quaternion::from_parts(0.0, w) * q * 0.5;
        dy[3] = qd.w;
        dy[4] = qd.i;
        dy[5] = qd.j;
        dy[6] = qd.k;
        dy.fixed_rows_mut::<3>(7).copy_from(&acc.fixed_rows::<3>(0));
        dy.fixed_rows_mut::<3>(10)
            .copy_from(&acc.fixed_rows::<3>(3));
        if dy.iter().all(|x| x.is_finite()) {
            Some(dy)
        } else {
            None
        }
    }

    /// The inverse of the mass at the current state (the body's and every cable's Rayleigh
    /// mass; a point mass: its translation block only).
    fn mass_inverse(&mut self, t: f64, drive: &impl Drive) -> Option<Matrix6<f64>> {
        let cables = self.cables_at(t, drive)?;
        let pose = self.pose();
        let m = mass6(
            &self.system,
            &AtPose {
                pose: &pose,
                cables: &cables,
            },
        );
        if self.rigid() {
            m.cholesky().map(|c| c.inverse())
        } else {
            let m3: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
            let inv = m3.cholesky()?.inverse();
            let mut out = Matrix6::zeros();
            out.fixed_view_mut::<3, 3>(0, 0).copy_from(&inv);
            Some(out)
        }
    }

    /// One Dormand–Prince step of length `h` from `t`. Accepted (`error ≤ 1`): the model holds
    /// the state at `t + h`; rejected or failed: the model is unchanged.
    pub fn step(
        &mut self,
        t: f64,
        h: f64,
        drive: &impl Drive,
        tol: &Tolerance,
    ) -> std::result::Result<StepReport, StepFailure> {
        let saved = self.cables.clone();
        let r = self.step_inner(t, h, drive, tol);
        if !matches!(r, Ok(rep) if rep.error <= 1.0) {
            self.cables = saved;
        }
        r
    }

    fn step_inner(
        &mut self,
        t: f64,
        h: f64,
        drive: &impl Drive,
        tol: &Tolerance,
    ) -> std::result::Result<StepReport, StepFailure> {
        let minv = self
            .mass_inverse(t, drive)
            .ok_or(StepFailure::NoConvergence)?;
        let y0 = self.state();
        let mut k = [State::zeros(); 7];
        for s in 0..7 {
            let mut y = y0;
            for (j, a) in A[s].iter().enumerate().take(s) {
                if *a != 0.0 {
                    y += k[j] * (h * a);
                }
            }
            k[s] = self
                .rate(t + C[s] * h, &y, &minv, drive)
                .ok_or(StepFailure::NoConvergence)?;
        }
        let mut y1 = y0;
        let mut err = State::zeros();
        for s in 0..7 {
            // The fifth-order weights are the last stage's row (its own weight is 0).
            if s < 6 {
                y1 += k[s] * (h * A[6][s]);
            }
            err += k[s] * (h * E[s]);
        }
        if !y1.iter().all(|x| x.is_finite()) {
            return Err(StepFailure::NotFinite);
        }
        let Some(pose1) = Self::pose_of(&y1) else {
            return Err(StepFailure::NotFinite);
        };
        let pos_err = err.fixed_rows::<3>(0).norm() / tol.position_m;
        // A rotation error: twice the quaternion error's size (small angles).
        let rot_err = if self.rigid() {
            2.0 * err.fixed_rows::<4>(3).norm() / tol.rotation_rad
        } else {
            0.0
        };
        let error = pos_err.max(rot_err);
        if !error.is_finite() {
            return Err(StepFailure::NotFinite);
        }
        if error <= 1.0 {
            self.p = pose1.position_m;
            self.q = pose1.orientation;
            self.v = y1.fixed_rows::<3>(7).into_owned();
            self.w = if self.rigid() {
                y1.fixed_rows::<3>(10).into_owned()
            } else {
                Vector3::zeros()
            };
        }
        // No Newton iterations: the stages are explicit.
        Ok(StepReport {
            iterations: 0,
            error,
        })
    }
}
