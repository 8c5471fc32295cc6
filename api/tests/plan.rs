//! Observation plans against hand-checked cases: a source that sets, a slew too fast for the
//! winches, a gap too short for the slew, and a nominal schedule.

use feedtrack_api::ops as api;
use feedtrack_api::wire::{ItemKindJson, PlanAnswer, PlanRequest, WarningKindJson};
use feedtrack_solver::astro::Utc;
use serde_json::json;

#[path = "../../solver/tests/common/mod.rs"]
mod common;

use common::{START, transiting_ra};

fn plan(v: serde_json::Value) -> PlanAnswer {
    let req: PlanRequest = serde_json::from_value(v).unwrap();
    api::plan(&req).unwrap()
}

#[test]
fn a_source_that_sets_mid_observation() {
    let dec = 25.65; // through the zenith at transit; 40° away about 2.9 h later
    let p = plan(
        json!({"preset": "fast-like", "step_s": 60, "observations": [
        {"source": {"ra_deg": transiting_ra(dec), "dec_deg": dec, "name": "zenith source"}, "start_utc": START, "duration_s": 4 * 3600}]}),
    );
    assert_eq!(p.items.len(), 1);
    let o = &p.items[0];
    assert!(!o.ok);
    let w = o
        .warnings
        .iter()
        .find(|w| w.kind == WarningKindJson::NotObservable)
        .unwrap();
    assert!((2.5 * 3600.0..3.2 * 3600.0).contains(&w.t_s), "{w:?}");
    // From then on to the end: above the limit.
    assert!(
        (o.time_above_zenith_limit_s - (4.0 * 3600.0 - w.t_s)).abs() <= 120.0,
        "{}",
        o.time_above_zenith_limit_s
    );
    // While observable, the cables stay well in tension.
    assert!(
        o.cables
            .iter()
            .all(|c| c.tension_min_n.is_some_and(|t| t > 50_000.0)),
        "{:?}",
        o.cables
    );
}

#[test]
fn an_observation_wholly_beyond_the_limit_reports_its_duration_and_no_figures() {
    // Dec −40°: never within 40° of FAST's zenith (latitude 25.65°).
    let p = plan(
        json!({"preset": "fast-like", "step_s": 10, "observations": [
        {"source": {"ra_deg": 0.0, "dec_deg": -40.0, "name": "south"}, "start_utc": START, "duration_s": 1800}]}),
    );
    let o = &p.items[0];
    assert_eq!(o.solved_sample_count, 0);
    // The time, not samples × step (181 samples × 10 s would be 1 810 s).
    assert_eq!(o.time_above_zenith_limit_s, 1800.0);
    // Nothing solved: no tension or winch speed, never a 0 that reads as a slack cable.
    for c in &o.cables {
        assert_eq!(
            (c.tension_min_n, c.tension_max_n, c.max_length_rate_m_s),
            (None, None, None),
            "{c:?}"
        );
    }
    assert_eq!(o.max_winch_speed_m_s, None);
    let why = o.unsolved_reason.as_deref().unwrap_or_default();
    assert!(why.contains("zenith"), "{why}");
    let v = serde_json::to_value(o).unwrap();
    assert!(v["cables"][0]["tension_min_n"].is_null(), "{v}");
    // And in CSV: empty cells.
    let csv = feedtrack_api::encode::plan::plan_csv(&p).unwrap();
    let row = csv.lines().nth(1).unwrap();
    assert!(row.contains(",1,,,,1800,"), "{row}");
}

#[test]
fn a_slew_faster_than_the_winches_and_a_gap_too_short() {
    let (ra1, ra2) = (transiting_ra(10.0) - 20.0, transiting_ra(40.0) + 15.0);
    let obs = |gap_s: f64| {
        json!([
        {"source": {"ra_deg": ra1, "dec_deg": 10.0}, "start_utc": START, "duration_s": 600},
        {"source": {"ra_deg": ra2, "dec_deg": 40.0}, "start_utc": Utc::parse(START, "t").unwrap().plus_seconds(600.0 + gap_s).to_iso(), "duration_s": 600}])
    };
    // Generous gap, default limits: every item fine.
    let p = plan(json!({"preset": "fast-like", "step_s": 30, "observations": obs(3600.0)}));
    assert_eq!(
        p.items.iter().map(|i| i.kind).collect::<Vec<_>>(),
        [
            ItemKindJson::Observation,
            ItemKindJson::Slew,
            ItemKindJson::Observation
        ]
    );
    assert!(
        p.items.iter().all(|i| i.ok),
        "{:?}",
        p.items.iter().map(|i| &i.warnings).collect::<Vec<_>>()
    );
    let slew = &p.items[1];
    // The slew's winch speeds are far above the sidereal tracking ones.
    assert!(slew.max_winch_speed_m_s.unwrap() > 10.0 * p.items[0].max_winch_speed_m_s.unwrap());
    // A tight winch limit is broken during the slew, not while tracking.
    let p = plan(
        json!({"preset": "fast-like", "step_s": 30, "max_winch_speed_m_s": 0.02, "observations": obs(3600.0)}),
    );
    assert!(p.items[0].ok && p.items[2].ok);
    let w = p.items[1]
        .warnings
        .iter()
        .find(|w| w.kind == WarningKindJson::WinchSpeed)
        .expect("winch speed warning");
    assert!(
        w.cable.is_some() && w.t_s > 0.0 && w.t_s < p.items[1].duration_s,
        "{w:?} {}",
        p.items[1].duration_s
    );
    // A 10 s gap cannot hold a slew of tens of metres at ≤ 0.4 m/s.
    let p = plan(json!({"preset": "fast-like", "step_s": 30, "observations": obs(10.0)}));
    assert!(
        p.items[1]
            .warnings
            .iter()
            .any(|w| w.kind == WarningKindJson::NoTime)
    );
    assert_eq!(p.items_with_warnings, 1);
    assert!(
        feedtrack_api::encode::plan::plan_csv(&p)
            .unwrap()
            .lines()
            .count()
            == 1 + 3 * 6
    );
}

#[test]
fn plan_inputs_are_checked() {
    let bad = |v: serde_json::Value| {
        let req: PlanRequest = serde_json::from_value(v).unwrap();
        api::plan(&req)
            .unwrap_err()
            .body()
            .error
            .field
            .unwrap_or_default()
    };
    assert_eq!(
        bad(json!({"preset": "fast-like", "observations": []})),
        "observations"
    );
    assert_eq!(
        bad(json!({"preset": "fast-like", "step_s": 0, "observations": []})),
        "step_s"
    );
    assert_eq!(
        bad(json!({"preset": "fast-like", "observations": [
        {"source": {"ra_deg": 1, "dec_deg": 1}, "start_utc": "soon", "duration_s": 60}]})),
        "observations[0].start_utc"
    );
}
