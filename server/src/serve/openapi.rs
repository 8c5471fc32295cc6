//! The route list of the API, registered once: [`api_routes`] gives both the axum router and
//! the OpenAPI 3.1 document (utoipa-axum), so the two cannot disagree. `docs/openapi.json` is a
//! committed copy of the document; a test fails when they drift (regenerate with
//! `feedtrack openapi > docs/openapi.json`).

use feedtrack_api::wire::{ClockJson, ControlJson, FrameJson, ScenarioJson, ServerMessage};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::{AppState, handlers, live};

#[derive(OpenApi)]
#[openapi(
    info(
        title = "feedtrack API",
        description = "Cable lengths, tensions and anchor forces of a cable-suspended feed cabin \
                       (FAST-like radio telescope) for any pose and trajectory, and the pose from \
                       the cable lengths. SI units; field names carry them. Every answer under \
                       /api is JSON; errors share one shape: {\"error\": {\"code\", \"message\", \
                       \"field\"?}}. The live stream is a WebSocket at /api/v1/live (messages: \
                       ServerMessage, ControlJson; see docs/live.md).",
        license(name = "MIT OR Apache-2.0")
    ),
    components(schemas(ServerMessage, ControlJson, FrameJson, ScenarioJson, ClockJson)),
    tags(
        (name = "solve", description = "Cables, poses, trajectories and plans"),
        (name = "presets", description = "Built-in systems, the catalogue, the workspace map"),
        (name = "live", description = "The live stream"),
        (name = "meta", description = "Liveness")
    )
)]
struct ApiDoc;

/// Every `/api/v1` route with its documentation.
pub fn api_routes() -> OpenApiRouter<AppState> {
    let v1 = OpenApiRouter::new()
        .routes(routes!(handlers::health))
        .routes(routes!(handlers::presets))
        .routes(routes!(handlers::preset))
        .routes(routes!(handlers::workspace))
        .routes(routes!(handlers::catalogue))
        .routes(routes!(handlers::cable))
        .routes(routes!(handlers::inverse))
        .routes(routes!(handlers::forward))
        .routes(routes!(handlers::trajectory))
        .routes(routes!(handlers::plan))
        .routes(routes!(live::socket))
        .route("/openapi.json", axum::routing::get(handlers::openapi));
    OpenApiRouter::with_openapi(ApiDoc::openapi()).nest("/api/v1", v1)
}

/// The document as pretty JSON.
pub fn document() -> String {
    let (_, doc) = api_routes().split_for_parts();
    doc.to_pretty_json()
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}
