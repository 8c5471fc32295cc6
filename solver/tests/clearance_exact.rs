//! Clearance of every cable and the cabin against exact references (issue 20):
//! `tests/data/clearance_exact.json`, made by `tools/clearance_exact.py` from its own elastic
//! catenary (checked against MoorPy), 20 001 samples per cable in unstretched arc length, the arc
//! split where it crosses the aperture's edge, and bounded minimisation on each piece, with the
//! gap exactly as `verdict::surface_gap` defines it. The systems are the fast-like preset with
//! its ground plane raised above the rim (so the gap jumps where a cable crosses the aperture's
//! edge) and one with a smaller aperture; the ground-at-rim variant is the ordinary case.
//!
//! At a jump the reference is the infimum: the outside branch's limit at the crossing, with the
//! crossing point.

use feedtrack_solver::ViolationKind;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::verdict::surface_gap;
use feedtrack_solver::{Motion, Pose, Solution, System, solve_forward, solve_inverse};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

const GAP_TOL_M: f64 = 1e-3;
const POINT_TOL_M: f64 = 1e-2;

fn data() -> Value {
    serde_json::from_str(include_str!("data/clearance_exact.json")).expect("reference data")
}

fn v3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

/// The fast-like preset with the case's ground plane and aperture.
fn system_of(case: &Value) -> System {
    let mut sys = fast_like().system;
    let r = sys.reflector.as_mut().unwrap();
    r.ground_z_m = Some(case["ground_z_m"].as_f64().unwrap());
    r.aperture_m = case["aperture_m"].as_f64().unwrap();
    sys
}

fn pose_of(case: &Value) -> Pose {
    let q = &case["pose"]["quaternion_wxyz"];
    Pose {
        position_m: v3(&case["pose"]["position_m"]),
        orientation: UnitQuaternion::from_quaternion(Quaternion::new(
            q[0].as_f64().unwrap(),
            q[1].as_f64().unwrap(),
            q[2].as_f64().unwrap(),
            q[3].as_f64().unwrap(),
        )),
    }
}

/// Every case solved as the reference was: the inverse at its pose, the forward from its lengths
/// (from the system's home pose).
fn solved() -> Vec<(Value, System, Solution)> {
    data()["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            let sys = system_of(c);
            let name = c["name"].as_str().unwrap();
            let sol = match c["kind"].as_str().unwrap() {
                "inverse" => solve_inverse(&sys, &pose_of(c), &Motion::default()),
                _ => {
                    let l: Vec<f64> = c["unstretched_lengths_m"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .map(|x| x.as_f64().unwrap())
                        .collect();
                    solve_forward(&sys, &l, None)
                }
            }
            .unwrap_or_else(|e| panic!("{name}: {e}"));
            (c.clone(), sys, sol)
        })
        .collect()
}

#[test]
fn the_equilibria_are_the_references() {
    for (c, _, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        assert!(
            (sol.pose.position_m - v3(&c["pose"]["position_m"])).norm() < 1e-6,
            "{name}: pose {:?}",
            sol.pose.position_m
        );
        for (k, r) in c["cables"].as_array().unwrap().iter().enumerate() {
            let cs = &sol.cables[k].cable;
            let l0 = r["unstretched_length_m"].as_f64().unwrap();
            let h = r["horizontal_tension_n"].as_f64().unwrap();
            let v = r["vertical_force_body_n"].as_f64().unwrap();
            assert!(
                (cs.unstretched_length_m - l0).abs() < 1e-6,
                "{name} {k}: L0"
            );
            assert!(
                (cs.horizontal_tension_n - h).abs() < 1e-6 * h,
                "{name} {k}: H"
            );
            assert!(
                (cs.vertical_force_body_n - v).abs() < 1e-6 * h,
                "{name} {k}: V"
            );
        }
    }
}

#[test]
fn catenary_points_agree_with_the_reference_curve() {
    for (c, _, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        for (k, r) in c["cables"].as_array().unwrap().iter().enumerate() {
            // [s, x, y, z, gap]
            let samples = r["curve_samples"].as_array().unwrap();
            let ours = sol.cables[k].curve_world(samples.len());
            for (p, s) in ours.iter().zip(samples) {
                let want = Vector3::new(
                    s[1].as_f64().unwrap(),
                    s[2].as_f64().unwrap(),
                    s[3].as_f64().unwrap(),
                );
                assert!(
                    (p - want).norm() < 1e-6,
                    "{name} cable {k} s = {}: {p:?} vs {want:?}",
                    s[0]
                );
            }
        }
    }
}

/// The generator's gap function is feedtrack's `surface_gap`: on the curve samples and either
/// side of every aperture-edge crossing.
#[test]
fn the_reference_gap_is_surface_gap() {
    for (c, sys, _) in solved() {
        let name = c["name"].as_str().unwrap();
        let refl = sys.reflector.as_ref().unwrap();
        for r in c["cables"].as_array().unwrap() {
            for key in ["curve_samples", "edge_samples"] {
                for s in r[key].as_array().unwrap() {
                    let p = Vector3::new(
                        s[1].as_f64().unwrap(),
                        s[2].as_f64().unwrap(),
                        s[3].as_f64().unwrap(),
                    );
                    let want = s[4].as_f64().unwrap();
                    let got = surface_gap(refl, &p);
                    assert!(
                        (got - want).abs() < 1e-9,
                        "{name} cable {}: {key} at {p:?}: {got} vs {want}",
                        r["cable"]
                    );
                }
            }
        }
    }
}

#[test]
fn cabin_gap_is_exact() {
    for (c, _, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        let cabin = sol
            .verdicts
            .clearances
            .iter()
            .find(|x| x.cable.is_none())
            .unwrap();
        let want = c["cabin"]["gap_m"].as_f64().unwrap();
        assert!(
            (cabin.gap_m - want).abs() < GAP_TOL_M,
            "{name}: cabin {} vs {want}",
            cabin.gap_m
        );
        assert!((cabin.point_m - v3(&c["cabin"]["point_m"])).norm() < POINT_TOL_M);
    }
}

/// The exact smallest gap of every cable, and its point.
#[test]
fn cable_gaps_are_exact() {
    let mut failures = vec![];
    let (mut n, mut worst) = (0, 0.0f64);
    for (c, _, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        for (k, r) in c["cables"].as_array().unwrap().iter().enumerate() {
            n += 1;
            let got = sol
                .verdicts
                .clearances
                .iter()
                .find(|x| x.cable == Some(k))
                .unwrap();
            let want = r["gap_m"].as_f64().unwrap();
            let point = v3(&r["point_m"]);
            let dg = got.gap_m - want;
            let dp = (got.point_m - point).norm();
            worst = worst.max(dg.abs());
            if dg.abs() > GAP_TOL_M || dp > POINT_TOL_M {
                failures.push(format!(
                    "{name} cable {k}: gap {:.4} vs exact {want:.4} (off {dg:+.4} m), point off \
                     {dp:.3} m (exact at {}: {point:?})",
                    got.gap_m,
                    r["at"].as_str().unwrap()
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {n} cables off (largest gap error {worst:.3} m):\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// What operators act on: a clearance violation for a cable exactly when its exact gap is
/// below the margin (cases within a millimetre of the margin are not judged).
#[test]
fn clearance_verdicts_follow_the_exact_gaps() {
    let mut failures = vec![];
    let mut n = 0;
    for (c, sys, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        let margin = sys.reflector.as_ref().unwrap().clearance_m;
        for (k, r) in c["cables"].as_array().unwrap().iter().enumerate() {
            let want = r["gap_m"].as_f64().unwrap();
            if (want - margin).abs() < GAP_TOL_M {
                continue;
            }
            n += 1;
            let flagged = sol
                .verdicts
                .violations
                .iter()
                .find(|v| v.kind == ViolationKind::Clearance && v.cable == Some(k));
            if flagged.is_some() != (want < margin) {
                failures.push(format!(
                    "{name} cable {k}: exact gap {want:.3} m (margin {margin} m) at {:?}, \
                     reported {:.3} m, violation {}",
                    v3(&r["point_m"]),
                    sol.verdicts
                        .clearances
                        .iter()
                        .find(|x| x.cable == Some(k))
                        .unwrap()
                        .gap_m,
                    if flagged.is_some() {
                        "raised"
                    } else {
                        "missed"
                    }
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {n} verdicts wrong:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// feedtrack's documented promise for an unrefined answer: the reported gap is a sampled one, so
/// never below the exact minimum, and at most half a stretched sample spacing above it.
#[test]
fn reported_gaps_keep_the_documented_bound() {
    let mut failures = vec![];
    let mut n = 0;
    for (c, _, sol) in solved() {
        let name = c["name"].as_str().unwrap();
        for (k, r) in c["cables"].as_array().unwrap().iter().enumerate() {
            n += 1;
            let cs = &sol.cables[k].cable;
            let stretch = 1.0 + cs.tension_max_n() * cs.params.compliance();
            let half = 0.5 * cs.unstretched_length_m / 8.0 * stretch;
            let want = r["gap_m"].as_f64().unwrap();
            let got = sol
                .verdicts
                .clearances
                .iter()
                .find(|x| x.cable == Some(k))
                .unwrap()
                .gap_m;
            if got < want - 1e-6 || got > want + half + 1e-6 {
                failures.push(format!(
                    "{name} cable {k}: reported {got:.3} m, exact {want:.3} m, bound {:.3} m",
                    want + half
                ));
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {n} cables outside the bound:\n{}",
        failures.len(),
        failures.join("\n")
    );
}
