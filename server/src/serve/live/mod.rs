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

use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::{Extension, State, WebSocketUpgrade};
use axum::http::{HeaderMap, Uri};
use axum::response::{IntoResponse, Response};
use feedtrack_api::{ErrorBody, ErrorCode};

pub use clock::{Clock, ManualClock, SystemClock};
pub use engine::Engine;
pub use service::Live;

use super::AppState;
use super::auth::bearer;
use super::error::HttpError;
use super::extract::ApiQuery;
use super::transport::ConnectionSlot;

/// The socket URL's query: only the token (anything else is refused, naming it).
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveQuery {
    /// The server's token, for changing the live run (browsers cannot set headers on a
    /// WebSocket).
    token: Option<String>,
}

/// Most bytes of one control message.
pub const MAX_MESSAGE_BYTES: usize = 64 * 1024;

#[utoipa::path(get, path = "/live", tag = "live",
    params(("token" = Option<String>, Query, description = "The server's token, for changing the live run")),
    responses((status = 101, description = "Switching to the WebSocket protocol: frames of the live \
                run (ServerMessage) out, control messages (ControlJson) in; see docs/live.md"),
              (status = 403, description = "A web page of another origin", body = ErrorBody),
              (status = 421, description = "The Host is not a name of this server (DNS rebinding; \
                see allowed_hosts)", body = ErrorBody),
              (status = 426, description = "Not a WebSocket upgrade request", body = ErrorBody)))]
pub async fn socket(
    State(app): State<AppState>,
    headers: HeaderMap,
    uri: Uri,
    slot: Option<Extension<ConnectionSlot>>,
    query: Result<ApiQuery<LiveQuery>, HttpError>,
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
) -> Response {
    if let Err(e) = app.auth.check_host(&headers, &uri) {
        return e.into_response();
    }
    let query = match query {
        Ok(ApiQuery(q)) => q,
        Err(e) => return e.into_response(),
    };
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
    if let Err(e) = app
        .auth
        .check_origin(&headers, &uri, "open the live stream of")
    {
        return e.into_response();
    }
    let token = bearer(&headers).or(query.token.as_deref());
    let authorized = app.auth.token_ok(token);
    ws.read_buffer_size(4096)
        .write_buffer_size(0)
        .max_message_size(MAX_MESSAGE_BYTES)
        .on_upgrade(move |socket| {
            let tracker = app.tracker.clone();
            async move {
                tracker
                    .track_future(client::serve(socket, app, authorized))
                    .await;
                // The connection's slots (max_connections, per IP) are held as long as the
                // socket: hyper's connection task ended at the upgrade.
                drop(slot);
            }
        })
}
