//! What the inverse and forward solvers return: the converged equilibrium and its verdicts.

use crate::mechanics::body::{CableGeometry, CableResult, Posed, cable_geometry, external_load};
use crate::mechanics::cable::CableSolution;
use crate::mechanics::stiffness::Stability;
use crate::mechanics::verdict::{Verdicts, judge};
use crate::system::{Motion, Pose, System};

/// A solved system at one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The pose (given for the inverse problem, found for the forward one).
    pub pose: Pose,
    /// The motion used for the inertial load.
    pub motion: Motion,
    /// Every cable.
    pub cables: Vec<CableResult>,
    /// Norm of the force balance residual, N.
    pub residual_n: f64,
    /// Norm of the moment balance residual, N·m (0 for a point mass).
    pub moment_residual_n_m: f64,
    /// Largest cable closure residual, m.
    pub closure_residual_m: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// The verdicts of the converged equilibrium: tension limits, clearance, stability.
    pub verdicts: Verdicts,
}

impl Posed for Solution {
    fn pose(&self) -> &Pose {
        &self.pose
    }
    fn cables(&self) -> &[CableResult] {
        &self.cables
    }
}

impl Solution {
    /// True when no verdict is broken (tension limits, clearance, stability).
    pub fn feasible(&self) -> bool {
        self.verdicts.violations.is_empty()
    }
    /// True when the equilibrium is stable (see [`Verdicts::stable`]).
    pub fn stable(&self) -> bool {
        self.verdicts.stable
    }
    /// Stability with the smallest eigenvalue of the scaled stiffness (an eigen-decomposition:
    /// computed when asked, not on every solve).
    pub fn stability(&self) -> Stability {
        self.verdicts.stability()
    }
    /// Unstretched lengths of all cables, m.
    pub fn unstretched_lengths_m(&self) -> Vec<f64> {
        self.cables
            .iter()
            .map(|c| c.cable.unstretched_length_m)
            .collect()
    }
}

/// A converged equilibrium before its verdicts are judged: every cable and the balance
/// residuals, the numbers of [`Solution`] without its [`Verdicts`] (which cost most of a warm
/// solve: the exact clearance of every cable). For callers that ask for lengths and forces
/// only ([`crate::InverseSolver::solve_unjudged`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Unjudged {
    /// Every cable.
    pub cables: Vec<CableResult>,
    /// Norm of the force balance residual, N.
    pub residual_n: f64,
    /// Norm of the moment balance residual, N·m (0 for a point mass).
    pub moment_residual_n_m: f64,
    /// Largest cable closure residual, m.
    pub closure_residual_m: f64,
    /// Newton iterations.
    pub iterations: usize,
}

/// The cables and residuals of converged per-cable states `(H, V, L0)`.
pub(crate) fn unjudged(
    system: &System,
    pose: &Pose,
    motion: &Motion,
    states: &[(f64, f64, f64)],
    iterations: usize,
) -> Unjudged {
    let (f_ext, m_ext) = external_load(system, pose, motion);
    let mut force = f_ext;
    let mut moment = m_ext;
    let mut closure_res: f64 = 0.0;
    let mut cables = Vec::with_capacity(states.len());
    for (k, &state) in states.iter().enumerate() {
        let g = cable_geometry(system, pose, k);
        let f = g.u * state.0 + nalgebra::Vector3::z() * state.1;
        force += f;
        moment += g.lever.cross(&f);
        let c = cable_result(system, k, &g, state, iterations);
        let (rx, rz) = c.cable.closure_residual_m();
        closure_res = closure_res.max(rx.abs()).max(rz.abs());
        cables.push(c);
    }
    Unjudged {
        cables,
        residual_n: force.norm(),
        moment_residual_n_m: if system.body.is_point_mass() {
            0.0
        } else {
            moment.norm()
        },
        closure_residual_m: closure_res,
        iterations,
    }
}

/// Cable `k` at its geometry `g` and converged state `(H, V, L0)`.
#[inline]
pub(crate) fn cable_result(
    system: &System,
    k: usize,
    g: &CableGeometry,
    (h, v, l0): (f64, f64, f64),
    iterations: usize,
) -> CableResult {
    let spec = &system.cables[k];
    CableResult {
        index: k,
        anchor_m: spec.anchor_m,
        attachment_world_m: g.attachment_world,
        direction: g.u,
        cable: CableSolution {
            span_m: g.span,
            rise_m: g.rise,
            params: spec.params,
            unstretched_length_m: l0,
            horizontal_tension_n: h,
            vertical_force_body_n: v,
            iterations,
        },
    }
}

/// Builds the full solution from converged per-cable states `(H, V, L0)`, and judges it.
pub(crate) fn assemble(
    system: &System,
    pose: &Pose,
    motion: &Motion,
    states: &[(f64, f64, f64)],
    iterations: usize,
) -> Solution {
    let u = unjudged(system, pose, motion, states, iterations);
    let verdicts = judge(
        system,
        &crate::mechanics::body::AtPose {
            pose,
            cables: &u.cables,
        },
    );
    Solution {
        pose: pose.clone(),
        motion: *motion,
        cables: u.cables,
        residual_n: u.residual_n,
        moment_residual_n_m: u.moment_residual_n_m,
        closure_residual_m: u.closure_residual_m,
        iterations,
        verdicts,
    }
}
