//! The live stream's messages (`GET /api/v1/live`, WebSocket), documented in `docs/live.md`.

use serde::{Deserialize, Serialize};

use super::schedule::{FrameScheduleJson, LiveModeJson, MeasuredJson, TimelineJson};
use super::sky::SkyJson;
use super::solution::Status;
use super::system::SystemJson;
use super::trajectory::TrajectoryJson;
use crate::error::{ErrorDetail, WindowJson};

/// One cable in a live frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FrameCableJson {
    /// Unstretched length, m.
    pub unstretched_length_m: f64,
    /// Winch speed since the previous frame, m/s.
    pub length_rate_m_s: f64,
    /// Horizontal tension (= horizontal force on the anchor), N.
    pub horizontal_tension_n: f64,
    /// Vertical force on the body, up positive, N.
    pub vertical_force_body_n: f64,
    /// Vertical force on the anchor, down positive, N.
    #[serde(alias = "anchor_vertical_force_n")]
    pub vertical_force_anchor_n: f64,
    /// Azimuth of the horizontal force, from +x counter-clockwise, deg.
    pub anchor_azimuth_deg: f64,
    /// Tension at the body end, N.
    pub tension_body_n: f64,
    /// Tension at the anchor end, N.
    pub tension_anchor_n: f64,
    /// Attachment point in the world, m (the anchor is in the `hello` message's system).
    pub attachment_m: [f64; 3],
    /// False when this cable breaks a configured tension limit.
    pub within_limits: bool,
}

/// A live frame: the scenario's state at scenario time `t_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct FrameJson {
    /// `now` (wall-clock UTC, the active schedule) or `replay` (a scenario on its own clock).
    #[serde(default)]
    pub mode: LiveModeJson,
    /// Frame counter of the run (increases by one per computed frame; a client that skips
    /// frames sees gaps).
    pub seq: u64,
    /// Scenario this frame belongs to (changes when a client sets a new scenario).
    pub scenario_id: u64,
    /// Scenario time, s.
    pub t_s: f64,
    /// UTC time the frame was computed, ms since the Unix epoch (for lag measurements).
    pub wall_ms: f64,
    /// Clock speed factor.
    pub speed: f64,
    /// True while the clock is paused.
    pub paused: bool,
    /// What this frame is.
    pub status: Status,
    /// Why there is no solution (when `status` is `infeasible` or `error`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Body position, m.
    pub position_m: [f64; 3],
    /// Body orientation `[w, x, y, z]`.
    pub quaternion_wxyz: [f64; 4],
    /// Every cable (empty when there is no solution).
    pub cables: Vec<FrameCableJson>,
    /// The instant the frame shows (RFC 3339 UTC): the wall clock in `now` mode, a track's
    /// scenario time in `replay` (absent for trajectories without a date).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub utc: Option<String>,
    /// For a track: where the source is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sky: Option<SkyJson>,
    /// In `now` mode: where the instant falls in the active schedule.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<Box<FrameScheduleJson>>,
    /// The latest measurement (telemetry), with its age at this frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<Box<MeasuredJson>>,
}

/// What a live client is told when it connects and whenever the scenario changes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScenarioJson {
    /// Scenario id (as in frames).
    pub scenario_id: u64,
    /// Preset name.
    pub preset: String,
    /// The system (anchors, attachments, reflector…), for drawing.
    pub system: SystemJson,
    /// The trajectory being run (it loops).
    pub trajectory: TrajectoryJson,
    /// Its duration, s.
    pub duration_s: f64,
    /// Assumed numbers of the system.
    pub assumptions: Vec<String>,
    /// `now` or `replay` (as in frames).
    #[serde(default)]
    pub mode: LiveModeJson,
    /// In `now` mode: the active schedule's items, for a timeline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub schedule: Option<TimelineJson>,
    /// For a track: the source, its pass over the site and its observable windows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<ScenarioSourceJson>,
    /// What was changed from the request, in words (e.g. a track ended where its source
    /// passes the zenith limit).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notices: Vec<String>,
    /// What the viewer draws of the scenario besides its system (the planned path, the
    /// tension range over it, the focal cap's map), computed once where the scenario is built
    /// so that no client solves for it. Absent from a producer that does not compute it: the
    /// viewer then draws no path and an uncoloured cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scene: Option<SceneJson>,
}

/// The static scene's data: the planned path, the tension range over the planned motion and
/// the focal cap's workspace map. Bounded: at most [`crate::ops::SCENE_PATH_POINTS`] path
/// points and [`crate::ops::MAX_CAP_POINTS`] cap points, at most
/// [`crate::ops::MAX_SCENE_BYTES`] of JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct SceneJson {
    /// The planned path: the body's position at up to 200 instants spread over the trajectory
    /// (48 for a track), m, rounded to 1 mm.
    #[cfg_attr(feature = "openapi", schema(max_items = 200))]
    pub path_m: Vec<[f64; 3]>,
    /// Scenario time of each path point, s, rounded to 1 ms (as many as `path_m`).
    #[cfg_attr(feature = "openapi", schema(max_items = 200))]
    pub path_t_s: Vec<f64>,
    /// `[lowest, highest]` cable tension over the path's poses that could be solved (either
    /// end, and the largest along each cable), N; absent when none could.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tension_range_n: Option<[f64; 2]>,
    /// The focal cap's workspace map (systems with a reflector).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cap: Option<CapMapJson>,
}

/// The workspace map of the focal cap on a coarse grid (as `GET /presets/{name}/workspace`
/// with `azimuth_step_deg` 15 and `zenith_step_deg` 5), as parallel lists: point
/// `i * zenith_count + j` is azimuth `i * azimuth_step_deg`, zenith angle `j *
/// zenith_step_deg`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct CapMapJson {
    /// Azimuth step, deg (from north through east).
    pub azimuth_step_deg: f64,
    /// Zenith-angle step, deg.
    pub zenith_step_deg: f64,
    /// Azimuths in the grid.
    pub azimuth_count: usize,
    /// Zenith angles per azimuth (0 up to the reflector's limit).
    pub zenith_count: usize,
    /// Each point: an equilibrium with no verdict broken.
    #[cfg_attr(feature = "openapi", schema(max_items = 456))]
    pub feasible: Vec<bool>,
    /// Each point's tension margin (as the workspace map's `margin_n`), N, rounded to 1 N;
    /// null without a solution.
    #[cfg_attr(feature = "openapi", schema(max_items = 456))]
    pub margin_n: Vec<Option<f64>>,
    /// The colour range of the margins `[0, largest margin (at least 1)]`, N.
    pub margin_range_n: [f64; 2],
}

/// The source a live track follows: its name, where it stands over the next hours and when it
/// is within the zenith limit (for the viewer's header and sky panel).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ScenarioSourceJson {
    /// Catalogue name, or "RA … Dec …".
    pub name: String,
    /// Right ascension (ICRS), deg.
    pub ra_deg: f64,
    /// Declination (ICRS), deg.
    pub dec_deg: f64,
    /// The reflector's zenith limit, deg.
    pub zenith_limit_deg: f64,
    /// Instant of the pass's first point (the track's start), RFC 3339 UTC.
    pub from_utc: String,
    /// Time between the pass's points, s.
    pub step_s: f64,
    /// `[azimuth_deg, elevation_deg]` every `step_s` from `from_utc` (null where the Earth
    /// models refuse the date).
    pub pass: Vec<Option<[f64; 2]>>,
    /// The windows (within the pass) in which the zenith angle is within the limit.
    pub windows: Vec<WindowJson>,
}

/// A control message from a live client, by `op`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControlJson {
    /// Stop the clock (all clients).
    Pause {
        /// Bearer token, when the server requires one for changes.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Restart the clock.
    Resume {
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Set the clock's speed factor (0.001 ≤ factor ≤ 100 000).
    Speed {
        /// Scenario seconds per wall-clock second.
        #[cfg_attr(feature = "openapi", schema(minimum = 0.001, maximum = 100000.0))]
        factor: f64,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Jump to scenario time `t_s` (within the trajectory's duration).
    Seek {
        /// Scenario time, s.
        t_s: f64,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Set this client's frame rate (default 30 Hz, at most 60).
    Subscribe {
        /// Frames per second (0.1 to 60).
        #[cfg_attr(feature = "openapi", schema(minimum = 0.1, maximum = 60.0))]
        rate_hz: f64,
    },
    /// Follow the active schedule at the wall clock (`now` mode; needs an active schedule).
    Now {
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Leave `now` mode: replay the last scenario on its own clock.
    Replay {
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// A measurement (as `POST /api/v1/telemetry` takes it); answered with `measured`.
    Telemetry {
        /// Instant of the measurement: RFC 3339 in UTC, 1900–2099, at most 5 s ahead of the
        /// server's clock.
        #[cfg_attr(feature = "openapi", schema(format = DateTime))]
        utc: String,
        /// Every cable's unstretched length from its encoder, m.
        #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
        unstretched_lengths_m: Vec<f64>,
        /// Measured anchor tension per cable, N.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[cfg_attr(feature = "openapi", schema(min_items = 1, max_items = 1000))]
        tensions_n: Option<Vec<f64>>,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Back to the server's startup run (its configured scenario, or the catalogue source best
    /// placed now).
    Startup {
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
    /// Run another preset and trajectory (all clients see it).
    Scenario {
        /// Preset name.
        preset: String,
        /// Trajectory (default: the preset's own).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        #[serde(deserialize_with = "crate::parse::object")]
        trajectory: Option<TrajectoryJson>,
        /// Bearer token.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        token: Option<String>,
    },
}

impl ControlJson {
    /// The op's name.
    pub fn op(&self) -> &'static str {
        match self {
            ControlJson::Pause { .. } => "pause",
            ControlJson::Resume { .. } => "resume",
            ControlJson::Speed { .. } => "speed",
            ControlJson::Seek { .. } => "seek",
            ControlJson::Subscribe { .. } => "subscribe",
            ControlJson::Scenario { .. } => "scenario",
            ControlJson::Now { .. } => "now",
            ControlJson::Replay { .. } => "replay",
            ControlJson::Telemetry { .. } => "telemetry",
            ControlJson::Startup { .. } => "startup",
        }
    }
    /// The token sent with the message, if any.
    pub fn token(&self) -> Option<&str> {
        match self {
            ControlJson::Pause { token }
            | ControlJson::Resume { token }
            | ControlJson::Speed { token, .. }
            | ControlJson::Seek { token, .. }
            | ControlJson::Scenario { token, .. }
            | ControlJson::Now { token }
            | ControlJson::Replay { token }
            | ControlJson::Startup { token }
            | ControlJson::Telemetry { token, .. } => token.as_deref(),
            ControlJson::Subscribe { .. } => None,
        }
    }
}

/// The live clock's state, as acknowledgements report it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
pub struct ClockJson {
    /// Scenario time, s.
    pub t_s: f64,
    /// Speed factor.
    pub speed: f64,
    /// Paused?
    pub paused: bool,
    /// Current scenario.
    pub scenario_id: u64,
    /// This client's frame rate, Hz.
    pub rate_hz: f64,
    /// `now` or `replay`.
    #[serde(default)]
    pub mode: LiveModeJson,
}

/// A message from the server on the live stream, by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "openapi", derive(utoipa::ToSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ServerMessage {
    /// The scenario: sent first, and again whenever it changes.
    Scenario(Box<ScenarioJson>),
    /// A frame.
    Frame(FrameJson),
    /// A control message was applied.
    Ack {
        /// Its op.
        op: String,
        /// The clock after it.
        clock: ClockJson,
    },
    /// A measurement sent on the socket, solved.
    Measured {
        /// The measured pose and its deviation.
        measured: MeasuredJson,
    },
    /// A control message was refused.
    Error {
        /// The op, when it could be read.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        op: Option<String>,
        /// Why.
        error: ErrorDetail,
    },
}
