//! The forward problem's search (issue 20): every equilibrium of a length set
//! (`solve_forward_all` / `solve_forward_set`), and recovery from a start where a cable cannot
//! span its chord or that is far from any equilibrium.

mod common;
use common::{Lcg, heavy, heavy_with};

use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{
    Motion, Pose, SearchBudget, Solution, System, solve_forward, solve_forward_all,
    solve_forward_set, solve_inverse,
};
use nalgebra::{UnitQuaternion, Vector3};

/// Negative eigenvalues of the tangent stiffness (symmetrised).
fn negative_eigenvalues(s: &Solution) -> usize {
    let k = s.verdicts.stiffness;
    let k = (k + k.transpose()) * 0.5;
    k.symmetric_eigen()
        .eigenvalues
        .iter()
        .filter(|e| **e < 0.0)
        .count()
}

fn tilt_deg(p: &Pose) -> f64 {
    let r = p.orientation.to_rotation_matrix();
    r.matrix()[(2, 2)].clamp(-1.0, 1.0).acos().to_degrees()
}

/// An equilibrium checked independently of the search: the balance recomputed from the
/// cables, every length as asked, all cables in tension, and the forward problem started at
/// its pose staying there.
fn check_equilibrium(sys: &System, s: &Solution, lengths: &[f64]) {
    let (f, m) = common::balance(sys, s);
    assert!(f < 1e-8 && m < 1e-8, "residual {f:e} {m:e} at {:?}", s.pose);
    for (a, b) in s.unstretched_lengths_m().iter().zip(lengths) {
        assert_eq!(a, b);
    }
    assert!(s.closure_residual_m < 1e-6);
    assert!(s.cables.iter().all(|c| c.cable.horizontal_tension_n > 0.0));
    let back = solve_forward(sys, lengths, Some(&s.pose)).unwrap();
    assert!(
        (back.pose.position_m - s.pose.position_m).norm() < 1e-6
            && back.pose.orientation.angle_to(&s.pose.orientation) < 1e-6,
        "forward from {:?} went to {:?}",
        s.pose,
        back.pose
    );
    assert_eq!(back.stable(), s.stable());
    assert_eq!(negative_eigenvalues(&back), negative_eigenvalues(s));
}

/// examples/requests/forward-all.json: six equal lengths on fast-like. Before the deflated
/// search `solve_forward_all` returned 5 (the stable home and 4 saddles); two independent
/// many-start searches find 4 more upright saddles (tilted about 24°, 28° and 46°).
#[test]
fn six_equal_lengths_on_fast_like_have_every_upright_equilibrium() {
    let sys = fast_like().system;
    let lengths = vec![327.4655; 6];
    let all = solve_forward_all(&sys, &lengths).unwrap();
    let upright: Vec<&Solution> = all.iter().filter(|s| tilt_deg(&s.pose) < 90.0).collect();
    assert!(upright.len() >= 9, "found {} upright", upright.len());
    // Stable first: exactly one stable equilibrium (the home pose), every other a saddle.
    assert!(all[0].stable());
    assert_eq!(negative_eigenvalues(&all[0]), 0);
    assert!(all[0].pose.position_m.z < -160.0);
    for s in &all[1..] {
        assert!(!s.stable());
        assert!(negative_eigenvalues(s) > 0, "{:?}", s.pose);
    }
    // Saddles with one, two and three unstable directions, tilted up to 46°.
    let saddles: Vec<usize> = upright[1..]
        .iter()
        .map(|s| negative_eigenvalues(s))
        .collect();
    for k in 1..=3 {
        assert!(saddles.contains(&k), "no saddle with {k}: {saddles:?}");
    }
    assert!(upright.iter().any(|s| tilt_deg(&s.pose) > 40.0));
    for s in &all {
        check_equilibrium(&sys, s, &lengths);
    }
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            let d = (a.pose.position_m - b.pose.position_m).norm()
                + a.pose.orientation.angle_to(&b.pose.orientation);
            assert!(d > 1e-6);
        }
    }
}

/// The search says what it did, within its budget; a small budget stops it early.
#[test]
fn the_search_reports_its_work_and_keeps_to_its_budget() {
    let sys = fast_like().system;
    let lengths = vec![327.4655; 6];
    let set = solve_forward_set(&sys, &lengths, SearchBudget::default()).unwrap();
    let r = &set.search;
    assert!(!r.exhausted);
    assert_eq!(r.starts_tried, r.starts);
    assert!(r.starts >= 200, "{r:?}");
    assert!(r.iterations <= r.budget.max_iterations);
    assert_eq!(set.solutions.len(), 1 + r.connected + r.deflations, "{r:?}");
    let small = SearchBudget {
        max_iterations: 200,
        deflations_per_start: 1,
    };
    let set = solve_forward_set(&sys, &lengths, small).unwrap();
    assert!(set.search.exhausted);
    assert!(set.search.starts_tried < set.search.starts);
    assert!(!set.solutions.is_empty());
    assert!(solve_forward_set(&sys, &[327.0; 5], small).is_err());
}

/// The longest chord less the cable's length at `pose` (> 0: some cable cannot span).
fn worst_chord_excess(sys: &System, pose: &Pose, lengths: &[f64]) -> f64 {
    sys.cables
        .iter()
        .zip(lengths)
        .map(|(c, l)| {
            let p = pose.position_m + pose.orientation * c.attachment_m;
            (c.anchor_m - p).norm() - l
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Poses of the heldout set's rigid group (x, y within 120 m, z −230…−90 m, tilt and yaw within
/// 8°), with the lengths of their inverse solution.
fn cases(sys: &System, n: usize, seed: u64) -> Vec<(Pose, Vec<f64>)> {
    let mut rng = Lcg(seed);
    let mut out = vec![];
    while out.len() < n {
        let pose = Pose {
            position_m: Vector3::new(
                rng.u(-120.0, 120.0),
                rng.u(-120.0, 120.0),
                rng.u(-230.0, -90.0),
            ),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::new(
                rng.u(-0.14, 0.14),
                rng.u(-0.14, 0.14),
                rng.u(-0.14, 0.14),
            )),
        };
        if let Ok(s) = solve_inverse(sys, &pose, &Motion::default()) {
            out.push((pose, s.unstretched_lengths_m()));
        }
    }
    out
}

/// Issue 20: inextensible cables, the forward problem started 1 m off the pose where a cable
/// cannot span its chord ("an inextensible cable of 131.12 m cannot span the 131.87 m chord")
/// and the inverse problem has no all-tension solution at the start (so the start cannot borrow
/// its forces): it must find the pose, not fail. Starts 1–10 m off, kept when both hold.
#[test]
fn rigid_cables_recover_from_a_start_where_a_cable_cannot_span() {
    let sys = heavy_with(None);
    let mut rng = Lcg(11);
    let mut tested = 0;
    for (pose, lengths) in cases(&sys, 40, 7) {
        for _ in 0..40 {
            let dir = Vector3::new(rng.u(-1.0, 1.0), rng.u(-1.0, 1.0), rng.u(-1.0, 1.0));
            let start = Pose {
                position_m: pose.position_m + dir.normalize() * rng.u(1.0, 10.0),
                orientation: pose.orientation,
            };
            if worst_chord_excess(&sys, &start, &lengths) <= 0.0
                || solve_inverse(&sys, &start, &Motion::default()).is_ok()
            {
                continue;
            }
            tested += 1;
            let s = solve_forward(&sys, &lengths, Some(&start))
                .unwrap_or_else(|e| panic!("from {start:?}: {e}"));
            check_equilibrium(&sys, &s, &lengths);
        }
    }
    assert!(tested >= 5, "only {tested} such starts");
}

/// Far-off starts: 20 m off and turned 90° about z, with inextensible and elastic cables (the
/// heavy system) and on fast-like: the forward problem reaches an equilibrium (the release
/// goes to a stable one when Newton and continuation do not get there).
#[test]
fn forward_recovers_from_far_off_starts() {
    let mut fast = vec![];
    let f = fast_like().system;
    let mut rng = Lcg(3);
    while fast.len() < 12 {
        let pose = Pose {
            position_m: Vector3::new(
                rng.u(-40.0, 40.0),
                rng.u(-40.0, 40.0),
                rng.u(-170.0, -140.0),
            ),
            orientation: UnitQuaternion::from_scaled_axis(Vector3::new(
                rng.u(-0.1, 0.1),
                rng.u(-0.1, 0.1),
                rng.u(-0.1, 0.1),
            )),
        };
        if let Ok(s) = solve_inverse(&f, &pose, &Motion::default()) {
            fast.push((pose, s.unstretched_lengths_m()));
        }
    }
    let mut unspannable = 0;
    for (sys, cases) in [
        (heavy_with(None), cases(&heavy_with(None), 12, 5)),
        (heavy(), cases(&heavy(), 12, 6)),
        (f.clone(), fast),
    ] {
        for (pose, lengths) in cases {
            let dir = Vector3::new(rng.u(-1.0, 1.0), rng.u(-1.0, 1.0), rng.u(-1.0, 1.0));
            let start = Pose {
                position_m: pose.position_m + dir.normalize() * 20.0,
                orientation: UnitQuaternion::from_scaled_axis(Vector3::z() * 90f64.to_radians())
                    * pose.orientation,
            };
            if worst_chord_excess(&sys, &start, &lengths) > 0.0 {
                unspannable += 1;
            }
            let s = solve_forward(&sys, &lengths, Some(&start))
                .unwrap_or_else(|e| panic!("{}: from {start:?}: {e}", sys.name));
            check_equilibrium(&sys, &s, &lengths);
        }
    }
    assert!(unspannable >= 10, "only {unspannable} unspannable starts");
}

/// The held-out reference of issue 20 (`tests/data/heldout_forward_all.json`, from the branch
/// `heldout-data`: an independent numpy model, 2 500 random + 48 structured starts per set):
/// every upright reference equilibrium (tilt below 90°) is found, matched by pose (1e-4 m,
/// 1e-5 rad), with the same number of negative stiffness eigenvalues. The systems are named
/// `fast-like`, `heavy` and `heavy-rigid` (as `heavy()` here).
#[test]
fn every_held_out_reference_equilibrium_is_found() {
    use serde_json::Value;
    let path = format!(
        "{}/tests/data/heldout_forward_all.json",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let doc: Value = serde_json::from_str(&text).unwrap();
    let num = |v: &Value| v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"));
    let mut failures = vec![];
    let (mut total, mut found_total) = (0, 0);
    for (k, set) in doc["sets"].as_array().unwrap().iter().enumerate() {
        let sys = match set["system"].as_str().unwrap() {
            "fast-like" => fast_like().system,
            "heavy" => heavy(),
            "heavy-rigid" => heavy_with(None),
            other => panic!("unknown system {other}"),
        };
        let lengths: Vec<f64> = set["unstretched_lengths_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(num)
            .collect();
        let t = std::time::Instant::now();
        let got = solve_forward_set(&sys, &lengths, SearchBudget::default()).unwrap();
        let ms = t.elapsed().as_secs_f64() * 1e3;
        found_total += got.solutions.len();
        let mut upright = 0;
        for e in set["equilibria"].as_array().unwrap() {
            if !e["upright"].as_bool().unwrap() {
                continue;
            }
            upright += 1;
            total += 1;
            let p = &e["pose"]["position_m"];
            let q = &e["pose"]["orientation"]["quaternion_wxyz"];
            let pose = Pose {
                position_m: Vector3::new(num(&p[0]), num(&p[1]), num(&p[2])),
                orientation: UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    num(&q[0]),
                    num(&q[1]),
                    num(&q[2]),
                    num(&q[3]),
                )),
            };
            let negative = e["negative_eigenvalues"].as_u64().unwrap() as usize;
            match got.solutions.iter().find(|s| {
                (s.pose.position_m - pose.position_m).norm() < 1e-4
                    && s.pose.orientation.angle_to(&pose.orientation) < 1e-5
            }) {
                None => failures.push(format!(
                    "set {k} ({}): missed {pose:?} with {negative} negative eigenvalues",
                    set["what"]
                )),
                Some(s) if negative_eigenvalues(s) != negative => failures.push(format!(
                    "set {k}: {pose:?} found with {} negative eigenvalues, reference {negative}",
                    negative_eigenvalues(s)
                )),
                Some(_) => {}
            }
        }
        println!(
            "set {k} ({}): {} found ({} upright in the reference) in {ms:.0} ms, {:?}",
            set["what"],
            got.solutions.len(),
            upright,
            got.search
        );
    }
    println!("{total} upright reference equilibria, {found_total} found in all");
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
