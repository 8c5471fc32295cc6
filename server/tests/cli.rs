//! The `feedtrack` command line, run as a user would.

mod common;

use common::run;
use serde_json::{Value, json};

#[test]
fn solve_inverse_for_a_preset() {
    let req = json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -161.67]}});
    let (code, out, err) = run(&["solve", "inverse"], &req.to_string());
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let cables = v["cables"].as_array().unwrap();
    assert_eq!(cables.len(), 6);
    assert_eq!(v["feasible"], true);
    assert!(v["residual_n"].as_f64().unwrap() < 1e-6);
    // The fast-like preset's assumptions travel with the answer.
    assert!(!v["assumptions"].as_array().unwrap().is_empty());
    // Symmetric pose: all six lengths equal.
    let l0 = cables[0]["unstretched_length_m"].as_f64().unwrap();
    for c in cables {
        assert!((c["unstretched_length_m"].as_f64().unwrap() - l0).abs() < 1e-6);
        assert!(
            c["vertical_force_anchor_n"].as_f64().unwrap()
                > c["vertical_force_body_n"].as_f64().unwrap()
        );
    }
}

#[test]
fn solve_reads_an_array_and_a_file() {
    let reqs = json!([
        {"span_m": 300, "rise_m": 100, "weight_n_per_m": 88, "ea_n": 1.8e8, "unstretched_length_m": 320},
        {"span_m": 300, "rise_m": 100, "weight_n_per_m": 88, "horizontal_tension_n": 1e5}
    ]);
    let path = std::env::temp_dir().join(format!("feedtrack-cli-{}.json", std::process::id()));
    std::fs::write(&path, reqs.to_string()).unwrap();
    let (code, out, err) = run(&["solve", "cable", "--input", path.to_str().unwrap()], "");
    std::fs::remove_file(&path).ok();
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    assert!(v[0]["horizontal_tension_n"].as_f64().unwrap() > 0.0);
    assert!((v[1]["horizontal_tension_n"].as_f64().unwrap() - 1e5).abs() < 1e-6);
}

#[test]
fn errors_are_json_on_stderr_with_nonzero_exit() {
    let (code, out, err) = run(&["solve", "inverse"], "{not json");
    assert_eq!(code, 2);
    assert!(out.is_empty());
    let e: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(e["error"]["code"], "malformed_json");

    let (code, _, err) = run(
        &["solve", "inverse"],
        r#"{"preset": "fast-like", "pose": {"position_m": [0, "x", 0]}}"#,
    );
    assert_eq!(code, 1);
    let e: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(e["error"]["code"], "invalid_request");
    assert_eq!(e["error"]["field"], "pose.position_m[1]");

    let (code, _, err) = run(
        &["solve", "inverse"],
        r#"{"preset": "nope", "pose": {"position_m": [0, 0, 0]}}"#,
    );
    assert_eq!(code, 1);
    let e: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(e["error"]["code"], "not_found");

    // A pose needing a push names the cables.
    let (code, _, err) = run(
        &["solve", "inverse"],
        r#"{"preset": "paper-3-cable", "pose": {"position_m": [400, 0, 0]}}"#,
    );
    assert_eq!(code, 1);
    let e: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(e["error"]["code"], "infeasible");
    assert_eq!(e["error"]["cables"][0]["cable"], 1);

    // Array input: each failure in place, exit 1.
    let (code, out, _) = run(
        &["solve", "cable"],
        r#"[{"span_m": 1, "rise_m": 0, "weight_n_per_m": -1, "unstretched_length_m": 2}]"#,
    );
    assert_eq!(code, 1);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v[0]["error"]["field"], "weight_n_per_m");
}

#[test]
fn trajectory_as_json_ndjson_and_csv() {
    let req = json!({"preset": "paper-3-cable", "trajectory": {"type": "circle", "radius_m": 30,
        "angular_velocity_rad_s": 0.2618, "duration_s": 24, "step_s": 1}});
    let (code, out, err) = run(&["solve", "trajectory"], &req.to_string());
    assert_eq!(code, 0, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["sample_count"], 25);
    assert_eq!(v["samples"][3]["t_s"], 3.0);
    assert!(v["samples"][3]["cables"][0]["length_rate_m_s"].is_number());

    let (code, out, _) = run(
        &["solve", "trajectory", "--format", "ndjson"],
        &req.to_string(),
    );
    assert_eq!(code, 0);
    assert_eq!(out.lines().count(), 25);
    let first: Value = serde_json::from_str(out.lines().next().unwrap()).unwrap();
    assert_eq!(first["status"], "ok");

    let (code, out, _) = run(
        &["solve", "trajectory", "--format", "csv"],
        &req.to_string(),
    );
    assert_eq!(code, 0);
    let lines: Vec<&str> = out.lines().collect();
    assert!(lines[0].starts_with("t_s,utc,status,cable"));
    assert_eq!(lines.len(), 1 + 25 * 3);
}

#[test]
fn paper_example_prints_both_tables() {
    let (code, out, _) = run(&["paper-example"], "");
    assert_eq!(code, 0);
    assert!(out.contains("| 30 | 1 | 249.9 | 251.7 |"), "{out}");
    assert!(out.contains("errata"));
    let (code, out, _) = run(&["paper-example", "--json"], "");
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 9);
}

#[test]
fn bench_prints_one_json_object_per_case() {
    let (code, out, err) = run(&["bench", "--json", "--seconds", "0.05"], "");
    assert_eq!(code, 0, "{err}");
    let cases: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let names: Vec<&str> = cases.iter().map(|c| c["case"].as_str().unwrap()).collect();
    assert_eq!(
        names,
        [
            "cable",
            "paper-3-cable-inverse",
            "fast-like-inverse",
            "fast-like-forward",
            "fast-like-modes",
            "fast-like-workspace-1deg",
            "fast-like-dynamic-modes",
            "fast-like-simulate-600s",
            "fast-like-closed-loop-600s"
        ]
    );
    assert!(
        cases
            .iter()
            .all(|c| c["solves_per_s"].as_f64().unwrap() > 0.0)
    );
}

#[test]
fn presets_list_and_show() {
    let (code, out, _) = run(&["presets"], "");
    assert_eq!(code, 0);
    assert!(out.contains("paper-3-cable") && out.contains("fast-like"));
    let (code, out, _) = run(&["presets", "fast-like"], "");
    assert_eq!(code, 0);
    let v: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["system"]["cables"].as_array().unwrap().len(), 6);
    // The shown system can be sent back as a full system.
    let req = json!({"system": v["system"], "pose": {"position_m": [0, 0, -161.67]}});
    let (code, _, err) = run(&["solve", "inverse"], &req.to_string());
    assert_eq!(code, 0, "{err}");
}

#[test]
fn output_failures_are_reported_and_a_closed_pipe_is_quiet() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let req = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/requests/trajectory-focal-arc.json"
    ))
    .unwrap();
    // A reader that goes away after a few bytes (`| head -c 100`): exit 0, nothing on stderr.
    let mut child = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
        .args(["solve", "trajectory", "--format", "ndjson"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::io::Write::write_all(&mut child.stdin.take().unwrap(), req.as_bytes()).unwrap();
    let mut first = [0u8; 100];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    // A full disk: exit 1 with a JSON error.
    if let Ok(full) = std::fs::File::create("/dev/full") {
        let out = Command::new(env!("CARGO_BIN_EXE_feedtrack"))
            .args(["catalogue"])
            .stdout(full)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1));
        let e: Value = serde_json::from_slice(&out.stderr).unwrap();
        assert_eq!(e["error"]["code"], "write_failed");
    }

    // A missing input file is not_found (exit 2), not malformed JSON.
    let (code, _, err) = run(&["solve", "cable", "--input", "/nonexistent/req.json"], "");
    assert_eq!(code, 2);
    let e: Value = serde_json::from_str(err.trim()).unwrap();
    assert_eq!(e["error"]["code"], "not_found");
}
