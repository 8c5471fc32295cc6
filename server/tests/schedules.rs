//! Stored schedules, the live run's `now` mode and telemetry, against the real server: submit →
//! activate → frames at the wall clock; SIGKILL → restart on the same data directory; a
//! measurement of a known pose; the token rules; and the attacks tried on the new surface.

mod common;

use std::time::Duration;

use common::{Server, connect, next_json, next_of, send};
use feedtrack_solver::astro::Utc;
use serde_json::{Value, json};

/// A plan of two observations of a source near the zenith: "First" from a minute ago for
/// three minutes, "Second" from five minutes on.
fn plan_now() -> Value {
    let now = Utc::from_unix_ms(common::now_ms());
    let src = common::zenith_source(now);
    let obs = |label: &str, from_s: f64, dur: f64| {
        json!({"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg, "name": label},
               "start_utc": now.plus_seconds(from_s).to_iso(), "duration_s": dur})
    };
    json!({"preset": "fast-like", "step_s": 10,
           "observations": [obs("First", -60.0, 180.0), obs("Second", 300.0, 300.0)]})
}

async fn post(url: &str, body: &Value, token: Option<&str>) -> (u16, Value) {
    let mut r = reqwest::Client::new().post(url).json(body);
    if let Some(t) = token {
        r = r.bearer_auth(t);
    }
    let resp = r.send().await.unwrap();
    let status = resp.status().as_u16();
    (status, resp.json().await.unwrap_or(Value::Null))
}

async fn get(url: &str) -> (u16, String) {
    let resp = reqwest::get(url).await.unwrap();
    (resp.status().as_u16(), resp.text().await.unwrap())
}

fn temp_dir(tag: &str) -> String {
    let d = std::env::temp_dir().join(format!("feedtrack-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d.to_string_lossy().into_owned()
}

#[tokio::test]
async fn a_schedule_runs_at_the_wall_clock_and_survives_sigkill() {
    let dir = temp_dir("sigkill");
    // Changes of the live run 1 ms apart at the least (the limit itself is tested in the
    // engine's unit tests and tests/activation.rs): no waiting for it here.
    let cfg = format!("{dir}.toml");
    std::fs::write(&cfg, "[live]\nchange_every_s = 0.001\n").unwrap();
    let mut s = Server::start(&["--data-dir", &dir, "--config", &cfg], &[]);
    let (st, created) = post(
        &s.url("/api/v1/schedules"),
        &json!({"name": "tonight", "plan": plan_now()}),
        None,
    )
    .await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    assert_eq!(created["active"], false);
    assert_eq!(created["report"]["items"].as_array().unwrap().len(), 3);
    // Before activation the live run replays.
    let mut ws = connect(&s.ws_url("")).await;
    assert_eq!(next_of(&mut ws, "scenario").await["mode"], "replay");
    assert_eq!(next_of(&mut ws, "frame").await["mode"], "replay");
    let (st, act) = post(
        &s.url(&format!("/api/v1/schedules/{id}/activate")),
        &json!({}),
        None,
    )
    .await;
    assert_eq!(st, 200, "{act}");
    assert_eq!(act["active"], true);
    assert_eq!(act["following"], true);
    // The scenario message carries the timeline; frames follow the wall clock.
    let sc = loop {
        let m = next_json(&mut ws).await;
        if m["type"] == "scenario" && m["mode"] == "now" {
            break m;
        }
    };
    let items = sc["schedule"]["items"].as_array().unwrap();
    assert_eq!(items.len(), 3);
    assert_eq!(
        items
            .iter()
            .map(|i| i["kind"].as_str().unwrap())
            .collect::<Vec<_>>(),
        ["track", "slew", "track"]
    );
    // A track carries its source (a viewer checks its window and draws its pass), a slew none.
    assert!(items[0]["source"]["ra_deg"].is_f64(), "{}", items[0]);
    assert!(items[0]["source"]["dec_deg"].is_f64(), "{}", items[0]);
    assert!(items[1].get("source").is_none(), "{}", items[1]);
    let f = next_of(&mut ws, "frame").await;
    assert_eq!(f["mode"], "now", "{f}");
    let utc = Utc::parse(f["utc"].as_str().unwrap(), "utc").unwrap();
    let lag = (Utc::from_unix_ms(common::now_ms()).seconds_since(&utc)).abs();
    assert!(lag < 1.0, "frame utc {lag} s from the wall clock");
    assert_eq!(f["schedule"]["id"], id);
    assert_eq!(f["schedule"]["item_kind"], "track");
    assert_eq!(f["schedule"]["item_index"], 0);
    assert_eq!(f["schedule"]["source_name"], "First");
    assert_eq!(f["schedule"]["next_item_utc"], items[1]["start_utc"]);
    assert_eq!(f["status"], "ok", "{f}");
    // Replay controls do not apply in now mode; `replay` leaves it and `now` returns.
    let e = send(&mut ws, json!({"op": "pause"})).await;
    assert_eq!(e["type"], "error");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("now mode"),
        "{e}"
    );
    let a = change(&mut ws, json!({"op": "replay"})).await;
    assert_eq!(a["clock"]["mode"], "replay", "{a}");
    // Still the active schedule, but not followed while replaying: the list says both.
    let (_, one) = get(&s.url(&format!("/api/v1/schedules/{id}"))).await;
    let one: Value = serde_json::from_str(&one).unwrap();
    assert_eq!(
        (&one["active"], &one["following"]),
        (&json!(true), &json!(false))
    );
    let a = change(&mut ws, json!({"op": "now"})).await;
    assert_eq!(a["clock"]["mode"], "now", "{a}");
    // Telemetry of the commanded lengths: acknowledged, then shown in frames.
    let f = loop {
        let f = next_of(&mut ws, "frame").await;
        if f["mode"] == "now" {
            break f;
        }
    };
    let lengths: Vec<f64> = f["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect();
    for _ in 0..25 {
        let (st, m) = post(
            &s.url("/api/v1/telemetry"),
            &json!({"utc": f["utc"], "unstretched_lengths_m": lengths}),
            None,
        )
        .await;
        assert_eq!(st, 200, "{m}");
        // The frame's utc is rounded to the millisecond; the cabin moves ~12 mm/s.
        assert!(m["deviation_mm"].as_f64().unwrap() < 0.05, "{m}");
        // The commanded equilibrium, measured: its verdicts come with it.
        assert_eq!(
            (&m["feasible"], &m["violations"]),
            (&json!(true), &json!([])),
            "{m}"
        );
        assert_eq!(m["stability"]["stable"], true, "{m}");
    }
    let f = loop {
        let f = next_of(&mut ws, "frame").await;
        if f.get("measured").is_some() {
            break f;
        }
    };
    assert!(f["measured"]["age_s"].as_f64().unwrap() >= 0.0, "{f}");
    // SIGKILL, restart on the same directory: everything acknowledged is there.
    drop(ws);
    s.child.kill().unwrap();
    let _ = s.child.wait();
    let s = Server::start(&["--data-dir", &dir], &[]);
    let (st, list) = get(&s.url("/api/v1/schedules")).await;
    assert_eq!(st, 200);
    let list: Value = serde_json::from_str(&list).unwrap();
    assert_eq!(list["schedules"][0]["id"], id, "{list}");
    assert_eq!(list["schedules"][0]["active"], true, "{list}");
    let mut ws = connect(&s.ws_url("")).await;
    let f = next_of(&mut ws, "frame").await;
    assert_eq!(f["mode"], "now", "the active schedule runs again: {f}");
    assert_eq!(f["schedule"]["source_name"], "First");
    let (st, nd) = get(&s.url("/api/v1/telemetry")).await;
    assert_eq!(st, 200);
    assert_eq!(
        nd.lines().count(),
        25,
        "every acknowledged measurement is stored"
    );
    let rec: Value = serde_json::from_str(nd.lines().next().unwrap()).unwrap();
    assert_eq!(rec["measurement"]["utc"], f_utc_of(&rec));
    let (st, csv) = get(&s.url("/api/v1/telemetry?format=csv")).await;
    assert_eq!(st, 200);
    assert_eq!(csv.lines().count(), 26);
    assert!(csv.starts_with("utc,position_x_m,"), "{csv}");
    // A cable 200 m too long: the measured equilibrium is answered with what it breaks (the
    // long cable sags into the dish, its tension below the minimum), never silently.
    let mut long = lengths.clone();
    long[1] += 200.0;
    let (st, m) = post(
        &s.url("/api/v1/telemetry"),
        &json!({"utc": f["utc"], "unstretched_lengths_m": long}),
        None,
    )
    .await;
    assert_eq!(st, 200, "{m}");
    assert_eq!(m["feasible"], false, "{m}");
    let kinds: Vec<&str> = m["violations"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["kind"].as_str().unwrap())
        .collect();
    assert!(kinds.contains(&"min_tension"), "{m}");
    // Deleting the active schedule returns the live run to replay.
    let resp = reqwest::Client::new()
        .delete(s.url(&format!("/api/v1/schedules/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status().as_u16(), 200);
    let f = loop {
        let f = next_of(&mut ws, "frame").await;
        if f["mode"] == "replay" {
            break f;
        }
    };
    assert!(f.get("schedule").is_none());
    let (st, _) = get(&s.url(&format!("/api/v1/schedules/{id}"))).await;
    assert_eq!(st, 404);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Sends a change of the live run, again while the server's (1 ms) change limit refuses it.
async fn change(ws: &mut common::Ws, v: Value) -> Value {
    for _ in 0..15 {
        let r = send(ws, v.clone()).await;
        let limited = r["error"]["code"] == "rate_limited"
            && r["error"]["message"]
                .as_str()
                .is_some_and(|m| m.contains("changed less than"));
        if !limited {
            return r;
        }
    }
    panic!("the change limit never let {v} through")
}

fn f_utc_of(rec: &Value) -> Value {
    rec["measured"]["utc"].clone()
}

#[tokio::test]
async fn telemetry_of_a_known_pose_gives_that_pose_back() {
    let s = Server::start(&[], &[]);
    let pose = json!({"position_m": [-27.6, 47.9, -151.9],
                      "orientation": {"axis": [0.866, 0.5, 0], "angle_deg": 14}});
    let (st, inv) = post(
        &s.url("/api/v1/inverse"),
        &json!({"preset": "fast-like", "pose": pose}),
        None,
    )
    .await;
    assert_eq!(st, 200, "{inv}");
    let lengths: Vec<f64> = inv["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect();
    let tensions: Vec<f64> = inv["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["tension_anchor_n"].as_f64().unwrap() + 100.0)
        .collect();
    let utc = Utc::from_unix_ms(common::now_ms()).to_iso();
    let (st, m) = post(
        &s.url("/api/v1/telemetry"),
        &json!({"utc": utc, "unstretched_lengths_m": lengths, "tensions_n": tensions}),
        None,
    )
    .await;
    assert_eq!(st, 200, "{m}");
    for (k, want) in [-27.6, 47.9, -151.9].iter().enumerate() {
        let got = m["position_m"][k].as_f64().unwrap();
        assert!((got - want).abs() < 1e-6, "position[{k}] {got} vs {want}");
    }
    let q = inv["pose"]["orientation"]["quaternion_wxyz"]
        .as_array()
        .unwrap();
    for k in 0..4 {
        let (a, b) = (
            m["quaternion_wxyz"][k].as_f64().unwrap(),
            q[k].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-8, "quaternion[{k}] {a} vs {b}");
    }
    // Load cells 100 N above the computed anchor tension.
    for r in m["tension_residual_n"].as_array().unwrap() {
        assert!((r.as_f64().unwrap() - 100.0).abs() < 1e-3, "{m}");
    }
    // Paging through measurements that share an instant skips and repeats nothing.
    for _ in 0..5 {
        let (st, _) = post(
            &s.url("/api/v1/telemetry"),
            &json!({"utc": utc, "unstretched_lengths_m": lengths}),
            None,
        )
        .await;
        assert_eq!(st, 200);
    }
    let mut seen = 0;
    let mut after: Option<String> = None;
    for _ in 0..10 {
        let q = after
            .as_ref()
            .map_or(String::new(), |a| format!("&after={a}"));
        let resp = reqwest::get(s.url(&format!("/api/v1/telemetry?limit=2{q}")))
            .await
            .unwrap();
        assert_eq!(resp.status().as_u16(), 200);
        after = resp
            .headers()
            .get("x-feedtrack-next-after")
            .map(|v| v.to_str().unwrap().to_string());
        seen += resp.text().await.unwrap().lines().count();
        if after.is_none() {
            break;
        }
    }
    assert_eq!(seen, 6, "every stored measurement, once");
    // Its age: the instant was rounded to the millisecond.
    assert!(m["age_s"].as_f64().unwrap() > -0.001, "{m}");
}

#[tokio::test]
async fn changes_need_the_token_and_bad_input_is_refused_by_field() {
    let s = Server::start(&[], &[("FEEDTRACK_TOKEN", "s3cret")]);
    let body = json!({"name": "x", "plan": plan_now()});
    let url = s.url("/api/v1/schedules");
    assert_eq!(post(&url, &body, None).await.0, 401);
    assert_eq!(post(&url, &body, Some("wrong")).await.0, 401);
    let (st, created) = post(&url, &body, Some("s3cret")).await;
    assert_eq!(st, 201, "{created}");
    let id = created["id"].as_i64().unwrap();
    // Reading is open.
    assert_eq!(get(&url).await.0, 200);
    assert_eq!(get(&s.url(&format!("/api/v1/schedules/{id}"))).await.0, 200);
    let act = s.url(&format!("/api/v1/schedules/{id}/activate"));
    assert_eq!(post(&act, &json!({}), None).await.0, 401);
    assert_eq!(post(&act, &json!({}), Some("s3cret")).await.0, 200);
    let del = reqwest::Client::new()
        .delete(s.url(&format!("/api/v1/schedules/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(del.status().as_u16(), 401);
    let tele = s.url("/api/v1/telemetry");
    let (_, inv) = post(
        &s.url("/api/v1/inverse"),
        &json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161.67]}}),
        None,
    )
    .await;
    let lengths: Vec<f64> = inv["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect();
    let good = json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": lengths});
    assert_eq!(post(&tele, &good, None).await.0, 401);
    // The socket's telemetry op needs the token too (in the message or on the URL).
    let mut ws = connect(&s.ws_url("")).await;
    let mut m = good.clone();
    m["op"] = json!("telemetry");
    let r = send_any(&mut ws, m.clone()).await;
    assert_eq!(r["error"]["code"], "unauthorized", "{r}");
    m["token"] = json!("s3cret");
    let r = send_any(&mut ws, m).await;
    assert_eq!(r["type"], "measured", "{r}");

    // A page of another site may not change anything (cross-site request forgery), with or
    // without the token; the server's own page may.
    for (origin, want) in [("http://evil.example", 403), (&*s.base, 201)] {
        let r = reqwest::Client::new()
            .post(s.url("/api/v1/schedules"))
            .header("origin", origin)
            .header("content-type", "text/plain")
            .bearer_auth("s3cret")
            .body(body.to_string())
            .send()
            .await
            .unwrap();
        assert_eq!(r.status().as_u16(), want, "{origin}");
    }
    let r = reqwest::Client::new()
        .post(s.url(&format!("/api/v1/schedules/{id}/activate")))
        .header("origin", "http://evil.example")
        .header("authorization", "bearer s3cret")
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 403);
    // Attacks, each refused with the field named.
    let cases: Vec<(Value, &str, &str)> = vec![
        (
            json!({"utc": "yesterday", "unstretched_lengths_m": vec![320.0; 6]}),
            "/api/v1/telemetry",
            "utc",
        ),
        (
            json!({"utc": "3026-01-01T00:00:00Z", "unstretched_lengths_m": vec![320.0; 6]}),
            "/api/v1/telemetry",
            "utc",
        ),
        (
            json!({"utc": Utc::from_unix_ms(common::now_ms() + 3.6e6).to_iso(), "unstretched_lengths_m": vec![320.0; 6]}),
            "/api/v1/telemetry",
            "utc",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": vec![320.0; 5]}),
            "/api/v1/telemetry",
            "unstretched_lengths_m",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": [320.0, 320.0, -1.0, 320.0, 320.0, 320.0]}),
            "/api/v1/telemetry",
            "unstretched_lengths_m[2]",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": vec![1e300; 6]}),
            "/api/v1/telemetry",
            "unstretched_lengths_m[0]",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": vec![320.0; 6], "tensions_n": vec![1.0; 3]}),
            "/api/v1/telemetry",
            "tensions_n",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": vec![320.0; 6], "tensions_n": [-1.0, 0, 0, 0, 0, 0]}),
            "/api/v1/telemetry",
            "tensions_n[0]",
        ),
        (
            json!({"utc": "2026-12-15T00:00:00Z", "unstretched_lengths_m": vec![320.0; 6], "extra": 1}),
            "/api/v1/telemetry",
            "extra",
        ),
        (
            json!({"name": "", "plan": plan_now()}),
            "/api/v1/schedules",
            "name",
        ),
        (
            json!({"name": "a\u{0007}b", "plan": plan_now()}),
            "/api/v1/schedules",
            "name",
        ),
        (
            json!({"name": "x".repeat(201), "plan": plan_now()}),
            "/api/v1/schedules",
            "name",
        ),
        (
            json!({"name": "\u{200B}\u{200B}", "plan": plan_now()}),
            "/api/v1/schedules",
            "name",
        ),
        (
            json!({"name": "a\u{202E}b", "plan": plan_now()}),
            "/api/v1/schedules",
            "name",
        ),
        (
            json!({"name": "x", "plan": with_source_name("N".repeat(201))}),
            "/api/v1/schedules",
            "plan.observations[0].source.name",
        ),
        (
            json!({"name": "x", "plan": reversed(plan_now())}),
            "/api/v1/schedules",
            "plan.observations[1].start_utc",
        ),
        (
            json!({"name": "x", "plan": many_observations(251)}),
            "/api/v1/schedules",
            "plan.observations",
        ),
        (
            json!({"name": "x", "plan": {"preset": "fast-like", "observations": [{"source": {"ra_deg": 0, "dec_deg": 0}, "start_utc": "2099-12-31T23:59:00Z", "duration_s": 3600}]}}),
            "/api/v1/schedules",
            "plan.observations[0].duration_s",
        ),
        (
            json!({"name": "x", "plan": {"preset": "fast-like", "observations": [{"source": {"ra_deg": 0, "dec_deg": 0}, "start_utc": "2026-12-31T23:59:00Z", "duration_s": 0}]}}),
            "/api/v1/schedules",
            "plan.observations[0].duration_s",
        ),
        (
            json!({"name": "x", "plan": {"preset": "fast-like", "observations": []}}),
            "/api/v1/schedules",
            "plan.observations",
        ),
        (
            json!({"name": "x", "plan": {"preset": "fast-like", "include_samples": true, "observations": plan_now()["observations"]}}),
            "/api/v1/schedules",
            "plan.include_samples",
        ),
        (
            json!({"name": "x", "plan": {"preset": "fast-like", "observations": [{"source": {"ra_deg": 0, "dec_deg": 0}, "start_utc": "nope", "duration_s": 10}]}}),
            "/api/v1/schedules",
            "plan.observations[0].start_utc",
        ),
    ];
    for (body, path, field) in cases {
        let (st, e) = post(&s.url(path), &body, Some("s3cret")).await;
        assert!(st == 422 || st == 400, "{path} {body}: {st} {e}");
        let got = e["error"]["field"].as_str().unwrap_or("");
        assert!(
            got.starts_with(field),
            "{path}: field {got:?}, want {field:?}: {e}"
        );
    }
    // Ids that are not ids, and ones that do not exist.
    for p in [
        "/api/v1/schedules/abc",
        "/api/v1/schedules/-1",
        "/api/v1/schedules/99999",
        "/api/v1/schedules/1e3",
    ] {
        assert_eq!(get(&s.url(p)).await.0, 404, "{p}");
    }
    assert_eq!(
        post(
            &s.url("/api/v1/schedules/99999/activate"),
            &json!({}),
            Some("s3cret")
        )
        .await
        .0,
        404
    );
    // Export queries are checked.
    for q in [
        "?format=xml",
        "?limit=0",
        "?limit=100001",
        "?from=nope",
        "?bogus=1",
    ] {
        let (st, body) = get(&s.url(&format!("/api/v1/telemetry{q}"))).await;
        assert!(st == 422 || st == 400, "{q}: {st} {body}");
    }
}

fn with_source_name(name: String) -> Value {
    let mut p = plan_now();
    p["observations"][0]["source"]["name"] = json!(name);
    p
}

fn reversed(mut p: Value) -> Value {
    let o = p["observations"].as_array_mut().unwrap();
    o.reverse();
    p
}

fn many_observations(n: usize) -> Value {
    let mut p = plan_now();
    let one = p["observations"][0].clone();
    p["observations"] = json!(vec![one; n]);
    p
}

/// Sends a message and returns the next reply (`ack`, `error` or `measured`).
async fn send_any(ws: &mut common::Ws, v: Value) -> Value {
    use futures_util::SinkExt;
    ws.send(tokio_tungstenite::tungstenite::Message::Text(
        v.to_string().into(),
    ))
    .await
    .unwrap();
    loop {
        let r = next_json(ws).await;
        if ["ack", "error", "measured"].contains(&r["type"].as_str().unwrap_or("")) {
            return r;
        }
    }
}

#[tokio::test]
async fn now_needs_an_active_schedule() {
    let s = Server::start(&[], &[]);
    let mut ws = connect(&s.ws_url("")).await;
    let e = send(&mut ws, json!({"op": "now"})).await;
    assert_eq!(e["type"], "error");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("no schedule is active"),
        "{e}"
    );
    tokio::time::sleep(Duration::from_millis(10)).await;
}
