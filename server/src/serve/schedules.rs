//! Stored schedules and telemetry: `/api/v1/schedules…` and `/api/v1/telemetry`. Changes need
//! the token by the live run's rule ([`Authorized`]); every change is committed to the
//! database before it is answered.

use axum::Json;
use axum::body::Bytes;
use axum::extract::{Path, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use feedtrack_api::ops;
use feedtrack_api::wire::{
    MeasuredJson, PlanRequest, ScheduleJson, ScheduleListJson, ScheduleRequest,
    ScheduleSummaryJson, TelemetryRecordJson, TelemetryRequest,
};
use feedtrack_api::{ApiError, ErrorBody, ErrorCode, ErrorDetail};
use feedtrack_solver::astro::Utc;
use serde::Deserialize;
use utoipa::IntoParams;

use super::AppState;
use super::error::HttpError;
use super::extract::{ApiJson, ApiQuery};
use super::store::{EXPORT_PAGE_ROWS, Inserted, KeyState, NewSchedule, ScheduleRow, StoreError};

/// Moved to [`super::auth`] (host, origin and token); re-exported for the handlers here.
pub use super::auth::Authorized;

/// A refusal of the live run (rate limit, engine) as an HTTP error.
fn refused(d: ErrorDetail) -> HttpError {
    HttpError(ApiError::Other {
        code: d.code,
        message: d.message,
        field: d.field,
    })
}

/// A store error as an answer: a full database or the schedule cap is 507 `storage_full`, a
/// reused `Idempotency-Key` 422 naming it, anything else 500.
fn db(e: StoreError) -> HttpError {
    match &e {
        StoreError::Full(_) | StoreError::TooManySchedules { .. } => {
            tracing::warn!(error = %e, "database: nothing more can be stored")
        }
        StoreError::KeyReused { .. } => {}
        _ => tracing::error!(error = %e, "database"),
    }
    HttpError(ApiError::from(e))
}

use super::live::clock::system_unix_ms as now_ms;

fn summary(r: &ScheduleRow, following: Option<i64>) -> ScheduleSummaryJson {
    ScheduleSummaryJson {
        id: r.id,
        name: r.name.clone(),
        created_utc: r.created_utc.clone(),
        active: r.active,
        following: following == Some(r.id),
        start_utc: r.start_utc.clone(),
        end_utc: r.end_utc.clone(),
        starts_in_s: None,
    }
}

fn whole(r: &ScheduleRow, following: Option<i64>) -> Result<ScheduleJson, HttpError> {
    Ok(ScheduleJson {
        schedule: summary(r, following),
        report: serde_json::from_str(&r.report_json)
            .map_err(|e| HttpError::new(ErrorCode::Internal, format!("stored report: {e}")))?,
    })
}

fn not_found(id: i64) -> HttpError {
    HttpError::new(ErrorCode::NotFound, format!("no schedule {id}"))
}

/// A schedule id from the path (a JSON 404 for anything else).
fn id_of(
    p: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<i64, HttpError> {
    let Path(text) = p.map_err(|e| HttpError::new(ErrorCode::NotFound, e.body_text()))?;
    text.parse::<i64>()
        .ok()
        .filter(|id| *id > 0)
        .ok_or_else(|| HttpError::new(ErrorCode::NotFound, format!("no schedule {text:?}")))
}

/// Longest `Idempotency-Key`, bytes.
pub const MAX_IDEMPOTENCY_KEY_BYTES: usize = 255;

/// The request's `Idempotency-Key`, if it has one: once, 1 to 255 printable ASCII characters.
fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, HttpError> {
    let bad = |why: String| {
        HttpError(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!("Idempotency-Key {why}"),
            field: Some("Idempotency-Key".into()),
        })
    };
    let mut values = headers.get_all("idempotency-key").iter();
    let Some(v) = values.next() else {
        return Ok(None);
    };
    if values.next().is_some() {
        return Err(bad("is given more than once; send one".into()));
    }
    let b = v.as_bytes();
    let printable = b.iter().all(|c| (0x20..0x7f).contains(c)) && b.iter().any(|c| *c != b' ');
    if b.is_empty() || b.len() > MAX_IDEMPOTENCY_KEY_BYTES || !printable {
        return Err(bad(format!(
            "must be 1 to {MAX_IDEMPOTENCY_KEY_BYTES} printable ASCII characters (e.g. a \
             UUID), got {} bytes{}",
            b.len(),
            if printable { "" } else { " with others" }
        )));
    }
    Ok(Some(String::from_utf8_lossy(b).into_owned()))
}

/// The answer to a request whose `Idempotency-Key` made `row` already: the schedule as it is
/// now, `201` again, with `Idempotent-Replayed: true`.
fn replayed(app: &AppState, row: &ScheduleRow) -> Result<Response, HttpError> {
    let mut resp = created(row.id, whole(row, app.live.engine.following())?);
    resp.headers_mut().insert(
        header::HeaderName::from_static("idempotent-replayed"),
        HeaderValue::from_static("true"),
    );
    Ok(resp)
}

fn created(id: i64, body: ScheduleJson) -> Response {
    (
        StatusCode::CREATED,
        [(header::LOCATION, format!("/api/v1/schedules/{id}"))],
        Json(body),
    )
        .into_response()
}

#[utoipa::path(post, path = "/schedules", tag = "schedules", operation_id = "createSchedule",
    request_body = ScheduleRequest, security(("bearer" = []), ()),
    params(("Idempotency-Key" = Option<String>, Header, min_length = 1, max_length = 255,
            pattern = "^[ -~]*[!-~][ -~]*$", description = "Makes a retry safe: \
            within 24 h, the same key with the same request (same name, same plan) answers the \
            schedule it made (201 again, header `Idempotent-Replayed: true`, nothing new stored \
            or solved); the same key with another request is 422 naming `Idempotency-Key`. \
            1–255 printable ASCII characters, e.g. a UUID. Deleting the schedule frees its key")),
    responses((status = 201, description = "Validated, solved and stored (inactive); a plan with \
                warnings is stored with them in its report. Also the answer to a replay of an \
                `Idempotency-Key` (with `Idempotent-Replayed: true`)", body = ScheduleJson,
                headers(("location" = String, description = "The schedule's URL"),
                        ("idempotent-replayed" = String, description = "`true` on a replay"))),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 401, description = "The token is needed (code `unauthorized`): the \
                server has one configured, or listens beyond loopback", body = ErrorBody),
              (status = 403, description = "Sent by a web page of another origin (code \
                `forbidden_origin`)", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 422, description = "Invalid name or plan (fields under `plan.`), or an \
                `Idempotency-Key` that is malformed or was used for another request (field \
                `Idempotency-Key`)", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, or the server is stopping \
                (code `busy`)", body = ErrorBody),
              (status = 507, description = "Nothing more can be stored (code `storage_full`): \
                `max_schedules` schedules are stored (the message names the cap), or the \
                database's disk is full", body = ErrorBody)))]
pub async fn create(
    State(app): State<AppState>,
    _auth: Authorized,
    headers: HeaderMap,
    ApiJson(req): ApiJson<ScheduleRequest>,
) -> Result<Response, HttpError> {
    let key = idempotency_key(&headers)?;
    let internal = |e: serde_json::Error| HttpError::new(ErrorCode::Internal, e.to_string());
    let name = req.name.trim().to_string();
    let plan_json = serde_json::to_string(&req.plan).map_err(internal)?;
    // A replay is answered before any solve; another request with the key is refused.
    if let Some(k) = &key {
        match app
            .store
            .key_state(k.clone(), name.clone(), plan_json.clone(), now_ms())
            .await
            .map_err(db)?
        {
            KeyState::Same(row) => return replayed(&app, &row),
            KeyState::Different(id) => {
                return Err(db(StoreError::KeyReused { key: k.clone(), id }));
            }
            KeyState::Unused => {}
        }
    }
    let budget = app.config.budget;
    let checked = app
        .pool
        .solve("schedule", move |cancel| {
            ops::check_schedule(&req, &budget, &|| cancel.go_on())
        })
        .await?;
    let report_json = serde_json::to_string(&checked.report).map_err(internal)?;
    let created_utc = app.live.engine.clock.utc().to_iso();
    let new = NewSchedule {
        name: name.clone(),
        created_utc: created_utc.clone(),
        start_utc: checked.start_utc.clone(),
        end_utc: checked.end_utc.clone(),
        plan_json,
        report_json: report_json.clone(),
    };
    // (The key is looked at again in the insert's transaction: two concurrent requests with
    // one key store one schedule.)
    let id = match app
        .store
        .insert_schedule(new, key, now_ms())
        .await
        .map_err(db)?
    {
        Inserted::New(id) => id,
        Inserted::Replayed(row) => return replayed(&app, &row),
    };
    let body = whole(
        &ScheduleRow {
            id,
            name,
            created_utc,
            active: false,
            start_utc: checked.start_utc,
            end_utc: checked.end_utc,
            plan_json: String::new(),
            report_json,
        },
        None,
    )?;
    Ok(created(id, body))
}

/// The header of a cut page: the `after` of the next one.
pub const NEXT_AFTER: &str = "x-feedtrack-next-after";
/// Default `limit` of `GET /schedules`.
pub const DEFAULT_SCHEDULES_PAGE: usize = 100;
/// Most schedules one `GET /schedules` answers.
pub const MAX_SCHEDULES_PAGE: usize = 1000;

/// Query of `GET /schedules`.
#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct SchedulesQuery {
    /// Most schedules (default 100, at most 1000); when more follow, the header
    /// `x-feedtrack-next-after` gives the `after` of the next page.
    #[param(minimum = 1, maximum = 1000)]
    limit: Option<usize>,
    /// Continue after this schedule id (`x-feedtrack-next-after` of the previous page): the
    /// older ones, newest first.
    #[param(minimum = 1)]
    after: Option<i64>,
}

/// An invalid query value, naming its parameter.
fn invalid(field: &str, message: String) -> HttpError {
    HttpError(ApiError::Other {
        code: ErrorCode::InvalidInput,
        message,
        field: Some(field.into()),
    })
}

#[utoipa::path(get, path = "/schedules", tag = "schedules", operation_id = "listSchedules",
    params(SchedulesQuery),
    responses((status = 200, description = "Stored schedules, newest first, at most `limit`",
                body = ScheduleListJson,
                headers(("x-feedtrack-next-after" = String, description = "Only when more \
                    schedules follow: the `after` of the next page"))),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 422, description = "Invalid or unknown query parameter (named in \
                `field`)", body = ErrorBody)))]
pub async fn list(
    State(app): State<AppState>,
    ApiQuery(q): ApiQuery<SchedulesQuery>,
) -> Result<Response, HttpError> {
    let limit = q.limit.unwrap_or(DEFAULT_SCHEDULES_PAGE);
    if !(1..=MAX_SCHEDULES_PAGE).contains(&limit) {
        return Err(invalid(
            "limit",
            format!("limit must be in [1, {MAX_SCHEDULES_PAGE}], got {limit}"),
        ));
    }
    if let Some(a) = q.after
        && a < 1
    {
        return Err(invalid(
            "after",
            format!("after is a schedule id (x-feedtrack-next-after of a previous page), got {a}"),
        ));
    }
    let (rows, more) = app.store.list_schedules(q.after, limit).await.map_err(db)?;
    let following = app.live.engine.following();
    let mut resp = Json(ScheduleListJson {
        schedules: rows.iter().map(|r| summary(r, following)).collect(),
    })
    .into_response();
    if more && let Some(last) = rows.last() {
        resp.headers_mut()
            .insert(NEXT_AFTER, HeaderValue::from(last.id));
    }
    Ok(resp)
}

#[utoipa::path(get, path = "/schedules/{id}", tag = "schedules", operation_id = "getSchedule",
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "The schedule with its report", body = ScheduleJson),
              (status = 404, description = "No such schedule", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),))]
pub async fn get_one(
    State(app): State<AppState>,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleJson>, HttpError> {
    let id = id_of(id)?;
    let row = app.store.schedule(id).await.map_err(db)?;
    Ok(Json(whole(
        &row.ok_or_else(|| not_found(id))?,
        app.live.engine.following(),
    )?))
}

#[utoipa::path(post, path = "/schedules/{id}/activate", tag = "schedules",
    operation_id = "activateSchedule", security(("bearer" = []), ()),
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Active: the live run follows it at the wall clock \
                (`now` mode; `starts_in_s` when its first item starts later); any other schedule \
                is deactivated", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed (code `unauthorized`): the \
                server has one configured, or listens beyond loopback", body = ErrorBody),
              (status = 403, description = "Sent by a web page of another origin (code \
                `forbidden_origin`)", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 422, description = "It has already ended (`field: end_utc`), or its preset \
                is not the live run's", body = ErrorBody),
              (status = 429, description = "The live run changed less than 0.5 s ago (code \
                `rate_limited`)", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken, the live engine has too \
                many changes waiting, or the server is stopping (code `busy`)", body = ErrorBody),
              (status = 507, description = "The database's disk is full (code `storage_full`)", body = ErrorBody)))]
pub async fn activate(
    State(app): State<AppState>,
    _auth: Authorized,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleSummaryJson>, HttpError> {
    let id = id_of(id)?;
    let row = app
        .store
        .schedule(id)
        .await
        .map_err(db)?
        .ok_or_else(|| not_found(id))?;
    let plan = plan_of(&row)?;
    // The same limit as the socket's changes, checked before anything is built.
    let ticket = app.live.engine.gate.begin().map_err(refused)?;
    // Built on the pool (a schedule it cannot run is refused before it is marked).
    let built = app
        .live
        .build_schedule(row.id, row.name.clone(), plan)
        .await?;
    let starts_in_s = built.starts_in_s;
    let a = app.clone();
    to_the_end(async move {
        // The store and the engine change together, one change at a time.
        let _one = a.live.changes.lock().await;
        if !a.store.activate(id).await.map_err(db)? {
            return Err(not_found(id));
        }
        a.live.engine.activate(built).await.map_err(refused)?;
        ticket.commit();
        Ok(())
    })
    .await?;
    let mut s = summary(&row, app.live.engine.following());
    s.active = true;
    s.starts_in_s = starts_in_s;
    Ok(Json(s))
}

#[utoipa::path(post, path = "/schedules/{id}/deactivate", tag = "schedules",
    operation_id = "deactivateSchedule", security(("bearer" = []), ()),
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Not active (also when it was not): the live run \
                goes back to replay if it followed it", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed (code `unauthorized`): the \
                server has one configured, or listens beyond loopback", body = ErrorBody),
              (status = 403, description = "Sent by a web page of another origin (code \
                `forbidden_origin`)", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 503, description = "The live engine has too many changes waiting, or the \
                server is stopping (code `busy`)", body = ErrorBody),
              (status = 507, description = "The database's disk is full (code `storage_full`)", body = ErrorBody)))]
pub async fn deactivate(
    State(app): State<AppState>,
    _auth: Authorized,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleSummaryJson>, HttpError> {
    let id = id_of(id)?;
    let row = stop(&app, id, false).await?;
    let mut s = summary(&row, app.live.engine.following());
    s.active = false;
    Ok(Json(s))
}

/// Deactivates (or deletes) schedule `id` in the store, then in the engine, one change at a
/// time and to its end; its row.
async fn stop(app: &AppState, id: i64, delete: bool) -> Result<ScheduleRow, HttpError> {
    let a = app.clone();
    to_the_end(async move {
        let _one = a.live.changes.lock().await;
        let row = if delete {
            a.store.delete_schedule(id).await
        } else {
            a.store.deactivate(id).await
        };
        let row = row.map_err(db)?.ok_or_else(|| not_found(id))?;
        a.live.engine.deactivate(id).await.map_err(refused)?;
        Ok(row)
    })
    .await
}

/// Runs a change of the store and the engine to its end even when the client goes away: hyper
/// drops a handler's future when its connection closes, and a change cut between its store
/// commit and its engine command would leave the two disagreeing.
async fn to_the_end<T: Send + 'static>(
    change: impl Future<Output = Result<T, HttpError>> + Send + 'static,
) -> Result<T, HttpError> {
    tokio::spawn(change).await.unwrap_or_else(|_| {
        Err(HttpError::new(
            ErrorCode::Internal,
            "the change was interrupted",
        ))
    })
}

fn plan_of(row: &ScheduleRow) -> Result<PlanRequest, HttpError> {
    serde_json::from_str(&row.plan_json)
        .map_err(|e| HttpError::new(ErrorCode::Internal, format!("stored plan: {e}")))
}

#[utoipa::path(delete, path = "/schedules/{id}", tag = "schedules", operation_id = "deleteSchedule",
    security(("bearer" = []), ()),
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Deleted (deactivated first: the live run goes back \
                to replay)", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed (code `unauthorized`): the \
                server has one configured, or listens beyond loopback", body = ErrorBody),
              (status = 403, description = "Sent by a web page of another origin (code \
                `forbidden_origin`)", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 503, description = "The live engine has too many changes waiting, or the \
                server is stopping (code `busy`)", body = ErrorBody),
              (status = 507, description = "The database's disk is full (code `storage_full`)", body = ErrorBody)))]
pub async fn delete(
    State(app): State<AppState>,
    _auth: Authorized,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleSummaryJson>, HttpError> {
    let id = id_of(id)?;
    let row = stop(&app, id, true).await?;
    let mut s = summary(&row, None);
    s.active = false;
    Ok(Json(s))
}

/// At start: the schedule that was active when the server stopped is followed again, unless
/// it has ended meanwhile or cannot be run: then it is deactivated (logged) and the replay runs.
/// (Rows that cannot be read were quarantined when the store opened: never a refused start.)
pub async fn restore_active(app: &AppState) -> Result<(), String> {
    let row = match app.store.active_schedule().await {
        Ok(row) => row,
        Err(StoreError::Gone) => return Err("database: its thread has stopped".into()),
        Err(e) => {
            tracing::warn!(error = %e, "the active schedule cannot be read; replaying");
            return Ok(());
        }
    };
    let Some(row) = row else {
        return Ok(());
    };
    let built = match plan_of(&row) {
        Ok(plan) => app
            .live
            .build_schedule(row.id, row.name.clone(), plan)
            .await
            .map_err(|e| e.to_string()),
        Err(e) => Err(e.0.to_string()),
    };
    match built {
        Ok(b) => {
            let _one = app.live.changes.lock().await;
            app.live
                .engine
                .activate(b)
                .await
                .map_err(|e| format!("live engine: {}", e.message))?;
            tracing::info!(id = row.id, name = %row.name, "live run: following the active schedule");
        }
        Err(e) => {
            tracing::warn!(id = row.id, error = %e, "the active schedule cannot be followed; it is deactivated and the replay runs");
            if let Err(e) = app.store.deactivate(row.id).await {
                tracing::warn!(id = row.id, error = %e, "the schedule could not be deactivated");
            }
        }
    }
    Ok(())
}

#[utoipa::path(post, path = "/telemetry", tag = "schedules", operation_id = "recordTelemetry",
    request_body = TelemetryRequest, security(("bearer" = []), ()),
    responses((status = 200, description = "Solved (the pose the lengths hold), compared with the \
                command at its instant, stored and shown in the next live frames", body = MeasuredJson),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 401, description = "The token is needed (code `unauthorized`): the \
                server has one configured, or listens beyond loopback", body = ErrorBody),
              (status = 403, description = "Sent by a web page of another origin (code \
                `forbidden_origin`)", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 422, description = "Invalid field, or no equilibrium for these lengths", body = ErrorBody),
              (status = 503, description = "A measurement is being solved and the next waited too \
                long, or the server is stopping (code `busy`)", body = ErrorBody),
              (status = 507, description = "The database's disk is full (code `storage_full`)", body = ErrorBody)))]
pub async fn telemetry(
    State(app): State<AppState>,
    _auth: Authorized,
    ApiJson(req): ApiJson<TelemetryRequest>,
) -> Result<Json<MeasuredJson>, HttpError> {
    Ok(Json(app.ingest.ingest(req).await?))
}

/// Most measurements one `GET /telemetry` answers.
pub const MAX_TELEMETRY_ROWS: usize = 100_000;

/// Format of `GET /telemetry`.
#[derive(Deserialize, utoipa::ToSchema, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ExportFormat {
    /// One `TelemetryRecordJson` a line.
    Ndjson,
    /// One row per measurement, a column per cable.
    Csv,
}

/// Query of `GET /telemetry`.
#[derive(Deserialize, IntoParams)]
#[into_params(parameter_in = Query)]
#[serde(deny_unknown_fields)]
pub struct TelemetryQuery {
    /// From this instant (RFC 3339 in UTC, 1900–2099, inclusive; default: 24 h ago).
    #[param(format = DateTime)]
    from: Option<String>,
    /// To this instant (exclusive; default: now).
    #[param(format = DateTime)]
    to: Option<String>,
    /// `ndjson` (default) or `csv`.
    #[param(inline)]
    format: Option<ExportFormat>,
    /// Most measurements (default and at most 100 000); when cut, the header
    /// `x-feedtrack-next-after` gives the `after` of the next page.
    #[param(minimum = 1, maximum = 100000)]
    limit: Option<usize>,
    /// Continue after this cursor (`x-feedtrack-next-after` of the previous page): nothing is
    /// skipped or repeated, even where measurements share an instant.
    #[param(pattern = "^-?[0-9]{1,300}(\\.[0-9]{1,300})?:-?[0-9]{1,18}$")]
    after: Option<String>,
}

#[utoipa::path(get, path = "/telemetry", tag = "schedules", operation_id = "exportTelemetry",
    params(TelemetryQuery),
    responses((status = 200, description = "Stored measurements with their solutions, oldest first: \
                NDJSON (one TelemetryRecordJson a line) or CSV, streamed (a failure while \
                streaming cuts the transfer)",
                content((TelemetryRecordJson = "application/x-ndjson"), (String = "text/csv")),
                headers(("x-feedtrack-next-after" = String, description = "Only when more \
                    measurements follow: the `after` of the next page"))),
              (status = 421, description = "The `Host` is not a name of this server (code \
                `misdirected_host`: DNS rebinding, or a request meant for another server)", body = ErrorBody),
              (status = 422, description = "Invalid or unknown query parameter (named in \
                `field`)", body = ErrorBody),
              (status = 503, description = "Every export slot is taken (`max_exports` at \
                once; code `busy`)", body = ErrorBody)))]
pub async fn telemetry_export(
    State(app): State<AppState>,
    ApiQuery(q): ApiQuery<TelemetryQuery>,
) -> Result<Response, HttpError> {
    let now = app.live.engine.clock.utc();
    let parse = |v: &Option<String>, field: &'static str, default: Utc| -> Result<Utc, HttpError> {
        match v {
            Some(s) => Ok(Utc::parse(s, field).map_err(ApiError::from)?),
            None => Ok(default),
        }
    };
    let from = parse(&q.from, "from", now.plus_seconds(-86_400.0))?;
    let to = parse(&q.to, "to", now.plus_seconds(1.0))?;
    let limit = q.limit.unwrap_or(MAX_TELEMETRY_ROWS);
    if !(1..=MAX_TELEMETRY_ROWS).contains(&limit) {
        return Err(invalid(
            "limit",
            format!("limit must be in [1, {MAX_TELEMETRY_ROWS}], got {limit}"),
        ));
    }
    let csv = q.format == Some(ExportFormat::Csv);
    let after = match &q.after {
        None => None,
        Some(c) => Some(
            c.split_once(':')
                .filter(|(a, b)| cursor_part(a, 300, true) && cursor_part(b, 18, false))
                .and_then(|(a, b)| Some((a.parse::<f64>().ok()?, b.parse::<i64>().ok()?)))
                .filter(|(a, _)| a.is_finite())
                .ok_or_else(|| {
                    invalid(
                        "after",
                        format!(
                            "after is the x-feedtrack-next-after of a previous page (ms:id), got {c:?}"
                        ),
                    )
                })?,
        ),
    };
    let store = app.store.clone();
    let Some(permit) = store.try_export() else {
        app.metrics.busy.inc();
        return Err(HttpError::new(
            ErrorCode::Busy,
            format!(
                "every telemetry export slot is taken ({} at once, max_exports); try again shortly",
                store.max_exports()
            ),
        ));
    };
    // The page is fixed before the first byte (its end, so the header is known; the newest
    // row, so it holds what one query would have answered now); then it is read in pages of
    // EXPORT_PAGE_ROWS, each one job of the database thread, into a channel of two pieces.
    let export = store
        .export(from.unix_ms(), to.unix_ms(), after, limit)
        .await
        .map_err(db)?;
    let cables = match csv {
        true => Some(store.export_cables(&export).await.map_err(db)?),
        false => None,
    };
    let body = app
        .pool
        .stream("telemetry_export", permit, 2, move |_, send| {
            stream_export(&store, &export, cables, send);
        });
    let mime = if csv {
        "text/csv; charset=utf-8"
    } else {
        "application/x-ndjson"
    };
    let mut resp = ([(header::CONTENT_TYPE, mime)], body).into_response();
    if let Some(n) = export
        .next
        .and_then(|(ms, id)| HeaderValue::from_str(&format!("{ms}:{id}")).ok())
    {
        resp.headers_mut().insert(NEXT_AFTER, n);
    }
    Ok(resp)
}

/// Whether `s` is one part of an export cursor as the server writes it (and its documented
/// `pattern` states): an optional `-`, 1 to `digits` digits, and (if `fraction`) optionally `.`
/// with 1 to 300 more. (`f64` parsing alone would also take `1e5`, `+1`, `.5` or `inf`.)
fn cursor_part(s: &str, digits: usize, fraction: bool) -> bool {
    let run = |t: &str, most: usize| {
        (1..=most).contains(&t.len()) && t.bytes().all(|b| b.is_ascii_digit())
    };
    let s = s.strip_prefix('-').unwrap_or(s);
    match s.split_once('.') {
        Some((int, frac)) => fraction && run(int, digits) && run(frac, 300),
        None => run(s, digits),
    }
}

/// Sends export `e` page by page (the CSV header first when `cables` is given). A failure
/// ends the body with an error: the client sees a cut transfer, never a short success.
fn stream_export(
    store: &super::store::Store,
    e: &super::store::Export,
    cables: Option<usize>,
    send: &dyn Fn(Result<Bytes, std::io::Error>) -> bool,
) {
    let fail = |what: String| {
        tracing::error!(error = %what, "telemetry export cut");
        let _ = send(Err(std::io::Error::other(what)));
    };
    if let Some(c) = cables {
        match feedtrack_api::encode::telemetry::telemetry_csv_header(c) {
            Ok(h) => {
                if !send(Ok(Bytes::from(h))) {
                    return;
                }
            }
            Err(err) => return fail(err.to_string()),
        }
    }
    let mut after = e.after;
    loop {
        let rows = match store.export_page_blocking(e, after, EXPORT_PAGE_ROWS) {
            Ok(rows) => rows,
            Err(err) => return fail(err.to_string()),
        };
        let Some(last) = rows.last() else {
            return;
        };
        after = (last.utc_ms, last.id);
        let pairs: Vec<(&str, &str)> = rows
            .iter()
            .map(|r| (&r.measurement_json[..], &r.measured_json[..]))
            .collect();
        let piece = match cables {
            Some(c) => feedtrack_api::encode::telemetry::telemetry_csv_rows(&pairs, c),
            None => feedtrack_api::encode::telemetry::telemetry_ndjson(&pairs),
        };
        match piece {
            Ok(b) => {
                if !send(Ok(Bytes::from(b))) {
                    return;
                }
            }
            Err(err) => return fail(err.to_string()),
        }
        if rows.len() < EXPORT_PAGE_ROWS {
            return;
        }
    }
}
