//! The dynamic model's checks (physics.md, "Cable dynamics"): rest stays rest, energy without
//! damping, the linearised modes against the nonlinear free decay, a slow winch ramp against
//! the forward problem, and the segment-count criterion's convergence.

mod common;

use common::peak_frequency;
use feedtrack_solver::dynamics::build::{DEFAULT_SEGMENTS, Segments, lumped_at};
use feedtrack_solver::dynamics::modes::coupled_modes;
use feedtrack_solver::dynamics::simulate::{
    LoadSeries, SimulationRun, SimulationSpec, WinchSchedule,
};
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{ForwardSolver, Motion, System, solve_inverse};
use nalgebra::Vector3;

fn fast() -> System {
    fast_like().system
}

fn without_backstays(mut s: System) -> System {
    for c in &mut s.cables {
        c.backstay_length_m = None;
    }
    s
}

/// A triangular force pulse on the cabin along `dir` (peak `f` N at 1 s, gone at 2 s).
fn pulse(dir: Vector3<f64>, f: f64) -> LoadSeries {
    LoadSeries {
        t_s: vec![0.0, 1.0, 2.0],
        force_n: vec![Vector3::zeros(), dir * f, Vector3::zeros()],
        moment_n_m: vec![Vector3::zeros(); 3],
    }
}

#[test]
fn a_system_at_rest_stays_at_rest() {
    let sys = fast();
    let mut run = SimulationRun::new(&sys, SimulationSpec::new(600.0, 1.0)).unwrap();
    let start = run.start.clone();
    let mut worst: f64 = 0.0;
    for s in run.by_ref() {
        let s = s.unwrap();
        worst = worst.max((s.pose.position_m - start.position_m).norm());
    }
    assert!(worst <= 1e-4, "drifted {worst:.3e} m from rest over 600 s");
}

#[test]
fn energy_is_conserved_without_damping() {
    let sys = fast();
    let mut spec = SimulationSpec::new(300.0, 1.0);
    spec.damping_ratio = 0.0;
    spec.rho_inf = 1.0;
    spec.loads = Some(pulse(Vector3::x(), 20_000.0));
    let mut run = SimulationRun::new(&sys, spec).unwrap();
    let e_rest = run.model().unwrap().energy();
    let mut after = Vec::new();
    while let Some(s) = run.next() {
        let s = s.unwrap();
        if s.t_s >= 3.0 {
            after.push(run.model().unwrap().energy());
        }
    }
    let e0 = after[0];
    let motion = e0 - e_rest;
    assert!(motion > 100.0, "the pulse put {motion} J in");
    let drift = after.iter().map(|e| (e - e0).abs()).fold(0.0f64, f64::max);
    eprintln!("energy of the motion {motion:.1} J, largest change {drift:.3e} J");
    assert!(
        drift <= 0.01 * motion,
        "energy changed by {drift:.3e} J of {motion:.1} J"
    );
}

/// The cabin's coordinate `dir` (0 x … 2 z) after a pulse along it, from 4 s on.
fn free_decay(sys: &System, dir: usize, duration: f64) -> (Vec<f64>, Vec<f64>) {
    let mut spec = SimulationSpec::new(duration, 0.1);
    let mut axis = Vector3::zeros();
    axis[dir] = 1.0;
    spec.loads = Some(pulse(axis, 20_000.0));
    let run = SimulationRun::new(sys, spec).unwrap();
    let mut t = Vec::new();
    let mut x = Vec::new();
    for s in run {
        let s = s.unwrap();
        if s.t_s >= 4.0 {
            t.push(s.t_s);
            x.push(s.pose.position_m[dir]);
        }
    }
    (t, x)
}

#[test]
fn linearised_modes_match_the_free_decay() {
    let sys = fast();
    let home = sys.home_pose.clone().unwrap();
    let sol = solve_inverse(&sys, &home, &Motion::default()).unwrap();
    let model = lumped_at(&sys, &sol, DEFAULT_SEGMENTS, 0.0).unwrap();
    let (modes, report) = coupled_modes(&model, 12).unwrap();
    assert_eq!(
        report.sturm_count, 12,
        "a mode below the highest was missed"
    );
    // The lowest mode moving the cabin in x (dominant dof 0), and in z.
    for (dir, lo, hi) in [(0usize, 0.12, 0.185), (2, 0.196, 0.199)] {
        let lin = modes
            .iter()
            .filter(|m| m.dominant == dir && m.cable_energy_share < 0.95)
            .map(|m| m.frequency_hz.unwrap())
            .next()
            .unwrap();
        let (t, x) = free_decay(&sys, dir, 404.0);
        let f = peak_frequency(&t, &x, lo, hi);
        eprintln!("dof {dir}: linearised {lin:.5} Hz, free decay {f:.5} Hz");
        assert!(
            (f / lin - 1.0).abs() <= 0.01,
            "dof {dir}: linearised {lin} Hz, free decay {f} Hz"
        );
    }
}

#[test]
fn a_slow_winch_ramp_settles_on_the_forward_equilibrium() {
    for sys in [without_backstays(fast()), fast()] {
        let home = sys.home_pose.clone().unwrap();
        let l0 = solve_inverse(&sys, &home, &Motion::default())
            .unwrap()
            .unstretched_lengths_m();
        // Cable 1 hauled in by 0.5 m over 60 s along a raised cosine (41 knots), then held.
        let mut spec = SimulationSpec::new(300.0, 1.0);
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
        let run = SimulationRun::new(&sys, spec).unwrap();
        let start = run.start.clone();
        let samples: Vec<_> = run.map(|s| s.unwrap()).collect();
        let tail = &samples[samples.len() - 60..];
        let swing = tail
            .iter()
            .map(|s| (s.pose.position_m - tail[0].pose.position_m).norm())
            .fold(0.0f64, f64::max);
        eprintln!("swing over the last minute {swing:.2e} m");
        let last = samples.last().unwrap().clone();
        let lengths: Vec<f64> = last.cables.iter().map(|c| c.unstretched_length_m).collect();
        let mut fwd = ForwardSolver::new(sys.clone()).unwrap();
        let eq0 = fwd.solve(&l0, Some(&home)).unwrap();
        let eq1 = fwd.solve(&lengths, Some(&home)).unwrap();
        let moved_sim = last.pose.position_m - start.position_m;
        let moved_fwd = eq1.pose.position_m - eq0.pose.position_m;
        let abs = (last.pose.position_m - eq1.pose.position_m).norm();
        let rel = (moved_sim - moved_fwd).norm();
        eprintln!(
            "backstays {}: moved {:.4} m, off the forward equilibrium by {abs:.2e} m ({rel:.2e} m in the move)",
            sys.cables[0].backstay_length_m.is_some(),
            moved_fwd.norm()
        );
        assert!(moved_fwd.norm() > 0.05);
        // The samples' commanded equilibrium (the viewer's ghost) is where the cabin settles.
        let ghost = last.commanded.clone().expect("commanded equilibrium");
        let ghost_off = (ghost.position_m - last.pose.position_m).norm();
        assert!(
            ghost_off <= 2e-3,
            "the commanded equilibrium is {ghost_off} m off"
        );
        assert!(abs <= 1e-3, "settled {abs} m from the forward equilibrium");
        assert!(
            rel <= 5e-4,
            "moved {rel} m differently from the forward problem"
        );
    }
}

#[test]
fn the_segment_criterion_converges_the_modes() {
    let sys = fast();
    let refl = sys.reflector.clone().unwrap();
    let pose = refl.focal_pose(180f64.to_radians(), 30f64.to_radians());
    let sol = solve_inverse(&sys, &pose, &Motion::default()).unwrap();
    let base = lumped_at(&sys, &sol, DEFAULT_SEGMENTS, 0.0).unwrap();
    let n: Vec<usize> = base.cables.iter().map(|c| c.seg.len()).collect();
    let fine = Segments::Converged {
        max_frequency_hz: 1.0,
        tolerance: 0.002,
    };
    let finer = lumped_at(&sys, &sol, fine, 0.0).unwrap();
    let (a, _) = coupled_modes(&base, 6).unwrap();
    let (b, _) = coupled_modes(&finer, 6).unwrap();
    for (x, y) in a.iter().zip(&b) {
        let (fx, fy) = (x.frequency_hz.unwrap(), y.frequency_hz.unwrap());
        assert!(
            (fx / fy - 1.0).abs() <= 0.002,
            "segments {n:?}: {fx} Hz, twice as fine: {fy} Hz"
        );
    }
}

#[test]
fn the_lowest_mode_lies_in_fasts_measured_band() {
    // FAST's lowest structural mode: 0.12–0.2 Hz (physics.md, "Facts about FAST"); the zenith,
    // and 40° from it at every 30° of azimuth.
    let sys = fast();
    let refl = sys.reflector.clone().unwrap();
    let mut poses = vec![refl.focal_pose(0.0, 0.0)];
    poses.extend(
        (0..12).map(|k| refl.focal_pose((30.0 * k as f64).to_radians(), 40f64.to_radians())),
    );
    for pose in poses {
        let sol = solve_inverse(&sys, &pose, &Motion::default()).unwrap();
        let model = lumped_at(&sys, &sol, DEFAULT_SEGMENTS, 0.0).unwrap();
        let (modes, report) = coupled_modes(&model, 3).unwrap();
        assert_eq!(report.sturm_count, 3);
        let f = modes[0].frequency_hz.unwrap();
        assert!(
            (0.12..=0.2).contains(&f),
            "lowest mode {f} Hz at {:?}",
            pose.position_m
        );
    }
}

#[test]
fn tiny_steps_leave_no_slivers_and_short_pulses_are_felt() {
    // A step bound that does not divide the output step (rounding once left 2e-12 s slivers
    // whose β h² turned noise into 1e10 m/s² and stopped the run).
    let sys = fast();
    let home = sys.home_pose.clone().unwrap();
    let l0 = solve_inverse(&sys, &home, &Motion::default())
        .unwrap()
        .unstretched_lengths_m();
    let mut l1 = l0.clone();
    l1[0] -= 0.5;
    let mut spec = SimulationSpec::new(10.0, 1.0);
    spec.winches = Some(WinchSchedule {
        t_s: vec![5.0, 25.0],
        lengths_m: vec![l0, l1],
    });
    spec.segments = Segments::Fixed(4);
    spec.max_step_s = 1e-4;
    let mut run = SimulationRun::new(&sys, spec).unwrap();
    for s in run.by_ref() {
        s.unwrap();
    }
    assert!(
        run.stats().min_step_s > 1e-6,
        "a sliver step of {} s",
        run.stats().min_step_s
    );
    // A 4 ms, 200 kN push: the steps end at its knots, so it moves the cabin (≈ 3 mm).
    let mut spec = SimulationSpec::new(3.0, 1.0);
    spec.loads = Some(LoadSeries {
        t_s: vec![1.0, 1.002, 1.004],
        force_n: vec![Vector3::zeros(), Vector3::x() * 200_000.0, Vector3::zeros()],
        moment_n_m: vec![Vector3::zeros(); 3],
    });
    let run = SimulationRun::new(&sys, spec).unwrap();
    let start = run.start.clone();
    let moved = run
        .map(|s| (s.unwrap().pose.position_m - start.position_m).norm())
        .fold(0.0f64, f64::max);
    assert!(moved > 1e-3, "the pulse moved the cabin by {moved} m");
}

#[test]
fn the_step_cap_stops_a_run_with_an_error() {
    let sys = fast();
    let mut spec = SimulationSpec::new(10.0, 1.0);
    spec.loads = Some(pulse(Vector3::x(), 20_000.0));
    spec.max_steps = 50;
    let run = SimulationRun::new(&sys, spec).unwrap();
    let last = run.last().unwrap();
    let err = last.unwrap_err().to_string();
    assert!(err.contains("more than 50 steps"), "{err}");
}
