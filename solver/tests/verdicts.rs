//! Verdicts that operators act on: a pose with an all-tension equilibrium is never refused
//! (the held-out rule: no pose whose lengths lead `forward` back to it), impossible answers
//! are flagged, refusals carry their evidence.

mod common;
use common::{Lcg, heavy};

use feedtrack_solver::ViolationKind;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{
    ForwardSolver, InverseSolver, Motion, Pose, SolverError, System, solve_forward, solve_inverse,
};
use nalgebra::{UnitQuaternion, Vector3};

/// Equilibria found by the forward problem from perturbed lengths, kept when every cable is in
/// tension and the equilibrium is stable: each is a pose the inverse must accept.
fn held_out(
    sys: &System,
    base: &[f64],
    spread_m: f64,
    n: usize,
    seed: u64,
) -> Vec<(Pose, Vec<f64>)> {
    let mut rng = Lcg(seed);
    let mut out = vec![];
    let mut fwd = ForwardSolver::new(sys.clone()).unwrap();
    let mut tries = 0;
    while out.len() < n && tries < 20 * n {
        tries += 1;
        let l: Vec<f64> = base
            .iter()
            .map(|b| b + spread_m * (2.0 * rng.next() - 1.0))
            .collect();
        fwd.reset();
        if let Ok(s) = fwd.solve(&l, None)
            && s.stable()
            && s.cables.iter().all(|c| c.cable.horizontal_tension_n > 0.0)
        {
            out.push((s.pose.clone(), l));
        }
    }
    assert_eq!(out.len(), n, "not enough equilibria found");
    out
}

fn check_held_out(sys: &System, cases: &[(Pose, Vec<f64>)]) -> usize {
    let mut slack_pairs = 0;
    for (k, (pose, lengths)) in cases.iter().enumerate() {
        // Cold, every time: a fresh solver.
        let s = match solve_inverse(sys, pose, &Motion::default()) {
            Ok(s) => s,
            Err(e) => panic!("case {k}: refused a pose with an all-tension equilibrium: {e}"),
        };
        for (a, b) in s.unstretched_lengths_m().iter().zip(lengths) {
            assert!((a - b).abs() < 1e-6, "case {k}: length {a} vs {b}");
        }
        let hmax = s
            .cables
            .iter()
            .map(|c| c.cable.horizontal_tension_n)
            .fold(0.0, f64::max);
        if s.cables
            .iter()
            .any(|c| c.cable.horizontal_tension_n < 0.3 * hmax)
        {
            slack_pairs += 1;
        }
    }
    slack_pairs
}

#[test]
fn heavy_cable_equilibria_are_never_refused() {
    let sys = heavy();
    let home = sys.home_pose.clone().unwrap();
    let base = solve_inverse(&sys, &home, &Motion::default())
        .unwrap()
        .unstretched_lengths_m();
    let cases = held_out(&sys, &base, 30.0, 60, 7);
    let slack = check_held_out(&sys, &cases);
    assert!(
        slack > 5,
        "the search found only {slack} poses with a slack pair"
    );
}

#[test]
fn fast_like_equilibria_over_the_cap_are_never_refused() {
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    let mut cases = vec![];
    for (az, zen) in [(0.0f64, 0.0f64), (90.0, 20.0), (200.0, 38.0), (300.0, 30.0)] {
        let p = refl.focal_pose(az.to_radians(), zen.to_radians());
        let base = solve_inverse(&sys, &p, &Motion::default())
            .unwrap()
            .unstretched_lengths_m();
        cases.extend(held_out(&sys, &base, 15.0, 10, 11 + az as u64));
    }
    check_held_out(&sys, &cases);
}

#[test]
fn a_cable_sagging_into_the_dish_is_not_feasible() {
    // The case: cable 2 far longer than the others.
    let sys = fast_like().system;
    let s = solve_forward(&sys, &[333.82, 730.55, 328.79, 325.77, 326.4, 332.59], None).unwrap();
    assert!(!s.feasible());
    let c2 = &s.cables[1].cable;
    assert!(c2.tension_min_n() < 20_000.0);
    assert!((c2.tension_min_n() - c2.horizontal_tension_n).abs() < 1e-9);
    let clear = s
        .verdicts
        .violations
        .iter()
        .find(|v| v.kind == ViolationKind::Clearance && v.cable == Some(1))
        .expect("clearance violation on cable 2");
    assert!(clear.value < -100.0, "gap {}", clear.value);
    let p = clear.point_m.unwrap();
    // The point is behind the sphere: further than R from the centre.
    assert!((p.norm() - 300.0 + clear.value).abs() < 1e-6);
    assert!(
        s.verdicts
            .violations
            .iter()
            .any(|v| v.kind == ViolationKind::MinTension && v.cable == Some(1))
    );
}

#[test]
fn a_pose_at_the_dish_bottom_is_not_feasible() {
    let sys = fast_like().system;
    let s = solve_inverse(
        &sys,
        &Pose::at(Vector3::new(0.0, 0.0, -300.0)),
        &Motion::default(),
    )
    .unwrap();
    assert!(!s.feasible());
    let body = s
        .verdicts
        .violations
        .iter()
        .find(|v| v.kind == ViolationKind::Clearance && v.cable.is_none())
        .expect("the cabin's clearance");
    assert!((body.value + 6.5).abs() < 1e-9, "{}", body.value);
}

#[test]
fn refusals_say_what_was_searched() {
    // Straight up beside an anchor: cable 1 would have to push whatever the search.
    let sys = fast_like().system;
    let a = sys.cables[0].anchor_m;
    let pose = Pose {
        position_m: Vector3::new(a.x * 0.95, a.y * 0.95, a.z - 5.0),
        orientation: UnitQuaternion::identity(),
    };
    match InverseSolver::new(sys)
        .unwrap()
        .solve(&pose, &Motion::default())
    {
        Err(SolverError::Infeasible { evidence, .. }) => {
            assert!(evidence.contains("straight-chord"), "{evidence}");
            assert!(evidence.contains("continuation"), "{evidence}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn circle_winch_speeds_are_exact_at_any_step() {
    use feedtrack_solver::fixtures::presets::paper_3_cable;
    use feedtrack_solver::ops::trajectory::{Trajectory, TrajectoryRun};
    let p = paper_3_cable();
    let sys = p.system.clone();
    // The case: step 1 s; differences of solved lengths were 2.4 % off at t = 0.
    let Trajectory::Circle {
        center_m,
        radius_m,
        angular_velocity_rad_s,
        start_angle_rad,
        orientation,
        ..
    } = p.default_trajectory
    else {
        unreachable!()
    };
    let traj = Trajectory::Circle {
        center_m,
        radius_m,
        angular_velocity_rad_s,
        start_angle_rad,
        duration_s: 4.0,
        step_s: 1.0,
        orientation,
    };
    // Reference: central differences of exact cold solves over 10 µs (not the solver's rates).
    let exact_rate = |t: f64| {
        let l = |t: f64| {
            let (p, m) = traj.at(t);
            solve_inverse(&sys, &p, &m).unwrap().unstretched_lengths_m()
        };
        let (a, b) = (l(t + 1e-5), l(t - 1e-5));
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x - y) / 2e-5)
            .collect::<Vec<_>>()
    };
    for s in TrajectoryRun::new(sys.clone(), traj.clone()).unwrap() {
        let r = s.length_rates_m_s.clone().unwrap();
        let e = exact_rate(s.t_s);
        for (a, b) in r.iter().zip(&e) {
            assert!((a - b).abs() < 1e-6, "t {}: {r:?} vs {e:?}", s.t_s);
        }
        if s.t_s == 0.0 {
            // Symmetric about the x axis at θ = 0: cable 1 still, cables 2 and 3 opposite.
            assert!(r[0].abs() < 1e-9, "{r:?}");
            assert!((r[1] + r[2]).abs() < 1e-9, "{r:?}");
            assert!((r[1] + 7.0334).abs() < 1e-3, "{r:?}");
        }
    }
}

#[test]
fn a_focal_arc_from_the_zenith_starts_without_a_spurious_spin_up() {
    use feedtrack_solver::ops::trajectory::Trajectory;
    let sys = fast_like().system;
    // 0 → 12° in 80 s (fast, so an error would show; below the 14° tilt limit, so the cabin
    // tilts with the zenith angle all the way).
    let arc = Trajectory::focal_arc(&sys, 180.0, 0.0, 12.0, 80.0, 1.0);
    let rate = 12f64.to_radians() / 80.0;
    for t in [0.0, 0.2, 40.0, 79.8, 80.0] {
        let (_, m) = arc.at(t);
        // The tilt grows at the zenith rate about a fixed horizontal axis: ω = rate, α = 0.
        let w = m.angular_velocity_rad_s.norm();
        assert!((w - rate).abs() < 1e-6 * rate, "t {t}: ω {w} vs {rate}");
        assert!(
            m.angular_acceleration_rad_s2.norm() < 1e-6 * rate,
            "t {t}: α {:?}",
            m.angular_acceleration_rad_s2
        );
    }
}
