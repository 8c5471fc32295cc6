//! The live WebSocket stream against the real server.

mod common;

use std::time::{Duration, Instant};

use common::{Server, Ws, connect, metrics, next_json, next_of, send};
use futures_util::StreamExt;
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

/// Frames received during `secs`.
async fn frames_for(ws: &mut Ws, secs: f64) -> Vec<Value> {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut out = vec![];
    while Instant::now() < end {
        let left = end.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, ws.next()).await {
            Ok(Some(Ok(Message::Text(t)))) => {
                let v: Value = serde_json::from_str(&t).unwrap();
                if v["type"] == "frame" {
                    out.push(v);
                }
            }
            Ok(Some(Ok(_))) => {}
            _ => break,
        }
    }
    out
}

#[tokio::test]
async fn frames_at_the_asked_rate_and_the_controls() {
    // The server's wall clock starts at a fixed instant (test hook): the startup run is the
    // same track whatever the hour the test runs at.
    let s = Server::start(&[], &[("FEEDTRACK_TEST_START_UTC", "2026-12-12T22:00:00Z")]);
    let mut ws = connect(&s.ws_url("")).await;
    let hello = next_json(&mut ws).await;
    assert_eq!(hello["type"], "scenario");
    assert_eq!(hello["preset"], "fast-like");
    assert_eq!(hello["system"]["cables"].as_array().unwrap().len(), 6);
    let f = next_of(&mut ws, "frame").await;
    assert_eq!(f["cables"].as_array().unwrap().len(), 6);
    assert_eq!(f["status"], "ok");
    // By default the cabin tracks the catalogue source best placed now.
    assert_eq!(hello["trajectory"]["type"], "track", "{hello}");
    assert_eq!(
        hello["source"]["name"], "3C 286",
        "the source best placed then"
    );
    assert!(f["sky"]["zenith_deg"].as_f64().unwrap() <= 40.0, "{f}");
    assert!(
        f["utc"].as_str().unwrap().starts_with("2026-12-12T22:00:"),
        "{f}"
    );
    // Default rate 30 Hz.
    let n = frames_for(&mut ws, 2.0).await.len();
    assert!((50..=66).contains(&n), "{n} frames in 2 s at 30 Hz");
    let ack = send(&mut ws, json!({"op": "subscribe", "rate_hz": 10})).await;
    assert_eq!(ack["type"], "ack");
    assert_eq!(ack["clock"]["rate_hz"], 10.0);
    let n = frames_for(&mut ws, 2.0).await.len();
    assert!((16..=23).contains(&n), "{n} frames in 2 s at 10 Hz");
    // Pause: the clock stops.
    let ack = send(&mut ws, json!({"op": "pause"})).await;
    assert_eq!(ack["clock"]["paused"], true);
    // (a frame computed just before the pause may still be on its way)
    let fr: Vec<Value> = frames_for(&mut ws, 0.6)
        .await
        .into_iter()
        .skip_while(|f| f["paused"] != true)
        .collect();
    assert!(fr.len() >= 3);
    assert!(
        fr.iter()
            .all(|f| f["t_s"] == fr[0]["t_s"] && f["paused"] == true)
    );
    // Resume, at 1000×: scenario time runs 1000 times faster than the wall clock. (On the
    // preset's own 80-minute arc: the default track can be short when its source sets soon.)
    let ack = send(&mut ws, json!({"op": "scenario", "preset": "fast-like"})).await;
    assert_eq!(ack["type"], "ack", "{ack}");
    send(&mut ws, json!({"op": "pause"})).await;
    send(&mut ws, json!({"op": "seek", "t_s": 100})).await;
    assert_eq!(
        send(&mut ws, json!({"op": "speed", "factor": 1000})).await["clock"]["speed"],
        1000.0
    );
    let ack = send(&mut ws, json!({"op": "resume"})).await;
    assert_eq!(ack["clock"]["paused"], false);
    let fr: Vec<Value> = frames_for(&mut ws, 1.5)
        .await
        .into_iter()
        .skip_while(|f| f["paused"] == true || f["speed"] != 1000.0)
        .collect();
    // The run loops: measure over the longest stretch without a wrap.
    let t = |f: &Value| f["t_s"].as_f64().unwrap();
    let mut best = (0, 0);
    let mut start = 0;
    for i in 1..fr.len() {
        if t(&fr[i]) < t(&fr[i - 1]) {
            start = i;
        }
        if i - start > best.1 - best.0 {
            best = (start, i);
        }
    }
    assert!(
        best.1 - best.0 >= 10,
        "too few frames without a wrap: {best:?}"
    );
    let (a, b) = (&fr[best.0], &fr[best.1]);
    let rate = (b["t_s"].as_f64().unwrap() - a["t_s"].as_f64().unwrap())
        / ((b["wall_ms"].as_f64().unwrap() - a["wall_ms"].as_f64().unwrap()) / 1000.0);
    assert!((rate - 1000.0).abs() < 100.0, "clock runs at {rate}×");
    assert!(fr[0]["t_s"].as_f64().unwrap() >= 100.0);
    // Bad messages get clear errors.
    let e = send(&mut ws, json!({"op": "speed", "factor": -2})).await;
    assert_eq!(
        (e["type"].as_str(), e["error"]["field"].as_str()),
        (Some("error"), Some("factor"))
    );
    let e = send(&mut ws, json!({"op": "fly"})).await;
    assert_eq!(e["error"]["code"], "invalid_request");
    let e = send(&mut ws, json!({"op": "seek", "t_s": 1e9})).await;
    assert_eq!(e["error"]["field"], "t_s");
    let e = send(&mut ws, json!({"op": "subscribe", "rate_hz": 500})).await;
    assert_eq!(e["error"]["field"], "rate_hz");
}

#[tokio::test]
async fn a_scenario_change_reaches_every_client() {
    let s = Server::start(&[], &[]);
    let mut a = connect(&s.ws_url("")).await;
    let mut b = connect(&s.ws_url("")).await;
    let first = next_json(&mut b).await;
    assert_eq!(first["type"], "scenario");
    let ack = send(&mut a, json!({"op": "scenario", "preset": "paper-3-cable",
        "trajectory": {"type": "circle", "radius_m": 30, "angular_velocity_rad_s": 0.2618, "duration_s": 24, "step_s": 0.1}})).await;
    assert_eq!(ack["type"], "ack", "{ack}");
    let id = ack["clock"]["scenario_id"].as_u64().unwrap();
    let sc = next_of(&mut b, "scenario").await;
    assert_eq!(sc["preset"], "paper-3-cable");
    assert_eq!(sc["scenario_id"].as_u64().unwrap(), id);
    let f = next_of(&mut b, "frame").await;
    assert_eq!(f["scenario_id"].as_u64().unwrap(), id);
    assert_eq!(f["cables"].as_array().unwrap().len(), 3);
    // A bad scenario is refused, naming the field, and changes nothing.
    let e = send(&mut a, json!({"op": "scenario", "preset": "paper-3-cable",
        "trajectory": {"type": "circle", "radius_m": 30, "angular_velocity_rad_s": 0.2618, "duration_s": 24, "step_s": 0}})).await;
    assert_eq!(e["error"]["field"], "trajectory.step_s");
    let e = send(&mut a, json!({"op": "scenario", "preset": "nope"})).await;
    assert_eq!(e["error"]["code"], "not_found");
}

#[tokio::test]
async fn a_client_that_never_reads_is_dropped_and_does_not_slow_the_others() {
    let s = Server::start(&[], &[]);
    let _silent = connect(&s.ws_url("")).await; // never read
    let mut ws = connect(&s.ws_url("")).await;
    // Over the silent client's whole life and its drop, the reader keeps its 30 Hz.
    for second in 0..8 {
        let n = frames_for(&mut ws, 1.0).await.len();
        assert!(n >= 25, "second {second}: {n} frames");
    }
    let m = metrics(&s).await;
    assert!(m.contains("feedtrack_live_dropped_clients_total 1"), "{m}");
    assert!(m.contains("feedtrack_live_subscribers 1"), "{m}");
}

#[tokio::test]
async fn shutdown_closes_sockets_with_a_close_frame() {
    let mut s = Server::start(&[], &[]);
    let mut ws = connect(&s.ws_url("")).await;
    next_of(&mut ws, "frame").await;
    s.terminate();
    let mut code = None;
    while let Ok(Some(m)) = tokio::time::timeout(Duration::from_secs(5), ws.next()).await {
        if let Ok(Message::Close(Some(c))) = m {
            code = Some(u16::from(c.code));
            break;
        }
    }
    assert_eq!(code, Some(1001));
    let status = tokio::task::spawn_blocking(move || s.child.wait().unwrap())
        .await
        .unwrap();
    assert!(status.success());
}

#[tokio::test]
async fn beyond_loopback_changes_need_the_token() {
    let s = Server::start(&["--bind", "0.0.0.0:0"], &[("FEEDTRACK_TOKEN", "s3cret")]);
    let mut anon = connect(&s.ws_url("")).await;
    let e = send(&mut anon, json!({"op": "pause"})).await;
    assert_eq!(e["error"]["code"], "unauthorized");
    // Reads and the client's own rate stay open.
    assert_eq!(
        send(&mut anon, json!({"op": "subscribe", "rate_hz": 5})).await["type"],
        "ack"
    );
    assert_eq!(
        send(&mut anon, json!({"op": "pause", "token": "s3cret"})).await["type"],
        "ack"
    );
    let mut op = connect(&s.ws_url("?token=s3cret")).await;
    assert_eq!(send(&mut op, json!({"op": "resume"})).await["type"], "ack");
    let mut wrong = connect(&s.ws_url("?token=guess")).await;
    assert_eq!(
        send(&mut wrong, json!({"op": "speed", "factor": 2})).await["error"]["code"],
        "unauthorized"
    );
}

#[tokio::test]
async fn a_track_of_a_source_that_is_not_up_is_refused_with_its_next_window_and_startup_restores() {
    use feedtrack_solver::astro::Utc;
    use feedtrack_solver::astro::sky::{Source, sky_pass};
    // Changes 1 ms apart at the least (the 0.5 s limit itself is the engine's unit test).
    let cfg =
        std::env::temp_dir().join(format!("feedtrack-live-quick-{}.toml", std::process::id()));
    std::fs::write(&cfg, "[live]\nchange_every_s = 0.001\n").unwrap();
    let s = Server::start(
        &["--config", cfg.to_str().unwrap()],
        &[("FEEDTRACK_TEST_START_UTC", "2026-12-12T22:00:00Z")],
    );
    let mut a = connect(&s.ws_url("")).await;
    let first = next_of(&mut a, "scenario").await;
    let start = "2026-12-12T22:00:00Z";
    let site = feedtrack_solver::fixtures::presets::fast_like()
        .system
        .site
        .unwrap();
    let from = Utc::parse(start, "t").unwrap();
    // A right ascension below the limit at `start`, up some hours later.
    let ra = (0..360)
        .map(f64::from)
        .find(|&ra| {
            let p = sky_pass(
                &site,
                from,
                Source {
                    ra_deg: ra,
                    dec_deg: 25.0,
                },
                40.0,
                300.0,
                86_400.0,
            );
            p.windows.first().is_some_and(|w| w.0 > 3600.0)
        })
        .unwrap();
    let track = |ra: f64, dec: f64| {
        json!({"op": "scenario", "preset": "fast-like", "trajectory": {"type": "track",
            "source": {"ra_deg": ra, "dec_deg": dec, "name": "X"}, "start_utc": start,
            "duration_s": 3600, "step_s": 1}})
    };
    let e = send(&mut a, track(ra, 25.0)).await;
    assert_eq!(e["type"], "error", "{e}");
    assert_eq!(e["error"]["code"], "not_observable");
    assert_eq!(e["error"]["field"], "trajectory.start_utc");
    let w = &e["error"]["next_window"];
    assert!(w["start_utc"].as_str().unwrap() > start, "{e}");
    assert!(
        w["end_utc"].as_str().unwrap() > w["start_utc"].as_str().unwrap(),
        "{e}"
    );
    // Never within the limit (Dec −80° at latitude 25.6°): refused, no window to offer.
    let e = send(&mut a, track(ra, -80.0)).await;
    assert_eq!(e["error"]["code"], "not_observable", "{e}");
    assert!(e["error"].get("next_window").is_none(), "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("next 24 h"),
        "{e}"
    );
    // Started in its window: run, with the source and its pass in the scenario message.
    let mut ok = track(ra, 25.0);
    ok["trajectory"]["start_utc"] = w["start_utc"].clone();
    let ack = send(&mut a, ok).await;
    assert_eq!(ack["type"], "ack", "{ack}");
    let sc = next_of(&mut a, "scenario").await;
    assert_eq!(sc["source"]["name"], "X");
    assert_eq!(sc["source"]["pass"].as_array().unwrap().len(), 289);
    // Back to the startup run (its scenario is the server's first, rebuilt).
    let ack = send(&mut a, json!({"op": "startup"})).await;
    assert_eq!(ack["type"], "ack", "{ack}");
    let sc = next_of(&mut a, "scenario").await;
    assert_eq!(sc["preset"], first["preset"]);
    assert_eq!(sc["trajectory"]["type"], first["trajectory"]["type"]);
    assert_eq!(sc["source"].is_null(), first["source"].is_null());
}

#[tokio::test]
async fn a_flood_of_startup_ops_changes_the_run_once_and_frames_go_on() {
    // An attacker's flood (kept): startup ops from several sockets, as fast as the budget
    // allows. One change per 0.5 s; the rest are refused before any sky is looked at, and a
    // passive client keeps getting frames.
    // (A fixed start instant: the startup run's source is looked up in the same sky whatever
    // the hour.)
    let s = Server::start(&[], &[("FEEDTRACK_TEST_START_UTC", "2026-12-12T22:00:00Z")]);
    let mut passive = connect(&s.ws_url("")).await;
    let mut socks = Vec::new();
    for _ in 0..4 {
        socks.push(connect(&s.ws_url("")).await);
    }
    let t0 = Instant::now();
    let (mut acks, mut limited) = (0, 0);
    for _ in 0..10 {
        for ws in socks.iter_mut() {
            let r = send(ws, json!({"op": "startup"})).await;
            match r["type"].as_str() {
                Some("ack") => acks += 1,
                _ if r["error"]["code"] == "rate_limited" => limited += 1,
                _ => panic!("{r}"),
            }
        }
    }
    let spent = t0.elapsed().as_secs_f64();
    assert!(
        acks >= 1 && acks as f64 <= 1.0 + spent / 0.5,
        "{acks} changes in {spent} s"
    );
    assert_eq!(acks + limited, 40);
    // Frames still flow to the passive client, each within a second of the last.
    let mut last = Instant::now();
    for _ in 0..30 {
        next_of(&mut passive, "frame").await;
        assert!(last.elapsed() < Duration::from_secs(1), "frames stalled");
        last = Instant::now();
    }
}

#[tokio::test]
async fn a_message_that_does_not_parse_is_answered_as_the_op_it_meant() {
    // (Noticed in an attacker's probe: `{"op":"speed","factor":"x"}` came back without `op`.)
    let s = Server::start(&[], &[]);
    let mut ws = connect(&s.ws_url("")).await;
    let e = send(&mut ws, json!({"op": "speed", "factor": "x"})).await;
    assert_eq!(
        (e["type"].as_str(), e["op"].as_str()),
        (Some("error"), Some("speed")),
        "{e}"
    );
    assert_eq!(e["error"]["code"], "invalid_request");
    let e = send(
        &mut ws,
        json!({"op": "telemetry", "utc": "2026-12-12T22:00:00Z"}),
    )
    .await;
    assert_eq!(e["op"], "telemetry", "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains("unstretched_lengths_m"),
        "{e}"
    );
    let e = send(&mut ws, json!({"nope": 1})).await;
    assert!(e["op"].is_null(), "{e}");
}

#[tokio::test]
async fn a_control_message_missing_a_field_names_it() {
    let s = Server::start(&[], &[]);
    let mut ws = connect(&s.ws_url("")).await;
    for (msg, field) in [
        (json!({"op": "seek"}), "t_s"),
        (json!({"op": "speed"}), "factor"),
        (
            json!({"op": "telemetry", "utc": "2026-12-12T22:00:00Z"}),
            "unstretched_lengths_m",
        ),
        (json!({"factor": 2}), "op"),
    ] {
        let e = send(&mut ws, msg.clone()).await;
        assert_eq!(e["type"], "error", "{msg}: {e}");
        assert_eq!(e["error"]["code"], "invalid_request", "{msg}: {e}");
        assert_eq!(e["error"]["field"], field, "{msg}: {e}");
    }
}
