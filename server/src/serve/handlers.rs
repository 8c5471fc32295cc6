//! REST handlers: each takes its request through [`ApiJson`], calls `feedtrack_api::ops` (the
//! same functions as the command line) and answers JSON, or an [`HttpError`].

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use feedtrack_api::encode::simulate::SimulationEncoder;
use feedtrack_api::encode::{TrajectoryEncoder, TrajectoryFormat, plan as plan_encode};
use feedtrack_api::ops::{self, SimNext, SimulationStream, TrajectoryStream};
use feedtrack_api::wire::{
    CableAnswer, CableRequest, CatalogueEntry, ForwardRequest, InverseRequest, ModesAnswer,
    ModesRequest, PlanAnswer, PlanRequest, PresetJson, SampleJson, SimulateAnswer, SimulateRequest,
    SolveAnswer, TrajectoryRequest, TrajectorySummary, WorkspaceJson,
};
use feedtrack_api::{ApiError, ErrorBody, ErrorCode};
use serde::{Deserialize, Serialize};
use utoipa::{IntoParams, ToSchema};

use super::AppState;
use super::error::HttpError;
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

#[utoipa::path(get, path = "/health", tag = "meta", operation_id = "getHealth",
    responses((status = 200, description = "Alive (`status` is always `ok` while the server \
                answers); `store.state` says whether writes are committed (`full`: the disk or \
                the size cap is full, reads still work)", body = Health)))]
pub async fn health(State(app): State<AppState>) -> Json<Health> {
    Json(Health {
        status: "ok",
        version: env!("CARGO_PKG_VERSION"),
        uptime_s: app.started.elapsed().as_secs_f64(),
        live_preset: app.live.engine.status().preset,
        store: app.store.health(),
    })
}

/// An answer fixed for the build (presets, catalogue, the OpenAPI document): its JSON,
/// serialised once, with a strong `ETag` (a 128-bit hash of the body).
///
/// `Cache-Control: no-cache` (store, but ask again each time): the answer is fixed for one
/// build but changes with an upgrade, and the viewer, a script and the OpenAPI document must
/// agree with the server they talk to at once, not 5 minutes later; revalidation costs a
/// round trip and a bodiless 304, and the body is sent only when it changed.
pub struct Fixed {
    body: Bytes,
    etag: HeaderValue,
}

/// `Cache-Control` of [`Fixed`] answers.
pub const FIXED_CACHE_CONTROL: &str = "no-cache";

impl Fixed {
    /// `body` with its ETag.
    pub fn new(body: impl Into<Bytes>) -> Fixed {
        use std::hash::{Hash, Hasher};
        let body = body.into();
        let hash = |seed: u8| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            seed.hash(&mut h);
            body.hash(&mut h);
            h.finish()
        };
        let tag = format!("\"{:016x}{:016x}\"", hash(1), hash(2));
        Fixed {
            etag: HeaderValue::from_str(&tag).unwrap_or(HeaderValue::from_static("\"0\"")),
            body,
        }
    }

    /// The JSON of `v`.
    fn json<T: Serialize>(v: &T) -> Result<Fixed, HttpError> {
        serde_json::to_vec(v)
            .map(Fixed::new)
            .map_err(|e| HttpError::new(ErrorCode::Internal, e.to_string()))
    }

    /// 304 when `If-None-Match` names this ETag (or is `*`), else 200 with the body; both with
    /// the ETag and `Cache-Control`.
    pub fn answer(&self, headers: &HeaderMap) -> Response {
        let matched = headers
            .get_all(header::IF_NONE_MATCH)
            .iter()
            .filter_map(|v| v.to_str().ok())
            .any(|v| etag_matches(v, self.etag.to_str().unwrap_or("")));
        let cache = [
            (header::ETAG, self.etag.clone()),
            (
                header::CACHE_CONTROL,
                HeaderValue::from_static(FIXED_CACHE_CONTROL),
            ),
        ];
        if matched {
            return (axum::http::StatusCode::NOT_MODIFIED, cache).into_response();
        }
        (
            cache,
            [(
                header::CONTENT_TYPE,
                HeaderValue::from_static("application/json"),
            )],
            self.body.clone(),
        )
            .into_response()
    }
}

/// The value of `cell`, made by `make` the first time it succeeds.
fn once(
    cell: &'static std::sync::OnceLock<Fixed>,
    make: impl FnOnce() -> Result<Fixed, HttpError>,
) -> Result<&'static Fixed, HttpError> {
    if let Some(f) = cell.get() {
        return Ok(f);
    }
    let f = make()?;
    Ok(cell.get_or_init(|| f))
}

/// Whether an `If-None-Match` value (`*`, or a list of entity tags) matches `etag`, by the weak
/// comparison RFC 9110 prescribes for it (a `W/` prefix is ignored).
pub fn etag_matches(if_none_match: &str, etag: &str) -> bool {
    let v = if_none_match.trim();
    v == "*"
        || v.split(',').any(|t| {
            let t = t.trim();
            t.strip_prefix("W/").unwrap_or(t) == etag.strip_prefix("W/").unwrap_or(etag)
        })
}

#[utoipa::path(get, path = "/presets", tag = "presets", operation_id = "listPresets",
    params(("If-None-Match" = Option<String>, Header, description = "An ETag of an earlier answer: 304 when it is still current")),
    responses((status = 200, description = "Every built-in system (with ETag; Cache-Control: no-cache)", body = Vec<PresetJson>),
              (status = 304, description = "Not modified (If-None-Match matched)")))]
pub async fn presets(headers: HeaderMap) -> Result<Response, HttpError> {
    static FIXED: std::sync::OnceLock<Fixed> = std::sync::OnceLock::new();
    Ok(once(&FIXED, || Fixed::json(&ops::presets()))?.answer(&headers))
}

#[utoipa::path(get, path = "/presets/{name}", tag = "presets", operation_id = "getPreset",
    params(("name" = String, Path, description = "paper-3-cable or fast-like"),
           ("If-None-Match" = Option<String>, Header, description = "An ETag of an earlier answer: 304 when it is still current")),
    responses((status = 200, description = "The preset (with ETag; Cache-Control: no-cache)", body = PresetJson),
              (status = 304, description = "Not modified (If-None-Match matched)"),
              (status = 404, description = "No such preset", body = ErrorBody)))]
pub async fn preset(
    headers: HeaderMap,
    name: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Response, HttpError> {
    static FIXED: std::sync::OnceLock<std::collections::HashMap<String, Fixed>> =
        std::sync::OnceLock::new();
    let Path(name) = name.map_err(path_error)?;
    let all = FIXED.get_or_init(|| {
        ops::presets()
            .into_iter()
            .filter_map(|p| Some((p.name.clone(), Fixed::json(&p).ok()?)))
            .collect()
    });
    match all.get(&name) {
        Some(f) => Ok(f.answer(&headers)),
        // Any other name the solver knows (an alias), or its 404.
        None => Ok(Fixed::json(&ops::preset(&name)?)?.answer(&headers)),
    }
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
    operation_id = "getPresetWorkspace",
    params(("name" = String, Path, description = "a preset with a reflector (fast-like)"), WorkspaceQuery),
    responses((status = 200, description = "Feasibility and tension margin over the focal cap \
                (azimuth × zenith angle, cabin tilted as when tracking)", body = WorkspaceJson),
              (status = 404, description = "No such preset", body = ErrorBody),
              (status = 422, description = "Bad steps, an unknown query parameter (named in \
                `field`), or a preset without a reflector", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn workspace(
    State(app): State<AppState>,
    name: Result<Path<String>, axum::extract::rejection::PathRejection>,
    ApiQuery(q): ApiQuery<WorkspaceQuery>,
) -> Result<Response, HttpError> {
    let Path(name) = name.map_err(path_error)?;
    // (A 0.5° map is a 10 MB answer: encoded on the pool, written in pieces.)
    Ok(app
        .pool
        .solve_json("workspace", &app.streams, move |_| {
            ops::workspace(
                &name,
                q.azimuth_step_deg.unwrap_or(10.0),
                q.zenith_step_deg.unwrap_or(5.0),
            )
        })
        .await?)
}

#[utoipa::path(get, path = "/catalogue", tag = "presets", operation_id = "listCatalogue",
    params(("If-None-Match" = Option<String>, Header, description = "An ETag of an earlier answer: 304 when it is still current")),
    responses((status = 200, description = "Built-in radio sources (J2000, rounded; check a \
                catalogue before real pointing), with ETag; Cache-Control: no-cache", body = Vec<CatalogueEntry>),
              (status = 304, description = "Not modified (If-None-Match matched)")))]
pub async fn catalogue(headers: HeaderMap) -> Result<Response, HttpError> {
    static FIXED: std::sync::OnceLock<Fixed> = std::sync::OnceLock::new();
    Ok(once(&FIXED, || Fixed::json(&ops::catalogue()))?.answer(&headers))
}

/// Solves `req` with `f` on the pool (a cold solve can take milliseconds: never on an async
/// worker), timed as `kind`.
async fn pooled<Req, Resp>(
    app: &AppState,
    kind: &'static str,
    req: Req,
    f: fn(&Req) -> Result<Resp, ApiError>,
) -> Result<Response, HttpError>
where
    Req: Send + 'static,
    Resp: Serialize + Send + 'static,
{
    Ok(app
        .pool
        .solve_json(kind, &app.streams, move |_| f(&req))
        .await?)
}

#[utoipa::path(post, path = "/cable", tag = "solve", operation_id = "solveCable",
    request_body = CableRequest,
    responses((status = 200, description = "The cable's forces and shape", body = CableAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid or impossible cable", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn cable(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<CableRequest>,
) -> Result<Response, HttpError> {
    pooled(&app, "cable", req, ops::cable).await
}

#[utoipa::path(post, path = "/inverse", tag = "solve", operation_id = "solveInverse",
    request_body = InverseRequest,
    responses((status = 200, description = "Every cable's length and forces, with `stability`; \
                `feasible: false` with `violations` when the equilibrium breaks a verdict \
                (tension limits along the whole cable, clearance, stability)", body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input, or a pose that needs a cable to push \
                (code `infeasible`, naming the cables) or has no equilibrium", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn inverse(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<InverseRequest>,
) -> Result<Response, HttpError> {
    pooled(&app, "inverse", req, ops::inverse).await
}

#[utoipa::path(post, path = "/forward", tag = "solve", operation_id = "solveForward",
    request_body = ForwardRequest,
    responses((status = 200, description = "The pose and cable forces, with `stability` and \
                verdicts; with `equilibria: \"all\"` every distinct equilibrium found",
                body = SolveAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input or no equilibrium", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn forward(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<ForwardRequest>,
) -> Result<Response, HttpError> {
    pooled(&app, "forward", req, ops::forward).await
}

#[utoipa::path(post, path = "/modes", tag = "solve", operation_id = "solveModes",
    request_body = ModesRequest,
    responses((status = 200, description = "The tangent stiffness (lengths held), the mass \
                matrix, the natural modes lowest first (of the coupled cabin–cable system with \
                `cable_model: dynamic`, the default; the quasi-static estimate with \
                `quasi_static`), stability, and the deflection under `load`", body = ModesAnswer),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input, or a pose with no all-tension \
                equilibrium (code `infeasible`)", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn modes(
    State(app): State<AppState>,
    ApiJson(req): ApiJson<ModesRequest>,
) -> Result<Response, HttpError> {
    pooled(&app, "modes", req, ops::modes).await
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

#[utoipa::path(post, path = "/trajectory", tag = "solve", operation_id = "solveTrajectory",
    request_body = TrajectoryRequest,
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
                (code `too_many_samples`)", body = ErrorBody),
              (status = 503, description = "Every trajectory stream slot is taken (code `busy`): \
                try again shortly", body = ErrorBody)))]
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
    let permit = app.pool.slot(&app.streams, "trajectory stream").await?;
    let (format, mime) = negotiate(&headers);
    let body = app
        .pool
        .stream("trajectory", permit, 4, move |cancel, send| {
            encode_pipelined(stream, format, batch, &|b| send(Ok(b)), cancel);
        });
    let mut resp = Response::new(body);
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    Ok(resp)
}

/// Solves on this thread and encodes on a second one (encoding costs more than solving), handing
/// pieces of about 256 KiB to the response body. A client that goes away ends both.
fn encode_pipelined(
    mut stream: TrajectoryStream,
    format: TrajectoryFormat,
    batch_len: usize,
    send: &(dyn Fn(Bytes) -> bool + Sync),
    cancel: &super::pool::Cancel,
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
            if cancel.stopping() {
                break;
            }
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
            // Cut short by a shutdown: no summary, so the answer cannot pass for whole.
            if cancel.stopping() {
                return;
            }
            enc.finish(&mut buf, &stream.summary());
            let _ = send(Bytes::from(buf));
        }
    });
}

#[utoipa::path(post, path = "/simulate", tag = "solve", operation_id = "solveSimulation",
    request_body = SimulateRequest,
    responses((status = 200, description = "The cabin on its cables in motion (the lumped-mass \
                dynamic model), streamed as it runs: JSON (default: the model, the start, the \
                samples, then the summary), NDJSON (`Accept: application/x-ndjson`: the header, \
                one sample per line, `{\"summary\": …}`) or CSV (`Accept: text/csv`, one row per \
                sample). A run that fails mid-way keeps its samples and ends with the error \
                (JSON: `error` after `summary`; NDJSON: a last line `{\"error\": …}`; CSV: a \
                last row with the code as `status` and its `message`).",
                content((SimulateAnswer = "application/json"),
                        (String = "application/x-ndjson"),
                        (String = "text/csv"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid input (named in `field`), no starting \
                equilibrium, or a run over the budget before it starts: samples, integration \
                steps, segments × steps or the answer's size (code `too_many_samples`)",
                body = ErrorBody),
              (status = 503, description = "Every stream or solve slot is taken, or the server \
                is stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn simulate(
    State(app): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<SimulateRequest>,
) -> Result<Response, HttpError> {
    let budget = app.config.budget;
    let (format, mime) = negotiate(&headers);
    let permit = app.pool.slot(&app.streams, "stream").await?;
    // The checks, the starting equilibrium and the model (milliseconds) on the pool; every
    // bound is checked before the first step.
    let stream = app
        .pool
        .solve("simulate_start", move |_| {
            ops::simulation_stream_within(&req, &budget)
        })
        .await?;
    let body = app.pool.stream("simulate", permit, 4, move |cancel, send| {
        stream_simulation(stream, format, cancel, send);
    });
    let mut resp = Response::new(body);
    resp.headers_mut()
        .insert(header::CONTENT_TYPE, HeaderValue::from_static(mime));
    Ok(resp)
}

/// Runs a simulation on this thread, handing its answer to the body in pieces: at least every
/// [`SIMULATION_FLUSH`] (a sample can take a while) or every 64 KiB. Between pieces of
/// integration the run asks whether the client is still there (an empty piece) and stops when
/// it has gone, or the server is stopping (cut without its summary, as a trajectory is).
fn stream_simulation(
    mut stream: SimulationStream,
    format: TrajectoryFormat,
    cancel: &super::pool::Cancel,
    send: &super::pool::Piece<'_>,
) {
    const CHUNK: usize = 64 * 1024;
    let fresh = || Vec::with_capacity(CHUNK + 16 * 1024);
    let mut enc = SimulationEncoder::new(format, stream.cables());
    let mut buf = fresh();
    enc.start(&mut buf, stream.header());
    let mut last: Option<std::time::Instant> = None;
    let mut error = None;
    loop {
        let mut go_on = || !cancel.stopping() && send(Ok(Bytes::new()));
        match stream.next_sample(&mut go_on) {
            SimNext::Sample(s) => {
                enc.sample(&mut buf, &s);
                if buf.len() >= CHUNK || last.is_none_or(|t| t.elapsed() >= SIMULATION_FLUSH) {
                    if !send(Ok(Bytes::from(std::mem::replace(&mut buf, fresh())))) {
                        return;
                    }
                    last = Some(std::time::Instant::now());
                }
            }
            SimNext::Failed(e) => {
                error = Some(e);
                break;
            }
            SimNext::Done => break,
            SimNext::Stopped => return,
        }
    }
    enc.finish(&mut buf, &stream.summary(), error.as_ref());
    let _ = send(Ok(Bytes::from(buf)));
}

/// Longest a simulation's written samples wait before they are handed to the client.
pub const SIMULATION_FLUSH: std::time::Duration = std::time::Duration::from_millis(100);

#[utoipa::path(post, path = "/plan", tag = "solve", operation_id = "solvePlan",
    request_body = PlanRequest,
    responses((status = 200, description = "Each observation's track and the slews between them, \
                with a feasibility report per item: JSON (default), CSV (`Accept: text/csv`, one row \
                per item and cable) or NDJSON (`Accept: application/x-ndjson`, one item per line)",
                content((PlanAnswer = "application/json"), (String = "application/x-ndjson"), (String = "text/csv"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid observations or limits, or more samples than \
                the limit (code `too_many_samples`)", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is \
                stopping (code `busy`): try again shortly", body = ErrorBody)))]
pub async fn plan(
    State(app): State<AppState>,
    headers: HeaderMap,
    ApiJson(req): ApiJson<PlanRequest>,
) -> Result<Response, HttpError> {
    let budget = app.config.budget;
    let (format, mime) = negotiate(&headers);
    // Solved and encoded on the pool (a plan's answer can be megabytes).
    let bytes = app
        .pool
        .solve("plan", move |cancel| {
            let p = ops::plan_until(&req, &budget, &|| cancel.go_on())?;
            let internal =
                |e: &dyn std::fmt::Display| ApiError::new(ErrorCode::Internal, e.to_string());
            Ok(Bytes::from(match format {
                TrajectoryFormat::Csv => plan_encode::plan_csv(&p)
                    .map_err(|e| internal(&e))?
                    .into_bytes(),
                TrajectoryFormat::Ndjson => plan_encode::plan_ndjson(&p)
                    .map_err(|e| internal(&e))?
                    .into_bytes(),
                _ => serde_json::to_vec(&p).map_err(|e| internal(&e))?,
            }))
        })
        .await?;
    Ok(app.pool.answer(mime, bytes, &app.streams).await?)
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

/// `GET /api/v1/openapi.json`: the document, built once at start (with its ETag: 304 for a
/// matching `If-None-Match`).
pub async fn openapi(State(app): State<AppState>, headers: HeaderMap) -> Response {
    static FIXED: std::sync::OnceLock<Fixed> = std::sync::OnceLock::new();
    FIXED
        .get_or_init(|| Fixed::new(app.openapi.clone()))
        .answer(&headers)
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
