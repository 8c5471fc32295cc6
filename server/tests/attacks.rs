//! The attacks that once broke the service, replayed against the real server: each asserts the
//! fixed behaviour (refused fast, with the shared JSON error; nothing else disturbed).

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::{Server, connect, metrics, next_json, next_of, send};
use futures_util::SinkExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;
use tokio_tungstenite::tungstenite::client::IntoClientRequest;

fn client() -> reqwest::Client {
    reqwest::Client::new()
}

/// POST `body`; (status, JSON answer, how long it took).
async fn post(s: &Server, path: &str, body: &Value) -> (u16, Value, Duration) {
    let t = Instant::now();
    let r = client().post(s.url(path)).json(body).send().await.unwrap();
    let st = r.status().as_u16();
    let v = r.json().await.unwrap_or(Value::Null);
    (st, v, t.elapsed())
}

fn config(lines: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!(
        "feedtrack-attack-{}-{}.toml",
        std::process::id(),
        lines.len()
    ));
    std::fs::write(&p, lines).unwrap();
    p
}

fn track_from(start_utc: &str) -> Value {
    json!({"type": "track", "source": {"ra_deg": 83.633, "dec_deg": 22.0145},
           "start_utc": start_utc, "duration_s": 600, "step_s": 10})
}

#[tokio::test]
async fn a_bad_scenario_does_not_stop_the_live_stream() {
    let s = Server::start(&[], &[]);
    let mut watcher = connect(&s.ws_url("")).await;
    let mut attacker = connect(&s.ws_url("")).await;
    next_of(&mut watcher, "frame").await;
    for date in ["1800-01-01T00:00:00Z", "2150-06-01T00:00:00Z"] {
        let e = send(
            &mut attacker,
            json!({"op": "scenario", "preset": "fast-like", "trajectory": track_from(date)}),
        )
        .await;
        assert_eq!(e["type"], "error", "{e}");
        assert_eq!(e["error"]["field"], "trajectory.start_utc", "{e}");
    }
    // The watcher still gets fresh frames of the running scenario.
    let a = next_of(&mut watcher, "frame").await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    let b = next_of(&mut watcher, "frame").await;
    assert!(b["seq"].as_u64() > a["seq"].as_u64());
    assert_eq!(a["scenario_id"], b["scenario_id"]);
    // The same dates over REST: refused, naming the field.
    let (st, e, _) = post(
        &s,
        "/api/v1/trajectory",
        &json!({"preset": "fast-like", "trajectory": track_from("2150-06-01T00:00:00Z")}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("trajectory.start_utc"))
    );
    let (st, e, _) = post(
        &s,
        "/api/v1/plan",
        &json!({"preset": "fast-like", "observations": [{"source": {"ra_deg": 1, "dec_deg": 1},
                "start_utc": "1800-01-01T00:00:00Z", "duration_s": 60}]}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("observations[0].start_utc"))
    );
}

#[tokio::test]
async fn amplification_requests_are_refused_before_any_work() {
    let s = Server::start(&[], &[]);
    let obs = |n: usize, duration: f64| -> Vec<Value> {
        (0..n)
            .map(|k| {
                json!({"source": {"ra_deg": (6.0 * k as f64) % 360.0, "dec_deg": 30},
                            "start_utc": format!("2026-12-12T{:02}:00:00Z", k % 24),
                            "duration_s": duration})
            })
            .collect()
    };
    // One huge duration among two observations: the sample count must not wrap.
    let mut two = obs(2, 600.0);
    two[1]["duration_s"] = json!(1e20);
    let (st, e, t) = post(
        &s,
        "/api/v1/plan",
        &json!({"preset": "fast-like", "observations": two}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["code"].as_str()),
        (422, Some("too_many_samples")),
        "{e}"
    );
    assert!(t < Duration::from_millis(100), "{t:?}");
    // Slow slews kept in the answer: 20 and 60 observations.
    for n in [20, 60] {
        let (st, e, t) = post(
            &s,
            "/api/v1/plan",
            &json!({"preset": "fast-like", "observations": obs(n, 60.0), "include_samples": true,
                    "slew": {"max_speed_m_s": 1e-9}}),
        )
        .await;
        assert_eq!(
            (st, e["error"]["code"].as_str()),
            (422, Some("too_many_samples")),
            "{e}"
        );
        assert!(t < Duration::from_millis(100), "{n} observations: {t:?}");
    }
    // 15 000 cables × 1000 curve points (a 700 kB request).
    let one = json!({"anchor_m": [100, 0, 50], "weight_n_per_m": 1});
    let sys = json!({"body": {"mass_kg": 10}, "cables": vec![one; 15_000]});
    let lengths = vec![300; 15_000];
    let (st, e, t) = post(
        &s,
        "/api/v1/forward",
        &json!({"system": sys, "unstretched_lengths_m": lengths, "curve_points": 1000}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("system.cables")),
        "{e}"
    );
    assert!(t < Duration::from_millis(300), "{t:?}");
    // Within the cable limit, the curve points are bounded per request.
    let one = json!({"anchor_m": [100, 0, 50], "weight_n_per_m": 1});
    let sys = json!({"body": {"mass_kg": 10}, "cables": vec![one; 1000]});
    let (st, e, t) = post(
        &s,
        "/api/v1/forward",
        &json!({"system": sys, "unstretched_lengths_m": vec![300; 1000], "curve_points": 1000}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("curve_points")),
        "{e}"
    );
    assert!(t < Duration::from_millis(300), "{t:?}");
    let rss = common::peak_rss_mb(s.child.id());
    assert!(rss > 0.0 && rss < 300.0, "peak RSS {rss} MB");
}

#[tokio::test]
async fn never_reading_trajectory_clients_do_not_delay_others() {
    let s = Server::start(&[], &[]);
    let body = json!({"preset": "fast-like", "trajectory": {"type": "focal_arc", "azimuth_deg": 0,
        "zenith_start_deg": 0, "zenith_end_deg": 30, "duration_s": 100000, "step_s": 1}})
    .to_string();
    let mut stalled = Vec::new();
    for _ in 0..40 {
        let mut c = TcpStream::connect(&s.addr).unwrap();
        write!(
            c,
            "POST /api/v1/trajectory HTTP/1.1\r\nHost: x\r\nAccept: application/x-ndjson\r\n\
             Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        )
        .unwrap();
        stalled.push(c); // never read
    }
    // Until the streams have filled what the kernel buffers for their clients and stopped:
    // from then on a client that never reads must cost the server nothing (on a loaded
    // machine that took longer than any fixed wait; the server's own CPU time says when).
    assert!(
        common::settled(s.child.id(), Duration::from_secs(20)).await,
        "the stalled streams kept the server busy"
    );
    let req =
        json!({"preset": "fast-like", "unstretched_lengths_m": [320, 321, 322, 323, 322, 321]});
    let mut worst = Duration::ZERO;
    for _ in 0..5 {
        let (st, v, t) = post(&s, "/api/v1/forward", &req).await;
        assert_eq!(st, 200, "{v}");
        worst = worst.max(t);
    }
    assert!(worst < Duration::from_millis(100), "forward took {worst:?}");
    let (st, _, t) = post(
        &s,
        "/api/v1/inverse",
        &json!({"preset": "fast-like",
        "pose": {"position_m": [0, 0, -161.67]}}),
    )
    .await;
    assert!(st == 200 && t < Duration::from_millis(100), "{t:?}");
    drop(stalled);
}

#[tokio::test]
async fn access_rules_hold_on_loopback() {
    let s = Server::start(&[], &[("FEEDTRACK_TOKEN", "s3cret")]);
    // A configured token is required on loopback too.
    let mut ws = connect(&s.ws_url("")).await;
    let e = send(&mut ws, json!({"op": "pause"})).await;
    assert_eq!(e["error"]["code"], "unauthorized", "{e}");
    let e = send(&mut ws, json!({"op": "pause", "token": "wrong"})).await;
    assert_eq!(e["error"]["code"], "unauthorized");
    let ok = send(&mut ws, json!({"op": "pause", "token": "s3cret"})).await;
    assert_eq!(ok["type"], "ack");
    let mut ws2 = connect(&s.ws_url("?token=s3cret")).await;
    assert_eq!(send(&mut ws2, json!({"op": "resume"})).await["type"], "ack");
    // A page of another origin cannot open the socket; the same origin can.
    let mut req = s.ws_url("").into_client_request().unwrap();
    req.headers_mut()
        .insert("Origin", "http://evil.example".parse().unwrap());
    let err = tokio_tungstenite::connect_async(req).await.unwrap_err();
    assert!(err.to_string().contains("403"), "{err}");
    let mut req = s.ws_url("").into_client_request().unwrap();
    req.headers_mut()
        .insert("Origin", format!("http://{}", s.addr).parse().unwrap());
    assert!(tokio_tungstenite::connect_async(req).await.is_ok());
}

#[tokio::test]
async fn control_messages_are_checked_and_rate_limited() {
    let s = Server::start(&[], &[]);
    let mut ws = connect(&s.ws_url("")).await;
    for (msg, field) in [
        (json!({"op": "subscribe", "rate_hz": 1e-300}), "rate_hz"),
        (json!({"op": "subscribe", "rate_hz": 0.01}), "rate_hz"),
        (json!({"op": "speed", "factor": 1e-6}), "factor"),
    ] {
        let e = send(&mut ws, msg).await;
        assert_eq!(e["error"]["field"], field, "{e}");
    }
    // Still served.
    next_of(&mut ws, "frame").await;
    // A binary message gets a clear error.
    ws.send(Message::Binary(vec![1, 2, 3].into()))
        .await
        .unwrap();
    let e = next_of(&mut ws, "error").await;
    assert_eq!(e["error"]["code"], "bad_body");
    // A flood: past the per-connection rate, messages are dropped with rate_limited.
    for _ in 0..100 {
        ws.send(Message::Text(
            json!({"op": "subscribe", "rate_hz": 30}).to_string().into(),
        ))
        .await
        .unwrap();
    }
    let mut limited = 0;
    // Generous: on a loaded 2-core machine the answer can queue behind frames.
    let end = Instant::now() + Duration::from_secs(10);
    while Instant::now() < end && limited == 0 {
        let m = next_json(&mut ws).await;
        if m["type"] == "error" && m["error"]["code"] == "rate_limited" {
            limited += 1;
        }
    }
    assert!(limited > 0, "no rate_limited error after a flood");
    // An oversized message closes the socket with 1009.
    let mut big = connect(&s.ws_url("")).await;
    let huge = format!(
        "{{\"op\":\"pause\",\"pad\":\"{}\"}}",
        "x".repeat(100 * 1024)
    );
    let _ = big.send(Message::Text(huge.into())).await;
    let end = Instant::now() + Duration::from_secs(5);
    let mut code = None;
    while Instant::now() < end {
        match tokio::time::timeout(
            Duration::from_secs(5),
            futures_util::StreamExt::next(&mut big),
        )
        .await
        {
            Ok(Some(Ok(Message::Close(Some(f))))) => {
                code = Some(u16::from(f.code));
                break;
            }
            Ok(Some(Ok(_))) => continue,
            _ => break,
        }
    }
    assert_eq!(code, Some(1009));
}

#[tokio::test]
async fn transport_timeouts_and_limits() {
    let cfg = config("idle_timeout_s = 1\nheader_read_timeout_s = 1\nshutdown_deadline_s = 2\n");
    let mut s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    // An idle connection is closed within the timeout.
    let mut c = TcpStream::connect(&s.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let t = Instant::now();
    let mut buf = [0u8; 64];
    let n = c.read(&mut buf).unwrap_or(0);
    assert!(n == 0 || String::from_utf8_lossy(&buf[..n]).starts_with("HTTP/1.1 408"));
    assert!(t.elapsed() < Duration::from_secs(3), "{:?}", t.elapsed());
    // A body announced over the limit is refused before it is sent (no 100 Continue).
    let mut c = TcpStream::connect(&s.addr).unwrap();
    c.set_read_timeout(Some(Duration::from_secs(3))).unwrap();
    write!(
        c,
        "POST /api/v1/inverse HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
         Expect: 100-continue\r\nContent-Length: 99000000\r\n\r\n"
    )
    .unwrap();
    let mut head = [0u8; 512];
    let n = c.read(&mut head).unwrap();
    let head = String::from_utf8_lossy(&head[..n]);
    assert!(head.starts_with("HTTP/1.1 413"), "{head}");
    assert!(!head.contains("100 Continue"));
    // SIGTERM with a reader that never reads: the process ends within the deadline + 2 s.
    let body = json!({"preset": "fast-like", "trajectory": {"type": "focal_arc", "azimuth_deg": 0,
        "zenith_start_deg": 0, "zenith_end_deg": 30, "duration_s": 100000, "step_s": 1}})
    .to_string();
    let mut stalled = TcpStream::connect(&s.addr).unwrap();
    write!(
        stalled,
        "POST /api/v1/trajectory HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n\
         Content-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let t = Instant::now();
    s.terminate();
    let end = Instant::now() + Duration::from_secs(6);
    let mut exited = false;
    while Instant::now() < end {
        if s.child.try_wait().unwrap().is_some() {
            exited = true;
            break;
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(exited, "still running {:?} after SIGTERM", t.elapsed());
    assert!(t.elapsed() < Duration::from_secs(4), "{:?}", t.elapsed());
    drop(stalled);
    let _ = std::fs::remove_file(cfg);
}

#[tokio::test]
async fn answers_never_carry_non_finite_numbers() {
    let s = Server::start(&[], &[]);
    for (path, body) in [
        (
            "/api/v1/forward",
            json!({"preset": "fast-like", "unstretched_lengths_m": [1e308, 1e308, 1e308, 1e308, 1e308, 1e308]}),
        ),
        (
            "/api/v1/cable",
            json!({"span_m": 1e-300, "rise_m": 1e300, "weight_n_per_m": 1e300, "unstretched_length_m": 1e300}),
        ),
        (
            "/api/v1/cable",
            json!({"span_m": 1.65e308, "rise_m": -1.29e16, "weight_n_per_m": 1.9e35, "horizontal_tension_n": 1.0}),
        ),
    ] {
        let r = client().post(s.url(path)).json(&body).send().await.unwrap();
        let st = r.status().as_u16();
        let text = r.text().await.unwrap();
        assert!(!text.contains("null"), "{path}: {st} {text}");
        if st == 200 {
            let v: Value = serde_json::from_str(&text).unwrap();
            assert!(v.is_object());
        } else {
            assert_eq!(st, 422, "{text}");
        }
    }
}

#[tokio::test]
async fn static_files_and_headers() {
    let dir = std::env::temp_dir().join(format!("feedtrack-static-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("index.html"), "<!doctype html><p>hi</p>").unwrap();
    std::fs::write(dir.join(".secret"), "token").unwrap();
    std::os::unix::fs::symlink("/etc/hostname", dir.join("escape.txt")).unwrap();
    let s = Server::start(&["--static-dir", dir.to_str().unwrap()], &[]);
    let r = client().get(s.url("/")).send().await.unwrap();
    assert_eq!(r.status(), 200);
    let h = r.headers();
    assert_eq!(h["x-content-type-options"], "nosniff");
    assert!(
        h["content-security-policy"]
            .to_str()
            .unwrap()
            .contains("frame-ancestors 'self'")
    );
    for p in ["/.secret", "/%2esecret", "/escape.txt"] {
        let r = client().get(s.url(p)).send().await.unwrap();
        assert_eq!(r.status(), 404, "{p}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["code"], "not_found");
    }
    // Compression for clients that ask.
    let r = client()
        .get(s.url("/api/v1/presets"))
        .header("Accept-Encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(r.headers()["content-encoding"], "gzip");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_wildcard_cors_origin_is_a_clear_start_up_error() {
    let cfg = config("cors_origins = [\"*\"]\n");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_feedtrack"))
        .args([
            "serve",
            "--bind",
            "127.0.0.1:0",
            "--config",
            cfg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cors_origins"));
    let _ = std::fs::remove_file(cfg);
}

#[tokio::test]
async fn second_round_of_findings() {
    let s = Server::start(&[], &[]);
    // A huge year is refused, not a panic (sofars would panic on it).
    for date in ["2147483647-01-01T00:00:00Z", "99999-01-01T00:00:00Z"] {
        let (st, e, _) = post(
            &s,
            "/api/v1/trajectory",
            &json!({"preset": "fast-like", "trajectory": track_from(date)}),
        )
        .await;
        assert_eq!(
            (st, e["error"]["field"].as_str()),
            (422, Some("trajectory.start_utc")),
            "{e}"
        );
    }
    // Past the models' last date, samples are errors, not the zenith pose marked ok.
    let r = client()
        .post(s.url("/api/v1/trajectory"))
        .json(
            &json!({"preset": "fast-like", "trajectory": {"type": "track",
            "source": {"ra_deg": 83.633, "dec_deg": 22.0145}, "start_utc": "2099-12-31T23:00:00Z",
            "duration_s": 7200, "step_s": 1800}}),
        )
        .send()
        .await
        .unwrap();
    let v: Value = r.json().await.unwrap();
    for smp in v["samples"].as_array().unwrap() {
        if smp["t_s"].as_f64().unwrap() > 3600.0 {
            assert_ne!(smp["status"], "ok", "{smp}");
        }
    }
    // A huge rotation axis is scaled, not overflowed into a non-unit quaternion.
    let (st, v, _) = post(
        &s,
        "/api/v1/inverse",
        &json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161],
                "orientation": {"axis": [1e300, 0, 0], "angle_deg": 14}}}),
    )
    .await;
    if st == 200 {
        let q = &v["pose"]["orientation"]["quaternion_wxyz"];
        let n: f64 = (0..4).map(|i| q[i].as_f64().unwrap().powi(2)).sum();
        assert!((n - 1.0).abs() < 1e-9, "{q}");
        assert!((v["pose"]["orientation"]["tilt_deg"].as_f64().unwrap() - 14.0).abs() < 1e-6);
    }
    // A path parameter that is not UTF-8, a file name too long: JSON 404s.
    for p in [
        "/api/v1/presets/%ff",
        "/api/v1/presets/%ff/workspace",
        &format!("/{}", "a".repeat(300)),
    ] {
        let r = client().get(s.url(p)).send().await.unwrap();
        assert_eq!(r.status(), 404, "{p}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(v["error"]["code"], "not_found", "{p}");
    }
    // Odd method names do not become new metrics labels.
    for i in 0..20 {
        let mut c = TcpStream::connect(&s.addr).unwrap();
        write!(
            c,
            "M{i:05}XYZ /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
        )
        .unwrap();
        let mut sink = Vec::new();
        let _ = c.read_to_end(&mut sink);
    }
    let m = metrics(&s).await;
    assert!(!m.contains("M00001XYZ"), "method names became labels");
    // A live scenario whose frames would not be finite: error frames, never nulls.
    let mut ws = connect(&s.ws_url("")).await;
    let ack = send(
        &mut ws,
        json!({"op": "scenario", "preset": "paper-3-cable", "trajectory": {
        "type": "circle", "center_m": [1e308, 1e308, -1e308], "radius_m": 1e308,
        "angular_velocity_rad_s": 1, "duration_s": 100, "step_s": 1}}),
    )
    .await;
    if ack["type"] == "ack" {
        for _ in 0..5 {
            let f = next_of(&mut ws, "frame").await;
            assert!(!f.to_string().contains("null"), "{f}");
        }
    }
}

#[tokio::test]
async fn budgets_are_configurable() {
    let cfg = config("max_samples = 100\nmax_kept_samples = 10\n\n\n");
    let s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    let (st, e, _) = post(
        &s,
        "/api/v1/trajectory",
        &json!({"preset": "paper-3-cable", "trajectory": {"type": "circle", "radius_m": 30,
                "angular_velocity_rad_s": 0.2618, "duration_s": 200, "step_s": 1}}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["code"].as_str()),
        (422, Some("too_many_samples")),
        "{e}"
    );
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("limit is 100"),
        "{e}"
    );
    let (st, e, _) = post(
        &s,
        "/api/v1/plan",
        &json!({"preset": "fast-like", "step_s": 60, "include_samples": true, "observations": [
            {"source": {"ra_deg": 83.633, "dec_deg": 22.0145}, "start_utc": "2026-12-12T17:00:00Z",
             "duration_s": 1800}]}),
    )
    .await;
    assert_eq!(
        (st, e["error"]["field"].as_str()),
        (422, Some("include_samples")),
        "{e}"
    );
    let _ = std::fs::remove_file(cfg);
}

/// The verdicts issue's new surface: `/modes`, `equilibria: "all"`, Earth-orientation overrides,
/// `modes: true` on trajectories. Each attack tried, kept.
#[tokio::test]
async fn modes_and_equilibria_requests_are_bounded_and_checked() {
    let s = Server::start(&[], &[]);
    let zenith = json!({"position_m": [0, 0, -161.67]});
    // A load beyond anything linear: a clear error naming the field, not an absurd answer.
    let (code, v, _) = post(
        &s,
        "/api/v1/modes",
        &json!({"preset": "fast-like", "pose": zenith, "load": {"force_n": [1e308, 1e308, 0]}}),
    )
    .await;
    assert_eq!(code, 422, "{v}");
    assert_eq!(v["error"]["code"], "invalid_input");
    assert_eq!(v["error"]["field"], "load.force_n");
    // The largest load taken still gives a finite deflection.
    let (code, v, _) = post(
        &s,
        "/api/v1/modes",
        &json!({"preset": "fast-like", "pose": zenith,
                "load": {"force_n": [1e9, -1e9, 1e9], "moment_nm": [1e11, 1e11, -1e11]}}),
    )
    .await;
    assert_eq!(code, 200, "{v}");
    assert!(
        v["deflection"]["translation_mm"][0]
            .as_f64()
            .unwrap()
            .is_finite()
    );
    // Unknown fields and a pose with no all-tension equilibrium.
    let (code, v, _) = post(
        &s,
        "/api/v1/modes",
        &json!({"preset": "fast-like", "pose": zenith, "loads": {}}),
    )
    .await;
    assert_eq!(
        (code, v["error"]["code"].as_str()),
        (422, Some("invalid_request")),
        "{v}"
    );
    let (code, v, t) = post(
        &s,
        "/api/v1/modes",
        &json!({"preset": "fast-like", "pose": {"position_m": [0, 285, -25]}}),
    )
    .await;
    assert_eq!(
        (code, v["error"]["code"].as_str()),
        (422, Some("infeasible")),
        "{v}"
    );
    assert!(
        v["error"]["message"].as_str().unwrap().contains("searched"),
        "{v}"
    );
    assert!(t < Duration::from_secs(1), "{t:?}");
    // A normal answer is finite and ordered.
    let (code, v, _) = post(
        &s,
        "/api/v1/modes",
        &json!({"preset": "fast-like", "pose": zenith}),
    )
    .await;
    assert_eq!(code, 200, "{v}");
    let f: Vec<f64> = v["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["frequency_hz"].as_f64().unwrap())
        .collect();
    assert!(
        f.windows(2).all(|w| w[0] <= w[1]) && (0.12..=0.2).contains(&f[0]),
        "{f:?}"
    );
    // equilibria: "all" is bounded by the cable count and refuses a start pose it ignores.
    let many: Vec<Value> = (0..65)
        .map(|k| {
            let a = k as f64 * 0.0966;
            json!({"anchor_m": [300.0 * a.cos(), 300.0 * a.sin(), 0.0], "weight_n_per_m": 1.0})
        })
        .collect();
    let (code, v, _) = post(
        &s,
        "/api/v1/forward",
        &json!({"system": {"body": {"mass_kg": 100}, "cables": many},
                "unstretched_lengths_m": vec![320.0; 65], "equilibria": "all"}),
    )
    .await;
    assert_eq!(
        (code, v["error"]["field"].as_str()),
        (422, Some("equilibria")),
        "{v}"
    );
    let (code, v, _) = post(
        &s,
        "/api/v1/forward",
        &json!({"preset": "fast-like", "unstretched_lengths_m": [327, 327, 327, 327, 327, 327],
                "equilibria": "all", "initial_pose": zenith}),
    )
    .await;
    assert_eq!(
        (code, v["error"]["field"].as_str()),
        (422, Some("initial_pose")),
        "{v}"
    );
    // Earth orientation overrides out of any physical range.
    for (field, value) in [
        ("ut1_minus_utc_s", json!(5.0)),
        ("polar_motion_arcsec", json!([0, 9])),
    ] {
        let mut traj = json!({"type": "track", "source": {"ra_deg": 83.6, "dec_deg": 22},
            "start_utc": "2026-12-12T17:00:00Z", "duration_s": 10, "step_s": 10});
        traj[field] = value;
        let (code, v, _) = post(
            &s,
            "/api/v1/trajectory",
            &json!({"preset": "fast-like", "trajectory": traj}),
        )
        .await;
        assert_eq!(code, 422, "{v}");
        assert_eq!(v["error"]["field"], format!("trajectory.{field}"), "{v}");
    }
    // modes: true on a long trajectory stays within the sample budget like any other.
    let (code, v, _) = post(
        &s,
        "/api/v1/trajectory",
        &json!({"preset": "fast-like", "modes": true, "trajectory": {"type": "focal_arc",
            "azimuth_deg": 0, "zenith_start_deg": 0, "zenith_end_deg": 30,
            "duration_s": 1e9, "step_s": 1}}),
    )
    .await;
    assert_eq!(
        (code, v["error"]["code"].as_str()),
        (422, Some("too_many_samples")),
        "{v}"
    );
}
