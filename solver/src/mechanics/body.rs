//! A body on N cables at one pose: each cable's geometry (lever, span, rise, horizontal
//! direction), the d'Alembert load, the per-cable 2×2 elimination every Newton loop shares, and
//! a solved cable in the world ([`CableResult`]).

use nalgebra::Vector3;

use crate::mechanics::cable::{CableSolution, LowestLocation};
use crate::system::{Motion, Pose, System};

/// d'Alembert external load on the body: force `m (g − a)` and moment `−(I_w α + ω × I_w ω)`.
pub fn external_load(
    system: &System,
    pose: &Pose,
    motion: &Motion,
) -> (Vector3<f64>, Vector3<f64>) {
    let m = system.body.mass_kg;
    let g = Vector3::new(0.0, 0.0, -system.gravity_m_s2);
    let force = m * (g - motion.acceleration_m_s2);
    let moment = match &system.body.inertia_kg_m2 {
        None => Vector3::zeros(),
        Some(i_body) => {
            let r = pose.orientation.to_rotation_matrix();
            let i_w = r.matrix() * i_body * r.matrix().transpose();
            let w = motion.angular_velocity_rad_s;
            -(i_w * motion.angular_acceleration_rad_s2 + w.cross(&(i_w * w)))
        }
    };
    (force, moment)
}

/// Geometry of one cable at a pose.
#[derive(Debug, Clone, Copy)]
pub struct CableGeometry {
    /// Attachment point in the world, m.
    pub attachment_world: Vector3<f64>,
    /// Lever arm `R b` from the centre of mass, m.
    pub lever: Vector3<f64>,
    /// Horizontal span, m.
    pub span: f64,
    /// Rise of the anchor above the attachment, m.
    pub rise: f64,
    /// Horizontal unit vector from the attachment toward the anchor.
    pub u: Vector3<f64>,
}

/// The geometry of cable `k` at `pose`.
pub fn cable_geometry(system: &System, pose: &Pose, k: usize) -> CableGeometry {
    let c = &system.cables[k];
    let lever = if system.body.is_point_mass() {
        Vector3::zeros()
    } else {
        pose.orientation * c.attachment_m
    };
    let p = pose.position_m + lever;
    let d = c.anchor_m - p;
    let span = (d.x * d.x + d.y * d.y).sqrt();
    let u = if span > 0.0 {
        Vector3::new(d.x / span, d.y / span, 0.0)
    } else {
        Vector3::x()
    };
    CableGeometry {
        attachment_world: p,
        lever,
        span,
        rise: d.z,
        u,
    }
}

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

/// An equilibrium's pose and cables: what the stiffness, the mass and the verdicts read (a
/// [`crate::Solution`], or its parts while it is being assembled).
pub trait Posed {
    /// The body's pose.
    fn pose(&self) -> &Pose;
    /// Every cable at that pose.
    fn cables(&self) -> &[CableResult];
}

/// A pose and its cables, borrowed.
#[derive(Debug, Clone, Copy)]
pub struct AtPose<'a> {
    /// The body's pose.
    pub pose: &'a Pose,
    /// Every cable at that pose.
    pub cables: &'a [CableResult],
}

impl Posed for AtPose<'_> {
    fn pose(&self) -> &Pose {
        self.pose
    }
    fn cables(&self) -> &[CableResult] {
        self.cables
    }
}

/// One cable's linearised closure `J (d₁, d₂) = −r − c d₀`, solved for the two unknowns it
/// eliminates: `d₁ = a₁ + b₁ d₀`, `d₂ = a₂ + b₂ d₀` (the Schur complement every Newton loop
/// forms: the inverse problem eliminates `(dV, dL0)` in favour of `dH`, the forward problem
/// `(dH, dV)` in favour of the pose step).
#[derive(Debug, Clone, Copy)]
pub struct Eliminated {
    /// `(a₁, a₂)`: the unknowns' change with the eliminated-for variable held.
    pub offset: (f64, f64),
    /// `(b₁, b₂)`: their change per unit of the remaining variable.
    pub slope: (f64, f64),
}

/// The inverse of the 2×2 `[[p, q], [r, s]]`, `None` when it is singular or not finite.
#[inline]
pub fn inverse2(p: f64, q: f64, r: f64, s: f64) -> Option<[[f64; 2]; 2]> {
    let det = p * s - q * r;
    if !det.is_finite() || det == 0.0 {
        return None;
    }
    let inv = 1.0 / det;
    Some([[s * inv, -q * inv], [-r * inv, p * inv]])
}

/// Eliminates two unknowns from a cable's linearised closure `J (d₁, d₂) + c d₀ = −r`, with
/// `J = [[p, q], [r, s]]` (rows: span, rise), `c` the column of the remaining unknown and `res`
/// the residual; `None` when `J` is singular.
#[inline]
pub fn eliminate(j: (f64, f64, f64, f64), c: (f64, f64), res: (f64, f64)) -> Option<Eliminated> {
    let m = inverse2(j.0, j.1, j.2, j.3)?;
    let apply = |x: f64, z: f64| (-(m[0][0] * x + m[0][1] * z), -(m[1][0] * x + m[1][1] * z));
    Some(Eliminated {
        offset: apply(res.0, res.1),
        slope: apply(c.0, c.1),
    })
}
