//! `POST /modes`: the stiffness of the body on its cables at a pose, its natural modes and its
//! deflection under an extra load.

use serde::{Deserialize, Serialize};

use super::pose::{MotionJson, PoseJson};
use super::solution::{StabilityJson, ViolationJson};
use super::system::SystemJson;

/// `POST /modes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ModesRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// The pose (solved with the inverse problem; the lengths are then held fixed).
    pub pose: PoseJson,
    /// Velocities and accelerations for the equilibrium (default: static).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionJson>,
    /// An extra static load on the body (e.g. wind on the cabin) for `deflection`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<LoadJson>,
}

/// An extra load on the body, at its centre of mass, world axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct LoadJson {
    /// Force, N (default 0; each component within ±1e9).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub force_n: [f64; 3],
    /// Moment about the centre of mass, N·m (default 0; each within ±1e11; ignored for a point
    /// mass).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(min_items = 3, max_items = 3))]
    pub moment_nm: [f64; 3],
}

/// One natural mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModeJson {
    /// Natural frequency, Hz; `null` when the eigenvalue is not positive (an unstable
    /// direction, `unstable: true`), never a made-up 0 Hz.
    pub frequency_hz: Option<f64>,
    /// Period, s (absent for an unstable direction).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub period_s: Option<f64>,
    /// `ω²`, 1/s² (negative along a direction the equilibrium does not restore).
    pub eigenvalue_s2: f64,
    /// True when `ω² ≤ 0`: a displacement along this shape is not pulled back (the
    /// equilibrium is a saddle, or neutral, in this direction).
    pub unstable: bool,
    /// Shape in the order of `dofs` (m and rad), unit length, largest component positive.
    pub shape: Vec<f64>,
    /// The degree of freedom with the largest share of the mode's kinetic energy.
    pub dominant: String,
}

/// Static deflection under `load`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DeflectionJson {
    /// Translation of the centre of mass, mm.
    pub translation_mm: [f64; 3],
    /// Rotation (vector, world axes), deg (rigid bodies).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<[f64; 3]>,
}

/// The answer of `POST /modes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ModesAnswer {
    /// The pose.
    pub pose: PoseJson,
    /// Order of the rows and columns: `x, y, z` (and `rx, ry, rz`, small rotations about world
    /// axes through the centre of mass, for a rigid body).
    pub dofs: Vec<String>,
    /// Tangent stiffness with the unstretched lengths held (winches locked), rows: N/m and N/rad
    /// (force rows), N·m/m and N·m/rad (moment rows). Symmetric.
    pub stiffness: Vec<Vec<f64>>,
    /// Mass matrix: the body's mass and world inertia, plus each cable's quasi-static mass at
    /// its attachment (see `approximations`), kg, kg·m and kg·m².
    pub mass_matrix: Vec<Vec<f64>>,
    /// Natural modes, lowest first.
    pub modes: Vec<ModeJson>,
    /// Stability of the equilibrium.
    pub stability: StabilityJson,
    /// True when no verdict is broken at this pose.
    pub feasible: bool,
    /// Verdicts broken at this pose.
    pub violations: Vec<ViolationJson>,
    /// Under `load`, if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deflection: Option<DeflectionJson>,
    /// Approximations of the model behind these numbers.
    pub approximations: Vec<String>,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}
