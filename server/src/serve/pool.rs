//! The one way a handler solves: [`Pool::solve`] takes a slot (waiting at most [`SLOT_WAIT`],
//! else `503 busy`), runs the work on the blocking pool (never on an async worker, so no
//! client's solve can delay another's answer or the live stream), turns a panic into an
//! `internal` error, times it into the metrics, and hands the work a [`Cancel`] that says
//! when to stop: at its deadline, or when the server shuts down.

use std::sync::Arc;
use std::time::{Duration, Instant};

use feedtrack_api::{ApiError, ErrorCode};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio_util::sync::CancellationToken;

use super::metrics::Metrics;

/// How long a request waits for a free slot before it is answered `503 busy`.
pub const SLOT_WAIT: Duration = Duration::from_secs(2);
/// A streamed answer's piece waits at most this long for the client to take it (a reader
/// slower than that is dropped).
pub const STREAM_SEND_TIMEOUT: Duration = Duration::from_secs(10);

/// What a streaming producer hands its pieces to: `false` when the answer is to stop (the
/// client left or is too slow, or the server is stopping). An `Err` piece cuts the stream; an
/// empty piece is not sent, only asks whether the client is still there (and the server not
/// stopping), at no cost: a producer with long gaps between its pieces probes between them.
pub type Piece<'a> = dyn Fn(Result<bytes::Bytes, std::io::Error>) -> bool + Sync + 'a;

/// Answers larger than this are written in pieces while holding one of the slots of answers
/// being written (`max_streams`), so clients that never read cannot pile up built answers.
pub const LARGE_ANSWER_BYTES: usize = 1024 * 1024;
/// A large answer's pieces.
const PIECE_BYTES: usize = 256 * 1024;

/// The body of an answer already built: whole when small; in pieces holding `permit` until
/// the last piece is taken (or the client has gone) when large.
pub fn answer_body(bytes: bytes::Bytes, permit: Option<OwnedSemaphorePermit>) -> axum::body::Body {
    if bytes.len() <= LARGE_ANSWER_BYTES {
        return axum::body::Body::from(bytes);
    }
    let pieces = futures_util::stream::unfold((bytes, permit), |(mut rest, permit)| async move {
        if rest.is_empty() {
            // The permit is dropped with the state, after the last piece.
            return None;
        }
        let piece = rest.split_to(rest.len().min(PIECE_BYTES));
        Some((Ok::<_, std::io::Error>(piece), (rest, permit)))
    });
    axum::body::Body::from_stream(pieces)
}

/// When a solve should stop.
#[derive(Clone)]
pub struct Cancel {
    deadline: Instant,
    shutdown: CancellationToken,
}

impl Cancel {
    /// True while the work may go on (before its deadline, and the server is not stopping).
    pub fn go_on(&self) -> bool {
        !self.shutdown.is_cancelled() && Instant::now() < self.deadline
    }

    /// True once the server is stopping.
    pub fn stopping(&self) -> bool {
        self.shutdown.is_cancelled()
    }
}

/// Slots, the blocking pool, metrics and cancellation, for every solving handler.
#[derive(Clone)]
pub struct Pool {
    solves: Arc<Semaphore>,
    metrics: Arc<Metrics>,
    shutdown: CancellationToken,
    max_solve: Duration,
}

impl Pool {
    /// `slots` solves at once, each stopped after `max_solve` or at `shutdown`.
    pub fn new(
        slots: usize,
        metrics: Arc<Metrics>,
        shutdown: CancellationToken,
        max_solve: Duration,
    ) -> Self {
        Self {
            solves: Arc::new(Semaphore::new(slots)),
            metrics,
            shutdown,
            max_solve,
        }
    }

    /// A permit of `slots` (`what` names them in the refusal), waiting at most [`SLOT_WAIT`].
    pub async fn slot(
        &self,
        slots: &Arc<Semaphore>,
        what: &str,
    ) -> Result<OwnedSemaphorePermit, ApiError> {
        match tokio::time::timeout(SLOT_WAIT, slots.clone().acquire_owned()).await {
            Ok(Ok(p)) => Ok(p),
            _ => {
                self.metrics.busy.inc();
                Err(ApiError::new(
                    ErrorCode::Busy,
                    format!("every {what} slot is taken; try again shortly"),
                ))
            }
        }
    }

    /// A [`Cancel`] for work started now.
    pub fn cancel(&self) -> Cancel {
        Cancel {
            deadline: Instant::now() + self.max_solve,
            shutdown: self.shutdown.clone(),
        }
    }

    /// Runs `f` on the blocking pool in one of the solve slots, timed as `kind`.
    pub async fn solve<T, F>(&self, kind: &'static str, f: F) -> Result<T, ApiError>
    where
        F: FnOnce(&Cancel) -> Result<T, ApiError> + Send + 'static,
        T: Send + 'static,
    {
        let permit = self.slot(&self.solves, "solve").await?;
        match self.blocking(kind, permit, f).await? {
            // Stopped by the shutdown, not by its own time limit: say so.
            Err(_) if self.shutdown.is_cancelled() => Err(ApiError::new(
                ErrorCode::Busy,
                "the server is shutting down; this solve was stopped (try again once it is back)",
            )),
            r => r,
        }
    }

    /// [`Pool::solve`] with the answer serialised as JSON there too (a large answer's encoding
    /// is CPU work like its solve), and written in pieces holding a slot of `large` when it is
    /// over [`LARGE_ANSWER_BYTES`].
    pub async fn solve_json<T, F>(
        &self,
        kind: &'static str,
        large: &Arc<Semaphore>,
        f: F,
    ) -> Result<axum::response::Response, ApiError>
    where
        F: FnOnce(&Cancel) -> Result<T, ApiError> + Send + 'static,
        T: serde::Serialize + Send + 'static,
    {
        let bytes = self
            .solve(kind, move |cancel| {
                let answer = f(cancel)?;
                serde_json::to_vec(&answer)
                    .map(bytes::Bytes::from)
                    .map_err(|e| ApiError::new(ErrorCode::Internal, e.to_string()))
            })
            .await?;
        self.answer("application/json", bytes, large).await
    }

    /// The response of a built answer of type `mime` (a slot of `large` for a large one).
    pub async fn answer(
        &self,
        mime: &'static str,
        bytes: bytes::Bytes,
        large: &Arc<Semaphore>,
    ) -> Result<axum::response::Response, ApiError> {
        let permit = if bytes.len() > LARGE_ANSWER_BYTES {
            Some(self.slot(large, "large answer").await?)
        } else {
            None
        };
        let mut resp = axum::response::Response::new(answer_body(bytes, permit));
        resp.headers_mut().insert(
            axum::http::header::CONTENT_TYPE,
            axum::http::HeaderValue::from_static(mime),
        );
        Ok(resp)
    }

    /// A solve slot (for work that [`Pool::blocking`] runs later, e.g. a stream).
    pub async fn solve_slot(&self) -> Result<OwnedSemaphorePermit, ApiError> {
        self.slot(&self.solves, "solve").await
    }

    /// An answer streamed from the blocking pool: `produce` runs there holding `permit` (a
    /// slot of the caller's kind, until the last piece is taken or the client has gone) and
    /// hands its pieces to the body through a channel `depth` pieces deep.
    pub fn stream<F>(
        &self,
        kind: &'static str,
        permit: OwnedSemaphorePermit,
        depth: usize,
        produce: F,
    ) -> axum::body::Body
    where
        F: for<'a> FnOnce(&Cancel, &Piece<'a>) + Send + 'static,
    {
        let (tx, rx) = tokio::sync::mpsc::channel::<Result<bytes::Bytes, std::io::Error>>(depth);
        let handle = tokio::runtime::Handle::current();
        let pool = self.clone();
        tokio::spawn(async move {
            let _ = pool
                .blocking(kind, permit, move |cancel| {
                    let send = |piece: Result<bytes::Bytes, std::io::Error>| -> bool {
                        if cancel.stopping() {
                            return false;
                        }
                        if matches!(&piece, Ok(b) if b.is_empty()) {
                            return !tx.is_closed();
                        }
                        // (The timer is made inside the future: this thread has no runtime.)
                        let sent = handle.block_on(async {
                            tokio::time::timeout(STREAM_SEND_TIMEOUT, tx.send(piece)).await
                        });
                        matches!(sent, Ok(Ok(())))
                    };
                    produce(cancel, &send);
                })
                .await;
        });
        axum::body::Body::from_stream(futures_util::stream::unfold(rx, |mut rx| async move {
            rx.recv().await.map(|item| (item, rx))
        }))
    }

    /// Runs `f` on the blocking pool holding `permit` (a slot of the caller's kind), timed as
    /// `kind`; `Err` only when the work panicked.
    pub async fn blocking<R, F>(
        &self,
        kind: &'static str,
        permit: OwnedSemaphorePermit,
        f: F,
    ) -> Result<R, ApiError>
    where
        F: FnOnce(&Cancel) -> R + Send + 'static,
        R: Send + 'static,
    {
        let cancel = self.cancel();
        let t = Instant::now();
        let r = tokio::task::spawn_blocking(move || {
            // The slot lives as long as the work (a client that leaves does not free it).
            let _permit = permit;
            f(&cancel)
        })
        .await;
        self.metrics.observe_solve(kind, t.elapsed().as_secs_f64());
        r.map_err(|_| ApiError::new(ErrorCode::Internal, "the solve was interrupted"))
    }
}
