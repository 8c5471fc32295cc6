//! Server settings: command-line flags over a TOML file over defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use feedtrack_api::wire::TrajectoryJson;
use serde::Deserialize;

use super::transport::Limits;

/// The `--config FILE` format (every key optional).
///
/// ```toml
/// bind = "127.0.0.1:8080"
/// static_dir = "static"
/// token = "secret"                 # or FEEDTRACK_TOKEN; needed to change the live run off loopback
/// cors_origins = ["https://ops.example.org"]   # CORS and the live socket's Origin allow-list
/// allowed_hosts = ["telescope.lan", "ops.example.org:443"]  # Host names besides the bind address
/// body_limit_bytes = 1048576
/// max_connections = 4096
/// max_connections_per_ip = 256     # of max_connections, for one client address
/// header_read_timeout_s = 10
/// idle_timeout_s = 60
/// shutdown_deadline_s = 10
/// max_streams = 16                 # trajectory answers being written at once
/// max_solves = 8                   # blocking solves (forward, plan, workspace) at once
/// control_messages_per_s = 20      # per live connection
/// max_samples = 1000000            # samples one request may solve
/// max_kept_samples = 10000         # samples a plan may keep in its answer
/// max_segment_steps = 50000000     # a simulation's segments × its least integration steps
/// max_solve_s = 30                 # time one plan may take
/// data_dir = "./feedtrack-data"    # schedules and telemetry (SQLite); ":memory:" keeps nothing
/// telemetry_retention_days = 7     # measurements older than this are deleted
/// max_schedules = 1000             # stored schedules; creating one more is 507 storage_full
/// max_exports = 4                  # GET /telemetry answers streamed at once (more: 503 busy)
///
/// [live]
/// preset = "fast-like"
/// speed = 60.0
/// change_every_s = 0.5             # least time between two changes of the live run
/// trajectory = { type = "circle", radius_m = 30, angular_velocity_rad_s = 0.2618, duration_s = 24, step_s = 0.1 }
/// ```
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FileConfig {
    /// Address to listen on.
    pub bind: Option<SocketAddr>,
    /// Directory of the viewer's static files.
    pub static_dir: Option<PathBuf>,
    /// Bearer token for live-run changes.
    pub token: Option<String>,
    /// Origins allowed by CORS (default: none, i.e. same-origin only).
    #[serde(default)]
    pub cors_origins: Vec<String>,
    /// Names (`host` or `host:port`) this server answers to besides its bind address (and
    /// `localhost` on loopback); other `Host`s are refused on changes and the live socket.
    #[serde(default)]
    pub allowed_hosts: Vec<String>,
    /// Largest request body, bytes.
    pub body_limit_bytes: Option<usize>,
    /// Most open connections.
    pub max_connections: Option<usize>,
    /// Most open connections of one client address.
    pub max_connections_per_ip: Option<usize>,
    /// Time allowed for a request's headers, s.
    pub header_read_timeout_s: Option<f64>,
    /// A connection idle this long is closed, s.
    pub idle_timeout_s: Option<f64>,
    /// Shutdown drains connections for at most this long, s.
    pub shutdown_deadline_s: Option<f64>,
    /// Trajectory answers being written at once.
    pub max_streams: Option<usize>,
    /// Blocking solves at once.
    pub max_solves: Option<usize>,
    /// Control messages per second and live connection.
    pub control_messages_per_s: Option<f64>,
    /// Most samples one request may solve.
    pub max_samples: Option<usize>,
    /// Most samples a plan may keep in its answer.
    pub max_kept_samples: Option<usize>,
    /// Most work of one simulation (segments × least integration steps).
    pub max_segment_steps: Option<usize>,
    /// Time one plan may take, s.
    pub max_solve_s: Option<f64>,
    /// Directory of the database.
    pub data_dir: Option<PathBuf>,
    /// Telemetry is kept this many days.
    pub telemetry_retention_days: Option<f64>,
    /// Most stored schedules.
    pub max_schedules: Option<usize>,
    /// Telemetry exports streamed at once.
    pub max_exports: Option<usize>,
    /// The live run.
    #[serde(default)]
    pub live: LiveConfig,
}

/// `[live]` in the config file.
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveConfig {
    /// Preset of the live run.
    pub preset: Option<String>,
    /// Its trajectory (default: the preset's).
    pub trajectory: Option<TrajectoryJson>,
    /// Clock speed factor at start.
    pub speed: Option<f64>,
    /// Least time between two changes of the live run, s.
    pub change_every_s: Option<f64>,
}

/// Effective settings.
#[derive(Debug, Clone)]
pub struct Config {
    /// Address to listen on.
    pub bind: SocketAddr,
    /// Directory of the viewer's static files.
    pub static_dir: PathBuf,
    /// Bearer token for live-run changes, if any.
    pub token: Option<String>,
    /// Origins allowed by CORS.
    pub cors_origins: Vec<String>,
    /// `Host` names allowed besides the bind address (lower case, `host` or `host:port`).
    pub allowed_hosts: Vec<String>,
    /// Largest request body, bytes.
    pub body_limit_bytes: usize,
    /// Live run preset.
    pub live_preset: String,
    /// Live run trajectory.
    pub live_trajectory: Option<TrajectoryJson>,
    /// Live clock speed at start.
    pub live_speed: f64,
    /// Least time between two changes of the live run (scenario, startup, activation,
    /// now/replay).
    pub live_change_every: Duration,
    /// Connection limits and timeouts.
    pub transport: Limits,
    /// Trajectory answers being written at once.
    pub max_streams: usize,
    /// Blocking solves at once.
    pub max_solves: usize,
    /// Control messages per second and live connection.
    pub control_messages_per_s: f64,
    /// Sample budgets of one request.
    pub budget: feedtrack_api::ops::Budget,
    /// Time one plan may take.
    pub max_solve: Duration,
    /// Directory of the database (schedules, telemetry); `:memory:` keeps nothing.
    pub data_dir: PathBuf,
    /// How long telemetry is kept.
    pub telemetry_retention: Duration,
    /// Most stored schedules (creating one more is refused: 507 `storage_full`).
    pub max_schedules: usize,
    /// Telemetry exports (`GET /telemetry`) streamed at once (one more: 503 `busy`).
    pub max_exports: usize,
}

impl Config {
    /// True when changing state needs the token: always when one is configured, and beyond
    /// loopback even when none is (then nothing can be changed).
    pub fn token_required(&self) -> bool {
        self.token.is_some() || !self.bind.ip().is_loopback()
    }
}

fn seconds(key: &str, v: Option<f64>, default: f64, max: f64) -> Result<Duration, String> {
    let s = v.unwrap_or(default);
    if !(s.is_finite() && s > 0.0 && s <= max) {
        return Err(format!("{key} must be in (0, {max}] s, got {s}"));
    }
    Ok(Duration::from_secs_f64(s))
}

fn count(key: &str, v: Option<usize>, default: usize, max: usize) -> Result<usize, String> {
    let n = v.unwrap_or(default);
    if !(1..=max).contains(&n) {
        return Err(format!("{key} must be in [1, {max}], got {n}"));
    }
    Ok(n)
}

/// Reads `path` (if given) and applies the flags over it.
pub fn load(
    path: Option<&Path>,
    bind: Option<SocketAddr>,
    static_dir: Option<PathBuf>,
    data_dir: Option<PathBuf>,
) -> Result<Config, String> {
    let file: FileConfig = match path {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|e| format!("cannot read config {}: {e}", p.display()))?;
            toml::from_str(&text).map_err(|e| format!("config {}: {e}", p.display()))?
        }
        None => FileConfig::default(),
    };
    let token = std::env::var("FEEDTRACK_TOKEN")
        .ok()
        .filter(|t| !t.is_empty())
        .or(file.token);
    for o in &file.cors_origins {
        if o.trim() == "*" {
            return Err(
                "cors_origins: \"*\" is not allowed (any web page could drive this server); \
                 list the origins, e.g. [\"https://ops.example.org\"]"
                    .into(),
            );
        }
        if axum::http::HeaderValue::from_str(o).is_err() || !o.contains("://") {
            return Err(format!(
                "cors_origins: {o:?} is not an origin (scheme://host[:port])"
            ));
        }
    }
    let mut allowed_hosts = Vec::with_capacity(file.allowed_hosts.len());
    for h in &file.allowed_hosts {
        let host = h.trim().trim_end_matches('.').to_ascii_lowercase();
        if host.is_empty()
            || host.contains("://")
            || host.contains(['/', '*', '@', ' ', ','])
            || axum::http::uri::Authority::try_from(host.as_str()).is_err()
            || super::auth::split_host(&host).is_none()
        {
            return Err(format!(
                "allowed_hosts: {h:?} is not a host name (host or host:port, e.g. \"telescope.lan\" \
                 or \"ops.example.org:443\"; no scheme, path or wildcard)"
            ));
        }
        allowed_hosts.push(host);
    }
    let speed = file.live.speed.unwrap_or(60.0);
    if !(speed.is_finite() && (1e-3..=1e5).contains(&speed)) {
        return Err(format!(
            "live.speed must be in [0.001, 100000], got {speed}"
        ));
    }
    let transport = Limits {
        max_connections: count("max_connections", file.max_connections, 4096, 1_000_000)?,
        max_connections_per_ip: count(
            "max_connections_per_ip",
            file.max_connections_per_ip,
            256,
            1_000_000,
        )?,
        header_read_timeout: seconds(
            "header_read_timeout_s",
            file.header_read_timeout_s,
            10.0,
            3600.0,
        )?,
        idle_timeout: seconds("idle_timeout_s", file.idle_timeout_s, 60.0, 86_400.0)?,
        shutdown_deadline: seconds(
            "shutdown_deadline_s",
            file.shutdown_deadline_s,
            10.0,
            3600.0,
        )?,
    };
    let rate = file.control_messages_per_s.unwrap_or(20.0);
    if !(rate.is_finite() && (0.1..=10_000.0).contains(&rate)) {
        return Err(format!(
            "control_messages_per_s must be in [0.1, 10000], got {rate}"
        ));
    }
    let body_limit = file.body_limit_bytes.unwrap_or(1024 * 1024);
    if !(1024..=64 * 1024 * 1024).contains(&body_limit) {
        return Err(format!(
            "body_limit_bytes must be in [1024, 67108864], got {body_limit}"
        ));
    }
    Ok(Config {
        bind: bind
            .or(file.bind)
            .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], 8080))),
        static_dir: static_dir
            .or(file.static_dir)
            .unwrap_or_else(|| PathBuf::from("static")),
        token,
        cors_origins: file.cors_origins,
        allowed_hosts,
        body_limit_bytes: body_limit,
        live_preset: file.live.preset.unwrap_or_else(|| "fast-like".into()),
        live_trajectory: file.live.trajectory,
        live_speed: speed,
        live_change_every: seconds("live.change_every_s", file.live.change_every_s, 0.5, 60.0)?,
        transport,
        max_streams: count("max_streams", file.max_streams, 16, 4096)?,
        max_solves: count("max_solves", file.max_solves, 8, 4096)?,
        control_messages_per_s: rate,
        budget: feedtrack_api::ops::Budget {
            max_samples: count("max_samples", file.max_samples, 1_000_000, 100_000_000)?,
            max_kept_samples: count(
                "max_kept_samples",
                file.max_kept_samples,
                10_000,
                10_000_000,
            )?,
            max_segment_steps: count(
                "max_segment_steps",
                file.max_segment_steps,
                feedtrack_api::ops::MAX_SEGMENT_STEPS,
                10_000_000_000,
            )?,
        },
        max_solve: seconds("max_solve_s", file.max_solve_s, 30.0, 86_400.0)?,
        data_dir: data_dir
            .or(file.data_dir)
            .unwrap_or_else(|| PathBuf::from("feedtrack-data")),
        telemetry_retention: seconds(
            "telemetry_retention_days",
            file.telemetry_retention_days.map(|d| d * 86_400.0),
            7.0 * 86_400.0,
            3650.0 * 86_400.0,
        )?,
        max_schedules: count("max_schedules", file.max_schedules, 1000, 1_000_000)?,
        max_exports: count("max_exports", file.max_exports, 4, 1024)?,
    })
}
