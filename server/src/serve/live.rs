//! The live run and its WebSocket stream (`GET /api/v1/live`).
//!
//! One [`Engine`] runs the scenario on a clock with a speed factor and solves it at 60 Hz;
//! each frame is serialised once and published through a `tokio::sync::watch` channel ("latest
//! value wins"). Every client has a writer that sends the latest frame at the client's rate,
//! so a slow client skips frames and never holds up the others or grows memory; a client that
//! stops reading (no pong for [`PONG_TIMEOUT`], or a send blocked for [`SEND_TIMEOUT`]) is
//! dropped. Message shapes: `feedtrack_solver::api::{ServerMessage, ControlJson}`, documented in
//! `docs/live.md`.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket};
use feedtrack_solver::api::{self, ApiError, ClockJson, ControlJson, ErrorDetail, ServerMessage};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::{mpsc, watch};
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::metrics::Metrics;

/// Rate at which the engine computes frames (the most a client may ask for).
pub const ENGINE_HZ: f64 = 60.0;
/// Default client frame rate.
pub const DEFAULT_RATE_HZ: f64 = 30.0;
/// A client whose pong is this late is dropped.
pub const PONG_TIMEOUT: Duration = Duration::from_secs(5);
/// A send blocked this long drops the client.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(3);
const PING_EVERY: Duration = Duration::from_millis(1000);

/// A scenario being run.
pub struct ScenarioRun {
    /// Its id (in frames).
    pub id: u64,
    /// Preset name.
    pub preset: String,
    /// `{"type":"scenario",…}`, serialised once.
    pub message: Utf8Bytes,
    trajectory: api::TrajectoryJson,
    start_s: f64,
    duration_s: f64,
}

/// A published frame.
pub struct Published {
    /// The scenario it belongs to.
    pub scenario: Arc<ScenarioRun>,
    /// `{"type":"frame",…}`, serialised once for every client.
    pub text: Utf8Bytes,
}

struct Clock {
    t0: f64,
    wall0: Instant,
    speed: f64,
    paused: bool,
}

impl Clock {
    fn now(&self, run: &ScenarioRun) -> f64 {
        let t = if self.paused {
            self.t0
        } else {
            self.t0 + self.wall0.elapsed().as_secs_f64() * self.speed
        };
        if run.duration_s > 0.0 {
            run.start_s + (t - run.start_s).rem_euclid(run.duration_s)
        } else {
            run.start_s
        }
    }
    fn rebase(&mut self, run: &ScenarioRun) {
        self.t0 = self.now(run);
        self.wall0 = Instant::now();
    }
}

struct State {
    scenario: Arc<ScenarioRun>,
    clock: Clock,
    next_id: u64,
}

/// The live run.
pub struct Engine {
    state: Mutex<State>,
    frames: watch::Sender<Arc<Published>>,
    metrics: Arc<Metrics>,
    token: Option<String>,
    token_required: bool,
}

fn scenario_run(
    id: u64,
    preset: &str,
    trajectory: Option<&api::TrajectoryJson>,
) -> Result<ScenarioRun, ApiError> {
    let run = api::LiveRun::new(id, preset, trajectory)?;
    let json = run.scenario.clone();
    let message = serde_json::to_string(&ServerMessage::Scenario(Box::new(json.clone())))
        .map_err(|e| ApiError::MalformedJson(e.to_string()))?;
    Ok(ScenarioRun {
        id,
        preset: json.preset,
        message: message.into(),
        trajectory: json.trajectory,
        start_s: run.start_s,
        duration_s: json.duration_s,
    })
}

fn lock(m: &Mutex<State>) -> std::sync::MutexGuard<'_, State> {
    // A panic while holding this lock cannot leave the state inconsistent (plain fields).
    m.lock().unwrap_or_else(|p| p.into_inner())
}

fn wall_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

impl Engine {
    /// An engine running `preset` (and `trajectory`, default the preset's) at `speed`.
    pub fn new(
        preset: &str,
        trajectory: Option<&api::TrajectoryJson>,
        speed: f64,
        metrics: Arc<Metrics>,
        token: Option<String>,
        token_required: bool,
    ) -> Result<Arc<Self>, ApiError> {
        let run = Arc::new(scenario_run(1, preset, trajectory)?);
        let clock = Clock {
            t0: run.start_s,
            wall0: Instant::now(),
            speed,
            paused: false,
        };
        let first = Arc::new(Published {
            scenario: run.clone(),
            text: Utf8Bytes::from_static("{}"),
        });
        let (frames, _) = watch::channel(first);
        Ok(Arc::new(Self {
            state: Mutex::new(State {
                scenario: run,
                clock,
                next_id: 2,
            }),
            frames,
            metrics,
            token,
            token_required,
        }))
    }

    /// Computes frames at [`ENGINE_HZ`] until `shutdown`.
    pub async fn run(self: Arc<Self>, shutdown: CancellationToken) {
        let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / ENGINE_HZ));
        tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        let mut run: Option<api::LiveRun> = None;
        loop {
            tokio::select! {
                _ = shutdown.cancelled() => return,
                _ = tick.tick() => {}
            }
            let (scenario, t, speed, paused) = {
                let st = lock(&self.state);
                (
                    st.scenario.clone(),
                    st.clock.now(&st.scenario),
                    st.clock.speed,
                    st.clock.paused,
                )
            };
            if run.as_ref().map(|r| r.scenario.scenario_id) != Some(scenario.id) {
                match api::LiveRun::new(scenario.id, &scenario.preset, Some(&scenario.trajectory)) {
                    Ok(r) => run = Some(r),
                    Err(_) => continue,
                }
            }
            let Some(r) = run.as_mut() else {
                continue;
            };
            let started = Instant::now();
            let frame = r.frame(t, wall_ms(), speed, paused);
            self.metrics
                .observe_solve("live", started.elapsed().as_secs_f64());
            let Ok(text) = serde_json::to_string(&ServerMessage::Frame(frame)) else {
                continue;
            };
            self.frames.send_replace(Arc::new(Published {
                scenario,
                text: text.into(),
            }));
        }
    }

    fn clock_json(&self, st: &State, rate_hz: f64) -> ClockJson {
        ClockJson {
            t_s: st.clock.now(&st.scenario),
            speed: st.clock.speed,
            paused: st.clock.paused,
            scenario_id: st.scenario.id,
            rate_hz,
        }
    }

    /// True when `token` allows changes.
    pub fn token_ok(&self, token: Option<&str>) -> bool {
        !self.token_required || matches!((&self.token, token), (Some(a), Some(b)) if a == b)
    }

    /// Applies a control message (the connection's own authorisation in `authorized`).
    fn apply(
        &self,
        msg: &ControlJson,
        authorized: bool,
        rate_hz: &AtomicU64,
    ) -> Result<ClockJson, ErrorDetail> {
        let refuse = |code: &str, field: Option<&str>, message: String| ErrorDetail {
            code: code.into(),
            message,
            field: field.map(str::to_string),
            cables: None,
        };
        if !matches!(msg, ControlJson::Subscribe { .. })
            && !authorized
            && !self.token_ok(msg.token())
        {
            return Err(refuse(
                "unauthorized",
                Some("token"),
                if self.token.is_some() {
                    "changing the live run needs the server's token (Authorization: Bearer …, \
                     ?token=… on the socket URL, or \"token\" in the message)"
                        .into()
                } else {
                    "changing the live run is disabled on this server: it listens beyond \
                     loopback and no FEEDTRACK_TOKEN is configured"
                        .into()
                },
            ));
        }
        let mut st = lock(&self.state);
        let run = st.scenario.clone();
        match msg {
            ControlJson::Pause { .. } => {
                st.clock.rebase(&run);
                st.clock.paused = true;
            }
            ControlJson::Resume { .. } => {
                st.clock.rebase(&run);
                st.clock.paused = false;
            }
            ControlJson::Speed { factor, .. } => {
                if !(factor.is_finite() && *factor > 0.0 && *factor <= 1e5) {
                    return Err(refuse(
                        "invalid_input",
                        Some("factor"),
                        format!("factor must be in (0, 100000], got {factor}"),
                    ));
                }
                st.clock.rebase(&run);
                st.clock.speed = *factor;
            }
            ControlJson::Seek { t_s, .. } => {
                let (a, b) = (run.start_s, run.start_s + run.duration_s);
                if !(t_s.is_finite() && *t_s >= a && *t_s <= b) {
                    return Err(refuse(
                        "invalid_input",
                        Some("t_s"),
                        format!("t_s must be within the trajectory, [{a}, {b}] s; got {t_s}"),
                    ));
                }
                st.clock.t0 = *t_s;
                st.clock.wall0 = Instant::now();
            }
            ControlJson::Subscribe { rate_hz: r } => {
                if !(r.is_finite() && *r > 0.0 && *r <= ENGINE_HZ) {
                    return Err(refuse(
                        "invalid_input",
                        Some("rate_hz"),
                        format!("rate_hz must be in (0, {ENGINE_HZ}], got {r}"),
                    ));
                }
                rate_hz.store(r.to_bits(), Ordering::Relaxed);
            }
            ControlJson::Scenario {
                preset, trajectory, ..
            } => {
                let id = st.next_id;
                let new = scenario_run(id, preset, trajectory.as_ref()).map_err(|e| {
                    let mut d = e.body().error;
                    if let Some(f) = d.field.take() {
                        d.field = Some(if f.starts_with("trajectory") || f == "preset" {
                            f
                        } else {
                            format!("trajectory.{f}")
                        });
                    }
                    d
                })?;
                st.next_id += 1;
                st.clock.t0 = new.start_s;
                st.clock.wall0 = Instant::now();
                st.scenario = Arc::new(new);
            }
        }
        Ok(self.clock_json(&st, f64::from_bits(rate_hz.load(Ordering::Relaxed))))
    }

    /// The latest frame's channel.
    pub fn subscribe(&self) -> watch::Receiver<Arc<Published>> {
        self.frames.subscribe()
    }

    /// The current scenario's preset and id.
    pub fn scenario_info(&self) -> (String, u64) {
        let st = lock(&self.state);
        (st.scenario.preset.clone(), st.scenario.id)
    }
}

fn to_text(m: &ServerMessage) -> Utf8Bytes {
    serde_json::to_string(m)
        .unwrap_or_else(|_| "{\"type\":\"error\"}".into())
        .into()
}

/// Serves one WebSocket client until it leaves, stops reading, or the server shuts down.
pub async fn client(
    socket: WebSocket,
    engine: Arc<Engine>,
    authorized: bool,
    shutdown: CancellationToken,
    tracker: TaskTracker,
) {
    engine.metrics.live_subscribers.inc();
    let (mut sink, mut stream) = socket.split();
    let (reply_tx, mut reply_rx) = mpsc::channel::<Utf8Bytes>(16);
    let rate = Arc::new(AtomicU64::new(DEFAULT_RATE_HZ.to_bits()));
    let last_pong = Arc::new(Mutex::new(Instant::now()));
    let done = CancellationToken::new();

    // Reader: control messages and pongs.
    {
        let (engine, rate, last_pong, done) = (
            engine.clone(),
            rate.clone(),
            last_pong.clone(),
            done.clone(),
        );
        tracker.spawn(async move {
            loop {
                let msg = tokio::select! {
                    _ = done.cancelled() => break,
                    m = stream.next() => match m {
                        Some(Ok(m)) => m,
                        _ => break,
                    },
                };
                match msg {
                    Message::Text(t) => {
                        let reply = match api::parse::<ControlJson>(t.as_bytes()) {
                            Ok(c) => match engine.apply(&c, authorized, &rate) {
                                Ok(clock) => ServerMessage::Ack {
                                    op: c.op().into(),
                                    clock,
                                },
                                Err(error) => ServerMessage::Error {
                                    op: Some(c.op().into()),
                                    error,
                                },
                            },
                            Err(e) => ServerMessage::Error {
                                op: None,
                                error: e.body().error,
                            },
                        };
                        if reply_tx.send(to_text(&reply)).await.is_err() {
                            break;
                        }
                    }
                    Message::Pong(_) => {
                        *last_pong.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
                    }
                    Message::Close(_) => break,
                    _ => {}
                }
            }
            done.cancel();
        });
    }

    let mut frames = engine.subscribe();
    let mut scenario_sent = 0u64;
    let mut next_send = tokio::time::Instant::now();
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    macro_rules! send {
        ($m:expr) => {
            match tokio::time::timeout(SEND_TIMEOUT, sink.send($m)).await {
                Ok(Ok(())) => {}
                Ok(Err(_)) => break,
                Err(_) => {
                    engine.metrics.live_dropped.inc();
                    break;
                }
            }
        };
    }
    loop {
        tokio::select! {
            _ = shutdown.cancelled() => {
                let close = Message::Close(Some(CloseFrame {
                    code: 1001,
                    reason: Utf8Bytes::from_static("server shutting down"),
                }));
                let _ = tokio::time::timeout(Duration::from_secs(1), sink.send(close)).await;
                break;
            }
            _ = done.cancelled() => break,
            Some(reply) = reply_rx.recv() => send!(Message::Text(reply)),
            _ = ping.tick() => {
                let late = last_pong.lock().unwrap_or_else(|p| p.into_inner()).elapsed();
                if late > PONG_TIMEOUT {
                    engine.metrics.live_dropped.inc();
                    let _ = tokio::time::timeout(
                        Duration::from_millis(200),
                        sink.send(Message::Close(Some(CloseFrame {
                            code: 1008,
                            reason: Utf8Bytes::from_static("not reading"),
                        }))),
                    )
                    .await;
                    break;
                }
                send!(Message::Ping(bytes::Bytes::new()));
            }
            r = async {
                tokio::time::sleep_until(next_send).await;
                frames.changed().await
            } => {
                if r.is_err() {
                    break;
                }
                let latest = frames.borrow_and_update().clone();
                if latest.scenario.id != scenario_sent {
                    scenario_sent = latest.scenario.id;
                    send!(Message::Text(latest.scenario.message.clone()));
                }
                if latest.text.as_str() != "{}" {
                    send!(Message::Text(latest.text.clone()));
                }
                let period = Duration::from_secs_f64(1.0 / f64::from_bits(rate.load(Ordering::Relaxed)));
                let now = tokio::time::Instant::now();
                next_send += period;
                if next_send + period < now {
                    next_send = now;
                }
            }
        }
    }
    done.cancel();
    engine.metrics.live_subscribers.dec();
}
