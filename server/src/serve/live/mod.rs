//! The live run and its WebSocket stream (`GET /api/v1/live`).
//!
//! One [`Engine`] ([`engine`]) owns the live run on its own thread: the scenario on a looping
//! clock, or the active schedule at the wall clock, solved at 60 Hz; each frame is serialised
//! once and published through a `tokio::sync::watch` channel ("latest value wins"). Changes
//! reach it as typed commands, each built beforehand on the blocking pool ([`build`]) by the
//! [`Live`] service ([`service`]) after its rate limit was checked. Time comes from a
//! [`Clock`] ([`clock`]). Every client ([`client`]) has a reader task for its control messages
//! and a writer loop that sends the latest frame at the client's rate, so a slow client skips
//! frames and never holds up the others or grows memory; a client that stops reading is
//! dropped. Message shapes: `feedtrack_api::wire::{ServerMessage, ControlJson}`, documented in
//! `docs/live.md`.

pub mod build;
pub mod client;
pub mod clock;
pub mod engine;
pub mod service;
#[cfg(test)]
mod tests;

use std::collections::HashMap;

use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::{Query, State, WebSocketUpgrade};
use axum::http::{HeaderMap, header};
use axum::response::{IntoResponse, Response};
use feedtrack_api::{ErrorBody, ErrorCode};

pub use clock::{Clock, ManualClock, SystemClock};
pub use engine::Engine;
pub use service::Live;

use super::AppState;
use super::error::HttpError;

/// Most bytes of one control message.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

/// A browser page's `Origin` must be the server's own or one listed in `cors_origins`; clients
/// without an `Origin` (not browsers) pass. `what` completes "a page from … may not …".
pub fn check_origin(app: &AppState, headers: &HeaderMap, what: &str) -> Result<(), HttpError> {
    let Some(origin) = headers.get(header::ORIGIN) else {
        return Ok(());
    };
    let host = headers
        .get(header::HOST)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let origin = origin.to_str().unwrap_or("");
    let same = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
        .is_some_and(|o| o == host);
    if same || app.config.cors_origins.iter().any(|o| o == origin) {
        return Ok(());
    }
    Err(HttpError::new(
        ErrorCode::ForbiddenOrigin,
        format!(
            "a page from {origin:?} may not {what} {host:?} (same origin only, or list it in \
             cors_origins)"
        ),
    ))
}

/// The bearer token of `Authorization` (the scheme in any case).
pub fn bearer(headers: &HeaderMap) -> Option<&str> {
    let v = headers.get(header::AUTHORIZATION)?.to_str().ok()?.trim();
    let (scheme, token) = v.split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}

#[utoipa::path(get, path = "/live", tag = "live",
    params(("token" = Option<String>, Query, description = "The server's token, for changing the live run")),
    responses((status = 101, description = "Switching to the WebSocket protocol: frames of the live \
                run (ServerMessage) out, control messages (ControlJson) in; see docs/live.md"),
              (status = 403, description = "A web page of another origin", body = ErrorBody),
              (status = 426, description = "Not a WebSocket upgrade request", body = ErrorBody)))]
pub async fn socket(
    State(app): State<AppState>,
    headers: HeaderMap,
    Query(query): Query<HashMap<String, String>>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Response {
    let ws = match ws {
        Ok(ws) => ws,
        Err(r) => {
            return HttpError::new(
                ErrorCode::UpgradeRequired,
                format!(
                    "{} (this is the live stream: connect with a WebSocket)",
                    r.body_text()
                ),
            )
            .into_response();
        }
    };
    if let Err(e) = check_origin(&app, &headers, "open the live stream of") {
        return e.into_response();
    }
    let token = bearer(&headers).or(query.get("token").map(String::as_str));
    let authorized = app.token_ok(token);
    ws.read_buffer_size(4096)
        .write_buffer_size(0)
        .max_message_size(MAX_MESSAGE_BYTES)
        .on_upgrade(move |socket| {
            let tracker = app.tracker.clone();
            async move {
                tracker
                    .track_future(client::serve(socket, app, authorized))
                    .await
            }
        })
}
