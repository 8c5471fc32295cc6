//! The engine on a clock the test controls: rate limits, the replay clock, `now` mode, frames
//! with their pose and measurements with their age — nothing here sleeps or depends on the hour.

use std::sync::Arc;
use std::time::Duration;

use feedtrack_api::ErrorCode;
use feedtrack_api::wire::{MeasuredJson, PlanRequest};
use feedtrack_solver::astro::Utc;
use feedtrack_solver::astro::sky::{self};
use feedtrack_solver::fixtures::presets::fast_like;
use serde_json::{Value, json};
use tokio::sync::oneshot;

use super::build::{build_run, build_schedule};
use super::clock::{Clock, ManualClock};
use super::engine::{CHANGE_EVERY, ClockOp, Command, Core, Gate};
use crate::serve::metrics::Metrics;

/// 2026-06-01T12:00:00Z.
const T0_MS: f64 = 1_780_315_200_000.0;

fn clock() -> Arc<ManualClock> {
    Arc::new(ManualClock::new(T0_MS))
}

fn core(clock: &Arc<ManualClock>, preset: &str, speed: f64) -> Core {
    let run = build_run(1, preset, None).expect("the preset's own trajectory builds");
    Core::new(run, speed, clock.clone(), Arc::new(Metrics::new()))
}

fn clock_op(core: &mut Core, op: ClockOp) -> Result<feedtrack_api::wire::ClockJson, ErrorCode> {
    let (tx, mut rx) = oneshot::channel();
    core.handle(Command::Clock(op, tx));
    rx.try_recv().expect("answered at once").map_err(|e| e.code)
}

fn measured(utc: Utc) -> MeasuredJson {
    serde_json::from_value(json!({
        "utc": utc.to_iso(), "position_m": [0.0, 0.0, 0.0],
        "quaternion_wxyz": [1.0, 0.0, 0.0, 0.0], "deviation_mm": 1.0,
        "tilt_deviation_deg": 0.0, "age_s": 0.0}))
    .unwrap()
}

fn latest_frame(core: &Core) -> Value {
    let p = core.frames().borrow().clone();
    let f = p.frame.as_ref().expect("a frame was published");
    serde_json::from_str(f.text.as_str()).unwrap()
}

#[test]
fn the_gate_limits_changes_by_the_injected_clock() {
    let c = clock();
    let gate = Gate::new(c.clone(), CHANGE_EVERY);
    gate.begin().unwrap().commit();
    c.advance(CHANGE_EVERY - Duration::from_millis(1));
    let e = gate.begin().err().expect("too soon");
    assert_eq!(e.code, ErrorCode::RateLimited);
    c.advance(Duration::from_millis(1));
    // A change that fails (its ticket dropped uncommitted) does not count…
    drop(gate.begin().expect("0.5 s later"));
    let t = gate
        .begin()
        .expect("a failed change leaves the limit as it was");
    // …and while one is being built, no other may start.
    assert_eq!(gate.begin().err().unwrap().code, ErrorCode::RateLimited);
    t.commit();
    assert_eq!(gate.begin().err().unwrap().code, ErrorCode::RateLimited);
}

#[test]
fn the_replay_clock_is_the_injected_clock() {
    let c = clock();
    let mut core = core(&c, "paper-3-cable", 2.0);
    let start = clock_op(&mut core, ClockOp::Query).unwrap().t_s;
    c.advance(Duration::from_millis(1500));
    let t = clock_op(&mut core, ClockOp::Query).unwrap().t_s;
    assert!(
        (t - start - 3.0).abs() < 1e-9,
        "speed 2 for 1.5 s: {start} → {t}"
    );
    clock_op(&mut core, ClockOp::Pause).unwrap();
    c.advance(Duration::from_secs(10));
    let paused = clock_op(&mut core, ClockOp::Query).unwrap();
    assert!(paused.paused && (paused.t_s - t).abs() < 1e-9);
    clock_op(&mut core, ClockOp::Resume).unwrap();
    clock_op(&mut core, ClockOp::Seek(start + 1.0)).unwrap();
    c.advance(Duration::from_millis(250));
    let s = clock_op(&mut core, ClockOp::Query).unwrap().t_s;
    assert!(
        (s - start - 1.5).abs() < 1e-9,
        "seek then 0.25 s at ×2: {s}"
    );
    assert_eq!(
        clock_op(&mut core, ClockOp::Seek(f64::NAN)).err(),
        Some(ErrorCode::InvalidInput)
    );
    assert_eq!(
        clock_op(&mut core, ClockOp::Speed(0.0)).err(),
        Some(ErrorCode::InvalidInput)
    );
    assert_eq!(
        clock_op(&mut core, ClockOp::Now).err(),
        Some(ErrorCode::InvalidInput),
        "no schedule is active"
    );
}

#[test]
fn a_frame_carries_the_pose_it_shows_and_no_frame_is_none() {
    let c = clock();
    let mut core = core(&c, "fast-like", 1.0);
    assert!(core.frames().borrow().frame.is_none(), "nothing solved yet");
    core.tick();
    let p = core.frames().borrow().clone();
    let f = p.frame.as_ref().unwrap();
    let json: Value = serde_json::from_str(f.text.as_str()).unwrap();
    for k in 0..3 {
        let wire = json["position_m"][k].as_f64().unwrap();
        assert!((wire - f.pose.position_m[k]).abs() < 1e-12);
    }
    assert_eq!(json["wall_ms"].as_f64().unwrap(), T0_MS);
}

#[test]
fn a_measurement_is_shown_with_its_age_by_the_injected_clock() {
    let c = clock();
    let mut core = core(&c, "fast-like", 1.0);
    core.handle(Command::Measured(
        Box::new(measured(c.utc())),
        Utc::from_unix_ms(T0_MS),
    ));
    c.advance(Duration::from_secs(2));
    core.tick();
    let f = latest_frame(&core);
    assert!((f["measured"]["age_s"].as_f64().unwrap() - 2.0).abs() < 1e-6);
}

/// A source near the zenith of the fast-like site at `now`.
fn zenith_source(now: Utc) -> sky::Source {
    let site = fast_like().system.site.unwrap();
    (0..360)
        .map(|ra| sky::Source {
            ra_deg: ra as f64,
            dec_deg: site.latitude_deg,
        })
        .max_by(|a, b| {
            let el = |s: &sky::Source| sky::observe(&site, now, *s, Default::default()).unwrap().1;
            el(a).total_cmp(&el(b))
        })
        .unwrap()
}

/// One observation of a zenith source from `from_s` after T0 for `duration_s`.
fn plan(from_s: f64, duration_s: f64) -> PlanRequest {
    let t0 = Utc::from_unix_ms(T0_MS);
    let src = zenith_source(t0);
    serde_json::from_value(
        json!({"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": src.ra_deg, "dec_deg": src.dec_deg, "name": "Z"},
         "start_utc": t0.plus_seconds(from_s).to_iso(), "duration_s": duration_s}]}),
    )
    .unwrap()
}

#[test]
fn a_schedule_is_followed_at_the_injected_wall_clock_and_deactivated() {
    let c = clock();
    let mut core = core(&c, "fast-like", 60.0);
    let built = build_schedule(7, "night", &plan(-60.0, 600.0), 2, "fast-like", c.utc()).unwrap();
    assert_eq!(built.starts_in_s, None, "it started a minute ago");
    let (tx, _rx) = oneshot::channel();
    core.handle(Command::Activate(Box::new(built), tx));
    // Published with the change itself: no client sees the replay's frame after the ack.
    let f = latest_frame(&core);
    assert_eq!(f["mode"], "now");
    core.tick();
    let f = latest_frame(&core);
    assert_eq!(f["mode"], "now");
    assert!(
        (f["t_s"].as_f64().unwrap() - 60.0).abs() < 1e-6,
        "{}",
        f["t_s"]
    );
    c.advance(Duration::from_secs(10));
    core.tick();
    let f = latest_frame(&core);
    assert!((f["t_s"].as_f64().unwrap() - 70.0).abs() < 1e-6);
    assert_eq!(f["utc"], Utc::from_unix_ms(T0_MS + 10_000.0).to_iso());
    assert_eq!(f["status"], "ok", "{f}");
    assert_eq!(
        clock_op(&mut core, ClockOp::Pause).err(),
        Some(ErrorCode::InvalidInput),
        "the replay clock does not apply in now mode"
    );
    core.handle(Command::Measured(Box::new(measured(c.utc())), c.utc()));
    core.tick();
    assert!(latest_frame(&core)["measured"].is_object());
    let (tx, mut rx) = oneshot::channel();
    core.handle(Command::Deactivate(7, tx));
    assert!(rx.try_recv().unwrap(), "it was the active one");
    core.tick();
    let f = latest_frame(&core);
    assert_eq!(f["mode"], "replay");
    assert!(
        f.get("measured").is_none(),
        "the schedule's telemetry no longer applies: {f}"
    );
}

#[test]
fn an_ended_schedule_is_refused_with_its_end_and_a_later_one_says_when_it_starts() {
    let c = clock();
    let e = build_schedule(1, "old", &plan(-7200.0, 600.0), 2, "fast-like", c.utc())
        .err()
        .expect("ended an hour and fifty minutes ago");
    let d = e.body().error;
    assert_eq!(d.code, ErrorCode::InvalidInput);
    assert_eq!(d.field.as_deref(), Some("end_utc"));
    assert!(d.message.contains("ended at"), "{}", d.message);
    let later = build_schedule(2, "later", &plan(300.0, 600.0), 3, "fast-like", c.utc()).unwrap();
    assert!((later.starts_in_s.unwrap() - 300.0).abs() < 1e-6);
    let wrong = build_schedule(3, "other", &plan(0.0, 600.0), 4, "paper-3-cable", c.utc());
    assert_eq!(
        wrong.err().unwrap().body().error.field.as_deref(),
        Some("plan.preset")
    );
}

#[test]
fn a_scenario_refusal_names_its_field_as_in_the_socket_op() {
    let t: feedtrack_api::wire::TrajectoryJson = serde_json::from_value(json!({
        "type": "waypoints", "step_s": 1.0,
        "waypoints": [
            {"t_s": 0.0, "position_m": [0.0, 0.0, -140.0]},
            {"t_s": 10.0, "position_m": [0.0, 0.0, -140.0],
             "orientation": {"quaternion_wxyz": [2.0, 0.0, 0.0, 0.0]}},
        ]
    }))
    .unwrap();
    let want = "trajectory.waypoints[1].orientation.quaternion_wxyz";
    let checked = super::build::validate_run("fast-like", Some(&t)).unwrap_err();
    assert_eq!(checked.code, ErrorCode::InvalidInput);
    assert_eq!(checked.field.as_deref(), Some(want), "{}", checked.message);
    let built = build_run(2, "fast-like", Some(&t)).err().unwrap();
    assert_eq!(built.field.as_deref(), Some(want), "{}", built.message);
    assert!(built.message.starts_with(want), "{}", built.message);
}

#[test]
fn scenario_messages_carry_their_scene_built_with_them() {
    // Replay: the path, the tension range and the cap map, in the message text itself.
    let run = build_run(1, "fast-like", None).unwrap();
    let m: Value = serde_json::from_str(run.scenario.text.as_str()).unwrap();
    let scene = &m["scene"];
    assert_eq!(scene["path_m"].as_array().unwrap().len(), 200);
    assert_eq!(scene["path_t_s"].as_array().unwrap().len(), 200);
    assert_eq!(scene["tension_range_n"].as_array().unwrap().len(), 2);
    assert_eq!(scene["cap"]["feasible"].as_array().unwrap().len(), 24 * 9);
    // Now mode: the schedule's first track, a track's 48 path points.
    let c = clock();
    let built = build_schedule(7, "night", &plan(-60.0, 600.0), 2, "fast-like", c.utc()).unwrap();
    let m: Value = serde_json::from_str(built.scenario.text.as_str()).unwrap();
    assert_eq!(m["mode"], "now");
    let path = m["scene"]["path_m"].as_array().unwrap().len();
    assert!((2..=48).contains(&path), "{path}");
    assert!(m["scene"]["cap"].is_object());
}
