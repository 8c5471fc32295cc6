//! The route list of the API, registered once: [`api_routes`] gives both the axum router and
//! the OpenAPI 3.1 document (utoipa-axum), so the two cannot disagree. `docs/openapi.json` is a
//! committed copy of the document; a test fails when they drift (regenerate with
//! `feedtrack openapi > docs/openapi.json`).

use feedtrack_api::wire::{ClockJson, ControlJson, FrameJson, ScenarioJson, ServerMessage};
use serde_json::{Value, json};
use utoipa::OpenApi;
use utoipa_axum::router::OpenApiRouter;
use utoipa_axum::routes;

use super::{AppState, handlers, live, schedules};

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
        (name = "schedules", description = "Stored schedules the live run follows, and telemetry"),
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
        .routes(routes!(handlers::modes))
        .routes(routes!(handlers::trajectory))
        .routes(routes!(handlers::plan))
        .routes(routes!(schedules::create, schedules::list))
        .routes(routes!(schedules::get_one, schedules::delete))
        .routes(routes!(schedules::activate))
        .routes(routes!(schedules::deactivate))
        .routes(routes!(schedules::telemetry, schedules::telemetry_export))
        .route("/live", axum::routing::get(live::socket))
        .route("/openapi.json", axum::routing::get(handlers::openapi));
    OpenApiRouter::with_openapi(ApiDoc::openapi()).nest("/api/v1", v1)
}

/// The document as pretty JSON.
pub fn document() -> String {
    let (_, doc) = api_routes().split_for_parts();
    let mut v = match serde_json::to_value(&doc) {
        Ok(v) => v,
        Err(e) => return format!("{{\"error\": \"{e}\"}}"),
    };
    tighten(&mut v);
    serde_json::to_string_pretty(&v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// `{"oneOf": [ {a given, b absent or null}, {b given, a absent or null} ]}`.
fn exactly_one(a: &str, a_schema: Value, b: &str, b_schema: Value) -> Value {
    json!([
        {"required": [a], "properties": {a: a_schema, b: {"type": "null"}}},
        {"required": [b], "properties": {b: b_schema, a: {"type": "null"}}}
    ])
}

/// Constraints the derive macros cannot state, added to the generated document: "exactly one
/// of" pairs, constraints on array items, closed trajectory and control variants. Each is
/// enforced by the server too (the conformance run checks both directions).
fn tighten(doc: &mut Value) {
    let Some(schemas) = doc
        .pointer_mut("/components/schemas")
        .and_then(Value::as_object_mut)
    else {
        return;
    };
    let positive = json!({"type": "number", "exclusiveMinimum": 0.0});
    for name in [
        "InverseRequest",
        "ForwardRequest",
        "TrajectoryRequest",
        "ModesRequest",
    ] {
        if let Some(s) = schemas.get_mut(name) {
            s["oneOf"] = exactly_one(
                "preset",
                json!({"type": "string"}),
                "system",
                json!({"$ref": "#/components/schemas/SystemJson"}),
            );
        }
    }
    // A stored schedule keeps its report without samples.
    if let Some(s) = schemas.get_mut("ScheduleRequest") {
        s["properties"]["plan"] = json!({"allOf": [
            {"$ref": "#/components/schemas/PlanRequest"},
            {"properties": {"include_samples": {"type": "boolean", "enum": [false]}}}
        ]});
    }
    if let Some(s) = schemas.get_mut("TelemetryRequest") {
        s["properties"]["unstretched_lengths_m"]["items"] = json!({"type": "number",
            "exclusiveMinimum": 0.0, "maximum": feedtrack_api::ops::MAX_LENGTH_M});
        s["properties"]["tensions_n"]["items"] = json!({"type": "number",
            "minimum": 0.0, "maximum": feedtrack_api::ops::MAX_TENSION_N});
    }
    if let Some(s) = schemas.get_mut("CableSpecJson") {
        s["oneOf"] = exactly_one(
            "weight_n_per_m",
            positive.clone(),
            "linear_density_kg_per_m",
            positive.clone(),
        );
    }
    if let Some(s) = schemas.get_mut("CableRequest") {
        s["allOf"] = json!([
            {"oneOf": exactly_one("weight_n_per_m", positive.clone(), "linear_density_kg_per_m", positive.clone())},
            {"oneOf": exactly_one("unstretched_length_m", positive.clone(), "horizontal_tension_n", positive.clone())}
        ]);
    }
    if let Some(items) = schemas
        .get_mut("ForwardRequest")
        .and_then(|s| s.pointer_mut("/properties/unstretched_lengths_m/items"))
    {
        items["exclusiveMinimum"] = json!(0.0);
    }
    if let Some(s) = schemas.get_mut("InertiaJson") {
        s["oneOf"] = json!([
            {"type": "array", "minItems": 3, "maxItems": 3, "description": "Rows of the 3×3 tensor (symmetric, positive definite).",
             "items": {"type": "array", "minItems": 3, "maxItems": 3, "items": {"type": "number"}}},
            {"type": "array", "minItems": 3, "maxItems": 3, "description": "Principal moments `[Ixx, Iyy, Izz]`.",
             "items": {"type": "number", "exclusiveMinimum": 0.0}}
        ]);
    }
    if let Some(props) = schemas
        .get_mut("LoadJson")
        .and_then(|s| s.get_mut("properties"))
    {
        let f = feedtrack_api::ops::MAX_LOAD_N;
        props["force_n"]["items"] = json!({"type": "number", "minimum": -f, "maximum": f});
        props["moment_nm"]["items"] =
            json!({"type": "number", "minimum": -100.0 * f, "maximum": 100.0 * f});
    }
    if let Some(variants) = schemas
        .get_mut("TrajectoryJson")
        .and_then(|s| s.get_mut("oneOf"))
        .and_then(Value::as_array_mut)
    {
        for v in variants {
            if let Some(p) = v.get_mut("properties").and_then(Value::as_object_mut)
                && p.contains_key("polar_motion_arcsec")
            {
                p["polar_motion_arcsec"]["items"] =
                    json!({"type": "number", "minimum": -2.0, "maximum": 2.0});
                p["ut1_minus_utc_s"]["minimum"] = json!(-1.0);
                p["ut1_minus_utc_s"]["maximum"] = json!(1.0);
            }
        }
    }
    for name in ["TrajectoryJson", "ControlJson"] {
        if let Some(variants) = schemas
            .get_mut(name)
            .and_then(|s| s.get_mut("oneOf"))
            .and_then(Value::as_array_mut)
        {
            for v in variants {
                v["additionalProperties"] = json!(false);
            }
        }
    }
}
