//! Stored schedules (`/api/v1/schedules`), the live run's mode, and telemetry (measured cable
//! lengths beside the commanded pose, `/api/v1/telemetry`).

use serde::{Deserialize, Serialize};

#[cfg(feature = "openapi")]
use super::plan::PlanAnswer;
use super::plan::PlanRequest;

/// `POST /api/v1/schedules`: a plan to store (validated and reported as `POST /plan` does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct ScheduleRequest {
    /// Name for display (1–200 characters).
    #[cfg_attr(feature = "openapi", schema(min_length = 1, max_length = 200))]
    pub name: String,
    /// The plan, as `POST /api/v1/plan` takes it.
    pub plan: PlanRequest,
}

/// A stored schedule, without its report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScheduleSummaryJson {
    /// Its id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// When it was stored (RFC 3339 UTC).
    pub created_utc: String,
    /// The active schedule (at most one): the live run follows it unless a viewer asked for a
    /// replay (see `following`), and after a restart.
    pub active: bool,
    /// True while the live run follows it at this moment (`now` mode).
    #[serde(default)]
    pub following: bool,
    /// Start of its first item.
    pub start_utc: String,
    /// End of its last item.
    pub end_utc: String,
    /// In the answer of an activation: seconds until its first item starts, when it starts
    /// later (until then the cabin holds the first item's starting pose).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub starts_in_s: Option<f64>,
}

/// A stored schedule with the plan report made when it was stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScheduleJson {
    /// Its id, name, times and state (as in the list).
    #[serde(flatten)]
    pub schedule: ScheduleSummaryJson,
    /// The plan's report (as `POST /plan` answered it when the schedule was stored).
    #[cfg_attr(feature = "openapi", schema(value_type = PlanAnswer))]
    pub report: serde_json::Value,
}

/// `GET /api/v1/schedules`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScheduleListJson {
    /// Every stored schedule, newest first.
    pub schedules: Vec<ScheduleSummaryJson>,
}

/// How the live run's clock runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum LiveModeJson {
    /// Wall-clock UTC at ×1, following the active schedule.
    Now,
    /// A scenario on its own clock (speed, pause, seek; it loops).
    #[default]
    Replay,
}

/// What the cabin does at a `now` frame's instant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(rename_all = "snake_case")]
pub enum ItemActivityJson {
    /// Tracking a source.
    Track,
    /// Slewing to the next source.
    Slew,
    /// Holding its last pose (before, between or after the items).
    Idle,
}

/// Where a `now` frame falls in the active schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FrameScheduleJson {
    /// The schedule's id.
    pub id: i64,
    /// The item running (idle: the last one that ran), 0-based into the scenario's
    /// `schedule.items`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub item_index: Option<usize>,
    /// What the cabin does.
    pub item_kind: ItemActivityJson,
    /// The source tracked or slewed to (idle: the next one, else the last one).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source_name: Option<String>,
    /// Start of the next item.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub next_item_utc: Option<String>,
}

/// One item of the active schedule's timeline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TimelineItemJson {
    /// Track or slew.
    pub kind: ItemActivityJson,
    /// The source.
    pub source_name: String,
    /// Start.
    pub start_utc: String,
    /// End.
    pub end_utc: String,
    /// A track's source (ICRS), so that a viewer can say when it is within the zenith limit
    /// during the item and draw its pass; absent for a slew.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<super::SourceJson>,
}

/// The active schedule, as the `scenario` message carries it in `now` mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TimelineJson {
    /// The schedule's id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// Its items in time order.
    pub items: Vec<TimelineItemJson>,
}

/// A measurement: the winch encoders (and optionally load cells) at an instant.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(deny_unknown_fields)]
pub struct TelemetryRequest {
    /// Instant of the measurement: RFC 3339 in UTC, 1900–2099, at most 5 s ahead of the
    /// server's clock.
    #[cfg_attr(feature = "openapi", schema(format = DateTime))]
    pub utc: String,
    /// Every cable's unstretched length from its encoder, m (as many as the live preset has
    /// cables).
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
    pub unstretched_lengths_m: Vec<f64>,
    /// Measured tension per cable at the anchor (load cells), N (one per cable).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
    pub tensions_n: Option<Vec<f64>>,
}

/// A measurement solved: the measured pose and how far it is from the commanded one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct MeasuredJson {
    /// Instant of the measurement.
    pub utc: String,
    /// The pose the measured lengths hold (forward problem), m.
    pub position_m: [f64; 3],
    /// Its orientation `[w, x, y, z]`.
    pub quaternion_wxyz: [f64; 4],
    /// Distance from the pose commanded at `utc`, mm.
    pub deviation_mm: f64,
    /// Angle between the measured and commanded orientations, deg.
    pub tilt_deviation_deg: f64,
    /// Measured minus computed anchor tension per cable, N (with `tensions_n`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_residual_n: Option<Vec<f64>>,
    /// Seconds from `utc` to when this was sent.
    pub age_s: f64,
    /// The measured equilibrium's verdicts (physics.md, "Verdicts"): no limit broken. Absent
    /// only on records stored before verdicts were kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feasible: Option<bool>,
    /// Every verdict the measured equilibrium breaks (tension limits, clearance, stability).
    #[serde(default)]
    pub violations: Vec<super::solution::ViolationJson>,
    /// Stability of the measured equilibrium.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stability: Option<super::solution::StabilityJson>,
}

/// A stored measurement (`GET /api/v1/telemetry`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct TelemetryRecordJson {
    /// The measurement as sent.
    pub measurement: TelemetryRequest,
    /// Its solution.
    pub measured: MeasuredJson,
}
