//! Prometheus metrics (`GET /metrics`, text exposition format).

use std::sync::atomic::AtomicI64;

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;

/// Labels of a request counter.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabels {
    /// Route template, e.g. `/api/v1/presets/{name}`.
    pub route: String,
    /// HTTP method.
    pub method: String,
    /// Status code.
    pub status: u16,
}

/// Labels of the solve-time histogram.
#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct SolveLabels {
    /// `cable`, `inverse`, `forward`, `modes`, `trajectory`, `workspace`, `plan` or `live`.
    pub kind: String,
}

/// All metrics of the server.
pub struct Metrics {
    registry: Registry,
    /// Requests by route, method and status.
    pub requests: Family<RequestLabels, Counter>,
    /// Request latency by route.
    pub latency: Family<SolveLabels, Histogram>,
    /// Time spent solving, by kind.
    pub solve_seconds: Family<SolveLabels, Histogram>,
    /// Connected live subscribers.
    pub live_subscribers: Gauge<i64, AtomicI64>,
    /// Live clients dropped for not reading.
    pub live_dropped: Counter,
    /// Connections closed at accept (over `max_connections`).
    pub refused_connections: Counter,
    /// Requests refused because the server was busy (`max_streams`, `max_solves`).
    pub busy: Counter,
    /// Live frames whose solve failed or panicked.
    pub live_frame_errors: Counter,
}

impl Metrics {
    /// A fresh registry with every metric registered.
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("feedtrack");
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register(
            "http_requests",
            "HTTP requests by route, method and status",
            requests.clone(),
        );
        let latency = Family::<SolveLabels, Histogram>::new_with_constructor(|| {
            Histogram::new(exponential_buckets(1e-5, 3.0, 12))
        });
        registry.register(
            "http_request_duration_seconds",
            "HTTP request latency by route (label kind = route)",
            latency.clone(),
        );
        let solve_seconds = Family::<SolveLabels, Histogram>::new_with_constructor(|| {
            Histogram::new(exponential_buckets(1e-6, 4.0, 12))
        });
        registry.register(
            "solve_duration_seconds",
            "Time spent in the solver by kind of request",
            solve_seconds.clone(),
        );
        let live_subscribers = Gauge::<i64, AtomicI64>::default();
        registry.register(
            "live_subscribers",
            "WebSocket clients of the live stream",
            live_subscribers.clone(),
        );
        let live_dropped = Counter::default();
        registry.register(
            "live_dropped_clients",
            "Live clients dropped because they stopped reading",
            live_dropped.clone(),
        );
        let refused_connections = Counter::default();
        registry.register(
            "refused_connections",
            "Connections closed at accept because max_connections were open",
            refused_connections.clone(),
        );
        let busy = Counter::default();
        registry.register(
            "busy",
            "Requests refused with 503 because the solve or stream slots were full",
            busy.clone(),
        );
        let live_frame_errors = Counter::default();
        registry.register(
            "live_frame_errors",
            "Live frames whose solve failed or panicked (the next frame is solved anyway)",
            live_frame_errors.clone(),
        );
        Self {
            registry,
            requests,
            latency,
            solve_seconds,
            live_subscribers,
            live_dropped,
            refused_connections,
            busy,
            live_frame_errors,
        }
    }

    /// Records the time of one solve.
    pub fn observe_solve(&self, kind: &str, seconds: f64) {
        self.solve_seconds
            .get_or_create(&SolveLabels { kind: kind.into() })
            .observe(seconds);
    }

    /// The text exposition.
    pub fn render(&self) -> String {
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}
