//! The tangent stiffness, stability and modes: against NREL MoorPy's analytic body stiffness
//! (`tests/data/stiffness_moorpy.json`, made by `tools/stiffness_moorpy.py`), against central
//! differences of the restoring wrench computed cable by cable, and physical identities.

use feedtrack_solver::ViolationKind;
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::cable::{CableParams, solve_from_length};
use feedtrack_solver::mechanics::stiffness::{
    body_stiffness, deflection, lowest_frequency_hz, mass_matrix, modes, stability,
};
use feedtrack_solver::{Body, CableSpec, ForwardSolver, Pose, Solution, System, solve_inverse};
use nalgebra::{DMatrix, Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde_json::Value;

fn arr3(v: &Value) -> Vector3<f64> {
    Vector3::new(
        v[0].as_f64().unwrap(),
        v[1].as_f64().unwrap(),
        v[2].as_f64().unwrap(),
    )
}

fn moorpy_cases() -> Vec<Value> {
    let v: Value =
        serde_json::from_str(include_str!("data/stiffness_moorpy.json")).expect("reference data");
    v["cases"].as_array().unwrap().clone()
}

fn system_of(c: &Value) -> System {
    let params = CableParams {
        weight_n_per_m: c["weight_n_per_m"].as_f64().unwrap(),
        ea_n: c["ea_n"].as_f64(),
    };
    let mass = c["mass_kg"].as_f64().unwrap();
    System {
        name: "moorpy".into(),
        description: String::new(),
        gravity_m_s2: c["gravity_m_s2"].as_f64().unwrap(),
        body: Body {
            mass_kg: mass,
            inertia_kg_m2: Some(Matrix3::from_diagonal(&Vector3::new(
                mass * 12.0,
                mass * 12.0,
                mass * 21.0,
            ))),
        },
        cables: c["anchors_m"]
            .as_array()
            .unwrap()
            .iter()
            .zip(c["attachments_m"].as_array().unwrap())
            .map(|(a, b)| CableSpec {
                anchor_m: arr3(a),
                attachment_m: arr3(b),
                params,
                tension_limits_n: None,
                backstay_length_m: None,
            })
            .collect(),
        reflector: None,
        site: None,
        home_pose: None,
        assumptions: vec![],
    }
}

fn rel_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).abs().max() / b.abs().max()
}

#[test]
fn forward_pose_and_stiffness_agree_with_moorpy() {
    for c in moorpy_cases() {
        let name = c["name"].as_str().unwrap();
        let sys = system_of(&c);
        let rows = c["rotation_matrix"].as_array().unwrap();
        let rot = Matrix3::from_fn(|i, j| rows[i][j].as_f64().unwrap());
        let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
        let pose = Pose {
            position_m: arr3(&c["position_m"]),
            orientation: q,
        };
        let lengths: Vec<f64> = c["unstretched_lengths_m"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let sol = ForwardSolver::new(sys.clone())
            .unwrap()
            .solve(
                &lengths,
                Some(&Pose::at(pose.position_m + Vector3::new(0.5, -0.3, 1.0))),
            )
            .unwrap();
        let dp = (sol.pose.position_m - pose.position_m).norm();
        let dq = sol.pose.orientation.angle_to(&pose.orientation);
        assert!(
            dp < 1e-6 && dq < 1e-8,
            "{name}: pose off MoorPy's by {dp} m, {dq} rad"
        );
        let k = body_stiffness(&sys, &sol);
        let rows = c["stiffness"].as_array().unwrap();
        let kmp = DMatrix::from_fn(6, 6, |i, j| rows[i][j].as_f64().unwrap());
        // MoorPy's is not symmetrised; at its equilibrium the asymmetry is its residual.
        let kmp = (&kmp + kmp.transpose()) * 0.5;
        let d = rel_diff(&k, &kmp);
        assert!(
            d < 1e-6,
            "{name}: stiffness off MoorPy's by {d:e} (relative)\n{k}\n{kmp}"
        );
        // Each block on its own scale too (rotations are ~100× stiffer in these units).
        for (r, cc) in [(0, 0), (0, 3), (3, 3)] {
            let a = k.view((r, cc), (3, 3)).into_owned();
            let b = kmp.view((r, cc), (3, 3)).into_owned();
            let d = (&a - &b).abs().max() / b.abs().max();
            assert!(d < 1e-6, "{name}: block ({r},{cc}) off by {d:e}");
        }
        assert!(sol.stable() && stability(&sys, &sol).stable, "{name}");
    }
}

/// The restoring wrench with the winches locked, each cable solved on its own from its length.
/// A cable with a backstay of length `L_b` takes in `(L_b/EA)·ΔT_anchor` more length from it
/// (fixed-point iteration on the span's length).
fn wrench(sys: &System, pose: &Pose, reference: &Solution) -> [f64; 6] {
    let mut f = Vector3::new(0.0, 0.0, -sys.body.mass_kg * sys.gravity_m_s2);
    let mut m = Vector3::zeros();
    for (k, c) in sys.cables.iter().enumerate() {
        let r = pose.orientation * c.attachment_m;
        let p = pose.position_m + r;
        let d = c.anchor_m - p;
        let span = d.xy().norm();
        let u = Vector3::new(d.x / span, d.y / span, 0.0);
        let g = &reference.cables[k].cable;
        let cb = match (c.backstay_length_m, c.params.ea_n) {
            (Some(lb), Some(ea)) => lb / ea,
            _ => 0.0,
        };
        let mut l0 = g.unstretched_length_m;
        let mut s = None;
        for _ in 0..60 {
            let sol = solve_from_length(
                span,
                d.z,
                &c.params,
                l0,
                Some((g.horizontal_tension_n, g.vertical_force_body_n)),
            )
            .unwrap();
            l0 = g.unstretched_length_m + cb * (sol.tension_anchor_n() - g.tension_anchor_n());
            s = Some(sol);
        }
        let s = s.unwrap();
        let fc = u * s.horizontal_tension_n + Vector3::z() * s.vertical_force_body_n;
        f += fc;
        m += r.cross(&fc);
    }
    [f.x, f.y, f.z, m.x, m.y, m.z]
}

#[test]
fn stiffness_matches_central_differences_of_the_restoring_wrench() {
    let with_backstays = fast_like().system;
    assert!(
        with_backstays
            .cables
            .iter()
            .all(|c| c.backstay_length_m.is_some())
    );
    let mut without = with_backstays.clone();
    for c in &mut without.cables {
        c.backstay_length_m = None;
    }
    for sys in [without, with_backstays] {
        for (az, zen) in [(0.0f64, 0.0f64), (30.0, 25.0), (200.0, 40.0)] {
            let pose = sys
                .reflector
                .as_ref()
                .unwrap()
                .focal_pose(az.to_radians(), zen.to_radians());
            let sol = solve_inverse(&sys, &pose, &Default::default()).unwrap();
            let k = body_stiffness(&sys, &sol);
            let mut kfd = DMatrix::zeros(6, 6);
            for j in 0..6 {
                let h = if j < 3 { 1e-4 } else { 1e-6 };
                let moved = |s: f64| {
                    let mut p = pose.clone();
                    if j < 3 {
                        p.position_m[j] += s * h;
                    } else {
                        let mut v = Vector3::zeros();
                        v[j - 3] = s * h;
                        p.orientation = UnitQuaternion::from_scaled_axis(v) * p.orientation;
                    }
                    wrench(&sys, &p, &sol)
                };
                let (a, b) = (moved(1.0), moved(-1.0));
                for i in 0..6 {
                    kfd[(i, j)] = -(a[i] - b[i]) / (2.0 * h);
                }
            }
            let d = rel_diff(&k, &kfd);
            assert!(
                d < 1e-6,
                "az {az} zen {zen}: off central differences by {d:e}"
            );
        }
    }
}

#[test]
fn equal_lengths_from_a_yawed_start_can_be_a_saddle_and_it_is_flagged() {
    let sys = fast_like().system;
    let home = sys.home_pose.clone().unwrap();
    let lengths = solve_inverse(&sys, &home, &Default::default())
        .unwrap()
        .unstretched_lengths_m();
    let mut fwd = ForwardSolver::new(sys.clone()).unwrap();
    let mut unstable = 0;
    for yaw in [60.0f64, 90.0, 120.0, 150.0, 180.0] {
        let start = Pose {
            position_m: home.position_m,
            orientation: UnitQuaternion::from_scaled_axis(Vector3::z() * yaw.to_radians()),
        };
        let Ok(s) = fwd.solve(&lengths, Some(&start)) else {
            continue;
        };
        let yaw_found = s.pose.orientation.angle();
        // The Cholesky verdict and the eigenvalues agree.
        assert_eq!(s.stable(), s.stability().stable, "yaw {yaw}");
        let is_home = yaw_found < 1e-6;
        assert_eq!(s.stable(), is_home, "yaw {yaw}: found {yaw_found} rad");
        if !s.stable() {
            unstable += 1;
            assert!(s.stability().min_eigenvalue_n_per_m < 0.0);
            assert!(!s.feasible());
            assert!(
                s.verdicts
                    .violations
                    .iter()
                    .any(|v| v.kind == ViolationKind::Unstable)
            );
            // Its modes: the direction that is not restored carries its negative ω² and
            // `unstable`, never a 0 Hz frequency; the others keep theirs.
            let ms = modes(&body_stiffness(&sys, &s), &mass_matrix(&sys, &s)).unwrap();
            let bad: Vec<_> = ms.iter().filter(|m| m.eigenvalue_s2 < 0.0).collect();
            assert!(!bad.is_empty(), "yaw {yaw}: a saddle without a negative ω²");
            for m in &ms {
                assert_eq!(m.unstable, m.eigenvalue_s2 <= 0.0, "yaw {yaw}: {m:?}");
                assert_eq!(m.frequency_hz.is_none(), m.unstable, "yaw {yaw}: {m:?}");
                assert!(m.frequency_hz.is_none_or(|f| f > 0.0), "yaw {yaw}: {m:?}");
            }
            assert_eq!(lowest_frequency_hz(&sys, &s), None, "yaw {yaw}");
        }
    }
    assert!(unstable > 0, "no saddle found from the yawed starts");
}

#[test]
fn modes_solve_the_generalised_eigenproblem_and_deflection_inverts_the_stiffness() {
    let sys = fast_like().system;
    let pose = sys.home_pose.clone().unwrap();
    let sol = solve_inverse(&sys, &pose, &Default::default()).unwrap();
    let k = body_stiffness(&sys, &sol);
    let m = mass_matrix(&sys, &sol);
    let ms = modes(&k, &m).unwrap();
    assert_eq!(ms.len(), 6);
    for w in ms.windows(2) {
        assert!(w[0].eigenvalue_s2 <= w[1].eigenvalue_s2);
    }
    for mode in &ms {
        let phi = nalgebra::DVector::from_column_slice(&mode.shape);
        let r = &k * &phi - (&m * &phi) * mode.eigenvalue_s2;
        assert!(r.norm() < 1e-8 * (&k * &phi).norm().max(1.0));
        let w = 2.0 * std::f64::consts::PI * mode.frequency_hz.expect("stable: a frequency");
        assert!((w * w - mode.eigenvalue_s2).abs() < 1e-9 * mode.eigenvalue_s2);
    }
    // A sideways push: the deflection times the stiffness gives the push back.
    let load = [1000.0, -500.0, 0.0, 0.0, 0.0, 2000.0];
    let d = deflection(&k, &load).unwrap();
    let back = &k * nalgebra::DVector::from_column_slice(&d);
    for i in 0..6 {
        assert!((back[i] - load[i]).abs() < 1e-6 * 2000.0);
    }
    // The mass matrix is symmetric positive definite, and heavier than the body alone.
    assert!((&m - m.transpose()).abs().max() < 1e-9 * m.abs().max());
    assert!(m.clone().cholesky().is_some());
    assert!(m[(0, 0)] > sys.body.mass_kg);
}

#[test]
fn a_cable_s_quasi_static_mass_is_the_derivative_of_its_shape() {
    use feedtrack_solver::mechanics::cable::point_at;
    use feedtrack_solver::mechanics::stiffness::cable_mass;
    // The spans alone (their lengths held): with the backstays the span is fed through the
    // pulley, which `modes_mass.rs` checks against its own reference.
    let mut sys = fast_like().system;
    for c in &mut sys.cables {
        c.backstay_length_m = None;
    }
    let pose = sys
        .reflector
        .as_ref()
        .unwrap()
        .focal_pose(0.7, 30f64.to_radians());
    let sol = solve_inverse(&sys, &pose, &Default::default()).unwrap();
    for k in [0usize, 3] {
        let c = &sol.cables[k];
        let spec = &sys.cables[k];
        let l0 = c.cable.unstretched_length_m;
        // X(s) for the end moved to p: each cable point from a fresh solve of the cable.
        let shape = |p: Vector3<f64>, s: f64| {
            let d = spec.anchor_m - p;
            let span = d.xy().norm();
            let u = Vector3::new(d.x / span, d.y / span, 0.0);
            let cs = solve_from_length(span, d.z, &spec.params, l0, None).unwrap();
            let (x, z) = point_at(
                &spec.params,
                cs.horizontal_tension_n,
                cs.vertical_force_body_n,
                s,
            );
            p + u * x + Vector3::z() * z
        };
        // ∫ ρ Gᵀ G ds by the trapezoid rule on 400 intervals, G by central differences.
        let n = 400;
        let rho = spec.params.weight_n_per_m / sys.gravity_m_s2;
        let mut m = Matrix3::zeros();
        for i in 0..=n {
            let s = l0 * i as f64 / n as f64;
            let mut g = Matrix3::zeros();
            for j in 0..3 {
                let mut e = Vector3::zeros();
                e[j] = 1e-4;
                let col = (shape(c.attachment_world_m + e, s) - shape(c.attachment_world_m - e, s))
                    / 2e-4;
                g.set_column(j, &col);
            }
            let wt = if i == 0 || i == n { 0.5 } else { 1.0 } * l0 / n as f64;
            m += g.transpose() * g * (rho * wt);
        }
        let analytic = cable_mass(&sys, k, &sol);
        let d = (analytic - m).abs().max() / m.abs().max();
        assert!(d < 1e-4, "cable {k}: {d:e}\n{analytic}\n{m}");
    }
    // A taut, light cable moves like a straight string: a third of its mass, in every direction.
    let mut light = sys.clone();
    for c in &mut light.cables {
        c.params.weight_n_per_m = 1e-3;
    }
    let sol = solve_inverse(&light, &pose, &Default::default()).unwrap();
    let c = &sol.cables[2].cable;
    let third = c.params.weight_n_per_m * c.unstretched_length_m / sys.gravity_m_s2 / 3.0;
    let m = cable_mass(&light, 2, &sol);
    assert!(
        (m - Matrix3::identity() * third).abs().max() < 1e-3 * third,
        "{m}"
    );
}

#[test]
fn equal_lengths_have_several_equilibria_and_the_stable_one_comes_first() {
    let sys = fast_like().system;
    let home = sys.home_pose.clone().unwrap();
    let lengths = solve_inverse(&sys, &home, &Default::default())
        .unwrap()
        .unstretched_lengths_m();
    let all = feedtrack_solver::solve_forward_all(&sys, &lengths).unwrap();
    assert!(all.len() >= 2, "found {}", all.len());
    assert!(all[0].stable());
    assert!((all[0].pose.position_m - home.position_m).norm() < 1e-6);
    assert!(all[1..].iter().all(|s| !s.stable()));
    for s in &all {
        // Every one is an equilibrium with these lengths.
        assert!(s.residual_n < 1e-6 * sys.body.mass_kg * sys.gravity_m_s2);
        for (a, b) in s.unstretched_lengths_m().iter().zip(&lengths) {
            assert_eq!(a, b);
        }
    }
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            let d = (a.pose.position_m - b.pose.position_m).norm()
                + a.pose.orientation.angle_to(&b.pose.orientation);
            assert!(d > 1e-6);
        }
    }
}

#[test]
fn the_fast_like_cabin_vibrates_like_fast() {
    // Measured on FAST: lowest mode 0.12–0.2 Hz (Universe 10(12):450, 2024).
    let sys = fast_like().system;
    let refl = sys.reflector.clone().unwrap();
    for az in [0.0f64, 45.0, 90.0, 180.0, 270.0] {
        for zen in [0.0f64, 20.0, 40.0] {
            let pose = refl.focal_pose(az.to_radians(), zen.to_radians());
            let sol = solve_inverse(&sys, &pose, &Default::default()).unwrap();
            let f = feedtrack_solver::mechanics::stiffness::lowest_frequency_hz(&sys, &sol)
                .expect("a stable equilibrium has a lowest frequency");
            assert!((0.12..=0.2).contains(&f), "az {az} zen {zen}: {f} Hz");
            assert!(
                sol.feasible(),
                "az {az} zen {zen}: {:?}",
                sol.verdicts.violations
            );
        }
    }
}

/// Mode shapes are M-orthogonal (φᵢᵀ M φⱼ = 0 for i ≠ j, also within the nearly equal x/y
/// pairs of a symmetric layout), unit length, and solve K φ = ω² M φ; the fixed-size paths give
/// what the general one does, for a rigid body and for a point mass.
#[test]
fn mode_shapes_are_mass_orthogonal_and_the_fast_paths_agree() {
    use feedtrack_solver::fixtures::presets::paper_3_cable;
    use feedtrack_solver::mechanics::stiffness::{mass6, mode_set, stiffness_mass6, stiffness6};
    let sys = fast_like().system;
    let reflector = sys.reflector.clone().unwrap();
    for pose in [
        sys.home_pose.clone().unwrap(),
        reflector.focal_pose(1.1, 25f64.to_radians()),
    ] {
        let sol = solve_inverse(&sys, &pose, &Default::default()).unwrap();
        let (k6, m6) = stiffness_mass6(&sys, &sol);
        assert_eq!(k6, stiffness6(&sys, &sol));
        assert_eq!(m6, mass6(&sys, &sol));
        let set = mode_set(&k6, &m6).unwrap();
        let listed = modes(&body_stiffness(&sys, &sol), &mass_matrix(&sys, &sol)).unwrap();
        for (k, mode) in listed.iter().enumerate() {
            assert_eq!(mode.shape, set.shapes[k].to_vec());
            assert_eq!(mode.dominant, set.dominant[k]);
        }
        let m = mass_matrix(&sys, &sol);
        // The eigenvalues against nalgebra's own Cholesky and SymmetricEigen.
        let l = m.clone().cholesky().unwrap().l();
        let li = l.clone().try_inverse().unwrap();
        let a = &li * body_stiffness(&sys, &sol) * li.transpose();
        let mut reference: Vec<f64> = nalgebra::SymmetricEigen::new((&a + a.transpose()) * 0.5)
            .eigenvalues
            .iter()
            .copied()
            .collect();
        reference.sort_by(f64::total_cmp);
        let top = reference.iter().fold(0.0f64, |t, x| t.max(x.abs()));
        for (mode, r) in listed.iter().zip(&reference) {
            assert!(
                (mode.eigenvalue_s2 - r).abs() < 1e-10 * top,
                "ω² {} against nalgebra {r}",
                mode.eigenvalue_s2
            );
        }
        for (i, a) in listed.iter().enumerate() {
            let pa = nalgebra::DVector::from_column_slice(&a.shape);
            assert!((pa.norm() - 1.0).abs() < 1e-12);
            for b in &listed[..i] {
                let pb = nalgebra::DVector::from_column_slice(&b.shape);
                let cross = pa.dot(&(&m * &pb));
                let scale = (pa.dot(&(&m * &pa)) * pb.dot(&(&m * &pb))).sqrt();
                assert!(
                    cross.abs() < 1e-9 * scale,
                    "φ{i}ᵀ M φ = {cross:e} (scale {scale:e})"
                );
            }
        }
    }
    // A point mass: three modes of the 3×3 problem.
    let p = paper_3_cable();
    let (_, pose, _) = p.default_trajectory.sample(0);
    let sol = solve_inverse(&p.system, &pose, &Default::default()).unwrap();
    let k = body_stiffness(&p.system, &sol);
    let m = mass_matrix(&p.system, &sol);
    assert_eq!((k.nrows(), m.nrows()), (3, 3));
    let ms = modes(&k, &m).unwrap();
    assert_eq!(ms.len(), 3);
    for mode in &ms {
        let phi = nalgebra::DVector::from_column_slice(&mode.shape);
        let r = &k * &phi - (&m * &phi) * mode.eigenvalue_s2;
        assert!(r.norm() < 1e-9 * (&k * &phi).norm().max(1.0), "{r}");
        assert!(
            mode.eigenvalue_s2 > 0.0
                && mode.frequency_hz.is_some_and(|f| f > 0.0)
                && !mode.unstable
        );
    }
}
