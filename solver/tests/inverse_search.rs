//! The cold inverse search (issue 20): a pose with an all-tension equilibrium is never refused,
//! the answer is the taut equilibrium (least total unstretched length) of those the search
//! finds, `solve_all` lists them, and a refusal names the searches it made.
//!
//! Held-out poses come from the forward problem: widely spread lengths (0.4–2.2× the home
//! lengths) → `ForwardSolver` → an equilibrium with every `H > 0` → its pose. The inverse must
//! accept each pose and return lengths whose total is at most the generating lengths' total.

mod common;
use common::{Lcg, heavy, heavy_with};

use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::inverse::SearchKind;
use feedtrack_solver::{
    ForwardSolver, InverseSolver, Motion, Pose, SolverError, System, solve_forward_all,
    solve_inverse,
};
use nalgebra::{UnitQuaternion, Vector3};

/// Poses of forward equilibria (every `H > 0`) from lengths `U(lo, hi)` × the home lengths.
fn held_out(sys: &System, n: usize, lo: f64, hi: f64, seed: u64) -> Vec<(Pose, Vec<f64>)> {
    let home = sys.default_pose();
    let base = solve_inverse(sys, &home, &Motion::default())
        .expect("home pose")
        .unstretched_lengths_m();
    let mut rng = Lcg(seed);
    let mut fwd = ForwardSolver::new(sys.clone()).expect("system");
    let mut out = vec![];
    let mut tries = 0;
    while out.len() < n && tries < 400 * n {
        tries += 1;
        let l: Vec<f64> = base
            .iter()
            .map(|b| b * (lo + (hi - lo) * rng.next()))
            .collect();
        fwd.reset();
        if let Ok(s) = fwd.solve(&l, None)
            && s.cables.iter().all(|c| c.cable.horizontal_tension_n > 0.0)
            && s.residual_n < 1e-6 * sys.body.mass_kg * sys.gravity_m_s2
        {
            out.push((s.pose.clone(), s.unstretched_lengths_m()));
        }
    }
    assert_eq!(out.len(), n, "not enough equilibria in {tries} tries");
    out
}

/// Every pose accepted, each answer no longer in total than the lengths that made the pose;
/// returns how many had a slack pair (two cables below 30 % of the largest H).
fn check(sys: &System, cases: &[(Pose, Vec<f64>)]) -> usize {
    let mut failures = vec![];
    let mut slack_pairs = 0;
    for (k, (pose, lengths)) in cases.iter().enumerate() {
        let total: f64 = lengths.iter().sum();
        match solve_inverse(sys, pose, &Motion::default()) {
            Err(e) => failures.push(format!("case {k}: refused (L0 = {lengths:.4?}): {e}")),
            Ok(s) => {
                let got: f64 = s.unstretched_lengths_m().iter().sum();
                if got > total + 1e-6 {
                    failures.push(format!(
                        "case {k}: total L0 {got:.6} > {total:.6} of the generating lengths \
                         {lengths:.4?} (got {:.4?})",
                        s.unstretched_lengths_m()
                    ));
                }
                assert!(s.cables.iter().all(|c| c.cable.horizontal_tension_n > 0.0
                    && c.cable.unstretched_length_m.is_finite()));
            }
        }
        let h: Vec<f64> = {
            let mut f = ForwardSolver::new(sys.clone()).expect("system");
            f.solve(lengths, Some(pose))
                .map(|s| {
                    s.cables
                        .iter()
                        .map(|c| c.cable.horizontal_tension_n)
                        .collect()
                })
                .unwrap_or_default()
        };
        let hmax = h.iter().copied().fold(0.0, f64::max);
        if h.iter().filter(|x| **x < 0.3 * hmax).count() >= 2 {
            slack_pairs += 1;
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} held-out poses fail:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
    slack_pairs
}

#[test]
fn heavy_cable_poses_from_widely_spread_lengths_are_accepted_taut() {
    let sys = heavy();
    let cases = held_out(&sys, 64, 0.4, 2.2, 20);
    let slack = check(&sys, &cases);
    assert!(slack >= 5, "only {slack} cases with a slack pair");
}

#[test]
fn rigid_heavy_cable_poses_from_widely_spread_lengths_are_accepted_taut() {
    let sys = heavy_with(None);
    let cases = held_out(&sys, 24, 0.4, 2.2, 21);
    check(&sys, &cases);
}

#[test]
fn fast_like_poses_around_the_cap_are_accepted_taut() {
    let sys = fast_like().system;
    let cases = held_out(&sys, 24, 0.9, 1.3, 22);
    check(&sys, &cases);
}

#[test]
fn the_issues_heavy_pose_is_accepted() {
    // Issue 20: refused with "cable 3 would have to push … no continuation: the home pose
    // itself did not solve"; its equilibrium has these lengths (all H ≥ 11.5 kN, stable).
    let sys = heavy();
    let l = [716.6158, 323.2904, 275.8834, 193.1418, 129.2733, 219.0994];
    let all = solve_forward_all(&sys, &l).expect("the issue's lengths have an equilibrium");
    let mut tried = 0;
    for fwd in all
        .iter()
        .filter(|s| s.cables.iter().all(|c| c.cable.horizontal_tension_n > 0.0))
    {
        tried += 1;
        let s = solve_inverse(&sys, &fwd.pose, &Motion::default()).expect("accepted");
        assert!(s.unstretched_lengths_m().iter().sum::<f64>() <= l.iter().sum::<f64>() + 1e-3);
    }
    assert!(tried > 0);
}

#[test]
fn a_pose_that_needs_a_push_is_refused_naming_the_searches() {
    let sys = fast_like().system;
    let a = sys.cables[0].anchor_m;
    let pose = Pose {
        position_m: Vector3::new(a.x * 0.95, a.y * 0.95, a.z - 5.0),
        orientation: UnitQuaternion::identity(),
    };
    let mut inv = InverseSolver::new(sys).expect("system");
    match inv.solve(&pose, &Motion::default()) {
        Err(SolverError::Infeasible { evidence, cables }) => {
            for what in [
                "straight-chord",
                "weight continuation",
                "multi-start",
                "continuation from the home pose",
                "budget",
            ] {
                assert!(evidence.contains(what), "{what} missing from: {evidence}");
            }
            assert!(!cables.is_empty());
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        inv.solve_all(&pose, &Motion::default()),
        Err(SolverError::Infeasible { .. })
    ));
}

#[test]
fn the_cold_answer_says_which_search_found_it() {
    let sys = fast_like().system;
    let pose = sys.default_pose();
    let mut inv = InverseSolver::new(sys).expect("system");
    inv.solve(&pose, &Motion::default()).expect("home");
    assert_ne!(inv.last_search().kind, SearchKind::Warm);
    inv.solve(&pose, &Motion::default()).expect("home");
    assert_eq!(inv.last_search().kind, SearchKind::Warm);
}

#[test]
fn rigid_multi_branch_poses_answer_the_taut_branch_and_list_both() {
    // Rigid heavy cables: held-out poses whose generating equilibrium is a long branch (its
    // total length exceeds the taut one's): the cold answer is the taut one and `solve_all`
    // lists the long branch too.
    let sys = heavy_with(None);
    let cases = held_out(&sys, 24, 0.4, 2.2, 21);
    let mut multi = 0;
    for (k, (pose, lengths)) in cases.iter().enumerate() {
        let mut inv = InverseSolver::new(sys.clone()).expect("system");
        let set = inv.solve_all(pose, &Motion::default()).expect("accepted");
        let totals: Vec<f64> = set
            .solutions
            .iter()
            .map(|s| s.unstretched_lengths_m().iter().sum())
            .collect();
        assert!(
            totals.windows(2).all(|w| w[0] <= w[1]),
            "case {k}: not taut first"
        );
        assert_eq!(set.solutions.len(), set.found_by.len());
        assert_eq!(set.search.distinct, set.solutions.len());
        let cold = solve_inverse(&sys, pose, &Motion::default()).expect("accepted");
        assert_eq!(
            cold.unstretched_lengths_m(),
            set.solutions[0].unstretched_lengths_m()
        );
        let generating: f64 = lengths.iter().sum();
        if generating > totals[0] + 1e-3 {
            multi += 1;
            assert!(
                set.solutions.iter().any(|s| s
                    .unstretched_lengths_m()
                    .iter()
                    .zip(lengths)
                    .all(|(a, b)| (a - b).abs() < 1e-6)),
                "case {k}: the generating branch {lengths:.4?} is not listed"
            );
        }
    }
    assert!(multi >= 1, "no multi-branch case among the held-out poses");
}
