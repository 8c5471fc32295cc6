//! Held-out equilibria of issue 20 (refusals, branches, saddles), against references computed
//! independently of this crate: `tests/data/heldout_inverse.json` and
//! `tests/data/heldout_forward_all.json`, made by `tools/heldout_equilibria.py` (numpy model of
//! the elastic catenary and the body's balance in `tools/heldout_model.py`, many-start searches;
//! each file's `method` says how).
//!
//! The systems are stored in the wire format (`feedtrack presets fast-like`); this crate has no
//! serde, so `system_from_wire` maps the same fields as the API's `SystemJson::to_system`, and a
//! test checks the stored systems against `presets::fast_like()` and verdicts.rs's `heavy()`.
//!
//! * (i)   no held-out pose with an all-tension equilibrium is refused by `solve_inverse`;
//! * (ii)  the inverse returns the taut solution (least total unstretched length) to 1e-6 m;
//! * (iii) `solve_forward_all` finds every upright reference equilibrium (pose to 1e-4 m and
//!   1e-5 rad) with the same stability (number of negative stiffness eigenvalues);
//!
//! and two checks of the references themselves against this crate's physics: every reference
//! inverse solution and every reference forward equilibrium is an equilibrium of `ForwardSolver`
//! started at it, with the same stability.

mod common;
use common::heavy;

use std::fmt::Write as _;

use feedtrack_solver::CableParams;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{
    Body, CableSpec, ForwardSolver, Motion, Pose, Reflector, Site, Solution, System,
    solve_forward_all, solve_inverse,
};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

const LENGTH_TOL_M: f64 = 1e-6;
const POSE_TOL_M: f64 = 1e-4;
const POSE_TOL_RAD: f64 = 1e-5;
/// How many failures an assertion message lists in full.
const SHOWN: usize = 12;

fn load(name: &str) -> Value {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn vec3(v: &Value) -> Vector3<f64> {
    Vector3::new(f(&v[0]), f(&v[1]), f(&v[2]))
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

fn pose_from_wire(v: &Value) -> Pose {
    let q = floats(&v["orientation"]["quaternion_wxyz"]);
    Pose {
        position_m: vec3(&v["position_m"]),
        orientation: UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])),
    }
}

/// A system from its wire JSON (the fields and defaults of the API's `SystemJson`).
fn system_from_wire(v: &Value) -> System {
    let g = v["gravity_m_s2"].as_f64().unwrap_or(9.80665);
    let inertia = match &v["body"]["inertia_kg_m2"] {
        Value::Null => None,
        Value::Array(rows) if rows[0].is_array() => Some(Matrix3::from_fn(|i, j| f(&rows[i][j]))),
        d => Some(Matrix3::from_diagonal(&vec3(d))),
    };
    let cables = v["cables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| CableSpec {
            anchor_m: vec3(&c["anchor_m"]),
            attachment_m: if c["attachment_m"].is_null() {
                Vector3::zeros()
            } else {
                vec3(&c["attachment_m"])
            },
            params: CableParams {
                weight_n_per_m: c["weight_n_per_m"]
                    .as_f64()
                    .unwrap_or_else(|| f(&c["linear_density_kg_per_m"]) * g),
                ea_n: c["ea_n"].as_f64(),
            },
            tension_limits_n: c["tension_limits_n"]
                .as_array()
                .map(|l| (f(&l[0]), f(&l[1]))),
            backstay_length_m: c["backstay_length_m"].as_f64(),
        })
        .collect();
    let reflector = v
        .get("reflector")
        .filter(|r| !r.is_null())
        .map(|r| Reflector {
            radius_m: f(&r["radius_m"]),
            aperture_m: f(&r["aperture_m"]),
            focal_ratio: f(&r["focal_ratio"]),
            center_m: if r["center_m"].is_null() {
                Vector3::zeros()
            } else {
                vec3(&r["center_m"])
            },
            max_zenith_deg: r["max_zenith_deg"].as_f64().unwrap_or(40.0),
            max_tilt_deg: r["max_tilt_deg"].as_f64().unwrap_or(14.0),
            clearance_m: r["clearance_m"].as_f64().unwrap_or(0.0),
            ground_z_m: r["ground_z_m"].as_f64(),
        });
    let site = v.get("site").filter(|s| !s.is_null()).map(|s| Site {
        latitude_deg: f(&s["latitude_deg"]),
        longitude_deg: f(&s["longitude_deg"]),
        height_m: s["height_m"].as_f64().unwrap_or(0.0),
    });
    System {
        name: v["name"].as_str().unwrap_or("").into(),
        description: v["description"].as_str().unwrap_or("").into(),
        gravity_m_s2: g,
        body: Body {
            mass_kg: f(&v["body"]["mass_kg"]),
            inertia_kg_m2: inertia,
        },
        cables,
        reflector,
        site,
        home_pose: v
            .get("home_pose")
            .filter(|p| !p.is_null())
            .map(pose_from_wire),
        assumptions: vec![],
    }
}

fn systems(doc: &Value) -> std::collections::BTreeMap<String, System> {
    doc["systems"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, v)| (k.clone(), system_from_wire(v)))
        .collect()
}

fn lengths(s: &Solution) -> Vec<f64> {
    s.unstretched_lengths_m()
}

fn fmt(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.4}")).collect();
    format!("[{}]", parts.join(", "))
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Number of negative eigenvalues of the solver's tangent stiffness (the same as of `S K S`).
fn negative_eigenvalues(s: &Solution) -> usize {
    let k = s.verdicts.stiffness;
    let k = (k + k.transpose()) * 0.5;
    k.symmetric_eigen()
        .eigenvalues
        .iter()
        .filter(|e| **e < 0.0)
        .count()
}

fn same_pose(a: &Pose, b: &Pose) -> bool {
    (a.position_m - b.position_m).norm() < POSE_TOL_M
        && a.orientation.angle_to(&b.orientation) < POSE_TOL_RAD
}

fn pose_str(p: &Pose) -> String {
    let q = p.orientation.quaternion();
    format!(
        "p {} q_wxyz [{:.5}, {:.5}, {:.5}, {:.5}]",
        fmt(p.position_m.as_slice()),
        q.w,
        q.i,
        q.j,
        q.k
    )
}

/// Panics listing the failures (the first `SHOWN` in full) when there are any.
fn report(what: &str, total: usize, failures: &[String]) {
    if failures.is_empty() {
        return;
    }
    let mut msg = format!("{what}: {} of {total} fail\n", failures.len());
    for line in failures.iter().take(SHOWN) {
        let _ = writeln!(msg, "  {line}");
    }
    if failures.len() > SHOWN {
        let _ = writeln!(msg, "  … and {} more", failures.len() - SHOWN);
    }
    panic!("{msg}");
}

struct InverseCase {
    index: usize,
    group: String,
    system: String,
    pose: Pose,
    /// Every reference solution's lengths, the taut (least total) first.
    solutions: Vec<Vec<f64>>,
    stable: Vec<bool>,
    negative: Vec<usize>,
    horizontal: Vec<Vec<f64>>,
}

fn inverse_cases(doc: &Value) -> Vec<InverseCase> {
    doc["cases"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(index, c)| {
            let sols = c["solutions"].as_array().unwrap();
            assert!(
                sols[0]["taut"].as_bool().unwrap(),
                "case {index}: first not taut"
            );
            InverseCase {
                index,
                group: c["group"].as_str().unwrap().into(),
                system: c["system"].as_str().unwrap().into(),
                pose: pose_from_wire(&c["pose"]),
                solutions: sols
                    .iter()
                    .map(|s| floats(&s["unstretched_lengths_m"]))
                    .collect(),
                stable: sols
                    .iter()
                    .map(|s| s["stable"].as_bool().unwrap())
                    .collect(),
                negative: sols
                    .iter()
                    .map(|s| s["negative_eigenvalues"].as_u64().unwrap() as usize)
                    .collect(),
                horizontal: sols
                    .iter()
                    .map(|s| floats(&s["horizontal_tension_n"]))
                    .collect(),
            }
        })
        .collect()
}

#[test]
fn stored_systems_are_the_solvers() {
    for file in ["heldout_inverse.json", "heldout_forward_all.json"] {
        let doc = load(file);
        let sys = systems(&doc);
        let fl = fast_like().system;
        for (name, want) in [("fast-like", fl.clone()), ("heavy", heavy())] {
            let got = &sys[name];
            assert_eq!(got.cables.len(), want.cables.len());
            assert!((got.gravity_m_s2 - want.gravity_m_s2).abs() < 1e-12);
            assert!((got.body.mass_kg - want.body.mass_kg).abs() < 1e-9);
            let (gi, wi) = (
                got.body.inertia_kg_m2.unwrap(),
                want.body.inertia_kg_m2.unwrap(),
            );
            assert!((gi - wi).abs().max() < 1e-6, "{file} {name}: inertia");
            for (k, (a, b)) in got.cables.iter().zip(&want.cables).enumerate() {
                assert!(
                    (a.anchor_m - b.anchor_m).norm() < 1e-9,
                    "{file} {name} cable {k}"
                );
                assert!(
                    (a.attachment_m - b.attachment_m).norm() < 1e-9,
                    "{file} {name} {k}"
                );
                assert!(
                    (a.params.weight_n_per_m - b.params.weight_n_per_m).abs() < 1e-9,
                    "{file} {name} cable {k}: weight"
                );
                assert_eq!(a.params.ea_n, b.params.ea_n, "{file} {name} cable {k}");
                assert_eq!(a.tension_limits_n, b.tension_limits_n, "{file} {name} {k}");
                assert_eq!(
                    a.backstay_length_m, b.backstay_length_m,
                    "{file} {name} {k}"
                );
            }
            assert_eq!(
                got.reflector.is_some(),
                want.reflector.is_some(),
                "{file} {name}"
            );
            if let (Some(a), Some(b)) = (&got.reflector, &want.reflector) {
                assert!((a.focal_sphere_radius_m() - b.focal_sphere_radius_m()).abs() < 1e-9);
                assert_eq!(a.ground_z_m.is_some(), b.ground_z_m.is_some());
            }
        }
        if let Some(r) = sys.get("heavy-rigid") {
            let h = heavy();
            for (a, b) in r.cables.iter().zip(&h.cables) {
                assert_eq!(a.params.ea_n, None);
                assert!((a.anchor_m - b.anchor_m).norm() < 1e-9);
            }
        }
    }
}

/// Not a finding of the issue: a check of the references. Started at the reference pose with a
/// reference solution's lengths, the solver's forward problem stays there, with the same
/// horizontal tensions (1e-6 relative) and the same stability.
///
/// The stability is not compared where a cable is more than 20 times its chord (one rigid
/// case has spans of 42.7 and 78.2 km): the reference's central differences of such spans
/// (1 mm steps on km-long inextensible loops) are not to be trusted for an eigenvalue's sign,
/// and the question is left open (noted on the issue).
#[test]
fn reference_inverse_solutions_are_equilibria_of_the_solver() {
    let doc = load("heldout_inverse.json");
    let sys = systems(&doc);
    let mut failures = vec![];
    let mut total = 0;
    for c in inverse_cases(&doc) {
        let mut fwd = ForwardSolver::new(sys[&c.system].clone()).unwrap();
        for (j, l) in c.solutions.iter().enumerate() {
            total += 1;
            fwd.reset();
            let tag = format!("case {} ({}) solution {j}", c.index, c.group);
            match fwd.solve(l, Some(&c.pose)) {
                Err(e) => failures.push(format!("{tag}: forward failed: {e}")),
                Ok(s) => {
                    let h: Vec<f64> = s
                        .cables
                        .iter()
                        .map(|k| k.cable.horizontal_tension_n)
                        .collect();
                    let dh = h
                        .iter()
                        .zip(&c.horizontal[j])
                        .map(|(a, b)| (a - b).abs() / b)
                        .fold(0.0, f64::max);
                    if !same_pose(&s.pose, &c.pose) || dh > 1e-6 {
                        failures.push(format!(
                            "{tag}: forward from its lengths went to {} (reference {}), H off by \
                             {dh:.1e} relative",
                            pose_str(&s.pose),
                            pose_str(&c.pose)
                        ));
                    } else if !absurd(&s)
                        && (s.stable() != c.stable[j] || negative_eigenvalues(&s) != c.negative[j])
                    {
                        failures.push(format!(
                            "{tag}: stable {} with {} negative eigenvalues (reference: {} with {})",
                            s.stable(),
                            negative_eigenvalues(&s),
                            c.stable[j],
                            c.negative[j]
                        ));
                    }
                }
            }
        }
    }
    report(
        "reference inverse solutions vs the solver's forward",
        total,
        &failures,
    );
}

/// (i) Refusals: a pose with an all-tension equilibrium is never refused.
#[test]
fn no_held_out_pose_with_an_all_tension_equilibrium_is_refused() {
    let doc = load("heldout_inverse.json");
    let sys = systems(&doc);
    let cases = inverse_cases(&doc);
    let mut failures = vec![];
    for c in &cases {
        if let Err(e) = solve_inverse(&sys[&c.system], &c.pose, &Motion::default()) {
            failures.push(format!(
                "case {} ({}, {}): refused, but an all-tension equilibrium exists (taut L0 = {}, \
                 {} solution(s), taut {}): {e}",
                c.index,
                c.group,
                pose_str(&c.pose),
                fmt(&c.solutions[0]),
                c.solutions.len(),
                if c.stable[0] { "stable" } else { "unstable" },
            ));
        }
    }
    report(
        "held-out poses refused by solve_inverse",
        cases.len(),
        &failures,
    );
}

/// (ii) Branches: the inverse returns the taut solution (least total unstretched length).
#[test]
fn the_inverse_returns_the_taut_solution() {
    let doc = load("heldout_inverse.json");
    let sys = systems(&doc);
    let cases = inverse_cases(&doc);
    let mut failures = vec![];
    let mut answered = 0;
    for c in &cases {
        let Ok(s) = solve_inverse(&sys[&c.system], &c.pose, &Motion::default()) else {
            continue; // counted by (i)
        };
        answered += 1;
        let got = lengths(&s);
        let d = max_diff(&got, &c.solutions[0]);
        if d > LENGTH_TOL_M {
            let which = c
                .solutions
                .iter()
                .position(|l| max_diff(l, &got) < 1e-3)
                .map_or("none of the reference solutions".to_string(), |j| {
                    format!("reference solution {j} of {}", c.solutions.len())
                });
            failures.push(format!(
                "case {} ({}): expected the taut L0 = {} (total {:.4} m), got {} (total {:.4} m, \
                 feasible {}; {which}), off by {d:.3e} m",
                c.index,
                c.group,
                fmt(&c.solutions[0]),
                c.solutions[0].iter().sum::<f64>(),
                fmt(&got),
                got.iter().sum::<f64>(),
                s.feasible(),
            ));
        }
    }
    report(
        &format!(
            "answered held-out poses ({} refused ones left to (i))",
            cases.len() - answered
        ),
        answered,
        &failures,
    );
}

struct ForwardRef {
    pose: Pose,
    stable: bool,
    negative: usize,
    upright: bool,
    tilt_deg: f64,
}

fn forward_sets(doc: &Value) -> Vec<(String, String, Vec<f64>, Vec<ForwardRef>)> {
    doc["sets"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let eqs = s["equilibria"]
                .as_array()
                .unwrap()
                .iter()
                .map(|e| ForwardRef {
                    pose: pose_from_wire(&e["pose"]),
                    stable: e["stable"].as_bool().unwrap(),
                    negative: e["negative_eigenvalues"].as_u64().unwrap() as usize,
                    upright: e["upright"].as_bool().unwrap(),
                    tilt_deg: f(&e["tilt_deg"]),
                })
                .collect();
            (
                s["system"].as_str().unwrap().into(),
                s["what"].as_str().unwrap().into(),
                floats(&s["unstretched_lengths_m"]),
                eqs,
            )
        })
        .collect()
}

fn forward_all_finds(upright: bool) {
    let doc = load("heldout_forward_all.json");
    let sys = systems(&doc);
    let mut failures = vec![];
    let mut total = 0;
    for (k, (name, what, l, eqs)) in forward_sets(&doc).iter().enumerate() {
        let found = match solve_forward_all(&sys[name], l) {
            Ok(f) => f,
            Err(e) => {
                failures.push(format!(
                    "set {k} ({name}, {what}): solve_forward_all failed: {e}"
                ));
                continue;
            }
        };
        for (j, e) in eqs.iter().enumerate().filter(|(_, e)| e.upright == upright) {
            total += 1;
            let kind = if e.stable {
                "stable".to_string()
            } else {
                format!("saddle with {} negative eigenvalues", e.negative)
            };
            match found.iter().find(|s| same_pose(&s.pose, &e.pose)) {
                None => failures.push(format!(
                    "set {k} ({name}, {what}, L0 = {}): equilibrium {j} missed: {} tilt {:.1}°, \
                     {kind} (forward all returned {})",
                    fmt(l),
                    pose_str(&e.pose),
                    e.tilt_deg,
                    found.len()
                )),
                Some(s) if s.stable() != e.stable || negative_eigenvalues(s) != e.negative => {
                    failures.push(format!(
                        "set {k} ({name}, {what}): equilibrium {j} ({}) found, but stable {} with \
                         {} negative eigenvalues, reference: {kind}",
                        pose_str(&e.pose),
                        s.stable(),
                        negative_eigenvalues(s)
                    ))
                }
                Some(_) => {}
            }
        }
    }
    report(
        &format!(
            "{} reference equilibria found by solve_forward_all",
            if upright { "upright" } else { "flipped" }
        ),
        total,
        &failures,
    );
}

/// (iii) Saddles: `solve_forward_all` finds every upright equilibrium of the reference (tilt
/// below 90°), with the same stability.
#[test]
fn forward_all_finds_every_upright_equilibrium() {
    forward_all_finds(true);
}

/// The references also list equilibria of a flipped cabin (tilt above 90°: the attachment ring
/// upside down), which the issue does not ask for; run with `--ignored` to see them.
#[test]
#[ignore]
fn forward_all_finds_every_flipped_equilibrium() {
    forward_all_finds(false);
}

/// Not a finding of the issue: a check of the references. Started at each reference equilibrium,
/// the solver's forward problem stays there with the same stability.
#[test]
fn reference_forward_equilibria_are_equilibria_of_the_solver() {
    let doc = load("heldout_forward_all.json");
    let sys = systems(&doc);
    let mut failures = vec![];
    let mut total = 0;
    for (k, (name, what, l, eqs)) in forward_sets(&doc).iter().enumerate() {
        let mut fwd = ForwardSolver::new(sys[name].clone()).unwrap();
        for (j, e) in eqs.iter().enumerate() {
            total += 1;
            fwd.reset();
            let tag = format!("set {k} ({name}, {what}) equilibrium {j}");
            match fwd.solve(l, Some(&e.pose)) {
                Err(err) => failures.push(format!("{tag}: forward failed: {err}")),
                Ok(s) if !same_pose(&s.pose, &e.pose) => failures.push(format!(
                    "{tag}: went to {} (reference {})",
                    pose_str(&s.pose),
                    pose_str(&e.pose)
                )),
                Ok(s) if s.stable() != e.stable || negative_eigenvalues(&s) != e.negative => {
                    failures.push(format!(
                        "{tag}: stable {} with {} negative eigenvalues, reference {} with {}",
                        s.stable(),
                        negative_eigenvalues(&s),
                        e.stable,
                        e.negative
                    ))
                }
                Ok(_) => {}
            }
        }
    }
    report(
        "reference forward equilibria vs the solver",
        total,
        &failures,
    );
}

/// A cable more than 20 times its chord long.
fn absurd(s: &feedtrack_solver::Solution) -> bool {
    s.cables.iter().any(|c| {
        let chord = c.cable.span_m.hypot(c.cable.rise_m);
        c.cable.unstretched_length_m > 20.0 * chord
    })
}
