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
        .routes(routes!(handlers::simulate))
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
    preset_names(&mut v);
    utc_patterns(&mut v);
    security(&mut v);
    shared_errors(&mut v);
    serde_json::to_string_pretty(&v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

/// The canonical RFC 3339 form of a UTC instant every `format: date-time` of a request is held
/// to: `Z` (no other offset), the years the sky models cover (1900–2099), no 60th second (the
/// parser takes one only where a leap second was inserted), at most 9 decimals of a second (more
/// could round the second up to 60). The parser is more lenient (a space for `T`, no `Z`,
/// surrounding white space); the document states the one form to send.
pub const UTC_PATTERN: &str = "^(19|20)[0-9]{2}-(0[1-9]|1[0-2])-(0[1-9]|[12][0-9]|3[01])T\
                               ([01][0-9]|2[0-3]):[0-5][0-9]:[0-5][0-9](\\.[0-9]{1,9})?Z$";

/// Adds [`UTC_PATTERN`] to every `format: date-time` string of the document.
fn utc_patterns(v: &mut Value) {
    match v {
        Value::Object(m) => {
            if m.get("format").and_then(Value::as_str) == Some("date-time") {
                m.insert("pattern".into(), json!(UTC_PATTERN));
            }
            m.values_mut().for_each(utc_patterns);
        }
        Value::Array(a) => a.iter_mut().for_each(utc_patterns),
        _ => {}
    }
}

/// The `name` of the preset routes: a built-in preset; for the workspace map one with a
/// reflector.
fn preset_names(doc: &mut Value) {
    let presets = feedtrack_api::ops::presets();
    let all: Vec<&str> = presets.iter().map(|p| p.name.as_str()).collect();
    let dish: Vec<&str> = presets
        .iter()
        .filter(|p| p.system.reflector.is_some())
        .map(|p| p.name.as_str())
        .collect();
    for (path, names) in [
        ("/api/v1/presets/{name}", all),
        ("/api/v1/presets/{name}/workspace", dish),
    ] {
        let Some(params) = doc
            .pointer_mut(&format!(
                "/paths/{}/get/parameters",
                path.replace('/', "~1")
            ))
            .and_then(Value::as_array_mut)
        else {
            continue;
        };
        for p in params {
            if p["name"] == "name" && p["in"] == "path" {
                p["schema"]["enum"] = json!(names);
            }
        }
    }
}

/// The bearer token: a security scheme, required (in the alternative "bearer or nothing") by
/// every operation that takes the [`super::auth::Authorized`] extractor.
fn security(doc: &mut Value) {
    doc["components"]["securitySchemes"] = json!({"bearer": {
        "type": "http",
        "scheme": "bearer",
        "description": "The server's token (`FEEDTRACK_TOKEN`), as `Authorization: Bearer …`, on \
            the operations that change state (schedules, activation, telemetry). Needed only \
            when the server requires one: always when a token is configured, and always when \
            it listens beyond loopback (without a configured token changes are then refused); \
            a server on loopback without a token takes changes without one. The live socket \
            takes the same token (`?token=` or a message's `token`). Reads never need it."
    }});
}

/// Errors any operation can get from the layers in front of every handler (the limits layer:
/// a declared body over the limit, the URI, the headers; the query check of operations that
/// take no query; a failure of ours), added where an operation does not describe them itself.
fn shared_errors(doc: &mut Value) {
    let error = |description: &str| {
        json!({"description": description, "content": {"application/json": {"schema":
            {"$ref": "#/components/schemas/ErrorBody"}}}})
    };
    doc["components"]["responses"] = json!({
        "PayloadTooLarge": error("A declared body over the limit (`body_limit_bytes`; code \
            `payload_too_large`), refused before it is read"),
        "UriTooLong": error("The request URI is over 8 KiB (code `uri_too_long`)"),
        "HeadersTooLarge": error("The request headers are over 32 KiB together (code \
            `headers_too_large`)"),
        "QueryParameter": error("A query parameter: this operation takes none (code \
            `invalid_request`, the parameter named in `field`)"),
        "Internal": error("A failure of ours (code `internal`)"),
    });
    let shared = [
        ("413", "PayloadTooLarge"),
        ("414", "UriTooLong"),
        ("422", "QueryParameter"),
        ("431", "HeadersTooLarge"),
        ("500", "Internal"),
    ];
    let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) else {
        return;
    };
    for item in paths.values_mut() {
        let Some(item) = item.as_object_mut() else {
            continue;
        };
        for (_, op) in item.iter_mut() {
            let Some(responses) = op.get_mut("responses").and_then(Value::as_object_mut) else {
                continue;
            };
            for (status, name) in shared {
                if !responses.contains_key(status) {
                    responses.insert(
                        status.into(),
                        json!({"$ref": format!("#/components/responses/{name}")}),
                    );
                }
            }
            // In status order.
            let mut sorted: Vec<(String, Value)> = std::mem::take(responses).into_iter().collect();
            sorted.sort_by(|a, b| a.0.cmp(&b.0));
            responses.extend(sorted);
        }
    }
}

/// What the dynamic cable model asks of `POST /simulate` and `POST /modes` (each enforced by
/// the api too): elastic cables (the presets with `ea_n` on every cable; a system's cables each
/// with `ea_n`) unless `cable_model` is `quasi_static`, segment counts from 4 to 200, the winch
/// and load series' ranges; for modes, `count` and `segments` only with the dynamic model,
/// `motion` only with the quasi-static one; for simulations, `segments` and `damping` only with
/// the dynamic model.
fn dynamic_requests(
    schemas: &mut serde_json::Map<String, Value>,
    presets: &[feedtrack_api::wire::PresetJson],
) {
    let elastic =
        |p: &feedtrack_api::wire::PresetJson| p.system.cables.iter().all(|c| c.ea_n.is_some());
    let names = |f: &dyn Fn(&feedtrack_api::wire::PresetJson) -> bool| -> Vec<String> {
        presets
            .iter()
            .filter(|p| f(p))
            .map(|p| p.name.clone())
            .collect()
    };
    let inelastic_names = names(&|p| !elastic(p));
    let seconds = json!({"type": "number", "minimum": 0.0,
        "maximum": feedtrack_api::ops::MAX_SERIES_T_S});
    let vector = json!({"type": "array", "minItems": 3, "maxItems": 3,
        "items": {"type": "number", "minimum": -1e9, "maximum": 1e9}});
    if let Some(s) = schemas.get_mut("SegmentsJson")
        && let Some(fixed) = s.pointer_mut("/oneOf/0")
    {
        fixed["minimum"] = json!(feedtrack_solver::dynamics::build::SEGMENTS_MIN);
        fixed["maximum"] = json!(feedtrack_solver::dynamics::build::SEGMENTS_MAX);
    }
    // The dynamic model (cable_model absent or "dynamic") needs elastic cables; segments and
    // damping are its alone.
    let needs_elastic = || {
        let mut rules = vec![json!({"not": {"required": ["system"], "properties": {
                "cable_model": {"const": "dynamic"},
                "system": {"type": "object", "required": ["cables"], "properties": {"cables":
                    {"contains": {"anyOf": [{"not": {"required": ["ea_n"]}},
                        {"properties": {"ea_n": {"type": "null"}}}]}}}}}}})];
        if !inelastic_names.is_empty() {
            rules.push(json!({"not": {"required": ["preset"], "properties": {
                "preset": {"enum": inelastic_names}, "cable_model": {"const": "dynamic"}}}}));
        }
        rules
    };
    if let Some(s) = schemas.get_mut("SimulateRequest") {
        let mut rules = needs_elastic();
        rules.push(json!({"not": {"required": ["cable_model"],
        "properties": {"cable_model": {"const": "quasi_static"}},
        "anyOf": [
            {"required": ["segments"], "properties": {"segments": {"not": {"type": "null"}}}},
            {"required": ["damping"], "properties": {"damping": {"not": {"type": "null"}}}}
        ]}}));
        s["allOf"] = json!(rules);
    }
    if let Some(p) = schemas
        .get_mut("WinchesJson")
        .and_then(|s| s.get_mut("properties"))
    {
        p["t_s"]["items"] = seconds.clone();
        p["unstretched_lengths_m"]["items"] = json!({"type": "array", "minItems": 1,
            "items": {"type": "number", "exclusiveMinimum": 0.0,
                "maximum": feedtrack_api::ops::MAX_LENGTH_M}});
    }
    if let Some(p) = schemas
        .get_mut("LoadsJson")
        .and_then(|s| s.get_mut("properties"))
    {
        p["t_s"]["items"] = seconds;
        for name in ["force_n", "moment_n_m"] {
            p[name]["items"] = vector.clone();
        }
    }
    if let Some(s) = schemas.get_mut("ModesRequest") {
        let mut rules = vec![
            // count, segments and method are the dynamic model's.
            json!({"not": {"required": ["cable_model"],
            "properties": {"cable_model": {"const": "quasi_static"}},
            "anyOf": [
                {"required": ["count"], "properties": {"count": {"type": "integer"}}},
                {"required": ["segments"], "properties": {"segments": {"not": {"type": "null"}}}},
                {"required": ["method"], "properties": {"method": {"not": {"type": "null"}}}}
            ]}}),
            // The dynamic modes are about a static equilibrium (cable_model absent: dynamic).
            json!({"not": {"required": ["motion"], "properties": {
                "motion": {"type": "object"}, "cable_model": {"const": "dynamic"}}}}),
        ];
        // The dynamic model needs elastic cables.
        rules.extend(needs_elastic());
        s["allOf"] = json!(rules);
    }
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
    // Presets by name: every built-in one; where a reflector and a site are needed (plans),
    // only those that have them.
    let presets = feedtrack_api::ops::presets();
    let names = |f: &dyn Fn(&feedtrack_api::wire::PresetJson) -> bool| -> Vec<String> {
        presets
            .iter()
            .filter(|p| f(p))
            .map(|p| p.name.clone())
            .collect()
    };
    let all = names(&|_| true);
    let sky = names(&|p| p.system.reflector.is_some() && p.system.site.is_some());
    let name = json!({"type": "string", "maxLength": feedtrack_api::wire::trajectory::MAX_NAME_CHARS,
        "pattern": feedtrack_api::wire::trajectory::display_name_pattern()});
    if let Some(s) = schemas.get_mut("PlanRequest") {
        s["properties"]["preset"]["enum"] = json!(sky);
    }
    if let Some(s) = schemas.get_mut("SourceJson") {
        s["properties"]["name"] = json!({"oneOf": [{"type": "null"}, name]});
    }
    for name in [
        "InverseRequest",
        "ForwardRequest",
        "TrajectoryRequest",
        "ModesRequest",
        "SimulateRequest",
    ] {
        if let Some(s) = schemas.get_mut(name) {
            s["oneOf"] = exactly_one(
                "preset",
                json!({"type": "string", "enum": all}),
                "system",
                json!({"$ref": "#/components/schemas/SystemJson"}),
            );
        }
    }
    dynamic_requests(schemas, &presets);
    // A stored schedule keeps its report without samples, has at most MAX_OBSERVATIONS, each
    // longer than 0 s; its name is shown to operators.
    if let Some(s) = schemas.get_mut("ScheduleRequest") {
        s["properties"]["plan"] = json!({"allOf": [
            {"$ref": "#/components/schemas/PlanRequest"},
            {"properties": {
                "include_samples": {"type": "boolean", "enum": [false]},
                "observations": {"maxItems": feedtrack_api::ops::MAX_OBSERVATIONS,
                    "items": {"properties": {"duration_s": {"exclusiveMinimum": 0.0}}}}
            }}
        ]});
        let n = &mut s["properties"]["name"];
        n["pattern"] = name["pattern"].clone();
        n["description"] = json!(
            "Name for display: 1–200 characters, not blank, no control or \
            invisible formatting characters (stored without surrounding white space)."
        );
    }
    if let Some(s) = schemas.get_mut("TelemetryRequest") {
        s["properties"]["unstretched_lengths_m"]["items"] = json!({"type": "number",
            "exclusiveMinimum": 0.0, "maximum": feedtrack_api::ops::MAX_LENGTH_M});
        s["properties"]["tensions_n"]["items"] = json!({"type": "number",
            "minimum": 0.0, "maximum": feedtrack_api::ops::MAX_TENSION_N});
    }
    if let Some(s) = schemas.get_mut("CableSpecJson") {
        // [min, max] with 0 ≤ min < max (the order of the two is beyond JSON Schema).
        s["properties"]["tension_limits_n"]["items"] = json!({"type": "number", "minimum": 0.0});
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
    if let Some(s) = schemas.get_mut("ForwardRequest") {
        s["properties"]["unstretched_lengths_m"]["items"]["exclusiveMinimum"] = json!(0.0);
        // Every equilibrium is searched from starts around the home pose: no initial_pose.
        s["not"] = json!({"required": ["equilibria", "initial_pose"], "properties": {
            "equilibria": {"const": "all"},
            "initial_pose": {"$ref": "#/components/schemas/PoseJson"}}});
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
    // A trajectory sample's body is untagged: a full solution holds every field of a compact
    // one (answers do not deny other fields), so the forms are any of, not exactly one of.
    if let Some(s) = schemas.get_mut("SampleBody").and_then(Value::as_object_mut)
        && let Some(forms) = s.remove("oneOf")
    {
        s.insert("anyOf".into(), forms);
    }
    // A live socket's measurement is a TelemetryRequest.
    if let Some(variants) = schemas
        .get_mut("ControlJson")
        .and_then(|s| s.get_mut("oneOf"))
        .and_then(Value::as_array_mut)
    {
        for v in variants {
            if let Some(p) = v.get_mut("properties").and_then(Value::as_object_mut)
                && p.contains_key("unstretched_lengths_m")
            {
                p["unstretched_lengths_m"]["items"] = json!({"type": "number",
                    "exclusiveMinimum": 0.0, "maximum": feedtrack_api::ops::MAX_LENGTH_M});
                p["tensions_n"]["items"] = json!({"type": "number",
                    "minimum": 0.0, "maximum": feedtrack_api::ops::MAX_TENSION_N});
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
