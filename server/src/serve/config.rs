//! Server settings: command-line flags over a TOML file over defaults.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use feedtrack_api::wire::TrajectoryJson;
use serde::Deserialize;

/// The `--config FILE` format (every key optional).
///
/// ```toml
/// bind = "127.0.0.1:8080"
/// static_dir = "static"
/// token = "secret"                 # or FEEDTRACK_TOKEN; needed to change the live run off loopback
/// cors_origins = ["https://ops.example.org"]
/// body_limit_bytes = 1048576
///
/// [live]
/// preset = "fast-like"
/// speed = 60.0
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
    /// Largest request body, bytes.
    pub body_limit_bytes: Option<usize>,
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
    /// Largest request body, bytes.
    pub body_limit_bytes: usize,
    /// Live run preset.
    pub live_preset: String,
    /// Live run trajectory.
    pub live_trajectory: Option<TrajectoryJson>,
    /// Live clock speed at start.
    pub live_speed: f64,
}

impl Config {
    /// True when changing the live run needs the token (listening beyond loopback).
    pub fn token_required(&self) -> bool {
        !self.bind.ip().is_loopback()
    }
}

/// Reads `path` (if given) and applies the flags over it.
pub fn load(
    path: Option<&Path>,
    bind: Option<SocketAddr>,
    static_dir: Option<PathBuf>,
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
    let speed = file.live.speed.unwrap_or(60.0);
    if !(speed.is_finite() && speed > 0.0 && speed <= 1e5) {
        return Err(format!("live.speed must be in (0, 100000], got {speed}"));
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
        body_limit_bytes: file.body_limit_bytes.unwrap_or(1024 * 1024),
        live_preset: file.live.preset.unwrap_or_else(|| "fast-like".into()),
        live_trajectory: file.live.trajectory,
        live_speed: speed,
    })
}
