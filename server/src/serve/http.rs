//! REST handlers: each parses the request, calls `feedtrack_solver::api` (the same functions as
//! the command line) and maps errors to statuses in one place ([`error_response`]).

use std::time::Instant;

use axum::Json;
use axum::body::{Body, Bytes};
use axum::extract::rejection::BytesRejection;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use feedtrack_solver::api::{
    self, ApiError, CableAnswer, CableRequest, ErrorBody, ErrorDetail, ForwardRequest,
    InverseRequest, PresetJson, SolveAnswer, TrajectoryFormat, TrajectoryRequest,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use utoipa::ToSchema;

use super::AppState;

/// The one place where errors become HTTP responses.
pub fn error_response(e: &ApiError) -> Response {
    let status = StatusCode::from_u16(e.status()).unwrap_or(StatusCode::UNPROCESSABLE_ENTITY);
    (status, Json(e.body())).into_response()
}

fn plain_error(status: StatusCode, code: &str, message: String) -> Response {
    (
        status,
        Json(ErrorBody {
            error: ErrorDetail {
                code: code.into(),
                message,
                field: None,
                cables: None,
            },
        }),
    )
        .into_response()
}

/// Turns a body rejection (too large, unreadable) into the shared error shape.
fn body_or_error(body: Result<Bytes, BytesRejection>) -> Result<Bytes, Response> {
    body.map_err(|r| {
        let status = r.status();
        let code = if status == StatusCode::PAYLOAD_TOO_LARGE {
            "payload_too_large"
        } else {
            "bad_body"
        };
        plain_error(status, code, r.body_text())
    })
}

/// Parses, solves (timed into the metrics) and answers.
fn solve<Req: DeserializeOwned, Resp: Serialize>(
    app: &AppState,
    kind: &str,
    body: Result<Bytes, BytesRejection>,
    f: fn(&Req) -> Result<Resp, ApiError>,
) -> Response {
    let bytes = match body_or_error(body) {
        Ok(b) => b,
        Err(r) => return r,
    };
    let req: Req = match api::parse(&bytes) {
        Ok(r) => r,
        Err(e) => return error_response(&e),
    };
    let t = Instant::now();
    let answer = f(&req);
    app.metrics.observe_solve(kind, t.elapsed().as_secs_f64());
    match answer {
        Ok(a) => Json(a).into_response(),
        Err(e) => error_response(&e),
    }
}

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
}

#[utoipa::path(get, path = "/api/v1/health", tag = "meta",
    responses((status = 200, description = "Alive", body = Health)))]
pub async fn health(State(app): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        uptime_s: app.started.elapsed().as_secs_f64(),
        live_preset: app.live.scenario_info().0,
    })
}

#[utoipa::path(get, path = "/api/v1/presets", tag = "presets",
    responses((status = 200, description = "Every built-in system", body = Vec<PresetJson>)))]
pub async fn presets() -> Json<Vec<PresetJson>> {
    Json(api::presets())
}

#[utoipa::path(get, path = "/api/v1/presets/{name}", tag = "presets",
    params(("name" = String, Path, description = "paper-3-cable or fast-like")),
    responses((status = 200, description = "The preset", body = PresetJson),
              (status = 404, description = "No such preset", body = ErrorBody)))]
pub async fn preset(Path(name): Path<String>) -> Response {
    match api::preset(&name) {
        Ok(p) => Json(p).into_response(),
        Err(e) => error_response(&e),
    }
}

/// Query of `GET /presets/{name}/workspace`.
#[derive(serde::Deserialize, utoipa::IntoParams)]
pub struct WorkspaceQuery {
    /// Azimuth step, deg (default 10).
    azimuth_step_deg: Option<f64>,
    /// Zenith-angle step, deg (default 5).
    zenith_step_deg: Option<f64>,
}

#[utoipa::path(get, path = "/api/v1/presets/{name}/workspace", tag = "presets",
    params(("name" = String, Path, description = "a preset with a reflector (fast-like)"), WorkspaceQuery),
    responses((status = 200, description = "Feasibility and tension margin over the focal cap \
                (azimuth × zenith angle, cabin tilted as when tracking)", body = api::WorkspaceJson),
              (status = 404, description = "No such preset", body = ErrorBody),
              (status = 422, description = "Bad steps, or a preset without a reflector", body = ErrorBody)))]
pub async fn workspace(
    State(app): State<AppState>,
    Path(name): Path<String>,
    query: Result<axum::extract::Query<WorkspaceQuery>, axum::extract::rejection::QueryRejection>,
) -> Response {
    let q = match query {
        Ok(q) => q.0,
        Err(e) => {
            return plain_error(
                StatusCode::UNPROCESSABLE_ENTITY,
                "invalid_request",
                e.body_text(),
            );
        }
    };
    let t = Instant::now();
    let r = tokio::task::spawn_blocking(move || {
        api::workspace(
            &name,
            q.azimuth_step_deg.unwrap_or(10.0),
            q.zenith_step_deg.unwrap_or(5.0),
        )
    })
    .await;
    app.metrics
        .observe_solve("workspace", t.elapsed().as_secs_f64());
    match r {
        Ok(Ok(w)) => Json(w).into_response(),
        Ok(Err(e)) => error_response(&e),
        Err(_) => plain_error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "interrupted".into(),
        ),
    }
}

#[utoipa::path(get, path = "/api/v1/catalogue", tag = "presets",
    responses((status = 200, description = "Built-in radio sources (J2000, rounded; check a \
                catalogue before real pointing)", body = Vec<api::CatalogueEntry>)))]
pub async fn catalogue() -> Json<Vec<api::CatalogueEntry>> {
    Json(api::catalogue())
}

#[utoipa::path(post, path = "/api/v1/cable", tag = "solve", request_body = CableRequest,
    responses((status = 200, description = "The cable's forces and shape", body = CableAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid or impossible cable", body = ErrorBody)))]
pub async fn cable(State(app): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    solve::<CableRequest, CableAnswer>(&app, "cable", body, api::cable)
}

#[utoipa::path(post, path = "/api/v1/inverse", tag = "solve", request_body = InverseRequest,
    responses((status = 200, description = "Every cable's length and forces; `feasible: false` \
                with `violations` when a configured tension limit is broken", body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input, or a pose that needs a cable to push \
                (code `infeasible`, naming the cables) or has no equilibrium", body = ErrorBody)))]
pub async fn inverse(State(app): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    solve::<InverseRequest, SolveAnswer>(&app, "inverse", body, api::inverse)
}

#[utoipa::path(post, path = "/api/v1/forward", tag = "solve", request_body = ForwardRequest,
    responses((status = 200, description = "The pose and cable forces", body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input or no equilibrium", body = ErrorBody)))]
pub async fn forward(State(app): State<AppState>, body: Result<Bytes, BytesRejection>) -> Response {
    // Cold forward solves can take milliseconds: keep them off the async workers.
    let app2 = app.clone();
    tokio::task::spawn_blocking(move || {
        solve::<ForwardRequest, SolveAnswer>(&app2, "forward", body, api::forward)
    })
    .await
    .unwrap_or_else(|_| {
        plain_error(
            StatusCode::INTERNAL_SERVER_ERROR,
            "internal",
            "the solve was interrupted".into(),
        )
    })
}

/// The JSON answer of `POST /trajectory` (written as the samples are solved).
#[derive(Serialize, ToSchema)]
pub struct TrajectoryAnswer {
    /// One entry per sample.
    samples: Vec<api::SampleJson>,
    /// Totals, after the samples.
    #[serde(flatten)]
    summary: api::TrajectorySummary,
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

#[utoipa::path(post, path = "/api/v1/trajectory", tag = "solve", request_body = TrajectoryRequest,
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
    body: Result<Bytes, BytesRejection>,
) -> Response {
    let bytes = match body_or_error(body) {
        Ok(b) => b,
        Err(r) => return r,
    };
    let req: TrajectoryRequest = match api::parse(&bytes) {
        Ok(r) => r,
        Err(e) => return error_response(&e),
    };
    let stream = match api::trajectory_stream(&req) {
        Ok(s) => s,
        Err(e) => return error_response(&e),
    };
    let (format, mime) = negotiate(&headers);
    let (tx, rx) = tokio::sync::mpsc::channel::<Result<Bytes, std::io::Error>>(4);
    let metrics = app.metrics.clone();
    tokio::task::spawn_blocking(move || {
        let t = Instant::now();
        encode_pipelined(stream, format, &tx);
        metrics.observe_solve("trajectory", t.elapsed().as_secs_f64());
    });
    let body = futures_util::stream::unfold(rx, |mut rx| async move {
        rx.recv().await.map(|item| (item, rx))
    });
    let mut resp = Response::new(Body::from_stream(body));
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    resp
}

/// Solves on this thread and encodes on a second one (encoding costs more than solving), handing
/// pieces of about 256 KiB to the response body. A client that goes away ends both.
fn encode_pipelined(
    mut stream: api::TrajectoryStream,
    format: TrajectoryFormat,
    tx: &tokio::sync::mpsc::Sender<Result<Bytes, std::io::Error>>,
) {
    const CHUNK: usize = 256 * 1024;
    const BATCH: usize = 128;
    let (samples_tx, samples_rx) = std::sync::mpsc::sync_channel::<Vec<api::SampleJson>>(8);
    std::thread::scope(|scope| {
        let encoder = scope.spawn(move || {
            let mut enc = api::TrajectoryEncoder::new(format);
            let mut buf = Vec::with_capacity(CHUNK + 16 * 1024);
            enc.start(&mut buf);
            for batch in samples_rx.iter() {
                for s in &batch {
                    enc.sample(&mut buf, s);
                }
                if buf.len() >= CHUNK {
                    let piece = std::mem::replace(&mut buf, Vec::with_capacity(CHUNK + 16 * 1024));
                    if tx.blocking_send(Ok(Bytes::from(piece))).is_err() {
                        return None;
                    }
                }
            }
            Some((enc, buf))
        });
        let mut batch = Vec::with_capacity(BATCH);
        for s in stream.by_ref() {
            batch.push(s);
            if batch.len() == BATCH
                && samples_tx
                    .send(std::mem::replace(&mut batch, Vec::with_capacity(BATCH)))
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
            let _ = tx.blocking_send(Ok(Bytes::from(buf)));
        }
    });
}

#[utoipa::path(post, path = "/api/v1/plan", tag = "solve", request_body = api::PlanRequest,
    responses((status = 200, description = "Each observation's track and the slews between them, \
                with a feasibility report per item: JSON (default), CSV (`Accept: text/csv`, one row \
                per item and cable) or NDJSON (`Accept: application/x-ndjson`, one item per line)",
                content((api::PlanAnswer = "application/json"), (String = "application/x-ndjson"), (String = "text/csv"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 422, description = "Invalid observations or limits", body = ErrorBody)))]
pub async fn plan(
    State(app): State<AppState>,
    headers: HeaderMap,
    body: Result<Bytes, BytesRejection>,
) -> Response {
    let bytes = match body_or_error(body) {
        Ok(b) => b,
        Err(r) => return r,
    };
    let req: api::PlanRequest = match api::parse(&bytes) {
        Ok(r) => r,
        Err(e) => return error_response(&e),
    };
    let t = Instant::now();
    let answer = tokio::task::spawn_blocking(move || api::plan(&req)).await;
    app.metrics.observe_solve("plan", t.elapsed().as_secs_f64());
    let p = match answer {
        Ok(Ok(p)) => p,
        Ok(Err(e)) => return error_response(&e),
        Err(_) => {
            return plain_error(
                StatusCode::INTERNAL_SERVER_ERROR,
                "internal",
                "interrupted".into(),
            );
        }
    };
    match negotiate(&headers) {
        (TrajectoryFormat::Csv, mime) => {
            ([(header::CONTENT_TYPE, mime)], api::plan_csv(&p)).into_response()
        }
        (TrajectoryFormat::Ndjson, mime) => {
            let mut out = String::new();
            for it in &p.items {
                out.push_str(&serde_json::to_string(it).unwrap_or_default());
                out.push('\n');
            }
            ([(header::CONTENT_TYPE, mime)], out).into_response()
        }
        _ => Json(p).into_response(),
    }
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

/// `GET /api/v1/openapi.json`.
pub async fn openapi() -> Response {
    (
        [(header::CONTENT_TYPE, "application/json")],
        super::openapi::document(),
    )
        .into_response()
}

/// What `/` says before the viewer is built (other missing files: 404).
pub async fn not_built(State(app): State<AppState>, uri: axum::http::Uri) -> Response {
    if uri.path() != "/" && uri.path() != "/index.html" {
        return plain_error(
            StatusCode::NOT_FOUND,
            "not_found",
            format!("no such file: {}", uri.path()),
        );
    }
    (
        StatusCode::OK,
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
