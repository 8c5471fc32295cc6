//! The quasi-static model in motion (physics.md, "The quasi-static model in motion"): rest stays
//! rest, its free decay at the frequencies of the quasi-static modes (`POST /modes` with
//! `cable_model: "quasi_static"`: the same stiffness and Rayleigh mass), a slow winch ramp onto
//! the forward problem's equilibrium, and a point mass on inextensible cables.

mod common;

use common::peak_frequency;
use feedtrack_solver::dynamics::simulate::{
    LoadSeries, PlantModel, SimulationRun, SimulationSpec, WinchSchedule,
};
use feedtrack_solver::fixtures::presets::{fast_like, paper_3_cable};
use feedtrack_solver::mechanics::stiffness::{body_stiffness, mass_matrix, modes};
use feedtrack_solver::{ForwardSolver, Motion, System, solve_inverse};
use nalgebra::Vector3;

fn quasi(duration: f64, step: f64) -> SimulationSpec {
    let mut spec = SimulationSpec::new(duration, step);
    spec.model = PlantModel::QuasiStatic;
    spec.damping_ratio = 0.0;
    spec
}

fn without_backstays(mut s: System) -> System {
    for c in &mut s.cables {
        c.backstay_length_m = None;
    }
    s
}

#[test]
fn a_quasi_static_system_at_rest_stays_at_rest() {
    let sys = fast_like().system;
    let mut run = SimulationRun::new(&sys, quasi(600.0, 1.0)).unwrap();
    assert!(run.model().is_none() && run.quasi_static().is_some());
    assert_eq!(run.dof(), 6);
    let start = run.start.clone();
    let mut worst: f64 = 0.0;
    for s in run.by_ref() {
        let s = s.unwrap();
        worst = worst.max((s.pose.position_m - start.position_m).norm());
    }
    assert!(worst <= 1e-4, "drifted {worst:.3e} m from rest over 600 s");
}

#[test]
fn the_quasi_static_free_decay_is_at_the_quasi_static_modes() {
    for sys in [without_backstays(fast_like().system), fast_like().system] {
        let home = sys.home_pose.clone().unwrap();
        let sol = solve_inverse(&sys, &home, &Motion::default()).unwrap();
        let lin = modes(&body_stiffness(&sys, &sol), &mass_matrix(&sys, &sol)).unwrap();
        for dir in [0usize, 2] {
            let f_lin = lin
                .iter()
                .find(|m| m.dominant == dir)
                .and_then(|m| m.frequency_hz)
                .unwrap();
            let mut spec = quasi(404.0, 0.1);
            let mut axis = Vector3::zeros();
            axis[dir] = 1.0;
            spec.loads = Some(LoadSeries {
                t_s: vec![0.0, 1.0, 2.0],
                force_n: vec![Vector3::zeros(), axis * 20_000.0, Vector3::zeros()],
                moment_n_m: vec![Vector3::zeros(); 3],
            });
            let (mut t, mut x) = (Vec::new(), Vec::new());
            for s in SimulationRun::new(&sys, spec).unwrap() {
                let s = s.unwrap();
                if s.t_s >= 4.0 {
                    t.push(s.t_s);
                    x.push(s.pose.position_m[dir]);
                }
            }
            let f = peak_frequency(&t, &x, 0.7 * f_lin, 1.3 * f_lin);
            eprintln!(
                "backstays {}, dof {dir}: quasi-static mode {f_lin:.5} Hz, free decay {f:.5} Hz",
                sys.cables[0].backstay_length_m.is_some()
            );
            assert!(
                (f / f_lin - 1.0).abs() <= 0.01,
                "dof {dir}: mode {f_lin} Hz, free decay {f} Hz"
            );
        }
    }
}

#[test]
fn a_slow_winch_ramp_brings_the_quasi_static_cabin_to_the_forward_equilibrium() {
    for sys in [without_backstays(fast_like().system), fast_like().system] {
        let home = sys.home_pose.clone().unwrap();
        let l0 = solve_inverse(&sys, &home, &Motion::default())
            .unwrap()
            .unstretched_lengths_m();
        // Cable 1 hauled in by 0.5 m over 60 s along a raised cosine (41 knots), then held.
        let mut spec = quasi(200.0, 0.5);
        let knots = 41;
        let t_s: Vec<f64> = (0..knots).map(|k| 5.0 + 60.0 * k as f64 / 40.0).collect();
        let lengths_m = (0..knots)
            .map(|k| {
                let mut l = l0.clone();
                l[0] -= 0.25 * (1.0 - (std::f64::consts::PI * k as f64 / 40.0).cos());
                l
            })
            .collect();
        spec.winches = Some(WinchSchedule { t_s, lengths_m });
        spec.commanded = true;
        let samples: Vec<_> = SimulationRun::new(&sys, spec)
            .unwrap()
            .map(|s| s.unwrap())
            .collect();
        let last = samples.last().unwrap().clone();
        let lengths: Vec<f64> = last.cables.iter().map(|c| c.unstretched_length_m).collect();
        let eq1 = ForwardSolver::new(sys.clone())
            .unwrap()
            .solve(&lengths, Some(&home))
            .unwrap();
        // Undamped: the cabin swings about the equilibrium; its mean over the last 60 s.
        let tail = &samples[samples.len() - 121..];
        let mean = tail.iter().map(|s| s.pose.position_m).sum::<Vector3<f64>>() / tail.len() as f64;
        let off = (mean - eq1.pose.position_m).norm();
        let swing = tail
            .iter()
            .map(|s| (s.pose.position_m - mean).norm())
            .fold(0.0f64, f64::max);
        let moved = (eq1.pose.position_m - home.position_m).norm();
        eprintln!(
            "backstays {}: moved {moved:.4} m, mean {off:.2e} m off the forward equilibrium, \
             swing {swing:.2e} m",
            sys.cables[0].backstay_length_m.is_some()
        );
        assert!(moved > 0.05);
        assert!(off <= 1e-3, "settled {off} m from the forward equilibrium");
        // The samples' commanded equilibrium (the viewer's ghost) is where the cabin swings about.
        let ghost = last.commanded.clone().expect("commanded equilibrium");
        let ghost_off = (ghost.position_m - mean).norm();
        assert!(
            ghost_off <= 1e-3,
            "the commanded equilibrium is {ghost_off} m off"
        );
    }
}

#[test]
fn a_point_mass_on_inextensible_cables_runs_quasi_statically() {
    // The paper's example: three inextensible cables and a point mass (no lumped model).
    let sys = paper_3_cable().system;
    let mut spec = quasi(30.0, 0.5);
    spec.loads = Some(LoadSeries {
        t_s: vec![0.0, 1.0, 2.0],
        force_n: vec![
            Vector3::zeros(),
            Vector3::new(0.02, 0.0, 0.0) * sys.body.mass_kg * sys.gravity_m_s2,
            Vector3::zeros(),
        ],
        moment_n_m: vec![Vector3::zeros(); 3],
    });
    let run = SimulationRun::new(&sys, spec).unwrap();
    assert_eq!(run.dof(), 3);
    let start = run.start.clone();
    let samples: Vec<_> = run.map(|s| s.unwrap()).collect();
    let moved = samples
        .iter()
        .map(|s| (s.pose.position_m - start.position_m).norm())
        .fold(0.0f64, f64::max);
    assert!(moved > 1e-4, "the pulse moved the mass {moved} m");
    for s in &samples {
        assert_eq!(s.angular_velocity_rad_s, Vector3::zeros());
        assert!(s.cables.iter().all(|c| c.tension_body_n > 0.0));
    }
}
