//! `POST /modes`: the stiffness of the body on its cables at a pose, its natural modes (of the
//! coupled cabin–cable system by default, or the quasi-static estimate) and its deflection under
//! an extra load.

use serde::{Deserialize, Serialize};

use super::pose::{MotionJson, PoseJson};
use super::simulate::{CableModel, DynamicModelJson, SegmentsJson};
use super::solution::{StabilityJson, ViolationJson};
use super::system::SystemJson;

/// Modes `POST /modes` gives with the dynamic model by default.
pub const DEFAULT_MODE_COUNT: usize = 12;
/// Most modes it gives.
pub const MAX_MODE_COUNT: usize = 48;

/// How `POST /modes` computes the `dynamic` modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ModesMethod {
    /// Each cable, linearised about the catenary, condensed onto the cabin as a function of ω²
    /// (its dynamic stiffness; in-plane and out-of-plane apart, a chain of mixed-mass elements
    /// eliminated per ω²); the modes where the cabin's 6×6 is singular, counted with
    /// Wittrick–Williams. Fast (about a millisecond).
    #[default]
    DynamicStiffness,
    /// Subspace iteration on the simulation's lumped-mass model settled into its own
    /// equilibrium (3 dof per node, every node kept): the reference, tens of milliseconds.
    LumpedSubspace,
}

impl ModesMethod {
    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            ModesMethod::DynamicStiffness => "dynamic_stiffness",
            ModesMethod::LumpedSubspace => "lumped_subspace",
        }
    }
}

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
    /// Velocities and accelerations for the equilibrium (default: static; `quasi_static`
    /// only: the dynamic model's modes are about a static equilibrium).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionJson>,
    /// An extra static load on the body (e.g. wind on the cabin) for `deflection`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub load: Option<LoadJson>,
    /// `dynamic` (default): the modes of the coupled cabin–cable system (each cable a chain of
    /// lumped masses, linearised about its static equilibrium); `quasi_static`: the fast
    /// estimate, each cable keeping its static shape (Rayleigh), as many modes as the body has
    /// degrees of freedom.
    #[serde(default)]
    pub cable_model: CableModel,
    /// Number of modes, lowest first (`dynamic` only; default 12, at most 48; fewer when the
    /// model has fewer degrees of freedom).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[serde(deserialize_with = "super::optional_count")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1, maximum = 48))]
    pub count: Option<usize>,
    /// Segments per cable of the dynamic model (`dynamic` only; default: the criterion 0.5 Hz
    /// within 0.2 %: for `lumped_subspace` the lumped string's dispersion `(κΔ)²/24`, for
    /// `dynamic_stiffness` the mixed-mass element's `(κΔ)⁴/480`, about a quarter as many).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<SegmentsJson>,
    /// How the `dynamic` modes are computed (`dynamic` only; default `dynamic_stiffness`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<ModesMethod>,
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
    /// The cabin's shape in the order of `dofs` (m and rad). `quasi_static`: unit length,
    /// largest component positive. `dynamic`: the cabin's part of the coupled shape, scaled so
    /// that its largest component is +1; all zero when the cabin does not move (a mode of the
    /// cables alone: `cable_energy_share` 1).
    pub shape: Vec<f64>,
    /// The degree of freedom with the largest share of the cabin's kinetic energy in this mode.
    pub dominant: String,
    /// `dynamic` only: the share of the mode's kinetic energy in the cables (0 … 1; the rest is
    /// the cabin's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable_energy_share: Option<f64>,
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
    /// (force rows), N·m/m and N·m/rad (moment rows). Symmetric. The static stiffness of the
    /// catenary model, whichever `cable_model` gives the modes.
    pub stiffness: Vec<Vec<f64>>,
    /// Mass matrix: the body's mass and world inertia, plus each cable's quasi-static mass at
    /// its attachment (see `approximations`), kg, kg·m and kg·m². The quasi-static estimate,
    /// whichever `cable_model` gives the modes (the `dynamic` modes carry the cables' own
    /// inertia and do not use it).
    pub mass_matrix: Vec<Vec<f64>>,
    /// Which model gives `modes`.
    pub cable_model: CableModel,
    /// Natural modes, lowest first.
    pub modes: Vec<ModeJson>,
    /// `dynamic` only: the discretised model the modes are of (for `dynamic_stiffness`:
    /// `segments` are the elements per cable, `dof` the discretised model's, `iterations` the
    /// evaluations of the cabin's dynamic stiffness `D(ω²)`, `sturm_count` the
    /// Wittrick–Williams count).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dynamic_model: Option<DynamicModelJson>,
    /// `dynamic` only: how the modes were computed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<ModesMethod>,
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
