//! Stored schedules and telemetry: `/api/v1/schedules…` and `/api/v1/telemetry`. Changes need
//! the token by the live run's rule ([`Authorized`]); every change is committed to the
//! database before it is answered.

use axum::Json;
use axum::body::Body;
use axum::extract::{Path, Query, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use feedtrack_api::ops;
use feedtrack_api::wire::{
    MeasuredJson, PlanRequest, ScheduleJson, ScheduleListJson, ScheduleRequest,
    ScheduleSummaryJson, TelemetryRecordJson, TelemetryRequest,
};
use feedtrack_api::{ApiError, ErrorBody, ErrorCode, ErrorDetail};
use feedtrack_solver::sky::Utc;
use serde::Deserialize;
use utoipa::IntoParams;

use super::AppState;
use super::error::HttpError;
use super::extract::ApiJson;
use super::store::{ScheduleRow, StoreError};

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

fn db(e: StoreError) -> HttpError {
    tracing::error!(error = %e, "database");
    HttpError::new(ErrorCode::Internal, e.to_string())
}

fn now_utc() -> Utc {
    Utc::from_unix_ms(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs_f64() * 1e3)
            .unwrap_or(0.0),
    )
}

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

#[utoipa::path(post, path = "/schedules", tag = "schedules", request_body = ScheduleRequest,
    responses((status = 201, description = "Validated, solved and stored (inactive); a plan with \
                warnings is stored with them in its report", body = ScheduleJson),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 401, description = "The token is needed", body = ErrorBody),
              (status = 404, description = "Unknown preset", body = ErrorBody),
              (status = 413, description = "Body too large", body = ErrorBody),
              (status = 422, description = "Invalid name or plan (fields under `plan.`)", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken", body = ErrorBody)))]
pub async fn create(
    State(app): State<AppState>,
    _auth: Authorized,
    ApiJson(req): ApiJson<ScheduleRequest>,
) -> Result<Response, HttpError> {
    let budget = app.config.budget;
    let plan = req.plan.clone();
    let (req, checked) = app
        .pool
        .solve("schedule", move |cancel| {
            ops::check_schedule(&req, &budget, &|| cancel.go_on()).map(|c| (req, c))
        })
        .await?;
    let internal = |e: serde_json::Error| HttpError::new(ErrorCode::Internal, e.to_string());
    let plan_json = serde_json::to_string(&plan).map_err(internal)?;
    let report_json = serde_json::to_string(&checked.report).map_err(internal)?;
    let created = now_utc().to_iso();
    let id = app
        .store
        .insert_schedule(
            req.name.trim().to_string(),
            created.clone(),
            checked.start_utc.clone(),
            checked.end_utc.clone(),
            plan_json,
            report_json.clone(),
        )
        .await
        .map_err(db)?;
    let body = whole(
        &ScheduleRow {
            id,
            name: req.name.trim().to_string(),
            created_utc: created,
            active: false,
            start_utc: checked.start_utc,
            end_utc: checked.end_utc,
            plan_json: String::new(),
            report_json,
        },
        None,
    )?;
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, format!("/api/v1/schedules/{id}"))],
        Json(body),
    )
        .into_response())
}

#[utoipa::path(get, path = "/schedules", tag = "schedules",
    responses((status = 200, description = "Every stored schedule, newest first", body = ScheduleListJson)))]
pub async fn list(State(app): State<AppState>) -> Result<Json<ScheduleListJson>, HttpError> {
    let rows = app.store.list_schedules().await.map_err(db)?;
    Ok(Json(ScheduleListJson {
        schedules: rows
            .iter()
            .map(|r| summary(r, app.live.engine.following()))
            .collect(),
    }))
}

#[utoipa::path(get, path = "/schedules/{id}", tag = "schedules",
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "The schedule with its report", body = ScheduleJson),
              (status = 404, description = "No such schedule", body = ErrorBody)))]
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
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Active: the live run follows it at the wall clock \
                (`now` mode; `starts_in_s` when its first item starts later); any other schedule \
                is deactivated", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody),
              (status = 422, description = "It has already ended (`field: end_utc`), or its preset \
                is not the live run's", body = ErrorBody),
              (status = 429, description = "The live run changed less than 0.5 s ago", body = ErrorBody),
              (status = 503, description = "Every solve slot is taken", body = ErrorBody)))]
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
    {
        // The store and the engine change together, one change at a time.
        let _one = app.live.changes.lock().await;
        if !app.store.activate(id).await.map_err(db)? {
            return Err(not_found(id));
        }
        app.live.engine.activate(built).await.map_err(refused)?;
    }
    ticket.commit();
    let mut s = summary(&row, app.live.engine.following());
    s.active = true;
    s.starts_in_s = starts_in_s;
    Ok(Json(s))
}

#[utoipa::path(post, path = "/schedules/{id}/deactivate", tag = "schedules",
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Not active (also when it was not): the live run \
                goes back to replay if it followed it", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody)))]
pub async fn deactivate(
    State(app): State<AppState>,
    _auth: Authorized,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleSummaryJson>, HttpError> {
    let id = id_of(id)?;
    let row = {
        let _one = app.live.changes.lock().await;
        let row = app.store.deactivate(id).await.map_err(db)?;
        let row = row.ok_or_else(|| not_found(id))?;
        app.live.engine.deactivate(id).await.map_err(refused)?;
        row
    };
    let mut s = summary(&row, app.live.engine.following());
    s.active = false;
    Ok(Json(s))
}

fn plan_of(row: &ScheduleRow) -> Result<PlanRequest, HttpError> {
    serde_json::from_str(&row.plan_json)
        .map_err(|e| HttpError::new(ErrorCode::Internal, format!("stored plan: {e}")))
}

#[utoipa::path(delete, path = "/schedules/{id}", tag = "schedules",
    params(("id" = i64, Path, description = "The schedule's id", minimum = 1)),
    responses((status = 200, description = "Deleted (deactivated first: the live run goes back \
                to replay)", body = ScheduleSummaryJson),
              (status = 401, description = "The token is needed", body = ErrorBody),
              (status = 404, description = "No such schedule", body = ErrorBody)))]
pub async fn delete(
    State(app): State<AppState>,
    _auth: Authorized,
    id: Result<Path<String>, axum::extract::rejection::PathRejection>,
) -> Result<Json<ScheduleSummaryJson>, HttpError> {
    let id = id_of(id)?;
    let row = {
        let _one = app.live.changes.lock().await;
        let row = app.store.delete_schedule(id).await.map_err(db)?;
        let row = row.ok_or_else(|| not_found(id))?;
        app.live.engine.deactivate(id).await.map_err(refused)?;
        row
    };
    let mut s = summary(&row, None);
    s.active = false;
    Ok(Json(s))
}

/// At start: the schedule that was active when the server stopped is followed again, unless
/// it has ended meanwhile (then it is deactivated) or cannot be run (then the replay runs).
pub async fn restore_active(app: &AppState) -> Result<(), String> {
    let row = app
        .store
        .active_schedule()
        .await
        .map_err(|e| format!("database: {e}"))?;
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
            app.store
                .deactivate(row.id)
                .await
                .map_err(|e| format!("database: {e}"))?;
        }
    }
    Ok(())
}

#[utoipa::path(post, path = "/telemetry", tag = "schedules", request_body = TelemetryRequest,
    responses((status = 200, description = "Solved (the pose the lengths hold), compared with the \
                command at its instant, stored and shown in the next live frames", body = MeasuredJson),
              (status = 400, description = "Malformed JSON", body = ErrorBody),
              (status = 401, description = "The token is needed", body = ErrorBody),
              (status = 422, description = "Invalid field, or no equilibrium for these lengths", body = ErrorBody)))]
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
    /// From this instant (RFC 3339 UTC, inclusive; default: 24 h ago).
    from: Option<String>,
    /// To this instant (exclusive; default: now).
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
    #[param(pattern = "^-?[0-9.]+:-?[0-9]+$")]
    after: Option<String>,
}

#[utoipa::path(get, path = "/telemetry", tag = "schedules", params(TelemetryQuery),
    responses((status = 200, description = "Stored measurements with their solutions, oldest first: \
                NDJSON (one TelemetryRecordJson a line) or CSV",
                content((TelemetryRecordJson = "application/x-ndjson"), (String = "text/csv"))),
              (status = 422, description = "Invalid query", body = ErrorBody)))]
pub async fn telemetry_export(
    State(app): State<AppState>,
    q: Result<Query<TelemetryQuery>, axum::extract::rejection::QueryRejection>,
) -> Result<Response, HttpError> {
    let Query(q) = q.map_err(|e| {
        HttpError(ApiError::Shape {
            field: None,
            message: e.body_text(),
        })
    })?;
    let now = now_utc();
    let parse = |v: &Option<String>, field: &str, default: Utc| -> Result<Utc, HttpError> {
        match v {
            Some(s) => Ok(Utc::parse(s, field).map_err(ApiError::from)?),
            None => Ok(default),
        }
    };
    let from = parse(&q.from, "from", now.plus_seconds(-86_400.0))?;
    let to = parse(&q.to, "to", now.plus_seconds(1.0))?;
    let limit = q.limit.unwrap_or(MAX_TELEMETRY_ROWS);
    if !(1..=MAX_TELEMETRY_ROWS).contains(&limit) {
        return Err(HttpError(ApiError::Other {
            code: ErrorCode::InvalidInput,
            message: format!("limit must be in [1, {MAX_TELEMETRY_ROWS}], got {limit}"),
            field: Some("limit".into()),
        }));
    }
    let csv = q.format == Some(ExportFormat::Csv);
    let after = match &q.after {
        None => None,
        Some(c) => Some(
            c.split_once(':')
                .and_then(|(a, b)| Some((a.parse::<f64>().ok()?, b.parse::<i64>().ok()?)))
                .filter(|(a, _)| a.is_finite())
                .ok_or_else(|| {
                    HttpError(ApiError::Other {
                        code: ErrorCode::InvalidInput,
                        message: format!(
                            "after is the x-feedtrack-next-after of a previous page (ms:id), got {c:?}"
                        ),
                        field: Some("after".into()),
                    })
                })?,
        ),
    };
    let rows = app
        .store
        .telemetry(from.unix_ms(), to.unix_ms(), after, limit)
        .await
        .map_err(db)?;
    let next = (rows.len() == limit)
        .then(|| rows.last().map(|r| format!("{}:{}", r.utc_ms, r.id)))
        .flatten();
    let permit = app.pool.solve_slot().await?;
    let body = app
        .pool
        .blocking("telemetry_export", permit, move |_| {
            if csv {
                feedtrack_api::encode::telemetry::telemetry_csv(
                    &rows
                        .iter()
                        .map(|r| (&r.measurement_json[..], &r.measured_json[..]))
                        .collect::<Vec<_>>(),
                )
            } else {
                feedtrack_api::encode::telemetry::telemetry_ndjson(
                    &rows
                        .iter()
                        .map(|r| (&r.measurement_json[..], &r.measured_json[..]))
                        .collect::<Vec<_>>(),
                )
            }
        })
        .await??;
    let mime = if csv {
        "text/csv; charset=utf-8"
    } else {
        "application/x-ndjson"
    };
    let mut resp = ([(header::CONTENT_TYPE, mime)], Body::from(body)).into_response();
    if let Some(n) = next.and_then(|n| header::HeaderValue::from_str(&n).ok()) {
        resp.headers_mut().insert("x-feedtrack-next-after", n);
    }
    Ok(resp)
}
