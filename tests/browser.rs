//! The viewer in headless Chromium (Debian `chromium` + `chromedriver`), for WebGL2 and WebGPU,
//! live and offline: frames drawn without error, the scene's pixels on screen (not a black
//! canvas), pause and play, no API request offline, live readouts equal to the server's frame,
//! and the in-page solver bench beside the native one.
//!
//! Needs the built site (`cargo xtask dist`; `cargo xtask test` does it). Set
//! `FEEDTRACK_SKIP_BROWSER=1` to skip where Chromium is not installed.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use fantoccini::{Client, ClientBuilder, Locator};
use feedtrack::serve::{self, config};
use futures_util::StreamExt;
use serde_json::{Value, json};

#[path = "console.rs"]
mod console;
#[path = "simulate.rs"]
mod simulate;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

struct Driver(Child, u16);

impl Drop for Driver {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn chromedriver() -> Driver {
    let port = free_port();
    let child = Command::new("chromedriver")
        .arg(format!("--port={port}"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect(
            "chromedriver not found: install Debian's chromium and chromium-driver (see README)",
        );
    Driver(child, port)
}

const COMMON: [&str; 10] = [
    "--headless",
    "--no-sandbox",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-quic",
    "--disable-dev-shm-usage",
    "--window-size=1400,1000",
    "--hide-scrollbars",
];

async fn session(driver: &Driver, backend: &str) -> Client {
    let profile = std::env::temp_dir().join(format!(
        "feedtrack-chrome-{}-{}",
        std::process::id(),
        free_port()
    ));
    let mut args: Vec<String> = COMMON.iter().map(|s| s.to_string()).collect();
    args.push(format!("--user-data-dir={}", profile.display()));
    if backend == "webgpu" {
        // All four are needed, else WebGPU "works" and the canvas stays black.
        args.extend(
            [
                "--enable-unsafe-webgpu",
                "--enable-features=Vulkan",
                "--use-vulkan=swiftshader",
                "--use-angle=swiftshader",
            ]
            .map(String::from),
        );
    } else {
        args.extend(["--use-angle=swiftshader", "--enable-unsafe-swiftshader"].map(String::from));
    }
    let mut caps = serde_json::Map::new();
    caps.insert(
        "goog:chromeOptions".into(),
        json!({"binary": "/usr/bin/chromium", "args": args}),
    );
    let url = format!("http://127.0.0.1:{}", driver.1);
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match ClientBuilder::new(hyper_util::client::legacy::connect::HttpConnector::new())
            .capabilities(caps.clone())
            .connect(&url)
            .await
        {
            Ok(c) => return c,
            Err(e) if Instant::now() < deadline => {
                let _ = e;
                tokio::time::sleep(Duration::from_millis(300)).await;
            }
            Err(e) => panic!("cannot open a Chromium session: {e}"),
        }
    }
}

async fn js(c: &Client, script: &str) -> Value {
    c.execute(script, vec![]).await.unwrap()
}

async fn status(c: &Client) -> Value {
    js(c, "const s = document.getElementById('status'); return {frames: +s.dataset.frames, error: s.dataset.error, backend: s.dataset.backend, mode: s.dataset.mode, text: s.textContent};").await
}

async fn wait_frames(c: &Client, n: f64) -> Value {
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let s = status(c).await;
        if !s["error"].as_str().unwrap_or("").is_empty() {
            panic!("page error: {s}");
        }
        if s["frames"].as_f64().unwrap_or(0.0) > n
            && c.execute("return window.feedtrack.frame !== null", vec![])
                .await
                .unwrap()
                == json!(true)
        {
            return s;
        }
        assert!(
            Instant::now() < deadline,
            "fewer than {n} frames after 60 s: {s}"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// A PNG's width, height and RGB pixels.
pub(crate) fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::io::Cursor::new(bytes));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(ch)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, px)
}

/// Pixel checks of the canvas: not black or empty, the background, and cable colours.
fn check_pixels(png_bytes: &[u8], label: &str) {
    let (_, _, px) = decode_png(png_bytes);
    let n = px.len() as f64;
    let black = px.iter().filter(|p| p.iter().all(|&c| c < 8)).count() as f64 / n;
    let background = px
        .iter()
        .filter(|p| {
            (p[0] as i32 - 0x16).abs() < 6
                && (p[1] as i32 - 0x20).abs() < 6
                && (p[2] as i32 - 0x2e).abs() < 6
        })
        .count() as f64
        / n;
    // Cables and the cap: saturated colours (the tension and margin maps), not greys.
    let cable = px
        .iter()
        .filter(|p| {
            let hi = p.iter().copied().max().unwrap_or(0) as i32;
            let lo = p.iter().copied().min().unwrap_or(0) as i32;
            hi - lo > 90
        })
        .count();
    let mut distinct: Vec<[u8; 3]> = px
        .iter()
        .map(|p| [p[0] & 0xf0, p[1] & 0xf0, p[2] & 0xf0])
        .collect();
    distinct.sort();
    distinct.dedup();
    assert!(black < 0.05, "{label}: {:.0} % black", black * 100.0);
    assert!(
        background > 0.2,
        "{label}: background only {:.0} %",
        background * 100.0
    );
    assert!(
        cable > 300,
        "{label}: only {cable} saturated (cable or cap) pixels"
    );
    assert!(
        distinct.len() > 40,
        "{label}: only {} colours",
        distinct.len()
    );
}

async fn t_s(c: &Client) -> f64 {
    js(c, "return window.feedtrack.t_s").await.as_f64().unwrap()
}

async fn wait_for(c: &Client, script: &str, what: &str) {
    wait_within(c, script, what, 20, "return null").await;
}

/// Polls `script` until it returns true, for at most `secs`; on a timeout the failure shows
/// what `context` (a script) returns.
async fn wait_within(c: &Client, script: &str, what: &str, secs: u64, context: &str) {
    let deadline = Instant::now() + Duration::from_secs(secs);
    while js(c, script).await != json!(true) {
        if Instant::now() >= deadline {
            let ctx = js(c, context).await;
            panic!("timed out waiting for {what}: {ctx}");
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
}

async fn click(c: &Client, id: &str) {
    c.find(Locator::Id(id))
        .await
        .unwrap()
        .click()
        .await
        .unwrap();
}

async fn pause_and_play(c: &Client, label: &str) {
    click(c, "play").await;
    wait_for(
        c,
        "return window.feedtrack.paused === true",
        "the pause to show",
    )
    .await;
    let a = t_s(c).await;
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let b = t_s(c).await;
    assert_eq!(a, b, "{label}: clock moved while paused");
    assert_eq!(
        js(c, "return document.getElementById('play').textContent").await,
        "Play"
    );
    click(c, "play").await;
    wait_for(
        c,
        "return window.feedtrack.paused === false",
        "play to show",
    )
    .await;
    let script = format!("return window.feedtrack.t_s > {b}");
    wait_for(c, &script, "the clock to move again").await;
    let d = t_s(c).await;
    assert!(d > b, "{label}: clock did not resume ({b} → {d})");
}

async fn api_requests(base: &str) -> f64 {
    let m = reqwest::get(format!("{base}/metrics"))
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    m.lines()
        .filter(|l| l.starts_with("feedtrack_http_requests_total{route=\"/api/v1"))
        .filter_map(|l| l.rsplit(' ').next()?.parse::<f64>().ok())
        .sum()
}

/// JSON equality with numbers compared as f64 (JavaScript writes 0.0 as 0).
fn same_numbers(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_numbers(p, q))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| same_numbers(v, w)))
        }
        _ => a == b,
    }
}

/// Latest frame from our own live client (the server's frame).
async fn server_frame(addr: &str) -> Value {
    let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/live"))
        .await
        .unwrap();
    loop {
        let m = ws.next().await.unwrap().unwrap();
        if let tokio_tungstenite::tungstenite::Message::Text(t) = m {
            let v: Value = serde_json::from_str(&t).unwrap();
            if v["type"] == "frame" {
                return v;
            }
        }
    }
}

/// One browser at a time: the tests of this file run one after the other (two Chromium
/// processes on two cores would make each one's timings meaningless).
static ONE_BROWSER: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// The browser tests' server (in process, on the built site) and a ChromeDriver; `None`
/// when FEEDTRACK_SKIP_BROWSER=1.
async fn browser_env() -> Option<(serve::Running, String, Driver)> {
    if std::env::var("FEEDTRACK_SKIP_BROWSER").is_ok_and(|v| v == "1") {
        eprintln!("FEEDTRACK_SKIP_BROWSER=1: browser tests skipped");
        return None;
    }
    let static_dir = root().join("static");
    assert!(
        static_dir.join("pkg/feedtrack_web_bg.wasm").exists(),
        "the viewer is not built: run `cargo xtask dist` (or `cargo xtask test`)"
    );
    let cfg = config::load(
        None,
        Some("127.0.0.1:0".parse().unwrap()),
        Some(static_dir),
        Some(":memory:".into()),
    )
    .unwrap();
    let server = serve::start(cfg).await.unwrap();
    let base = format!("http://{}", server.addr);
    Some((server, base, chromedriver()))
}

/// The viewer in one backend and mode: first frame, pixels, pause/play, the plan timeline,
/// the offline page's independence from the API (and its bench) or the live page's agreement
/// with the server's frame, and the console's checks.
async fn viewer(backend: &str, mode: &str) {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    let label = format!("{backend}/{mode}");
    let c = session(&driver, backend).await;
    let before = api_requests(&base).await;
    let t0 = Instant::now();
    c.goto(&format!("{base}/?backend={backend}&mode={mode}"))
        .await
        .unwrap();
    let s = wait_frames(&c, 30.0).await;
    let first = js(&c, "return window.feedtrack.first_frame_ms")
        .await
        .as_f64()
        .unwrap();
    eprintln!(
        "{label}: first frame {first:.0} ms after navigation start; 30 frames after {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    // 2 s is the target (0.5–1.5 s measured here); allow for a loaded CI machine.
    assert!(first < 4000.0, "{label}: first frame after {first} ms");
    // The static scene is drawn from the scenario message's data (path, tension range, cap
    // map), computed once by the server (live) or the page's own run (offline).
    let scn = js(
        &c,
        "const m = window.feedtrack.scenario; const d = m.scene || {}; \
         return [window.feedtrack.scenario_cpu_ms, !!m.scene, (d.path_m || []).length, \
         d.cap ? d.cap.feasible.length : 0, !!m.system.reflector, \
         window.feedtrack.static_scene_cpu_ms]",
    )
    .await;
    eprintln!(
        "{label}: scenario message taken in {:.2} ms, its static scene built in {:.2} ms ({} path \
         points, {} cap points, from its data)",
        scn[0].as_f64().unwrap(),
        scn[5].as_f64().unwrap(),
        scn[2],
        scn[3]
    );
    assert_eq!(
        scn[1], true,
        "{label}: the scenario message carries its scene"
    );
    assert!(scn[2].as_u64().unwrap() > 1, "{label}: a planned path");
    if scn[4] == true {
        assert!(scn[3].as_u64().unwrap() > 0, "{label}: the cap's map");
    }
    assert_eq!(
        s["backend"],
        if backend == "webgpu" {
            "webgpu"
        } else {
            "webgl2"
        },
        "{label}"
    );
    assert_eq!(s["mode"], mode, "{label}");
    // Let the first frames settle, then look at the pixels of the canvas.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let shot = c
        .find(Locator::Id("canvas"))
        .await
        .unwrap()
        .screenshot()
        .await
        .unwrap();
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS") {
        let page = c.screenshot().await.unwrap();
        std::fs::write(Path::new(&dir).join(format!("{backend}-{mode}.png")), page).unwrap();
    }
    check_pixels(&shot, &label);
    console::home_view_checks(&c, &label).await;
    pause_and_play(&c, &label).await;
    // The plan timeline: the default plan's observations (sources up now, each checked
    // before running) and the slews between them, warnings marked.
    js(&c, "document.getElementById('plan-box').open = true; document.getElementById('plan-run').click(); return true").await;
    wait_for(&c, "return !!(window.feedtrack.plan && document.querySelectorAll('#plan-timeline .item').length === window.feedtrack.plan.items.length)", "the plan timeline").await;
    console::plan_checks(&c, &label).await;
    let marks = js(&c, "return [document.querySelectorAll('#plan-timeline .mark').length, window.feedtrack.plan.items.reduce((n, it) => n + it.warnings.length, 0)]").await;
    assert_eq!(
        marks[0], marks[1],
        "{label}: every warning marked on the timeline"
    );
    let cpu = js(
        &c,
        "return [window.feedtrack.frame_cpu_ms, window.feedtrack.draw_cpu_ms]",
    )
    .await;
    eprintln!(
        "{label}: CPU per frame: solve + curves + upload {:.3} ms, draw call {:.3} ms (software GPU)",
        cpu[0].as_f64().unwrap(),
        cpu[1].as_f64().unwrap()
    );
    if mode == "offline" {
        // No request of the page reached the API.
        let names = js(
            &c,
            "return performance.getEntriesByType('resource').map(e => e.name)",
        )
        .await;
        let hits: Vec<&Value> = names
            .as_array()
            .unwrap()
            .iter()
            .filter(|n| n.as_str().unwrap().contains("/api/v1"))
            .collect();
        assert!(hits.is_empty(), "{label}: {hits:?}");
        assert_eq!(
            api_requests(&base).await,
            before,
            "{label}: the server saw API requests"
        );
        if backend == "webgl" {
            // The solver bench in the page, beside the native one (same case).
            let wasm = js(
                &c,
                "return window.feedtrack.runBench('fast-like-inverse', 2.0)",
            )
            .await;
            let origin = Instant::now();
            let mut clock = move || origin.elapsed().as_secs_f64();
            let native =
                feedtrack_solver::fixtures::bench::run_case("fast-like-inverse", 2.0, &mut clock)
                    .unwrap();
            let w = wasm["solves_per_s"].as_f64().unwrap_or(0.0);
            eprintln!(
                "bench fast-like-inverse: wasm {w:.0} solves/s, native {:.0} solves/s, wasm/native {:.2}",
                native.solves_per_s,
                w / native.solves_per_s
            );
            assert!(w > 0.0);
        }
    } else {
        // Pause the run so the page and our own client see the same frame, then compare.
        js(&c, "document.getElementById('play').click(); return true").await;
        wait_for(&c, "return window.feedtrack.paused === true", "the pause").await;
        tokio::time::sleep(Duration::from_millis(500)).await;
        let page = js(&c, "return window.feedtrack.frame").await;
        let ours = server_frame(&server.addr.to_string()).await;
        assert_eq!(
            page["t_s"], ours["t_s"],
            "{label}: page and server at different times"
        );
        assert!(
            same_numbers(&page["cables"], &ours["cables"]),
            "{label}: page frame differs from the server's:\n{}\n{}",
            page["cables"],
            ours["cables"]
        );
        let row = js(
            &c,
            "return [...document.querySelectorAll('#cable-1 td')].map(td => td.textContent)",
        )
        .await;
        let c1 = &ours["cables"][0];
        assert_eq!(
            row[1],
            format!("{:.3}", c1["unstretched_length_m"].as_f64().unwrap()),
            "{label}: L0 readout"
        );
        assert_eq!(
            row[4],
            format!("{:.2}", c1["tension_anchor_n"].as_f64().unwrap() / 1000.0),
            "{label}: tension readout"
        );
        // The frame's azimuth is from +x (east) counter-clockwise; the table's the compass's.
        assert_eq!(
            row[7],
            format!(
                "{:.2}",
                (90.0 - c1["anchor_azimuth_deg"].as_f64().unwrap()).rem_euclid(360.0)
            ),
            "{label}: azimuth readout (compass)"
        );
        js(&c, "document.getElementById('play').click(); return true").await;
        tokio::time::sleep(Duration::from_millis(300)).await;
    }
    console::console_checks(&c, &label, mode, &base).await;
    c.close().await.unwrap();
    server.shutdown.cancel();
    let _ = server.task.await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn viewer_webgl_offline() {
    viewer("webgl", "offline").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn viewer_webgl_live() {
    viewer("webgl", "live").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn viewer_webgpu_offline() {
    viewer("webgpu", "offline").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn viewer_webgpu_live() {
    viewer("webgpu", "live").await;
}

/// A simulation computed by the server, played back in the live page.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn simulation_playback_live() {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    simulate::playback(&driver, &base, "live").await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

/// A simulation computed in the page (wasm, no server), played back the same way.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn simulation_playback_offline() {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    simulate::playback(&driver, &base, "offline").await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

async fn now_mode_in_the_live_page(backend: &str) {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    now_mode_in_the_page(&driver, &base, &server.addr.to_string(), backend).await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn now_mode_in_the_live_page_webgl() {
    now_mode_in_the_live_page("webgl").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn now_mode_in_the_live_page_webgpu() {
    now_mode_in_the_live_page("webgpu").await;
}

async fn parked_item_in_the_live_page(backend: &str) {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    parked_item_in_the_page(&driver, &base, backend).await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parked_item_in_the_live_page_webgl() {
    parked_item_in_the_live_page("webgl").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn parked_item_in_the_live_page_webgpu() {
    parked_item_in_the_live_page("webgpu").await;
}

/// The plan editor's predicted feed error per row (issues 22/23), in each backend.
async fn plan_prediction_in_the_live_page(backend: &str) {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    console::plan_prediction(&driver, &base, backend).await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

/// A closed loop computed by the server, played back with its commanded pose and feed error.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn closed_loop_playback_live() {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, base, driver)) = browser_env().await else {
        return;
    };
    simulate::closed_loop_playback(&driver, &base, "webgl").await;
    server.shutdown.cancel();
    let _ = server.task.await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plan_prediction_webgl() {
    plan_prediction_in_the_live_page("webgl").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plan_prediction_webgpu() {
    plan_prediction_in_the_live_page("webgpu").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_and_reconnect_webgl() {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, _, driver)) = browser_env().await else {
        return;
    };
    server.shutdown.cancel();
    let _ = server.task.await;
    console::stale_and_reconnect(&driver, "webgl").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stale_and_reconnect_webgpu() {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, _, driver)) = browser_env().await else {
        return;
    };
    server.shutdown.cancel();
    let _ = server.task.await;
    console::stale_and_reconnect(&driver, "webgpu").await;
}

/// Pixels of the ghost cabin's colour (scene::GHOST, sRGB ≈ (255, 115, 191)).
fn ghost_pixels(png_bytes: &[u8]) -> usize {
    decode_png(png_bytes)
        .2
        .iter()
        .filter(|p| p[0] > 225 && (80..160).contains(&p[1]) && (150..225).contains(&p[2]))
        .count()
}

/// A source passing near the zenith now (so the schedule is observable at any hour).
fn zenith_plan() -> Value {
    use feedtrack_solver::astro::Utc;
    use feedtrack_solver::astro::sky::{self};
    let now_ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3;
    let now = Utc::from_unix_ms(now_ms);
    let site = feedtrack_solver::fixtures::presets::fast_like()
        .system
        .site
        .unwrap();
    let el = |ra: f64| {
        let src = sky::Source {
            ra_deg: ra,
            dec_deg: site.latitude_deg,
        };
        sky::observe(&site, now, src, Default::default()).unwrap().1
    };
    let ra = (0..360)
        .map(f64::from)
        .max_by(|a, b| el(*a).total_cmp(&el(*b)))
        .unwrap();
    let obs = |name: &str, from_s: f64, dur: f64| {
        json!({"source": {"ra_deg": ra, "dec_deg": site.latitude_deg, "name": name},
               "start_utc": now.plus_seconds(from_s).to_iso(), "duration_s": dur})
    };
    json!({"name": "browser test", "plan": {"preset": "fast-like", "step_s": 10,
           "observations": [obs("First", -60.0, 600.0), obs("Second", 900.0, 600.0)]}})
}

/// The live page in now mode: the badge, the source, the timeline, the measured ghost, and
/// the Now / Replay buttons.
async fn now_mode_in_the_page(driver: &Driver, base: &str, addr: &str, backend: &str) {
    let c = session(driver, backend).await;
    c.goto(&format!("{base}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    let badge =
        "const b = document.getElementById('mode-badge'); return [b.dataset.mode, b.textContent]";
    let b = js(&c, badge).await;
    assert_eq!(b[0], "replay", "{b}");
    assert!(b[1].as_str().unwrap().starts_with("REPLAY ×"), "{b}");
    let http = reqwest::Client::new();
    let created: Value = http
        .post(format!("{base}/api/v1/schedules"))
        .json(&zenith_plan())
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let id = created["id"].as_i64().expect("stored");
    let r = http
        .post(format!("{base}/api/v1/schedules/{id}/activate"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'now'",
        "NOW",
    )
    .await;
    let b = js(&c, badge).await;
    assert_eq!(b[1], "NOW", "{b}");
    wait_for(
        &c,
        "return document.getElementById('now-source').dataset.source === 'First'",
        "the source's name",
    )
    .await;
    let text = js(&c, "return [document.getElementById('now-source').textContent, document.getElementById('now-next').textContent, document.getElementById('play').disabled]").await;
    assert!(text[0].as_str().unwrap().contains("First"), "{text}");
    assert!(
        text[1].as_str().unwrap().starts_with("next item in"),
        "{text}"
    );
    assert_eq!(text[2], true, "replay controls are disabled in now mode");
    // Follow the cabin and come closer, then measure: the ghost ring appears.
    js(&c, "const cv = document.getElementById('canvas'); cv.dispatchEvent(new MouseEvent('dblclick', {bubbles: true})); for (let i = 0; i < 12; i++) cv.dispatchEvent(new WheelEvent('wheel', {deltaY: -120, bubbles: true, cancelable: true})); return true").await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    let canvas = || async {
        c.find(Locator::Id("canvas"))
            .await
            .unwrap()
            .screenshot()
            .await
            .unwrap()
    };
    let before = ghost_pixels(&canvas().await);
    assert_eq!(
        js(
            &c,
            "return document.getElementById('measured').dataset.state"
        )
        .await,
        "none"
    );
    let f = server_frame(addr).await;
    let lengths: Vec<f64> = f["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect();
    let r = http
        .post(format!("{base}/api/v1/telemetry"))
        .json(&json!({"utc": f["utc"], "unstretched_lengths_m": lengths}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    wait_for(
        &c,
        "return document.getElementById('measured').dataset.state === 'fresh'",
        "the measured readout",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let shot = canvas().await;
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS") {
        std::fs::write(
            Path::new(&dir).join("now-mode.png"),
            c.screenshot().await.unwrap(),
        )
        .unwrap();
    }
    let after = ghost_pixels(&shot);
    eprintln!("now mode: ghost-coloured pixels {before} before telemetry, {after} after");
    assert!(
        after > before + 30,
        "the ghost cabin is not drawn ({before} → {after} pixels)"
    );
    let m = js(&c, "return document.getElementById('measured').textContent").await;
    assert!(m.as_str().unwrap().contains("deviation"), "{m}");
    // No telemetry for a few seconds: said so.
    wait_for(
        &c,
        "return document.getElementById('measured').dataset.state === 'stale'",
        "the stale telemetry note",
    )
    .await;
    assert!(
        js(&c, "return document.getElementById('measured').textContent")
            .await
            .as_str()
            .unwrap()
            .contains("no telemetry for")
    );
    // Replay leaves now mode; Now returns (mode changes: at most one per 0.5 s).
    tokio::time::sleep(Duration::from_millis(700)).await;
    click(&c, "replay").await;
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'replay'",
        "REPLAY",
    )
    .await;
    // In a replay a measurement is compared with the replayed frame while fresh; once the
    // encoders stop it no longer applies: cleared, never a red "no telemetry" alarm.
    let f = server_frame(addr).await;
    let lengths: Vec<f64> = f["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect();
    // Measured now (the encoders' clock is the wall clock, not the replayed instant).
    let wall = feedtrack_solver::astro::Utc::from_unix_ms(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap()
            .as_secs_f64()
            * 1e3,
    );
    let r = http
        .post(format!("{base}/api/v1/telemetry"))
        .json(&json!({"utc": wall.to_iso(), "unstretched_lengths_m": lengths}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    wait_within(
        &c,
        "return document.getElementById('measured').dataset.state === 'fresh'",
        "the measured readout in the replay",
        20,
        "return [document.getElementById('measured').textContent, window.feedtrack.frame.measured]",
    )
    .await;
    wait_within(
        &c,
        "return window.feedtrack.frame.measured && window.feedtrack.frame.measured.age_s > 3.5",
        "the replay's measurement to age",
        20,
        "return window.feedtrack.frame.measured",
    )
    .await;
    let m = js(&c, "const m = document.getElementById('measured'); return [m.dataset.state, m.textContent, m.className]").await;
    assert_eq!(m[0], "none", "a measurement that no longer applies: {m}");
    assert!(!m[1].as_str().unwrap().contains("no telemetry for"), "{m}");
    assert_ne!(m[2], "bad", "{m}");
    tokio::time::sleep(Duration::from_millis(700)).await;
    click(&c, "now").await;
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'now'",
        "NOW again",
    )
    .await;
    // The schedule deleted: REPLAY, and no telemetry alarm left from now mode.
    let r = http
        .delete(format!("{base}/api/v1/schedules/{id}"))
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success(), "{}", r.status());
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'replay'",
        "REPLAY after the deletion",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let m = js(
        &c,
        "const m = document.getElementById('measured'); return [m.dataset.state, m.textContent]",
    )
    .await;
    assert_eq!(m[0], "none", "{m}");
    c.close().await.unwrap();
}

/// A schedule whose first source is beyond the zenith limit now: the panel and the header say
/// parked and until when (never "tracking"), the timeline marks the item in the plan editor's
/// warning colour, and the sky panel draws the source's pass in now mode too.
async fn parked_item_in_the_page(driver: &Driver, base: &str, backend: &str) {
    let c = session(driver, backend).await;
    c.goto(&format!("{base}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    let mut plan = zenith_plan();
    let obs = plan["plan"]["observations"].as_array_mut().unwrap();
    // The first observation's source 180° of RA away: below the horizon now, at any hour.
    let ra = obs[0]["source"]["ra_deg"].as_f64().unwrap();
    obs[0]["source"]["ra_deg"] = json!((ra + 180.0) % 360.0);
    obs[0]["source"]["name"] = json!("Down");
    let http = reqwest::Client::new();
    let r = http
        .post(format!("{base}/api/v1/schedules"))
        .json(&plan)
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 201, "stored with its warnings");
    let created: Value = r.json().await.unwrap();
    let id = created["id"].as_i64().unwrap();
    let r = http
        .post(format!("{base}/api/v1/schedules/{id}/activate"))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status().as_u16(), 200);
    wait_within(
        &c,
        "return document.getElementById('now-source').dataset.parked === 'true'",
        "the parked item said as parked",
        20,
        "return document.getElementById('now-source').textContent",
    )
    .await;
    let v = js(&c, "const t = window.feedtrack.timeline; return [document.getElementById('now-source').textContent, document.getElementById('source-head').textContent, t.map(i => i.ok), new Date(t[0].end_ms).toISOString().slice(11, 16), window.feedtrack.frame.status]").await;
    let panel = v[0].as_str().unwrap();
    let head = v[1].as_str().unwrap();
    assert_eq!(v[4], "not_observable", "{v}");
    assert!(
        panel.starts_with("parked (beyond the zenith limit until ")
            && panel.contains(v[3].as_str().unwrap()),
        "{v}"
    );
    assert!(
        !panel.contains("tracking") && !head.contains("tracking"),
        "{v}"
    );
    assert!(head.starts_with("parked"), "{v}");
    let oks = v[2].as_array().unwrap();
    assert_eq!(oks.first(), Some(&json!(false)), "{v}");
    assert_eq!(oks.last(), Some(&json!(true)), "{v}");
    // The timeline's mark (the plan editor's colour for an item with warnings) and the pass.
    let count = |id: &str, rgb: [u8; 3]| {
        format!(
            "const cv = document.getElementById('{id}'); const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data; let n = 0; for (let i = 0; i < d.length; i += 4) n += Math.abs(d[i] - {}) < 8 && Math.abs(d[i + 1] - {}) < 8 && Math.abs(d[i + 2] - {}) < 8; return n",
            rgb[0], rgb[1], rgb[2]
        )
    };
    // The plots say there is no data, with neither limit lines nor their labels.
    wait_for(
        &c,
        "return (window.feedtrack.plotNoData || '').startsWith('no data — parked')",
        "no data — parked",
    )
    .await;
    let p = js(
        &c,
        "return window.feedtrack.plotLayout().map(p => p.labels.length + p.outNote.length)",
    )
    .await;
    assert_eq!(p, json!([0, 0, 0]), "no limits drawn without data");
    let marked = js(&c, &count("schedule-timeline", [0xc0, 0x40, 0x8a])).await;
    assert!(
        marked.as_f64().unwrap() > 100.0,
        "timeline mark: {marked} pixels"
    );
    let pass = js(&c, &count("sky", [0x5c, 0xc8, 0xff])).await;
    assert!(
        pass.as_f64().unwrap() > 30.0,
        "the pass in now mode: {pass} pixels"
    );
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS") {
        std::fs::write(
            Path::new(&dir).join("now-parked.png"),
            c.screenshot().await.unwrap(),
        )
        .unwrap();
    }
    let r = http
        .delete(format!("{base}/api/v1/schedules/{id}"))
        .send()
        .await
        .unwrap();
    assert!(r.status().is_success());
    c.close().await.unwrap();
}

/// The Schedules panel: the plan editor's plan stored, activated, deactivated and deleted from
/// the page — with the token asked once when the server has one —, "Now" offered only while a
/// schedule is active, an ended schedule not offered for activation, a refusal said in words.
async fn schedules_in_the_page(driver: &Driver, token: Option<&str>, backend: &str) {
    let mut cfg = config::load(
        None,
        Some("127.0.0.1:0".parse().unwrap()),
        Some(root().join("static")),
        Some(":memory:".into()),
    )
    .unwrap();
    cfg.token = token.map(String::from);
    let server = serve::start(cfg).await.unwrap();
    let base = format!("http://{}", server.addr);
    let label = if token.is_some() {
        format!("{backend}/schedules/token")
    } else {
        format!("{backend}/schedules")
    };
    let c = session(driver, backend).await;
    c.goto(&format!("{base}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    js(&c, "window.confirm = () => true; document.getElementById('schedules-box').open = true; return true").await;
    wait_for(
        &c,
        "return Array.isArray(window.feedtrack.schedules)",
        "the list",
    )
    .await;
    let v = js(&c, "return [document.getElementById('now').hidden, window.feedtrack.schedules.length, document.getElementById('sched-empty').hidden]").await;
    assert_eq!(
        v,
        json!([true, 0, false]),
        "{label}: no schedule, no Now: {v}"
    );
    // The plan editor's plan (a source at the zenith now, with the editor's own simulate
    // block) stored under a name.
    let plan = zenith_plan();
    let script = format!(
        "const ta = document.getElementById('plan-request'); const p = {}; p.simulate = JSON.parse(ta.value).simulate; ta.value = JSON.stringify(p); document.getElementById('sched-name').value = 'from the page'; document.getElementById('sched-store').click(); return true",
        serde_json::to_string(&plan["plan"]).unwrap()
    );
    js(&c, &script).await;
    if let Some(t) = token {
        wait_for(
            &c,
            "return !document.getElementById('sched-token').hidden",
            "the token asked",
        )
        .await;
        let s = format!(
            "const i = document.getElementById('sched-token-input'); i.value = {}; document.getElementById('sched-token-use').click(); return true",
            json!(t)
        );
        js(&c, &s).await;
    }
    wait_within(
        &c,
        "return window.feedtrack.schedules.length === 1 && window.feedtrack.schedules[0].name === 'from the page'",
        "the stored schedule in the list",
        30,
        "return [document.getElementById('sched-status').textContent, window.feedtrack.schedules]",
    )
    .await;
    let row = "document.querySelector('#sched-list tbody tr')";
    let v = js(&c, &format!("const r = {row}; return [r.cells[2].textContent, r.cells[3].textContent, [...r.querySelectorAll('button')].map(b => b.textContent), r.cells[4].textContent, r.dataset.verdict, r.dataset.id]")).await;
    assert!(
        v[0].as_str().unwrap().ends_with("UTC"),
        "{label}: the window: {v}"
    );
    assert_eq!(v[1], "none", "{label}: its warnings: {v}");
    assert_eq!(v[2], json!(["Activate", "Delete"]), "{label}: {v}");
    // Its predicted feed error, as its stored report says (the worst observation).
    let stored: Value = reqwest::Client::new()
        .get(format!(
            "{base}/api/v1/schedules/{}",
            v[5].as_str().unwrap()
        ))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let worst = stored["report"]["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|i| {
            i["tracking"]["summary"]["feed_error_mm"]
                .as_object()
                .cloned()
        })
        .max_by(|a, b| {
            a["max"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["max"].as_f64().unwrap())
        })
        .expect("the stored report predicts the feed error");
    let want = format!(
        "max {:.0} mm, RMS {:.1} mm · within 100 mm",
        worst["max"].as_f64().unwrap(),
        worst["rms"].as_f64().unwrap()
    );
    eprintln!("{label}: predicted: {}", v[3]);
    assert_eq!(v[3], want.as_str(), "{label}: {v}");
    assert_eq!(v[4], "within_budget", "{label}: {v}");
    assert_eq!(
        js(
            &c,
            "return getComputedStyle(document.getElementById('sched-token')).display"
        )
        .await,
        "none",
        "{label}: the token field gone once used"
    );
    // Activate: NOW; Replay leaves it and Now is offered; Deactivate: REPLAY, no Now.
    let press = |what: &str| {
        format!(
            "[...{row}.querySelectorAll('button')].find(b => b.textContent === '{what}').click(); return true"
        )
    };
    js(&c, &press("Activate")).await;
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'now'",
        "NOW",
    )
    .await;
    wait_for(
        &c,
        &format!("return {row}.dataset.active === 'true'"),
        "the row active",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(700)).await;
    click(&c, "replay").await;
    wait_within(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'replay' && !document.getElementById('now').hidden",
        "Now offered while active",
        20,
        "return [document.getElementById('mode-badge').dataset.mode, window.feedtrack.scheduleActive, document.getElementById('notice-text').textContent, document.getElementById('sched-status').textContent]",
    )
    .await;
    js(&c, &press("Deactivate")).await;
    wait_for(
        &c,
        &format!(
            "return {row}.dataset.active === 'false' && document.getElementById('now').hidden"
        ),
        "deactivated, no Now",
    )
    .await;
    // An ended schedule: listed as ended, not offered for activation.
    let http = reqwest::Client::new();
    let mut past = zenith_plan();
    past["name"] = json!("yesterday");
    for o in past["plan"]["observations"].as_array_mut().unwrap() {
        let t = feedtrack_solver::astro::Utc::parse(o["start_utc"].as_str().unwrap(), "t").unwrap();
        o["start_utc"] = json!(t.plus_seconds(-86400.0).to_iso());
    }
    let mut req = http.post(format!("{base}/api/v1/schedules")).json(&past);
    if let Some(t) = token {
        req = req.bearer_auth(t);
    }
    assert_eq!(req.send().await.unwrap().status().as_u16(), 201);
    js(
        &c,
        "document.getElementById('sched-prev').click(); return true",
    )
    .await;
    wait_within(
        &c,
        "return window.feedtrack.schedules.length === 2",
        "two schedules",
        20,
        "return window.feedtrack.schedules",
    )
    .await;
    let v = js(&c, &format!("const r = {row}; return [r.cells[1].textContent, r.cells[5].textContent, [...r.querySelectorAll('button')].map(b => b.textContent), r.cells[4].textContent]")).await;
    assert_eq!(
        v,
        json!(["yesterday", "ended", ["Delete"], "not predicted"]),
        "{label}: {v}"
    );
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS")
        && let Ok(png) = c.screenshot().await
    {
        std::fs::write(
            Path::new(&dir).join(format!("{}.png", label.replace('/', "-"))),
            png,
        )
        .unwrap();
    }
    // Refusals in words: a plan the server refuses (its field named), and the rate limit's
    // and an ended schedule's wording (the server's timing is not the test's to control).
    js(&c, "const ta = document.getElementById('plan-request'); const p = JSON.parse(ta.value); p.observations[0].duration_s = -5; ta.value = JSON.stringify(p); document.getElementById('sched-store').click(); return true").await;
    wait_within(
        &c,
        "return document.getElementById('sched-status').dataset.kind === 'error' && document.getElementById('sched-status').textContent.includes('refused: the plan (plan.observations[0]')",
        "the refused plan said",
        30,
        "return [document.getElementById('sched-status').textContent, window.feedtrack.schedulesRefused]",
    )
    .await;
    let words = c
        .execute_async(
            "const done = arguments[arguments.length - 1]; import('./js/schedules.js').then(m => done([m.refusalText(429, {code: 'rate_limited', message: 'm'}), m.refusalText(422, {code: 'invalid_input', field: 'end_utc', message: 'ended'})]));",
            vec![],
        )
        .await
        .unwrap();
    assert!(
        words[0].as_str().unwrap().contains("too many changes"),
        "{label}: {words}"
    );
    assert!(
        words[1].as_str().unwrap().contains("already ended"),
        "{label}: {words}"
    );
    assert_eq!(
        js(&c, "return window.feedtrack.schedules.length").await,
        2,
        "{label}: nothing stored"
    );
    // Delete both: the list is empty again.
    tokio::time::sleep(Duration::from_millis(700)).await;
    for _ in 0..2 {
        let n = js(&c, "return window.feedtrack.schedules.length").await;
        js(&c, &press("Delete")).await;
        wait_within(
            &c,
            &format!("return window.feedtrack.schedules.length < {n}"),
            "the deletion",
            20,
            "return [document.getElementById('sched-status').textContent, window.feedtrack.schedules]",
        )
        .await;
    }
    wait_for(
        &c,
        "return document.getElementById('mode-badge').dataset.mode === 'replay'",
        "REPLAY after the active schedule was deleted",
    )
    .await;
    let v = js(&c, "return [window.feedtrack.tokenAsked || 0, location.href, JSON.stringify(localStorage) + JSON.stringify(sessionStorage), document.getElementById('now').hidden, document.getElementById('mode-badge').dataset.mode]").await;
    assert_eq!(
        v[0],
        json!(if token.is_some() { 1 } else { 0 }),
        "{label}: the token asked once: {v}"
    );
    if let Some(t) = token {
        assert!(
            !v[1].as_str().unwrap().contains(t) && !v[2].as_str().unwrap().contains(t),
            "{label}: the token kept out of the URL and storage: {v}"
        );
    }
    assert_eq!(v[3], true, "{label}: {v}");
    assert_eq!(v[4], "replay", "{label}: {v}");
    c.close().await.unwrap();
    server.shutdown.cancel();
    let _ = server.task.await;
}

async fn schedules_panel_live(backend: &str) {
    let _one = ONE_BROWSER.lock().await;
    let Some((server, _, driver)) = browser_env().await else {
        return;
    };
    server.shutdown.cancel();
    let _ = server.task.await;
    schedules_in_the_page(&driver, None, backend).await;
    schedules_in_the_page(&driver, Some("s3cret-token"), backend).await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn schedules_panel_live_webgl() {
    schedules_panel_live("webgl").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn schedules_panel_live_webgpu() {
    schedules_panel_live("webgpu").await;
}
