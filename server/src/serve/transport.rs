//! The connection layer under the router: accepting with a connection cap (all clients, and
//! per client address; a live socket keeps its connection's slots until it ends: see
//! [`ConnectionSlot`]), a header-read
//! timeout (hyper's, with a timer), an idle timeout on every connection (no byte read or
//! written for that long closes it — slow or stalled clients cannot hold a socket forever),
//! and a graceful shutdown that drains for at most a deadline, then drops what is left.

use std::collections::HashMap;
use std::future::Future;
use std::io;
use std::net::IpAddr;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;

use axum::Router;
use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
use hyper_util::server::conn::auto::Builder;
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tokio::time::{Instant, Sleep};
use tokio_util::sync::CancellationToken;
use tower::ServiceExt;

/// Transport limits (config keys in brackets).
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Most open connections; more are closed at accept (`max_connections`). A live socket
    /// holds its connection's slot until it ends.
    pub max_connections: usize,
    /// Most open connections of one client address (`max_connections_per_ip`).
    pub max_connections_per_ip: usize,
    /// Time allowed for a request's headers (`header_read_timeout_s`).
    pub header_read_timeout: Duration,
    /// A connection with no byte read or written for this long is closed (`idle_timeout_s`).
    pub idle_timeout: Duration,
    /// On shutdown, connections are drained for at most this long (`shutdown_deadline_s`).
    pub shutdown_deadline: Duration,
}

/// Open connections per client address (the per-IP cap).
struct PerIp {
    cap: usize,
    open: std::sync::Mutex<HashMap<IpAddr, usize>>,
}

impl PerIp {
    fn try_take(&self, ip: IpAddr) -> bool {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        let n = open.entry(ip).or_insert(0);
        if *n >= self.cap {
            return false;
        }
        *n += 1;
        true
    }

    fn release(&self, ip: IpAddr) {
        let mut open = self.open.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = open.get_mut(&ip) {
            *n -= 1;
            if *n == 0 {
                open.remove(&ip);
            }
        }
    }
}

/// The slots one connection holds: one of `max_connections` and one of its address's
/// `max_connections_per_ip`, given back when dropped.
pub struct ConnectionPermit {
    _global: OwnedSemaphorePermit,
    ip: IpAddr,
    per_ip: Arc<PerIp>,
}

impl Drop for ConnectionPermit {
    fn drop(&mut self) {
        self.per_ip.release(self.ip);
    }
}

/// A connection's permit, shared: the connection task holds one clone and every request on
/// it carries another in its extensions, so a handler that takes the connection over (the
/// live socket's upgrade, which ends hyper's connection task) keeps the slots for as long as
/// it runs by moving its clone into the upgraded task.
#[derive(Clone)]
pub struct ConnectionSlot(pub Arc<ConnectionPermit>);

/// A TCP stream that fails with `TimedOut` once it has been idle for `idle`.
pub struct IdleStream {
    inner: TcpStream,
    timer: Pin<Box<Sleep>>,
    idle: Duration,
}

impl IdleStream {
    fn new(inner: TcpStream, idle: Duration) -> Self {
        Self {
            inner,
            timer: Box::pin(tokio::time::sleep(idle)),
            idle,
        }
    }

    fn activity<T>(&mut self, r: Poll<io::Result<T>>, cx: &mut Context<'_>) -> Poll<io::Result<T>> {
        match r {
            Poll::Ready(v) => {
                self.timer.as_mut().reset(Instant::now() + self.idle);
                Poll::Ready(v)
            }
            Poll::Pending => match self.timer.as_mut().poll(cx) {
                Poll::Ready(()) => Poll::Ready(Err(io::Error::new(
                    io::ErrorKind::TimedOut,
                    "connection idle for too long",
                ))),
                Poll::Pending => Poll::Pending,
            },
        }
    }
}

impl AsyncRead for IdleStream {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<io::Result<()>> {
        let r = Pin::new(&mut self.inner).poll_read(cx, buf);
        self.activity(r, cx)
    }
}

impl AsyncWrite for IdleStream {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<io::Result<usize>> {
        let r = Pin::new(&mut self.inner).poll_write(cx, buf);
        self.activity(r, cx)
    }
    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        let r = Pin::new(&mut self.inner).poll_flush(cx);
        self.activity(r, cx)
    }
    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<io::Result<()>> {
        Pin::new(&mut self.inner).poll_shutdown(cx)
    }
}

/// Serves `router` on `listener` until `shutdown`, then drains within the deadline.
pub async fn serve(
    listener: TcpListener,
    router: Router,
    limits: Limits,
    shutdown: CancellationToken,
    on_refused: impl Fn() + Send + 'static,
) {
    let slots = Arc::new(Semaphore::new(limits.max_connections));
    let per_ip = Arc::new(PerIp {
        cap: limits.max_connections_per_ip,
        open: std::sync::Mutex::new(HashMap::new()),
    });
    let graceful = GracefulShutdown::new();
    let mut builder = Builder::new(TokioExecutor::new());
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_read_timeout)
        // Room above the router's own URI (8 KiB) and header (32 KiB) limits, so that those
        // answer with the JSON error rather than hyper's bodiless one.
        .max_buf_size(96 * 1024)
        .max_headers(1024);
    builder.http2().timer(TokioTimer::new());
    loop {
        let (stream, peer) = tokio::select! {
            _ = shutdown.cancelled() => break,
            r = listener.accept() => match r {
                Ok(s) => s,
                Err(e) => {
                    // Out of descriptors and the like: wait a little, do not spin.
                    tracing::warn!("accept failed: {e}");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                    continue;
                }
            },
        };
        let ip = peer.ip().to_canonical();
        // Refused at once (closed, nothing read): a full server, or one address holding its
        // share, costs a refused client one accept and no memory.
        let Ok(global) = slots.clone().try_acquire_owned() else {
            tracing::debug!(peer = %ip, "connection refused: max_connections open");
            on_refused();
            drop(stream);
            continue;
        };
        if !per_ip.try_take(ip) {
            tracing::debug!(peer = %ip, "connection refused: max_connections_per_ip open from this address");
            on_refused();
            drop((global, stream));
            continue;
        }
        tracing::trace!(peer = %ip, "connection accepted");
        let slot = ConnectionSlot(Arc::new(ConnectionPermit {
            _global: global,
            ip,
            per_ip: per_ip.clone(),
        }));
        let _ = stream.set_nodelay(true);
        let io = TokioIo::new(IdleStream::new(stream, limits.idle_timeout));
        let request_slot = slot.clone();
        let service = TowerToHyperService::new(router.clone().map_request(
            move |mut req: axum::http::Request<hyper::body::Incoming>| {
                req.extensions_mut().insert(request_slot.clone());
                req
            },
        ));
        let conn = builder
            .serve_connection_with_upgrades(io, service)
            .into_owned();
        let conn = graceful.watch(conn);
        tokio::spawn(async move {
            let _ = conn.await;
            drop(slot);
        });
    }
    drop(listener);
    if tokio::time::timeout(limits.shutdown_deadline, graceful.shutdown())
        .await
        .is_err()
    {
        tracing::warn!(
            "shutdown deadline ({:?}) reached: closing the connections still open",
            limits.shutdown_deadline
        );
    }
}
