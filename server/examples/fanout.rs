//! Live-stream load client: N WebSocket subscribers (plus optionally one that never reads) on a
//! running `feedtrack serve`; reports frames per second per client, the frame lag (arrival time
//! minus the frame's `wall_ms`) percentiles, and the server's resident memory.
//!
//! ```text
//! cargo run --release -p feedtrack --example fanout -- ws://127.0.0.1:8080/api/v1/live 500 20 [server-pid] [--silent]
//! ```

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use futures_util::StreamExt;
use tokio_tungstenite::tungstenite::Message;

fn now_ms() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64() * 1e3)
        .unwrap_or(0.0)
}

fn rss_mb(pid: &str) -> Option<f64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let url = args
        .get(1)
        .cloned()
        .unwrap_or_else(|| "ws://127.0.0.1:8080/api/v1/live".into());
    let n: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(500);
    let secs: f64 = args.get(3).and_then(|a| a.parse().ok()).unwrap_or(20.0);
    let pid = args.get(4).filter(|a| !a.starts_with("--")).cloned();
    let silent = args.iter().any(|a| a == "--silent");

    let _silent_client = if silent {
        Some(
            tokio_tungstenite::connect_async(&url)
                .await
                .expect("connect")
                .0,
        )
    } else {
        None
    };
    let warmup = Duration::from_secs(2);
    let start = Instant::now();
    let mut tasks = Vec::with_capacity(n);
    for _ in 0..n {
        let url = url.clone();
        tasks.push(tokio::spawn(async move {
            let (mut ws, _) = tokio_tungstenite::connect_async(&url)
                .await
                .expect("connect");
            let mut lags = Vec::new();
            let end = Instant::now() + warmup + Duration::from_secs_f64(secs);
            let measure_from = Instant::now() + warmup;
            while let Ok(Some(Ok(m))) =
                tokio::time::timeout(end.saturating_duration_since(Instant::now()), ws.next()).await
            {
                if let Message::Text(t) = m {
                    if Instant::now() < measure_from || !t.starts_with("{\"type\":\"frame\"") {
                        continue;
                    }
                    // Cheap field scan: "wall_ms":<number>
                    if let Some(i) = t.find("\"wall_ms\":") {
                        let rest = &t[i + 10..];
                        let j = rest.find([',', '}']).unwrap_or(rest.len());
                        if let Ok(w) = rest[..j].parse::<f64>() {
                            lags.push(now_ms() - w);
                        }
                    }
                }
            }
            lags
        }));
    }
    let mut rss_peak: f64 = 0.0;
    let sampler = pid.clone().map(|pid| {
        tokio::spawn(async move {
            let mut peak: f64 = 0.0;
            loop {
                if let Some(r) = rss_mb(&pid) {
                    peak = peak.max(r);
                }
                tokio::time::sleep(Duration::from_millis(250)).await;
                if start.elapsed() > warmup + Duration::from_secs_f64(secs) {
                    return peak;
                }
            }
        })
    });
    let mut all = Vec::new();
    let mut per_client = Vec::new();
    for t in tasks {
        let lags = t.await.unwrap_or_default();
        per_client.push(lags.len() as f64 / secs);
        all.extend(lags);
    }
    if let Some(s) = sampler {
        rss_peak = s.await.unwrap_or(0.0);
    }
    all.sort_by(|a, b| a.total_cmp(b));
    per_client.sort_by(|a, b| a.total_cmp(b));
    let pct = |v: &[f64], p: f64| {
        if v.is_empty() {
            f64::NAN
        } else {
            v[((v.len() - 1) as f64 * p) as usize]
        }
    };
    println!(
        "{}",
        serde_json::json!({
            "subscribers": n,
            "silent_client": silent,
            "seconds": secs,
            "frames": all.len(),
            "frames_per_s_per_client_min": pct(&per_client, 0.0),
            "frames_per_s_per_client_median": pct(&per_client, 0.5),
            "lag_ms_p50": pct(&all, 0.5),
            "lag_ms_p99": pct(&all, 0.99),
            "lag_ms_max": pct(&all, 1.0),
            "server_rss_mb_peak": if pid.is_some() { Some(rss_peak) } else { None },
        })
    );
}
