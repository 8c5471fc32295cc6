//! Property test over the request types: valid requests mutated at random (each number
//! replaced by an extreme, a wrong type, a missing field) and arbitrary JSON. Whatever comes in,
//! an operation answers with finite numbers only, or with an error whose code and message are
//! set — never a panic. Bounded: a fixed number of cases per operation (CI runs it every time).

use feedtrack_api::finite::first_non_finite;
use feedtrack_api::{ApiError, ops, parse};
use proptest::prelude::*;
use serde_json::{Value, json};

fn seeds() -> Vec<(&'static str, Value)> {
    vec![
        (
            "cable",
            json!({"span_m": 300, "rise_m": 100, "weight_n_per_m": 88, "ea_n": 1.8e8,
                         "unstretched_length_m": 320, "curve_points": 5}),
        ),
        (
            "inverse",
            json!({"preset": "fast-like", "pose": {"position_m": [-27.6, 47.9, -151.9],
                           "orientation": {"axis": [0.866, 0.5, 0], "angle_deg": 14}},
                           "motion": {"velocity_m_s": [0.01, 0, 0]}}),
        ),
        (
            "forward",
            json!({"preset": "paper-3-cable", "unstretched_lengths_m": [330, 280, 305]}),
        ),
        (
            "trajectory",
            json!({"preset": "paper-3-cable", "trajectory": {"type": "circle",
                              "radius_m": 30, "angular_velocity_rad_s": 0.2618, "duration_s": 4,
                              "step_s": 1}}),
        ),
        (
            "trajectory",
            json!({"preset": "fast-like", "trajectory": {"type": "track",
                              "source": {"ra_deg": 83.633, "dec_deg": 22.0145},
                              "start_utc": "2026-12-12T17:00:00Z", "duration_s": 120, "step_s": 60}}),
        ),
        (
            "plan",
            json!({"preset": "fast-like", "step_s": 300, "observations": [
            {"source": {"ra_deg": 83.633, "dec_deg": 22.0145}, "start_utc": "2026-12-12T17:00:00Z", "duration_s": 600},
            {"source": {"ra_deg": 53.247, "dec_deg": 54.579}, "start_utc": "2026-12-12T18:00:00Z", "duration_s": 600}]}),
        ),
        (
            "modes",
            json!({"preset": "fast-like", "pose": {"position_m": [10, -5, -161]},
                   "count": 8, "segments": 10, "load": {"force_n": [2000, 0, 0]}}),
        ),
        (
            "simulate",
            json!({"preset": "fast-like", "duration_s": 2, "output_step_s": 0.5, "segments": 10,
                   "winches": {"t_s": [0, 1], "unstretched_lengths_m": [
                       [327.5, 327.5, 327.5, 327.5, 327.5, 327.5],
                       [327.4, 327.5, 327.5, 327.5, 327.5, 327.5]]},
                   "loads": {"t_s": [0, 1], "force_n": [[0, 0, 0], [1000, 0, 0]],
                             "moment_n_m": [[0, 0, 0], [0, 0, 500]]},
                   "damping": {"structural_ratio": 0.5, "numerical_rho_inf": 0.8},
                   "step": {"max_step_s": 0.05, "position_tolerance_m": 1e-4},
                   "initial_pose": {"position_m": [0, 0, -161.67]}}),
        ),
    ]
}

/// Runs one request text through its operation: Ok(answer as JSON) or the error.
fn run(kind: &str, text: &[u8]) -> Result<Value, ApiError> {
    fn v<T: serde::Serialize>(t: T) -> Value {
        assert_eq!(
            first_non_finite(&t),
            None,
            "a non-finite number in an answer"
        );
        serde_json::to_value(t).unwrap()
    }
    Ok(match kind {
        "cable" => v(ops::cable(&parse(text)?)?),
        "inverse" => v(ops::inverse(&parse(text)?)?),
        "forward" => v(ops::forward(&parse(text)?)?),
        "trajectory" => {
            let req: feedtrack_api::wire::TrajectoryRequest = parse(text)?;
            let stream = ops::trajectory_stream(&req)?;
            // Bounded work per case: the first samples only.
            let samples: Vec<_> = stream.take(50).collect();
            v(samples)
        }
        "plan" => {
            let req: feedtrack_api::wire::PlanRequest = parse(text)?;
            if ops::plan_sample_count(&req)? > 5_000 {
                return Ok(Value::Null);
            }
            v(ops::plan(&req)?)
        }
        "modes" => v(ops::modes(&parse(text)?)?),
        "simulate" => {
            let req: feedtrack_api::wire::SimulateRequest = parse(text)?;
            let stream = ops::simulation_stream(&req)?;
            v(stream.header().clone());
            // Bounded work per case: the first samples only.
            let samples: Vec<_> = stream.take(3).collect::<Result<_, _>>()?;
            v(samples)
        }
        _ => unreachable!(),
    })
}

fn check(kind: &str, text: &[u8]) {
    if let Err(e) = run(kind, text) {
        let b = e.body();
        assert!(!b.error.message.is_empty(), "{kind}: empty message");
        assert!(!b.error.code.as_str().is_empty());
        assert_eq!(first_non_finite(&b), None);
    }
}

/// Leaf paths of a JSON value.
fn leaves(v: &Value, path: Vec<String>, out: &mut Vec<Vec<String>>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let mut p = path.clone();
                p.push(k.clone());
                leaves(x, p, out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                let mut p = path.clone();
                p.push(i.to_string());
                leaves(x, p, out);
            }
        }
        _ => out.push(path),
    }
}

/// Replaces (or with `None` removes) the leaf at `path`; a path that no longer exists (an
/// earlier pick removed part of it) is left alone.
fn set(v: &mut Value, path: &[String], new: Option<Value>) {
    let Some((last, init)) = path.split_last() else {
        return;
    };
    let mut cur = v;
    for k in init {
        let next = match cur {
            Value::Object(m) => m.get_mut(k),
            Value::Array(a) => k.parse::<usize>().ok().and_then(|i| a.get_mut(i)),
            _ => None,
        };
        let Some(n) = next else {
            return;
        };
        cur = n;
    }
    match (cur, new) {
        (Value::Object(m), Some(n)) => {
            m.insert(last.clone(), n);
        }
        (Value::Object(m), None) => {
            m.remove(last);
        }
        (Value::Array(a), new) => {
            if let Some(i) = last.parse::<usize>().ok().filter(|i| *i < a.len()) {
                match new {
                    Some(n) => a[i] = n,
                    None => {
                        a.remove(i);
                    }
                }
            }
        }
        _ => {}
    }
}

fn extreme() -> impl Strategy<Value = Option<Value>> {
    prop_oneof![
        Just(Some(json!(0))),
        Just(Some(json!(-1))),
        Just(Some(json!(1e308))),
        Just(Some(json!(-1e308))),
        Just(Some(json!(1e-308))),
        Just(Some(json!(5e-324))),
        Just(Some(json!(1e20))),
        Just(Some(json!(u64::MAX))),
        Just(Some(json!("x"))),
        Just(Some(json!(null))),
        Just(Some(json!([]))),
        Just(Some(json!({}))),
        Just(Some(json!("1800-01-01T00:00:00Z"))),
        Just(Some(json!("2150-01-01T00:00:00Z"))),
        Just(None),
        (-1e6..1e6f64).prop_map(|x| Some(json!(x))),
    ]
}

fn arbitrary_json() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(|x| json!(x)),
        "[a-z_]{0,12}".prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 64, 8, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..8).prop_map(Value::Array),
            prop::collection::hash_map("[a-z_]{1,24}", inner, 0..8)
                .prop_map(|m| Value::Object(m.into_iter().collect())),
        ]
    })
}

#[test]
fn the_seed_requests_are_answered() {
    for (kind, req) in seeds() {
        let r = run(kind, req.to_string().as_bytes());
        assert!(r.is_ok(), "{kind}: {r:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn mutated_requests_never_panic_nor_answer_non_finite(
        which in 0usize..8,
        picks in prop::collection::vec((any::<prop::sample::Index>(), extreme()), 1..4),
    ) {
        let (kind, mut req) = seeds().swap_remove(which);
        let mut paths = Vec::new();
        leaves(&req, vec![], &mut paths);
        for (ix, new) in picks {
            let p = ix.get(&paths).clone();
            set(&mut req, &p, new);
        }
        check(kind, req.to_string().as_bytes());
    }

    #[test]
    fn arbitrary_json_never_panics(which in 0usize..8, v in arbitrary_json()) {
        let (kind, _) = seeds().swap_remove(which);
        check(kind, v.to_string().as_bytes());
    }

    #[test]
    fn arbitrary_bytes_never_panic(which in 0usize..8, bytes in prop::collection::vec(any::<u8>(), 0..256)) {
        let (kind, _) = seeds().swap_remove(which);
        check(kind, &bytes);
    }
}
