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
    /// Work of the method: iterations of the subspace iteration (`lumped_subspace`), or
    /// evaluations of the condensed dynamic stiffness `D(ω²)` (`dynamic_stiffness`).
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
    /// The cable model: `dynamic` (the lumped-mass model, the default) or `quasi_static` (the
    /// cabin on cables that keep their static catenary, with Rayleigh's cable mass: no
    /// `segments` or `damping`; inextensible cables allowed).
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
    /// Closed loop: the trajectory the cabin is to follow (any kind `POST /trajectory` takes;
    /// its `step_s` is not used: the controller samples it at `control.rate_hz`), instead of
    /// `winches`. The run starts in the trajectory's first pose, moving as it does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory: Option<super::trajectory::TrajectoryJson>,
    /// Closed loop: the controller and the winches' servos (default: feedback at 10 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<LoopControlJson>,
    /// Closed loop: wind and the pose measurement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbances: Option<DisturbancesJson>,
    /// Closed loop: the feed error budget (default 100 mm, the cable stage's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<BudgetJson>,
}

/// How the closed loop makes its winch commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ControlModeJson {
    /// The inverse problem with the trajectory's motion only (the paper's method).
    Feedforward,
    /// Feedforward plus corrections from the measured pose.
    #[default]
    Feedback,
}

/// The closed loop's controller (physics.md, "Tracking control"; `ControlJson` is the live
/// socket's message).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct LoopControlJson {
    /// `feedforward` or `feedback` (default).
    #[serde(default)]
    pub mode: ControlModeJson,
    /// Controller updates per second (default 10; at most 100).
    #[serde(default = "default_rate_hz")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 100.0))]
    pub rate_hz: f64,
    /// Feedback gains (default: proportional 1, damping ratio 0, integral ratio 0.1, tension
    /// gain 0.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gains: Option<GainsJson>,
    /// Every winch's servo (default: assumed 2 Hz, 0.5 m/s, 0.5 m/s², 0.1 mm).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winch: Option<WinchServoJson>,
    /// Largest correction of one cable's length, m (default 0.5; clamped past it, the integral
    /// held).
    #[serde(default = "default_max_correction_m")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 100.0))]
    pub max_correction_m: f64,
}

fn default_control() -> feedtrack_solver::dynamics::closed_loop::ControlSpec {
    feedtrack_solver::dynamics::closed_loop::ControlSpec::default()
}
fn default_rate_hz() -> f64 {
    default_control().rate_hz
}
fn default_max_correction_m() -> f64 {
    default_control().max_correction_m
}

/// Feedback gains per quasi-static mode of the cabin at the commanded pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct GainsJson {
    /// Fraction of the measured error corrected through the statics, 0 to 10 (default 1).
    #[serde(default = "default_kp")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 10.0))]
    pub proportional: f64,
    /// Damping ratio aimed at per mode through a derivative, 0 to 2 (default 0: on the
    /// fast-like preset every derivative gain tried destabilised the loop).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 2.0))]
    pub damping_ratio: f64,
    /// The integral's rate as a fraction of the mode's closed-loop frequency, 0 to 1 (default
    /// 0.1).
    #[serde(default = "default_ri")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub integral_ratio: f64,
    /// Tension feedback at each winch (pays out in proportion to its anchor tension's excess
    /// over the feedforward's, high-passed), 0 to 10 (default 0.2; 0: off; on the fast-like
    /// preset the loop is unstable past about 0.3 at 10 Hz).
    #[serde(default = "default_tg")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 10.0))]
    pub tension_gain: f64,
}
fn default_tg() -> f64 {
    default_control().gains.tension_gain
}
fn default_kp() -> f64 {
    default_control().gains.proportional
}
fn default_ri() -> f64 {
    default_control().gains.integral_ratio
}

/// One servo model for every winch (assumed numbers: FAST's are not published).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct WinchServoJson {
    /// Velocity-loop bandwidth, Hz (default 2; at most 50).
    #[serde(default = "default_bw")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 50.0))]
    pub bandwidth_hz: f64,
    /// Speed limit, m/s (default 0.5; at most 100).
    #[serde(default = "default_vmax")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 100.0))]
    pub max_speed_m_s: f64,
    /// Acceleration limit, m/s² (default 0.5; at most 1000).
    #[serde(default = "default_amax")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 1000.0))]
    pub max_acceleration_m_s2: f64,
    /// Encoder resolution, m (default 1e-4; 0 to 0.1).
    #[serde(default = "default_res")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 0.1))]
    pub encoder_resolution_m: f64,
}
fn default_bw() -> f64 {
    default_control().servo.bandwidth_hz
}
fn default_vmax() -> f64 {
    default_control().servo.max_speed_m_s
}
fn default_amax() -> f64 {
    default_control().servo.max_acceleration_m_s2
}
fn default_res() -> f64 {
    default_control().servo.encoder_resolution_m
}

/// What disturbs the loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct DisturbancesJson {
    /// Wind on the cabin (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindJson>,
    /// The pose measurement (default: 10 Hz, 2 mm, 0.1 s, seed 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measurement: Option<MeasurementJson>,
}

/// Wind: mean speed, direction and gusts from the Kaimal spectrum (assumed drag numbers).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct WindJson {
    /// Mean speed at the cabin, m/s (0 to 60).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 60.0))]
    pub mean_speed_m_s: f64,
    /// Where it comes from, compass degrees from north through east (default 0: from the
    /// north).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(minimum = -360.0, maximum = 360.0))]
    pub direction_deg: f64,
    /// Turbulence intensity σ_u/U (default 0.15; 0 to 1).
    #[serde(default = "default_ti")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1.0))]
    pub turbulence_intensity: f64,
    /// Seed of the gusts (default 0).
    #[serde(default)]
    pub seed: u64,
}
fn default_ti() -> f64 {
    0.15
}

/// The pose measurement (laser trackers / total stations).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct MeasurementJson {
    /// Measurements per second (default 10; at most 100).
    #[serde(default = "default_mrate")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 100.0))]
    pub rate_hz: f64,
    /// Noise of each position coordinate (standard deviation), mm (default 2; 0 to 1000).
    #[serde(default = "default_noise")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 1000.0))]
    pub noise_mm: f64,
    /// Delay to the controller, s (default 0.1; 0 to 10).
    #[serde(default = "default_latency")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0, maximum = 10.0))]
    pub latency_s: f64,
    /// Seed of the noise (default 0).
    #[serde(default)]
    pub seed: u64,
}
fn default_mrate() -> f64 {
    default_control().measurement.rate_hz
}
fn default_noise() -> f64 {
    default_control().measurement.noise_m * 1e3
}
fn default_latency() -> f64 {
    default_control().measurement.latency_s
}

/// The feed error budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct BudgetJson {
    /// Largest feed error, mm (default 100; 0.001 to 1e6; the verdict compares the run's
    /// largest).
    #[serde(default = "default_budget")]
    #[cfg_attr(feature = "openapi", schema(minimum = 0.001, maximum = 1e6))]
    pub feed_error_mm: f64,
}
fn default_budget() -> f64 {
    100.0
}

/// A closed-loop sample's control part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LoopSampleJson {
    /// The trajectory's pose at this instant.
    pub commanded_pose: PoseJson,
    /// Distance of the feed (the cabin's reference point) from its commanded position, mm.
    pub feed_error_mm: f64,
    /// Angle between the cabin's and the commanded attitude, deg.
    pub tilt_error_deg: f64,
    /// Per winch: commanded and reached length, speed, the feedback's correction.
    pub winches: Vec<LoopWinchJson>,
}

/// One winch in a closed-loop sample.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct LoopWinchJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// The controller's command (feedforward + correction), m (with a backstay: the span's
    /// length at the start's anchor tension).
    pub commanded_length_m: f64,
    /// The length the winch has reached, m (same convention).
    pub length_m: f64,
    /// Its speed, m/s.
    pub speed_m_s: f64,
    /// The feedback's part of the command, m.
    pub correction_m: f64,
}

/// RMS, largest and 95th percentile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ErrorStatsJson {
    /// Root mean square.
    pub rms: f64,
    /// Largest.
    pub max: f64,
    /// 95th percentile.
    pub p95: f64,
}

/// RMS and largest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TiltStatsJson {
    /// Root mean square.
    pub rms: f64,
    /// Largest.
    pub max: f64,
}

/// Whether the run kept the feed within its budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum BudgetVerdict {
    /// The largest feed error is within the budget.
    WithinBudget,
    /// It is not.
    OverBudget,
}

/// The tracking's totals over every controller update (not only the samples written).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TrackingSummaryJson {
    /// `feedforward` or `feedback`.
    pub mode: ControlModeJson,
    /// Controller updates counted.
    pub updates: usize,
    /// The feed's position error, mm.
    pub feed_error_mm: ErrorStatsJson,
    /// The attitude error, deg.
    pub tilt_error_deg: TiltStatsJson,
    /// Per winch, its largest |speed|, m/s.
    pub winch_peak_speed_m_s: Vec<f64>,
    /// Per winch, its largest |acceleration|, m/s².
    pub winch_peak_acceleration_m_s2: Vec<f64>,
    /// Per winch, time at its speed limit, s.
    pub at_speed_limit_s: Vec<f64>,
    /// Per winch, time at its acceleration limit, s.
    pub at_acceleration_limit_s: Vec<f64>,
    /// Updates at which the trajectory had no solution (the last command held).
    pub held_updates: usize,
    /// Updates at which a correction was clamped.
    pub clamped_updates: usize,
    /// The budget, mm.
    pub budget_mm: f64,
    /// The verdict on the largest feed error.
    pub verdict: BudgetVerdict,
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
    /// The cable model integrated: `dynamic` or `quasi_static`.
    pub cable_model: CableModel,
    /// Segments of each cable at the start (empty for `quasi_static`: no cable states).
    pub segments: Vec<usize>,
    /// Degrees of freedom (`dynamic`: 3 per cable node and the cabin's 6; `quasi_static`: the
    /// cabin's 6, or 3 for a point mass).
    pub dof: usize,
    /// The time integration.
    pub integrator: String,
    /// Spectral radius of the integrator at infinite frequency (`quasi_static`: 1, an explicit
    /// method without numerical damping).
    pub rho_inf: f64,
    /// Structural damping ratio of the segments (`quasi_static`: 0).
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
    /// Closed loop: the commanded pose, the feed's error and the winches.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<LoopSampleJson>,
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
    /// Closed loop: the tracking's totals and the verdict against the budget.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<TrackingSummaryJson>,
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
