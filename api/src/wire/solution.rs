//! Solutions on the wire: `POST /inverse`, `POST /forward` and the `full` trajectory samples.

use feedtrack_solver::solution::LimitKind;
use feedtrack_solver::{CableResult, Solution, Violation};
use serde::{Deserialize, Serialize};

use super::cable::Location;
use super::pose::{MotionJson, PoseJson};
use super::system::SystemJson;
use super::vec::a3;

/// What a solved pose or sample is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Solved, every limit kept.
    Ok,
    /// Solved, a configured limit broken.
    Limits,
    /// No equilibrium with every cable in tension.
    Infeasible,
    /// A track's source beyond the zenith limit (nothing extrapolated).
    NotObservable,
    /// No equilibrium found, or bad geometry.
    Error,
}

impl Status {
    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Limits => "limits",
            Status::Infeasible => "infeasible",
            Status::NotObservable => "not_observable",
            Status::Error => "error",
        }
    }

    /// The status of a solve.
    pub fn of(result: &Result<Solution, feedtrack_solver::SolverError>) -> Self {
        use feedtrack_solver::SolverError as E;
        match result {
            Ok(s) if s.feasible() => Status::Ok,
            Ok(_) => Status::Limits,
            Err(E::Infeasible { .. }) => Status::Infeasible,
            Err(E::NotObservable { .. }) => Status::NotObservable,
            Err(_) => Status::Error,
        }
    }
}

/// Which limit a violation breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// Tension below the minimum.
    Min,
    /// Tension above the maximum.
    Max,
}

/// One cable of a solution on the wire.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CableJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Horizontal tension, N — also the horizontal force on the anchor, toward the body.
    pub horizontal_tension_n: f64,
    /// Vertical force of the cable on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force of the cable on the anchor, down positive, N (`V + w L0`).
    #[serde(alias = "anchor_vertical_force_n")]
    pub vertical_force_anchor_n: f64,
    /// Azimuth of the cable's horizontal pull on the body (from the body toward the anchor),
    /// from +x counter-clockwise, deg (the paper's α).
    pub anchor_azimuth_deg: f64,
    /// Anchor position in the world, m.
    pub anchor_m: [f64; 3],
    /// Tension at the body end, N.
    pub tension_body_n: f64,
    /// Tension at the anchor end, N.
    pub tension_anchor_n: f64,
    /// Largest tension, N.
    pub tension_max_n: f64,
    /// Attachment point in the world, m.
    pub attachment_m: [f64; 3],
    /// Horizontal span, m.
    pub span_m: f64,
    /// Rise of the anchor above the attachment, m.
    pub rise_m: f64,
    /// Lowest point of the cable in the world, m.
    pub lowest_point_m: [f64; 3],
    /// Where the lowest point is.
    pub lowest_point_location: Location,
    /// Winch speed `dL0/dt`, m/s (trajectories only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_rate_m_s: Option<f64>,
    /// Curve points in the world, m (if asked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curve_m: Vec<[f64; 3]>,
}

impl CableJson {
    /// The wire form of one solved cable.
    pub fn from_result(c: &CableResult, curve_points: usize, rate: Option<f64>) -> Self {
        let (low, loc) = c.lowest_point_world();
        CableJson {
            cable: c.index + 1,
            unstretched_length_m: c.cable.unstretched_length_m,
            horizontal_tension_n: c.cable.horizontal_tension_n,
            vertical_force_body_n: c.cable.vertical_force_body_n,
            vertical_force_anchor_n: c.cable.vertical_force_anchor_n(),
            anchor_azimuth_deg: c.azimuth_deg(),
            anchor_m: a3(&c.anchor_m),
            tension_body_n: c.cable.tension_body_n(),
            tension_anchor_n: c.cable.tension_anchor_n(),
            tension_max_n: c.cable.tension_max_n(),
            attachment_m: a3(&c.attachment_world_m),
            span_m: c.cable.span_m,
            rise_m: c.cable.rise_m,
            lowest_point_m: a3(&low),
            lowest_point_location: loc.into(),
            length_rate_m_s: rate,
            curve_m: if curve_points >= 2 {
                c.curve_world(curve_points).iter().map(a3).collect()
            } else {
                vec![]
            },
        }
    }
}

/// A configured tension limit broken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ViolationJson {
    /// Cable number, from 1.
    pub cable: usize,
    /// Which limit.
    pub limit: Limit,
    /// The tension compared, N.
    pub tension_n: f64,
    /// The limit, N.
    pub limit_n: f64,
    /// By how much it is broken, N.
    pub by_n: f64,
}

impl From<&Violation> for ViolationJson {
    fn from(v: &Violation) -> Self {
        ViolationJson {
            cable: v.cable + 1,
            limit: match v.limit {
                LimitKind::Min => Limit::Min,
                LimitKind::Max => Limit::Max,
            },
            tension_n: v.tension_n,
            limit_n: v.limit_n,
            by_n: v.by_n(),
        }
    }
}

/// A solution on the wire (`POST /inverse`, `POST /forward`, each `full` trajectory sample).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolutionJson {
    /// The pose.
    pub pose: PoseJson,
    /// The motion used for the inertial load.
    pub motion: MotionJson,
    /// Every cable.
    pub cables: Vec<CableJson>,
    /// Force balance residual, N.
    pub residual_n: f64,
    /// Moment balance residual, N·m.
    pub moment_residual_n_m: f64,
    /// Largest cable closure residual, m.
    pub closure_residual_m: f64,
    /// Newton iterations.
    pub iterations: usize,
    /// True when no configured tension limit is broken.
    pub feasible: bool,
    /// Tension limits broken.
    pub violations: Vec<ViolationJson>,
}

impl SolutionJson {
    /// The wire form of a solution (with `curve_points` per cable if ≥ 2, and winch speeds).
    pub fn from_solution(s: &Solution, curve_points: usize, rates: Option<&[f64]>) -> Self {
        SolutionJson {
            pose: PoseJson::from_pose(&s.pose),
            motion: MotionJson::from_motion(&s.motion),
            cables: s
                .cables
                .iter()
                .map(|c| CableJson::from_result(c, curve_points, rates.map(|r| r[c.index])))
                .collect(),
            residual_n: s.residual_n,
            moment_residual_n_m: s.moment_residual_n_m,
            closure_residual_m: s.closure_residual_m,
            iterations: s.iterations,
            feasible: s.feasible(),
            violations: s.violations.iter().map(ViolationJson::from).collect(),
        }
    }
}

/// `POST /inverse`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct InverseRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// The pose.
    pub pose: PoseJson,
    /// Velocities and accelerations (default: static).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion: Option<MotionJson>,
    /// Curve points per cable to return (0 = none; at most 1000).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(maximum = 1000))]
    #[serde(deserialize_with = "super::count")]
    pub curve_points: usize,
}

/// `POST /forward`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ForwardRequest {
    /// Preset name (or give `system`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// Full system (or give `preset`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub system: Option<SystemJson>,
    /// Unstretched length of every cable, m (e.g. from the winch encoders).
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub unstretched_lengths_m: Vec<f64>,
    /// Start of the search (default: the system's home pose). The answer is the equilibrium
    /// connected to it; others may exist.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pose: Option<PoseJson>,
    /// Curve points per cable to return (0 = none; at most 1000).
    #[serde(default)]
    #[cfg_attr(feature = "openapi", schema(maximum = 1000))]
    #[serde(deserialize_with = "super::count")]
    pub curve_points: usize,
}

/// The answer of `POST /inverse` and `POST /forward`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolveAnswer {
    /// The solution.
    #[serde(flatten)]
    pub solution: SolutionJson,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}
