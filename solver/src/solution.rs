//! What the inverse and forward solvers return.

use nalgebra::Vector3;

use crate::cable::{CableSolution, LowestLocation};
use crate::system::{Motion, Pose, System};

/// One cable of a solved system.
#[derive(Debug, Clone, PartialEq)]
pub struct CableResult {
    /// 0-based index in the system.
    pub index: usize,
    /// Anchor in the world, m.
    pub anchor_m: Vector3<f64>,
    /// Attachment point in the world, m.
    pub attachment_world_m: Vector3<f64>,
    /// Horizontal unit vector from the attachment toward the anchor (the direction of the
    /// cable's horizontal pull on the body).
    pub direction: Vector3<f64>,
    /// The cable's own solution (span, rise, L0, H, V, tensions, lowest point).
    pub cable: CableSolution,
}

impl CableResult {
    /// The paper's section 2.3 anchor command, part 1: azimuth of the horizontal force, measured
    /// from +x counter-clockwise seen from above (the paper's α), in (−180°, 180°].
    pub fn azimuth_deg(&self) -> f64 {
        self.direction.y.atan2(self.direction.x).to_degrees()
    }
    /// Points of the cable curve in the world frame (for drawing), `n ≥ 2`.
    pub fn curve_world(&self, n: usize) -> Vec<Vector3<f64>> {
        self.cable
            .curve(n)
            .into_iter()
            .map(|(x, z)| self.attachment_world_m + self.direction * x + Vector3::z() * z)
            .collect()
    }
    /// The lowest point of the cable in the world frame and where it lies.
    pub fn lowest_point_world(&self) -> (Vector3<f64>, LowestLocation) {
        let lp = self.cable.lowest_point();
        (
            self.attachment_world_m + self.direction * lp.span_m + Vector3::z() * lp.rise_m,
            lp.location,
        )
    }
}

/// What an acceptable equilibrium must not do (physics.md, "Verdicts").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViolationKind {
    /// The smallest tension along the cable (`H` at an interior lowest point) below the minimum.
    MinTension,
    /// The largest tension (at an end) above the maximum.
    MaxTension,
    /// A cable or the cabin closer to the reflector or the ground than the clearance margin.
    Clearance,
    /// The equilibrium is not stable: the tangent stiffness is not positive definite.
    Unstable,
}

impl ViolationKind {
    /// Name used on the wire.
    pub fn as_str(&self) -> &'static str {
        match self {
            ViolationKind::MinTension => "min_tension",
            ViolationKind::MaxTension => "max_tension",
            ViolationKind::Clearance => "clearance",
            ViolationKind::Unstable => "unstable",
        }
    }
}

/// A broken verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// What is broken.
    pub kind: ViolationKind,
    /// 0-based cable index; `None` for the cabin (clearance) or the whole body (unstable).
    pub cable: Option<usize>,
    /// The quantity compared: tension (N), gap (m, negative inside the surface) or the stiffness's
    /// smallest eigenvalue (N/m).
    pub value: f64,
    /// The limit it is compared with, in the same unit.
    pub limit: f64,
    /// Clearance: the closest point in the world, m.
    pub point_m: Option<Vector3<f64>>,
}

impl Violation {
    /// By how much the limit is broken (positive).
    pub fn by(&self) -> f64 {
        (self.value - self.limit).abs()
    }
}

/// The smallest gap between one part and the reflector or ground.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clearance {
    /// 0-based cable index; `None` for the cabin.
    pub cable: Option<usize>,
    /// Gap above the surface, m (negative: inside it).
    pub gap_m: f64,
    /// The closest point, m.
    pub point_m: Vector3<f64>,
}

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
    /// Every verdict broken: tension limits, clearance, stability.
    pub violations: Vec<Violation>,
    /// True when the equilibrium is stable: the tangent stiffness (lengths held) is positive
    /// definite (a Cholesky test; [`Solution::stability`] gives the smallest eigenvalue).
    pub stable: bool,
    /// Length that scales rotations in [`Solution::stability`], m.
    pub length_scale_m: f64,
    /// Degrees of freedom of the body (3 for a point mass, 6 for a rigid body).
    pub dof: usize,
    /// The tangent stiffness (lengths held), 6×6; a point mass fills the translation block
    /// (see [`crate::stiffness`]).
    pub stiffness: crate::stiffness::M6,
    /// Gaps to the reflector and ground, per cable then the cabin (empty without a reflector).
    pub clearances: Vec<Clearance>,
}

impl Solution {
    /// True when no verdict is broken (tension limits, clearance, stability).
    pub fn feasible(&self) -> bool {
        self.violations.is_empty()
    }
    /// Stability with the smallest eigenvalue of the scaled stiffness (an eigen-decomposition:
    /// computed when asked, not on every solve).
    pub fn stability(&self) -> crate::stiffness::Stability {
        crate::stiffness::stability_scaled(&self.stiffness, self.length_scale_m, self.dof)
    }
    /// Unstretched lengths of all cables, m.
    pub fn unstretched_lengths_m(&self) -> Vec<f64> {
        self.cables
            .iter()
            .map(|c| c.cable.unstretched_length_m)
            .collect()
    }
}

/// Builds the full solution from converged per-cable states.
pub(crate) fn assemble(
    system: &System,
    pose: &Pose,
    motion: &Motion,
    states: &[(f64, f64, f64)],
    iterations: usize,
) -> Solution {
    let (f_ext, m_ext) = crate::system::external_load(system, pose, motion);
    let mut force = f_ext;
    let mut moment = m_ext;
    let mut closure_res: f64 = 0.0;
    let mut cables = Vec::with_capacity(states.len());
    for (k, &(h, v, l0)) in states.iter().enumerate() {
        let g = crate::system::cable_geometry(system, pose, k);
        let spec = &system.cables[k];
        let f = g.u * h + Vector3::z() * v;
        force += f;
        moment += g.lever.cross(&f);
        let cable = CableSolution {
            span_m: g.span,
            rise_m: g.rise,
            params: spec.params,
            unstretched_length_m: l0,
            horizontal_tension_n: h,
            vertical_force_body_n: v,
            iterations,
        };
        let (rx, rz) = cable.closure_residual_m();
        closure_res = closure_res.max(rx.abs()).max(rz.abs());
        cables.push(CableResult {
            index: k,
            anchor_m: spec.anchor_m,
            attachment_world_m: g.attachment_world,
            direction: g.u,
            cable,
        });
    }
    let mut sol = Solution {
        pose: pose.clone(),
        motion: *motion,
        cables,
        residual_n: force.norm(),
        moment_residual_n_m: if system.body.is_point_mass() {
            0.0
        } else {
            moment.norm()
        },
        closure_residual_m: closure_res,
        iterations,
        violations: Vec::new(),
        stable: true,
        length_scale_m: crate::stiffness::length_scale_m(system),
        dof: system.body.dof(),
        stiffness: crate::stiffness::M6::zeros(),
        clearances: Vec::new(),
    };
    crate::verdict::judge(system, &mut sol);
    sol
}
