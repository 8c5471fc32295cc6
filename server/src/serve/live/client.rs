//! One WebSocket client: a reader task (control messages, pongs) and a writer loop (the latest
//! frame at the client's rate, replies, pings, the Close frame on shutdown).

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use axum::extract::ws::{CloseFrame, Message, Utf8Bytes, WebSocket};
use feedtrack_api::wire::{ControlJson, ServerMessage, TelemetryRequest};
use futures_util::stream::{SplitSink, SplitStream};
use futures_util::{SinkExt, StreamExt};
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::engine::Engine;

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

/// What the writer does after a send.
enum Sent {
    Ok,
    /// The socket is gone or stuck: stop.
    Stop,
}

/// The writing half of a client.
struct Writer {
    sink: SplitSink<WebSocket, Message>,
    engine: Arc<Engine>,
}

impl Writer {
    async fn send(&mut self, m: Message) -> Sent {
        match tokio::time::timeout(SEND_TIMEOUT, self.sink.send(m)).await {
            Ok(Ok(())) => Sent::Ok,
            Ok(Err(_)) => Sent::Stop,
            Err(_) => {
                self.engine.metrics.live_dropped.inc();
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

/// Reads control messages and pongs until the client leaves or `done` is cancelled.
#[allow(clippy::too_many_arguments)]
async fn read(
    mut stream: SplitStream<WebSocket>,
    engine: Arc<Engine>,
    authorized: bool,
    per_s: f64,
    rate: Arc<AtomicU64>,
    last_pong: Arc<Mutex<Instant>>,
    replies: mpsc::Sender<Utf8Bytes>,
    done: CancellationToken,
    ended: Arc<Mutex<Ended>>,
) {
    let mut bucket = Bucket::new(per_s);
    loop {
        let msg = tokio::select! {
            _ = done.cancelled() => break,
            m = stream.next() => match m {
                Some(Ok(m)) => m,
                Some(Err(e)) => {
                    let text = e.to_string().to_lowercase();
                    if text.contains("too long") || text.contains("space limit") || text.contains("capacity") {
                        *ended.lock().unwrap_or_else(|p| p.into_inner()) = Ended::TooBig;
                    }
                    break;
                }
                None => break,
            },
        };
        if matches!(msg, Message::Text(_) | Message::Binary(_)) && !bucket.take() {
            let reply = ServerMessage::Error {
                op: None,
                error: feedtrack_api::ErrorDetail::new(
                    feedtrack_api::ErrorCode::RateLimited,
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
                Ok(ControlJson::Telemetry {
                    utc,
                    unstretched_lengths_m,
                    tensions_n,
                    token,
                }) => {
                    let req = TelemetryRequest {
                        utc,
                        unstretched_lengths_m,
                        tensions_n,
                    };
                    if !authorized && !engine.token_ok(token.as_deref()) {
                        ServerMessage::Error {
                            op: Some("telemetry".into()),
                            error: feedtrack_api::ErrorDetail::new(
                                feedtrack_api::ErrorCode::Unauthorized,
                                "telemetry needs the server's token",
                                Some("token"),
                            ),
                        }
                    } else {
                        match engine.ingest(&req).await {
                            Ok(measured) => ServerMessage::Measured { measured },
                            Err(e) => ServerMessage::Error {
                                op: Some("telemetry".into()),
                                error: e.body().error,
                            },
                        }
                    }
                }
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
            }),
            Message::Binary(_) => Some(ServerMessage::Error {
                op: None,
                error: feedtrack_api::ErrorDetail::new(
                    feedtrack_api::ErrorCode::BadBody,
                    "control messages are JSON text frames, not binary",
                    None,
                ),
            }),
            Message::Pong(_) => {
                *last_pong.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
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
pub async fn serve(
    socket: WebSocket,
    engine: Arc<Engine>,
    authorized: bool,
    control_per_s: f64,
    shutdown: CancellationToken,
    tracker: TaskTracker,
) {
    engine.metrics.live_subscribers.inc();
    let ended = Arc::new(Mutex::new(Ended::Gone));
    let (sink, stream) = socket.split();
    // Room for a second's budget of answers (20) and the refusals after it: a flood within
    // the budget cannot fill the queue and silence the rate_limited replies (bounded: a client
    // that never reads holds at most 64 small messages).
    let (reply_tx, mut reply_rx) = mpsc::channel::<Utf8Bytes>(64);
    let rate = Arc::new(AtomicU64::new(DEFAULT_RATE_HZ.to_bits()));
    let last_pong = Arc::new(Mutex::new(Instant::now()));
    let done = CancellationToken::new();
    tracker.spawn(read(
        stream,
        engine.clone(),
        authorized,
        control_per_s,
        rate.clone(),
        last_pong.clone(),
        reply_tx,
        done.clone(),
        ended.clone(),
    ));

    let mut w = Writer {
        sink,
        engine: engine.clone(),
    };
    let mut frames = engine.subscribe();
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
                if *ended.lock().unwrap_or_else(|p| p.into_inner()) == Ended::TooBig {
                    w.close(1009, "message too big (64 KiB at most)", Duration::from_millis(500)).await;
                }
                break;
            }
            Some(reply) = reply_rx.recv() => w.send(Message::Text(reply)).await,
            _ = ping.tick() => {
                let late = last_pong.lock().unwrap_or_else(|p| p.into_inner()).elapsed();
                if late > PONG_TIMEOUT {
                    engine.metrics.live_dropped.inc();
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
                    sent = w.send(Message::Text(latest.scenario.message.clone())).await;
                }
                if matches!(sent, Sent::Ok) && latest.text.as_str() != "{}" {
                    sent = w.send(Message::Text(latest.text.clone())).await;
                }
                let period = Duration::from_secs_f64(1.0 / f64::from_bits(rate.load(Ordering::Relaxed)));
                let now = tokio::time::Instant::now();
                next_send += period;
                if next_send + period < now {
                    next_send = now;
                }
                sent
            }
        };
        if matches!(sent, Sent::Stop) {
            break;
        }
    }
    done.cancel();
    engine.metrics.live_subscribers.dec();
}
