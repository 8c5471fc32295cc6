//! The store against the real server: one server per data directory, a damaged file refused at
//! start, unreadable rows quarantined, `/health`'s store, a full database (507), schedules
//! paged and capped, query parameters checked, exports streamed in bounded memory, and
//! `Idempotency-Key` on `POST /schedules`.

mod common;

use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::Server;
use feedtrack_solver::astro::Utc;
use serde_json::{Value, json};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("feedtrack-store-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Runs `feedtrack serve ARGS` that must refuse to start: (exit code, stderr). Fails at once if
/// it announces itself instead, or if it neither exits nor listens within 60 s.
fn refused(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
        .arg("serve")
        .args(args)
        .args(["--bind", "127.0.0.1:0"])
        .env("RUST_LOG", "warn")
        .env_remove("FEEDTRACK_TOKEN")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out = std::thread::spawn(move || {
        let mut t = String::new();
        let _ = stdout.read_to_string(&mut t);
        t
    });
    let err = std::thread::spawn(move || {
        let mut t = String::new();
        let _ = stderr.read_to_string(&mut t);
        t
    });
    let t0 = Instant::now();
    let code = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st.code().unwrap_or(-1);
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!(
                "feedtrack serve {args:?} did not refuse to start: {}",
                out.join().unwrap()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = out.join().unwrap();
    assert!(
        !out.contains("listening"),
        "it started instead of refusing: {out}"
    );
    (code, err.join().unwrap())
}

async fn post(
    url: &str,
    body: &Value,
    headers: &[(&str, &str)],
) -> (u16, Value, reqwest::header::HeaderMap) {
    let mut r = reqwest::Client::new().post(url).json(body);
    for (k, v) in headers {
        r = r.header(*k, *v);
    }
    let resp = r.send().await.unwrap();
    let status = resp.status().as_u16();
    let h = resp.headers().clone();
    (status, resp.json().await.unwrap_or(Value::Null), h)
}

async fn get(url: &str) -> (u16, String, reqwest::header::HeaderMap) {
    let resp = reqwest::get(url).await.unwrap();
    let h = resp.headers().clone();
    (resp.status().as_u16(), resp.text().await.unwrap(), h)
}

async fn get_json(url: &str) -> (u16, Value) {
    let (st, t, _) = get(url).await;
    (st, serde_json::from_str(&t).unwrap_or(Value::Null))
}

async fn health(s: &Server) -> Value {
    let (st, h) = get_json(&s.url("/api/v1/health")).await;
    assert_eq!(st, 200, "{h}");
    assert_eq!(h["status"], "ok", "{h}");
    h
}

/// A short plan of one observation of a source near the zenith now.
fn plan_now() -> Value {
    let now = Utc::from_unix_ms(common::now_ms());
    let src = common::zenith_source(now);
    json!({"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg, "name": "Up"},
         "start_utc": now.plus_seconds(-30.0).to_iso(), "duration_s": 120}]})
}

async fn create(s: &Server, name: &str, plan: &Value) -> i64 {
    let (st, c, _) = post(
        &s.url("/api/v1/schedules"),
        &json!({"name": name, "plan": plan}),
        &[],
    )
    .await;
    assert_eq!(st, 201, "{c}");
    c["id"].as_i64().unwrap()
}

/// Cable lengths of a pose of the live preset.
async fn lengths(s: &Server) -> Vec<f64> {
    let (st, inv, _) = post(
        &s.url("/api/v1/inverse"),
        &json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161.67]}}),
        &[],
    )
    .await;
    assert_eq!(st, 200, "{inv}");
    inv["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["unstretched_length_m"].as_f64().unwrap())
        .collect()
}

fn db_of(dir: &Path) -> PathBuf {
    dir.join("feedtrack.sqlite3")
}

#[tokio::test]
async fn a_second_server_on_one_data_directory_refuses_naming_the_first() {
    let dir = temp_dir("lock");
    let a = Server::start(&["--data-dir", s(&dir)], &[]);
    let pid = a.child.id().to_string();
    // Exclusive locking mode: the WAL index is in the server's memory, no -shm file.
    assert!(dir.join("feedtrack.sqlite3").exists());
    assert!(
        !dir.join("feedtrack.sqlite3-shm").exists(),
        "a -shm file exists: the database is not in exclusive locking mode"
    );
    let lock = std::fs::read_to_string(dir.join("feedtrack.lock")).unwrap();
    assert!(lock.contains(&format!("pid={pid}")), "{lock}");
    assert!(lock.contains(&a.addr), "{lock}");
    let (code, err) = refused(&["--data-dir", s(&dir)]);
    assert_ne!(code, 0, "{err}");
    for want in [&pid[..], &a.addr[..], "feedtrack.lock", s(&dir)] {
        assert!(err.contains(want), "the refusal names {want:?}: {err}");
    }
    // The first one goes on, its lock file untouched.
    assert_eq!(health(&a).await["store"]["state"], "ok");
    assert_eq!(
        std::fs::read_to_string(dir.join("feedtrack.lock")).unwrap(),
        lock
    );
    // Killed, it leaves its lock file behind, and that blocks nobody.
    drop(a);
    let b = Server::start(&["--data-dir", s(&dir)], &[]);
    let lock = std::fs::read_to_string(dir.join("feedtrack.lock")).unwrap();
    assert!(lock.contains(&format!("pid={}", b.child.id())), "{lock}");
    assert_eq!(health(&b).await["store"]["state"], "ok");
    drop(b);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn a_damaged_database_refuses_to_start_and_says_what_to_do() {
    let dir = temp_dir("damaged");
    drop(Server::start(&["--data-dir", s(&dir)], &[]));
    let db = db_of(&dir);
    {
        let c = rusqlite::Connection::open(&db).unwrap();
        let text = "x".repeat(1000);
        let t = c.unchecked_transaction().unwrap();
        for k in 0..3000 {
            t.execute(
                "INSERT INTO telemetry (utc_ms, received_ms, measurement_json, measured_json) \
                 VALUES (?1, ?1, ?2, ?2)",
                rusqlite::params![common::now_ms() + k as f64, text],
            )
            .unwrap();
        }
        t.commit().unwrap();
        c.execute_batch("PRAGMA wal_checkpoint(TRUNCATE)").unwrap();
    }
    // Garbage over a whole page in the middle of the file.
    let len = std::fs::metadata(&db).unwrap().len();
    let pages = len / 4096;
    assert!(pages > 100, "{pages} pages");
    let mut f = std::fs::OpenOptions::new().write(true).open(&db).unwrap();
    f.seek(SeekFrom::Start(pages / 2 * 4096)).unwrap();
    f.write_all(&[0x5a; 4096]).unwrap();
    f.sync_all().unwrap();
    drop(f);
    let (code, err) = refused(&["--data-dir", s(&dir)]);
    assert_ne!(code, 0, "{err}");
    for want in [s(&db), "damaged", "mv ", "aside"] {
        assert!(err.contains(want), "the refusal says {want:?}: {err}");
    }
    // Moved aside as it says, the server starts on a new, empty database.
    std::fs::rename(&db, dir.join("feedtrack.sqlite3.damaged")).unwrap();
    let srv = Server::start(&["--data-dir", s(&dir)], &[]);
    let h = health(&srv).await;
    assert_eq!(h["store"]["state"], "ok", "{h}");
    let (st, body, _) = get(&srv.url("/api/v1/telemetry")).await;
    assert_eq!((st, body.len()), (200, 0));
    drop(srv);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn unreadable_schedule_rows_are_quarantined_and_the_server_starts() {
    let dir = temp_dir("quarantine");
    let db = db_of(&dir);
    let (bad_plan, bad_report, good) = {
        let srv = Server::start(&["--data-dir", s(&dir)], &[]);
        let plan = plan_now();
        let ids = (
            create(&srv, "bad plan", &plan).await,
            create(&srv, "bad report", &plan).await,
            create(&srv, "good", &plan).await,
        );
        // The one with the bad plan is the active one: it stopped the start before.
        let (st, a, _) = post(
            &srv.url(&format!("/api/v1/schedules/{}/activate", ids.0)),
            &json!({}),
            &[],
        )
        .await;
        assert_eq!(st, 200, "{a}");
        ids
    };
    {
        let c = rusqlite::Connection::open(&db).unwrap();
        c.execute(
            "UPDATE schedules SET plan_json = '{\"preset\": ' WHERE id = ?1",
            [bad_plan],
        )
        .unwrap();
        // Text that is not UTF-8.
        c.execute(
            "UPDATE schedules SET report_json = CAST(x'7bc328' AS TEXT) WHERE id = ?1",
            [bad_report],
        )
        .unwrap();
    }
    let srv = Server::start(&["--data-dir", s(&dir)], &[]);
    let h = health(&srv).await;
    assert_eq!(h["store"]["quarantined"], 2, "{h}");
    assert_eq!(h["store"]["schedules"], 1, "{h}");
    assert_eq!(h["store"]["state"], "ok", "{h}");
    assert_eq!(h["store"]["path"], s(&db), "{h}");
    let (st, list) = get_json(&srv.url("/api/v1/schedules")).await;
    assert_eq!(st, 200);
    let ids: Vec<i64> = list["schedules"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["id"].as_i64().unwrap())
        .collect();
    assert_eq!(ids, [good], "{list}");
    assert_eq!(
        get_json(&srv.url(&format!("/api/v1/schedules/{bad_plan}")))
            .await
            .0,
        404
    );
    assert_eq!(
        get_json(&srv.url(&format!("/api/v1/schedules/{good}")))
            .await
            .0,
        200
    );
    drop(srv);
    // Kept aside with their reasons, counted once.
    {
        let c = rusqlite::Connection::open(&db).unwrap();
        let mut q = c
            .prepare("SELECT row_id, reason, typeof(report_json) FROM quarantine ORDER BY row_id")
            .unwrap();
        let rows: Vec<(i64, String, String)> = q
            .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(rows.len(), 2, "{rows:?}");
        assert_eq!(rows[0].0, bad_plan);
        assert!(rows[0].1.contains("plan_json"), "{rows:?}");
        assert_eq!(rows[1].0, bad_report);
        assert!(
            rows[1].1.contains("report_json") && rows[1].1.contains("UTF-8"),
            "{rows:?}"
        );
        assert_eq!(rows[1].2, "text");
    }
    let srv = Server::start(&["--data-dir", s(&dir)], &[]);
    let h = health(&srv).await;
    assert_eq!(
        (&h["store"]["quarantined"], &h["store"]["schedules"]),
        (&json!(2), &json!(1)),
        "{h}"
    );
    drop(srv);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn health_reports_the_store() {
    let srv = Server::start(&[], &[]);
    let h = health(&srv).await;
    assert_eq!(
        h["store"],
        json!({"state": "ok", "path": null, "quarantined": 0, "schedules": 0, "max_schedules": 1000}),
        "{h}"
    );
    for k in ["version", "uptime_s", "live_preset"] {
        assert!(h.get(k).is_some(), "{k}: {h}");
    }
}

#[tokio::test]
async fn a_full_database_is_507_storage_full_and_reads_go_on() {
    let dir = temp_dir("full");
    let srv = Server::start(
        &["--data-dir", s(&dir)],
        &[("FEEDTRACK_TEST_MAX_PAGES", "48")],
    );
    let lengths = lengths(&srv).await;
    let (mut stored, mut refusal) = (0usize, None);
    for _ in 0..5000 {
        let utc = Utc::from_unix_ms(common::now_ms()).to_iso();
        let (st, m, _) = post(
            &srv.url("/api/v1/telemetry"),
            &json!({"utc": utc, "unstretched_lengths_m": lengths}),
            &[],
        )
        .await;
        match st {
            200 => stored += 1,
            507 => {
                refusal = Some(m);
                break;
            }
            _ => panic!("{st} {m}"),
        }
    }
    let e = refusal.expect("the capped database fills up");
    assert!(stored > 10, "{stored} stored before it was full");
    assert_eq!(e["error"]["code"], "storage_full", "{e}");
    assert!(
        e["error"]["message"].as_str().unwrap().contains("full"),
        "{e}"
    );
    // Still full for the next write; reads and /health go on and say so.
    let utc = Utc::from_unix_ms(common::now_ms()).to_iso();
    let (st, _, _) = post(
        &srv.url("/api/v1/telemetry"),
        &json!({"utc": utc, "unstretched_lengths_m": lengths}),
        &[],
    )
    .await;
    assert_eq!(st, 507);
    let h = health(&srv).await;
    assert_eq!(h["store"]["state"], "full", "{h}");
    let (st, nd, _) = get(&srv.url("/api/v1/telemetry")).await;
    assert_eq!(st, 200);
    assert_eq!(nd.lines().count(), stored, "every acknowledged measurement");
    let (st, csv, _) = get(&srv.url("/api/v1/telemetry?format=csv")).await;
    assert_eq!((st, csv.lines().count()), (200, stored + 1));
    assert_eq!(get_json(&srv.url("/api/v1/schedules")).await.0, 200);
    // A schedule may still fit in a page's free room; a few more do not.
    let plan = plan_now();
    let mut answers = Vec::new();
    for _ in 0..20 {
        let (st, e, _) = post(
            &srv.url("/api/v1/schedules"),
            &json!({"name": "no room", "plan": plan}),
            &[],
        )
        .await;
        answers.push(st);
        if st != 201 {
            assert_eq!(
                (st, &e["error"]["code"]),
                (507, &json!("storage_full")),
                "{e}"
            );
            break;
        }
    }
    assert_eq!(answers.last(), Some(&507), "{answers:?}");
    drop(srv);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `(status, error code, field)` of a GET.
async fn refusal(url: &str) -> (u16, Value, Value) {
    let (st, e) = get_json(url).await;
    (st, e["error"]["code"].clone(), e["error"]["field"].clone())
}

#[tokio::test]
async fn schedules_are_paged_and_capped_and_query_parameters_are_checked() {
    let dir = temp_dir("cap");
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("feedtrack.toml");
    std::fs::write(&config, "max_schedules = 3\n").unwrap();
    let srv = Server::start(&["--config", s(&config)], &[]);
    let plan = plan_now();
    let (a, b, c) = (
        create(&srv, "a", &plan).await,
        create(&srv, "b", &plan).await,
        create(&srv, "c", &plan).await,
    );
    let url = srv.url("/api/v1/schedules");
    let (st, e, _) = post(&url, &json!({"name": "d", "plan": plan}), &[]).await;
    assert_eq!(st, 507, "{e}");
    assert_eq!(e["error"]["code"], "storage_full", "{e}");
    let m = e["error"]["message"].as_str().unwrap();
    assert!(m.contains("max_schedules") && m.contains('3'), "{e}");
    assert_eq!(health(&srv).await["store"]["schedules"], 3);
    // Pages, newest first.
    let ids = |t: &str| -> Vec<i64> {
        let v: Value = serde_json::from_str(t).unwrap();
        v["schedules"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["id"].as_i64().unwrap())
            .collect()
    };
    let (st, t, h) = get(&format!("{url}?limit=2")).await;
    assert_eq!(st, 200, "{t}");
    assert_eq!(ids(&t), [c, b]);
    let next = h["x-feedtrack-next-after"].to_str().unwrap().to_string();
    assert_eq!(next, b.to_string());
    let (st, t, h) = get(&format!("{url}?limit=2&after={next}")).await;
    assert_eq!((st, ids(&t)), (200, vec![a]));
    assert!(h.get("x-feedtrack-next-after").is_none());
    let (_, t, h) = get(&url).await;
    assert_eq!(ids(&t), [c, b, a]);
    assert!(h.get("x-feedtrack-next-after").is_none());
    // Deleting one makes room again.
    let d = reqwest::Client::new()
        .delete(srv.url(&format!("/api/v1/schedules/{a}")))
        .send()
        .await
        .unwrap();
    assert_eq!(d.status().as_u16(), 200);
    create(&srv, "d", &plan).await;
    // Every query is checked, parameter by parameter; an unknown one is refused by name.
    for (path, field, code) in [
        ("/api/v1/schedules?bogus=1", "bogus", "invalid_request"),
        (
            "/api/v1/schedules?limit=2&bogus=1",
            "bogus",
            "invalid_request",
        ),
        ("/api/v1/schedules?limit=0", "limit", "invalid_input"),
        ("/api/v1/schedules?limit=1001", "limit", "invalid_input"),
        ("/api/v1/schedules?limit=x", "limit", "invalid_request"),
        (
            "/api/v1/schedules?limit=1&limit=2",
            "limit",
            "invalid_request",
        ),
        ("/api/v1/schedules?after=0", "after", "invalid_input"),
        ("/api/v1/schedules?after=abc", "after", "invalid_request"),
        ("/api/v1/telemetry?bogus=1", "bogus", "invalid_request"),
        ("/api/v1/telemetry?limit=abc", "limit", "invalid_request"),
        ("/api/v1/telemetry?limit=100001", "limit", "invalid_input"),
        ("/api/v1/telemetry?format=xml", "format", "invalid_request"),
        ("/api/v1/telemetry?after=1", "after", "invalid_input"),
        ("/api/v1/telemetry?from=nope", "from", "invalid_input"),
        (
            "/api/v1/presets/fast-like/workspace?bogus=1",
            "bogus",
            "invalid_request",
        ),
        (
            "/api/v1/presets/fast-like/workspace?azimuth_step_deg=x",
            "azimuth_step_deg",
            "invalid_request",
        ),
    ] {
        let (st, got_code, got_field) = refusal(&srv.url(path)).await;
        assert_eq!(
            (st, got_code, got_field),
            (422, json!(code), json!(field)),
            "{path}"
        );
    }
    let (_, e) = get_json(&srv.url("/api/v1/telemetry?bogus=1")).await;
    assert!(
        e["error"]["message"].as_str().unwrap().contains("`bogus`"),
        "{e}"
    );
    drop(srv);
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn an_idempotency_key_makes_a_retry_safe() {
    let srv = Server::start(&[], &[]);
    let url = srv.url("/api/v1/schedules");
    let body = json!({"name": "tonight", "plan": plan_now()});
    let (st, first, h) = post(&url, &body, &[("idempotency-key", "k-1")]).await;
    assert_eq!(st, 201, "{first}");
    assert!(h.get("idempotent-replayed").is_none());
    let id = first["id"].as_i64().unwrap();
    // The same request again: the same answer, nothing new.
    let (st, again, h) = post(&url, &body, &[("idempotency-key", "k-1")]).await;
    assert_eq!(st, 201, "{again}");
    assert_eq!(h["idempotent-replayed"], "true");
    assert_eq!(h["location"], format!("/api/v1/schedules/{id}"));
    assert_eq!(again, first);
    assert_eq!(health(&srv).await["store"]["schedules"], 1);
    // The same key with another request is refused by name.
    let mut other = body.clone();
    other["name"] = json!("tomorrow");
    let (st, e, _) = post(&url, &other, &[("idempotency-key", "k-1")]).await;
    assert_eq!(st, 422, "{e}");
    assert_eq!(e["error"]["field"], "Idempotency-Key", "{e}");
    assert!(
        e["error"]["message"]
            .as_str()
            .unwrap()
            .contains(&id.to_string()),
        "{e}"
    );
    // Malformed keys.
    let long = "k".repeat(256);
    for bad in ["", "   ", &long[..]] {
        let (st, e, _) = post(&url, &body, &[("idempotency-key", bad)]).await;
        assert_eq!(
            (st, &e["error"]["field"]),
            (422, &json!("Idempotency-Key")),
            "{bad:?}: {e}"
        );
    }
    // Concurrent retries with a new key store one schedule.
    let answers = futures_util::future::join_all(
        (0..3).map(|_| post(&url, &other, &[("idempotency-key", "k-2")])),
    )
    .await;
    let ids: Vec<i64> = answers
        .iter()
        .map(|(st, v, _)| {
            assert_eq!(*st, 201, "{v}");
            v["id"].as_i64().unwrap()
        })
        .collect();
    assert!(ids.iter().all(|i| *i == ids[0] && *i != id), "{ids:?}");
    assert_eq!(health(&srv).await["store"]["schedules"], 2);
    // Without a key, the same request is a new schedule; deleting a schedule frees its key.
    let (st, v, _) = post(&url, &body, &[]).await;
    assert_eq!(st, 201);
    assert_ne!(v["id"].as_i64().unwrap(), id);
    let d = reqwest::Client::new()
        .delete(srv.url(&format!("/api/v1/schedules/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(d.status().as_u16(), 200);
    let (st, v, h) = post(&url, &other, &[("idempotency-key", "k-1")]).await;
    assert_eq!(st, 201, "{v}");
    assert!(h.get("idempotent-replayed").is_none());
    assert_eq!(v["name"], "tomorrow");
}

#[tokio::test]
async fn exports_stream_in_bounded_memory_and_page_exactly() {
    const ROWS: usize = 20_000;
    let dir = temp_dir("export");
    let db = db_of(&dir);
    {
        let srv = Server::start(&["--data-dir", s(&dir)], &[]);
        let lengths = lengths(&srv).await;
        let utc = Utc::from_unix_ms(common::now_ms()).to_iso();
        let (st, m, _) = post(
            &srv.url("/api/v1/telemetry"),
            &json!({"utc": utc, "unstretched_lengths_m": lengths, "tensions_n": vec![1e6; 6]}),
            &[],
        )
        .await;
        assert_eq!(st, 200, "{m}");
    }
    // Copies of that real measurement, an instant each, written straight into the database.
    let base = (common::now_ms() - 6.0 * 3600e3).floor();
    let (real_utc_ms, real_utc) = {
        let c = rusqlite::Connection::open(&db).unwrap();
        let (utc_ms, m, d): (f64, String, String) = c
            .query_row(
                "SELECT utc_ms, measurement_json, measured_json FROM telemetry",
                [],
                |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
            )
            .unwrap();
        let mut m: Value = serde_json::from_str(&m).unwrap();
        let real_utc = m["utc"].clone();
        let t = c.unchecked_transaction().unwrap();
        {
            let mut q = t
                .prepare(
                    "INSERT INTO telemetry (utc_ms, received_ms, measurement_json, measured_json) \
                     VALUES (?1, ?2, ?3, ?4)",
                )
                .unwrap();
            for k in 0..ROWS - 1 {
                let ms = base + k as f64 * 1000.0;
                m["utc"] = json!(Utc::from_unix_ms(ms).to_iso());
                q.execute(rusqlite::params![ms, common::now_ms(), m.to_string(), d])
                    .unwrap();
            }
        }
        t.commit().unwrap();
        (utc_ms, real_utc)
    };
    // Ids 2..=ROWS in instant order, then the real one (id 1, now).
    let cursor = |k: usize| format!("{}:{}", base + k as f64 * 1000.0, k + 2);
    let srv = Server::start(&["--data-dir", s(&dir)], &[]);
    let client = reqwest::Client::new();
    let url = srv.url("/api/v1/telemetry");
    // 24 at once: the first max_exports stream; their bodies are not read until every answer
    // has its headers, so the slots stay taken and the rest are refused at once.
    let answers = futures_util::future::join_all((0..24).map(|_| client.get(&url).send())).await;
    let (mut streamed, mut busy) = (Vec::new(), Vec::new());
    for a in answers {
        let a = a.unwrap();
        match a.status().as_u16() {
            200 => streamed.push(a),
            503 => busy.push(a.json::<Value>().await.unwrap()),
            st => panic!("{st}"),
        }
    }
    let n = streamed.len();
    let bodies = futures_util::future::join_all(streamed.into_iter().map(|a| a.text())).await;
    let rss = common::peak_rss_mb(srv.child.id());
    eprintln!(
        "24 exports of {ROWS} rows: {} busy, peak RSS {rss:.0} MB",
        busy.len()
    );
    assert!(rss > 0.0 && rss <= 300.0, "peak RSS {rss} MB");
    assert!(
        (1..=4).contains(&n) && busy.len() + n == 24,
        "{n} streamed, {} busy",
        busy.len()
    );
    for e in &busy {
        assert_eq!(e["error"]["code"], "busy", "{e}");
        assert!(
            e["error"]["message"]
                .as_str()
                .unwrap()
                .contains("max_exports"),
            "{e}"
        );
    }
    for b in bodies {
        let b = b.unwrap();
        let lines: Vec<&str> = b.lines().collect();
        assert_eq!(lines.len(), ROWS);
        let first: Value = serde_json::from_str(lines[0]).unwrap();
        let last: Value = serde_json::from_str(lines[ROWS - 1]).unwrap();
        assert_eq!(
            first["measurement"]["utc"],
            json!(Utc::from_unix_ms(base).to_iso())
        );
        assert_eq!(last["measurement"]["utc"], real_utc);
    }
    // Pages: exactly the rows of one query, the cursor of the limit-th row, nothing repeated.
    let mut seen = std::collections::HashSet::new();
    let mut after = String::new();
    for (k, want) in [(0usize, 7000usize), (1, 7000), (2, 6000)] {
        let (st, t, h) = get(&format!("{url}?limit=7000{after}")).await;
        assert_eq!(st, 200);
        assert_eq!(t.lines().count(), want, "page {k}");
        for l in t.lines() {
            let v: Value = serde_json::from_str(l).unwrap();
            assert!(
                seen.insert(v["measurement"]["utc"].to_string()),
                "repeated: {l}"
            );
        }
        match h.get("x-feedtrack-next-after") {
            Some(n) => {
                assert_eq!(n.to_str().unwrap(), cursor(7000 * (k + 1) - 1), "page {k}");
                after = format!("&after={}", n.to_str().unwrap());
            }
            None => assert_eq!(k, 2, "only the last page is not cut"),
        }
    }
    assert_eq!(seen.len(), ROWS);
    // The page's end is the real one's cursor: a page of exactly the rows left is not cut.
    let (_, t, h) = get(&format!("{url}?limit=1&after={}", cursor(ROWS - 2))).await;
    assert_eq!(t.lines().count(), 1);
    assert!(h.get("x-feedtrack-next-after").is_none(), "{real_utc_ms}");
    // CSV streams too: a header with every cable, then a row per measurement.
    let (st, csv, _) = get(&format!("{url}?format=csv&limit=1200")).await;
    assert_eq!(st, 200);
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("utc,position_x_m,") && header.contains("tension_residual_6_n"),
        "{header}"
    );
    assert_eq!(lines.count(), 1200);
    drop(srv);
    let _ = std::fs::remove_dir_all(&dir);
}
