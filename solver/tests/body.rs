//! A body on N cables: inverse, forward, presets, feasibility, trajectories.

use feedtrack_solver::ViolationKind;
use feedtrack_solver::fixtures::presets::{
    FAST_LIKE_GEOMETRY, fast_like, fast_like_with, paper_3_cable,
};
use feedtrack_solver::mechanics::cable::LowestLocation;
use feedtrack_solver::mechanics::cable::solve_from_length;
use feedtrack_solver::ops::trajectory::{TimedPose, Trajectory, TrajectoryRun};
use feedtrack_solver::rotation::{paper_rotation, tilt_rad};
use feedtrack_solver::{
    ForwardSolver, InverseSolver, Motion, Pose, Solution, SolverError, solve_forward, solve_inverse,
};
use nalgebra::{UnitQuaternion, Vector3};

mod common;

use common::balance;

/// Each cable re-solved on its own from its length must give the same forces.
fn check_closures(s: &Solution) {
    for c in &s.cables {
        let k = &c.cable;
        let again =
            solve_from_length(k.span_m, k.rise_m, &k.params, k.unstretched_length_m, None).unwrap();
        let t = k.tension_max_n();
        assert!(
            (again.horizontal_tension_n - k.horizontal_tension_n).abs() < 1e-7 * t,
            "{again:?} vs {k:?}"
        );
        assert!((again.vertical_force_body_n - k.vertical_force_body_n).abs() < 1e-7 * t);
        let wl = k.params.weight_n_per_m * k.unstretched_length_m;
        assert!((k.vertical_force_anchor_n() - k.vertical_force_body_n - wl).abs() < 1e-9 * wl);
    }
}

#[test]
fn paper_rotation_e_gt_equals_nalgebra() {
    for (axis, deg) in [
        (Vector3::new(1.0, 0.0, 0.0), 30.0),
        (Vector3::new(0.3, -0.5, 0.8), 73.0),
        (Vector3::new(-2.0, 1.0, 0.5), 179.0),
        (Vector3::new(0.0, 0.0, 1.0), -45.0),
    ] {
        let ours = paper_rotation(axis, f64::to_radians(deg));
        let q = UnitQuaternion::from_axis_angle(
            &nalgebra::Unit::new_normalize(axis),
            f64::to_radians(deg),
        );
        let diff = (ours - q.to_rotation_matrix().matrix()).abs().max();
        assert!(diff < 1e-14, "{axis} {deg}: {diff}");
    }
}

#[test]
fn inverse_with_full_motion_balances_and_closes() {
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    let pose = refl.focal_pose(0.7, 0.5);
    let motion = Motion {
        velocity_m_s: Vector3::new(0.02, -0.01, 0.005),
        acceleration_m_s2: Vector3::new(0.05, 0.02, -0.03),
        angular_velocity_rad_s: Vector3::new(0.01, -0.02, 0.005),
        angular_acceleration_rad_s2: Vector3::new(0.003, 0.001, -0.002),
    };
    let s = solve_inverse(&sys, &pose, &motion).unwrap();
    let (f, m) = balance(&sys, &s);
    assert!(f < 1e-9 && m < 1e-9, "{f} {m}");
    check_closures(&s);
    // The inertial load matters: the static answer differs.
    let s0 = solve_inverse(&sys, &pose, &Motion::default()).unwrap();
    let dh =
        (s.cables[0].cable.horizontal_tension_n - s0.cables[0].cable.horizontal_tension_n).abs();
    assert!(dh > 1.0, "{dh}");
}

#[test]
fn fast_like_holds_every_pose_of_its_working_range_in_tension() {
    // Focal sphere, zenith 0…40°, every azimuth, the cabin tilted toward the source by
    // min(zenith, 14°); cold start at every point.
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    let mut solver = InverseSolver::new(sys.clone()).unwrap();
    let mut min_t = f64::INFINITY;
    let mut count = 0;
    for az in (0..360).step_by(15) {
        for zen in (0..=40).step_by(5) {
            let pose = refl.focal_pose(f64::to_radians(az as f64), f64::to_radians(zen as f64));
            assert!(tilt_rad(&pose.orientation) <= f64::to_radians(14.0) + 1e-12);
            solver.reset();
            let s = solver
                .solve(&pose, &Motion::default())
                .unwrap_or_else(|e| panic!("az {az} zen {zen}: {e}"));
            assert!(
                s.feasible(),
                "az {az} zen {zen}: {:?}",
                s.verdicts.violations
            );
            let (f, m) = balance(&sys, &s);
            assert!(f < 1e-9 && m < 1e-9);
            for c in &s.cables {
                min_t = min_t.min(c.cable.tension_body_n().min(c.cable.tension_anchor_n()));
            }
            count += 1;
        }
    }
    assert_eq!(count, 24 * 9);
    assert!(min_t > 50_000.0, "smallest tension {min_t} N");
}

#[test]
fn fast_like_yaw_is_held_by_the_cables() {
    // Yaw changes the lengths (the equations are non-singular in yaw) and is solvable cold.
    let sys = fast_like().system;
    let base = Pose::at(Vector3::new(0.0, 0.0, -161.67));
    let yawed = Pose {
        position_m: base.position_m,
        orientation: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f64::to_radians(2.0)),
    };
    let a = solve_inverse(&sys, &base, &Motion::default()).unwrap();
    let b = solve_inverse(&sys, &yawed, &Motion::default()).unwrap();
    let dl: Vec<f64> = a
        .cables
        .iter()
        .zip(&b.cables)
        .map(|(x, y)| y.cable.unstretched_length_m - x.cable.unstretched_length_m)
        .collect();
    // Alternating attachments: odd and even cables lengthen and shorten oppositely.
    assert!(dl.iter().all(|d| d.abs() > 0.01), "{dl:?}");
    assert!(dl[0] * dl[1] < 0.0);
    // With radial attachments (no offset) yaw has no stiffness: the equations are singular.
    let mut geo = FAST_LIKE_GEOMETRY;
    geo.attachment_offset_deg = 0.0;
    let radial = fast_like_with(geo).system;
    match solve_inverse(&radial, &base, &Motion::default()) {
        Err(SolverError::NoConvergence { reason, .. }) => {
            assert!(reason.contains("singular"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn pose_needing_a_push_is_infeasible_naming_the_cables() {
    let sys = paper_3_cable().system;
    // Outside the anchors' triangle, beyond anchors 2 and 3: all cables pull toward −x.
    match solve_inverse(
        &sys,
        &Pose::at(Vector3::new(400.0, 0.0, 0.0)),
        &Motion::default(),
    ) {
        Err(SolverError::Infeasible { cables, .. }) => {
            assert!(!cables.is_empty());
            assert!(cables.iter().all(|(_, t)| *t < 0.0));
            // Cable 1 (the one on the far side) would have to push.
            assert!(cables.iter().any(|(i, _)| *i == 0), "{cables:?}");
        }
        other => panic!("{other:?}"),
    }
    // Accelerating downward at 20 m/s² (faster than gravity) needs a net pull down of
    // m(20 − g) = 1020 N. Straight cables cannot give it (the chord estimate needs all three to
    // push), but heavy ones can: each hangs in a deep loop below the body and its weight pulls
    // the body down. The search finds that equilibrium, every H > 0.
    let motion = Motion {
        acceleration_m_s2: Vector3::new(0.0, 0.0, -20.0),
        ..Motion::default()
    };
    let s = solve_inverse(&sys, &Pose::at(Vector3::new(30.0, 0.0, 0.0)), &motion).unwrap();
    let pull: f64 = s.cables.iter().map(|c| c.cable.vertical_force_body_n).sum();
    assert!((pull + 100.0 * (20.0 - 9.8)).abs() < 1e-6, "{pull}");
    for c in &s.cables {
        assert!(c.cable.horizontal_tension_n > 0.0);
        assert!(c.cable.vertical_force_body_n < 0.0);
        assert_eq!(c.lowest_point_world().1, LowestLocation::Interior);
    }
}

#[test]
fn tension_limits_are_reported_as_violations() {
    let mut sys = fast_like().system;
    for c in &mut sys.cables {
        c.tension_limits_n = Some((150_000.0, 160_000.0));
    }
    let pose = sys
        .reflector
        .as_ref()
        .unwrap()
        .focal_pose(0.0, f64::to_radians(30.0));
    let s = solve_inverse(&sys, &pose, &Motion::default()).unwrap();
    assert!(!s.feasible());
    assert!(!s.verdicts.violations.is_empty());
    for v in &s.verdicts.violations {
        let c = &s.cables[v.cable.unwrap()].cable;
        match v.kind {
            ViolationKind::MaxTension => {
                assert!(c.tension_max_n() > 160_000.0);
                assert!((v.by() - (c.tension_max_n() - 160_000.0)).abs() < 1e-6);
            }
            ViolationKind::MinTension => {
                assert!(v.value < 150_000.0);
                assert_eq!(v.value, c.tension_min_n());
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn forward_of_inverse_is_identity_over_the_working_range_cold() {
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    for (az, zen) in [
        (0.0, 0.0),
        (30.0, 40.0),
        (135.0, 25.0),
        (250.0, 40.0),
        (300.0, 10.0),
    ] {
        let pose = refl.focal_pose(f64::to_radians(az), f64::to_radians(zen));
        let inv = solve_inverse(&sys, &pose, &Motion::default()).unwrap();
        // Cold start from the home pose (zenith), far from the target at 40°.
        let fwd = solve_forward(&sys, &inv.unstretched_lengths_m(), None).unwrap();
        let dp = (fwd.pose.position_m - pose.position_m).norm();
        let dq = fwd.pose.orientation.angle_to(&pose.orientation);
        assert!(dp < 1e-6, "az {az} zen {zen}: {dp} m");
        assert!(dq < 1e-8, "az {az} zen {zen}: {dq} rad");
        let (f, m) = balance(&sys, &fwd);
        assert!(f < 1e-9 && m < 1e-9);
        check_closures(&fwd);
    }
    // The paper's point mass, cold from its home pose.
    let sys = paper_3_cable().system;
    for p in [
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(-25.0, 40.0, -10.0),
        Vector3::new(60.0, -30.0, 20.0),
    ] {
        let inv = solve_inverse(&sys, &Pose::at(p), &Motion::default()).unwrap();
        let fwd = solve_forward(&sys, &inv.unstretched_lengths_m(), None).unwrap();
        assert!(
            (fwd.pose.position_m - p).norm() < 1e-6,
            "{p}: {}",
            fwd.pose.position_m
        );
    }
}

#[test]
fn forward_warm_follows_a_trajectory() {
    let pre = fast_like();
    let sys = pre.system.clone();
    let mut fwd = ForwardSolver::new(sys.clone()).unwrap();
    let mut inv = InverseSolver::new(sys).unwrap();
    for k in (0..600).step_by(60) {
        let (_, pose, _) = pre.default_trajectory.sample(k);
        let l = inv
            .solve(&pose, &Motion::default())
            .unwrap()
            .unstretched_lengths_m();
        let s = fwd.solve(&l, None).unwrap();
        assert!((s.pose.position_m - pose.position_m).norm() < 1e-6);
    }
}

#[test]
fn forward_without_equilibrium_is_an_error_not_a_panic() {
    let sys = paper_3_cable().system;
    // Inextensible cables far too short to reach anywhere near the home pose, and absurd ones.
    for l in [vec![10.0, 10.0, 10.0], vec![1e-3, 500.0, 500.0]] {
        let r = solve_forward(&sys, &l, None);
        assert!(r.is_err(), "{l:?}: {r:?}");
    }
    assert!(matches!(
        solve_forward(&sys, &[300.0, 300.0], None),
        Err(SolverError::InvalidInput { .. })
    ));
    assert!(matches!(
        solve_forward(&sys, &[300.0, f64::NAN, 300.0], None),
        Err(SolverError::InvalidInput { .. })
    ));
}

#[test]
fn mirror_symmetry_of_the_paper_example() {
    // θ = 0: the mass on the x axis; cables 2 and 3 are mirror images in y.
    let sys = paper_3_cable().system;
    let s = solve_inverse(
        &sys,
        &Pose::at(Vector3::new(30.0, 0.0, 0.0)),
        &Motion::default(),
    )
    .unwrap();
    let (b, c) = (&s.cables[1], &s.cables[2]);
    assert!((b.cable.unstretched_length_m - c.cable.unstretched_length_m).abs() < 1e-9);
    assert!((b.cable.horizontal_tension_n - c.cable.horizontal_tension_n).abs() < 1e-8);
    assert!((b.azimuth_deg() + c.azimuth_deg()).abs() < 1e-9);
}

#[test]
fn circle_winch_speeds_match_the_derivative_of_the_lengths() {
    let pre = paper_3_cable();
    let run = TrajectoryRun::new(pre.system.clone(), pre.default_trajectory.clone()).unwrap();
    let samples: Vec<_> = run.collect();
    assert_eq!(samples.len(), 241);
    let mut inv = InverseSolver::new(pre.system.clone()).unwrap();
    for s in samples.iter().step_by(17) {
        let rates = s.length_rates_m_s.as_ref().unwrap();
        // Reference: central difference with a 1 ms step.
        let h = 1e-3;
        let (p1, m1) = pre.default_trajectory.at(s.t_s + h);
        let (p0, m0) = pre.default_trajectory.at(s.t_s - h);
        let l1 = inv.solve(&p1, &m1).unwrap().unstretched_lengths_m();
        let l0 = inv.solve(&p0, &m0).unwrap().unstretched_lengths_m();
        for i in 0..3 {
            let want = (l1[i] - l0[i]) / (2.0 * h);
            // 0.1 s samples: second-order differences, also at the ends.
            let tol = 2e-3;
            assert!(
                (rates[i] - want).abs() < tol * want.abs().max(0.1),
                "t {}: {} vs {want}",
                s.t_s,
                rates[i]
            );
        }
    }
}

#[test]
fn waypoints_rest_at_waypoints_and_move_smoothly() {
    let a = Pose::at(Vector3::new(0.0, 0.0, -161.67));
    let b = Pose {
        position_m: Vector3::new(10.0, -5.0, -160.0),
        orientation: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1),
    };
    let t = Trajectory::Waypoints {
        points: vec![
            TimedPose {
                t_s: 0.0,
                pose: a.clone(),
            },
            TimedPose {
                t_s: 100.0,
                pose: b.clone(),
            },
        ],
        step_s: 1.0,
    };
    t.validate().unwrap();
    assert_eq!(t.len(), 101);
    let (p0, m0) = t.at(0.0);
    let (p1, m1) = t.at(100.0);
    assert_eq!(p0.position_m, a.position_m);
    assert!((p1.position_m - b.position_m).norm() < 1e-12);
    assert!(m0.velocity_m_s.norm() < 1e-12 && m1.velocity_m_s.norm() < 1e-12);
    // Velocity is the derivative of position; angular velocity that of orientation.
    let (pa, _) = t.at(40.0 - 1e-4);
    let (pb, _) = t.at(40.0 + 1e-4);
    let (_, m) = t.at(40.0);
    let v_fd = (pb.position_m - pa.position_m) / 2e-4;
    assert!((v_fd - m.velocity_m_s).norm() < 1e-6 * m.velocity_m_s.norm());
    let w_fd = (pb.orientation * pa.orientation.inverse()).scaled_axis() / 2e-4;
    assert!((w_fd - m.angular_velocity_rad_s).norm() < 1e-6 * m.angular_velocity_rad_s.norm());
    // Solvable all along for the fast-like cabin.
    let run = TrajectoryRun::new(fast_like().system, t).unwrap();
    assert!(run.map(|s| s.result).all(|r| r.is_ok()));
}
