//! Observation plans on the wire (`POST /plan`).

use feedtrack_solver::ops::plan::{ItemKind, WarningKind};
use serde::{Deserialize, Serialize};

use super::sample::SampleJson;
use super::trajectory::SourceJson;

/// What a plan item is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ItemKindJson {
    /// Tracking a source.
    Observation,
    /// Moving between two observations.
    Slew,
}

impl From<ItemKind> for ItemKindJson {
    fn from(k: ItemKind) -> Self {
        match k {
            ItemKind::Observation => ItemKindJson::Observation,
            ItemKind::Slew => ItemKindJson::Slew,
        }
    }
}

/// What a plan warning is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum WarningKindJson {
    /// The source is beyond the zenith limit.
    NotObservable,
    /// A cable's tension is below its minimum.
    TensionMin,
    /// A cable's tension is above its maximum.
    TensionMax,
    /// A winch would have to run faster than allowed.
    WinchSpeed,
    /// No equilibrium with every cable in tension.
    Infeasible,
    /// The slew does not fit in the gap between the observations.
    NoTime,
    /// A cable or the cabin too close to the reflector or the ground.
    Clearance,
    /// The equilibrium is not stable.
    Unstable,
    /// The closed loop's predicted feed error exceeds its budget (`simulate`).
    TrackingBudget,
}

impl From<WarningKind> for WarningKindJson {
    fn from(k: WarningKind) -> Self {
        match k {
            WarningKind::NotObservable => WarningKindJson::NotObservable,
            WarningKind::TensionMin => WarningKindJson::TensionMin,
            WarningKind::TensionMax => WarningKindJson::TensionMax,
            WarningKind::WinchSpeed => WarningKindJson::WinchSpeed,
            WarningKind::Infeasible => WarningKindJson::Infeasible,
            WarningKind::NoTime => WarningKindJson::NoTime,
            WarningKind::Clearance => WarningKindJson::Clearance,
            WarningKind::Unstable => WarningKindJson::Unstable,
        }
    }
}

impl WarningKindJson {
    /// The name on the wire.
    pub fn as_str(self) -> &'static str {
        match self {
            WarningKindJson::NotObservable => "not_observable",
            WarningKindJson::TensionMin => "tension_min",
            WarningKindJson::TensionMax => "tension_max",
            WarningKindJson::WinchSpeed => "winch_speed",
            WarningKindJson::Infeasible => "infeasible",
            WarningKindJson::NoTime => "no_time",
            WarningKindJson::Clearance => "clearance",
            WarningKindJson::Unstable => "unstable",
            WarningKindJson::TrackingBudget => "tracking_budget",
        }
    }
}

/// One observation of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ObservationJson {
    /// The source.
    pub source: SourceJson,
    /// Start: RFC 3339 in UTC, 1900–2099 (`2026-12-12T22:00:00Z`).
    #[cfg_attr(feature = "openapi", schema(format = DateTime))]
    pub start_utc: String,
    /// Duration, s (more than 0 in a stored schedule).
    #[cfg_attr(feature = "openapi", schema(minimum = 0.0))]
    pub duration_s: f64,
}

/// Limits of the slews between observations. **Assumed defaults** (FAST's slew figures are not
/// published in what we found).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct SlewJson {
    /// Largest cabin speed, m/s (default 0.4, assumed).
    #[serde(default = "default_slew_speed")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub max_speed_m_s: f64,
    /// Largest cabin acceleration, m/s² (default 0.01, assumed).
    #[serde(default = "default_slew_acc")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub max_acceleration_m_s2: f64,
}

pub(crate) fn default_slew_speed() -> f64 {
    0.4
}
fn default_slew_acc() -> f64 {
    0.01
}

impl Default for SlewJson {
    fn default() -> Self {
        Self {
            max_speed_m_s: default_slew_speed(),
            max_acceleration_m_s2: default_slew_acc(),
        }
    }
}

/// `POST /plan`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    /// Preset with a site and a reflector (`fast-like`).
    pub preset: String,
    /// The observations, in time order.
    #[cfg_attr(feature = "openapi", schema(min_items = 1))]
    pub observations: Vec<ObservationJson>,
    /// Sampling step of tracks and slews, s (default 10).
    #[serde(default = "default_plan_step")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub step_s: f64,
    /// Slew limits.
    #[serde(default)]
    pub slew: SlewJson,
    /// Largest allowed winch speed `|dL0/dt|`, m/s (default 0.5, assumed).
    #[serde(default = "default_winch")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0))]
    pub max_winch_speed_m_s: f64,
    /// Include every sample of every track and slew (compact form).
    #[serde(default)]
    pub include_samples: bool,
    /// Predict each observation's tracking error: its first `duration_s` run in closed loop
    /// (as `POST /simulate` with the observation's track), each observation then carrying
    /// `tracking`, and a `tracking_budget` warning when the feed leaves the budget.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub simulate: Option<PlanSimulateJson>,
}

/// A plan's closed-loop prediction: what `POST /simulate` takes besides the trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanSimulateJson {
    /// Seconds of each observation simulated from its start (default 600; an observation
    /// shorter than this is simulated whole). All observations together: at most
    /// `3600 × 10 / control.rate_hz` s.
    #[serde(default = "default_plan_simulated_s")]
    #[cfg_attr(feature = "openapi", schema(exclusive_minimum = 0.0, maximum = 3600.0))]
    pub duration_s: f64,
    /// The plant: `dynamic` (default) or `quasi_static`, as `POST /simulate`'s.
    #[serde(default)]
    pub cable_model: super::simulate::CableModel,
    /// The controller and the winches' servos (default: feedback at 10 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control: Option<super::simulate::LoopControlJson>,
    /// Wind and the pose measurement (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbances: Option<super::simulate::DisturbancesJson>,
    /// The feed error budget (default 100 mm, the cable stage's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget: Option<super::simulate::BudgetJson>,
}

/// The default simulated seconds of each observation of a plan.
pub fn default_plan_simulated_s() -> f64 {
    600.0
}

/// An observation's predicted tracking (`simulate`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanTrackingJson {
    /// Seconds simulated from the observation's start (0 when the loop could not start;
    /// where a failed run stopped).
    pub simulated_s: f64,
    /// The closed loop's totals (`null` when it could not run: see `unsimulated_reason`).
    pub summary: Option<super::simulate::TrackingSummaryJson>,
    /// Why there is no summary (no equilibrium at the track's start, the run failed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unsimulated_reason: Option<String>,
}

fn default_plan_step() -> f64 {
    10.0
}
/// The default largest winch speed of a plan, m/s (an assumption: FAST's is not published).
pub fn default_winch() -> f64 {
    0.5
}

/// A limit broken in a plan item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanWarning {
    /// What is broken.
    pub kind: WarningKindJson,
    /// First time it happens, s from the item's start.
    pub t_s: f64,
    /// The same as UTC.
    pub utc: String,
    /// Cable (from 1), when one is to blame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cable: Option<usize>,
    /// In words.
    pub message: String,
}

/// Per-cable summary of a plan item.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanCable {
    /// Cable (from 1).
    pub cable: usize,
    /// Smallest tension along the cable over the item (`H` where the sag dips between the
    /// ends), N; `null` when no sample of the item was solved (see the item's
    /// `unsolved_reason`).
    pub tension_min_n: Option<f64>,
    /// Largest tension, N; `null` when nothing was solved.
    pub tension_max_n: Option<f64>,
    /// Its configured limits, N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_limits_n: Option<[f64; 2]>,
    /// Largest `|dL0/dt|`, m/s; `null` when no sample had a winch speed.
    pub max_length_rate_m_s: Option<f64>,
}

/// One observation or slew of a plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanItem {
    /// Observation or slew.
    pub kind: ItemKindJson,
    /// Observation index (from 0); for a slew, the observation it leads to.
    pub index: usize,
    /// Source name (or "RA … Dec …").
    pub name: String,
    /// Start, UTC.
    pub start_utc: String,
    /// Duration, s.
    pub duration_s: f64,
    /// Samples computed.
    pub sample_count: usize,
    /// Samples with an equilibrium (the per-cable figures come from these).
    pub solved_sample_count: usize,
    /// Why the per-cable figures are `null`: no sample of the item was solved.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unsolved_reason: Option<String>,
    /// Time with the source beyond the zenith limit, s (each interval between samples counted
    /// whole when both ends are beyond it, half when one is: an item wholly beyond reports its
    /// duration).
    pub time_above_zenith_limit_s: f64,
    /// Per cable.
    pub cables: Vec<PlanCable>,
    /// Largest winch speed of any cable, m/s; `null` when no sample had one.
    pub max_winch_speed_m_s: Option<f64>,
    /// Limits broken, each at its first time.
    pub warnings: Vec<PlanWarning>,
    /// The predicted tracking of an observation (with the request's `simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<PlanTrackingJson>,
    /// No warning.
    pub ok: bool,
    /// The samples (with `include_samples`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub samples: Vec<SampleJson>,
}

/// The answer of `POST /plan`.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct PlanAnswer {
    /// Observations and slews, in time order.
    pub items: Vec<PlanItem>,
    /// Items with warnings.
    pub items_with_warnings: usize,
    /// The slew limits used.
    pub slew: SlewJson,
    /// The winch speed limit used, m/s.
    pub max_winch_speed_m_s: f64,
    /// The Earth orientation used at the first observation's start (the IERS table's,
    /// interpolated at every sample).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub earth_orientation: Option<super::sample::EarthOrientationJson>,
    /// Assumed numbers (system, slew and winch defaults).
    pub assumptions: Vec<String>,
}
