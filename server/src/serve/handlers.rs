//! REST handlers: each takes its request through [`ApiJson`], calls `feedtrack_api::ops` (the
//! same functions as the command line) and answers JSON, or an [`HttpError`].

use std::time::Instant;

use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use feedtrack_api::encode::{TrajectoryEncoder, TrajectoryFormat, plan as plan_encode};
use feedtrack_api::ops::{self, TrajectoryStream};
use feedtrack_api::wire::{
    CableAnswer, CableRequest, CatalogueEntry, ForwardRequest, InverseRequest, ModesAnswer,
    ModesRequest, PlanAnswer, PlanRequest, PresetJson, SampleJson, SolveAnswer, TrajectoryRequest,
    TrajectorySummary, WorkspaceJson,
};
use feedtrack_api::{ApiError, ErrorBody, ErrorCode};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::AppState;
use super::error::{HttpError, blocking, slot};
use super::extract::{ApiJson, ApiQuery};

/// `GET /health`.
#[derive(Serialize, ToSchema)]
pub struct Health {
    /// `ok`.
    status: &'static str,
    /// Server version.
    version: &'static str,
    /// Seconds since start.
    uptime_s: f64,
    /// Preset of the live run.
    live_preset: String,
    /// The database: whether writes are committed, where it is, what it holds.
    store: super::store::StoreHealth,
}

#[utoipa::path(get, path = "/health", tag = "meta",
    responses((status = 200, description = "Alive (`status` is always `ok` while the server \
                answers); `store.state` says whether writes are committed (`full`: the disk or \
                the size cap is full, reads still work)", body = Health)))]
pub async fn health(State(app): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        uptime_s: app.started.elapsed().as_secs_f64(),
        live_preset: app.live.scenario_info().0,
        store: app.live.store.health(),
    })
}

#[utoipa::path(get, path = "/presets", tag = "presets",
    responses((status = 200, description = "Every built-in system", body = Vec<PresetJson>)))]
pub async fn presets() -> Json<Vec<PresetJson>> {
    Json(ops::presets())
}

#[utoipa::path(get, path = "/presets/{name}", tag = "presets",
    params(("name" = String, Path, description = "paper-3-cable or fast-like")),
    responses((status = 200, description = "The preset", body = PresetJson),
              (status = 404, description = "No such preset", body = ErrorBody)))]
pub async fn preset(
    name: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<PresetJson>, HttpError> {
    let Path(name) = name.map_err(path_error)?;
    Ok(Json(ops::preset(&name)?))
}

/// A path parameter that cannot be read (not UTF-8): the shared JSON error.
fn path_error(e: axum::extract::rejection::PathRejection) -> HttpError {
    HttpError::new(ErrorCode::NotFound, e.body_text())
}

/// Query of `GET /presets/{name}/workspace`.
#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceQuery {
    /// Azimuth step, deg (default 10).
    #[param(minimum = 0.5, maximum = 90.0)]
    azimuth_step_deg: Option<f64>,
    /// Zenith-angle step, deg (default 5).
    #[param(minimum = 0.5, maximum = 90.0)]
    zenith_step_deg: Option<f64>,
}

#[utoipa::path(get, path = "/presets/{name}/workspace", tag = "presets",
    params(("name" = String, Path, description = "a preset with a reflector (fast-like)"), WorkspaceQuery),
    responses((status = 200, description = "Feasibility and tension margin over the focal cap \
                (azimuth × zenith angle, cabin tilted as when tracking)", body = WorkspaceJson),
              (status = 404, description = "No such preset", body = ErrorBody),
              (status = 422, description = "Bad steps, an unknown query parameter (named in \
                `field`), or a preset without a reflector", body = ErrorBody)))]
pub async fn workspace(
    State(app): State<AppState>,
    name: Result<Path<String>, axum::extract::rejection::PathRejection>,
    ApiQuery(q): ApiQuery<WorkspaceQuery>,
) -> Result<Json<WorkspaceJson>, HttpError> {
    let Path(name) = name.map_err(path_error)?;
    let permit = slot(&app.solves, "solve", || app.metrics.busy.inc()).await?;
    let t = Instant::now();
    let w = blocking(move || {
        // The slot lives as long as the work (a client that leaves does not free it early).
        let _permit = permit;
        ops::workspace(
            &name,
            q.azimuth_step_deg.unwrap_or(10.0),
            q.zenith_step_deg.unwrap_or(5.0),
        )
    })
    .await;
    app.metrics
        .observe_solve("workspace", t.elapsed().as_secs_f64());
    Ok(Json(w?))
}

#[utoipa::path(get, path = "/catalogue", tag = "presets",
    responses((status = 200, description = "Built-in radio sources (J2000, rounded; check a \
                catalogue before real pointing)", body = Vec<CatalogueEntry>)))]
pub async fn catalogue() -> Json<Vec<CatalogueEntry>> {
    Json(ops::catalogue())
}

/// Solves on the request's thread (fast, bounded work), timed into the metrics.
fn timed<Req, Resp>(
    app: &AppState,
    kind: &str,
    req: &Req,
    f: fn(&Req) -> Result<Resp, ApiError>,
) -> Result<Json<Resp>, HttpError> {
    let t = Instant::now();
    let answer = f(req);
    app.metrics.observe_solve(kind, t.elapsed().as_secs_f64());
    Ok(Json(answer?))
}

#[utoipa::path(post, path = "/cable", tag = "solve", request_body = CableRequest,
    responses((status = 200, description = "The cable's forces and shape", body = CableAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid or impossible cable", body = ErrorBody)))]
pub async fn cable(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<CableRequest>,
) -> Result<Json<CableAnswer>, HttpError> {
    timed(&app, "cable", &req, ops::cable)
}

#[utoipa::path(post, path = "/inverse", tag = "solve", request_body = InverseRequest,
    responses((status = 200, description = "Every cable's length and forces, with `stability`; \
                `feasible: false` with `violations` when the equilibrium breaks a verdict \
                (tension limits along the whole cable, clearance, stability)", body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input, or a pose that needs a cable to push \
                (code `infeasible`, naming the cables) or has no equilibrium", body = ErrorBody)))]
pub async fn inverse(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<InverseRequest>,
) -> Result<Json<SolveAnswer>, HttpError> {
    timed(&app, "inverse", &req, ops::inverse)
}

#[utoipa::path(post, path = "/forward", tag = "solve", request_body = ForwardRequest,
    responses((status = 200, description = "The pose and cable forces, with `stability` and \
                verdicts; with `equilibria: \"all\"` every distinct equilibrium found",
                body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input or no equilibrium", body = ErrorBody)))]
pub async fn forward(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<ForwardRequest>,
) -> Result<Json<SolveAnswer>, HttpError> {
    // Cold forward solves can take milliseconds: keep them off the async workers.
    let permit = slot(&app.solves, "solve", || app.metrics.busy.inc()).await?;
    let t = Instant::now();
    let answer = blocking(move || {
        let _permit = permit;
        ops::forward(&req)
    })
    .await;
    app.metrics
        .observe_solve("forward", t.elapsed().as_secs_f64());
    Ok(Json(answer?))
}

#[utoipa::path(post, path = "/modes", tag = "solve", request_body = ModesRequest,
    responses((status = 200, description = "The tangent stiffness (lengths held), the mass \
                matrix, the natural modes lowest first, stability, and the deflection under \
                `load`", body = ModesAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input, or a pose with no all-tension \
                equilibrium (code `infeasible`)", body = ErrorBody)))]
pub async fn modes(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<ModesRequest>,
) -> Result<Json<ModesAnswer>, HttpError> {
    timed(&app, "modes", &req, ops::modes)
}

/// The JSON answer of `POST /trajectory` (written as the samples are solved).
#[derive(Serialize, ToSchema)]
pub struct TrajectoryAnswer {
    /// One entry per sample.
    samples: Vec<SampleJson>,
    /// Totals, after the samples.
    #[serde(flatten)]
    summary: TrajectorySummary,
}

fn negotiate(headers: &HeaderMap) -> (TrajectoryFormat, &'static str) {
    let accept = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if accept.contains("text/csv") {
        (TrajectoryFormat::Csv, "text/csv; charset=utf-8")
    } else if accept.contains("application/x-ndjson") {
        (TrajectoryFormat::Ndjson, "application/x-ndjson")
    } else {
        (TrajectoryFormat::Json, "application/json")
    }
}

#[utoipa::path(post, path = "/trajectory", tag = "solve", request_body = TrajectoryRequest,
    responses((status = 200, description = "One solution per sample, streamed as solved: JSON \
                (default), CSV (`Accept: text/csv`, one row per sample and cable) or NDJSON \
                (`Accept: application/x-ndjson`, one sample per line). A sample that cannot be \
                solved carries its own `status` and `error`.",
                content((TrajectoryAnswer = "application/json"),
                        (String = "application/x-ndjson"),
                        (String = "text/csv"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid trajectory or more samples than the limit \
                (code `too_many_samples`)", body = ErrorBody)))]
pub async fn trajectory(
    State(app): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<TrajectoryRequest>,
) -> Result<Response, HttpError> {
    let stream = ops::trajectory_stream_within(&req, &app.config.budget)?;
    // Samples per hand-over between the solving and the encoding thread: fewer when each
    // sample carries curves (a full sample with 1000 points on 6 cables is ~360 kB of JSON).
    let batch = match req.detail {
        feedtrack_api::wire::Detail::Full if req.curve_points > 0 => 1,
        _ => 128,
    };
    let permit = slot(&app.streams, "trajectory stream", || app.metrics.busy.inc()).await?;
    let (format, mime) = negotiate(&headers);
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Bytes, std::io::Error>>(4);
    let metrics = app.metrics.clone();
    let handle = tokio::runtime::Handle::current();
    tokio::task::spawn_blocking(move || {
        let t = Instant::now();
        let send = |b: Bytes| -> bool {
            // A reader that takes more than STREAM_SEND_TIMEOUT for one piece is dropped.
            // (The timer is made inside the future: the encoder thread has no runtime context.)
            let sent = handle.block_on(async {
                tokio::time::timeout(STREAM_SEND_TIMEOUT, tx.send(Ok(b))).await
            });
            matches!(sent, Ok(Ok(())))
        };
        encode_pipelined(stream, format, batch, &send);
        metrics.observe_solve("trajectory", t.elapsed().as_secs_f64());
        drop(permit);
    });
    let body = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    });
    let mut resp = Response::new(Body::from_stream(body));
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    Ok(resp)
}

/// Solves on this thread and encodes on a second one (encoding costs more than solving), handing
/// pieces of about 256 KiB to the response body. A client that goes away ends both.
/// A trajectory answer's piece waits at most this long for the client to take it.
pub const STREAM_SEND_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

fn encode_pipelined(
    mut stream: TrajectoryStream,
    format: TrajectoryFormat,
    batch_len: usize,
    send: &(dyn Fn(Bytes) -> bool + Sync),
) {
    const CHUNK: usize = 256 * 1024;
    let queue = if batch_len == 1 { 2 } else { 8 };
    let (samples_tx, samples_rx) = std::sync::mpsc::sync_channel::<Vec<SampleJson>>(queue);
    std::thread::scope(|scope| {
        let encoder = scope.spawn(move || {
            let mut enc = TrajectoryEncoder::new(format);
            let mut buf = Vec::with_capacity(CHUNK + 16 * 1024);
            enc.start(&mut buf);
            for batch in samples_rx.iter() {
                for s in &batch {
                    enc.sample(&mut buf, s);
                }
                if buf.len() >= CHUNK {
                    let piece = std::mem::replace(&mut buf, Vec::with_capacity(CHUNK + 16 * 1024));
                    if !send(Bytes::from(piece)) {
                        return None;
                    }
                }
            }
            Some((enc, buf))
        });
        let mut batch = Vec::with_capacity(batch_len);
        for s in stream.by_ref() {
            batch.push(s);
            if batch.len() == batch_len
                && samples_tx
                    .send(std::mem::replace(&mut batch, Vec::with_capacity(batch_len)))
                    .is_err()
            {
                break;
            }
        }
        if !batch.is_empty() {
            let _ = samples_tx.send(batch);
        }
        drop(samples_tx);
        if let Ok(Some((mut enc, mut buf))) = encoder.join() {
            enc.finish(&mut buf, &stream.summary());
            let _ = send(Bytes::from(buf));
        }
    });
}

#[utoipa::path(post, path = "/plan", tag = "solve", request_body = PlanRequest,
    responses((status = 200, description = "Each observation's track and the slews between them, \
                with a feasibility report per item: JSON (default), CSV (`Accept: text/csv`, one row \
                per item and cable) or NDJSON (`Accept: application/x-ndjson`, one item per line)",
                content((PlanAnswer = "application/json"), (String = "application/x-ndjson"), (String = "text/csv"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid observations or limits, or more samples than \
                the limit (code `too_many_samples`)", body = ErrorBody)))]
pub async fn plan(
    State(app): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<PlanRequest>,
) -> Result<Response, HttpError> {
    let permit = slot(&app.solves, "solve", || app.metrics.busy.inc()).await?;
    let t = Instant::now();
    let deadline = std::time::Instant::now() + app.config.max_solve;
    let budget = app.config.budget;
    let p = blocking(move || {
        let _permit = permit;
        ops::plan_until(&req, &budget, &|| std::time::Instant::now() < deadline)
    })
    .await;
    app.metrics.observe_solve("plan", t.elapsed().as_secs_f64());
    let p = p?;
    let internal = |e: &dyn std::fmt::Display| HttpError::new(ErrorCode::Internal, e.to_string());
    Ok(match negotiate(&headers) {
        (TrajectoryFormat::Csv, mime) => (
            [(header::CONTENT_TYPE, mime)],
            plan_encode::plan_csv(&p).map_err(|e| internal(&e))?,
        )
            .into_response(),
        (TrajectoryFormat::Ndjson, mime) => (
            [(header::CONTENT_TYPE, mime)],
            plan_encode::plan_ndjson(&p).map_err(|e| internal(&e))?,
        )
            .into_response(),
        _ => Json(p).into_response(),
    })
}

/// `GET /metrics`.
pub async fn metrics(State(app): State<AppState>) -> Response {
    (
        [(
            header::CONTENT_TYPE,
            "application/openmetrics-text; version=1.0.0; charset=utf-8",
        )],
        app.metrics.render(),
    )
        .into_response()
}

/// `GET /api/v1/openapi.json`: the document, built once at start.
pub async fn openapi(State(app): State<AppState>) -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        app.openapi.clone(),
    )
        .into_response()
}

/// Any other path under `/api`: a JSON 404.
pub async fn api_not_found(uri: axum::http::Uri) -> HttpError {
    HttpError::new(
        ErrorCode::NotFound,
        format!(
            "no such endpoint: {} (see /api/v1/openapi.json)",
            uri.path()
        ),
    )
}

/// A known path with another method: a JSON 405.
pub async fn method_not_allowed(method: axum::http::Method, uri: axum::http::Uri) -> HttpError {
    HttpError::new(
        ErrorCode::MethodNotAllowed,
        format!(
            "{method} is not allowed on {} (see /api/v1/openapi.json)",
            uri.path()
        ),
    )
}

/// What `/` says before the viewer is built (other missing files: a JSON 404).
pub async fn not_built(State(app): State<AppState>, uri: axum::http::Uri) -> Response {
    if uri.path() != "/" && uri.path() != "/index.html" {
        return HttpError::new(ErrorCode::NotFound, format!("no such file: {}", uri.path()))
            .into_response();
    }
    (
        axum::http::StatusCode::OK,
        [(header::CONTENT_TYPE, "text/plain; charset=utf-8")],
        format!(
            "feedtrack is running, but the viewer's files are not in {dir}.\n\n\
             Build them with:   cargo xtask dist\n\
             (or point the server at them with --static-dir DIR).\n\n\
             The API is up: http://{addr}/api/v1/health, /api/v1/presets, /api/v1/openapi.json;\n\
             the live stream is the WebSocket /api/v1/live.\n",
            dir = app.config.static_dir.display(),
            addr = app.config.bind,
        ),
    )
        .into_response()
}
