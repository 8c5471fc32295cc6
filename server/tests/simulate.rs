//! `POST /simulate` and `feedtrack solve simulate` against the real binary: the three encodings
//! alike on the server and the command line, a failed run ending with its error, budgets refused
//! before any work, and the attacks on a long stream: clients that never read, and clients that
//! leave, must not keep a core busy nor delay anyone else.

mod common;

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use common::Server;
use serde_json::{Value, json};

/// POST `body` with `accept`: (status, content type, text, time taken).
async fn post(s: &Server, body: &Value, accept: &str) -> (u16, String, String, Duration) {
    let t = Instant::now();
    let r = reqwest::Client::new()
        .post(s.url("/api/v1/simulate"))
        .header("accept", accept)
        .json(body)
        .send()
        .await
        .unwrap();
    let status = r.status().as_u16();
    let mime = r
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    (status, mime, r.text().await.unwrap(), t.elapsed())
}

fn cli(format: &str, body: &Value) -> (i32, String, String) {
    common::run(
        &["solve", "simulate", "--format", format],
        &body.to_string(),
    )
}

/// A run with tolerances no step can meet after a 1 GN push at t = 1 s: it fails there.
fn failing() -> Value {
    json!({"preset": "fast-like", "duration_s": 3, "output_step_s": 0.5,
        "step": {"position_tolerance_m": 1e-9, "rotation_tolerance_rad": 1e-9},
        "loads": {"t_s": [0, 1, 1.001], "force_n": [[0, 0, 0], [0, 0, 0], [1e9, 0, 0]]}})
}

#[tokio::test]
async fn simulations_stream_alike_from_the_server_and_the_command_line() {
    let s = Server::start(&[], &[]);
    let body = json!({"preset": "fast-like", "duration_s": 4, "output_step_s": 0.5,
        "winches": {"t_s": [0, 1, 3], "unstretched_lengths_m": [
            [327.46546633615105, 327.46546633615105, 327.46546633615117, 327.4654663361511, 327.46546633615105, 327.4654663361511],
            [327.46546633615105, 327.46546633615105, 327.46546633615117, 327.4654663361511, 327.46546633615105, 327.4654663361511],
            [327.36546633615105, 327.46546633615105, 327.46546633615117, 327.4654663361511, 327.46546633615105, 327.4654663361511]]}});
    for (format, accept, mime) in [
        ("json", "application/json", "application/json"),
        ("ndjson", "application/x-ndjson", "application/x-ndjson"),
        ("csv", "text/csv", "text/csv; charset=utf-8"),
    ] {
        let (status, got_mime, served, _) = post(&s, &body, accept).await;
        assert_eq!((status, got_mime.as_str()), (200, mime), "{served}");
        let (code, printed, err) = cli(format, &body);
        assert_eq!(code, 0, "{err}");
        assert_eq!(served, printed, "{format}");
    }
    let (_, _, text, _) = post(&s, &body, "application/json").await;
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["summary"]["completed"], true);
    assert_eq!(v["samples"].as_array().unwrap().len(), 9);
    // Hauled in by 10 cm: the cabin has moved towards cable 1's tower (north, +y).
    assert!(v["samples"][8]["pose"]["position_m"][1].as_f64().unwrap() > 1e-3);

    // A run that fails mid-way: 200, its samples, then the error (JSON, NDJSON, CSV alike);
    // the command line prints the same and exits 1 with the error on stderr.
    for (format, accept) in [
        ("json", "application/json"),
        ("ndjson", "application/x-ndjson"),
        ("csv", "text/csv"),
    ] {
        let (status, _, served, _) = post(&s, &failing(), accept).await;
        assert_eq!(status, 200);
        let (code, printed, err) = cli(format, &failing());
        assert_eq!(code, 1, "{err}");
        assert_eq!(served, printed, "{format}");
        let e: Value = serde_json::from_str(err.trim()).unwrap();
        assert_eq!(e["error"]["code"], "no_equilibrium", "{err}");
        match format {
            "json" => {
                let v: Value = serde_json::from_str(&served).unwrap();
                assert_eq!(v["error"]["code"], "no_equilibrium");
                assert_eq!(v["summary"]["completed"], false);
            }
            "ndjson" => {
                let last: Value = serde_json::from_str(served.lines().last().unwrap()).unwrap();
                assert_eq!(last["error"]["code"], "no_equilibrium");
            }
            _ => assert!(
                served
                    .lines()
                    .last()
                    .unwrap()
                    .starts_with(",no_equilibrium,")
            ),
        }
    }

    // Refusals before any work: the shared error, fast.
    for (req, field) in [
        (
            json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 0.01}),
            "output_step_s",
        ),
        (
            json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 1,
            "segments": 200}),
            "duration_s",
        ),
        (
            json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 1,
            "step": {"max_step_s": 1e-4}}),
            "step.max_step_s",
        ),
    ] {
        let (status, _, text, t) = post(&s, &req, "application/json").await;
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(
            (
                status,
                v["error"]["code"].as_str(),
                v["error"]["field"].as_str()
            ),
            (422, Some("too_many_samples"), Some(field)),
            "{v}"
        );
        assert!(t < Duration::from_millis(300), "{t:?}");
    }
    let (status, _, text, _) = post(
        &s,
        &json!({"preset": "fast-like", "duration_s": 5, "output_step_s": 1,
            "cable_model": "quasi_static", "segments": 20}),
        "application/json",
    )
    .await;
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        (
            status,
            v["error"]["code"].as_str(),
            v["error"]["field"].as_str()
        ),
        (422, Some("invalid_input"), Some("segments")),
        "{v}"
    );
}

#[tokio::test]
async fn the_simulation_work_budget_is_configurable() {
    let dir = std::env::temp_dir().join(format!("feedtrack-sim-{}.toml", std::process::id()));
    std::fs::write(&dir, "max_segment_steps = 100000\n").unwrap();
    let s = Server::start(&["--config", dir.to_str().unwrap()], &[]);
    // 10 s at the default 0.05 s steps and 228 segments: 45 600 segment-steps, within it.
    let small = json!({"preset": "fast-like", "duration_s": 10, "output_step_s": 1});
    let (status, _, _, _) = post(&s, &small, "application/json").await;
    assert_eq!(status, 200);
    let (status, _, text, _) = post(
        &s,
        &json!({"preset": "fast-like", "duration_s": 60, "output_step_s": 1}),
        "application/json",
    )
    .await;
    assert_eq!(status, 422, "{text}");
    assert!(text.contains("segment-steps"), "{text}");
    let _ = std::fs::remove_file(dir);
}

fn stalled_request(s: &Server, body: &str) -> TcpStream {
    let mut c = TcpStream::connect(&s.addr).unwrap();
    write!(
        c,
        "POST /api/v1/simulate HTTP/1.1\r\nHost: x\r\nAccept: application/x-ndjson\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\n\r\n{body}",
        body.len()
    )
    .unwrap();
    c
}

#[tokio::test]
async fn never_reading_simulation_clients_do_not_keep_a_core_busy() {
    let s = Server::start(&[], &[]);
    // An hour at 20 samples a second: about 70 MB and several seconds of CPU if run whole.
    let body =
        json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 0.05}).to_string();
    let t = Instant::now();
    let stalled: Vec<TcpStream> = (0..6).map(|_| stalled_request(&s, &body)).collect();
    // Once the kernel's buffers for them are full the runs wait (then give up): the server's
    // own CPU time says when.
    assert!(
        common::settled(s.child.id(), Duration::from_secs(20)).await,
        "the stalled simulations kept the server busy"
    );
    let cpu_s = common::cpu_ticks(s.child.id()) as f64 / 100.0;
    // Far less than six whole runs.
    assert!(cpu_s < 6.0, "{cpu_s} s of CPU after {:?}", t.elapsed());
    // Everyone else is answered at once meanwhile.
    let r = reqwest::Client::new()
        .post(s.url("/api/v1/forward"))
        .json(&json!({"preset": "fast-like",
            "unstretched_lengths_m": [320, 321, 322, 323, 322, 321]}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    let (status, _, _, took) = post(
        &s,
        &json!({"preset": "fast-like", "duration_s": 2, "output_step_s": 1}),
        "application/json",
    )
    .await;
    assert!(
        status == 200 && took < Duration::from_millis(500),
        "{took:?}"
    );
    drop(stalled);
}

#[tokio::test]
async fn a_client_that_leaves_stops_its_simulation() {
    let s = Server::start(&[], &[]);
    // An hour with one sample at each end: seconds of CPU between its two pieces (the run
    // checks for its client between pieces of integration, not only when it writes).
    let body =
        json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 3600}).to_string();
    let before = common::cpu_ticks(s.child.id());
    let mut c = stalled_request(&s, &body);
    let mut first = [0u8; 512];
    let n = c.read(&mut first).unwrap();
    assert!(
        String::from_utf8_lossy(&first[..n]).starts_with("HTTP/1.1 200"),
        "{}",
        String::from_utf8_lossy(&first[..n])
    );
    std::thread::sleep(Duration::from_millis(300));
    drop(c);
    let t = Instant::now();
    assert!(
        common::settled(s.child.id(), Duration::from_secs(10)).await,
        "the run went on without its client"
    );
    let cpu_s = (common::cpu_ticks(s.child.id()) - before) as f64 / 100.0;
    // The whole run would take several seconds of CPU; it stopped within a check interval.
    assert!(
        cpu_s < 1.5 && t.elapsed() < Duration::from_secs(3),
        "{cpu_s} s of CPU, settled after {:?}",
        t.elapsed()
    );
}
