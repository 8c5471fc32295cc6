//! A simulation played back in the page (called from `browser.rs`): asked for from the
//! Simulation panel (the default winch step from the preset's home equilibrium), computed by
//! the server (live) or in the page (offline, no request to the API), then played: the cabin
//! moves, the tension plot holds the run, the commanded equilibrium is drawn as a ghost, the
//! page says it is a simulation, the page's and the server's refusals are shown with their
//! field, and Back to live returns to the live run.

use std::path::Path;
use std::time::{Duration, Instant};

use base64::Engine as _;
use fantoccini::{Client, Locator};
use serde_json::{Value, json};

use super::{Driver, api_requests, decode_png, js, session, wait_frames, wait_within};

async fn wait_js(c: &Client, script: &str, what: &str, secs: u64) {
    wait_within(c, script, what, secs, "return window.feedtrack.sim").await;
}

/// Pauses the playback (its Play/Pause button) and waits until the page says it is paused.
async fn pause(c: &Client) {
    js(
        c,
        "document.getElementById('sim-play').click(); return true",
    )
    .await;
    wait_js(
        c,
        "return window.feedtrack.sim.paused === true",
        "the pause",
        10,
    )
    .await;
}

/// Near-white pixels (the commanded ghost, scene COMMANDED; grid, cap and cables are not).
fn white_pixels(png_bytes: &[u8]) -> usize {
    decode_png(png_bytes)
        .2
        .iter()
        .filter(|p| p.iter().all(|&c| c > 232))
        .count()
}

async fn canvas_png(c: &Client) -> Vec<u8> {
    c.find(Locator::Id("canvas"))
        .await
        .unwrap()
        .screenshot()
        .await
        .unwrap()
}

fn save(name: &str, png: &[u8]) {
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS") {
        std::fs::write(Path::new(&dir).join(name), png).unwrap();
    }
}

/// Sets the request box to `req` and presses Simulate; waits until the run is refused or
/// played, and returns `window.feedtrack.sim`.
async fn simulate(c: &Client, req: &Value) -> Value {
    let script = format!(
        "const ta = document.getElementById('sim-request'); ta.value = {}; \
         ta.dispatchEvent(new Event('input')); window.feedtrack.sim.status = 'asked'; \
         document.getElementById('sim-run').click(); return true",
        json!(req.to_string())
    );
    js(c, &script).await;
    wait_js(
        c,
        "const s = window.feedtrack.sim; return s.status === 'refused' || s.status === 'playing'",
        "the simulation's answer",
        90,
    )
    .await;
    js(c, "return window.feedtrack.sim").await
}

/// Ghost pixels with the ghost shown minus with it hidden, at the paused sample.
async fn ghost_difference(c: &Client, label: &str) -> (usize, usize) {
    let set = |on: bool| {
        format!(
            "const g = document.getElementById('sim-ghost'); g.checked = {on}; \
             g.dispatchEvent(new Event('change')); return true"
        )
    };
    js(c, &set(true)).await;
    wait_js(
        c,
        "return window.feedtrack.sim.ghost === true",
        "the ghost on",
        10,
    )
    .await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    let on = canvas_png(c).await;
    save(&format!("sim-ghost-{label}.png"), &on);
    js(c, &set(false)).await;
    wait_js(
        c,
        "return window.feedtrack.sim.ghost === false",
        "the ghost off",
        10,
    )
    .await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    let off = canvas_png(c).await;
    js(c, &set(true)).await;
    (white_pixels(&on), white_pixels(&off))
}

/// The playback in one mode (`live`: the server computes; `offline`: the page does).
pub async fn playback(driver: &Driver, base: &str, mode: &str) {
    let label = format!("webgl/{mode}");
    let c = session(driver, "webgl").await;
    let before = api_requests(base).await;
    c.goto(&format!("{base}/?backend=webgl&mode={mode}"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    // The panel's default: cable 1 hauled in 0.5 m over 20 s from the home equilibrium's
    // lengths (asked of the server, or solved in the page).
    js(
        &c,
        "document.getElementById('sim-open').click(); return true",
    )
    .await;
    wait_js(
        &c,
        "return document.getElementById('sim-request').value.length > 0",
        "the default request",
        30,
    )
    .await;
    let text = js(&c, "return document.getElementById('sim-request').value").await;
    let req: Value = serde_json::from_str(text.as_str().unwrap()).unwrap();
    let rows = req["winches"]["unstretched_lengths_m"].as_array().unwrap();
    let (l0, l2) = (&rows[0], &rows[2]);
    let d1 = l0[0].as_f64().unwrap() - l2[0].as_f64().unwrap();
    assert!(
        (d1 - 0.5).abs() < 1e-9,
        "{label}: cable 1 hauled in 0.5 m: {d1}"
    );
    assert_eq!(l0[1], l2[1], "{label}: the other cables held");
    assert!(
        (300.0..360.0).contains(&l0[0].as_f64().unwrap()),
        "{label}: home lengths {l0}"
    );
    assert_eq!(req["curves"], true);
    assert_eq!(req["commanded"], true);

    // The page's own bounds, said with the field, nothing sent.
    let mut long = req.clone();
    long["duration_s"] = json!(500);
    let s = simulate(&c, &long).await;
    assert_eq!(s["status"], "refused", "{label}: {s}");
    assert_eq!(s["refused"]["field"], "duration_s", "{label}: {s}");
    assert_eq!(s["refused"]["by"], "the viewer", "{label}: {s}");
    // The solver's refusal (the server's, or the page's own code offline), with its field.
    let mut bad = req.clone();
    bad["segments"] = json!(2);
    let s = simulate(&c, &bad).await;
    assert_eq!(s["status"], "refused", "{label}: {s}");
    assert_eq!(s["refused"]["field"], "segments", "{label}: {s}");
    let notice = js(
        &c,
        "return document.getElementById('notice-text').textContent",
    )
    .await;
    assert!(
        notice.as_str().unwrap().contains("segments"),
        "{label}: the refusal is shown: {notice}"
    );

    // The run, played.
    let t0 = Instant::now();
    let s = simulate(&c, &req).await;
    assert_eq!(s["status"], "playing", "{label}: {s}");
    eprintln!(
        "{label}: 40 s simulated ({} samples) computed {} in {:.2} s; answer shown {:.2} s after \
         Simulate",
        s["count"],
        s["source"],
        s["computed_ms"].as_f64().unwrap() / 1000.0,
        t0.elapsed().as_secs_f64()
    );
    assert_eq!(s["count"], 401, "{label}");
    assert_eq!(
        s["source"],
        if mode == "live" { "server" } else { "page" },
        "{label}"
    );
    // Unmistakably a playback: badge, bar, status, tags; the live badge hidden.
    wait_js(
        &c,
        "return document.getElementById('status').dataset.playback === 'true'",
        "the playback in the status",
        5,
    )
    .await;
    let marks = js(
        &c,
        "const v = (id) => { const e = document.getElementById(id); return !!e && e.offsetParent !== null; }; \
         return [v('sim-badge'), v('sim-bar'), v('mode-badge'), \
         document.getElementById('status').dataset.playback, \
         document.getElementById('sim-badge').textContent, \
         getComputedStyle(document.querySelector('.sim-tag')).display, \
         document.getElementById('clock').textContent, \
         document.getElementById('play').disabled]",
    )
    .await;
    assert_eq!(marks[0], true, "{label}: the SIMULATION badge: {marks}");
    assert_eq!(marks[1], true, "{label}: the playback bar: {marks}");
    assert_eq!(marks[2], false, "{label}: the live badge hidden: {marks}");
    assert_eq!(marks[3], "true", "{label}: {marks}");
    assert!(marks[4].as_str().unwrap().contains("not the live state"));
    assert_ne!(marks[5], "none", "{label}: panels tagged SIMULATED");
    assert!(
        marks[6].as_str().unwrap().starts_with("SIMULATION"),
        "{marks}"
    );
    assert_eq!(marks[7], true, "{label}: the live controls are disabled");

    // Samples play on the clock; the cabin moves (the winch hauls in from t = 2 s).
    js(
        &c,
        "const s = document.getElementById('sim-speed'); s.value = '5'; \
         s.dispatchEvent(new Event('change')); return true",
    )
    .await;
    wait_js(
        &c,
        "return window.feedtrack.sim.t_s > 12",
        "the playback to reach 12 s",
        30,
    )
    .await;
    // Pause: the clock holds; the readouts show the sample drawn.
    pause(&c).await;
    let a = js(&c, "return window.feedtrack.sim.t_s").await;
    tokio::time::sleep(Duration::from_millis(600)).await;
    let both = js(
        &c,
        "return [window.feedtrack.sim, document.getElementById('pose').textContent]",
    )
    .await;
    let (s, pose) = (&both[0], both[1].as_str().unwrap());
    save(
        &format!("sim-{mode}-paused.png"),
        &c.screenshot().await.unwrap(),
    );
    assert_eq!(a, s["t_s"], "{label}: paused");
    let p = s["position_m"].as_array().unwrap();
    let start = s["start_m"].as_array().unwrap();
    let moved = (0..3)
        .map(|i| (p[i].as_f64().unwrap() - start[i].as_f64().unwrap()).powi(2))
        .sum::<f64>()
        .sqrt();
    eprintln!(
        "{label}: at t = {} s the simulated cabin is {:.1} mm from its start",
        s["t_s"],
        moved * 1000.0
    );
    assert!(moved > 0.02, "{label}: the cabin did not move ({moved} m)");
    let y = format!("{:.4}", p[1].as_f64().unwrap());
    assert!(
        pose.contains(&y),
        "{label}: the pose readout shows the sample ({y}): {pose}"
    );
    // Seek.
    js(
        &c,
        "const t = document.getElementById('sim-time'); t.value = '30'; \
         t.dispatchEvent(new Event('input')); return true",
    )
    .await;
    wait_js(
        &c,
        "return Math.abs(window.feedtrack.sim.t_s - 30) < 0.11",
        "the seek to 30 s",
        10,
    )
    .await;

    // The tension plot holds the whole run from the samples, its legend the shown sample's.
    let plot = js(
        &c,
        "return [window.feedtrack.simPlot, \
         document.querySelector('#plot-tension .u-title').textContent, \
         document.querySelector('#plot-tension .u-legend .u-series:nth-child(2) .u-value').textContent]",
    )
    .await;
    assert_eq!(plot[0]["points"], 401, "{label}: {plot}");
    assert!(
        plot[1].as_str().unwrap().contains("SIMULATED"),
        "{label}: {plot}"
    );
    let tension = js(
        &c,
        "return document.getElementById('cable-1').cells[3].textContent",
    )
    .await;
    assert_eq!(
        plot[2], tension,
        "{label}: the plot's legend and the table show the same simulated tension"
    );

    // The commanded equilibrium as a ghost.
    let commanded = s["commanded_samples"].as_u64().unwrap_or(0);
    if commanded > 0 {
        let (on, off) = ghost_difference(&c, mode).await;
        eprintln!("{label}: commanded ghost: {on} white pixels shown, {off} hidden");
        assert!(
            on > off + 30,
            "{label}: the ghost is not drawn ({off} → {on})"
        );
    } else {
        let note = js(&c, "return document.getElementById('sim-note').textContent").await;
        assert!(
            note.as_str().unwrap().contains("no ghost"),
            "{label}: the missing commanded equilibrium is said: {note}"
        );
        eprintln!("{label}: the answer has no commanded equilibrium yet: {note}");
        // The drawing of the ghost, on the same answer with a commanded pose 0.5 m east of
        // each sample's (as the API will send it), played through the same path.
        js(
            &c,
            "const a = window.feedtrack.simAnswer(); for (const s of a.samples)              s.commanded = {position_m: [s.pose.position_m[0] + 0.5, s.pose.position_m[1],              s.pose.position_m[2]], orientation: s.pose.orientation};              window.feedtrack.simPlayText(JSON.stringify(a), 'test: commanded added'); return true",
        )
        .await;
        wait_js(
            &c,
            "return window.feedtrack.sim.commanded_samples === 401 && window.feedtrack.sim.status === 'playing'",
            "the answer with commanded poses",
            20,
        )
        .await;
        pause(&c).await;
        let note = js(&c, "return document.getElementById('sim-note').textContent").await;
        assert_eq!(note, "", "{label}: nothing missing now");
        let (on, off) = ghost_difference(&c, mode).await;
        eprintln!("{label}: commanded ghost (injected): {on} white pixels shown, {off} hidden");
        assert!(
            on > off + 30,
            "{label}: the ghost is not drawn ({off} → {on})"
        );
    }
    tokio::time::sleep(Duration::from_millis(300)).await;
    save(&format!("sim-{mode}.png"), &c.screenshot().await.unwrap());
    // The first view (r), still the playback.
    js(
        &c,
        "document.body.dispatchEvent(new KeyboardEvent('keydown', {key: 'r', bubbles: true})); return true",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    save(
        &format!("sim-{mode}-overview.png"),
        &c.screenshot().await.unwrap(),
    );
    // The composited screenshot says SIMULATION too.
    js(&c, "document.getElementById('shot').click(); return true").await;
    wait_js(
        &c,
        "return !!window.feedtrack.lastShot",
        "the composited screenshot",
        10,
    )
    .await;
    let url = js(&c, "return window.feedtrack.lastShot.url").await;
    let png = base64::engine::general_purpose::STANDARD
        .decode(
            url.as_str()
                .unwrap()
                .trim_start_matches("data:image/png;base64,"),
        )
        .unwrap();
    save(&format!("sim-{mode}-composite.png"), &png);

    let frames = js(&c, "return window.feedtrack.frames")
        .await
        .as_f64()
        .unwrap();
    js(
        &c,
        "document.getElementById('sim-back').click(); return true",
    )
    .await;
    wait_js(
        &c,
        "return window.feedtrack.sim.active === false && document.getElementById('status').dataset.playback === 'false'",
        "back to live",
        10,
    )
    .await;
    let script = format!("return window.feedtrack.frames > {frames} + 5");
    wait_js(&c, &script, "live frames after the playback", 20).await;
    wait_js(
        &c,
        "return document.getElementById('mode-badge').offsetParent !== null && \
         !document.querySelector('#plot-tension .u-title').textContent.includes('SIMULATED') && \
         document.getElementById('clock').textContent.indexOf('SIMULATION') < 0",
        "the live badge, plots and clock",
        10,
    )
    .await;
    let err = js(&c, "return window.feedtrack.error").await;
    assert_eq!(err, "", "{label}: page error");
    if mode == "offline" {
        let names = js(
            &c,
            "return performance.getEntriesByType('resource').map(e => e.name).filter(n => n.includes('/api/v1'))",
        )
        .await;
        assert_eq!(names, json!([]), "{label}: the page asked the API");
        assert_eq!(
            api_requests(base).await,
            before,
            "{label}: the server saw API requests"
        );
    }
    c.close().await.unwrap();
}

/// A closed loop played back (live): the panel's "closed loop" scenario computed by the server;
/// the ghost is the trajectory's commanded pose, the plots are the feed error with the budget
/// line drawn in the plotting area and each winch's correction, and the note says the run's
/// RMS and largest error and its verdict.
pub async fn closed_loop_playback(driver: &Driver, base: &str, backend: &str) {
    let label = format!("{backend}/closed loop");
    let c = session(driver, backend).await;
    c.goto(&format!("{base}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    js(&c, "document.getElementById('sim-open').click(); const s = document.getElementById('sim-scenario'); s.value = 'track'; s.dispatchEvent(new Event('change')); return true").await;
    wait_js(
        &c,
        "return document.getElementById('sim-request').dataset.scenario === 'track'",
        "the closed loop's request",
        30,
    )
    .await;
    let text = js(&c, "return document.getElementById('sim-request').value").await;
    let req: Value = serde_json::from_str(text.as_str().unwrap()).unwrap();
    assert_eq!(req["trajectory"]["type"], "focal_arc", "{label}: {req}");
    let s = simulate(&c, &req).await;
    assert_eq!(s["status"], "playing", "{label}: {s}");
    assert_eq!(s["closed_loop"], true, "{label}: {s}");
    assert_eq!(s["loop_samples"], s["count"], "{label}: {s}");
    let tracking = &s["summary"]["tracking"];
    tokio::time::sleep(Duration::from_millis(1500)).await;
    pause(&c).await;
    let v = js(&c, "const p = window.feedtrack.simPlot; return [p.titles, p.lines, window.feedtrack.plotLayout()[2].labels.length, window.feedtrack.plotLayout()[2].outNote, document.getElementById('sim-note').textContent, document.getElementById('sim-ghost-what').textContent, document.getElementById('sim-ghost-key').hidden, document.getElementById('pose').textContent]").await;
    eprintln!("{label}: {v}");
    // The Cabin panel says the sample's feed error (not "commanded: not found").
    let pose = v[7].as_str().unwrap();
    assert!(
        pose.contains("− commanded pose")
            && pose.contains("mm (budget 100 mm)")
            && !pose.contains("not found"),
        "{label}: {pose}"
    );
    let titles = v[0].as_array().unwrap();
    assert!(
        titles[1].as_str().unwrap().contains("winch correction"),
        "{label}: {v}"
    );
    assert!(
        titles[2].as_str().unwrap().contains("feed error"),
        "{label}: {v}"
    );
    assert_eq!(v[1], json!(["budget 100 mm"]), "{label}: {v}");
    assert_eq!(v[2], 1, "{label}: the budget line drawn in the plot: {v}");
    assert_eq!(v[3], "", "{label}: {v}");
    let f = &tracking["feed_error_mm"];
    let want = format!(
        "feed error RMS {:.1} mm, max {:.1} mm — within the 100 mm budget",
        f["rms"].as_f64().unwrap(),
        f["max"].as_f64().unwrap()
    );
    assert!(
        v[4].as_str().unwrap().contains(&want),
        "{label}: «{want}»: {v}"
    );
    assert!(
        v[5].as_str().unwrap().starts_with("commanded pose"),
        "{label}: {v}"
    );
    assert_eq!(v[6], false, "{label}: {v}");
    let (on, off) = ghost_difference(&c, &format!("closed-loop-{backend}")).await;
    eprintln!("{label}: ghost pixels {on} shown, {off} hidden");
    assert!(
        on > off + 20,
        "{label}: the commanded pose's ghost ({on} vs {off})"
    );
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS") {
        std::fs::write(
            Path::new(&dir).join(format!("closed-loop-{backend}.png")),
            c.screenshot().await.unwrap(),
        )
        .unwrap();
    }
    c.close().await.unwrap();
}
