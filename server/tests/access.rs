//! Access to the server, against the real binary: the `Host` check (DNS rebinding), the
//! connection caps (per client address; live sockets hold their slot), tokens kept out of the
//! log at every level, CORS and `OPTIONS`, ETags on the fixed answers, and
//! `simulate-telemetry` saying why nothing was answered.

mod common;

use std::io::{Read, Write};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpStream};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{Server, connect, next_of, send};
use feedtrack_solver::astro::Utc;
use futures_util::SinkExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

fn config(name: &str, lines: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!(
        "feedtrack-access-{name}-{}.toml",
        std::process::id()
    ));
    std::fs::write(&p, lines).unwrap();
    p
}

/// One raw HTTP/1.1 exchange (`Connection: close`): the status code and the whole answer.
fn raw(addr: &str, request: &str) -> (u16, String) {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut out = Vec::new();
    let mut buf = [0u8; 8192];
    loop {
        match s.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                // A 101 keeps the socket open: its head is all we need.
                if out.starts_with(b"HTTP/1.1 101") && out.windows(4).any(|w| w == b"\r\n\r\n") {
                    break;
                }
            }
            Err(e) => panic!("reading the answer: {e}"),
        }
    }
    let text = String::from_utf8_lossy(&out).to_string();
    let status = text
        .split(' ')
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or_else(|| panic!("no status line in {text:?}"));
    (status, text)
}

fn post_raw(addr: &str, host: &str, path: &str, body: &str) -> (u16, String) {
    raw(
        addr,
        &format!(
            "POST {path} HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n\
             Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        ),
    )
}

fn get_raw(addr: &str, host: &str, path: &str) -> (u16, String) {
    raw(
        addr,
        &format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
    )
}

fn upgrade_raw(addr: &str, host: &str) -> (u16, String) {
    raw(
        addr,
        &format!(
            "GET /api/v1/live HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\n\
             Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\
             Sec-WebSocket-Version: 13\r\n\r\n"
        ),
    )
}

fn error_code(answer: &str) -> Value {
    let body = answer.split("\r\n\r\n").nth(1).unwrap_or("");
    let v: Value = serde_json::from_str(body).unwrap_or(Value::Null);
    v["error"]["code"].clone()
}

/// A schedule the server accepts at any hour: one observation of a source near the zenith now.
fn schedule() -> String {
    let now = Utc::from_unix_ms(common::now_ms());
    let src = common::zenith_source(now);
    json!({"name": "access", "plan": {"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg, "name": "Zenith"},
         "start_utc": now.plus_seconds(-30.0).to_iso(), "duration_s": 120}]}})
    .to_string()
}

#[test]
fn a_rebound_host_is_refused_on_changes_and_the_live_socket() {
    let s = Server::start(&[], &[]);
    let port = s.addr.rsplit(':').next().unwrap().to_string();
    let evil = format!("evil.example:{port}");
    let body = schedule();

    // A page at http://evil.example:PORT whose name now points at 127.0.0.1: same-origin in
    // the browser's eyes (Origin http://evil.example:PORT, Host evil.example:PORT).
    let (status, answer) = raw(
        &s.addr,
        &format!(
            "POST /api/v1/schedules HTTP/1.1\r\nHost: {evil}\r\nOrigin: http://{evil}\r\n\
             Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        ),
    );
    assert_eq!(status, 421, "{answer}");
    assert_eq!(error_code(&answer), "misdirected_host", "{answer}");
    assert!(
        answer.contains("allowed_hosts") && answer.contains("evil.example"),
        "the refusal says what was wrong: {answer}"
    );
    let (status, answer) = upgrade_raw(&s.addr, &evil);
    assert_eq!(status, 421, "{answer}");
    assert_eq!(error_code(&answer), "misdirected_host", "{answer}");
    // The stored data is not readable under a rebound name either; the fixed answers are.
    assert_eq!(get_raw(&s.addr, &evil, "/api/v1/schedules").0, 421);
    assert_eq!(get_raw(&s.addr, &evil, "/api/v1/telemetry").0, 421);
    assert_eq!(get_raw(&s.addr, &evil, "/api/v1/presets").0, 200);
    // Another port of a loopback name is another server.
    let other_port = format!("localhost:{}", port.parse::<u16>().unwrap() ^ 1);
    assert_eq!(
        post_raw(&s.addr, &other_port, "/api/v1/schedules", &body).0,
        421
    );

    // Under the server's own names the same requests pass.
    for host in [s.addr.clone(), format!("localhost:{port}")] {
        let (status, answer) = post_raw(&s.addr, &host, "/api/v1/schedules", &body);
        assert_eq!(status, 201, "{host}: {answer}");
        let (status, answer) = upgrade_raw(&s.addr, &host);
        assert_eq!(status, 101, "{host}: {answer}");
        assert_eq!(get_raw(&s.addr, &host, "/api/v1/schedules").0, 200);
    }
    // With an Origin of the page's own (legitimate) host too.
    let (status, answer) = raw(
        &s.addr,
        &format!(
            "POST /api/v1/schedules HTTP/1.1\r\nHost: localhost:{port}\r\n\
             Origin: http://localhost:{port}\r\nContent-Type: application/json\r\n\
             Content-Length: {}\r\nConnection: close\r\n\r\n{body}",
            body.len()
        ),
    );
    assert_eq!(status, 201, "{answer}");
}

#[test]
fn allowed_hosts_admits_a_configured_name() {
    let cfg = config(
        "hosts",
        "allowed_hosts = [\"Telescope.LAN\", \"ops.example.org:443\"]\n",
    );
    let s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    let port = s.addr.rsplit(':').next().unwrap().to_string();
    let body = schedule();
    for host in [
        format!("telescope.lan:{port}"),
        "telescope.lan".to_string(),
        "ops.example.org:443".to_string(),
    ] {
        let (status, answer) = post_raw(&s.addr, &host, "/api/v1/schedules", &body);
        assert_eq!(status, 201, "{host}: {answer}");
        assert_eq!(upgrade_raw(&s.addr, &host).0, 101, "{host}");
    }
    for host in [
        format!("evil.example:{port}"),
        "ops.example.org".to_string(),
    ] {
        let (status, answer) = post_raw(&s.addr, &host, "/api/v1/schedules", &body);
        assert_eq!(status, 421, "{host}: {answer}");
    }
    std::fs::remove_file(&cfg).ok();

    // A malformed entry is a clear start-up error.
    for entry in ["http://x.example/", "x.example:99999", "*.example", ""] {
        let bad = config("badhost", &format!("allowed_hosts = [{entry:?}]\n"));
        let out = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
            .args(["serve", "--bind", "127.0.0.1:0", "--data-dir", ":memory:"])
            .args(["--config", bad.to_str().unwrap()])
            .output()
            .unwrap();
        assert!(!out.status.success(), "{entry:?} accepted");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains("allowed_hosts"), "{entry:?}: {stderr}");
        std::fs::remove_file(&bad).ok();
    }
}

/// Opens the live socket, `Err` when the server refuses the connection.
async fn try_socket(url: &str) -> Result<common::Ws, String> {
    match tokio::time::timeout(
        Duration::from_secs(5),
        tokio_tungstenite::connect_async(url),
    )
    .await
    {
        Ok(Ok((ws, _))) => Ok(ws),
        Ok(Err(e)) => Err(e.to_string()),
        Err(_) => Err("no answer within 5 s".into()),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn live_sockets_hold_their_connection_slot() {
    let cfg = config("sockets", "max_connections = 50\n");
    let s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    let url = s.ws_url("");
    let mut open = Vec::new();
    for i in 0..50 {
        let mut ws = try_socket(&url)
            .await
            .unwrap_or_else(|e| panic!("socket {i}: {e}"));
        next_of(&mut ws, "frame").await;
        open.push(ws);
    }
    // The cap counts the sockets: the next ten are refused at accept.
    for i in 0..10 {
        assert!(
            try_socket(&url).await.is_err(),
            "socket {} of max_connections 50 was accepted",
            51 + i
        );
    }
    // Closing ten frees ten slots (each freed when its socket's task ends: tried until then).
    for mut ws in open.drain(..10) {
        ws.close(None).await.unwrap();
        while let Some(Ok(_)) = futures_util::StreamExt::next(&mut ws).await {}
    }
    for i in 0..10 {
        let deadline = Instant::now() + Duration::from_secs(5);
        let ws = loop {
            match try_socket(&url).await {
                Ok(ws) => break ws,
                Err(e) if Instant::now() > deadline => {
                    panic!("socket {i} after closing ten: still refused: {e}")
                }
                Err(_) => tokio::task::yield_now().await,
            }
        };
        open.push(ws);
    }
    assert!(try_socket(&url).await.is_err(), "over the cap again");
    std::fs::remove_file(&cfg).ok();
}

fn counter(metrics: &str, name: &str) -> f64 {
    metrics
        .lines()
        .find(|l| l.starts_with(name) && !l.starts_with('#'))
        .and_then(|l| l.split_whitespace().last())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0)
}

fn client_from(ip: [u8; 4]) -> reqwest::Client {
    reqwest::Client::builder()
        .local_address(IpAddr::V4(Ipv4Addr::from(ip)))
        .pool_max_idle_per_host(0)
        .timeout(Duration::from_secs(10))
        .build()
        .unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_address_holding_idle_connections_does_not_starve_others() {
    let cfg = config(
        "perip",
        "max_connections = 1000\nmax_connections_per_ip = 100\nheader_read_timeout_s = 120\n\
         idle_timeout_s = 120\n",
    );
    let s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    // The observer's connection is open before the flood (and kept: a pooled client).
    let observer = reqwest::Client::builder()
        .local_address(IpAddr::V4(Ipv4Addr::new(127, 0, 0, 3)))
        .build()
        .unwrap();
    // (An error counts as "not yet": on a server that is full the observer may be refused.)
    let metrics = |c: reqwest::Client, url: String| async move {
        match c.get(url).send().await {
            Ok(r) => r.text().await.unwrap_or_default(),
            Err(_) => String::new(),
        }
    };
    let before = counter(
        &metrics(observer.clone(), s.url("/metrics")).await,
        "refused_connections",
    );
    // 2 000 connections from 127.0.0.1 that never send a byte.
    let addr: SocketAddr = s.addr.parse().unwrap();
    let mut idle = Vec::with_capacity(2000);
    for _ in 0..2000 {
        idle.push(tokio::net::TcpStream::connect(addr).await.unwrap());
    }
    // Wait until the server has taken or refused them all (its counter, not a sleep).
    let deadline = Instant::now() + Duration::from_secs(10);
    while counter(
        &metrics(observer.clone(), s.url("/metrics")).await,
        "refused_connections",
    ) < before + 1900.0
        && Instant::now() < deadline
    {
        tokio::task::yield_now().await;
    }
    // Another client, one fresh connection per request.
    let other = client_from([127, 0, 0, 2]);
    let mut answered = 0;
    for _ in 0..100 {
        if let Ok(r) = other.get(s.url("/api/v1/health")).send().await
            && r.status() == 200
        {
            answered += 1;
        }
    }
    assert!(
        answered >= 95,
        "{answered} of 100 requests answered while one address holds 2 000 idle connections"
    );
    drop(idle);
    std::fs::remove_file(&cfg).ok();
}

#[tokio::test]
async fn tokens_never_reach_the_log_even_at_trace() {
    let log = std::env::temp_dir().join(format!("feedtrack-access-log-{}.txt", std::process::id()));
    let file = std::fs::File::create(&log).unwrap();
    let mut s = Server::start_with_stderr(
        &[],
        &[("RUST_LOG", "trace"), ("FEEDTRACK_TOKEN", "SECRET-XYZ")],
        Stdio::from(file),
    );
    // The token on the socket URL and in a control message.
    let mut ws = connect(&s.ws_url("?token=SECRET-XYZ")).await;
    next_of(&mut ws, "frame").await;
    let r = send(&mut ws, json!({"op": "pause", "token": "SECRET-XYZ"})).await;
    assert_eq!(r["type"], "ack", "{r}");
    ws.send(Message::Close(None)).await.unwrap();
    // A refused one (a socket opened without the token).
    let mut ws = connect(&s.ws_url("")).await;
    next_of(&mut ws, "frame").await;
    let r = send(
        &mut ws,
        json!({"op": "resume", "token": "SECRET-XYZ-WRONG"}),
    )
    .await;
    assert_eq!(r["error"]["code"], "unauthorized", "{r}");
    ws.send(Message::Close(None)).await.unwrap();
    // And as a bearer token on a REST change.
    let resp = reqwest::Client::new()
        .post(s.url("/api/v1/schedules"))
        .bearer_auth("SECRET-XYZ")
        .header("content-type", "application/json")
        .body(schedule())
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 201);
    s.terminate();
    let status = tokio::task::spawn_blocking(move || s.child.wait().unwrap())
        .await
        .unwrap();
    assert!(status.success(), "{status:?}");
    let text = std::fs::read_to_string(&log).unwrap();
    std::fs::remove_file(&log).ok();
    assert!(
        text.lines().filter(|l| l.contains("TRACE")).count() > 0,
        "the log is at trace: {}",
        &text[..text.len().min(2000)]
    );
    assert!(
        text.contains("tungstenite"),
        "tungstenite still logs (below trace)"
    );
    if let Some(l) = text.lines().find(|l| l.contains("SECRET-XYZ")) {
        panic!("the token is in the log: {l}");
    }
}

fn header<'a>(r: &'a reqwest::Response, name: &str) -> &'a str {
    r.headers()
        .get(name)
        .map(|v| v.to_str().unwrap())
        .unwrap_or("")
}

fn listed(value: &str, want: &[&str]) -> Vec<String> {
    let have: Vec<String> = value
        .split(',')
        .map(|t| t.trim().to_ascii_lowercase())
        .collect();
    want.iter()
        .filter(|w| !have.iter().any(|h| h == &w.to_ascii_lowercase()))
        .map(|w| w.to_string())
        .collect()
}

#[tokio::test]
async fn cors_preflight_names_every_method_and_header_and_options_is_a_204() {
    let cfg = config("cors", "cors_origins = [\"https://ops.example.org\"]\n");
    let s = Server::start(&["--config", cfg.to_str().unwrap()], &[]);
    let c = reqwest::Client::new();
    let pre = c
        .request(reqwest::Method::OPTIONS, s.url("/api/v1/schedules/1"))
        .header("Origin", "https://ops.example.org")
        .header("Access-Control-Request-Method", "DELETE")
        .header(
            "Access-Control-Request-Headers",
            "content-type, accept, authorization, idempotency-key, if-none-match",
        )
        .send()
        .await
        .unwrap();
    assert!(pre.status().is_success(), "{}", pre.status());
    assert_eq!(
        header(&pre, "access-control-allow-origin"),
        "https://ops.example.org"
    );
    let missing = listed(
        header(&pre, "access-control-allow-methods"),
        &["GET", "POST", "DELETE", "OPTIONS"],
    );
    assert!(missing.is_empty(), "methods not allowed: {missing:?}");
    let missing = listed(
        header(&pre, "access-control-allow-headers"),
        &[
            "content-type",
            "accept",
            "authorization",
            "idempotency-key",
            "if-none-match",
        ],
    );
    assert!(missing.is_empty(), "headers not allowed: {missing:?}");
    // An answer exposes the headers a page needs to read.
    let r = c
        .get(s.url("/api/v1/presets"))
        .header("Origin", "https://ops.example.org")
        .send()
        .await
        .unwrap();
    let missing = listed(
        header(&r, "access-control-expose-headers"),
        &["x-feedtrack-next-after", "x-request-id", "etag", "location"],
    );
    assert!(missing.is_empty(), "headers not exposed: {missing:?}");
    std::fs::remove_file(&cfg).ok();

    // Without cors_origins: OPTIONS is a method every route has, answered 204 with Allow
    // (no CORS headers: same origin only).
    let plain = Server::start(&[], &[]);
    for (path, methods) in [
        ("/api/v1/inverse", &["POST", "OPTIONS"][..]),
        ("/api/v1/schedules", &["GET", "POST", "OPTIONS"][..]),
        ("/api/v1/schedules/1", &["GET", "DELETE", "OPTIONS"][..]),
    ] {
        let r = c
            .request(reqwest::Method::OPTIONS, plain.url(path))
            .header("Origin", "https://ops.example.org")
            .header("Access-Control-Request-Method", "POST")
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 204, "{path}");
        let missing = listed(header(&r, "allow"), methods);
        assert!(missing.is_empty(), "{path}: Allow lacks {missing:?}");
        assert_eq!(header(&r, "access-control-allow-origin"), "", "{path}");
    }
    // Unknown paths stay a 404.
    let r = c
        .request(reqwest::Method::OPTIONS, plain.url("/api/v1/nothing"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 404);
}

#[tokio::test]
async fn fixed_answers_carry_an_etag_and_answer_304() {
    let s = Server::start(&[], &[]);
    let c = reqwest::Client::new();
    let mut tags = Vec::new();
    for path in [
        "/api/v1/presets",
        "/api/v1/presets/fast-like",
        "/api/v1/presets/paper-3-cable",
        "/api/v1/catalogue",
        "/api/v1/openapi.json",
    ] {
        let r = c.get(s.url(path)).send().await.unwrap();
        assert_eq!(r.status(), 200, "{path}");
        let etag = header(&r, "etag").to_string();
        assert!(
            etag.starts_with('"') && etag.ends_with('"') && etag.len() > 10,
            "{path}: a strong ETag, got {etag:?}"
        );
        assert_eq!(header(&r, "cache-control"), "no-cache", "{path}");
        assert_eq!(header(&r, "content-type"), "application/json", "{path}");
        let body = r.bytes().await.unwrap();
        assert!(serde_json::from_slice::<Value>(&body).is_ok(), "{path}");
        // The same answer again: the same ETag.
        let again = c.get(s.url(path)).send().await.unwrap();
        assert_eq!(header(&again, "etag"), etag, "{path}");
        for inm in [
            etag.clone(),
            "*".to_string(),
            format!("\"nope\", W/{etag}"),
            format!("\"a\",{etag} , \"b\""),
        ] {
            let r = c
                .get(s.url(path))
                .header("If-None-Match", &inm)
                .send()
                .await
                .unwrap();
            assert_eq!(r.status(), 304, "{path} If-None-Match: {inm}");
            assert_eq!(header(&r, "etag"), etag, "{path}");
            assert_eq!(header(&r, "cache-control"), "no-cache", "{path}");
            assert!(
                r.bytes().await.unwrap().is_empty(),
                "{path}: a 304 has no body"
            );
        }
        let r = c
            .get(s.url(path))
            .header("If-None-Match", "\"something-else\"")
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 200, "{path}");
        assert_eq!(r.bytes().await.unwrap(), body, "{path}");
        tags.push(etag);
    }
    tags.sort();
    tags.dedup();
    assert_eq!(tags.len(), 5, "every answer has its own ETag");
    // An unknown preset is still the JSON 404.
    let r = c.get(s.url("/api/v1/presets/nope")).send().await.unwrap();
    assert_eq!(r.status(), 404);
}

fn simulate(url: &str, extra: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
        .args(["simulate-telemetry", "--url", url])
        .args(extra)
        .env_remove("FEEDTRACK_TOKEN")
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn simulate_telemetry_reports_refusals_and_fails_when_nothing_is_answered() {
    // A server that refuses every measurement (the wrong token).
    let s = Server::start(&[], &[("FEEDTRACK_TOKEN", "right")]);
    let (code, stdout, stderr) = simulate(
        &s.base,
        &["--token", "wrong", "--duration-s", "3", "--rate-hz", "10"],
    );
    assert_ne!(code, 0, "exit status with nothing answered\n{stderr}");
    assert!(stdout.is_empty(), "{stdout}");
    let refusals: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("unauthorized"))
        .collect();
    assert!(
        !refusals.is_empty() && refusals[0].contains("token"),
        "the server's code and message as they happen:\n{stderr}"
    );
    // ~30 refusals in 3 s, at most a line a second for the same one (+ the last count).
    assert!(
        refusals.len() <= 6,
        "{} lines for one repeated refusal:\n{stderr}",
        refusals.len()
    );
    assert!(stderr.contains("answered 0"), "{stderr}");

    // The right token: answered, exit 0.
    let (code, stdout, stderr) = simulate(
        &s.base,
        &["--token", "right", "--duration-s", "2", "--rate-hz", "10"],
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("deviation"), "{stdout}\n{stderr}");
    assert!(stderr.contains("a simulated dynamic plant"), "{stderr}");
    // The quasi-static plant in wind, with load cells: every deviation a finite number.
    let (code, stdout, stderr) = simulate(
        &s.base,
        &[
            "--token",
            "right",
            "--duration-s",
            "2",
            "--rate-hz",
            "10",
            "--plant",
            "quasi-static",
            "--wind-m-s",
            "8",
            "--tensions",
        ],
    );
    assert_eq!(code, 0, "{stderr}");
    let deviations: Vec<f64> = stdout
        .lines()
        .filter_map(|l| {
            l.split("deviation ")
                .nth(1)?
                .split(' ')
                .next()?
                .parse()
                .ok()
        })
        .collect();
    assert!(!deviations.is_empty(), "{stdout}\n{stderr}");
    assert!(
        deviations.iter().all(|d| d.is_finite() && *d >= 0.0),
        "{stdout}"
    );
    assert!(
        stderr.contains("quasi-static plant") && stderr.contains("wind 8 m/s"),
        "{stderr}"
    );
    // Its numbers are checked before it connects.
    let (code, _, stderr) = simulate(&s.base, &["--wind-m-s=-1", "--duration-s", "1"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("--wind-m-s"), "{stderr}");

    // No server at all.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let (code, _, stderr) = simulate(&format!("http://127.0.0.1:{port}"), &["--duration-s", "1"]);
    assert_ne!(code, 0, "{stderr}");
    assert!(stderr.contains("cannot connect"), "{stderr}");
}
