//! The coupled modes by dynamic stiffness (physics.md, "Modes by dynamic stiffness") against
//! the lumped model's subspace iteration, against a dense eigensolver on the same discretised
//! model (the condensation and the Wittrick–Williams count), and in the ω → 0 limit against
//! the catenary's static stiffness and quasi-static mass.

use feedtrack_solver::dynamics::build::{DEFAULT_SEGMENTS, Segments, lumped_at};
use feedtrack_solver::dynamics::dynstiff::{DynamicStiffness, modes_by_dynamic_stiffness};
use feedtrack_solver::dynamics::modes::coupled_modes;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::stiffness::{mass6, stiffness6};
use feedtrack_solver::{Motion, Pose, Solution, System, solve_inverse};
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

/// The zenith, 60 m east of it, 40° toward the south.
fn poses(sys: &System) -> Vec<(&'static str, Pose)> {
    let refl = sys.reflector.clone().unwrap();
    let zenith = refl.focal_pose(0.0, 0.0);
    let mut east = zenith.clone();
    east.position_m += Vector3::new(60.0, 0.0, 0.0);
    vec![
        ("zenith", zenith),
        ("60 m east", east),
        (
            "40° south",
            refl.focal_pose(180f64.to_radians(), 40f64.to_radians()),
        ),
    ]
}

fn solved(sys: &System, pose: &Pose) -> Solution {
    solve_inverse(sys, pose, &Motion::default()).unwrap()
}

#[test]
fn dynamic_stiffness_agrees_with_the_lumped_model() {
    // Within the lumped model's own discretisation error (about 0.2 % at 0.5 Hz), with and
    // without backstays; no mode skipped by either.
    let mut worst = 0.0f64;
    for sys in [fast(), without_backstays(fast())] {
        for (name, pose) in poses(&sys) {
            let sol = solved(&sys, &pose);
            let (a, ra, el) = modes_by_dynamic_stiffness(&sys, &sol, 12, DEFAULT_SEGMENTS).unwrap();
            let model = lumped_at(&sys, &sol, DEFAULT_SEGMENTS, 0.0).unwrap();
            let (b, rb) = coupled_modes(&model, 12).unwrap();
            assert_eq!(
                ra.sturm_count, 12,
                "{name}: dynamic stiffness skipped a mode"
            );
            assert_eq!(
                rb.sturm_count, 12,
                "{name}: the lumped model skipped a mode"
            );
            assert_eq!(a.len(), 12);
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                let (fx, fy) = (x.frequency_hz.unwrap(), y.frequency_hz.unwrap());
                let rel = fx / fy - 1.0;
                worst = worst.max(rel.abs());
                assert!(
                    rel.abs() <= 0.002,
                    "{name} (elements {el:?}), mode {i}: {fx} Hz against the lumped {fy} Hz"
                );
                // The share of a mode with a neighbour closer than the agreement (the two
                // may come in either order) is not compared.
                let isolated = b
                    .iter()
                    .enumerate()
                    .all(|(j, z)| j == i || (z.frequency_hz.unwrap() / fy - 1.0).abs() > 0.003);
                assert!(
                    !isolated || (x.cable_energy_share - y.cable_energy_share).abs() <= 0.01,
                    "{name}, mode {i}: cable energy share {} against {}",
                    x.cable_energy_share,
                    y.cable_energy_share
                );
            }
        }
    }
    eprintln!("largest relative difference {worst:.2e}");
}

#[test]
fn the_condensation_and_the_count_match_a_dense_eigensolver() {
    // The same discretised model assembled whole: its eigenvalues by a dense solver, and its
    // count below a λ by the number of them below it.
    let sys = fast();
    for (name, pose) in poses(&sys) {
        let sol = solved(&sys, &pose);
        let ds = DynamicStiffness::new(&sys, &sol, DEFAULT_SEGMENTS).unwrap();
        let (k, m) = ds.assemble();
        let l = m.clone().cholesky().unwrap();
        let li = l.l().try_inverse().unwrap();
        let a = &li * &k * li.transpose();
        let a = 0.5 * (&a + a.transpose());
        let mut dense: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
        dense.sort_by(f64::total_cmp);
        let (modes, report) = ds.modes(12).unwrap();
        assert_eq!(report.sturm_count, 12, "{name}");
        assert_eq!(report.dof, k.nrows());
        for (i, md) in modes.iter().enumerate() {
            let rel = md.eigenvalue_s2 / dense[i] - 1.0;
            assert!(
                rel.abs() <= 1e-8,
                "{name}, mode {i}: λ = {} against the dense {} (all: {:?} against {:?})",
                md.eigenvalue_s2,
                dense[i],
                modes.iter().map(|m| m.eigenvalue_s2).collect::<Vec<_>>(),
                &dense[..14]
            );
        }
        for w in dense.windows(2).take(30) {
            if w[1] - w[0] > 1e-6 * w[1] {
                let mid = 0.5 * (w[0] + w[1]);
                let below = dense.iter().filter(|x| **x < mid).count();
                assert_eq!(
                    ds.evaluate(mid).unwrap().count(),
                    below,
                    "{name}: the count at λ = {mid}"
                );
            }
        }
    }
}

#[test]
fn at_zero_frequency_it_is_the_static_problem() {
    // D(0) is the static stiffness of the catenary model and −D′(0) its quasi-static mass,
    // both up to the chain's discretisation (the lumped model's backstay has no mass, the
    // quasi-static estimate's does: compared without backstays).
    let sys = without_backstays(fast());
    for (name, pose) in poses(&sys) {
        let sol = solved(&sys, &pose);
        let ds = DynamicStiffness::new(&sys, &sol, DEFAULT_SEGMENTS).unwrap();
        let e = ds.evaluate(0.0).unwrap();
        let k = stiffness6(&sys, &sol);
        let m = mass6(&sys, &sol);
        let dk = (e.d - k).norm() / k.norm();
        let dm = (-e.dd - m).norm() / m.norm();
        eprintln!("{name}: stiffness {dk:.2e}, mass {dm:.2e}");
        assert!(
            dk <= 0.01,
            "{name}: D(0) off the static stiffness by {dk:.2e}"
        );
        assert!(
            dm <= 0.01,
            "{name}: −D′(0) off the quasi-static mass by {dm:.2e}"
        );
    }
}

#[test]
fn the_chain_converges_at_second_order() {
    // Doubling the elements cuts the difference to the lumped model's Richardson limit
    // (38 and 76 segments) by about four.
    let sys = fast();
    let (_, pose) = poses(&sys).remove(0);
    let sol = solved(&sys, &pose);
    let f = |n: usize| {
        let (m, _, _) = modes_by_dynamic_stiffness(&sys, &sol, 3, Segments::Fixed(n)).unwrap();
        m[0].frequency_hz.unwrap()
    };
    let lumped = |n: usize| {
        let model = lumped_at(&sys, &sol, Segments::Fixed(n), 0.0).unwrap();
        coupled_modes(&model, 3).unwrap().0[0].frequency_hz.unwrap()
    };
    let (l1, l2) = (lumped(38), lumped(76));
    let limit = l2 + (l2 - l1) / 3.0;
    let (e1, e2) = (f(9) - limit, f(18) - limit);
    eprintln!("limit {limit:.6} Hz; 9 elements {e1:+.2e}, 18 elements {e2:+.2e}");
    assert!(e1.abs() / limit <= 0.002, "9 elements off by {e1:e} Hz");
    assert!(
        (3.0..=5.0).contains(&(e1 / e2)),
        "doubling the elements cut the error by {}",
        e1 / e2
    );
}

#[test]
fn every_mode_is_found_over_the_cap() {
    // The iteration (steps, fits, poles, the probe's count) against the dense eigensolver of
    // the same discretised model at poses all over the focal cap, with and without backstays:
    // the 12 lowest eigenvalues to 1e-8 and the count just above the highest.
    for sys in [fast(), without_backstays(fast())] {
        let refl = sys.reflector.clone().unwrap();
        for zenith_deg in [10.0f64, 25.0, 40.0] {
            for k in 0..12 {
                let azimuth = (30.0 * k as f64 + 7.5).to_radians();
                let pose = refl.focal_pose(azimuth, zenith_deg.to_radians());
                let sol = solved(&sys, &pose);
                let ds = DynamicStiffness::new(&sys, &sol, DEFAULT_SEGMENTS).unwrap();
                let (kk, m) = ds.assemble();
                let l = m.clone().cholesky().unwrap();
                let li = l.l().try_inverse().unwrap();
                let a = &li * &kk * li.transpose();
                let a = 0.5 * (&a + a.transpose());
                let mut dense: Vec<f64> = a.symmetric_eigen().eigenvalues.iter().copied().collect();
                dense.sort_by(f64::total_cmp);
                let (modes, report) = ds.modes(12).unwrap();
                let name = format!("{zenith_deg}° at azimuth {k}");
                assert_eq!(modes.len(), 12, "{name}");
                for (i, md) in modes.iter().enumerate() {
                    let rel = md.eigenvalue_s2 / dense[i] - 1.0;
                    assert!(
                        rel.abs() <= 1e-8,
                        "{name}, mode {i}: λ = {} against the dense {}",
                        md.eigenvalue_s2,
                        dense[i]
                    );
                }
                let top = modes[11].eigenvalue_s2;
                let above = dense.iter().filter(|x| **x <= top * (1.0 + 1e-9)).count();
                assert_eq!(report.sturm_count, above, "{name}");
            }
        }
    }
}
