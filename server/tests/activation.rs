//! Activation, deactivation and deletion of stored schedules against the real server: the
//! live run's change limit holds on REST as on the socket; concurrent changes never leave the
//! store's active schedule different from the one the engine follows; an ended schedule is
//! refused with its end, a later one says when it starts; an active schedule that ended while
//! the server was down is not followed after a restart.

mod common;

use std::time::{SystemTime, UNIX_EPOCH};

use common::Server;
use feedtrack_solver::astro::Utc;
use serde_json::{Value, json};

fn now() -> Utc {
    Utc::from_unix_ms(
        SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap()
            .as_secs_f64()
            * 1e3,
    )
}

/// A schedule of one observation from `from_s` (from now) for `duration_s`.
fn schedule(name: &str, from_s: f64, duration_s: f64) -> Value {
    let t = now();
    let src = common::zenith_source(t.plus_seconds(from_s + duration_s / 2.0));
    json!({"name": name, "plan": {"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg, "name": name},
         "start_utc": t.plus_seconds(from_s).to_iso(), "duration_s": duration_s}]}})
}

async fn post(s: &Server, path: &str, body: &Value) -> (u16, Value) {
    let resp = reqwest::Client::new()
        .post(s.url(path))
        .json(body)
        .send()
        .await
        .unwrap();
    let st = resp.status().as_u16();
    (st, resp.json().await.unwrap_or(Value::Null))
}

async fn create(s: &Server, body: &Value) -> i64 {
    let (st, v) = post(s, "/api/v1/schedules", body).await;
    assert_eq!(st, 201, "{v}");
    v["id"].as_i64().unwrap()
}

async fn list(s: &Server) -> Vec<Value> {
    let v: Value = reqwest::get(s.url("/api/v1/schedules"))
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    v["schedules"].as_array().unwrap().clone()
}

fn config(tag: &str, text: &str) -> String {
    let p = std::env::temp_dir().join(format!(
        "feedtrack-activation-{tag}-{}.toml",
        std::process::id()
    ));
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

#[tokio::test]
async fn rest_activation_has_the_sockets_change_limit_and_deactivation_does_not() {
    let s = Server::start(&[], &[]);
    let a = create(&s, &schedule("A", -60.0, 600.0)).await;
    let b = create(&s, &schedule("B", -60.0, 600.0)).await;
    let (st, v) = post(&s, &format!("/api/v1/schedules/{a}/activate"), &json!({})).await;
    assert_eq!((st, v["following"].as_bool()), (200, Some(true)), "{v}");
    let (st, v) = post(&s, &format!("/api/v1/schedules/{b}/activate"), &json!({})).await;
    assert_eq!(
        (st, v["error"]["code"].as_str()),
        (429, Some("rate_limited")),
        "{v}"
    );
    // Stopping is never rate-limited.
    let (st, v) = post(&s, &format!("/api/v1/schedules/{a}/deactivate"), &json!({})).await;
    assert_eq!(st, 200, "{v}");
    assert_eq!(
        (v["active"].as_bool(), v["following"].as_bool()),
        (Some(false), Some(false))
    );
    let rows = list(&s).await;
    assert!(
        rows.iter()
            .all(|r| r["active"] == false && r["following"] == false)
    );
    // Deactivating what is not active is a no-op; an unknown id is a 404.
    assert_eq!(
        post(&s, &format!("/api/v1/schedules/{b}/deactivate"), &json!({}))
            .await
            .0,
        200
    );
    assert_eq!(
        post(&s, "/api/v1/schedules/99999/deactivate", &json!({}))
            .await
            .0,
        404
    );
}

#[tokio::test]
async fn concurrent_changes_leave_the_store_and_the_followed_schedule_agreeing() {
    let cfg = config("concurrent", "[live]\nchange_every_s = 0.001\n");
    let s = Server::start(&["--config", &cfg], &[]);
    let mut ids = vec![];
    for k in 0..4 {
        ids.push(create(&s, &schedule(&format!("S{k}"), -60.0, 900.0)).await);
    }
    let client = reqwest::Client::new();
    let mut accepted = 0;
    for trial in 0..25 {
        let ops: Vec<_> = (0..16)
            .map(|k| {
                let id = ids[(trial + k) % ids.len()];
                let op = if (trial + k) % 3 == 0 {
                    "deactivate"
                } else {
                    "activate"
                };
                let req = client
                    .post(s.url(&format!("/api/v1/schedules/{id}/{op}")))
                    .json(&json!({}));
                tokio::spawn(async move { req.send().await.unwrap().status().as_u16() })
            })
            .collect();
        for o in ops {
            let st = o.await.unwrap();
            assert!(st == 200 || st == 429, "status {st}");
            accepted += usize::from(st == 200);
        }
        let rows = list(&s).await;
        let active: Vec<_> = rows.iter().filter(|r| r["active"] == true).collect();
        assert!(active.len() <= 1, "trial {trial}: {rows:?}");
        for r in &rows {
            assert_eq!(
                r["active"], r["following"],
                "trial {trial}: the store and the engine disagree: {rows:?}"
            );
        }
    }
    assert!(accepted > 25, "only {accepted} changes went through");
    // Deleting the followed one goes back to replay, in the store and the engine alike.
    // (Retried while the 1 ms change limit of this server refuses it.)
    let mut answer = (429, Value::Null);
    for _ in 0..1000 {
        answer = post(
            &s,
            &format!("/api/v1/schedules/{}/activate", ids[0]),
            &json!({}),
        )
        .await;
        if answer.0 != 429 {
            break;
        }
    }
    assert_eq!(answer.0, 200, "{}", answer.1);
    let r = reqwest::Client::new()
        .delete(s.url(&format!("/api/v1/schedules/{}", ids[0])))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
    assert!(list(&s).await.iter().all(|r| r["following"] == false));
}

#[tokio::test]
async fn an_ended_schedule_is_refused_with_its_end_and_a_later_one_says_when_it_starts() {
    let s = Server::start(&[], &[]);
    let old = create(&s, &schedule("yesterday", -86_400.0, 600.0)).await;
    let (st, v) = post(&s, &format!("/api/v1/schedules/{old}/activate"), &json!({})).await;
    assert_eq!(st, 422, "{v}");
    assert_eq!(v["error"]["field"], "end_utc", "{v}");
    assert!(
        v["error"]["message"].as_str().unwrap().contains("ended at"),
        "{v}"
    );
    assert!(list(&s).await.iter().all(|r| r["active"] == false));
    let later = create(&s, &schedule("later", 1800.0, 600.0)).await;
    let (st, v) = post(
        &s,
        &format!("/api/v1/schedules/{later}/activate"),
        &json!({}),
    )
    .await;
    assert_eq!(st, 200, "{v}");
    let starts_in = v["starts_in_s"].as_f64().unwrap();
    assert!((1790.0..=1800.0).contains(&starts_in), "{v}");
}

#[tokio::test]
async fn an_active_schedule_that_ended_while_the_server_was_down_is_not_followed() {
    let dir = std::env::temp_dir().join(format!(
        "feedtrack-activation-restart-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let dir = dir.to_string_lossy().into_owned();
    let id = {
        let s = Server::start(&["--data-dir", &dir], &[]);
        create(&s, &schedule("gone", -7200.0, 600.0)).await
    };
    // As if it had been active when it ended and the server stopped.
    let db = rusqlite::Connection::open(format!("{dir}/feedtrack.sqlite3")).unwrap();
    db.execute("UPDATE schedules SET active = 1 WHERE id = ?1", [id])
        .unwrap();
    drop(db);
    let s = Server::start(&["--data-dir", &dir], &[]);
    let rows = list(&s).await;
    let row = rows.iter().find(|r| r["id"] == id).unwrap();
    assert_eq!(
        (row["active"].as_bool(), row["following"].as_bool()),
        (Some(false), Some(false)),
        "{row}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[tokio::test]
async fn unknown_query_parameters_are_refused_everywhere_alike() {
    let s = Server::start(&[], &[]);
    for (path, field) in [
        ("/api/v1/presets?x=1", "x"),
        ("/api/v1/health?verbose=1", "verbose"),
        ("/api/v1/schedules?limit=1&offset=1", "offset"),
        ("/api/v1/schedules/1?full=1", "full"),
        ("/api/v1/telemetry?bogus=1", "bogus"),
        ("/api/v1/presets/fast-like/workspace?step=1", "step"),
        ("/api/v1/live?token=x&debug=1", "debug"),
    ] {
        let r = reqwest::get(s.url(path)).await.unwrap();
        assert_eq!(r.status(), 422, "{path}");
        let v: Value = r.json().await.unwrap();
        assert_eq!(
            (v["error"]["code"].as_str(), v["error"]["field"].as_str()),
            (Some("invalid_request"), Some(field)),
            "{path}: {v}"
        );
    }
    let r = reqwest::Client::new()
        .post(s.url("/api/v1/inverse?fast=1"))
        .json(&json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -140]}}))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 422);
    // What a route documents still passes.
    let r = reqwest::get(s.url("/api/v1/schedules?limit=5"))
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}
