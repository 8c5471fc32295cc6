//! `feedtrack serve`: the HTTP API, the live WebSocket stream and the viewer's static files, in
//! one process (axum on tokio). The server holds no physics: every answer comes from
//! `feedtrack_api::ops`.
//!
//! * [`openapi`] — the route list, registered once, and the OpenAPI document built from it;
//! * [`handlers`] — the REST handlers; [`extract`] — the JSON body extractor;
//!   [`error`] — the one error → status mapping and the blocking-pool helper;
//! * [`live`] — the live engine and its WebSocket clients;
//! * [`auth`] — the access rules: token, `Origin`, `Host`, and the [`auth::Authorized`]
//!   extractor of every state-changing route;
//! * [`transport`] — the accept loop: connection caps (all, per client address), timeouts;
//! * [`config`] — flags over TOML; [`metrics`] — Prometheus.

pub mod auth;
pub mod config;
pub mod error;
pub mod extract;
pub mod handlers;
pub mod ingest;
pub mod live;
pub mod metrics;
pub mod openapi;
pub mod pool;
pub mod schedules;
pub mod statics;
pub mod store;
pub mod transport;

use std::sync::Arc;
use std::time::{Duration, Instant};

use axum::Router;
use axum::extract::{DefaultBodyLimit, MatchedPath, Request, State};
use axum::http::{HeaderName, HeaderValue, Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{any, get};
use feedtrack_api::ErrorCode;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;
use tower::ServiceBuilder;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::services::ServeDir;
use tower_http::trace::{DefaultOnResponse, TraceLayer};

use config::Config;
use error::HttpError;
use ingest::Ingest;
use live::{Clock, Engine, Live, SystemClock};
use metrics::{Metrics, RequestLabels, SolveLabels};
use pool::Pool;
use store::Store;

/// Longest request URI, bytes (longer: 414).
pub const MAX_URI_BYTES: usize = 8 * 1024;
/// Most bytes of all request headers together (more: 431).
pub const MAX_HEADER_BYTES: usize = 32 * 1024;

/// Shared by every handler: one pointer, cloned for every extractor and layer of every
/// request (a struct of a dozen handles cost a measurable share of a request to clone).
#[derive(Clone)]
pub struct AppState(Arc<Services>);

impl std::ops::Deref for AppState {
    type Target = Services;
    fn deref(&self) -> &Services {
        &self.0
    }
}

/// What [`AppState`] points to.
pub struct Services {
    /// Effective settings.
    pub config: Arc<Config>,
    /// The access rules (token, Origin, Host).
    pub auth: Arc<auth::Auth>,
    /// Metrics registry.
    pub metrics: Arc<Metrics>,
    /// The live run (its engine, and the changes to it).
    pub live: Arc<Live>,
    /// Telemetry in.
    pub ingest: Arc<Ingest>,
    /// The database (schedules, telemetry).
    pub store: Store,
    /// Every solving handler's slots, blocking pool, metrics and cancellation.
    pub pool: Pool,
    /// Cancelled on SIGTERM / Ctrl-C.
    pub shutdown: CancellationToken,
    /// Cancelled at half the shutdown deadline: solves still running stop (what finishes
    /// before it is answered whole).
    pub stop_work: CancellationToken,
    /// Live client tasks (waited for on shutdown).
    pub tracker: TaskTracker,
    /// Start time.
    pub started: Instant,
    /// The OpenAPI document, built once.
    pub openapi: bytes::Bytes,
    /// Permits for streamed answers being written (trajectories, simulations).
    pub streams: Arc<tokio::sync::Semaphore>,
    /// Requests answered (for the periodic summary line).
    pub answered: Arc<std::sync::atomic::AtomicU64>,
}

/// Requests between two summary lines in the log at `info`.
const SUMMARY_EVERY: u64 = 10_000;

async fn track(State(app): State<AppState>, req: Request, next: Next) -> Response {
    let matched = req.extensions().get::<MatchedPath>();
    let refused = extract::query_refusal(matched.map(MatchedPath::as_str), req.uri());
    let route = matched
        .map(|m| m.as_str().to_owned())
        .unwrap_or_else(|| "other".into());
    // Known methods only: any other name would be a new metrics label for ever.
    let method = match *req.method() {
        Method::GET
        | Method::POST
        | Method::HEAD
        | Method::OPTIONS
        | Method::PUT
        | Method::DELETE
        | Method::PATCH => req.method().to_string(),
        _ => "other".to_string(),
    };
    let t = Instant::now();
    let resp = match refused {
        Some(e) => e.into_response(),
        None => next.run(req).await,
    };
    app.metrics
        .requests
        .get_or_create(&RequestLabels {
            route: route.clone(),
            method,
            status: resp.status().as_u16(),
        })
        .inc();
    app.metrics
        .latency
        .get_or_create(&SolveLabels {
            kind: route.clone(),
        })
        .observe(t.elapsed().as_secs_f64());
    if resp.status().is_server_error() {
        tracing::warn!(route = %route, status = %resp.status(), "request failed");
    }
    let n = app
        .answered
        .fetch_add(1, std::sync::atomic::Ordering::Relaxed)
        + 1;
    if n % SUMMARY_EVERY == 0 {
        tracing::info!(
            requests = n,
            "requests answered so far (RUST_LOG=debug logs each)"
        );
    }
    resp
}

/// URIs, headers and declared bodies over the limits get the JSON error before any handler
/// runs (a body announced over the limit is refused before it is read: no `100 Continue`).
async fn limits(State(app): State<AppState>, req: Request, next: Next) -> Response {
    if let Some(e) = auth::host_refusal(&app, &req) {
        return e.into_response();
    }
    let limit = app.config.body_limit_bytes;
    if let Some(n) = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.parse::<u64>().ok())
        && n > limit as u64
    {
        return HttpError::new(
            ErrorCode::PayloadTooLarge,
            format!("the body has {n} bytes; the limit is {limit} (body_limit_bytes)"),
        )
        .into_response();
    }
    let uri_len = req.uri().to_string().len();
    if uri_len > MAX_URI_BYTES {
        return HttpError::new(
            ErrorCode::UriTooLong,
            format!("the request URI has {uri_len} bytes; the limit is {MAX_URI_BYTES}"),
        )
        .into_response();
    }
    let header_len: usize = req
        .headers()
        .iter()
        .map(|(k, v)| k.as_str().len() + v.len() + 4)
        .sum();
    if header_len > MAX_HEADER_BYTES {
        return HttpError::new(
            ErrorCode::HeadersTooLarge,
            format!("the request headers have {header_len} bytes; the limit is {MAX_HEADER_BYTES}"),
        )
        .into_response();
    }
    next.run(req).await
}

/// `OPTIONS` on an API route (what CORS does not answer: any `OPTIONS` without CORS, or one
/// that is not a preflight) is a 204 with the route's `Allow`, not a 405: the router's 405
/// names the route's methods (its `Allow` is set by the router, so this runs outside it), and
/// `OPTIONS` is always one of them. The other headers (security, request id, CORS) stay.
async fn options(req: Request, next: Next) -> Response {
    if req.method() != Method::OPTIONS || !req.uri().path().starts_with("/api/") {
        return next.run(req).await;
    }
    let resp = next.run(req).await;
    if resp.status() != StatusCode::METHOD_NOT_ALLOWED {
        return resp;
    }
    let Some(allow) = resp
        .headers()
        .get(header::ALLOW)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| HeaderValue::from_str(&format!("{v},OPTIONS")).ok())
    else {
        return resp;
    };
    let (mut parts, _) = resp.into_parts();
    parts.status = StatusCode::NO_CONTENT;
    parts.headers.insert(header::ALLOW, allow);
    parts.headers.remove(header::CONTENT_TYPE);
    parts.headers.remove(header::CONTENT_LENGTH);
    Response::from_parts(parts, axum::body::Body::empty())
}

/// Time allowed for a request's whole body.
pub const BODY_TIMEOUT: Duration = Duration::from_secs(30);

/// Answers of a known size between 256 B and 1 MiB (larger ones are written in pieces, streams
/// have no known size): compressed on the async workers, so a few milliseconds at most.
#[derive(Clone, Copy)]
struct Compressible;

impl tower_http::compression::Predicate for Compressible {
    fn should_compress<B: axum::body::HttpBody>(&self, response: &axum::http::Response<B>) -> bool {
        let len = response.body().size_hint().exact().or_else(|| {
            response
                .headers()
                .get(header::CONTENT_LENGTH)
                .and_then(|v| v.to_str().ok())
                .and_then(|v| v.parse::<u64>().ok())
        });
        response.status().is_success()
            && len.is_some_and(|n| (256..=pool::LARGE_ANSWER_BYTES as u64).contains(&n))
    }
}

/// The application: routes and layers.
pub fn router(app: AppState) -> Router {
    let (api, _) = openapi::api_routes().split_for_parts();
    let api = api
        .route("/api/{*rest}", any(handlers::api_not_found))
        .route("/api", any(handlers::api_not_found))
        .method_not_allowed_fallback(handlers::method_not_allowed);
    let static_files = ServeDir::new(&app.config.static_dir)
        .fallback(any(handlers::not_built).with_state(app.clone()));
    let static_files = Router::new()
        .fallback_service(static_files)
        .layer(middleware::from_fn_with_state(app.clone(), statics::guard));
    let cors = (!app.config.cors_origins.is_empty()).then(|| {
        let origins: Vec<HeaderValue> = app
            .config
            .cors_origins
            .iter()
            .filter_map(|o| HeaderValue::from_str(o).ok())
            .collect();
        // Every method and request header the API has, and the answer headers a page needs
        // (paging, request ids, caching, a created schedule's location).
        CorsLayer::new()
            .allow_origin(AllowOrigin::list(origins))
            .allow_methods([Method::GET, Method::POST, Method::DELETE, Method::OPTIONS])
            .allow_headers([
                header::CONTENT_TYPE,
                header::ACCEPT,
                header::AUTHORIZATION,
                HeaderName::from_static("idempotency-key"),
                header::IF_NONE_MATCH,
            ])
            .expose_headers([
                HeaderName::from_static("x-feedtrack-next-after"),
                HeaderName::from_static("x-request-id"),
                header::ETAG,
                header::LOCATION,
            ])
    });
    let request_id = HeaderName::from_static("x-request-id");
    let inner = api
        .route("/metrics", get(handlers::metrics))
        .route_layer(middleware::from_fn_with_state(app.clone(), track))
        .fallback_service(static_files)
        .layer(DefaultBodyLimit::max(app.config.body_limit_bytes))
        .layer(middleware::from_fn_with_state(app.clone(), limits))
        .layer(statics::security_headers())
        .layer(
            // Compressed on the async workers: only answers of a known, moderate size (the
            // viewer's files, JSON up to 8 MiB), at the fastest level, so a huge plan cannot
            // stall the live stream.
            tower_http::compression::CompressionLayer::new()
                .quality(tower_http::CompressionLevel::Fastest)
                .compress_when(Compressible),
        )
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(BODY_TIMEOUT))
        .layer(
            ServiceBuilder::new()
                .layer(SetRequestIdLayer::new(request_id.clone(), MakeRequestUuid))
                .layer(
                    TraceLayer::new_for_http()
                        .make_span_with(|req: &Request| {
                            let id = req
                                .headers()
                                .get("x-request-id")
                                .and_then(|v| v.to_str().ok())
                                .unwrap_or("-");
                            // The path only: a query may hold the token.
                            tracing::info_span!("http", method = %req.method(), path = %req.uri().path(), request_id = %id)
                        })
                        .on_response(
                            DefaultOnResponse::new()
                                .level(tracing::Level::DEBUG)
                                .latency_unit(tower_http::LatencyUnit::Micros),
                        ),
                )
                .layer(PropagateRequestIdLayer::new(request_id))
                .option_layer(cors),
        )
        .with_state(app);
    Router::new()
        .fallback_service(inner)
        .layer(middleware::from_fn(options))
}

/// Waits for SIGTERM or Ctrl-C (handlers registered by the caller before it announces itself,
/// so a signal right after start-up is never the default "terminate now").
async fn shutdown_signal(
    token: CancellationToken,
    #[cfg(unix)] mut term: Option<tokio::signal::unix::Signal>,
) {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match term.as_mut() {
            Some(s) => {
                s.recv().await;
            }
            None => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = term => {}
        _ = token.cancelled() => {}
    }
    tracing::info!("shutting down: finishing requests, closing live sockets");
    token.cancel();
}

/// A started server.
pub struct Running {
    /// The address it listens on.
    pub addr: std::net::SocketAddr,
    /// Cancel to shut down gracefully.
    pub shutdown: CancellationToken,
    /// Ends when the server has stopped.
    pub task: tokio::task::JoinHandle<Result<(), String>>,
}

impl AppState {
    /// The state for `config` on the system clock: metrics, the store, the live engine (its
    /// thread started), the OpenAPI document. Without a configured live trajectory, the live
    /// run tracks the catalogue source best placed now.
    pub fn new(config: Config) -> Result<AppState, String> {
        // Test hook: the wall clock starts at this instant (what the tests of the sky check
        // must not depend on the hour they run at). Never set in production.
        let clock = match std::env::var("FEEDTRACK_TEST_START_UTC") {
            Ok(t) => {
                let utc = feedtrack_solver::astro::Utc::parse(&t, "FEEDTRACK_TEST_START_UTC")
                    .map_err(|e| e.to_string())?;
                tracing::warn!(start = %t, "test hook: the server's wall clock is shifted");
                SystemClock::starting_at(utc)
            }
            Err(_) => SystemClock::new(),
        };
        Self::with_clock(config, Arc::new(clock))
    }

    /// [`AppState::new`] on `clock` (tests drive a [`live::ManualClock`]).
    pub fn with_clock(mut config: Config, clock: Arc<dyn Clock>) -> Result<AppState, String> {
        let metrics = Arc::new(Metrics::new());
        let shutdown = CancellationToken::new();
        let stop_work = CancellationToken::new();
        let configured = config.live_trajectory.clone();
        let best_source = configured.is_none();
        if best_source {
            match feedtrack_api::ops::best_track(
                &config.live_preset,
                clock.utc(),
                4.0 * 3600.0,
                1.0,
            ) {
                Some((name, t)) => {
                    tracing::info!(source = %name, "live run: tracking the best-placed catalogue source");
                    config.live_trajectory = Some(t);
                }
                None => {
                    tracing::info!(
                        "live run: the preset's own trajectory (no source up, or no site)"
                    )
                }
            }
        }
        let store =
            Store::open(&store::StoreOptions::of(&config)).map_err(|e| format!("database: {e}"))?;
        let pool = Pool::new(
            config.max_solves,
            metrics.clone(),
            stop_work.clone(),
            config.max_solve,
        );
        let first = live::build::build_run(1, &config.live_preset, config.live_trajectory.as_ref())
            .map_err(|e| format!("live scenario: {}", e.message))?;
        let core = live::engine::Core::new(first, config.live_speed, clock, metrics.clone());
        let engine = Engine::start(core, config.live_change_every, shutdown.clone())?;
        let startup = live::service::Startup::new(&config.live_preset, configured, best_source);
        let live = Arc::new(Live::new(engine.clone(), pool.clone(), startup, 1));
        let ingest = Ingest::new(&config.live_preset, pool.clone(), store.clone(), engine)
            .map_err(|e| format!("telemetry: {}", e.body().error.message))?;
        let config_streams = config.max_streams;
        Ok(AppState(Arc::new(Services {
            auth: Arc::new(auth::Auth::new(&config)),
            config: Arc::new(config),
            metrics,
            live,
            ingest: Arc::new(ingest),
            store,
            pool,
            shutdown,
            stop_work,
            tracker: TaskTracker::new(),
            started: Instant::now(),
            openapi: bytes::Bytes::from(openapi::document()),
            streams: Arc::new(tokio::sync::Semaphore::new(config_streams)),
            answered: Arc::new(std::sync::atomic::AtomicU64::new(0)),
        })))
    }
}

/// Binds and starts the server (without signal handling: see [`run`]).
pub async fn start(config: Config) -> Result<Running, String> {
    if config.token_required() && config.token.is_none() {
        tracing::warn!(
            "listening on {} without FEEDTRACK_TOKEN: the live run cannot be changed",
            config.bind
        );
    }
    let listener = tokio::net::TcpListener::bind(config.bind)
        .await
        .map_err(|e| format!("cannot listen on {}: {e}", config.bind))?;
    let addr = listener
        .local_addr()
        .map_err(|e| format!("cannot read the bound address: {e}"))?;
    let mut config = config;
    config.bind = addr;
    let app = AppState::new(config)?;
    schedules::restore_active(&app).await?;
    let (shutdown, tracker) = (app.shutdown.clone(), app.tracker.clone());
    let (limits, app_metrics) = (app.config.transport, app.metrics.clone());
    // Work still running at half the shutdown deadline is told to stop, so that the
    // connections drain (with an error or a cut stream) well before the deadline.
    let (signalled, stop_work) = (shutdown.clone(), app.stop_work.clone());
    tokio::spawn(async move {
        signalled.cancelled().await;
        tokio::time::sleep(limits.shutdown_deadline.mul_f64(0.5)).await;
        tracing::warn!("shutdown: stopping the solves still running");
        stop_work.cancel();
    });
    let router = router(app);
    let token = shutdown.clone();
    let metrics = app_metrics;
    let task = tokio::spawn(async move {
        transport::serve(listener, router, limits, token, move || {
            metrics.refused_connections.inc();
        })
        .await;
        tracker.close();
        let _ = tokio::time::timeout(Duration::from_secs(2), tracker.wait()).await;
        Ok(())
    });
    Ok(Running {
        addr,
        shutdown,
        task,
    })
}

/// Runs the server until SIGTERM or Ctrl-C.
pub async fn run(config: Config) -> Result<(), String> {
    #[cfg(unix)]
    let term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
    let running = start(config).await?;
    tokio::spawn(shutdown_signal(
        running.shutdown.clone(),
        #[cfg(unix)]
        term,
    ));
    // Let the Ctrl-C handler register too before we say where we are.
    tokio::task::yield_now().await;
    // The first line on stdout says where we are (tests and scripts read it).
    println!("feedtrack listening on http://{}", running.addr);
    tracing::info!(addr = %running.addr, "listening");
    running
        .task
        .await
        .map_err(|e| format!("server task: {e}"))??;
    tracing::info!("stopped");
    Ok(())
}
