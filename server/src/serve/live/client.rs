//! One WebSocket client: a reader task (control messages, pongs) and a writer loop (the latest
//! frame at the client's rate, replies, pings, the Close frame on shutdown).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket};
use feedtrack_api::wire::{ClockJson, ControlJson, ServerMessage, TelemetryRequest};
use feedtrack_api::{ErrorCode, ErrorDetail};
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;

use super::engine::{ClockOp, ENGINE_HZ, MIN_RATE_HZ};
use crate::serve::AppState;

/// Default client frame rate.
pub const DEFAULT_RATE_HZ: f64 = 30.0;
/// A client whose pong is this late is dropped.
pub const PONG_TIMEOUT: Duration = Duration::from_secs(5);
/// A send blocked this long drops the client.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(3);
const PING_EVERY: Duration = Duration::from_millis(1000);

fn to_text(m: &ServerMessage) -> Utf8Bytes {
    serde_json::to_string(m)
        .unwrap_or_else(|_| "{\"type\":\"error\"}".into())
        .into()
}

/// When a client's next frame is due after one was sent at the slot `last`: one period later,
/// on a fixed grid (the asked rate on average, whatever each send took), but never catching up
/// with a burst after the client fell more than a period behind.
pub fn next_send_after(
    last: tokio::time::Instant,
    period: Duration,
    now: tokio::time::Instant,
) -> tokio::time::Instant {
    let next = last + period;
    if next + period < now { now } else { next }
}

/// What the writer does after a send.
enum Sent {
    Ok,
    /// The socket is gone or stuck: stop.
    Stop,
}

/// The writing half of a client.
struct Writer {
    sink: SplitSink<WebSocket, Message>,
    app: AppState,
}

impl Writer {
    async fn send(&mut self, m: Message) -> Sent {
        match tokio::time::timeout(SEND_TIMEOUT, self.sink.send(m)).await {
            Ok(Ok(())) => Sent::Ok,
            Ok(Err(_)) => Sent::Stop,
            Err(_) => {
                self.app.metrics.live_dropped.inc();
                Sent::Stop
            }
        }
    }

    async fn close(&mut self, code: u16, reason: &'static str, wait: Duration) {
        let close = Message::Close(Some(CloseFrame {
            code,
            reason: Utf8Bytes::from_static(reason),
        }));
        let _ = tokio::time::timeout(wait, self.sink.send(close)).await;
    }
}

/// A token bucket: `per_s` messages a second, bursts of up to `burst`.
struct Bucket {
    tokens: f64,
    per_s: f64,
    burst: f64,
    last: Instant,
}

impl Bucket {
    fn new(per_s: f64) -> Self {
        let burst = per_s.max(5.0);
        Self {
            tokens: burst,
            per_s,
            burst,
            last: Instant::now(),
        }
    }
    fn take(&mut self) -> bool {
        let now = Instant::now();
        self.tokens = (self.tokens + now.duration_since(self.last).as_secs_f64() * self.per_s)
            .min(self.burst);
        self.last = now;
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }
}

/// Why the reader stopped.
#[derive(Clone, Copy, PartialEq)]
enum Ended {
    /// The client left, or the server is closing.
    Gone,
    /// A message over the size limit: the writer sends Close 1009.
    TooBig,
}

/// What the reader shares with the writer.
struct Shared {
    /// This client's frame rate, Hz (f64 bits).
    rate: AtomicU64,
    /// When the last pong came.
    last_pong: Mutex<Instant>,
    /// Why the reader stopped.
    ended: Mutex<Ended>,
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // Plain values: a panic while holding the lock cannot leave them inconsistent.
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// The refusal of a change without the token.
fn unauthorized(app: &AppState, what: &str) -> ErrorDetail {
    ErrorDetail::new(
        ErrorCode::Unauthorized,
        if app.config.token.is_some() {
            format!(
                "{what} needs the server's token (Authorization: Bearer …, ?token=… on the \
                 socket URL, or \"token\" in the message)"
            )
        } else {
            format!(
                "{what} is disabled on this server: it listens beyond loopback and no \
                 FEEDTRACK_TOKEN is configured"
            )
        },
        Some("token"),
    )
}

/// Carries out one control message; its reply.
async fn control(
    app: &AppState,
    c: ControlJson,
    authorized: bool,
    shared: &Shared,
) -> ServerMessage {
    let op = c.op();
    let with_rate = |mut clock: ClockJson| {
        clock.rate_hz = f64::from_bits(shared.rate.load(Ordering::Relaxed));
        ServerMessage::Ack {
            op: op.into(),
            clock,
        }
    };
    let error = |error: ErrorDetail| ServerMessage::Error {
        op: Some(op.into()),
        error,
    };
    if !matches!(c, ControlJson::Subscribe { .. }) && !authorized && !app.auth.token_ok(c.token()) {
        let what = if matches!(c, ControlJson::Telemetry { .. }) {
            "telemetry"
        } else {
            "changing the live run"
        };
        return error(unauthorized(app, what));
    }
    let engine = &app.live.engine;
    let r = match c {
        ControlJson::Telemetry {
            utc,
            unstretched_lengths_m,
            tensions_n,
            ..
        } => {
            let req = TelemetryRequest {
                utc,
                unstretched_lengths_m,
                tensions_n,
            };
            return match app.ingest.ingest(req).await {
                Ok(measured) => ServerMessage::Measured { measured },
                Err(e) => error(e.body().error),
            };
        }
        ControlJson::Subscribe { rate_hz: r } => {
            if !(r.is_finite() && (MIN_RATE_HZ..=ENGINE_HZ).contains(&r)) {
                return error(ErrorDetail::new(
                    ErrorCode::InvalidInput,
                    format!("rate_hz must be in [{MIN_RATE_HZ}, {ENGINE_HZ}], got {r}"),
                    Some("rate_hz"),
                ));
            }
            shared.rate.store(r.to_bits(), Ordering::Relaxed);
            engine.clock_op(ClockOp::Query).await
        }
        ControlJson::Pause { .. } => engine.clock_op(ClockOp::Pause).await,
        ControlJson::Resume { .. } => engine.clock_op(ClockOp::Resume).await,
        ControlJson::Speed { factor, .. } => engine.clock_op(ClockOp::Speed(factor)).await,
        ControlJson::Seek { t_s, .. } => engine.clock_op(ClockOp::Seek(t_s)).await,
        ControlJson::Now { .. } => engine.clock_op(ClockOp::Now).await,
        ControlJson::Replay { .. } => engine.clock_op(ClockOp::Replay).await,
        ControlJson::Scenario {
            preset, trajectory, ..
        } => app.live.scenario(preset, trajectory).await,
        ControlJson::Startup { .. } => app.live.startup().await,
    };
    match r {
        Ok(clock) => with_rate(clock),
        Err(e) => error(e),
    }
}

/// Reads control messages and pongs until the client leaves or `done` is cancelled.
async fn read(
    mut stream: SplitStream<WebSocket>,
    app: AppState,
    authorized: bool,
    shared: Arc<Shared>,
    replies: mpsc::Sender<Utf8Bytes>,
    done: CancellationToken,
) {
    let per_s = app.config.control_messages_per_s;
    let mut bucket = Bucket::new(per_s);
    loop {
        let msg = tokio::select! {
            _ = done.cancelled() => break,
            m = stream.next() => match m {
                Some(Ok(m)) => m,
                Some(Err(e)) => {
                    let text = e.to_string().to_lowercase();
                    if text.contains("too long") || text.contains("space limit") || text.contains("capacity") {
                        *lock(&shared.ended) = Ended::TooBig;
                    }
                    break;
                }
                None => break,
            },
        };
        if matches!(msg, Message::Text(_) | Message::Binary(_)) && !bucket.take() {
            let reply = ServerMessage::Error {
                op: None,
                error: ErrorDetail::new(
                    ErrorCode::RateLimited,
                    format!("at most {per_s} control messages a second; this one was dropped"),
                    None,
                ),
            };
            // A client flooding us gets at most one reply per dropped message it sends, and
            // none when its reply queue is full.
            let _ = replies.try_send(to_text(&reply));
            continue;
        }
        let reply = match msg {
            Message::Text(t) => Some(match feedtrack_api::parse::<ControlJson>(t.as_bytes()) {
                Ok(c) => control(&app, c, authorized, &shared).await,
                Err(e) => ServerMessage::Error {
                    // The op it meant, when the message says one (a refusal of a field of a
                    // known op is answered as that op's).
                    op: serde_json::from_slice::<serde_json::Value>(t.as_bytes())
                        .ok()
                        .and_then(|v| v.get("op")?.as_str().map(|o| o.chars().take(32).collect())),
                    error: e.body().error,
                },
            }),
            Message::Binary(_) => Some(ServerMessage::Error {
                op: None,
                error: ErrorDetail::new(
                    ErrorCode::BadBody,
                    "control messages are JSON text frames, not binary",
                    None,
                ),
            }),
            Message::Pong(_) => {
                *lock(&shared.last_pong) = Instant::now();
                None
            }
            Message::Close(_) => break,
            Message::Ping(_) => None,
        };
        if let Some(reply) = reply
            && replies.send(to_text(&reply)).await.is_err()
        {
            break;
        }
    }
    done.cancel();
}

/// Serves one WebSocket client until it leaves, stops reading, or the server shuts down.
pub async fn serve(socket: WebSocket, app: AppState, authorized: bool) {
    app.metrics.live_subscribers.inc();
    let (sink, stream) = socket.split();
    // Room for a second's budget of answers (20) and the refusals after it: a flood within
    // the budget cannot fill the queue and silence the rate_limited replies (bounded: a client
    // that never reads holds at most 64 small messages).
    let (reply_tx, mut reply_rx) = mpsc::channel::<Utf8Bytes>(64);
    let shared = Arc::new(Shared {
        rate: AtomicU64::new(DEFAULT_RATE_HZ.to_bits()),
        last_pong: Mutex::new(Instant::now()),
        ended: Mutex::new(Ended::Gone),
    });
    let done = CancellationToken::new();
    let shutdown = app.shutdown.clone();
    app.tracker.spawn(read(
        stream,
        app.clone(),
        authorized,
        shared.clone(),
        reply_tx,
        done.clone(),
    ));

    let mut frames = app.live.engine.subscribe();
    let mut w = Writer {
        sink,
        app: app.clone(),
    };
    let mut scenario_sent = 0u64;
    let mut next_send = tokio::time::Instant::now();
    let mut ping = tokio::time::interval(PING_EVERY);
    ping.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    loop {
        let sent = tokio::select! {
            _ = shutdown.cancelled() => {
                w.close(1001, "server shutting down", Duration::from_secs(1)).await;
                break;
            }
            _ = done.cancelled() => {
                if *lock(&shared.ended) == Ended::TooBig {
                    w.close(1009, "message too big (64 KiB at most)", Duration::from_millis(500)).await;
                }
                break;
            }
            Some(reply) = reply_rx.recv() => w.send(Message::Text(reply)).await,
            _ = ping.tick() => {
                let late = lock(&shared.last_pong).elapsed();
                if late > PONG_TIMEOUT {
                    app.metrics.live_dropped.inc();
                    w.close(1008, "not reading", Duration::from_millis(200)).await;
                    break;
                }
                w.send(Message::Ping(bytes::Bytes::new())).await
            }
            r = async {
                tokio::time::sleep_until(next_send).await;
                frames.changed().await
            } => {
                if r.is_err() {
                    break;
                }
                let latest = frames.borrow_and_update().clone();
                let mut sent = Sent::Ok;
                if latest.scenario.id != scenario_sent {
                    scenario_sent = latest.scenario.id;
                    sent = w.send(Message::Text(latest.scenario.text.clone())).await;
                }
                if let (Sent::Ok, Some(f)) = (&sent, &latest.frame) {
                    sent = w.send(Message::Text(f.text.clone())).await;
                }
                let period = Duration::from_secs_f64(1.0 / f64::from_bits(shared.rate.load(Ordering::Relaxed)));
                next_send = next_send_after(next_send, period, tokio::time::Instant::now());
                sent
            }
        };
        if matches!(sent, Sent::Stop) {
            break;
        }
    }
    done.cancel();
    app.metrics.live_subscribers.dec();
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The writer's pacing on instants the test chooses: the asked rate exactly, and no burst
    /// after a stall.
    #[test]
    fn frames_are_paced_at_the_asked_rate_and_never_burst() {
        let t0 = tokio::time::Instant::now();
        let period = Duration::from_secs_f64(1.0 / 30.0);
        // Sends that each take 5 ms: 60 in 60 periods all the same.
        let (mut slot, mut sent) = (t0, 0);
        while slot < t0 + period * 60 {
            sent += 1;
            slot = next_send_after(slot, period, slot + Duration::from_millis(5));
        }
        assert_eq!(sent, 60);
        // A client 1 s behind resumes from now: one frame, then one per period.
        let late = t0 + Duration::from_secs(1);
        let next = next_send_after(t0, period, late);
        assert_eq!(next, late);
        assert_eq!(next_send_after(next, period, next), next + period);
    }
}
