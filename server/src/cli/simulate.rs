//! `feedtrack simulate-telemetry`: a stand-in for the telescope's winch encoders and load
//! cells, for demos and tests. It follows the live stream of a running server: by default a
//! simulated plant (`--plant dynamic`, the solver's [`Follower`]: the cabin on its cables, each
//! winch a servo chasing the frames' commanded lengths, an optional gusty wind) runs in real
//! time, and at `--rate-hz` its encoder lengths (and anchor tensions as load cells, with
//! `--tensions`) are sent with Gaussian noise as `telemetry` messages on the same socket, each
//! answer's deviation printed; so the measured cabin moves as a real one would. `--plant none`
//! sends the frames' own commanded lengths with noise and a slow drift instead.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use feedtrack_solver::dynamics::follow::{FOLLOW_MAX_S, Follower};
use feedtrack_solver::dynamics::servo::Servo;
use feedtrack_solver::dynamics::simulate::PlantModel;
use feedtrack_solver::dynamics::wind::Wind;
use futures_util::{SinkExt, StreamExt};
use tokio_tungstenite::tungstenite::Message;

/// `feedtrack simulate-telemetry` options.
#[derive(clap::Args)]
pub struct Args {
    /// The server (its live stream is URL/api/v1/live).
    #[arg(long, default_value = "http://127.0.0.1:8080")]
    url: String,
    /// Standard deviation of the noise added to every length, mm.
    #[arg(long, default_value_t = 2.0)]
    noise_mm: f64,
    /// Slow drift added to every length (its own sign per cable), mm per minute.
    #[arg(long, default_value_t = 1.0)]
    drift_mm_per_min: f64,
    /// Measurements per second (at most 20: the socket's control-message limit by default).
    #[arg(long, default_value_t = 5.0)]
    rate_hz: f64,
    /// Stop after this many seconds (default: run until interrupted).
    #[arg(long)]
    duration_s: Option<f64>,
    /// Also send each cable's anchor tension (as load cells would), with 0.5 % noise.
    #[arg(long)]
    tensions: bool,
    /// The server's token (default: FEEDTRACK_TOKEN).
    #[arg(long, env = "FEEDTRACK_TOKEN", hide_env_values = true)]
    token: Option<String>,
    /// Seed of the noise (and of the wind's gusts).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The telescope simulated: `dynamic` (the lumped-mass cables), `quasi-static`, or `none`
    /// (the frames' commanded lengths with noise and drift: no plant).
    #[arg(long, value_enum, default_value_t = PlantArg::Dynamic)]
    plant: PlantArg,
    /// Mean wind speed on the simulated cabin, m/s (Kaimal gusts, the drag of POST /simulate;
    /// 0: calm).
    #[arg(long, default_value_t = 0.0)]
    wind_m_s: f64,
    /// Where the wind blows from, degrees from north through east.
    #[arg(long, default_value_t = 0.0)]
    wind_direction_deg: f64,
}

/// `--plant`.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PlantArg {
    Dynamic,
    QuasiStatic,
    None,
}

/// xorshift64* with Box–Muller: reproducible noise without a dependency.
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        ((self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn gauss(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn wall_utc() -> String {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0);
    feedtrack_solver::astro::Utc::from_unix_ms(ms).to_iso()
}

/// Runs `feedtrack simulate-telemetry`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    for (name, v, lo, hi) in [
        ("--noise-mm", args.noise_mm, 0.0, 10_000.0),
        (
            "--drift-mm-per-min",
            args.drift_mm_per_min,
            -10_000.0,
            10_000.0,
        ),
        ("--rate-hz", args.rate_hz, 0.1, 20.0),
        ("--wind-m-s", args.wind_m_s, 0.0, 40.0),
        (
            "--wind-direction-deg",
            args.wind_direction_deg,
            -360.0,
            360.0,
        ),
    ] {
        if !(v.is_finite() && (lo..=hi).contains(&v)) {
            bail!("{name} must be in [{lo}, {hi}], got {v}");
        }
    }
    if let Some(d) = args.duration_s
        && !(d.is_finite() && d > 0.0)
    {
        bail!("--duration-s must be positive, got {d}");
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .context("cannot start the runtime")?;
    rt.block_on(simulate(args))
}

/// Failures on stderr as they happen, at most one line per distinct failure and second (the
/// others counted and named with the next line, or at the end).
struct Failures {
    seen: std::collections::HashMap<String, (Instant, u64)>,
    total: u64,
}

impl Failures {
    fn new() -> Self {
        Failures {
            seen: std::collections::HashMap::new(),
            total: 0,
        }
    }

    /// Reports `line`; `key` says which lines are "the same failure".
    fn report(&mut self, key: &str, line: &str) {
        self.total += 1;
        let now = Instant::now();
        match self.seen.get_mut(key) {
            Some((last, held)) if now.duration_since(*last) < Duration::from_secs(1) => {
                *held += 1;
            }
            Some((last, held)) => {
                let more = std::mem::take(held);
                *last = now;
                if more > 0 {
                    eprintln!("simulate-telemetry: {line} (and {more} more like it)");
                } else {
                    eprintln!("simulate-telemetry: {line}");
                }
            }
            None => {
                self.seen.insert(key.to_string(), (now, 0));
                eprintln!("simulate-telemetry: {line}");
            }
        }
    }

    /// The failures held back since their last line.
    fn flush(&mut self) {
        for (key, (_, held)) in &mut self.seen {
            if *held > 0 {
                eprintln!("simulate-telemetry: {held} more: {key}");
                *held = 0;
            }
        }
    }
}

/// `code: message` of an error body (`{"error": {"code", "message", "field"?}}`), or the text.
fn error_text(v: &serde_json::Value) -> String {
    let e = &v["error"];
    match (e["code"].as_str(), e["message"].as_str()) {
        (Some(code), Some(message)) => match e["field"].as_str() {
            Some(f) => format!("{code}: {message} (field {f})"),
            None => format!("{code}: {message}"),
        },
        _ => v.to_string(),
    }
}

/// Why the socket could not be opened, with the server's error code and message.
fn connect_failure(ws: &str, e: &tokio_tungstenite::tungstenite::Error) -> String {
    use tokio_tungstenite::tungstenite::Error;
    match e {
        Error::Http(resp) => {
            let body = resp
                .body()
                .as_deref()
                .map(String::from_utf8_lossy)
                .unwrap_or_default();
            let why = serde_json::from_str::<serde_json::Value>(&body)
                .map(|v| error_text(&v))
                .unwrap_or_else(|_| body.trim().to_string());
            format!(
                "the server refused the live stream {ws}: {} {why}",
                resp.status()
            )
        }
        e => format!("cannot connect to {ws}: {e}"),
    }
}

async fn simulate(args: Args) -> anyhow::Result<ExitCode> {
    let base = args.url.trim_end_matches('/');
    let ws = if let Some(rest) = base.strip_prefix("http://") {
        format!("ws://{rest}/api/v1/live")
    } else if let Some(rest) = base.strip_prefix("https://") {
        format!("wss://{rest}/api/v1/live")
    } else {
        bail!("--url must start with http:// or https://, got {base}");
    };
    let socket = match tokio_tungstenite::connect_async(&ws).await {
        Ok((s, _)) => s,
        Err(e) => {
            eprintln!("simulate-telemetry: {}", connect_failure(&ws, &e));
            eprintln!("simulate-telemetry: sent 0, answered 0");
            return Ok(ExitCode::from(1));
        }
    };
    let (mut tx, mut rx) = socket.split();
    let mut noise = Noise(args.seed.max(1));
    let signs: Vec<f64> = (0..64)
        .map(|_| if noise.uniform() < 0.5 { -1.0 } else { 1.0 })
        .collect();
    let every = Duration::from_secs_f64(1.0 / args.rate_hz);
    let started = Instant::now();
    // The end comes from a timer, not from the next message (a silent server ends the run too).
    let end = async {
        match args.duration_s {
            Some(d) => tokio::time::sleep(Duration::from_secs_f64(d)).await,
            None => std::future::pending().await,
        }
    };
    tokio::pin!(end);
    let mut next = Instant::now();
    let (mut sent, mut answered) = (0u64, 0u64);
    let mut failures = Failures::new();
    let model = match args.plant {
        PlantArg::Dynamic => Some(PlantModel::Dynamic),
        PlantArg::QuasiStatic => Some(PlantModel::QuasiStatic),
        PlantArg::None => None,
    };
    // The gusts of the whole run (at most an hour; calm after it, or after a restart's hour).
    let wind = (args.wind_m_s > 0.0).then_some((
        Wind {
            mean_speed_m_s: args.wind_m_s,
            direction_deg: args.wind_direction_deg,
            turbulence_intensity: 0.15,
            seed: args.seed,
        },
        args.duration_s.unwrap_or(3600.0) + 1.0,
    ));
    // The live scenario's system (from its `scenario` message) and the plant following it.
    let mut system: Option<(u64, feedtrack_solver::System)> = None;
    let mut plant: Option<Plant> = None;
    match model {
        Some(_) => eprintln!(
            "simulate-telemetry: following {ws}, {} Hz: a simulated {} plant (servos 2 Hz, 0.5 \
             m/s, 0.5 m/s², 0.1 mm: assumed; wind {} m/s from {}°), encoder noise {} mm",
            args.rate_hz,
            if args.plant == PlantArg::Dynamic {
                "dynamic"
            } else {
                "quasi-static"
            },
            args.wind_m_s,
            args.wind_direction_deg,
            args.noise_mm
        ),
        None => eprintln!(
            "simulate-telemetry: following {ws}, {} Hz, noise {} mm, drift {} mm/min (no plant: \
             the commanded lengths with noise)",
            args.rate_hz, args.noise_mm, args.drift_mm_per_min
        ),
    }
    loop {
        let msg = tokio::select! {
            _ = &mut end => break,
            m = rx.next() => m,
        };
        let text = match msg {
            None => {
                failures.report("closed", "the server ended the live stream");
                break;
            }
            Some(Err(e)) => {
                failures.report("failed", &format!("the live stream failed: {e}"));
                break;
            }
            Some(Ok(Message::Close(frame))) => {
                let why = frame
                    .map(|f| format!("{} {}", u16::from(f.code), f.reason))
                    .unwrap_or_else(|| "no reason given".into());
                failures.report(
                    "closed",
                    &format!("the server closed the live stream: {why}"),
                );
                break;
            }
            Some(Ok(Message::Text(text))) => text,
            Some(Ok(_)) => continue,
        };
        let v: serde_json::Value = match serde_json::from_str(&text) {
            Ok(v) => v,
            Err(e) => {
                failures.report("not json", &format!("a message that is not JSON: {e}"));
                continue;
            }
        };
        match v["type"].as_str() {
            Some("scenario") => {
                let id = v["scenario_id"].as_u64().unwrap_or(0);
                match serde_json::from_value::<feedtrack_api::wire::SystemJson>(v["system"].clone())
                    .map_err(|e| e.to_string())
                    .and_then(|s| {
                        feedtrack_api::ops::resolve(&None, &Some(s)).map_err(|e| e.to_string())
                    }) {
                    Ok(sys) => system = Some((id, sys)),
                    Err(e) => failures.report(
                        "system",
                        &format!("the scenario's system cannot be simulated: {e}"),
                    ),
                }
                plant = None;
                continue;
            }
            Some("frame") if model.is_some() => {
                // Every frame moves the plant on (its commands at the frame rate).
                let (Some(m), Some((id, sys))) = (model, &system) else {
                    continue;
                };
                let Some(target) = frame_lengths(&v) else {
                    continue;
                };
                let now = started.elapsed().as_secs_f64();
                let fresh = match &plant {
                    Some(p) => {
                        p.scenario_id != *id
                            || p.follower.time() + p.t0 + FOLLOW_MAX_S < now
                            || p.cables != target.len()
                    }
                    None => true,
                };
                if fresh {
                    match Follower::new(sys, &target, m, Servo::default(), wind) {
                        Ok(f) => {
                            plant = Some(Plant {
                                follower: f,
                                t0: now,
                                scenario_id: *id,
                                cables: target.len(),
                            })
                        }
                        Err(e) => {
                            failures.report("plant", &format!("cannot start the plant: {e}"));
                            plant = None;
                            continue;
                        }
                    }
                }
                if let Some(p) = plant.as_mut()
                    && let Err(e) = p.follower.follow(now - p.t0, &target)
                {
                    failures.report("plant", &format!("the plant stopped: {e}"));
                    plant = None;
                }
                if Instant::now() < next {
                    continue;
                }
                next += every;
                if next < Instant::now() {
                    next = Instant::now() + every;
                }
                let Some(p) = plant.as_mut() else {
                    continue;
                };
                let lengths: Vec<f64> = p
                    .follower
                    .encoders()
                    .iter()
                    .map(|l| l + 1e-3 * args.noise_mm * noise.gauss())
                    .collect();
                let utc = match (v["mode"].as_str(), v["utc"].as_str()) {
                    (Some("now"), Some(u)) => u.to_string(),
                    _ => wall_utc(),
                };
                let mut op = serde_json::json!({
                    "op": "telemetry", "utc": utc, "unstretched_lengths_m": lengths,
                });
                if args.tensions {
                    let t: Vec<f64> = p
                        .follower
                        .snapshot()
                        .cables
                        .iter()
                        .map(|c| (c.tension_anchor_n * (1.0 + 0.005 * noise.gauss())).max(0.0))
                        .collect();
                    op["tensions_n"] = serde_json::json!(t);
                }
                if let Some(t) = &args.token {
                    op["token"] = serde_json::json!(t);
                }
                if let Err(e) = tx.send(Message::Text(op.to_string().into())).await {
                    failures.report("send", &format!("cannot send a measurement: {e}"));
                    break;
                }
                sent += 1;
            }
            Some("measured") => {
                answered += 1;
                let m = &v["measured"];
                println!(
                    "{} deviation {:.2} mm, tilt {:.5}°",
                    m["utc"].as_str().unwrap_or("?"),
                    m["deviation_mm"].as_f64().unwrap_or(f64::NAN),
                    m["tilt_deviation_deg"].as_f64().unwrap_or(f64::NAN)
                );
            }
            Some("error") => {
                let what = error_text(&v);
                let op = v["op"].as_str().unwrap_or("a message");
                failures.report(
                    &format!("{op}: {what}"),
                    &format!("the server refused {op}: {what}"),
                );
            }
            Some("frame") if Instant::now() >= next => {
                next += every;
                if next < Instant::now() {
                    next = Instant::now() + every;
                }
                let Some(cables) = v["cables"].as_array().filter(|c| !c.is_empty()) else {
                    let status = v["status"].as_str().unwrap_or("?");
                    let why = v["error"].as_str().unwrap_or("no reason given");
                    failures.report(
                        &format!("no cables {status}"),
                        &format!(
                            "a frame without cable lengths (status {status}: {why}); nothing to \
                             measure"
                        ),
                    );
                    continue;
                };
                // In now mode the frame's instant; in replay the frame shows scenario time, so
                // the measurement is stamped with the wall clock.
                let utc = match (v["mode"].as_str(), v["utc"].as_str()) {
                    (Some("now"), Some(u)) => u.to_string(),
                    _ => wall_utc(),
                };
                let minutes = started.elapsed().as_secs_f64() / 60.0;
                let lengths: Vec<f64> = cables
                    .iter()
                    .enumerate()
                    .map(|(k, c)| {
                        let l = c["unstretched_length_m"].as_f64().unwrap_or(0.0);
                        l + 1e-3
                            * (args.noise_mm * noise.gauss()
                                + signs[k % signs.len()] * args.drift_mm_per_min * minutes)
                    })
                    .collect();
                let mut op = serde_json::json!({
                    "op": "telemetry", "utc": utc, "unstretched_lengths_m": lengths,
                });
                if args.tensions {
                    let t: Vec<f64> = cables
                        .iter()
                        .map(|c| {
                            c["tension_anchor_n"].as_f64().unwrap_or(0.0)
                                * (1.0 + 0.005 * noise.gauss())
                        })
                        .map(|t| t.max(0.0))
                        .collect();
                    op["tensions_n"] = serde_json::json!(t);
                }
                if let Some(t) = &args.token {
                    op["token"] = serde_json::json!(t);
                }
                if let Err(e) = tx.send(Message::Text(op.to_string().into())).await {
                    failures.report("send", &format!("cannot send a measurement: {e}"));
                    break;
                }
                sent += 1;
            }
            _ => {}
        }
    }
    failures.flush();
    eprintln!(
        "simulate-telemetry: sent {sent}, answered {answered}, {} failure(s)",
        failures.total
    );
    if answered == 0 {
        eprintln!(
            "simulate-telemetry: no measurement was answered{}",
            if sent == 0 {
                " (none was sent: no frame carried cable lengths)"
            } else {
                " (see the refusals above)"
            }
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The plant following the live run, and what it was started for.
struct Plant {
    follower: Follower,
    /// Seconds since the start of `simulate-telemetry` at the plant's time 0.
    t0: f64,
    scenario_id: u64,
    cables: usize,
}

/// A frame's commanded unstretched lengths (`None`: a frame without them, parked or failed).
fn frame_lengths(v: &serde_json::Value) -> Option<Vec<f64>> {
    let cables = v["cables"].as_array().filter(|c| !c.is_empty())?;
    cables
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().filter(|l| *l > 0.0))
        .collect()
}
