//! The HTTP contract in-process (the router driven with `oneshot`, no socket): every answer
//! under `/api` is JSON, errors included, with the status of its code and the field to blame.

mod common;

use axum::Router;
use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use feedtrack::serve::{AppState, config, router};
use serde_json::{Value, json};
use tower::ServiceExt;

fn app() -> Router {
    let cfg = config::load(
        None,
        None,
        Some(std::env::temp_dir().join("feedtrack-no-static")),
        Some(":memory:".into()),
    )
    .unwrap();
    router(AppState::new(cfg).unwrap())
}

async fn call(req: Request<Body>) -> (StatusCode, Option<String>, Value) {
    let r = app().oneshot(req).await.unwrap();
    let status = r.status();
    let ct = r
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let bytes = axum::body::to_bytes(r.into_body(), 1 << 24).await.unwrap();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| panic!("{status}: not JSON: {}", String::from_utf8_lossy(&bytes)));
    (status, ct, v)
}

fn get(uri: &str) -> Request<Body> {
    Request::get(uri).body(Body::empty()).unwrap()
}

fn post(uri: &str, body: impl Into<Body>) -> Request<Body> {
    Request::post(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.into())
        .unwrap()
}

fn assert_error(got: (StatusCode, Option<String>, Value), status: u16, code: &str) -> Value {
    let (s, ct, v) = got;
    assert_eq!(s.as_u16(), status, "{v}");
    assert_eq!(ct.as_deref(), Some("application/json"), "{v}");
    assert_eq!(v["error"]["code"], code, "{v}");
    assert!(
        v["error"]["message"]
            .as_str()
            .is_some_and(|m| !m.is_empty())
    );
    v
}

#[tokio::test]
async fn unknown_api_paths_and_methods_are_json() {
    assert_error(call(get("/api/v1/nope")).await, 404, "not_found");
    assert_error(call(get("/api/v2/presets")).await, 404, "not_found");
    assert_error(call(get("/api")).await, 404, "not_found");
    assert_error(call(get("/api/v1/cable")).await, 405, "method_not_allowed");
    assert_error(
        call(post("/api/v1/presets", "{}")).await,
        405,
        "method_not_allowed",
    );
    // A missing static file (no viewer built here) is JSON too.
    assert_error(call(get("/nope.js")).await, 404, "not_found");
}

#[tokio::test]
async fn transport_limits_are_json() {
    let big = format!("{{\"pad\":\"{}\"}}", "x".repeat(1 << 21));
    assert_error(
        call(post("/api/v1/inverse", big)).await,
        413,
        "payload_too_large",
    );
    let long = format!("/api/v1/presets/{}", "a".repeat(10_000));
    assert_error(call(get(&long)).await, 414, "uri_too_long");
    let mut req = get("/api/v1/health");
    for i in 0..40 {
        req.headers_mut().insert(
            format!("x-pad-{i}").parse::<header::HeaderName>().unwrap(),
            "y".repeat(1000).parse().unwrap(),
        );
    }
    assert_error(call(req).await, 431, "headers_too_large");
    // The live stream without a WebSocket upgrade.
    assert_error(call(get("/api/v1/live")).await, 426, "upgrade_required");
}

#[tokio::test]
async fn request_errors_name_the_field() {
    assert_error(
        call(post("/api/v1/inverse", "{not json")).await,
        400,
        "malformed_json",
    );
    assert_error(
        call(post(
            "/api/v1/cable",
            r#"{"span_m":300,"rise_m":100,"weight_n_per_m":88,"horizontal_tension_n":1e5} x"#,
        ))
        .await,
        400,
        "malformed_json",
    );
    let v = assert_error(
        call(post(
            "/api/v1/inverse",
            json!({"preset": "fast-like", "pose": {"position_m": [0, "x", 0]}}).to_string(),
        ))
        .await,
        422,
        "invalid_request",
    );
    assert_eq!(v["error"]["field"], "pose.position_m[1]");
    assert_error(
        call(post(
            "/api/v1/inverse",
            json!({"preset": "nope", "pose": {"position_m": [0, 0, 0]}}).to_string(),
        ))
        .await,
        404,
        "not_found",
    );
    // A plan's bad date is named where it is in the request.
    let v = assert_error(
        call(post(
            "/api/v1/plan",
            json!({"preset": "fast-like", "observations": [
                {"source": {"ra_deg": 1, "dec_deg": 1}, "start_utc": "soon", "duration_s": 60}]})
            .to_string(),
        ))
        .await,
        422,
        "invalid_input",
    );
    assert_eq!(v["error"]["field"], "observations[0].start_utc");
    // The workspace steps are query parameters.
    let v = assert_error(
        call(get(
            "/api/v1/presets/fast-like/workspace?azimuth_step_deg=0.1",
        ))
        .await,
        422,
        "invalid_input",
    );
    assert_eq!(v["error"]["field"], "azimuth_step_deg");
    assert_error(
        call(get(
            "/api/v1/presets/fast-like/workspace?azimuth_step_deg=x",
        ))
        .await,
        422,
        "invalid_request",
    );
}

/// A missing field is `invalid_request` naming where it is missing, nested or not (serde
/// names it only in its message; the path stopped at the object it is missing from).
#[tokio::test]
async fn a_missing_field_is_named_by_its_path() {
    let missing = |uri: &'static str, body: Value| async move {
        let v = assert_error(
            call(post(uri, body.to_string())).await,
            422,
            "invalid_request",
        );
        v["error"]["field"].clone()
    };
    assert_eq!(
        missing("/api/v1/inverse", json!({"preset": "fast-like"})).await,
        "pose"
    );
    let cable = json!({"anchor_m": [0, 0, 10], "weight_n_per_m": 1});
    let system = json!({"body": {"mass_kg": 1},
        "cables": [cable, cable, {"weight_n_per_m": 1}]});
    assert_eq!(
        missing(
            "/api/v1/inverse",
            json!({"system": system, "pose": {"position_m": [0, 0, 0]}})
        )
        .await,
        "system.cables[2].anchor_m"
    );
    assert_eq!(
        missing(
            "/api/v1/trajectory",
            json!({"preset": "paper-3-cable", "trajectory": {"type": "circle",
                "radius_m": 1, "angular_velocity_rad_s": 1, "duration_s": 1}})
        )
        .await,
        "trajectory.step_s"
    );
    assert_eq!(
        missing(
            "/api/v1/schedules",
            json!({"name": "n", "plan": {"preset": "fast-like", "observations": [
                {"source": {"ra_deg": 1, "dec_deg": 1}, "duration_s": 60}]}})
        )
        .await,
        "plan.observations[0].start_utc"
    );
    assert_eq!(
        missing("/api/v1/telemetry", json!({"utc": "2026-12-12T22:00:00Z"})).await,
        "unstretched_lengths_m"
    );
}

#[tokio::test]
async fn answers_use_one_name_per_quantity() {
    let (_, _, preset) = call(get("/api/v1/presets/fast-like")).await;
    let (s, _, v) = call(post(
        "/api/v1/inverse",
        json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161.67]}}).to_string(),
    ))
    .await;
    assert_eq!(s, 200, "{v}");
    for (k, c) in v["cables"].as_array().unwrap().iter().enumerate() {
        assert_eq!(c["cable"], k + 1);
        let w = preset["system"]["cables"][k]["weight_n_per_m"]
            .as_f64()
            .unwrap();
        let (vb, va, l0) = (
            c["vertical_force_body_n"].as_f64().unwrap(),
            c["vertical_force_anchor_n"].as_f64().unwrap(),
            c["unstretched_length_m"].as_f64().unwrap(),
        );
        // V_anchor − V_body = w·L0.
        assert!((va - vb - w * l0).abs() < 1e-6 * va.abs(), "{c}");
        assert!(
            c.get("anchor").is_none(),
            "the old nested anchor object is gone: {c}"
        );
        assert_eq!(
            c["anchor_m"], preset["system"]["cables"][k]["anchor_m"],
            "the anchor is where the system puts it"
        );
        assert!(c["anchor_azimuth_deg"].is_number());
    }
}

/// A deactivation whose client hangs up after the store committed it (its future dropped,
/// as hyper drops a handler when the connection closes) still reaches the engine: the store
/// and the followed schedule never disagree. (From an attacker's probe: 4 of 60 such cuts
/// left the engine following a schedule the store said was inactive, or had deleted.)
#[tokio::test]
async fn a_change_cut_after_its_store_commit_still_reaches_the_engine() {
    let file = std::env::temp_dir().join(format!("feedtrack-cut-{}.toml", std::process::id()));
    std::fs::write(&file, "[live]\nchange_every_s = 0.001\n").unwrap();
    let cfg = config::load(
        Some(&file),
        None,
        Some(std::env::temp_dir().join("feedtrack-no-static")),
        Some(":memory:".into()),
    )
    .unwrap();
    let state = AppState::new(cfg).unwrap();
    let r = router(state.clone());
    let now = state.live.engine.clock.utc();
    let src = common::zenith_source(now);
    let body = json!({"name": "cut", "plan": {"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg},
         "start_utc": now.plus_seconds(-60.0).to_iso(), "duration_s": 900}]}});
    for (method, path) in [("POST", "deactivate"), ("DELETE", "")] {
        let created = r
            .clone()
            .oneshot(post("/api/v1/schedules", body.to_string()))
            .await
            .unwrap();
        assert_eq!(created.status(), StatusCode::CREATED);
        let v: Value = serde_json::from_slice(
            &axum::body::to_bytes(created.into_body(), 1 << 24)
                .await
                .unwrap(),
        )
        .unwrap();
        let id = v["id"].as_i64().unwrap();
        let on = r
            .clone()
            .oneshot(post(&format!("/api/v1/schedules/{id}/activate"), ""))
            .await
            .unwrap();
        assert_eq!(on.status(), StatusCode::OK);
        assert_eq!(state.live.engine.following(), Some(id));
        let uri = if path.is_empty() {
            format!("/api/v1/schedules/{id}")
        } else {
            format!("/api/v1/schedules/{id}/{path}")
        };
        let req = Request::builder()
            .method(method)
            .uri(uri)
            .body(Body::empty())
            .unwrap();
        let mut change = Box::pin(r.clone().oneshot(req));
        // Polled until the store has committed it (a store read queued after it returns
        // only then), and dropped there, before it could tell the engine.
        loop {
            // Exactly one poll.
            let done = std::future::poll_fn(|cx| {
                std::task::Poll::Ready(change.as_mut().poll(cx).is_ready())
            })
            .await;
            assert!(
                !done,
                "a change needs the store's thread: never done in one poll"
            );
            let row = state.store.schedule(id).await.unwrap();
            if row.is_none_or(|r| !r.active) {
                break;
            }
        }
        drop(change);
        let mut followed = state.live.engine.following();
        for _ in 0..200 {
            if followed.is_none() {
                break;
            }
            tokio::time::sleep(std::time::Duration::from_millis(5)).await;
            followed = state.live.engine.following();
        }
        assert_eq!(
            followed, None,
            "{method} {path}: the engine still follows {id}"
        );
    }
}

/// The document says who needs the token, what each operation can refuse with and what it is
/// called: the bearer scheme on the operations that take the token (as an alternative to none:
/// it is needed only when the server requires one), every error with the shared error body, and
/// operationIds that are verbs on resources.
#[test]
fn the_document_states_the_token_the_errors_and_the_operation_ids() {
    let doc: Value = serde_json::from_str(&feedtrack::serve::openapi::document()).unwrap();
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["type"],
        "http"
    );
    assert_eq!(
        doc["components"]["securitySchemes"]["bearer"]["scheme"],
        "bearer"
    );
    let changes = [
        "createSchedule",
        "deleteSchedule",
        "activateSchedule",
        "deactivateSchedule",
        "recordTelemetry",
    ];
    let verbs = [
        "get",
        "list",
        "create",
        "delete",
        "activate",
        "deactivate",
        "solve",
        "record",
        "export",
    ];
    let mut ids = std::collections::BTreeSet::new();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            let id = op["operationId"].as_str().unwrap();
            assert!(ids.insert(id.to_string()), "{id} twice");
            assert!(
                verbs.iter().any(|v| id
                    .strip_prefix(v)
                    .is_some_and(|rest| rest.starts_with(|c: char| c.is_ascii_uppercase()))),
                "{method} {path}: {id} is not a verb on a resource"
            );
            let responses = op["responses"].as_object().unwrap();
            for (status, r) in responses {
                if status.as_str() < "400" {
                    continue;
                }
                let body = match r.get("$ref").and_then(Value::as_str) {
                    Some(name) => &doc["components"]["responses"][name.rsplit('/').next().unwrap()],
                    None => r,
                };
                assert_eq!(
                    body["content"]["application/json"]["schema"]["$ref"],
                    "#/components/schemas/ErrorBody",
                    "{method} {path} {status}"
                );
            }
            for status in ["413", "414", "422", "431", "500"] {
                assert!(
                    responses.contains_key(status),
                    "{method} {path}: no {status}"
                );
            }
            let host_checked = path.starts_with("/api/v1/schedules") || path == "/api/v1/telemetry";
            assert_eq!(
                responses.contains_key("421"),
                host_checked,
                "{method} {path}: 421"
            );
            if changes.contains(&id) {
                assert_eq!(op["security"], json!([{"bearer": []}, {}]), "{id}");
                for status in ["401", "403", "503", "507"] {
                    assert!(responses.contains_key(status), "{id}: no {status}");
                }
            } else {
                assert!(op.get("security").is_none(), "{id} needs no token");
                assert!(!responses.contains_key("401"), "{id} gives no 401");
            }
        }
    }
    assert_eq!(ids.len(), 20);
    for id in [
        "createSchedule",
        "listSchedules",
        "getSchedule",
        "deleteSchedule",
        "solveInverse",
        "solveSimulation",
    ] {
        assert!(ids.contains(id), "{id}");
    }
    let activate = &doc["paths"]["/api/v1/schedules/{id}/activate"]["post"]["responses"];
    assert!(activate.get("429").is_some());
}

/// Constraints the code enforces are in the schemas: UTC instants as RFC 3339 date-times in
/// the form the parser takes, a stored observation longer than 0 s, names as the operator's
/// screen needs them, preset names.
#[test]
fn the_document_states_dates_durations_names_and_presets() {
    let doc: Value = serde_json::from_str(&feedtrack::serve::openapi::document()).unwrap();
    let s = &doc["components"]["schemas"];
    for date in [
        &s["ObservationJson"]["properties"]["start_utc"],
        &s["TelemetryRequest"]["properties"]["utc"],
    ] {
        assert_eq!(date["format"], "date-time", "{date}");
        assert_eq!(date["pattern"], feedtrack::serve::openapi::UTC_PATTERN);
    }
    let track = s["TrajectoryJson"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["properties"]["type"]["enum"][0] == "track")
        .unwrap();
    assert_eq!(track["properties"]["start_utc"]["format"], "date-time");
    let plan = &s["ScheduleRequest"]["properties"]["plan"]["allOf"][1]["properties"];
    assert_eq!(
        plan["observations"]["items"]["properties"]["duration_s"]["exclusiveMinimum"],
        0.0
    );
    assert_eq!(plan["observations"]["maxItems"], 250);
    assert!(s["ScheduleRequest"]["properties"]["name"]["pattern"].is_string());
    assert_eq!(
        s["PlanRequest"]["properties"]["preset"]["enum"],
        json!(["fast-like"])
    );
    // A simulation's bounds: every preset, the inelastic ones with the quasi-static model
    // only, the time, the segments, the series.
    let sim = &s["SimulateRequest"];
    assert_eq!(
        sim["oneOf"][0]["properties"]["preset"]["enum"],
        json!(["paper-3-cable", "fast-like"])
    );
    assert!(
        sim["allOf"]
            .to_string()
            .contains(r#"{"preset":{"enum":["paper-3-cable"]},"cable_model":{"const":"dynamic"}}"#),
        "{}",
        sim["allOf"]
    );
    assert_eq!(s["CableModel"]["enum"], json!(["dynamic", "quasi_static"]));
    assert_eq!(sim["properties"]["duration_s"]["maximum"], 3600.0);
    assert_eq!(sim["properties"]["duration_s"]["exclusiveMinimum"], 0.0);
    assert_eq!(
        (
            &s["SegmentsJson"]["oneOf"][0]["minimum"],
            &s["SegmentsJson"]["oneOf"][0]["maximum"]
        ),
        (&json!(4), &json!(200))
    );
    assert_eq!(
        s["ConvergedSegmentsJson"]["properties"]["max_frequency_hz"]["maximum"],
        5.0
    );
    assert_eq!(s["StepJson"]["properties"]["max_step_s"]["maximum"], 1.0);
    assert_eq!(
        s["LoadsJson"]["properties"]["force_n"]["items"]["maxItems"],
        3
    );
    assert!(s["WinchesJson"]["properties"]["unstretched_lengths_m"]["items"]["items"]
        ["exclusiveMinimum"]
        .is_number());
    assert_eq!(s["ModesRequest"]["properties"]["count"]["maximum"], 48);
    assert_eq!(s["ModesRequest"]["allOf"].as_array().unwrap().len(), 4);
    let from = &doc["paths"]["/api/v1/telemetry"]["get"]["parameters"][0];
    assert_eq!(
        (&from["name"], &from["schema"]["format"]),
        (&json!("from"), &json!("date-time"))
    );
}

/// An export cursor is the form the server writes (and the document's pattern states), not
/// whatever parses as a float (`1e5`, `+1`, `.5`).
#[tokio::test]
async fn an_export_cursor_is_the_form_the_server_writes() {
    for bad in ["1e5:3", "+1:3", ".5:3", "1.:3", "inf:3"] {
        let v = assert_error(
            call(get(&format!("/api/v1/telemetry?after={bad}"))).await,
            422,
            "invalid_input",
        );
        assert_eq!(v["error"]["field"], "after", "{bad}");
    }
    let r = app()
        .oneshot(get("/api/v1/telemetry?after=-1.25:7"))
        .await
        .unwrap();
    assert_eq!(r.status(), StatusCode::OK);
}
