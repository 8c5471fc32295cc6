//! Observation plans against hand-checked cases: a source that sets, a slew too fast for the
//! winches, a gap too short for the slew, and a nominal schedule.

use feedtrack_api::ops as api;
use feedtrack_api::wire::{ItemKindJson, PlanAnswer, PlanRequest, WarningKindJson};
use feedtrack_solver::astro::Utc;
use serde_json::json;
use std::time::{Duration, Instant};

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

/// Two sources through the zenith (transiting at START and 20 min later), 10 min each, with a
/// closed-loop prediction.
fn with_simulate(simulate: serde_json::Value) -> serde_json::Value {
    let (d1, d2) = (25.65, 20.0);
    let later = Utc::parse(START, "start")
        .unwrap()
        .plus_seconds(1200.0)
        .to_iso();
    json!({"preset": "fast-like", "step_s": 60, "observations": [
        {"source": {"ra_deg": transiting_ra(d1), "dec_deg": d1, "name": "first"},
         "start_utc": START, "duration_s": 600},
        {"source": {"ra_deg": transiting_ra(d1) + 5.0, "dec_deg": d2, "name": "second"},
         "start_utc": later, "duration_s": 600}],
        "simulate": simulate})
}

#[test]
fn a_plan_predicts_each_observation_s_tracking_error() {
    let gusty = json!({"duration_s": 60,
        "disturbances": {"wind": {"mean_speed_m_s": 8, "seed": 1},
                         "measurement": {"noise_mm": 2, "seed": 1}}});
    let p = plan(with_simulate(gusty.clone()));
    let observations: Vec<_> = p
        .items
        .iter()
        .filter(|i| i.kind == ItemKindJson::Observation)
        .collect();
    assert_eq!(observations.len(), 2);
    for o in &observations {
        let t = o.tracking.as_ref().expect("tracking");
        assert_eq!(t.simulated_s, 60.0);
        let s = t.summary.as_ref().unwrap_or_else(|| panic!("{t:?}"));
        // 60 s at 10 Hz, the first update at 0.
        assert_eq!(s.updates, 601);
        assert!(
            s.feed_error_mm.rms > 0.0 && s.feed_error_mm.rms < 100.0,
            "{s:?}"
        );
    }
    // Slews carry none.
    assert!(
        p.items
            .iter()
            .filter(|i| i.kind == ItemKindJson::Slew)
            .all(|i| i.tracking.is_none())
    );
    // The same seeds, the same prediction.
    assert_eq!(plan(with_simulate(gusty.clone())), p);
    // A budget the loop cannot hold is a warning on the item.
    let mut tight = gusty.clone();
    tight["budget"] = json!({"feed_error_mm": 0.5});
    let q = plan(with_simulate(tight));
    for o in q
        .items
        .iter()
        .filter(|i| i.kind == ItemKindJson::Observation)
    {
        assert!(!o.ok);
        assert!(
            o.warnings
                .iter()
                .any(|w| w.kind == WarningKindJson::TrackingBudget),
            "{:?}",
            o.warnings
        );
    }
    assert!(q.items_with_warnings >= 2);
    // CSV: each observation's rows carry its prediction, a slew's are empty.
    let csv = feedtrack_api::encode::plan::plan_csv(&q).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (rms, verdict) = (col("feed_error_rms_mm"), col("tracking_verdict"));
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        if cells[0] == "observation" {
            let o = &q.items[q.items.iter().position(|i| i.name == cells[2]).unwrap()];
            let s = o.tracking.as_ref().unwrap().summary.as_ref().unwrap();
            assert_eq!(
                cells[rms].parse::<f64>().unwrap(),
                s.feed_error_mm.rms,
                "{line}"
            );
            assert_eq!(cells[verdict], "over_budget", "{line}");
        } else {
            assert_eq!((cells[rms], cells[verdict]), ("", ""), "{line}");
        }
    }
}

#[test]
fn a_plan_s_closed_loop_is_the_simulation_of_its_track() {
    let p = plan(with_simulate(
        json!({"duration_s": 30, "control": {"mode": "feedforward"}}),
    ));
    let o = &p.items[0];
    let s = o.tracking.as_ref().unwrap().summary.as_ref().unwrap();
    let v = with_simulate(json!({}));
    let first = &v["observations"][0];
    let req: feedtrack_api::wire::SimulateRequest = serde_json::from_value(json!({
        "preset": "fast-like", "duration_s": 30, "output_step_s": 30,
        "trajectory": {"type": "track", "source": first["source"], "start_utc": first["start_utc"],
                       "duration_s": 30, "step_s": 60},
        "control": {"mode": "feedforward"}}))
    .unwrap();
    let direct = api::simulate(&req).unwrap();
    // (`api::simulate` re-reads its own JSON: the last digit of a number may differ.)
    fn close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        match (a, b) {
            (serde_json::Value::Number(x), serde_json::Value::Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                (x - y).abs() <= 1e-12 * x.abs().max(y.abs())
            }
            (serde_json::Value::Array(x), serde_json::Value::Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(x, y)| close(x, y))
            }
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                x.len() == y.len() && x.iter().all(|(k, v)| y.get(k).is_some_and(|w| close(v, w)))
            }
            _ => a == b,
        }
    }
    let mine = serde_json::to_value(s).unwrap();
    assert!(
        close(&mine, &direct["summary"]["tracking"]),
        "{mine} vs {}",
        direct["summary"]["tracking"]
    );
    // Feedforward without disturbance: within a millimetre.
    assert!(s.feed_error_mm.rms <= 1.0, "{s:?}");
}

#[test]
fn a_plan_s_simulate_fields_and_work_are_checked_before_any_solve() {
    let refusal = |sim: serde_json::Value| {
        let req: PlanRequest = serde_json::from_value(with_simulate(sim)).unwrap();
        let e = api::plan(&req).unwrap_err();
        (e.code().as_str().to_string(), e.field())
    };
    for (sim, code, field) in [
        (
            json!({"duration_s": 0}),
            "invalid_input",
            "simulate.duration_s",
        ),
        (
            json!({"duration_s": 4000}),
            "invalid_input",
            "simulate.duration_s",
        ),
        (
            json!({"control": {"rate_hz": 0}}),
            "invalid_input",
            "simulate.control.rate_hz",
        ),
        (
            json!({"disturbances": {"wind": {"mean_speed_m_s": -1}}}),
            "invalid_input",
            "simulate.disturbances.wind.mean_speed_m_s",
        ),
        (
            json!({"budget": {"feed_error_mm": 0}}),
            "invalid_input",
            "simulate.budget.feed_error_mm",
        ),
        // Schemathesis: a seed beyond int64 accepted while no observation was simulated.
        (
            json!({"disturbances": {"wind": {"mean_speed_m_s": 8, "seed": 9_223_372_036_854_775_808u64}}}),
            "invalid_input",
            "simulate.disturbances.wind.seed",
        ),
        // Two observations of 600 s at 10 Hz: 12 000 updates; at 40 Hz, 48 000: over the limit.
        (
            json!({"duration_s": 3600, "control": {"rate_hz": 40}}),
            "too_many_samples",
            "simulate.duration_s",
        ),
    ] {
        let t = Instant::now();
        assert_eq!(
            refusal(sim.clone()),
            (code.to_string(), Some(field.to_string())),
            "{sim}"
        );
        assert!(
            t.elapsed() < Duration::from_millis(500),
            "{sim}: {:?}",
            t.elapsed()
        );
    }
}

#[test]
fn an_observation_without_an_equilibrium_at_its_start_says_why_it_has_no_prediction() {
    // The README's example: at 18:00 UTC its second source is 43.6° from the zenith.
    let mut v: serde_json::Value =
        serde_json::from_str(include_str!("../../examples/requests/plan.json")).unwrap();
    v["simulate"] = json!({"duration_s": 10});
    let p = plan(v);
    let second = &p.items[2];
    assert_eq!(
        (second.name.as_str(), second.kind),
        ("B0329+54", ItemKindJson::Observation)
    );
    let t = second.tracking.as_ref().unwrap();
    assert!(t.summary.is_none());
    let why = t.unsimulated_reason.as_deref().unwrap();
    assert!(why.contains("beyond the 40° limit"), "{why}");
    // Nothing of it was simulated (not the 10 s asked).
    assert_eq!(t.simulated_s, 0.0);
    // The first is up: predicted.
    assert!(p.items[0].tracking.as_ref().unwrap().summary.is_some());
}
