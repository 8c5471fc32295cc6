//! The quasi-static cable mass in the modes, with and without the backstay (issue 20), against
//! `tests/data/modes_backstay_mass.json`, made by `tools/modes_backstay_mass.py`: central
//! differences (Richardson, 1 mm and 2 mm) of its own elastic catenary solve with the end moved
//! along x, y, z, the backstay law `δL0 = (L_b/EA) δT_anchor` enforced, Gauss–Legendre over the
//! span's material, and the backstay's own axial motion (`ρ L_b/3 g gᵀ`, `g = ∂L0/∂P`).
//!
//! Without the backstay the reference is today's model (a check of the method); with it, it is
//! the same Rayleigh estimate made consistent with the stiffness's backstay.

use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::stiffness::{cable_mass, lowest_frequency_hz, mass_matrix};
use feedtrack_solver::{Motion, Pose, Solution, System, solve_inverse};
use nalgebra::{DMatrix, Matrix3, Quaternion, UnitQuaternion, Vector3};
use serde_json::Value;

const REL_TOL: f64 = 1e-4;

fn data() -> Value {
    serde_json::from_str(include_str!("data/modes_backstay_mass.json")).expect("reference data")
}

fn matrix(v: &Value) -> DMatrix<f64> {
    let rows = v.as_array().unwrap();
    let n = rows.len();
    DMatrix::from_fn(n, n, |i, j| rows[i][j].as_f64().unwrap())
}

fn matrix3(v: &Value) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap())
}

fn pose_of(case: &Value) -> Pose {
    let p = &case["pose"]["position_m"];
    let q = &case["pose"]["quaternion_wxyz"];
    let f = |v: &Value, i: usize| v[i].as_f64().unwrap();
    Pose {
        position_m: Vector3::new(f(p, 0), f(p, 1), f(p, 2)),
        orientation: UnitQuaternion::from_quaternion(Quaternion::new(
            f(q, 0),
            f(q, 1),
            f(q, 2),
            f(q, 3),
        )),
    }
}

fn without_backstay() -> System {
    let mut sys = fast_like().system;
    for c in &mut sys.cables {
        c.backstay_length_m = None;
    }
    sys
}

fn solve(sys: &System, case: &Value) -> Solution {
    let sol = solve_inverse(sys, &pose_of(case), &Motion::default()).unwrap();
    for (c, r) in sol.cables.iter().zip(case["cables"].as_array().unwrap()) {
        let l0 = r["unstretched_length_m"].as_f64().unwrap();
        assert!((c.cable.unstretched_length_m - l0).abs() < 1e-6);
    }
    sol
}

/// Entry by entry: `|a − b| ≤ tol · max(|b|, 10⁻³ max|B|)` (structural zeros against the
/// matrix's scale). Returns the worst ratio of error to allowance and where.
fn worst(a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) -> (f64, usize, usize) {
    let scale = b.abs().max();
    let mut out = (0.0, 0, 0);
    for i in 0..b.nrows() {
        for j in 0..b.ncols() {
            let allow = tol * b[(i, j)].abs().max(1e-3 * scale);
            let r = (a[(i, j)] - b[(i, j)]).abs() / allow;
            if r > out.0 {
                out = (r, i, j);
            }
        }
    }
    out
}

fn to_d(m: &Matrix3<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(3, 3, |i, j| m[(i, j)])
}

/// Compares the body's mass matrix and every cable's end mass with the reference `key`s; the
/// failures, one line each.
fn compare(sys: &System, body_key: &str, cable_key: &str) -> Vec<String> {
    let mut failures = vec![];
    for case in data()["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let sol = solve(sys, case);
        let want = matrix(&case["mass_matrix_kg"][body_key]);
        let got = mass_matrix(sys, &sol);
        let (r, i, j) = worst(&got, &want, REL_TOL);
        if r > 1.0 {
            failures.push(format!(
                "{name}: mass[{i}][{j}] = {:.1} kg, reference {:.1} kg; largest difference \
                 {:.3e} of max|M|; mass[0][0] {:.1} vs {:.1} kg ({:+.2} %)",
                got[(i, j)],
                want[(i, j)],
                (&got - &want).abs().max() / want.abs().max(),
                got[(0, 0)],
                want[(0, 0)],
                100.0 * (got[(0, 0)] - want[(0, 0)]) / want[(0, 0)]
            ));
        }
        for (k, c) in case["cables"].as_array().unwrap().iter().enumerate() {
            let want = to_d(&matrix3(&c[cable_key]));
            let got = to_d(&cable_mass(sys, k, &sol));
            let (r, i, j) = worst(&got, &want, REL_TOL);
            if r > 1.0 {
                failures.push(format!(
                    "{name} cable {k}: end mass[{i}][{j}] = {:.2} kg, reference {:.2} kg",
                    got[(i, j)],
                    want[(i, j)]
                ));
            }
        }
    }
    failures
}

#[test]
fn mass_without_backstay_is_todays_model() {
    let f = compare(
        &without_backstay(),
        "without_backstay",
        "end_mass_without_backstay_kg",
    );
    assert!(f.is_empty(), "{}", f.join("\n"));
}

#[test]
fn mass_with_backstay_follows_the_backstay() {
    let f = compare(
        &fast_like().system,
        "with_backstay",
        "end_mass_with_backstay_kg",
    );
    assert!(f.is_empty(), "{} off:\n{}", f.len(), f.join("\n"));
}

#[test]
fn lowest_frequency_with_backstay_mass() {
    let sys = fast_like().system;
    let mut failures = vec![];
    for case in data()["cases"].as_array().unwrap() {
        let name = case["name"].as_str().unwrap();
        let sol = solve(&sys, case);
        let want = case["lowest_frequency_hz"]["with_backstay"]
            .as_f64()
            .unwrap();
        let got = lowest_frequency_hz(&sys, &sol).expect("stable");
        if (got - want).abs() > REL_TOL * want {
            failures.push(format!(
                "{name}: lowest frequency {got:.5} Hz, reference {want:.5} Hz ({:+.2} %)",
                100.0 * (got - want) / want
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn lowest_frequency_without_backstay() {
    let sys = without_backstay();
    for case in data()["cases"].as_array().unwrap() {
        let sol = solve(&sys, case);
        let want = case["lowest_frequency_hz"]["without_backstay"]
            .as_f64()
            .unwrap();
        let got = lowest_frequency_hz(&sys, &sol).expect("stable");
        assert!(
            (got - want).abs() < REL_TOL * want,
            "{}: {got} vs {want}",
            case["name"]
        );
    }
}

/// The stiffness the frequencies use, against the generator's own central differences of the
/// body's wrench with the backstay law enforced (a check of both sides' backstay).
#[test]
fn stiffness_matches_the_references_wrench_differences() {
    let sys = fast_like().system;
    for case in data()["cases"].as_array().unwrap() {
        let sol = solve(&sys, case);
        let want = matrix(&case["our_wrench_stiffness"]);
        let got = DMatrix::from_fn(6, 6, |i, j| sol.verdicts.stiffness[(i, j)]);
        let rel = (&got - &want).abs().max() / want.abs().max();
        assert!(rel < 1e-5, "{}: {rel:e}", case["name"]);
    }
}
