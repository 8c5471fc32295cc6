//! `feedtrack simulate-telemetry`: a stand-in for the winch encoders, for demos and tests. It
//! follows the live stream of a running server and sends, at `--rate-hz`, each frame's
//! commanded unstretched lengths with Gaussian noise and a slow drift (and the anchor tensions
//! as load cells, with `--tensions`) as `telemetry` messages on the same socket, printing each
//! answer's deviation. It is not a model of real encoders.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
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
    /// Seed of the noise.
    #[arg(long, default_value_t = 1)]
    seed: u64,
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
    feedtrack_solver::sky::Utc::from_unix_ms(ms).to_iso()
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

async fn simulate(args: Args) -> anyhow::Result<ExitCode> {
    let base = args.url.trim_end_matches('/');
    let ws = if let Some(rest) = base.strip_prefix("http://") {
        format!("ws://{rest}/api/v1/live")
    } else if let Some(rest) = base.strip_prefix("https://") {
        format!("wss://{rest}/api/v1/live")
    } else {
        bail!("--url must start with http:// or https://, got {base}");
    };
    let (socket, _) = tokio_tungstenite::connect_async(&ws)
        .await
        .with_context(|| format!("cannot connect to {ws}"))?;
    let (mut tx, mut rx) = socket.split();
    let mut noise = Noise(args.seed.max(1));
    let signs: Vec<f64> = (0..64)
        .map(|_| if noise.uniform() < 0.5 { -1.0 } else { 1.0 })
        .collect();
    let every = Duration::from_secs_f64(1.0 / args.rate_hz);
    let started = Instant::now();
    let mut next = Instant::now();
    let (mut sent, mut answered) = (0u64, 0u64);
    eprintln!(
        "simulate-telemetry: following {ws}, {} Hz, noise {} mm, drift {} mm/min (a demo, not \
         a model of real encoders)",
        args.rate_hz, args.noise_mm, args.drift_mm_per_min
    );
    while let Some(msg) = rx.next().await {
        if args
            .duration_s
            .is_some_and(|d| started.elapsed().as_secs_f64() > d)
        {
            break;
        }
        let Message::Text(text) = msg.context("the live stream failed")? else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).context("not JSON")?;
        match v["type"].as_str() {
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
            Some("error") => eprintln!("refused: {}", v["error"]),
            Some("frame") if Instant::now() >= next => {
                next += every;
                if next < Instant::now() {
                    next = Instant::now() + every;
                }
                let Some(cables) = v["cables"].as_array().filter(|c| !c.is_empty()) else {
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
                tx.send(Message::Text(op.to_string().into()))
                    .await
                    .context("cannot send")?;
                sent += 1;
            }
            _ => {}
        }
    }
    eprintln!("simulate-telemetry: sent {sent}, answered {answered}");
    Ok(ExitCode::SUCCESS)
}
