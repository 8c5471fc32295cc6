//! The inverse's first attempt (what the server answers on its request thread) gives exactly
//! the full solve's answer whenever it gives one, and leaves to the full solve what needs more.

use feedtrack_api::ops::{self, MAX_CABLES_FIRST_ATTEMPT};
use feedtrack_api::wire::InverseRequest;
use serde_json::json;

fn request(v: serde_json::Value) -> InverseRequest {
    feedtrack_api::parse(v.to_string().as_bytes()).unwrap()
}

#[test]
fn the_first_attempt_answers_as_the_full_solve_does() {
    let mut answered = 0;
    for (x, y, z, tilt) in [
        (0.0, 0.0, -140.0, 0.0),
        (-27.647, 47.886, -151.92, 14.0),
        (20.0, -10.0, -145.0, 5.0),
        (10.0, 30.0, -150.0, 10.0),
    ] {
        for motion in [None, Some(json!({"velocity_m_s": [0.01, 0.0, 0.0]}))] {
            let mut v = json!({"preset": "fast-like", "pose": {"position_m": [x, y, z],
                "orientation": {"axis": [0.8660254, 0.5, 0], "angle_deg": tilt}}, "curve_points": 8});
            if let Some(m) = &motion {
                v["motion"] = m.clone();
            }
            let req = request(v);
            let full = ops::inverse(&req);
            match ops::inverse_first_attempt(&req) {
                Some(Ok(quick)) => {
                    assert_eq!(
                        serde_json::to_value(quick).unwrap(),
                        serde_json::to_value(full.unwrap()).unwrap()
                    );
                    answered += 1;
                }
                Some(Err(e)) => panic!("a valid request refused by the first attempt: {e}"),
                None => assert!(
                    full.is_err() || tilt > 0.0,
                    "the zenith pose needs no search"
                ),
            }
        }
    }
    assert!(
        answered >= 6,
        "the first attempt answered only {answered} of 8"
    );
}

#[test]
fn what_needs_more_is_left_to_the_full_solve_and_bad_fields_are_named() {
    // A pose far outside the anchors: the chord estimate needs cables to push.
    let out = request(json!({"preset": "fast-like", "pose": {"position_m": [0, 0, 400]}}));
    assert!(ops::inverse_first_attempt(&out).is_none());
    assert!(ops::inverse(&out).is_err());
    // A large system is never tried here, whatever its pose.
    let p = ops::preset("paper-3-cable").unwrap();
    let mut sys = serde_json::to_value(&p.system).unwrap();
    let cable = sys["cables"][0].clone();
    sys["cables"] = json!(vec![cable; MAX_CABLES_FIRST_ATTEMPT + 1]);
    let big = request(json!({"system": sys, "pose": {"position_m": [0, 0, 0]}}));
    assert!(ops::inverse_first_attempt(&big).is_none());
    // A bad field is refused at once, naming it.
    let bad = request(
        json!({"preset": "fast-like", "pose": {"position_m": [0, 0, -140],
        "orientation": {"quaternion_wxyz": [0, 0, 0, 0]}}}),
    );
    let e = ops::inverse_first_attempt(&bad).unwrap().unwrap_err();
    assert!(e.field().is_some_and(|f| f.starts_with("pose")), "{e:?}");
}

#[test]
fn the_load_benchs_pose_is_answered_by_the_first_attempt() {
    // bench/inverse.lua's request: the server's hot path.
    let req = request(
        json!({"preset":"fast-like","pose":{"position_m":[-27.647,47.886,-151.92],
        "orientation":{"axis":[0.8660254,0.5,0],"angle_deg":14}}}),
    );
    assert!(matches!(ops::inverse_first_attempt(&req), Some(Ok(_))));
}
