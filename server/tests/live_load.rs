//! One client cannot stall the live stream: fifty sockets, each within its control-message
//! budget, sending telemetry with no equilibrium or tracks to be built, while a passive viewer
//! keeps its frame rate. (A load property, measured on the frames' arrival: no sleeping to
//! wait for a limit.)

mod common;

use std::time::{Duration, Instant};

use common::{Server, Ws, connect};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use tokio_tungstenite::tungstenite::Message;

/// Frame arrival instants of `ws` during `secs`.
async fn arrivals(ws: &mut Ws, secs: f64) -> Vec<Instant> {
    let end = Instant::now() + Duration::from_secs_f64(secs);
    let mut out = vec![];
    while Instant::now() < end {
        let left = end.saturating_duration_since(Instant::now());
        match tokio::time::timeout(left, ws.next()).await {
            Ok(Some(Ok(Message::Text(t)))) if t.contains("\"type\":\"frame\"") => {
                out.push(Instant::now())
            }
            Ok(Some(Ok(_))) => {}
            _ => break,
        }
    }
    out
}

/// Starts `n` sockets that each send `msg(k)` 20 times a second (the default budget) and
/// read whatever comes back, until the returned handles are aborted.
async fn flood(
    s: &Server,
    n: usize,
    msg: impl Fn(usize) -> Value + Send + Sync + Clone + 'static,
) -> Vec<tokio::task::JoinHandle<()>> {
    let mut handles = vec![];
    for k in 0..n {
        let ws = connect(&s.ws_url("")).await;
        let msg = msg.clone();
        handles.push(tokio::spawn(async move {
            let (mut tx, mut rx) = ws.split();
            let reader = tokio::spawn(async move { while let Some(Ok(_)) = rx.next().await {} });
            let mut tick = tokio::time::interval(Duration::from_millis(50));
            for i in 0.. {
                tick.tick().await;
                let m = msg(k * 100_000 + i);
                if tx.send(Message::Text(m.to_string().into())).await.is_err() {
                    break;
                }
            }
            reader.abort();
        }));
    }
    handles
}

fn assert_smooth(what: &str, t: &[Instant], secs: f64) {
    let fps = t.len() as f64 / secs;
    let gap = t
        .windows(2)
        .map(|w| w[1].duration_since(w[0]).as_secs_f64())
        .fold(0.0, f64::max);
    eprintln!("{what}: {fps:.1} fps, largest gap {gap:.3} s");
    assert!(fps >= 25.0, "{what}: the viewer got {fps:.1} fps");
    assert!(gap <= 0.5, "{what}: a {gap:.3} s gap between frames");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fifty_sockets_of_unsolvable_telemetry_or_tracks_do_not_slow_a_viewer() {
    let s = Server::start(&[], &[]);
    let mut viewer = connect(&s.ws_url("")).await;
    arrivals(&mut viewer, 0.5).await;

    // Lengths that hold no equilibrium (found by a random search of `feedtrack solve
    // forward`): each is a cold forward solve that runs to its iteration limit, then again
    // from the commanded pose.
    const NONE: [[f64; 6]; 6] = [
        [1.263, 165.277, 97402.775, 3.115, 1.03, 39615.603],
        [265.082, 1.825, 183.155, 0.063, 19604.099, 2.106],
        [233.518, 371.028, 2.191, 0.597, 38505.722, 0.021],
        [141.429, 1.549, 191.649, 1.608, 0.278, 53324.557],
        [118.241, 54103.545, 0.351, 1.259, 4.273, 4.562],
        [4.078, 257.114, 310.875, 339.073, 2.323, 0.146],
    ];
    let telemetry = flood(&s, 50, |i| {
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64();
        json!({"op": "telemetry", "utc": feedtrack_solver::astro::Utc::from_unix_ms(now * 1e3 - 1000.0).to_iso(),
               "unstretched_lengths_m": NONE[i % NONE.len()]})
    })
    .await;
    let t = arrivals(&mut viewer, 4.0).await;
    for h in telemetry {
        h.abort();
    }
    assert_smooth("telemetry flood", &t, 4.0);

    // Tracks to be built: each looks at its source's sky before it can be refused or run.
    let tracks = flood(&s, 50, |i| {
        json!({"op": "scenario", "preset": "fast-like", "trajectory": {
            "type": "track", "source": {"ra_deg": (i % 360) as f64, "dec_deg": 25.0},
            "start_utc": "2026-06-01T12:00:00Z", "duration_s": 600, "step_s": 1}})
    })
    .await;
    let t = arrivals(&mut viewer, 4.0).await;
    for h in tracks {
        h.abort();
    }
    assert_smooth("track flood", &t, 4.0);

    // Sixteen clients fetching 0.5° workspace maps (10 MB of JSON each) back to back: solved
    // and encoded on the pool, written in pieces (an attacker's probe: encoded on the async
    // workers they gave the viewer 16 fps with 1.2 s gaps).
    let url = s.url("/api/v1/presets/fast-like/workspace?azimuth_step_deg=0.5&zenith_step_deg=0.5");
    let maps: Vec<_> = (0..16)
        .map(|_| {
            let url = url.clone();
            tokio::spawn(async move {
                let c = reqwest::Client::new();
                loop {
                    if let Ok(r) = c.get(&url).send().await {
                        let _ = r.bytes().await;
                    }
                }
            })
        })
        .collect();
    let t = arrivals(&mut viewer, 5.0).await;
    for h in maps {
        h.abort();
    }
    assert_smooth("workspace maps", &t, 5.0);
}
