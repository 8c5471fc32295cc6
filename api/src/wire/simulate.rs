//! `POST /simulate` (the cabin on its cables in motion: the lumped-mass dynamic model), and what
//! it shares with `POST /modes`: the cable model and the segment counts.

use feedtrack_solver::dynamics::build::{DEFAULT_SEGMENTS, SEGMENTS_MAX, SEGMENTS_MIN, Segments};
use feedtrack_solver::{FieldPath, SolverError};
use serde::{Deserialize, Serialize};

use super::pose::PoseJson;
use super::system::SystemJson;
use crate::error::ErrorDetail;

/// Which model of the cables a request is answered with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum CableModel {
    /// Each cable a chain of lumped masses (elastic, heavy, no compression): its own inertia
    /// and transverse motion included.
    #[default]
    Dynamic,
    /// Each cable keeps its static (catenary) shape while its end moves; its mass enters by
    /// Rayleigh's quasi-static estimate.
    QuasiStatic,
}

impl CableModel {
    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            CableModel::Dynamic => "dynamic",
            CableModel::QuasiStatic => "quasi_static",
        }
    }
}

/// Highest `max_frequency_hz` a segment criterion may ask for (above it the cables' axial
/// and bending physics the model leaves out matter more than the chain's dispersion).
pub const MAX_SEGMENT_FREQUENCY_HZ: f64 = 5.0;
/// Smallest `tolerance` of a segment criterion.
pub const MIN_SEGMENT_TOLERANCE: f64 = 1e-4;
/// Largest `tolerance` of a segment criterion.
pub const MAX_SEGMENT_TOLERANCE: f64 = 0.1;

/// How many segments each cable of the dynamic model gets: a whole number (the same for every
/// cable, 4 to 200), or a convergence criterion (the default: 0.5 Hz within 0.2 %).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(untagged)]
pub enum SegmentsJson {
    /// Segments per cable, 4 to 200.
    Fixed(usize),
    /// Segments from the dispersion of a lumped string.
    Converged(ConvergedSegmentsJson),
}

/// The segment criterion: each cable gets the segments that keep the discretisation's relative
/// frequency error below `tolerance` for every transverse wave up to `max_frequency_hz` (with
/// the slowest wave speed along the cable, `√(T_min/μ)`), between 4 and 200.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ConvergedSegmentsJson {
    /// Highest frequency of interest, Hz (default 0.5; at most 5).
    #[serde(default = "default_max_frequency_hz")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 5.0))]
    pub max_frequency_hz: f64,
    /// Largest relative frequency error there (default 0.002; from 1e-4 to 0.1).
    #[serde(default = "default_segment_tolerance")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1e-4, maximum = 0.1))]
    pub tolerance: f64,
}

fn default_max_frequency_hz() -> f64 {
    match DEFAULT_SEGMENTS {
        Segments::Converged {
            max_frequency_hz, ..
        } => max_frequency_hz,
        Segments::Fixed(_) => 0.5,
    }
}

fn default_segment_tolerance() -> f64 {
    match DEFAULT_SEGMENTS {
        Segments::Converged { tolerance, .. } => tolerance,
        Segments::Fixed(_) => 0.002,
    }
}

impl<'de> Deserialize<'de> for SegmentsJson {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::{Error, MapAccess, Visitor, value::MapAccessDeserializer};
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = SegmentsJson;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(
                    "a whole number of segments per cable, or {\"max_frequency_hz\", \
                     \"tolerance\"}",
                )
            }
            fn visit_u64<E: Error>(self, n: u64) -> Result<SegmentsJson, E> {
                Ok(SegmentsJson::Fixed(
                    usize::try_from(n).unwrap_or(usize::MAX),
                ))
            }
            fn visit_i64<E: Error>(self, n: i64) -> Result<SegmentsJson, E> {
                match u64::try_from(n) {
                    Ok(n) => self.visit_u64(n),
                    Err(_) => Err(E::custom(format!(
                        "expected a whole number of segments ≥ {SEGMENTS_MIN}, got {n}"
                    ))),
                }
            }
            fn visit_f64<E: Error>(self, x: f64) -> Result<SegmentsJson, E> {
                if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x <= 4_294_967_296.0 {
                    Ok(SegmentsJson::Fixed(x as usize))
                } else {
                    Err(E::custom(format!(
                        "expected a whole number of segments ≥ {SEGMENTS_MIN}, got {x}"
                    )))
                }
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<SegmentsJson, A::Error> {
                ConvergedSegmentsJson::deserialize(crate::parse::Strict(
                    MapAccessDeserializer::new(map),
                ))
                .map(SegmentsJson::Converged)
            }
        }
        d.deserialize_any(V)
    }
}

impl SegmentsJson {
    /// The solver's rule; errors name `segments` or its fields (under `at`).
    pub fn to_segments(self, at: &FieldPath) -> Result<Segments, SolverError> {
        match self {
            SegmentsJson::Fixed(n) => {
                if !(SEGMENTS_MIN..=SEGMENTS_MAX).contains(&n) {
                    return Err(SolverError::invalid(
                        at.clone(),
                        format!(
                            "segments per cable must be from {SEGMENTS_MIN} to {SEGMENTS_MAX}, \
                             got {n}"
                        ),
                    ));
                }
                Ok(Segments::Fixed(n))
            }
            SegmentsJson::Converged(c) => {
                let f = at.clone().key("max_frequency_hz");
                if !(c.max_frequency_hz > 0.0 && c.max_frequency_hz <= MAX_SEGMENT_FREQUENCY_HZ) {
                    return Err(SolverError::invalid(
                        f,
                        format!(
                            "must be > 0 and at most {MAX_SEGMENT_FREQUENCY_HZ} Hz, got {}",
                            c.max_frequency_hz
                        ),
                    ));
                }
                let e = at.clone().key("tolerance");
                if !(MIN_SEGMENT_TOLERANCE..=MAX_SEGMENT_TOLERANCE).contains(&c.tolerance) {
                    return Err(SolverError::invalid(
                        e,
                        format!(
                            "must be from {MIN_SEGMENT_TOLERANCE} to {MAX_SEGMENT_TOLERANCE}, got \
                             {}",
                            c.tolerance
                        ),
                    ));
                }
                Ok(Segments::Converged {
                    max_frequency_hz: c.max_frequency_hz,
                    tolerance: c.tolerance,
                })
            }
        }
    }
}

/// The dynamic model behind `POST /modes`' modes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct DynamicModelJson {
    /// Segments of each cable (in the order of the system's cables).
    pub segments: Vec<usize>,
    /// Degrees of freedom of the model (3 per cable node, and the cabin's 6).
    pub dof: usize,
    /// Eigenvalues below (just above) the highest mode reported, counted by the factorisation
    /// (Sturm): equal to the number of modes when none was missed.
    pub sturm_count: usize,
    /// Iterations of the subspace iteration.
    pub iterations: usize,
    /// Approximations of the model.
    pub approximations: Vec<String>,
}

/// `POST /simulate`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SimulateRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`); every cable elastic (`ea_n`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// Where the search for the starting equilibrium begins (default: the system's home pose).
    /// The run starts at rest in the equilibrium reached from it with the first commanded
    /// lengths (without `winches`: the pose's own equilibrium, its lengths then held).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pose: Option<PoseJson>,
    /// Simulated time, s.
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 3600.0))]
    pub duration_s: f64,
    /// Interval of the samples, s (the samples are at 0, `output_step_s`, … up to
    /// `duration_s`: at most 100 000 and the server's sample budget).
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 3600.0))]
    pub output_step_s: f64,
    /// The winches' commanded unstretched lengths (absent: the starting equilibrium's, held).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winches: Option<WinchesJson>,
    /// External force and moment on the cabin (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loads: Option<LoadsJson>,
    /// Damping (default: structural ratio 0.8, numerical ρ∞ 0.9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping: Option<DampingJson>,
    /// The cable model: `dynamic` (the lumped-mass model; the only one simulated so far).
    #[serde(default)]
    pub cable_model: CableModel,
    /// Segments per cable (default: the criterion 0.5 Hz within 0.2 %).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<SegmentsJson>,
    /// The step control (default: steps of at most 0.05 s, local errors 0.1 mm and 10 µrad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<StepJson>,
    /// Each sample carries every cable's node positions (`points_m`, JSON and NDJSON only).
    #[serde(default)]
    pub curves: bool,
    /// Each sample carries the commanded equilibrium (`commanded`): the catenary model's static
    /// equilibrium for the commanded lengths at that instant (the forward problem, warm from
    /// the previous sample; with a backstay the spans take in `(L_b/EA)(T − T₀)` as in the
    /// dynamic model). About 25 µs per sample. JSON and NDJSON only.
    #[serde(default)]
    pub commanded: bool,
}

/// Piecewise-linear winch commands: at `t_s[k]` cable `i` is commanded to
/// `unstretched_lengths_m[k][i]` (with a backstay: the span's unstretched length at the start's
/// anchor tension); held before the first instant and after the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct WinchesJson {
    /// Instants, s, strictly increasing, from 0.
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub t_s: Vec<f64>,
    /// One row per instant, one length per cable, m.
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub unstretched_lengths_m: Vec<Vec<f64>>,
}

/// A piecewise-linear external load on the cabin (world axes, about its centre of mass); held
/// before the first instant and after the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct LoadsJson {
    /// Instants, s, strictly increasing, from 0.
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub t_s: Vec<f64>,
    /// Force at each instant, N (default: none; each component within ±1e9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_n: Option<Vec<[f64; 3]>>,
    /// Moment at each instant, N·m (default: none; each component within ±1e9).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub moment_n_m: Option<Vec<[f64; 3]>>,
}

/// Damping of the model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DampingJson {
    /// Damping ratio of the segments' axial modes (structural; MoorDyn's `BA = −ζ`), 0 to 10
    /// (default 0.8; 0: none).
    #[serde(default = "default_damping_ratio")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 10.0))]
    pub structural_ratio: f64,
    /// Spectral radius of the integrator at infinite frequency, 0 to 1 (default 0.9; 1: no
    /// numerical damping).
    #[serde(default = "default_rho_inf")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub numerical_rho_inf: f64,
}

fn default_damping_ratio() -> f64 {
    feedtrack_solver::dynamics::build::DEFAULT_DAMPING_RATIO
}

fn default_rho_inf() -> f64 {
    feedtrack_solver::dynamics::simulate::SimulationSpec::new(1.0, 1.0).rho_inf
}

impl Default for DampingJson {
    fn default() -> Self {
        DampingJson {
            structural_ratio: default_damping_ratio(),
            numerical_rho_inf: default_rho_inf(),
        }
    }
}

/// The step control: every step's local error of the cabin's position and rotation (the
/// Zienkiewicz–Xie estimate) within the tolerances, no step longer than `max_step_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct StepJson {
    /// Longest step, s (default 0.05; at most 1).
    #[serde(default = "default_max_step_s")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1.0))]
    pub max_step_s: f64,
    /// Local position error per step, m (default 1e-4; from 1e-9 to 1).
    #[serde(default = "default_position_tolerance_m")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1e-9, maximum = 1.0))]
    pub position_tolerance_m: f64,
    /// Local rotation error per step, rad (default 1e-5; from 1e-9 to 1).
    #[serde(default = "default_rotation_tolerance_rad")]
    #[cfg_attr(feature = "openapi", schema(minimum = 1e-9, maximum = 1.0))]
    pub rotation_tolerance_rad: f64,
}

fn default_max_step_s() -> f64 {
    feedtrack_solver::dynamics::simulate::SimulationSpec::new(1.0, 1.0).max_step_s
}

fn default_position_tolerance_m() -> f64 {
    feedtrack_solver::dynamics::simulate::DEFAULT_TOLERANCE.position_m
}

fn default_rotation_tolerance_rad() -> f64 {
    feedtrack_solver::dynamics::simulate::DEFAULT_TOLERANCE.rotation_rad
}

impl Default for StepJson {
    fn default() -> Self {
        StepJson {
            max_step_s: default_max_step_s(),
            position_tolerance_m: default_position_tolerance_m(),
            rotation_tolerance_rad: default_rotation_tolerance_rad(),
        }
    }
}

/// The model a simulation ran (the first part of its answer).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulationModelJson {
    /// `dynamic`.
    pub cable_model: CableModel,
    /// Segments of each cable at the start.
    pub segments: Vec<usize>,
    /// Degrees of freedom (3 per cable node, and the cabin's 6).
    pub dof: usize,
    /// The time integration.
    pub integrator: String,
    /// Spectral radius of the integrator at infinite frequency.
    pub rho_inf: f64,
    /// Structural damping ratio of the segments.
    pub structural_damping_ratio: f64,
    /// Longest step, s.
    pub max_step_s: f64,
    /// Local error tolerances of the step control.
    pub tolerance: ToleranceJson,
    /// Approximations of the model.
    pub approximations: Vec<String>,
}

/// Local error tolerances per step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ToleranceJson {
    /// Position of the cabin, m.
    pub position_m: f64,
    /// Rotation of the cabin, rad.
    pub rotation_rad: f64,
}

/// What a simulation's answer says before its samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulationHeaderJson {
    /// The model, its segments and step control.
    pub model: SimulationModelJson,
    /// The starting equilibrium of the lumped model (within about a millimetre of the catenary
    /// model's), where the run starts at rest.
    pub start: PoseJson,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}

/// One cable in a simulation sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimCableJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// The span's unstretched length, m (with a backstay: including what the pulley fed).
    pub unstretched_length_m: f64,
    /// Tension at the cabin, N.
    pub tension_body_n: f64,
    /// Tension at the anchor, N.
    pub tension_anchor_n: f64,
    /// Node positions from the cabin to the anchor, m (with `curves: true`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_m: Option<Vec<[f64; 3]>>,
}

/// One sample of a simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimSampleJson {
    /// Time, s.
    pub t_s: f64,
    /// The cabin's pose (`position_m`, `orientation.quaternion_wxyz`).
    pub pose: PoseJson,
    /// Velocity of the centre of mass, m/s.
    pub velocity_m_s: [f64; 3],
    /// Angular velocity (world axes), rad/s.
    pub angular_velocity_rad_s: [f64; 3],
    /// Every cable.
    pub cables: Vec<SimCableJson>,
    /// The commanded equilibrium at this instant (with `commanded: true`; absent also when the
    /// commanded lengths hold no equilibrium near the previous one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub commanded: Option<PoseJson>,
}

/// After a simulation's samples: how the integration went and the extremes over the samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulationSummaryJson {
    /// Samples written.
    pub sample_count: usize,
    /// True when the run reached `duration_s` (false: see `error`).
    pub completed: bool,
    /// Accepted integration steps.
    pub steps: usize,
    /// Steps rejected by the error control or for want of convergence (retried shorter).
    pub rejected_steps: usize,
    /// Newton iterations over all accepted steps.
    pub newton_iterations: usize,
    /// Shortest accepted step, s.
    pub min_step_s: f64,
    /// Longest accepted step, s.
    pub max_step_s: f64,
    /// Largest local error estimate accepted, as a fraction of the tolerance (≤ 1).
    pub max_error: f64,
    /// Per cable, the smallest and largest tension at either end over the samples, N.
    pub tension_range_n: Vec<[f64; 2]>,
    /// Largest distance of the cabin's centre of mass from `start` over the samples, m.
    pub max_displacement_m: f64,
    /// What the samples broke, one line per cable and kind (a tension above the cable's
    /// limit, a segment below its minimum, a slack segment), each with its worst value and
    /// the first sample's time; empty when every sample kept every cable within its limits.
    /// The run's other checks (clearance, the cabin's tilt) are not made on simulations yet.
    pub warnings: Vec<String>,
}

/// The answer of `POST /simulate` as one JSON document (written as the run goes: the header's
/// fields, then `samples`, then `summary` and, when the run failed, `error`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SimulateAnswer {
    /// The model, the start, the assumptions.
    #[serde(flatten)]
    pub header: SimulationHeaderJson,
    /// One per output instant, from t = 0.
    pub samples: Vec<SimSampleJson>,
    /// After the samples.
    pub summary: SimulationSummaryJson,
    /// Why the run stopped before `duration_s` (the samples before it stand).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorDetail>,
}
