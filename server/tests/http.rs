//! The REST API against the real server: every endpoint, every error class, CLI parity,
//! OpenAPI drift, graceful shutdown of a streaming request.

mod common;

use std::time::Duration;

use common::{Server, metrics};
use serde_json::{Value, json};

fn client() -> reqwest::Client {
    reqwest::Client::new()
}

async fn post(s: &Server, path: &str, body: &Value) -> (u16, Value) {
    let r = client().post(s.url(path)).json(body).send().await.unwrap();
    let status = r.status().as_u16();
    (status, r.json().await.unwrap())
}

/// The command line's answer: `feedtrack solve KIND`, or `feedtrack plan` for "plan".
fn cli(kind: &str, req: &Value) -> Value {
    let args: Vec<&str> = if kind == "plan" {
        vec!["plan"]
    } else {
        vec!["solve", kind]
    };
    let (_, out, err) = common::run(&args, &req.to_string());
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {err}"))
}

#[tokio::test]
async fn every_get_endpoint() {
    let s = Server::start(&[], &[]);
    let h: Value = client()
        .get(s.url("/api/v1/health"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(h["status"], "ok");
    assert_eq!(h["version"], env!("CARGO_PKG_VERSION"));
    let p: Value = client()
        .get(s.url("/api/v1/presets"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let names: Vec<&str> = p
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["paper-3-cable", "fast-like"]);
    let f: Value = client()
        .get(s.url("/api/v1/presets/fast-like"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(f["assumptions"].as_array().unwrap().len() >= 5);
    let r = client()
        .get(s.url("/api/v1/presets/nope"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "not_found");
    // The workspace map over the focal cap, and the source catalogue.
    let w: Value = client()
        .get(s.url("/api/v1/presets/fast-like/workspace?azimuth_step_deg=30&zenith_step_deg=10"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(w["points"].as_array().unwrap().len(), 12 * 5);
    assert_eq!(w["feasible_points"], 60);
    assert!(
        w["points"]
            .as_array()
            .unwrap()
            .iter()
            .all(|p| p["margin_n"].as_f64().unwrap() > 0.0)
    );
    let r = client()
        .get(s.url("/api/v1/presets/paper-3-cable/workspace"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let r = client()
        .get(s.url("/api/v1/presets/fast-like/workspace?zenith_step_deg=abc"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    let cat: Value = client()
        .get(s.url("/api/v1/catalogue"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(cat.as_array().unwrap().iter().any(|c| c["name"] == "Cas A"));
    // The viewer is not built in this test: / says how to build it.
    let root = client().get(s.url("/")).send().await.unwrap();
    assert_eq!(root.status(), 200);
    assert!(root.text().await.unwrap().contains("cargo xtask dist"));
    let m = metrics(&s).await;
    assert!(m.contains("feedtrack_http_requests_total{route=\"/api/v1/health\",method=\"GET\",status=\"200\"} 1"), "{m}");
    assert!(m.contains("feedtrack_live_subscribers"));
    assert!(m.contains("feedtrack_solve_duration_seconds"));
}

#[tokio::test]
async fn answers_equal_the_command_lines() {
    let s = Server::start(&[], &[]);
    let cases = [
        (
            "cable",
            json!({"span_m": 300, "rise_m": 100, "weight_n_per_m": 88, "ea_n": 1.8e8, "unstretched_length_m": 320, "curve_points": 5}),
        ),
        (
            "inverse",
            json!({"preset": "fast-like", "pose": {"position_m": [20, -10, -160], "orientation": {"axis": [1, 1, 0], "angle_deg": 5}},
                           "motion": {"velocity_m_s": [0.01, 0, 0]}}),
        ),
        (
            "forward",
            json!({"preset": "paper-3-cable", "unstretched_lengths_m": [330, 280, 305]}),
        ),
        (
            "trajectory",
            json!({"preset": "paper-3-cable", "trajectory": {"type": "circle", "radius_m": 30,
            "angular_velocity_rad_s": 0.2618, "duration_s": 24, "step_s": 1}}),
        ),
        (
            "trajectory",
            json!({"preset": "fast-like", "detail": "full", "trajectory": {"type": "waypoints", "step_s": 5,
            "waypoints": [{"t_s": 0, "position_m": [0, 0, -161.67]}, {"t_s": 60, "position_m": [5, 5, -161]}]}}),
        ),
    ];
    for (kind, req) in cases {
        let (status, http) = post(&s, &format!("/api/v1/{kind}"), &req).await;
        assert_eq!(status, 200, "{kind}: {http}");
        assert_eq!(http, cli(kind, &req), "{kind}");
    }
}

#[tokio::test]
async fn trajectory_formats_and_per_sample_status() {
    let s = Server::start(&[], &[]);
    let req = json!({"preset": "paper-3-cable", "trajectory": {"type": "samples", "samples": [
        {"t_s": 0, "position_m": [30, 0, 0]}, {"t_s": 1000, "position_m": [400, 0, 0]}, {"t_s": 2000, "position_m": [0, 30, 0]}]}});
    let (status, v) = post(&s, "/api/v1/trajectory", &req).await;
    assert_eq!(status, 200);
    let st: Vec<&str> = v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["status"].as_str().unwrap())
        .collect();
    assert_eq!(st, ["ok", "infeasible", "ok"]);
    assert_eq!(v["samples"][1]["error"]["code"], "infeasible");
    assert_eq!(v["failed_samples"], 1);

    let csv = client()
        .post(s.url("/api/v1/trajectory"))
        .header("Accept", "text/csv")
        .json(&req)
        .send()
        .await
        .unwrap();
    assert!(
        csv.headers()["content-type"]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let text = csv.text().await.unwrap();
    assert_eq!(text.lines().count(), 1 + 3 + 1 + 3);
    let nd = client()
        .post(s.url("/api/v1/trajectory"))
        .header("Accept", "application/x-ndjson")
        .json(&req)
        .send()
        .await
        .unwrap();
    assert_eq!(nd.headers()["content-type"], "application/x-ndjson");
    let text = nd.text().await.unwrap();
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert_eq!(lines[1]["status"], "infeasible");
}

#[tokio::test]
async fn every_error_class() {
    let s = Server::start(&[], &[]);
    let raw = |body: &'static str| {
        let c = client();
        let url = s.url("/api/v1/inverse");
        async move {
            let r = c.post(url).body(body).send().await.unwrap();
            (r.status().as_u16(), r.json::<Value>().await.unwrap())
        }
    };
    // Malformed JSON → 400.
    let (st, e) = raw("{\"preset\": ").await;
    assert_eq!(
        (st, e["error"]["code"].as_str()),
        (400, Some("malformed_json"))
    );
    // Wrong type → 422 naming the field.
    let (st, e) = raw(r#"{"preset": "fast-like", "pose": {"position_m": [0, 0, "deep"]}}"#).await;
    assert_eq!(st, 422);
    assert_eq!(e["error"]["field"], "pose.position_m[2]");
    // Missing field → 422 naming it.
    let (st, e) = raw(r#"{"preset": "fast-like"}"#).await;
    assert_eq!(st, 422);
    assert!(
        e["error"]["message"].as_str().unwrap().contains("pose"),
        "{e}"
    );
    // Unknown field (a typo) → 422 naming it.
    let (st, e) =
        raw(r#"{"preset": "fast-like", "pose": {"position_m": [0, 0, -160], "orientaton": {}}}"#)
            .await;
    assert_eq!(st, 422);
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("orientaton"),
        "{e}"
    );
    // Out-of-range numbers → 422 with the reason.
    let mut sys: Value = client()
        .get(s.url("/api/v1/presets/paper-3-cable"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let sys = sys["system"].take();
    // Each system breaks one rule; the error names the field where it is in the request.
    let mut neg = sys.clone();
    neg["body"]["mass_kg"] = json!(-5);
    let mut none = sys.clone();
    none["cables"] = json!([]);
    let mut ea = sys.clone();
    ea["cables"][1]["ea_n"] = json!(0);
    for (bad, field) in [
        (neg, "system.body.mass_kg"),
        (none, "system.cables"),
        (ea, "system.cables[1].ea_n"),
    ] {
        let (st, e) = post(
            &s,
            "/api/v1/inverse",
            &json!({"system": bad, "pose": {"position_m": [30, 0, 0]}}),
        )
        .await;
        assert_eq!((st, e["error"]["field"].as_str()), (422, Some(field)));
    }
    let (st, e) = post(
        &s,
        "/api/v1/forward",
        &json!({"preset": "paper-3-cable", "unstretched_lengths_m": [300, 300]}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("unstretched_lengths_m"))
    );
    let (st, _) = raw(r#"{"preset": "fast-like", "pose": {"position_m": [0, 0, 1e400]}}"#).await;
    assert!(st == 400 || st == 422, "{st}");
    // A pose needing a push → 422 naming the cables.
    let (st, e) = post(
        &s,
        "/api/v1/inverse",
        &json!({"preset": "paper-3-cable", "pose": {"position_m": [400, 0, 0]}}),
    )
    .await;
    assert_eq!((st, e["error"]["code"].as_str()), (422, Some("infeasible")));
    assert_eq!(e["error"]["cables"][0]["cable"], 1);
    // Only a configured tension limit broken → 200 with feasible: false and violations.
    let mut lim = sys.clone();
    for c in lim["cables"].as_array_mut().unwrap() {
        c["tension_limits_n"] = json!([0, 2800]);
    }
    let (st, v) = post(
        &s,
        "/api/v1/inverse",
        &json!({"system": lim, "pose": {"position_m": [30, 0, 0]}}),
    )
    .await;
    assert_eq!(st, 200);
    assert_eq!(v["feasible"], false);
    assert_eq!(v["violations"][0]["limit"], "max");
    assert!(v["violations"][0]["by_n"].as_f64().unwrap() > 0.0);
    // Unknown preset → 404.
    let (st, _) = post(
        &s,
        "/api/v1/inverse",
        &json!({"preset": "arecibo", "pose": {"position_m": [0, 0, 0]}}),
    )
    .await;
    assert_eq!(st, 404);
    // Body over the limit (1 MiB) → 413 in the shared shape.
    let big = format!(
        "{{\"preset\": \"fast-like\", \"pad\": \"{}\"}}",
        "x".repeat(1_100_000)
    );
    let r = client()
        .post(s.url("/api/v1/inverse"))
        .body(big)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 413);
    let e: Value = r.json().await.unwrap();
    assert_eq!(e["error"]["code"], "payload_too_large");
    // Too many samples → 422 saying the limit.
    let (st, e) = post(
        &s,
        "/api/v1/trajectory",
        &json!({"preset": "paper-3-cable", "trajectory": {"type": "circle",
        "radius_m": 30, "angular_velocity_rad_s": 0.26, "duration_s": 1e7, "step_s": 1}}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["code"].as_str()),
        (422, Some("too_many_samples"))
    );
    assert!(e["error"]["message"].as_str().unwrap().contains("1000000"));
    // No 5xx anywhere above.
    let m = metrics(&s).await;
    assert!(!m.contains("status=\"5"), "{m}");
}

#[tokio::test]
async fn served_openapi_is_the_committed_one() {
    let s = Server::start(&[], &[]);
    let served: Value = client()
        .get(s.url("/api/v1/openapi.json"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let committed: Value = serde_json::from_str(include_str!("../../docs/openapi.json")).unwrap();
    assert_eq!(served["openapi"], "3.1.0");
    assert!(
        served == committed,
        "docs/openapi.json is stale: regenerate with `cargo run -- openapi > docs/openapi.json`"
    );
    for p in [
        "/api/v1/health",
        "/api/v1/presets",
        "/api/v1/presets/{name}",
        "/api/v1/cable",
        "/api/v1/inverse",
        "/api/v1/forward",
        "/api/v1/modes",
        "/api/v1/trajectory",
        "/api/v1/simulate",
    ] {
        assert!(served["paths"].get(p).is_some(), "{p} missing");
    }
}

#[tokio::test]
async fn sigterm_lets_a_streaming_request_finish() {
    let mut s = Server::start(&[], &[]);
    let req = json!({"preset": "fast-like", "trajectory": {"type": "focal_arc", "azimuth_deg": 0,
        "zenith_start_deg": 0, "zenith_end_deg": 30, "duration_s": 49999, "step_s": 1}});
    let resp = client()
        .post(s.url("/api/v1/trajectory"))
        .header("Accept", "application/x-ndjson")
        .json(&req)
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    s.terminate();
    let body = resp.text().await.unwrap();
    assert_eq!(body.lines().count(), 50_000);
    let status = tokio::task::spawn_blocking(move || s.child.wait().unwrap())
        .await
        .unwrap();
    assert!(status.success(), "{status:?}");
}

#[tokio::test]
async fn sigterm_stops_long_solves_before_the_shutdown_deadline() {
    // Two year-long plans (about a minute of solving each) when SIGTERM comes: the solves
    // are told to stop at half the deadline, and the process exits within it.
    let dir = std::env::temp_dir().join(format!("feedtrack-sigterm-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("deadline.toml");
    std::fs::write(&cfg, "shutdown_deadline_s = 4\n").unwrap();
    let mut s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    let year = json!({"preset": "fast-like", "step_s": 60, "observations": [
        {"source": {"ra_deg": 83.633, "dec_deg": 22.0145},
         "start_utc": "2027-01-01T00:00:00Z", "duration_s": 31_536_000}]});
    let solves: Vec<_> = (0..2)
        .map(|_| {
            let (url, body) = (s.url("/api/v1/plan"), year.clone());
            tokio::spawn(async move { client().post(url).json(&body).send().await })
        })
        .collect();
    // Let both reach the solver (a year takes about a minute: they are still solving).
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let signalled = std::time::Instant::now();
    s.terminate();
    let status = tokio::task::spawn_blocking(move || s.child.wait().unwrap())
        .await
        .unwrap();
    let took = signalled.elapsed();
    assert!(status.success(), "{status:?}");
    assert!(
        took < Duration::from_secs(4),
        "exited {took:?} after SIGTERM"
    );
    for h in solves {
        // Answered that the server is stopping (or cut): never a whole year's plan.
        if let Ok(r) = h.await.unwrap() {
            assert_eq!(r.status(), 503);
        }
    }
}

#[tokio::test]
async fn cors_is_same_origin_unless_configured() {
    let preflight = |s: &Server| {
        let c = client();
        let url = s.url("/api/v1/inverse");
        async move {
            c.request(reqwest::Method::OPTIONS, url)
                .header("Origin", "https://ops.example.org")
                .header("Access-Control-Request-Method", "POST")
                .send()
                .await
                .unwrap()
                .headers()
                .get("access-control-allow-origin")
                .map(|v| v.to_str().unwrap().to_string())
        }
    };
    let plain = Server::start(&[], &[]);
    assert_eq!(preflight(&plain).await, None);
    let cfg = std::env::temp_dir().join(format!("feedtrack-cors-{}.toml", std::process::id()));
    std::fs::write(&cfg, "cors_origins = [\"https://ops.example.org\"]\n").unwrap();
    let open = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    assert_eq!(
        preflight(&open).await.as_deref(),
        Some("https://ops.example.org")
    );
    std::fs::remove_file(&cfg).ok();
}

#[tokio::test]
async fn plan_in_json_csv_and_ndjson() {
    let s = Server::start(&[], &[]);
    let req = json!({"preset": "fast-like", "step_s": 60, "observations": [
        {"source": {"ra_deg": 83.633, "dec_deg": 22.0145, "name": "Crab"}, "start_utc": "2026-12-12T17:00:00Z", "duration_s": 1800},
        {"source": {"ra_deg": 53.247, "dec_deg": 54.579, "name": "B0329+54"}, "start_utc": "2026-12-12T18:00:00Z", "duration_s": 1800}]});
    let (st, v) = post(&s, "/api/v1/plan", &req).await;
    assert_eq!(st, 200, "{v}");
    let kinds: Vec<&str> = v["items"]
        .as_array()
        .unwrap()
        .iter()
        .map(|i| i["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["observation", "slew", "observation"]);
    assert_eq!(v, cli("plan", &req));
    let as_text = |accept: &'static str| {
        let (url, req) = (s.url("/api/v1/plan"), req.clone());
        async move {
            client()
                .post(url)
                .header("Accept", accept)
                .json(&req)
                .send()
                .await
                .unwrap()
                .text()
                .await
                .unwrap()
        }
    };
    let csv = as_text("text/csv").await;
    assert_eq!(csv.lines().count(), 1 + 3 * 6);
    let nd = as_text("application/x-ndjson").await;
    assert_eq!(nd.lines().count(), 3);
    let (st, e) = post(
        &s,
        "/api/v1/plan",
        &json!({"preset": "fast-like", "observations": []}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("observations"))
    );
}
