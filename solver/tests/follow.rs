//! The live demo's plant ([`Follower`]): at rest under a held command, and following a tracking
//! arc's commanded lengths, fed as a live stream feeds them, to its poses.

use feedtrack_solver::dynamics::follow::Follower;
use feedtrack_solver::dynamics::servo::Servo;
use feedtrack_solver::dynamics::simulate::PlantModel;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{InverseSolver, Motion, solve_inverse};

#[test]
fn a_held_command_keeps_the_plant_at_rest() {
    let sys = fast_like().system;
    let home = sys.home_pose.clone().unwrap();
    let l = solve_inverse(&sys, &home, &Motion::default())
        .unwrap()
        .unstretched_lengths_m();
    for model in [PlantModel::Dynamic, PlantModel::QuasiStatic] {
        let mut f = Follower::new(&sys, &l, model, Servo::default(), None).unwrap();
        let p0 = f.snapshot().pose.position_m;
        for k in 1..=600 {
            f.follow(k as f64 * 0.1, &l).unwrap();
        }
        let s = f.snapshot();
        let moved = (s.pose.position_m - p0).norm();
        assert!(moved <= 1e-4, "{model:?}: moved {moved} m");
        let enc = f.encoders();
        assert!(
            enc.iter().zip(&l).all(|(a, b)| (a - b).abs() <= 1e-4),
            "{enc:?}"
        );
    }
}

#[test]
fn the_plant_follows_an_arc_s_commands_to_its_poses() {
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    // 1° of zenith in 60 s toward azimuth 90°, commanded at 10 Hz.
    let pose = |t: f64| refl.focal_pose(90f64.to_radians(), (5.0 + t / 60.0).to_radians());
    let mut inv = InverseSolver::new(sys.clone()).unwrap();
    let lengths = |inv: &mut InverseSolver, t: f64| {
        inv.solve(&pose(t), &Motion::default())
            .unwrap()
            .unstretched_lengths_m()
    };
    for model in [PlantModel::Dynamic, PlantModel::QuasiStatic] {
        let l0 = lengths(&mut inv, 0.0);
        let mut f = Follower::new(&sys, &l0, model, Servo::default(), None).unwrap();
        let mut worst: f64 = 0.0;
        let mut worst_tilt: f64 = 0.0;
        for k in 1..=600 {
            let t = k as f64 * 0.1;
            let l = lengths(&mut inv, t);
            f.follow(t, &l).unwrap();
            if t >= 20.0 {
                let s = f.snapshot();
                let want = pose(t);
                worst = worst.max((s.pose.position_m - want.position_m).norm());
                worst_tilt = worst_tilt.max(s.pose.orientation.angle_to(&want.orientation));
            }
        }
        eprintln!(
            "{model:?}: within {worst:.4} m, {:.4}°",
            worst_tilt.to_degrees()
        );
        // The undamped quasi-static plant rings longer after its start from rest.
        let (pos, tilt) = match model {
            PlantModel::Dynamic => (0.025, 0.2),
            PlantModel::QuasiStatic => (0.08, 0.4),
        };
        assert!(
            worst <= pos,
            "{model:?}: {worst} m from the commanded poses"
        );
        assert!(
            worst_tilt.to_degrees() <= tilt,
            "{model:?}: tilt {worst_tilt}"
        );
    }
}
