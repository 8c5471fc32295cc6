//! The operator console never misleads: each point of it checked in the page with DOM and
//! pixel assertions (called from `browser.rs` for both backends, live and offline).

use std::time::{Duration, Instant};

use base64::Engine as _;
use fantoccini::{Client, Locator};
use feedtrack::serve::{self, config};
use feedtrack_solver::astro::Utc;
use feedtrack_solver::astro::sky::{self, Source};
use serde_json::json;

use super::{Driver, decode_png, js, root, session, wait_for, wait_frames, wait_within};

fn now_utc() -> Utc {
    let ms = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
        * 1e3;
    Utc::from_unix_ms(ms)
}

/// Two typed sources at the site's latitude: one transiting now (within the zenith limit for
/// hours), one 180° of RA away (below the horizon now, up about 12 h later), at any hour.
fn up_and_down_sources() -> ((f64, f64), (f64, f64)) {
    let site = feedtrack_solver::fixtures::presets::fast_like()
        .system
        .site
        .unwrap();
    let now = now_utc();
    let dec = (site.latitude_deg * 100.0).round() / 100.0;
    let el = |ra_deg: f64| {
        let eop = feedtrack_solver::astro::iers::EopChoice::TABLE.at(now).0;
        sky::observe(
            &site,
            now,
            Source {
                ra_deg,
                dec_deg: dec,
            },
            eop,
        )
        .unwrap()
        .1
    };
    let ra = (0..360)
        .map(f64::from)
        .max_by(|a, b| el(*a).total_cmp(&el(*b)))
        .unwrap();
    ((ra, dec), ((ra + 180.0) % 360.0, dec))
}

/// The name the page gives a typed source.
fn typed_name((ra, dec): (f64, f64)) -> String {
    format!("RA {ra:.3}° Dec {dec:.3}°")
}

/// Types RA/Dec and presses Track (as a person does).
async fn track_typed(c: &Client, (ra, dec): (f64, f64)) {
    let script = format!(
        "document.getElementById('ra').value = '{ra}'; document.getElementById('dec').value = '{dec}'; document.getElementById('track').click(); return true"
    );
    js(c, &script).await;
}

async fn element_png(c: &Client, id: &str) -> (u32, u32, Vec<[u8; 3]>) {
    let shot = c
        .find(Locator::Id(id))
        .await
        .unwrap()
        .screenshot()
        .await
        .unwrap();
    decode_png(&shot)
}

fn mean_luma(px: &[[u8; 3]]) -> f64 {
    px.iter()
        .map(|p| 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64)
        .sum::<f64>()
        / px.len().max(1) as f64
}

async fn key(c: &Client, k: &str) {
    let script = format!(
        "document.body.dispatchEvent(new KeyboardEvent('keydown', {{key: {}, bubbles: true}})); return true",
        json!(k)
    );
    js(c, &script).await;
}

/// The plan panel: every default observation checked before running (its source up over its
/// window), the timeline on a UTC axis with a now-marker, the warnings grouped per item.
pub async fn plan_checks(c: &Client, label: &str) {
    let check = js(c, "return window.feedtrack.planCheck").await;
    let check = check
        .as_array()
        .expect("observations checked before running");
    assert!(!check.is_empty(), "{label}");
    for k in check {
        assert_eq!(
            k["ok"], true,
            "{label}: the default plan holds an unobservable item: {k}"
        );
    }
    let v = js(c, "const p = window.feedtrack.plan; return [document.querySelectorAll('#plan-timeline .now-marker').length, document.querySelectorAll('#plan-warnings > li:not(.ok)').length, p.items.filter(i => i.warnings.length).length, [...document.querySelectorAll('#plan-warnings li')].map(l => l.textContent).join('|'), (() => { const cv = document.getElementById('plan-axis'); const d = cv.getContext('2d').getImageData(0, 0, cv.width, cv.height).data; let n = 0; for (let i = 3; i < d.length; i += 4) n += d[i] > 0; return n; })()]").await;
    assert_eq!(v[0], 1, "{label}: the plan timeline's now-marker");
    assert_eq!(v[1], v[2], "{label}: one group per item with warnings");
    assert!(
        !v[3].as_str().unwrap().contains("slew slew"),
        "{label}: {}",
        v[3]
    );
    assert!(
        v[4].as_f64().unwrap() > 50.0,
        "{label}: the UTC axis is drawn"
    );
    // An edit that moves an observation to where its source is down is warned before running.
    let warned = js(c, "const ta = document.getElementById('plan-request'); const r = JSON.parse(ta.value); r.observations[0].start_utc = new Date(Date.parse(r.observations[0].start_utc) + 12 * 3600e3).toISOString(); ta.value = JSON.stringify(r); ta.dispatchEvent(new Event('input')); return true").await;
    assert_eq!(warned, true);
    wait_for(
        c,
        "return window.feedtrack.planCheck && window.feedtrack.planCheck[0].ok === false",
        "the per-item warning",
    )
    .await;
    let text = js(
        c,
        "return document.getElementById('plan-check').textContent",
    )
    .await;
    assert!(text.as_str().unwrap().contains("⚠ 1."), "{label}: {text}");
    // The rows follow the JSON; the unobservable row offers its next window, which fixes it.
    wait_within(
        c,
        "const r = document.querySelector('#plan-rows tbody tr'); return !!r && r.dataset.ok === 'false' && !!r.querySelector('button.move')",
        "the row's warning and its next window",
        20,
        "return [document.querySelectorAll('#plan-rows tbody tr').length, document.querySelector('#plan-rows tbody tr') && document.querySelector('#plan-rows tbody tr').textContent]",
    )
    .await;
    let n = js(c, "return [document.querySelectorAll('#plan-rows tbody tr').length, JSON.parse(document.getElementById('plan-request').value).observations.length]").await;
    assert_eq!(n[0], n[1], "{label}: one row per observation: {n}");
    js(
        c,
        "document.querySelector('#plan-rows tbody tr button.move').click(); return true",
    )
    .await;
    wait_for(
        c,
        "return window.feedtrack.planCheck[0].ok === true && document.querySelector('#plan-rows tbody tr').dataset.ok === 'true'",
        "the observation moved into its window",
    )
    .await;
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS")
        && let Ok(el) = c.find(Locator::Id("plan-box")).await
        && let Ok(png) = el.screenshot().await
    {
        std::fs::write(
            std::path::Path::new(&dir).join(format!("plan-{}.png", label.replace('/', "-"))),
            png,
        )
        .unwrap();
    }
    // A row edited as a person does (the duration, in minutes): the JSON follows.
    js(c, "const d = document.querySelector('#plan-rows tbody tr .dur'); d.value = '12'; d.dispatchEvent(new Event('input')); return true").await;
    wait_for(
        c,
        "return JSON.parse(document.getElementById('plan-request').value).observations[0].duration_s === 720",
        "the JSON in step with the rows",
    )
    .await;
}

/// The plots show their data: no limit label in the newest 20 % of a plotting area (a limit
/// beyond the range is said under the title), and time labels that never touch, at three
/// widths of the plots' strip.
pub async fn plot_checks(c: &Client, label: &str) {
    for width in [700, 1050, 1400] {
        js(
            c,
            &format!("document.getElementById('plots').style.width = '{width}px'; return true"),
        )
        .await;
        wait_within(
            c,
            &format!("const l = window.feedtrack.plotLayout(); return l.length === 3 && l.every(p => Math.abs(p.width - ({width} / 3 - 8)) < 12 && p.ticks.length >= 1)"),
            "the plots at the new width",
            20,
            "return window.feedtrack.plotLayout().map(p => [p.width, p.ticks.length])",
        )
        .await;
        tokio::time::sleep(Duration::from_millis(300)).await;
        let layout = js(c, "return window.feedtrack.plotLayout()").await;
        for (k, p) in layout.as_array().unwrap().iter().enumerate() {
            let ticks = p["ticks"].as_array().unwrap();
            for pair in ticks.windows(2) {
                let (a, b) = (&pair[0], &pair[1]);
                let gap = (b["x"].as_f64().unwrap() - b["w"].as_f64().unwrap() / 2.0)
                    - (a["x"].as_f64().unwrap() + a["w"].as_f64().unwrap() / 2.0);
                assert!(
                    gap >= 4.0,
                    "{label}: plot {k} at {width} px: ticks {a} and {b} {gap:.1} px apart"
                );
            }
            let area = &p["area"];
            let newest = area["left"].as_f64().unwrap() + 0.8 * area["width"].as_f64().unwrap();
            for l in p["labels"].as_array().unwrap() {
                assert!(
                    l["right"].as_f64().unwrap() <= newest,
                    "{label}: plot {k} at {width} px: a label over the newest data: {p}"
                );
            }
        }
    }
    js(
        c,
        "document.getElementById('plots').style.width = ''; return true",
    )
    .await;
}

/// Legends, colours, the source in the header, a refused track, the composited screenshot,
/// the CSV, the keyboard and paused rates: in one page, for `mode` (live or offline).
pub async fn console_checks(c: &Client, label: &str, mode: &str, base: &str) {
    plot_checks(c, label).await;
    // The tension legend: fixed by the limits (0 … 1.15 × 800 kN), both limits marked.
    let lg = js(c, "const $ = (i) => document.getElementById(i); return [$('legend-lo').textContent, $('legend-hi').textContent, $('limit-min').dataset.n, $('limit-max').dataset.n, $('limit-min').hidden, $('cap-legend').hidden, $('limit-max').getBoundingClientRect().left - $('legend-bar').getBoundingClientRect().left, $('legend-bar').getBoundingClientRect().width]").await;
    assert_eq!(lg[0], "0.0 kN", "{label}: {lg}");
    assert_eq!(lg[1], "920 kN", "{label}: {lg}");
    assert_eq!(lg[2], "20000", "{label}: {lg}");
    assert_eq!(lg[3], "800000", "{label}: {lg}");
    assert_eq!(lg[4], false, "{label}: {lg}");
    let at = lg[6].as_f64().unwrap() / lg[7].as_f64().unwrap();
    assert!(
        (at - 800.0 / 920.0).abs() < 0.02,
        "{label}: the max mark at {at}"
    );
    // The cap's own legend: red at no margin, blue at ample; the tension scale starts dark blue.
    assert_eq!(lg[5], false, "{label}: the cap's legend is shown");
    let (w, h, px) = element_png(c, "cap-bar").await;
    let row = (h / 2) as usize * w as usize;
    let (left, right) = (px[row + 2], px[row + w as usize - 3]);
    assert!(
        left[0] as i32 - left[2] as i32 > 100,
        "{label}: cap low end {left:?}"
    );
    assert!(
        right[2] as i32 - right[0] as i32 > 60,
        "{label}: cap high end {right:?}"
    );
    let (w, h, px) = element_png(c, "legend-bar").await;
    let t_left = px[(h / 2) as usize * w as usize + 1]; // left of the minimum mark
    assert!(
        t_left[2] > t_left[0],
        "{label}: tension low end {t_left:?} is not red"
    );
    // Six distinct cable colours, the same in the plots' legends, the table and the 3-D labels.
    let colours = js(c, "const cs = (e) => getComputedStyle(e); return [[...document.querySelectorAll('#cables .sw')].map(e => cs(e).backgroundColor), [...document.querySelectorAll('#plot-tension .u-legend .u-series')].slice(1).map(e => cs(e.querySelector('.u-marker')).borderColor), [...document.querySelectorAll('#overlay .label3d.cable')].map(e => cs(e).backgroundColor), [...document.querySelectorAll('#plot-rate .u-legend .u-series')].slice(1).map(e => cs(e.querySelector('.u-marker')).borderColor)]").await;
    let table: Vec<&str> = colours[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(table.len(), 6, "{label}: {colours}");
    let mut distinct = table.clone();
    distinct.sort();
    distinct.dedup();
    assert_eq!(distinct.len(), 6, "{label}: {colours}");
    for k in 1..4 {
        assert_eq!(colours[k], colours[0], "{label}: colours differ: {colours}");
    }
    // One azimuth convention: the table's is the compass's (from north through east), as the
    // header's and the sky panel's, and says so. Cable 1 pulls its anchor towards the cabin:
    // its azimuth is that of the anchor seen from the cabin.
    let az = js(c, "const f = window.feedtrack.frame, a = window.feedtrack.scenario.system.cables[0].anchor_m, p = f.position_m; return [document.querySelector('#cables thead th:nth-child(8)').textContent, [...document.querySelectorAll('#cables tbody tr')].map(r => +r.cells[7].textContent), (Math.atan2(a[0] - p[0], a[1] - p[1]) * 180 / Math.PI + 360) % 360, f.cables.length]").await;
    assert!(az[0].as_str().unwrap().contains("N→E"), "{label}: {az}");
    if az[3].as_u64() > Some(0) {
        let table: Vec<f64> = az[1]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert!(
            table.iter().all(|a| (0.0..360.0).contains(a)),
            "{label}: {az}"
        );
        let expect = az[2].as_f64().unwrap();
        let d = (table[0] - expect + 540.0) % 360.0 - 180.0;
        assert!(
            d.abs() < 3.0,
            "{label}: cable 1 at {} in the table, its anchor at {expect}° from the cabin",
            table[0]
        );
    }
    let head = js(c, "return [document.getElementById('source-head').dataset.source, document.getElementById('source-head').textContent, window.feedtrack.scenario.source ? window.feedtrack.scenario.source.name : '']").await;
    if mode == "live" {
        if head[2] != "" {
            // The server's startup run tracks a catalogue source: named in the header and
            // in the Track menu.
            assert_eq!(head[0], head[2], "{label}: {head}");
            assert!(
                head[1].as_str().unwrap().contains("zenith"),
                "{label}: {head}"
            );
            let menu = js(
                c,
                "return document.getElementById('source').selectedOptions[0].dataset.name",
            )
            .await;
            assert_eq!(
                menu, head[0],
                "{label}: the Track menu disagrees with the run"
            );
        } else {
            // No catalogue source up for long enough now: the preset's trajectory, said so.
            assert!(
                head[1].as_str().unwrap().contains("preset's trajectory"),
                "{label}: {head}"
            );
        }
    }
    let (up_src, down_src) = up_and_down_sources();
    let (up, down) = (typed_name(up_src), typed_name(down_src));
    let (up, down) = (up.as_str(), down.as_str());
    let gap = || tokio::time::sleep(Duration::from_millis(650)); // the 0.5 s scenario limit
    gap().await;
    track_typed(c, up_src).await;
    wait_for(
        c,
        &format!(
            "return document.getElementById('source-head').dataset.source === {}",
            json!(up)
        ),
        "the tracked source in the header",
    )
    .await;
    let head = js(c, "return [document.getElementById('source-head').textContent, document.getElementById('source').selectedOptions[0].dataset.name, document.getElementById('sky-note').textContent]").await;
    let text = head[0].as_str().unwrap();
    assert!(
        text.contains("zenith") && text.contains("passes 40° in"),
        "{label}: {head}"
    );
    assert_eq!(head[1], up, "{label}: the Track menu says what runs");
    // The sky panel's hour labels cover neither the pass nor the now-point.
    let labels = js(c, "return window.feedtrack.skyLabels || null").await;
    let labels = labels.as_array().expect("the sky's labels placed");
    for l in labels {
        assert_eq!(
            l["now"], false,
            "{label}: a sky label on the now-point: {l}"
        );
        assert_eq!(l["pass"], 0, "{label}: a sky label on the pass: {l}");
    }
    assert!(
        head[2].as_str().unwrap().contains("observable"),
        "{label}: {head}"
    );
    // A source that is not up: refused, with its next window offered; the run goes on.
    gap().await;
    track_typed(c, down_src).await;
    wait_for(
        c,
        "return !document.getElementById('notice').hidden && document.getElementById('notice-text').textContent.includes('not observable')",
        "the refusal",
    )
    .await;
    // The notice covers neither the legends nor the north arrow.
    let cover = js(c, "const r = (i) => document.getElementById(i).getBoundingClientRect(); const n = r('notice'); return ['legend', 'compass'].filter(i => { const b = r(i); return !(n.right <= b.left || b.right <= n.left || n.bottom <= b.top || b.bottom <= n.top); })").await;
    assert_eq!(cover, json!([]), "{label}: the notice covers {cover}");
    let n = js(c, "return [document.getElementById('notice-text').textContent, document.getElementById('notice-action').hidden, document.getElementById('notice-action').textContent, window.feedtrack.scenario.source.name, window.feedtrack.refused.code]").await;
    assert!(
        n[0].as_str().unwrap().contains("next observable"),
        "{label}: {n}"
    );
    assert_eq!(n[1], false, "{label}: the next window is offered: {n}");
    assert!(n[2].as_str().unwrap().contains(down), "{label}: {n}");
    assert_eq!(
        n[3], up,
        "{label}: the refused track did not replace the run"
    );
    assert_eq!(n[4], "not_observable", "{label}");
    // The Track menu is back in step with what runs.
    wait_for(
        c,
        &format!(
            "return document.getElementById('source').selectedOptions[0].dataset.name === {}",
            json!(up)
        ),
        "the menu back in step",
    )
    .await;
    // Keyboard: space pauses; the paused instant keeps its winch speeds.
    key(c, " ").await;
    wait_for(
        c,
        "return window.feedtrack.paused === true",
        "space to pause",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let rates = js(c, "return [...document.querySelectorAll('#cables tbody tr')].map(r => r.cells[2].textContent)").await;
    assert!(
        rates
            .as_array()
            .unwrap()
            .iter()
            .any(|r| !["0.00", "-0.00"].contains(&r.as_str().unwrap())),
        "{label}: paused winch speeds read zero: {rates}"
    );
    // The composited screenshot: the view, then a strip with the legend, time, source, values.
    js(
        c,
        "window.feedtrack.lastShot = null; document.getElementById('shot').click(); return true",
    )
    .await;
    wait_for(c, "return !!window.feedtrack.lastShot", "the screenshot").await;
    let shot = js(c, "return window.feedtrack.lastShot").await;
    let url = shot["url"].as_str().unwrap();
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(url.trim_start_matches("data:image/png;base64,"))
        .unwrap();
    let (w, h, px) = decode_png(&bytes);
    let view_h = shot["view_height"].as_u64().unwrap() as u32;
    assert!(
        h >= view_h + 100,
        "{label}: no strip below the view ({w}×{h}, view {view_h})"
    );
    let strip = &px[(view_h * w) as usize..];
    let texty = strip.iter().filter(|p| p.iter().all(|&c| c > 180)).count();
    let gradient = strip
        .iter()
        .filter(|p| (p[1] as i32 - p[0] as i32) > 80 && (p[1] as i32 - p[2] as i32) > 40)
        .count();
    assert!(
        texty > 300,
        "{label}: the strip has no text ({texty} light pixels)"
    );
    assert!(
        gradient > 100,
        "{label}: the strip has no colour legend ({gradient} green pixels)"
    );
    let view = &px[..(view_h * w) as usize];
    assert!(
        mean_luma(view) > 20.0,
        "{label}: the view in the screenshot is black"
    );
    key(c, " ").await;
    wait_for(
        c,
        "return window.feedtrack.paused === false",
        "space to play",
    )
    .await;
    key(c, "r").await;
    // The CSV: the whole shown trajectory, exactly the server's columns (and, live, its rows).
    js(
        c,
        "window.feedtrack.lastCsv = null; document.getElementById('csv').click(); return true",
    )
    .await;
    let deadline = Instant::now() + Duration::from_secs(60);
    while js(c, "return !!window.feedtrack.lastCsv").await != json!(true) {
        assert!(Instant::now() < deadline, "{label}: no CSV");
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    let page = js(c, "const t = window.feedtrack.lastCsv; const l = t.split('\\n'); return [l[0], l.length, t.length, l[1], l[l.length - 2]]").await;
    let scn = js(c, "return {preset: window.feedtrack.scenario.preset, trajectory: window.feedtrack.scenario.trajectory}").await;
    let server = reqwest::Client::new()
        .post(format!("{base}/api/v1/trajectory"))
        .header("accept", "text/csv")
        .json(&scn)
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    let lines: Vec<&str> = server.split('\n').collect();
    assert_eq!(
        page[0], lines[0],
        "{label}: the CSV's header differs from the server's"
    );
    assert!(lines[0].contains(",utc,"), "{}", lines[0]);
    assert_eq!(page[1], lines.len(), "{label}: rows");
    if mode == "live" {
        assert_eq!(page[2], server.len(), "{label}: CSV size");
        assert_eq!(page[3], lines[1], "{label}");
        assert_eq!(page[4], lines[lines.len() - 2], "{label}");
    }
    assert!(
        page[3].as_str().unwrap().contains('T'),
        "{label}: a UTC in each row: {}",
        page[3]
    );
    if mode == "offline" {
        // An instant without a solution: the cabin parks, marked; never the asked pose.
        js(c, "window.feedtrack.transport.scenario('fast-like', {type: 'waypoints', step_s: 1, waypoints: [{t_s: 0, position_m: [0, 0, 900]}, {t_s: 600, position_m: [0, 10, 900]}]}); return true").await;
        wait_for(
            c,
            "return !!window.feedtrack.frame && window.feedtrack.frame.cables.length === 0 && document.getElementById('cabin-marker').dataset.parked === 'true' && document.getElementById('pose').textContent.includes('PARKED')",
            "the parked cabin",
        )
        .await;
        let p = js(c, "return [document.getElementById('pose').textContent, document.querySelector('#cables tbody tr').cells[8].textContent, getComputedStyle(document.getElementById('cabin-marker')).display, document.getElementById('cabin-marker').textContent]").await;
        assert!(p[0].as_str().unwrap().contains("PARKED"), "{label}: {p}");
        assert_eq!(p[1], "parked", "{label}: {p}");
        assert_eq!(p[2], "block", "{label}: {p}");
        assert!(p[3].as_str().unwrap().starts_with("PARKED"), "{label}: {p}");
        js(c, "window.feedtrack.transport.startup(); return true").await;
    } else {
        // Another viewer changes the run: this page's menus and header follow.
        gap().await;
        let addr = base.trim_start_matches("http://");
        let (mut ws, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/api/v1/live"))
            .await
            .unwrap();
        use futures_util::SinkExt;
        ws.send(tokio_tungstenite::tungstenite::Message::text(
            json!({"op": "scenario", "preset": "paper-3-cable"}).to_string(),
        ))
        .await
        .unwrap();
        wait_for(
            c,
            "return document.getElementById('preset').value === 'paper-3-cable' && document.getElementById('source').value === '' && document.getElementById('source-head').textContent.includes(\"preset's trajectory\")",
            "the menus in step with another viewer's change",
        )
        .await;
        let _ = ws.close(None).await;
        // Back to the server's startup run, from the Scenario menu.
        gap().await;
        let before = js(c, "return window.feedtrack.scenario.scenario_id").await;
        js(c, "const s = document.getElementById('preset'); s.value = ''; s.dispatchEvent(new Event('change')); return true").await;
        wait_for(
            c,
            &format!("return window.feedtrack.scenario.scenario_id !== {before} && document.getElementById('preset').value === 'fast-like'"),
            "the startup run back",
        )
        .await;
    }
}

/// Stops the server under a live page: it goes stale (banner, dimmed view, greyed panels, the
/// frame counter stopped); a server on the same address brings it back.
pub async fn stale_and_reconnect(driver: &Driver, backend: &str) {
    let label = format!("{backend}/stale");
    let start = |addr: std::net::SocketAddr| async move {
        let cfg = config::load(
            None,
            Some(addr),
            Some(root().join("static")),
            Some(":memory:".into()),
        )
        .unwrap();
        serve::start(cfg).await.unwrap()
    };
    let server = start("127.0.0.1:0".parse().unwrap()).await;
    let addr = server.addr;
    let c = session(driver, backend).await;
    c.goto(&format!("http://{addr}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 20.0).await;
    tokio::time::sleep(Duration::from_millis(500)).await;
    let live = js(&c, "return [document.getElementById('age').dataset.stale, document.getElementById('stale-banner').hidden, document.getElementById('age').textContent]").await;
    assert_eq!(live[0], "false", "{label}: {live}");
    assert_eq!(live[1], true, "{label}: {live}");
    assert!(
        live[2].as_str().unwrap().starts_with("data age"),
        "{label}: {live}"
    );
    let (_, _, before) = element_png(&c, "canvas").await;
    server.shutdown.cancel();
    let _ = server.task.await;
    let stopped = Instant::now();
    wait_for(
        &c,
        "return document.getElementById('age').dataset.stale === 'true'",
        "the stale marking",
    )
    .await;
    eprintln!(
        "{label}: stale {:.1} s after the server stopped",
        stopped.elapsed().as_secs_f64()
    );
    let s = js(&c, "return [document.getElementById('age').textContent, document.getElementById('stale-banner').hidden, document.getElementById('stale-banner').textContent, [...document.querySelectorAll('.age')].map(a => a.textContent), getComputedStyle(document.querySelector('aside')).opacity, +document.getElementById('status').dataset.frames]").await;
    assert!(
        s[0].as_str().unwrap().starts_with("STALE since"),
        "{label}: {s}"
    );
    assert_eq!(s[1], false, "{label}: the banner");
    assert!(
        s[2].as_str().unwrap().contains("not current"),
        "{label}: {s}"
    );
    for a in s[3].as_array().unwrap() {
        assert!(
            a.as_str().unwrap().starts_with("stale since"),
            "{label}: every panel: {s}"
        );
    }
    assert!(
        s[4].as_str().unwrap().parse::<f64>().unwrap() < 0.6,
        "{label}: panels greyed: {s}"
    );
    tokio::time::sleep(Duration::from_millis(1000)).await;
    let frames = js(
        &c,
        "return +document.getElementById('status').dataset.frames",
    )
    .await;
    assert_eq!(
        frames, s[5],
        "{label}: the frame counter went on while stale"
    );
    let (_, _, after) = element_png(&c, "canvas").await;
    let (lb, la) = (mean_luma(&before), mean_luma(&after));
    eprintln!("{label}: view luminance {lb:.1} live, {la:.1} stale");
    assert!(
        la < 0.7 * lb,
        "{label}: the view is not dimmed ({lb:.1} → {la:.1})"
    );
    // Down long enough that the socket's backoff has grown past 3 s (the next attempt at
    // least that far off)…
    wait_within(
        &c,
        "return window.feedtrack.transport.retryAt - performance.now() > 3000",
        "the backoff to grow",
        30,
        "return window.feedtrack.connection",
    )
    .await;
    // … then a server on the same address: the page is live again within 2 s (it probes
    // /health while backing off).
    let server = start(addr).await;
    let answering = Instant::now();
    let deadline = answering + Duration::from_secs(45);
    while js(&c, "return document.getElementById('age').dataset.stale").await != json!("false") {
        assert!(
            Instant::now() < deadline,
            "{label}: not live again after 45 s"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    let back = answering.elapsed().as_secs_f64();
    eprintln!("{label}: live again {back:.2} s after the server answered");
    assert!(back <= 2.0, "{label}: live again only after {back:.2} s");
    let n0 = js(
        &c,
        "return +document.getElementById('status').dataset.frames",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    let n1 = js(
        &c,
        "return +document.getElementById('status').dataset.frames",
    )
    .await;
    assert!(
        n1.as_f64() > n0.as_f64(),
        "{label}: frames again ({n0} → {n1})"
    );
    let v = js(&c, "return [document.getElementById('stale-banner').hidden, document.body.classList.contains('stale')]").await;
    assert_eq!(v, json!([true, false]), "{label}");
    c.close().await.unwrap();
    server.shutdown.cancel();
    let _ = server.task.await;
}

/// The first view frames what an operator looks at: the six anchors (so the cables) and the
/// cabin span most of the canvas in its tighter dimension, all of them on it, and the cabin
/// is drawn larger than the few pixels of the old whole-scene view.
pub async fn home_view_checks(c: &Client, label: &str) {
    let v = js(c, "const o = window.feedtrack.overlay; const cv = document.getElementById('canvas'); return [o, cv.clientWidth, cv.clientHeight]").await;
    let (o, w, h) = (&v[0], v[1].as_f64().unwrap(), v[2].as_f64().unwrap());
    let mut pts: Vec<[f64; 2]> = o["anchors"]
        .as_array()
        .unwrap_or_else(|| panic!("{label}: no overlay: {v}"))
        .iter()
        .map(|p| [p[0].as_f64().unwrap(), p[1].as_f64().unwrap()])
        .collect();
    assert_eq!(pts.len(), 6, "{label}: six anchors on screen: {v}");
    let cabin = [
        o["cabin"][0].as_f64().unwrap(),
        o["cabin"][1].as_f64().unwrap(),
    ];
    pts.push(cabin);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for [x, y] in &pts {
        (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
    }
    let fill = ((x1 - x0) / w).max((y1 - y0) / h);
    let cabin_px = o["cabin_px"].as_f64().unwrap();
    eprintln!(
        "{label}: first view: anchors and cabin span {:.0} % × {:.0} % of the {w}×{h} canvas, cabin {cabin_px:.1} px across (radius)",
        100.0 * (x1 - x0) / w,
        100.0 * (y1 - y0) / h
    );
    assert!(
        x0 >= 0.0 && x1 <= w && y0 >= 0.0 && y1 <= h,
        "{label}: an anchor or the cabin off the canvas: {v}"
    );
    assert!(
        fill >= 0.8,
        "{label}: the cables fill {:.0} % of the canvas",
        100.0 * fill
    );
    assert!(
        (cabin[0] - 0.5 * w).abs() < 0.2 * w && (cabin[1] - 0.5 * h).abs() < 0.3 * h,
        "{label}: the cabin far from the middle: {v}"
    );
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS")
        && let Ok(el) = c.find(Locator::Id("view")).await
        && let Ok(png) = el.screenshot().await
    {
        std::fs::write(
            std::path::Path::new(&dir).join(format!("home-{}.png", label.replace('/', "-"))),
            png,
        )
        .unwrap();
    }
}

/// The plan editor's rows solved as soon as they are checked (no "Run plan"): each
/// observation's tension and winch speed and, from the plan's `simulate` block, its predicted
/// feed error (RMS, max) and verdict, equal to what the server answers for the same request;
/// the assumptions said under the rows; an over-budget row in the warning colour.
pub async fn plan_prediction(driver: &Driver, base: &str, backend: &str) {
    let label = format!("{backend}/plan prediction");
    let c = session(driver, backend).await;
    c.goto(&format!("{base}/?backend={backend}&mode=live"))
        .await
        .unwrap();
    wait_frames(&c, 10.0).await;
    js(
        &c,
        "document.getElementById('plan-box').open = true; return true",
    )
    .await;
    let rows_done = "const rs = [...document.querySelectorAll('#plan-rows tbody tr')]; return rs.length > 0 && !window.feedtrack.planRowsSolving && rs.every(r => !!r.dataset.verdict)";
    let dump = "return [window.feedtrack.planRowsSolving, [...document.querySelectorAll('#plan-rows tbody tr')].map(r => r.cells[6].textContent)]";
    wait_within(&c, rows_done, "every row's predicted feed error", 90, dump).await;
    let v = js(&c, "return [document.getElementById('plan-request').value, [...document.querySelectorAll('#plan-rows tbody tr')].map(r => [r.cells[6].textContent, r.dataset.verdict, r.querySelector('.tracking') ? getComputedStyle(r.querySelector('.tracking')).color : '']), document.getElementById('plan-sim-note').textContent, document.getElementById('plan-sim-note').dataset.on, !!window.feedtrack.plan, document.querySelectorAll('#plan-timeline .item').length]").await;
    let request: serde_json::Value = serde_json::from_str(v[0].as_str().unwrap()).unwrap();
    let note = v[2].as_str().unwrap();
    eprintln!("{label}: note: {note}");
    assert_eq!(v[3], "true", "{label}: {v}");
    for words in [
        "first 120 s of each observation only",
        "Assumed: wind 8 m/s",
        "pose measured at 10 Hz, 2 mm noise, 0.1 s late",
        "budget 100 mm",
    ] {
        assert!(
            note.contains(words),
            "{label}: the note lacks «{words}»: {note}"
        );
    }
    assert_eq!(
        (v[4].clone(), v[5].clone()),
        (json!(false), json!(0)),
        "{label}: solved without Run plan: {v}"
    );
    assert_eq!(request["simulate"]["duration_s"], 120, "{label}: {request}");
    // The server's answer to the same request: the rows say its numbers.
    let answer: serde_json::Value = reqwest::Client::new()
        .post(format!("{base}/api/v1/plan"))
        .json(&request)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let obs: Vec<&serde_json::Value> = answer["items"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|i| i["kind"] == "observation")
        .collect();
    let rows = v[1].as_array().unwrap();
    assert_eq!(rows.len(), obs.len(), "{label}: {v}");
    for (r, it) in rows.iter().zip(&obs) {
        let s = &it["tracking"]["summary"];
        let text = r[0].as_str().unwrap();
        let want = format!(
            "feed error, first 120 s: RMS {:.1} mm, max {:.1} mm",
            s["feed_error_mm"]["rms"].as_f64().unwrap(),
            s["feed_error_mm"]["max"].as_f64().unwrap()
        );
        eprintln!("{label}: row: {text}");
        assert!(text.contains(&want), "{label}: «{want}» not in «{text}»");
        assert!(
            text.contains("T ≤ ") && text.contains("winch ≤ "),
            "{label}: {text}"
        );
        assert_eq!(r[1], s["verdict"], "{label}: {r}");
        assert_eq!(
            s["verdict"], "within_budget",
            "{label}: the default plan in 8 m/s: {s}"
        );
        assert!(text.contains("within the 100 mm budget"), "{label}: {text}");
    }
    save(&c, "plan-box", &format!("plan-prediction-{backend}")).await;
    // A budget of 1 mm: every row over it, said in words and in the warning colour of the
    // editor's other violations.
    js(&c, "const ta = document.getElementById('plan-request'); const r = JSON.parse(ta.value); r.simulate.budget = {feed_error_mm: 1}; ta.value = JSON.stringify(r, null, 1); ta.dispatchEvent(new Event('input')); return true").await;
    wait_within(
        &c,
        "const rs = [...document.querySelectorAll('#plan-rows tbody tr')]; return !window.feedtrack.planRowsSolving && rs.every(r => r.dataset.verdict === 'over_budget')",
        "the rows over a 1 mm budget",
        90,
        dump,
    )
    .await;
    let v = js(&c, "const warn = document.createElement('td'); warn.className = 'check warn'; document.querySelector('#plan-rows tbody tr').append(warn); const want = getComputedStyle(warn).color; warn.remove(); return [want, [...document.querySelectorAll('#plan-rows .tracking')].map(e => [e.textContent, getComputedStyle(e).color]), document.getElementById('plan-sim-note').textContent]").await;
    for t in v[1].as_array().unwrap() {
        assert!(
            t[0].as_str().unwrap().contains("OVER the 1 mm budget"),
            "{label}: {t}"
        );
        assert_eq!(t[1], v[0], "{label}: not in the warning colour: {v}");
    }
    assert!(
        v[2].as_str().unwrap().contains("budget 1 mm"),
        "{label}: {v}"
    );
    save(&c, "plan-box", &format!("plan-prediction-over-{backend}")).await;
    c.close().await.unwrap();
}

async fn save(c: &Client, id: &str, name: &str) {
    if let Ok(dir) = std::env::var("FEEDTRACK_SCREENSHOTS")
        && let Ok(el) = c.find(Locator::Id(id)).await
        && let Ok(png) = el.screenshot().await
    {
        std::fs::write(std::path::Path::new(&dir).join(format!("{name}.png")), png).unwrap();
    }
}
