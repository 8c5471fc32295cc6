//! The dynamic cable model through the contract: `POST /simulate` (fields named as in the
//! request, budgets refused before any work, a short run in all three encodings, a failed run
//! ending with its error) and `POST /modes` with `cable_model` (the coupled modes of the
//! fast-like preset at the zenith; the quasi-static answer as before).

use std::time::{Duration, Instant};

use feedtrack_api::encode::TrajectoryFormat;
use feedtrack_api::encode::simulate::{SIMULATION_CSV_COLUMNS, write_simulation};
use feedtrack_api::ops::{self, Budget};
use feedtrack_api::wire::{ModesAnswer, ModesRequest, SimulateRequest};
use feedtrack_api::{ApiError, ErrorCode, parse};
use serde_json::{Value, json};

/// The home pose's equilibrium lengths of the fast-like preset (`feedtrack solve inverse`).
const HOME: [f64; 6] = [
    327.46546633615105,
    327.46546633615105,
    327.46546633615117,
    327.4654663361511,
    327.46546633615105,
    327.4654663361511,
];

fn start(v: &Value) -> Result<ops::SimulationStream, ApiError> {
    start_within(v, &Budget::default())
}

fn start_within(v: &Value, budget: &Budget) -> Result<ops::SimulationStream, ApiError> {
    let req: SimulateRequest = parse(v.to_string().as_bytes())?;
    ops::simulation_stream_within(&req, budget)
}

/// `base` with `key` set to `value` (a dotted path of object keys).
fn with(base: &Value, key: &str, value: Value) -> Value {
    let mut v = base.clone();
    let mut at = &mut v;
    let parts: Vec<&str> = key.split('.').collect();
    for p in &parts[..parts.len() - 1] {
        at = &mut at[*p];
    }
    at[parts[parts.len() - 1]] = value;
    v
}

fn refusal(v: &Value) -> (ErrorCode, Option<String>, String) {
    match start(v) {
        Ok(_) => panic!("accepted: {v}"),
        Err(e) => (e.code(), e.field(), e.to_string()),
    }
}

#[test]
fn bad_fields_are_named_as_in_the_request() {
    let base = json!({"preset": "fast-like", "duration_s": 5, "output_step_s": 0.5});
    let winches = |row1: Value| {
        with(
            &base,
            "winches",
            json!({"t_s": [0, 2], "unstretched_lengths_m": [HOME, row1]}),
        )
    };
    let mut bad_row = HOME.to_vec();
    bad_row[2] = 0.0;
    let invalid = ErrorCode::InvalidInput;
    let shape = ErrorCode::InvalidRequest;
    let cases = [
        (
            winches(json!(bad_row)),
            invalid,
            "winches.unstretched_lengths_m[1][2]",
        ),
        (
            winches(json!(HOME[..5])),
            invalid,
            "winches.unstretched_lengths_m[1]",
        ),
        (
            with(
                &base,
                "winches",
                json!({"t_s": [0, 0], "unstretched_lengths_m": [HOME, HOME]}),
            ),
            invalid,
            "winches.t_s[1]",
        ),
        (
            with(
                &base,
                "winches",
                json!({"t_s": [-1], "unstretched_lengths_m": [HOME]}),
            ),
            invalid,
            "winches.t_s[0]",
        ),
        (
            with(
                &base,
                "loads",
                json!({"t_s": [0], "force_n": [[2e9, 0, 0]]}),
            ),
            invalid,
            "loads.force_n[0]",
        ),
        (
            with(&base, "loads", json!({"t_s": [0], "force_n": [[1, 2]]})),
            shape,
            "loads.force_n[0]",
        ),
        (
            with(
                &base,
                "loads",
                json!({"t_s": [0, 1], "moment_n_m": [[0, 0, 0]]}),
            ),
            invalid,
            "loads.moment_n_m",
        ),
        (with(&base, "duration_s", json!(0)), invalid, "duration_s"),
        (with(&base, "duration_s", json!(-3)), invalid, "duration_s"),
        (
            with(&base, "duration_s", json!(3601)),
            invalid,
            "duration_s",
        ),
        (
            with(&base, "output_step_s", json!(0)),
            invalid,
            "output_step_s",
        ),
        (
            with(
                &with(&base, "cable_model", json!("quasi_static")),
                "segments",
                json!(20),
            ),
            invalid,
            "segments",
        ),
        (
            with(
                &with(&base, "cable_model", json!("quasi_static")),
                "damping",
                json!({"structural_ratio": 0.5}),
            ),
            invalid,
            "damping",
        ),
        (
            with(&base, "cable_model", json!("lumped")),
            shape,
            "cable_model",
        ),
        (with(&base, "segments", json!(3)), invalid, "segments"),
        (with(&base, "segments", json!(201)), invalid, "segments"),
        (with(&base, "segments", json!([40])), shape, "segments"),
        (with(&base, "segments", json!(40.5)), shape, "segments"),
        (
            with(&base, "segments", json!({"max_frequency_hz": 6})),
            invalid,
            "segments.max_frequency_hz",
        ),
        (
            with(&base, "segments", json!({"tolerance": 1e-5})),
            invalid,
            "segments.tolerance",
        ),
        (
            with(&base, "segments", json!({"hz": 1})),
            shape,
            "segments.hz",
        ),
        (
            with(&base, "step", json!({"max_step_s": 2})),
            invalid,
            "step.max_step_s",
        ),
        (
            with(&base, "step", json!({"position_tolerance_m": 1e-12})),
            invalid,
            "step.position_tolerance_m",
        ),
        (
            with(&base, "damping", json!({"structural_ratio": 11})),
            invalid,
            "damping.structural_ratio",
        ),
        (
            with(&base, "damping", json!({"numerical_rho_inf": 1.5})),
            invalid,
            "damping.numerical_rho_inf",
        ),
        (
            with(
                &base,
                "initial_pose",
                json!({"position_m": [0, 0, -160], "orientation": {"quaternion_wxyz": [2, 0, 0, 0]}}),
            ),
            invalid,
            "initial_pose.orientation.quaternion_wxyz",
        ),
        (
            with(&base, "preset", json!("paper-3-cable")),
            invalid,
            "cable_model",
        ),
        (with(&base, "durations_s", json!(5)), shape, "durations_s"),
        (
            json!({"preset": "fast-like", "output_step_s": 1}),
            shape,
            "duration_s",
        ),
    ];
    for (req, code, field) in cases {
        let (c, f, message) = refusal(&req);
        assert_eq!((c, f.as_deref()), (code, Some(field)), "{req}: {message}");
    }
    // What quasi_static refuses says why.
    let (_, _, message) = refusal(&with(
        &with(&base, "cable_model", json!("quasi_static")),
        "segments",
        json!(20),
    ));
    assert!(message.contains("for cable_model \"dynamic\""), "{message}");
    // A full system's inelastic cable is named where it is.
    let mut system = serde_json::to_value(ops::preset("fast-like").unwrap().system).unwrap();
    system["cables"][3]["ea_n"] = Value::Null;
    let req = json!({"system": system, "duration_s": 5, "output_step_s": 1});
    assert_eq!(refusal(&req).1.as_deref(), Some("system.cables[3].ea_n"));
}

#[test]
fn budgets_are_refused_before_any_work() {
    let base = json!({"preset": "fast-like", "duration_s": 3600, "output_step_s": 0.5});
    let mut far = HOME.to_vec();
    far[0] = 50_000.0;
    let cases = [
        // More samples than the solver's 100 000 …
        (
            with(&base, "output_step_s", json!(0.01)),
            "output_step_s",
            Budget::default(),
        ),
        // … or the server's budget.
        (
            with(&base, "output_step_s", json!(1)),
            "output_step_s",
            Budget {
                max_samples: 100,
                ..Budget::default()
            },
        ),
        // More steps than one run may take.
        (
            with(&base, "step", json!({"max_step_s": 1e-3})),
            "step.max_step_s",
            Budget::default(),
        ),
        // Segments × steps.
        (
            with(&base, "segments", json!(200)),
            "duration_s",
            Budget::default(),
        ),
        (
            with(&base, "duration_s", json!(60)),
            "duration_s",
            Budget {
                max_segment_steps: 100_000,
                ..Budget::default()
            },
        ),
        // The answer's size: curves at every sample of an hour.
        (
            with(
                &with(&base, "curves", json!(true)),
                "output_step_s",
                json!(0.05),
            ),
            "curves",
            Budget::default(),
        ),
    ];
    for (req, field, budget) in cases {
        let t = Instant::now();
        let e = start_within(&req, &budget)
            .err()
            .unwrap_or_else(|| panic!("{req}"));
        assert_eq!(
            (e.code(), e.field().as_deref()),
            (ErrorCode::TooManySamples, Some(field)),
            "{req}: {e}"
        );
        assert!(
            t.elapsed() < Duration::from_millis(500),
            "{:?}",
            t.elapsed()
        );
    }
    // Winches that pay out so much that the model would outgrow its bound.
    let req = with(
        &base,
        "winches",
        json!({"t_s": [0, 10], "unstretched_lengths_m": [HOME, far]}),
    );
    let e = start(&req).err().unwrap();
    assert_eq!(
        e.field().as_deref(),
        Some("winches.unstretched_lengths_m"),
        "{e}"
    );
    // The largest budgets still admit an hour of the fast-like preset at the default segments.
    let s = start(&base).unwrap();
    assert_eq!(s.len(), 7201);
}

fn ndjson(v: &Value, format: TrajectoryFormat) -> (String, Option<ApiError>) {
    let stream = start(v).unwrap();
    let mut bytes = Vec::new();
    let outcome = write_simulation(stream, format, 1000, &mut |b| {
        bytes.extend_from_slice(&b);
        true
    });
    assert!(outcome.written);
    (String::from_utf8(bytes).unwrap(), outcome.error)
}

#[test]
fn a_short_run_at_rest_stays_at_its_start_alike_in_json_ndjson_and_csv() {
    let req = json!({"preset": "fast-like", "duration_s": 5, "output_step_s": 0.5});
    let whole = ops::simulate(&parse(req.to_string().as_bytes()).unwrap()).unwrap();
    let start_m = &whole["start"]["position_m"];
    let samples = whole["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 11);
    assert_eq!(whole["model"]["cable_model"], "dynamic");
    assert_eq!(whole["model"]["segments"].as_array().unwrap().len(), 6);
    for (k, s) in samples.iter().enumerate() {
        assert_eq!(s["t_s"].as_f64(), Some(0.5 * k as f64));
        for i in 0..3 {
            let d = s["pose"]["position_m"][i].as_f64().unwrap() - start_m[i].as_f64().unwrap();
            assert!(d.abs() < 1e-6, "t = {}: {d} m off the start", s["t_s"]);
        }
        assert_eq!(s["cables"].as_array().unwrap().len(), 6);
        assert!(s["cables"][0].get("points_m").is_none());
    }
    let summary = &whole["summary"];
    assert_eq!(summary["completed"], true);
    assert_eq!(summary["sample_count"], 11);
    assert!(summary["max_displacement_m"].as_f64().unwrap() < 1e-6);
    assert!(summary["steps"].as_u64().unwrap() >= 100);
    assert!(whole.get("error").is_none());
    // NDJSON: the header, the same samples, the summary.
    let (text, error) = ndjson(&req, TrajectoryFormat::Ndjson);
    assert!(error.is_none());
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1 + 11 + 1);
    assert_eq!(lines[0]["model"], whole["model"]);
    assert_eq!(lines[0]["start"], whole["start"]);
    assert_eq!(&lines[1..12], &samples[..]);
    assert_eq!(lines[12]["summary"], *summary);
    // CSV: one row per sample with the same numbers (compared with the samples as computed:
    // both texts read back as the same f64).
    let exact: Vec<_> = start(&req).unwrap().map(Result::unwrap).collect();
    let (text, error) = ndjson(&req, TrajectoryFormat::Csv);
    assert!(error.is_none());
    let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
    let header = &rows[0];
    assert_eq!(
        header.len(),
        SIMULATION_CSV_COLUMNS.split(',').count() + 18 + 1
    );
    assert_eq!(rows.len(), 12);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for (row, s) in rows[1..].iter().zip(&exact) {
        assert_eq!(row.len(), header.len());
        assert_eq!(row[col("status")], "ok");
        let num = |name: &str| row[col(name)].parse::<f64>().unwrap();
        assert_eq!(num("t_s"), s.t_s);
        assert_eq!(num("x_m"), s.pose.position_m[0]);
        assert_eq!(num("z_m"), s.pose.position_m[2]);
        let q = s
            .pose
            .orientation
            .as_ref()
            .unwrap()
            .quaternion_wxyz
            .unwrap();
        assert_eq!((num("qw"), num("qz")), (q[0], q[3]));
        assert_eq!(num("vx_m_s"), s.velocity_m_s[0]);
        assert_eq!(num("wz_rad_s"), s.angular_velocity_rad_s[2]);
        assert_eq!(num("tension_anchor_6_n"), s.cables[5].tension_anchor_n);
        assert_eq!(num("tension_body_3_n"), s.cables[2].tension_body_n);
        assert_eq!(
            num("unstretched_length_1_m"),
            s.cables[0].unstretched_length_m
        );
        assert_eq!(row[col("message")], "");
    }
    // And the JSON's samples are those.
    assert_eq!(
        serde_json::to_value(&exact)
            .unwrap()
            .as_array()
            .unwrap()
            .len(),
        11
    );
}

#[test]
fn curves_and_long_output_steps() {
    // Curves: every node from the cabin to the anchor.
    let req = json!({"preset": "fast-like", "duration_s": 1, "output_step_s": 1,
        "curves": true, "segments": 10});
    let v = ops::simulate(&parse(req.to_string().as_bytes()).unwrap()).unwrap();
    let pts = v["samples"][1]["cables"][0]["points_m"].as_array().unwrap();
    assert_eq!(pts.len(), 11);
    let anchor: Vec<f64> = pts[10]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let want = [0.0, 300.0, -20.0];
    assert!(
        anchor.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-9),
        "{anchor:?}"
    );
    // An output step over the check interval is run in pieces: the same samples at the same
    // instants.
    let req = json!({"preset": "fast-like", "duration_s": 6, "output_step_s": 3,
        "loads": {"t_s": [0, 1], "force_n": [[0, 0, 0], [3000, 0, 0]]}});
    let v = ops::simulate(&parse(req.to_string().as_bytes()).unwrap()).unwrap();
    let t: Vec<f64> = v["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t_s"].as_f64().unwrap())
        .collect();
    assert_eq!(t, [0.0, 3.0, 6.0]);
    let x = v["samples"][2]["pose"]["position_m"][0].as_f64().unwrap();
    assert!(x > 1e-3, "pushed by 3 kN: {x}");
}

#[test]
fn a_run_that_fails_mid_way_ends_with_its_error() {
    // 1 GN sideways at t = 1 s, with tolerances no step can meet.
    let req = json!({"preset": "fast-like", "duration_s": 3, "output_step_s": 0.5,
        "step": {"position_tolerance_m": 1e-9, "rotation_tolerance_rad": 1e-9},
        "loads": {"t_s": [0, 1, 1.001], "force_n": [[0, 0, 0], [0, 0, 0], [1e9, 0, 0]]}});
    let e = ops::simulate(&parse(req.to_string().as_bytes()).unwrap()).unwrap_err();
    assert_eq!(e.code(), ErrorCode::NoEquilibrium, "{e}");
    assert!(e.to_string().contains("t = 1 s"), "{e}");
    let (text, error) = ndjson(&req, TrajectoryFormat::Json);
    assert!(error.is_some());
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["samples"].as_array().unwrap().len(), 3);
    assert_eq!(v["summary"]["completed"], false);
    assert_eq!(v["error"]["code"], "no_equilibrium");
    let (text, _) = ndjson(&req, TrajectoryFormat::Ndjson);
    let lines: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 1 + 3 + 2);
    assert_eq!(lines[4]["summary"]["sample_count"], 3);
    assert_eq!(lines[5]["error"]["code"], "no_equilibrium");
    let (text, _) = ndjson(&req, TrajectoryFormat::Csv);
    let last = text.lines().last().unwrap();
    assert!(last.starts_with(",no_equilibrium,"), "{last}");
    assert!(last.ends_with('"') && last.contains("t = 1 s"), "{last}");
    // (The rows before it: the header and the three samples.)
    assert_eq!(text.lines().count(), 1 + 3 + 1);
}

fn modes(v: Value) -> Result<ModesAnswer, ApiError> {
    let req: ModesRequest = parse(v.to_string().as_bytes())?;
    ops::modes(&req)
}

#[test]
fn dynamic_modes_of_the_fast_like_preset_at_the_zenith() {
    let zenith = json!({"position_m": [0, 0, -161.67]});
    let a = modes(json!({"preset": "fast-like", "pose": zenith})).unwrap();
    assert_eq!(a.cable_model.as_str(), "dynamic");
    let d = a.dynamic_model.as_ref().unwrap();
    assert_eq!(a.modes.len(), 12);
    assert_eq!(d.sturm_count, a.modes.len());
    assert_eq!(d.segments.len(), 6);
    assert!(d.approximations.iter().any(|s| s.contains("linearised")));
    let f0 = a.modes[0].frequency_hz.unwrap();
    assert!((0.12..0.2).contains(&f0), "lowest mode {f0} Hz");
    let mut last = 0.0;
    for m in &a.modes {
        let f = m.frequency_hz.unwrap();
        assert!(f >= last && !m.unstable);
        last = f;
        assert!((m.period_s.unwrap() * f - 1.0).abs() < 1e-12);
        let share = m.cable_energy_share.unwrap();
        assert!((0.0..=1.0).contains(&share), "{share}");
        assert_eq!(m.shape.len(), 6);
        let big = m.shape.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(big == 1.0 || big == 0.0, "{:?}", m.shape);
        assert!(a.dofs.contains(&m.dominant));
    }
    // The lowest (sway) mode moves the cabin; the cables carry a good part of its energy.
    assert!(a.modes[0].cable_energy_share.unwrap() > 0.05);
    // The stiffness and mass matrix are the quasi-static answer's.
    let q = modes(json!({"preset": "fast-like", "pose": zenith, "cable_model": "quasi_static"}))
        .unwrap();
    assert_eq!(
        (a.stiffness.clone(), a.mass_matrix.clone()),
        (q.stiffness, q.mass_matrix)
    );
    // More modes, fixed segments.
    let b =
        modes(json!({"preset": "fast-like", "pose": zenith, "count": 21, "segments": 20})).unwrap();
    let d = b.dynamic_model.unwrap();
    assert_eq!((b.modes.len(), d.sturm_count), (21, 21));
    assert_eq!(d.segments, vec![20; 6]);
    assert_eq!(d.dof, 6 + 6 * 19 * 3);
    // (Cut inside a pair of equal frequencies, the count says so: one more just above.)
    let c =
        modes(json!({"preset": "fast-like", "pose": zenith, "count": 20, "segments": 20})).unwrap();
    assert_eq!(c.dynamic_model.unwrap().sturm_count, 21);
    let (f20, f21) = (
        b.modes[19].frequency_hz.unwrap(),
        b.modes[20].frequency_hz.unwrap(),
    );
    assert!((f20 - f21).abs() < 1e-9 * f20, "{f20} {f21}");
}

#[test]
fn quasi_static_modes_are_the_fast_estimate_as_before() {
    use feedtrack_solver::mechanics::stiffness;
    let a = modes(
        json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161.67]},
        "cable_model": "quasi_static"}),
    )
    .unwrap();
    assert!(a.dynamic_model.is_none());
    assert_eq!(a.modes.len(), 6);
    assert!(a.modes.iter().all(|m| m.cable_energy_share.is_none()));
    assert!(a.approximations.iter().any(|s| s.contains("Rayleigh")));
    let sys = feedtrack_solver::fixtures::presets::preset("fast-like")
        .unwrap()
        .system;
    let sol = feedtrack_solver::solve_inverse(
        &sys,
        &feedtrack_solver::Pose::at(nalgebra::Vector3::new(0.0, 0.0, -161.67)),
        &Default::default(),
    )
    .unwrap();
    let k = stiffness::body_stiffness(&sys, &sol);
    let m = stiffness::mass_matrix(&sys, &sol);
    let want: Vec<Option<f64>> = stiffness::modes(&k, &m)
        .unwrap()
        .iter()
        .map(|m| m.frequency_hz)
        .collect();
    let got: Vec<Option<f64>> = a.modes.iter().map(|m| m.frequency_hz).collect();
    assert_eq!(got, want);
    // The paper's inextensible point mass: quasi-static only.
    let p = json!({"preset": "paper-3-cable", "pose": {"position_m": [30, 0, 0]}});
    let e = modes(p.clone()).unwrap_err();
    assert_eq!(e.field().as_deref(), Some("cable_model"), "{e}");
    let mut p = p;
    p["cable_model"] = json!("quasi_static");
    assert_eq!(modes(p).unwrap().modes.len(), 3);
}

#[test]
fn both_methods_give_the_coupled_modes() {
    // The default (dynamic stiffness) against the reference (the lumped model's subspace
    // iteration), 60 m east of the zenith: within the lumped model's discretisation error.
    let pose = json!({"position_m": [60, 0, -161.67]});
    let a = modes(json!({"preset": "fast-like", "pose": pose})).unwrap();
    let b =
        modes(json!({"preset": "fast-like", "pose": pose, "method": "lumped_subspace"})).unwrap();
    assert_eq!(a.method.unwrap().as_str(), "dynamic_stiffness");
    assert_eq!(b.method.unwrap().as_str(), "lumped_subspace");
    let (da, db) = (a.dynamic_model.unwrap(), b.dynamic_model.unwrap());
    assert_eq!((da.sturm_count, db.sturm_count), (12, 12));
    assert!(da.dof < db.dof, "{} against {}", da.dof, db.dof);
    assert!(da.approximations.iter().any(|s| s.contains("Wittrick")));
    for (x, y) in a.modes.iter().zip(&b.modes) {
        let (fx, fy) = (x.frequency_hz.unwrap(), y.frequency_hz.unwrap());
        assert!((fx / fy - 1.0).abs() <= 0.002, "{fx} Hz against {fy} Hz");
    }
    // A method the server does not know is refused, naming the field.
    let e = modes(json!({"preset": "fast-like", "pose": pose, "method": "exact"})).unwrap_err();
    assert_eq!(
        (e.code(), e.field().as_deref()),
        (ErrorCode::InvalidRequest, Some("method")),
        "{e}"
    );
    // The quasi-static answer names no method.
    let q =
        modes(json!({"preset": "fast-like", "pose": pose, "cable_model": "quasi_static"})).unwrap();
    assert!(q.method.is_none());
}

#[test]
fn modes_fields_belong_to_their_model() {
    let zenith = json!({"position_m": [0, 0, -161.67]});
    for (extra, field) in [
        (json!({"cable_model": "quasi_static", "count": 3}), "count"),
        (
            json!({"cable_model": "quasi_static", "segments": 10}),
            "segments",
        ),
        (
            json!({"cable_model": "quasi_static", "method": "lumped_subspace"}),
            "method",
        ),
        (json!({"motion": {"velocity_m_s": [0.1, 0, 0]}}), "motion"),
        (json!({"count": 0}), "count"),
        (json!({"count": 49}), "count"),
        (json!({"segments": 2}), "segments"),
        (
            json!({"segments": {"max_frequency_hz": 0}}),
            "segments.max_frequency_hz",
        ),
    ] {
        let mut req = json!({"preset": "fast-like", "pose": zenith});
        for (k, v) in extra.as_object().unwrap() {
            req[k] = v.clone();
        }
        let e = modes(req.clone()).unwrap_err();
        assert_eq!(
            (e.code(), e.field().as_deref()),
            (ErrorCode::InvalidInput, Some(field)),
            "{req}: {e}"
        );
    }
}

#[test]
fn samples_carry_the_commanded_equilibrium_when_asked() {
    // Cable 1 hauled in 0.5 m over 2 s: the ghost moves to the new lengths' equilibrium, the
    // cabin swings around it; without the flag no sample carries it.
    let mut row1 = HOME.to_vec();
    row1[0] -= 0.5;
    let base = json!({"preset": "fast-like", "duration_s": 4, "output_step_s": 1,
                      "winches": {"t_s": [0, 2], "unstretched_lengths_m": [HOME, row1]}});
    let plain: Vec<_> = start(&base).unwrap().map(|s| s.unwrap()).collect();
    assert!(plain.iter().all(|s| s.commanded.is_none()));
    let asked: Vec<_> = start(&with(&base, "commanded", json!(true)))
        .unwrap()
        .map(|s| s.unwrap())
        .collect();
    let ghost = |k: usize| asked[k].commanded.clone().expect("commanded").position_m;
    let p0 = asked[0].pose.position_m;
    let (g0, g4) = (ghost(0), ghost(4));
    let d = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    // At the start the ghost is the catenary equilibrium the lumped model settled from.
    assert!(d(g0, p0) < 2e-3, "ghost {g0:?} vs start {p0:?}");
    // After the haul it has moved by the forward problem's move (about 0.29 m).
    assert!(
        d(g4, g0) > 0.2,
        "the ghost did not follow the winch: {g0:?} → {g4:?}"
    );
}

#[test]
fn the_work_is_metered_not_only_priced() {
    // Priced at its least steps (2 s / 0.05 s = 40) the run fits the budget; its tight
    // tolerances and a sharp push need more steps than the budget pays for: it stops with an
    // error at the end of the stream instead of running on.
    let req = json!({"preset": "fast-like", "duration_s": 2, "output_step_s": 1, "segments": 4,
                     "step": {"max_step_s": 0.05, "position_tolerance_m": 1e-9,
                              "rotation_tolerance_rad": 1e-9},
                     "loads": {"t_s": [0.5, 0.51, 0.52], "force_n": [[0, 0, 0], [2e5, 0, 0], [0, 0, 0]]}});
    let budget = Budget {
        max_segment_steps: 40 * 30 * 2,
        ..Budget::default()
    };
    let items: Vec<_> = start_within(&req, &budget).unwrap().collect();
    let err = items
        .last()
        .unwrap()
        .as_ref()
        .expect_err("the run should have been stopped");
    assert!(err.to_string().contains("steps"), "{err}");
    // With the default budget the same run completes.
    assert!(start(&req).unwrap().all(|s| s.is_ok()));
}

#[test]
fn a_run_beyond_the_cables_limits_says_so() {
    // At rest every cable stays within its limits; 3 MN pressing the cabin down (ten times its
    // weight) pulls every cable past its 800 kN.
    let quiet =
        start(&json!({"preset": "fast-like", "duration_s": 2, "output_step_s": 1})).unwrap();
    let mut quiet = quiet;
    for s in quiet.by_ref() {
        s.unwrap();
    }
    assert_eq!(quiet.summary().warnings, Vec::<String>::new());
    let req = json!({"preset": "fast-like", "duration_s": 8, "output_step_s": 1,
                     "loads": {"t_s": [0, 5], "force_n": [[0, 0, 0], [0, 0, -3e6]]}});
    let mut run = start(&req).unwrap();
    for s in run.by_ref() {
        s.unwrap();
    }
    let summary = run.summary();
    assert!(summary.completed);
    assert!(
        summary
            .warnings
            .iter()
            .any(|w| w.starts_with("cable 1: tension above its 800 kN limit")),
        "{:?} {:?}",
        summary.warnings,
        summary.tension_range_n
    );
}

#[test]
fn a_quasi_static_run_says_its_model_and_needs_no_elastic_cables() {
    let base = json!({"preset": "fast-like", "duration_s": 30, "output_step_s": 1,
        "cable_model": "quasi_static",
        "winches": {"t_s": [0, 5, 25], "unstretched_lengths_m": [HOME, HOME,
            [HOME[0] - 0.5, HOME[1], HOME[2], HOME[3], HOME[4], HOME[5]]]}});
    let req: SimulateRequest = parse(base.to_string().as_bytes()).unwrap();
    let a = ops::simulate(&req).unwrap();
    let m = &a["model"];
    assert_eq!(m["cable_model"], "quasi_static");
    assert_eq!(
        (m["dof"].as_u64(), m["segments"].clone()),
        (Some(6), json!([]))
    );
    assert!(m["integrator"].as_str().unwrap().contains("Dormand"), "{m}");
    assert!(m["approximations"].to_string().contains("Rayleigh"), "{m}");
    assert_eq!(a["summary"]["completed"], true);
    // Cable 1 hauled in: its tension rises, the cabin moves toward its anchor.
    let s = a["samples"].as_array().unwrap();
    let t0 = s[0]["cables"][0]["tension_body_n"].as_f64().unwrap();
    let t1 = s[30]["cables"][0]["tension_body_n"].as_f64().unwrap();
    assert!(t1 > t0 + 5_000.0, "{t0} → {t1}");
    // The paper's inextensible point mass: the quasi-static model needs no ea_n.
    let paper = json!({"preset": "paper-3-cable", "duration_s": 5, "output_step_s": 1,
        "cable_model": "quasi_static"});
    let req: SimulateRequest = parse(paper.to_string().as_bytes()).unwrap();
    let p = ops::simulate(&req).unwrap();
    assert_eq!(p["model"]["dof"], 3);
    assert_eq!(p["samples"].as_array().unwrap().len(), 6);
    // The same request without cable_model is the dynamic model's, which needs ea_n.
    let mut dynamic = paper.clone();
    dynamic.as_object_mut().unwrap().remove("cable_model");
    assert_eq!(refusal(&dynamic).1.as_deref(), Some("cable_model"));
}

#[test]
fn a_system_whose_home_pose_overflows_is_not_finite_not_an_invalid_pose() {
    // Schemathesis (seed 2): anchors near 1e308 make the home pose (their centroid) infinite;
    // the refusal named `pose.position_m`, a field nobody sent, as invalid.
    let cable = |x: f64, y: f64| {
        json!({"anchor_m": [x, y, 0.0], "ea_n": 1.8e8,
               "linear_density_kg_per_m": 9.0})
    };
    let v = json!({"duration_s": 5, "output_step_s": 1,
        "system": {"body": {"mass_kg": 30000},
                   "cables": [cable(1.5e308, 0.0), cable(1.5e308, 1.0), cable(-1.0, 1.5e308)]}});
    let Err(e) = start(&v) else {
        panic!("accepted");
    };
    assert_eq!(
        (e.code(), e.field().as_deref()),
        (ErrorCode::NotFinite, Some("system")),
        "{e}"
    );
}
