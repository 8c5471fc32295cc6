//! The `field` of an error names the request field to blame, relative to the request it came
//! in: nested in a system, in a list, or deep in the sky code (which knows only an instant).

use feedtrack_api::ops as api;
use feedtrack_api::wire::{ForwardRequest, InverseRequest, SystemJson, TrajectoryRequest};
use feedtrack_api::{ErrorCode, parse};
use feedtrack_solver::fixtures::presets::fast_like;
use serde_json::json;

fn fast_like_system() -> serde_json::Value {
    serde_json::to_value(SystemJson::from_system(&fast_like().system)).unwrap()
}

#[test]
fn a_cable_of_a_full_system_is_named_under_system() {
    let mut sys = fast_like_system();
    sys["cables"][2]["ea_n"] = json!(-1.0);
    let req: InverseRequest = parse(
        json!({"system": sys, "pose": {"position_m": [0.0, 0.0, -140.0]}})
            .to_string()
            .as_bytes(),
    )
    .unwrap();
    let e = api::inverse(&req).unwrap_err().body().error;
    assert_eq!(e.code, ErrorCode::InvalidInput);
    assert_eq!(e.field.as_deref(), Some("system.cables[2].ea_n"));
    assert!(
        e.message.starts_with("system.cables[2].ea_n: "),
        "{}",
        e.message
    );
}

#[test]
fn a_forward_length_is_named_with_its_index() {
    let mut lengths = vec![300.0; 6];
    lengths[3] = -2.0;
    let req: ForwardRequest = parse(
        json!({"preset": "fast-like", "unstretched_lengths_m": lengths})
            .to_string()
            .as_bytes(),
    )
    .unwrap();
    let e = api::forward(&req).unwrap_err().body().error;
    assert_eq!(e.code, ErrorCode::InvalidInput);
    assert_eq!(e.field.as_deref(), Some("unstretched_lengths_m[3]"));
    assert!(
        e.message.contains("unstretched_lengths_m[3]"),
        "{}",
        e.message
    );
}

/// A track that runs past the last date the sky models cover: the samples beyond it are
/// refused by the sky code, which knows only their instant; the field is the track's
/// `start_utc` in the request.
#[test]
fn a_date_the_sky_refuses_names_the_tracks_start_utc() {
    let req: TrajectoryRequest = parse(
        json!({"preset": "fast-like", "trajectory": {"type": "track",
            "source": {"ra_deg": 10.0, "dec_deg": 25.0},
            "start_utc": "2099-12-31T23:58:00Z", "duration_s": 240.0, "step_s": 60.0}})
        .to_string()
        .as_bytes(),
    )
    .unwrap();
    let v = api::trajectory(&req).unwrap();
    let samples = v["samples"].as_array().unwrap();
    let refused: Vec<_> = samples
        .iter()
        .filter(|s| s["error"]["code"] == "invalid_input")
        .collect();
    assert!(!refused.is_empty(), "{v}");
    for s in refused {
        assert_eq!(s["error"]["field"], "trajectory.start_utc", "{s}");
        assert!(
            s["error"]["message"]
                .as_str()
                .unwrap()
                .starts_with("trajectory.start_utc: "),
            "{s}"
        );
    }
}
