//! The closed loop through the contract (`POST /simulate` with a `trajectory`): every new field
//! named when refused, the loop's work bounded before it runs, the samples' control part and
//! the summary's tracking totals, the same answer for the same seeds.

use feedtrack_api::ops::{self, Budget};
use feedtrack_api::wire::SimulateRequest;
use feedtrack_api::{ApiError, ErrorCode, parse};
use serde_json::{Value, json};

fn start(v: &Value) -> Result<ops::SimulationStream, ApiError> {
    let req: SimulateRequest = parse(v.to_string().as_bytes())?;
    ops::simulation_stream_within(&req, &Budget::default())
}

fn refusal(v: &Value) -> (ErrorCode, Option<String>, String) {
    match start(v) {
        Ok(_) => panic!("accepted: {v}"),
        Err(e) => (e.code(), e.field(), e.to_string()),
    }
}

/// A slow arc from 5° to 6° from the zenith, in wind.
fn base() -> Value {
    json!({
        "preset": "fast-like", "duration_s": 20, "output_step_s": 1,
        "trajectory": {"type": "focal_arc", "azimuth_deg": 90, "zenith_start_deg": 5,
                       "zenith_end_deg": 6, "duration_s": 60, "step_s": 1},
        "control": {"mode": "feedback"},
        "disturbances": {"wind": {"mean_speed_m_s": 8, "seed": 3},
                         "measurement": {"noise_mm": 2, "seed": 4}}
    })
}

fn set(v: &mut Value, path: &str, x: Value) {
    let mut at = v;
    let parts: Vec<&str> = path.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        at = &mut at[*p];
    }
    at[parts[parts.len() - 1]] = x;
}

#[test]
fn every_new_field_is_named_when_refused() {
    let cases: Vec<(&str, Value, &str)> = vec![
        ("control.rate_hz", json!(0), "control.rate_hz"),
        ("control.rate_hz", json!(1000), "control.rate_hz"),
        (
            "control.max_correction_m",
            json!(-1),
            "control.max_correction_m",
        ),
        (
            "control.gains",
            json!({"proportional": 11}),
            "control.gains.proportional",
        ),
        (
            "control.gains",
            json!({"damping_ratio": -0.1}),
            "control.gains.damping_ratio",
        ),
        (
            "control.winch",
            json!({"max_speed_m_s": 0}),
            "control.winch.max_speed_m_s",
        ),
        (
            "control.winch",
            json!({"bandwidth_hz": 1e9}),
            "control.winch.bandwidth_hz",
        ),
        (
            "control.winch",
            json!({"encoder_resolution_m": 1}),
            "control.winch.encoder_resolution_m",
        ),
        (
            "disturbances.wind.mean_speed_m_s",
            json!(100),
            "disturbances.wind.mean_speed_m_s",
        ),
        (
            "disturbances.wind.turbulence_intensity",
            json!(2),
            "disturbances.wind.turbulence_intensity",
        ),
        (
            "disturbances.measurement.noise_mm",
            json!(-1),
            "disturbances.measurement.noise_mm",
        ),
        (
            "disturbances.measurement.rate_hz",
            json!(0),
            "disturbances.measurement.rate_hz",
        ),
        // Seeds are int64 in the contract (Schemathesis sent 2^63 to a plan's simulate).
        (
            "disturbances.wind.seed",
            json!(9_223_372_036_854_775_808u64),
            "disturbances.wind.seed",
        ),
        (
            "disturbances.measurement.seed",
            json!(u64::MAX),
            "disturbances.measurement.seed",
        ),
        (
            "budget",
            json!({"feed_error_mm": 0}),
            "budget.feed_error_mm",
        ),
        (
            "trajectory.zenith_end_deg",
            json!(120),
            "trajectory.zenith_end_deg",
        ),
    ];
    for (path, value, field) in cases {
        let mut v = base();
        set(&mut v, path, value.clone());
        let (_, f, msg) = refusal(&v);
        assert_eq!(f.as_deref(), Some(field), "{path} = {value}: {msg}");
    }
    // Schemathesis: a budget of 5e-324 mm underflowed to 0 m and was refused as "got 0";
    // the contract's least budget, 0.001 mm, is checked in mm, as sent, and accepted.
    let mut v = base();
    set(&mut v, "budget", json!({"feed_error_mm": 5e-324}));
    let (_, f, msg) = refusal(&v);
    assert_eq!(f.as_deref(), Some("budget.feed_error_mm"), "{msg}");
    assert!(msg.contains("got 5e-324") && msg.contains("0.001"), "{msg}");
    set(&mut v, "budget", json!({"feed_error_mm": 0.001}));
    assert!(start(&v).is_ok());
    // Unknown fields are refused by name too.
    let mut v = base();
    set(&mut v, "control.gain", json!(1));
    let (code, _, msg) = refusal(&v);
    assert_eq!(code, ErrorCode::InvalidRequest, "{msg}");
    assert!(msg.contains("gain"), "{msg}");
}

#[test]
fn a_closed_loop_is_the_trajectory_s_alone() {
    // With winches: which one was meant?
    let mut v = base();
    set(
        &mut v,
        "winches",
        json!({"t_s": [0], "unstretched_lengths_m": [[327.0, 327.0, 327.0, 327.0, 327.0, 327.0]]}),
    );
    assert_eq!(refusal(&v).1.as_deref(), Some("winches"));
    // An initial pose: the loop starts at the trajectory's.
    let mut v = base();
    set(&mut v, "initial_pose", json!({"position_m": [0, 0, -160]}));
    assert_eq!(refusal(&v).1.as_deref(), Some("initial_pose"));
    // The loop's fields without a trajectory.
    for name in ["control", "disturbances", "budget"] {
        let mut v = json!({"preset": "fast-like", "duration_s": 5, "output_step_s": 1});
        v[name] = base()[name].clone();
        if name == "budget" {
            v[name] = json!({"feed_error_mm": 50});
        }
        assert_eq!(refusal(&v).1.as_deref(), Some(name), "{name}");
    }
}

#[test]
fn the_loop_s_work_is_bounded_before_it_runs() {
    // An hour at 100 Hz: 360 000 updates.
    let mut v = base();
    set(&mut v, "duration_s", json!(3600));
    set(&mut v, "output_step_s", json!(60));
    set(&mut v, "control.rate_hz", json!(100));
    let (code, field, msg) = refusal(&v);
    assert_eq!(code, ErrorCode::TooManySamples, "{msg}");
    assert_eq!(field.as_deref(), Some("control.rate_hz"), "{msg}");
}

fn run(v: &Value) -> Value {
    let req: SimulateRequest = parse(v.to_string().as_bytes()).unwrap();
    ops::simulate(&req).unwrap()
}

#[test]
fn samples_carry_the_loop_and_the_summary_its_totals() {
    let a = run(&base());
    let samples = a["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 21);
    for s in samples {
        let c = &s["control"];
        let e = c["feed_error_mm"].as_f64().unwrap();
        // The error is the distance between the sample's pose and the commanded one.
        let p: Vec<f64> = serde_json::from_value(s["pose"]["position_m"].clone()).unwrap();
        let q: Vec<f64> =
            serde_json::from_value(c["commanded_pose"]["position_m"].clone()).unwrap();
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        assert!((d * 1e3 - e).abs() < 1e-6 * e.max(1.0), "{d} vs {e}");
        assert_eq!(c["winches"].as_array().unwrap().len(), 6);
    }
    let t = &a["summary"]["tracking"];
    assert_eq!(t["mode"], "feedback");
    assert_eq!(t["updates"], 201);
    let (rms, max, p95) = (
        t["feed_error_mm"]["rms"].as_f64().unwrap(),
        t["feed_error_mm"]["max"].as_f64().unwrap(),
        t["feed_error_mm"]["p95"].as_f64().unwrap(),
    );
    assert!(rms > 0.0 && rms <= max && p95 <= max, "{t}");
    assert_eq!(t["verdict"], "within_budget");
    assert_eq!(t["budget_mm"], 100.0);
    // The header says what was assumed.
    let approx = a["model"]["approximations"].to_string();
    assert!(
        approx.contains("Kaimal") && approx.contains("encoder"),
        "{approx}"
    );
    // Same seeds, same answer; another gust seed, another.
    assert_eq!(run(&base()), a);
    let mut other = base();
    set(&mut other, "disturbances.wind.seed", json!(5));
    assert_ne!(run(&other)["summary"]["tracking"], a["summary"]["tracking"]);
}

#[test]
fn a_tight_budget_is_a_verdict_and_a_warning() {
    let mut v = base();
    set(&mut v, "budget", json!({"feed_error_mm": 0.01}));
    let a = run(&v);
    assert_eq!(a["summary"]["tracking"]["verdict"], "over_budget");
    let w = a["summary"]["warnings"].to_string();
    assert!(w.contains("budget"), "{w}");
    assert_eq!(a["summary"]["completed"], true);
}

#[test]
fn the_quasi_static_plant_runs_the_same_loop() {
    // Feedforward without disturbance: the quasi-static plant is the inverse problem's own
    // model plus the cables' Rayleigh mass, so the feed stays within a millimetre of the command.
    let mut v = base();
    set(&mut v, "cable_model", json!("quasi_static"));
    set(&mut v, "control", json!({"mode": "feedforward"}));
    v.as_object_mut().unwrap().remove("disturbances");
    let a = run(&v);
    assert_eq!(a["model"]["cable_model"], "quasi_static");
    assert_eq!(a["model"]["dof"], 6);
    assert_eq!(a["model"]["segments"], json!([]));
    let approx = a["model"]["approximations"].to_string();
    assert!(
        approx.contains("Rayleigh") && approx.contains("encoder"),
        "{approx}"
    );
    let t = &a["summary"]["tracking"];
    let rms = t["feed_error_mm"]["rms"].as_f64().unwrap();
    assert!(rms > 0.0 && rms <= 1.0, "{t}");
    assert_eq!(a["summary"]["completed"], true);
    // In the gusty wind, feedback holds it too.
    let mut w = base();
    set(&mut w, "cable_model", json!("quasi_static"));
    let b = run(&w);
    assert_eq!(b["summary"]["tracking"]["verdict"], "within_budget");
}
