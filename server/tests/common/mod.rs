//! Starts the real `feedtrack serve` on an ephemeral port.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Write};
use std::process::{Child, Command, Stdio};

pub struct Server {
    pub child: Child,
    pub base: String,
    pub addr: String,
}

impl Server {
    pub fn start(args: &[&str], env: &[(&str, &str)]) -> Server {
        Server::start_with_stderr(args, env, Stdio::null())
    }

    /// As [`Server::start`], with the server's stderr (its log) sent to `stderr`.
    pub fn start_with_stderr(args: &[&str], env: &[(&str, &str)], stderr: Stdio) -> Server {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_feedtrack"));
        cmd.arg("serve")
            .args(args)
            .env("RUST_LOG", "warn")
            .env_remove("FEEDTRACK_TOKEN")
            .stdout(Stdio::piped())
            .stderr(stderr);
        if !args.contains(&"--bind") {
            cmd.args(["--bind", "127.0.0.1:0"]);
        }
        if !args.contains(&"--data-dir") {
            cmd.args(["--data-dir", ":memory:"]);
        }
        for (k, v) in env {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("start feedtrack serve");
        let stdout = child.stdout.take().unwrap();
        let mut line = String::new();
        BufReader::new(stdout).read_line(&mut line).unwrap();
        let url = line
            .trim()
            .strip_prefix("feedtrack listening on ")
            .unwrap_or_else(|| panic!("unexpected first line: {line:?}"))
            .to_string();
        let addr = url.trim_start_matches("http://").to_string();
        let addr = addr.replace("0.0.0.0", "127.0.0.1");
        Server {
            child,
            base: format!("http://{addr}"),
            addr,
        }
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    pub fn ws_url(&self, query: &str) -> String {
        format!("ws://{}/api/v1/live{}", self.addr, query)
    }

    pub fn terminate(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `feedtrack ARGS` with `stdin`: (exit status, stdout, stderr).
pub fn run(args: &[&str], stdin: &str) -> (i32, String, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

use futures_util::StreamExt;
use serde_json::Value;
use std::time::Duration;
use tokio_tungstenite::tungstenite::Message;

/// A client socket.
pub type Ws =
    tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

pub async fn connect(url: &str) -> Ws {
    tokio_tungstenite::connect_async(url)
        .await
        .expect("connect")
        .0
}

/// Next JSON text message (pings are answered by tungstenite while reading).
pub async fn next_json(ws: &mut Ws) -> Value {
    loop {
        let m = tokio::time::timeout(Duration::from_secs(5), ws.next())
            .await
            .expect("a message within 5 s")
            .expect("open")
            .expect("ok");
        if let Message::Text(t) = m {
            return serde_json::from_str(&t).unwrap();
        }
    }
}

pub async fn next_of(ws: &mut Ws, kind: &str) -> Value {
    loop {
        let v = next_json(ws).await;
        if v["type"] == kind {
            return v;
        }
    }
}

/// Sends a control message and returns the server's `ack` or `error` for it.
pub async fn send(ws: &mut Ws, v: Value) -> Value {
    use futures_util::SinkExt;
    ws.send(Message::Text(v.to_string().into())).await.unwrap();
    loop {
        let r = next_json(ws).await;
        if r["type"] == "ack" || r["type"] == "error" {
            return r;
        }
    }
}

/// The server's `/metrics` text.
pub async fn metrics(s: &Server) -> String {
    reqwest::get(s.url("/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap()
}

/// A source near the zenith of the fast-like site at `at` (right ascension searched at the
/// site's latitude), so a schedule's test does not depend on the hour.
pub fn zenith_source(at: feedtrack_solver::astro::Utc) -> feedtrack_solver::astro::sky::Source {
    use feedtrack_solver::astro::sky;
    let site = feedtrack_solver::fixtures::presets::fast_like()
        .system
        .site
        .unwrap();
    (0..360)
        .map(|ra| sky::Source {
            ra_deg: ra as f64,
            dec_deg: site.latitude_deg,
        })
        .max_by(|a, b| {
            let el = |s: &sky::Source| sky::observe(&site, at, *s, Default::default()).unwrap().1;
            el(a).total_cmp(&el(b))
        })
        .unwrap()
}

/// Milliseconds since the Unix epoch by this machine's clock.
pub fn now_ms() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3
}

/// The peak resident memory of process `pid` (VmHWM), MB.
pub fn peak_rss_mb(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|kb| kb.parse::<f64>().ok())
        .map_or(0.0, |kb| kb / 1024.0)
}

/// CPU time the process has used (user + system), in clock ticks (`/proc/PID/stat`).
pub fn cpu_ticks(pid: u32) -> u64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // The fields after the command name (which may hold spaces) start after its ')'.
    let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line: 12 and 13 after the ')'.
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<u64>().ok()).unwrap_or(0);
    tick(11) + tick(12)
}

/// Waits (at most `limit`) until the process uses less than a tenth of a core over 200 ms:
/// the work a test set going has come to rest (e.g. streams blocked on clients that never
/// read). True when it did.
pub async fn settled(pid: u32, limit: std::time::Duration) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        let a = cpu_ticks(pid);
        tokio::time::sleep(std::time::Duration::from_millis(200)).await;
        // 100 ticks a second: under 2 ticks in 200 ms is under a tenth of a core.
        if cpu_ticks(pid) - a < 2 {
            return true;
        }
    }
    false
}
