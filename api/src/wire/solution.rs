//! Solutions on the wire: `POST /inverse`, `POST /forward` and the `full` trajectory samples.

use feedtrack_solver::ViolationKind;
use feedtrack_solver::mechanics::stiffness::Stability;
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
    /// Solved, a verdict broken (a tension limit, clearance or stability).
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

/// What a violation breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ViolationKindJson {
    /// The smallest tension along the cable is below the minimum.
    MinTension,
    /// The largest tension is above the maximum.
    MaxTension,
    /// A cable or the cabin is closer than the clearance margin to the reflector or ground.
    Clearance,
    /// The equilibrium is unstable.
    Unstable,
}

impl From<ViolationKind> for ViolationKindJson {
    fn from(k: ViolationKind) -> Self {
        match k {
            ViolationKind::MinTension => Self::MinTension,
            ViolationKind::MaxTension => Self::MaxTension,
            ViolationKind::Clearance => Self::Clearance,
            ViolationKind::Unstable => Self::Unstable,
        }
    }
}

/// Which tension limit a violation breaks.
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
    /// Smallest tension along the cable, N: `H` when the lowest point is between the ends.
    pub tension_min_n: f64,
    /// Smallest gap between the cable's curve and the reflector or ground, m (systems with a
    /// reflector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_m: Option<f64>,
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
    /// Winch speed `dL0/dt`, m/s: exact, from the equilibrium's sensitivity to the motion
    /// (trajectories; `POST /inverse` with `motion`, the load held steady).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_rate_m_s: Option<f64>,
    /// Curve points in the world, m (if asked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub curve_m: Vec<[f64; 3]>,
}

impl CableJson {
    /// The wire form of one solved cable.
    pub fn from_result(
        c: &CableResult,
        curve_points: usize,
        rate: Option<f64>,
        clearance_m: Option<f64>,
    ) -> Self {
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
            tension_min_n: c.cable.tension_min_n(),
            clearance_m,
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

/// A verdict broken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ViolationJson {
    /// What is broken.
    pub kind: ViolationKindJson,
    /// Cable number, from 1; absent for the cabin (clearance) or the whole body (unstable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable: Option<usize>,
    /// In words.
    pub message: String,
    /// Tension limits: which one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<Limit>,
    /// Tension limits: the tension compared (the smallest along the cable for `min_tension`,
    /// the largest for `max_tension`), N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_n: Option<f64>,
    /// Tension limits: the limit, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit_n: Option<f64>,
    /// Tension limits: by how much it is broken, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_n: Option<f64>,
    /// Clearance: the gap above the surface, m (negative: inside it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gap_m: Option<f64>,
    /// Clearance: the margin asked for, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clearance_m: Option<f64>,
    /// Clearance: the closest point in the world, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_m: Option<[f64; 3]>,
    /// Unstable: the stiffness's smallest eigenvalue, N/m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_eigenvalue_n_per_m: Option<f64>,
}

impl From<&Violation> for ViolationJson {
    fn from(v: &Violation) -> Self {
        let mut j = ViolationJson {
            kind: v.kind.into(),
            cable: v.cable.map(|k| k + 1),
            message: String::new(),
            limit: None,
            tension_n: None,
            limit_n: None,
            by_n: None,
            gap_m: None,
            clearance_m: None,
            point_m: v.point_m.as_ref().map(a3),
            min_eigenvalue_n_per_m: None,
        };
        let who = match v.cable {
            Some(k) => format!("cable {}", k + 1),
            None => "the cabin".into(),
        };
        match v.kind {
            ViolationKind::MinTension | ViolationKind::MaxTension => {
                let min = v.kind == ViolationKind::MinTension;
                j.limit = Some(if min { Limit::Min } else { Limit::Max });
                j.tension_n = Some(v.value);
                j.limit_n = Some(v.limit);
                j.by_n = Some(v.by());
                j.message = format!(
                    "{who}: {} tension {:.0} N is {} the {:.0} N limit",
                    if min { "smallest" } else { "largest" },
                    v.value,
                    if min { "below" } else { "above" },
                    v.limit
                );
            }
            ViolationKind::Clearance => {
                j.gap_m = Some(v.value);
                j.clearance_m = Some(v.limit);
                j.message = if v.value < 0.0 {
                    format!(
                        "{who} is {:.2} m inside the reflector or ground (margin {} m)",
                        -v.value, v.limit
                    )
                } else {
                    format!(
                        "{who} is only {:.2} m above the reflector or ground (margin {} m)",
                        v.value, v.limit
                    )
                };
            }
            ViolationKind::Unstable => {
                j.min_eigenvalue_n_per_m = Some(v.value);
                j.message = format!(
                    "the equilibrium is unstable: the stiffness has a negative eigenvalue \
                     ({:.3e} N/m); a small push moves the body away",
                    v.value
                );
            }
        }
        j
    }
}

/// Stability of an equilibrium on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct StabilityJson {
    /// True when the tangent stiffness (lengths held) is positive definite.
    pub stable: bool,
    /// Its smallest eigenvalue, rotations expressed as displacements at `length_scale_m`, N/m.
    pub min_eigenvalue: f64,
    /// The length that scales rotations: the largest attachment radius (≥ 1 m), m.
    pub length_scale_m: f64,
}

impl From<&Stability> for StabilityJson {
    fn from(s: &Stability) -> Self {
        StabilityJson {
            stable: s.stable,
            min_eigenvalue: s.min_eigenvalue_n_per_m,
            length_scale_m: s.length_scale_m,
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
    /// True when no verdict is broken: tension limits (along the whole cable), clearance,
    /// stability.
    pub feasible: bool,
    /// Verdicts broken.
    pub violations: Vec<ViolationJson>,
    /// Stability from the tangent stiffness.
    pub stability: StabilityJson,
    /// Gap between the cabin (a sphere of its largest attachment radius) and the reflector or
    /// ground, m (systems with a reflector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body_clearance_m: Option<f64>,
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
                .map(|c| {
                    CableJson::from_result(
                        c,
                        curve_points,
                        rates.map(|r| r[c.index]),
                        cable_clearance(s, c.index),
                    )
                })
                .collect(),
            residual_n: s.residual_n,
            moment_residual_n_m: s.moment_residual_n_m,
            closure_residual_m: s.closure_residual_m,
            iterations: s.iterations,
            feasible: s.feasible(),
            violations: s
                .verdicts
                .violations
                .iter()
                .map(ViolationJson::from)
                .collect(),
            stability: (&s.stability()).into(),
            body_clearance_m: s
                .verdicts
                .clearances
                .iter()
                .find(|c| c.cable.is_none())
                .map(|c| c.gap_m),
        }
    }
}

/// The clearance of cable `k`, if computed.
pub fn cable_clearance(s: &Solution, k: usize) -> Option<f64> {
    s.verdicts
        .clearances
        .iter()
        .find(|c| c.cable == Some(k))
        .map(|c| c.gap_m)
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
    /// `taut` (default): the equilibrium of least total unstretched length the cold search
    /// finds. `all`: every all-tension equilibrium it finds, taut first, in `solutions` (the
    /// top level repeats the first).
    #[serde(default)]
    pub solutions: Solutions,
}

/// Which equilibria `POST /inverse` returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Solutions {
    /// The taut one: least total unstretched length.
    #[default]
    Taut,
    /// Every one the search finds, taut first.
    All,
}

/// How an answer's equilibria were searched (physics.md, "The inverse search", "The forward
/// search").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SearchJson {
    /// The method, in words (for the inverse, which start found the answer).
    pub method: String,
    /// Starts tried.
    pub starts: usize,
    /// Distinct equilibria found.
    pub equilibria_found: usize,
    /// Newton iterations spent.
    pub iterations: usize,
    /// The most the search may spend.
    pub iteration_budget: usize,
    /// True when the search stopped at its budget before its last start: other equilibria may
    /// exist.
    pub budget_exhausted: bool,
}

impl From<&feedtrack_solver::mechanics::inverse::SearchReport> for SearchJson {
    fn from(r: &feedtrack_solver::mechanics::inverse::SearchReport) -> Self {
        use feedtrack_solver::mechanics::inverse::SearchKind;
        Self {
            method: match r.kind {
                SearchKind::Warm => r.found_by.clone(),
                SearchKind::Full => format!(
                    "the cold search (straight-chord estimate, slack branch, continuation in \
                     the cables' weight from the massless solution, every subset of cables \
                     started slack, continuation from the home pose); the answer is the least \
                     total unstretched length found; it came from {}",
                    r.found_by
                ),
            },
            starts: r.starts,
            equilibria_found: r.distinct,
            iterations: r.iterations,
            iteration_budget: r.iteration_budget,
            budget_exhausted: r.budget_exhausted,
        }
    }
}

impl From<&feedtrack_solver::SearchReport> for SearchJson {
    fn from(r: &feedtrack_solver::SearchReport) -> Self {
        Self {
            method: format!(
                "{} starts around the equilibrium reached from home (yaw every 10°, level and \
                 tilted), each by Newton and then by deflated Newton (Farrell: the equilibria \
                 already found repelled, up to {} more per start); {} reached directly, {} by \
                 deflation",
                r.starts, r.budget.deflations_per_start, r.connected, r.deflations
            ),
            starts: r.starts_tried,
            equilibria_found: r.connected + r.deflations,
            iterations: r.iterations,
            iteration_budget: r.budget.max_iterations,
            budget_exhausted: r.exhausted,
        }
    }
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
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
    pub unstretched_lengths_m: Vec<f64>,
    /// `nearest` (default): the equilibrium connected to the start. `all`: every distinct
    /// equilibrium a bounded search finds (starts around the home pose and deflation; `search`
    /// says what it did), stable ones first, in `equilibria`; the answer's top level is the
    /// first of them.
    #[serde(default)]
    pub equilibria: Equilibria,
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

/// Which equilibria `POST /forward` returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum Equilibria {
    /// The one connected to the start pose.
    #[default]
    Nearest,
    /// Every distinct one from a multi-start search.
    All,
}

/// The answer of `POST /inverse` and `POST /forward`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SolveAnswer {
    /// The solution.
    #[serde(flatten)]
    pub solution: SolutionJson,
    /// `POST /forward` with `equilibria: "all"`: every distinct equilibrium found, stable
    /// ones first (the top level repeats the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub equilibria: Option<Vec<SolutionJson>>,
    /// `POST /inverse` with `solutions: "all"`: every all-tension equilibrium found, taut
    /// first (the top level repeats the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solutions: Option<Vec<SolutionJson>>,
    /// How the answer was searched: `POST /inverse` always, `POST /forward` with
    /// `equilibria: "all"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search: Option<SearchJson>,
    /// Assumed (unpublished) numbers in the system used.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub assumptions: Vec<String>,
}
