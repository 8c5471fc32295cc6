//! The OpenAPI 3.1 document, generated from the handlers' annotations and the wire types
//! (utoipa; nothing is downloaded). `docs/openapi.json` is a committed copy; a test fails when
//! they drift (regenerate with `feedtrack openapi > docs/openapi.json`).

use feedtrack_solver::api;
use utoipa::OpenApi;

use super::http;

#[derive(OpenApi)]
#[openapi(
    info(
        title = "feedtrack API",
        description = "Cable lengths, tensions and anchor forces of a cable-suspended feed cabin \
                       (FAST-like radio telescope) for any pose and trajectory, and the pose from \
                       the cable lengths. SI units; field names carry them. Errors share one \
                       shape: {\"error\": {\"code\", \"message\", \"field\"?}}. The live stream is \
                       a WebSocket at /api/v1/live (messages: ServerMessage, ControlJson; see \
                       docs/live.md).",
        license(name = "MIT OR Apache-2.0")
    ),
    paths(
        http::health,
        http::presets,
        http::preset,
        http::workspace,
        http::catalogue,
        http::cable,
        http::inverse,
        http::forward,
        http::trajectory,
        http::plan
    ),
    components(schemas(
        api::ServerMessage,
        api::ControlJson,
        api::FrameJson,
        api::ScenarioJson,
        api::ClockJson
    )),
    tags(
        (name = "solve", description = "Cables, poses and trajectories"),
        (name = "presets", description = "Built-in systems"),
        (name = "meta", description = "Liveness")
    )
)]
struct ApiDoc;

/// The document as pretty JSON.
pub fn document() -> String {
    ApiDoc::openapi()
        .to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}
