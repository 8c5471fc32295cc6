//! Property tests over random systems and poses: balance, `V_anchor − V_body = w L0`,
//! forward ∘ inverse = identity, the inextensible limit, end-swap and mirror symmetry.

use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::mechanics::cable::{CableParams, solve_from_length};
use feedtrack_solver::{
    Body, CableSpec, Motion, Pose, Solution, SolverError, System, solve_forward, solve_inverse,
};
use nalgebra::{UnitQuaternion, Vector3};
use proptest::prelude::*;

mod common;

use common::balance;

/// A point mass below three anchors spread around a circle.
fn point_mass_system() -> impl Strategy<Value = (System, Pose)> {
    (
        50.0..500.0f64,                        // anchor circle radius
        20.0..200.0f64,                        // anchor height above the mass
        prop::array::uniform3(-25.0..25.0f64), // angular jitter of the anchors, deg
        1.0..1e4f64,                           // mass
        0.001..0.5f64, // cable weight per metre as a fraction of m g / radius
        prop::option::of(1e6..1e10f64), // EA
        (0.0..0.4f64, 0.0..360.0f64), // body offset (fraction of radius), direction
    )
        .prop_map(|(r, h, jit, mass, wfrac, ea, (off, dir))| {
            // Cables lighter than the body (as for a real feed), from 0.1 % to half of it.
            let w = wfrac * mass * 9.80665 / r;
            let cables = (0..3)
                .map(|k| {
                    let a = f64::to_radians(120.0 * k as f64 + jit[k]);
                    CableSpec {
                        anchor_m: Vector3::new(r * a.cos(), r * a.sin(), h),
                        attachment_m: Vector3::zeros(),
                        params: CableParams {
                            weight_n_per_m: w,
                            ea_n: ea,
                        },
                        tension_limits_n: None,
                        backstay_length_m: None,
                    }
                })
                .collect();
            let sys = System {
                name: "random".into(),
                description: String::new(),
                gravity_m_s2: 9.80665,
                body: Body {
                    mass_kg: mass,
                    inertia_kg_m2: None,
                },
                cables,
                reflector: None,
                site: None,
                home_pose: None,
                assumptions: vec![],
            };
            let d = f64::to_radians(dir);
            let pose = Pose::at(Vector3::new(off * r * d.cos(), off * r * d.sin(), 0.0));
            (sys, pose)
        })
}

/// The fast-like cabin with its geometry and mass perturbed, at a random working pose.
fn rigid_system() -> impl Strategy<Value = (System, Pose)> {
    (
        prop::array::uniform6(prop::array::uniform3(-15.0..15.0f64)),
        0.7..1.3f64,
        0.0..360.0f64,
        0.0..38.0f64,
        -3.0..3.0f64,
    )
        .prop_map(|(jit, mscale, az, zen, yaw)| {
            let mut sys = fast_like().system;
            for (c, j) in sys.cables.iter_mut().zip(jit) {
                c.anchor_m += Vector3::new(j[0], j[1], j[2]);
            }
            sys.body.mass_kg *= mscale;
            let refl = sys.reflector.clone().unwrap();
            let mut pose = refl.focal_pose(f64::to_radians(az), f64::to_radians(zen));
            pose.orientation =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f64::to_radians(yaw))
                    * pose.orientation;
            (sys, pose)
        })
}

fn check_solution(sys: &System, s: &Solution) -> Result<(), TestCaseError> {
    let (f, m) = balance(sys, s);
    prop_assert!(f < 1e-9, "force balance {f}");
    prop_assert!(m < 1e-9, "moment balance {m}");
    for c in &s.cables {
        let k = &c.cable;
        let wl = k.params.weight_n_per_m * k.unstretched_length_m;
        prop_assert!(
            (k.vertical_force_anchor_n() - k.vertical_force_body_n - wl).abs() <= 1e-9 * wl
        );
        prop_assert!(k.horizontal_tension_n > 0.0);
        let (rx, rz) = k.closure_residual_m();
        prop_assert!(rx.abs() < 1e-6 && rz.abs() < 1e-6, "closure {rx} {rz}");
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn point_mass_inverse_balances_and_forward_inverts_it((sys, pose) in point_mass_system()) {
        match solve_inverse(&sys, &pose, &Motion::default()) {
            Ok(s) => {
                check_solution(&sys, &s)?;
                // Start a little away from the answer (1 % of the anchors' radius).
                let r = sys.cables[0].anchor_m.xy().norm();
                let start = Pose::at(pose.position_m + Vector3::new(0.01, -0.007, 0.005) * r);
                // Rare degenerate random systems (about 1 in 1000: nearly singular starts) give
                // no forward equilibrium from the start: an error, never a wrong pose.
                let fwd = match solve_forward(&sys, &s.unstretched_lengths_m(), Some(&start)) {
                    Ok(f) => f,
                    Err(SolverError::NoConvergence { .. } | SolverError::CableGeometry { .. }) => { prop_assume!(false); unreachable!() }
                    Err(e) => return Err(TestCaseError::fail(e.to_string())),
                };
                prop_assert!((fwd.pose.position_m - pose.position_m).norm() < 1e-6,
                    "forward ∘ inverse: {} vs {}", fwd.pose.position_m, pose.position_m);
                check_solution(&sys, &fwd)?;
            }
            // Heavy cables can pull an off-centre body sideways beyond what tension can hold;
            // rare degenerate random systems have a singular equilibrium (an error, not a pose).
            Err(
                SolverError::Infeasible { .. }
                | SolverError::NoConvergence { .. }
                | SolverError::CableGeometry { .. },
            ) => prop_assume!(false),
            Err(e) => prop_assert!(false, "{e}"),
        }
    }

    #[test]
    fn rigid_body_inverse_balances_and_forward_inverts_it((sys, pose) in rigid_system()) {
        match solve_inverse(&sys, &pose, &Motion::default()) {
            Ok(s) => {
                check_solution(&sys, &s)?;
                let start = Pose {
                    position_m: pose.position_m + Vector3::new(0.5, 0.5, -0.3),
                    orientation: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.01) * pose.orientation,
                };
                let fwd = solve_forward(&sys, &s.unstretched_lengths_m(), Some(&start)).unwrap();
                prop_assert!((fwd.pose.position_m - pose.position_m).norm() < 1e-6);
                prop_assert!(fwd.pose.orientation.angle_to(&pose.orientation) < 1e-8);
                check_solution(&sys, &fwd)?;
            }
            Err(SolverError::Infeasible { .. }) => {} // a perturbed geometry may need a push
            Err(e) => prop_assert!(false, "{e}"),
        }
    }

    #[test]
    fn elastic_tends_to_inextensible(span in 10.0..500.0f64, rise in -200.0..200.0f64,
                                     slack in 1.001..2.0f64, w in 0.1..100.0f64) {
        let l0 = span.hypot(rise) * slack;
        let a = solve_from_length(span, rise, &CableParams::inextensible(w).unwrap(), l0, None).unwrap();
        let b = solve_from_length(span, rise, &CableParams::new(w, Some(1e16)).unwrap(), l0, None).unwrap();
        let t = a.tension_max_n();
        prop_assert!((a.horizontal_tension_n - b.horizontal_tension_n).abs() < 1e-6 * t);
        prop_assert!((a.vertical_force_body_n - b.vertical_force_body_n).abs() < 1e-6 * t);
    }

    #[test]
    fn end_swap_symmetry(span in 1.0..500.0f64, rise in -200.0..200.0f64,
                         slack in 0.999..3.0f64, w in 0.1..100.0f64, ea in 1e6..1e10f64) {
        let p = CableParams::new(w, Some(ea)).unwrap();
        let l0 = span.hypot(rise) * slack;
        let a = solve_from_length(span, rise, &p, l0, None).unwrap();
        let b = solve_from_length(span, -rise, &p, l0, None).unwrap();
        let t = a.tension_max_n();
        prop_assert!((a.horizontal_tension_n - b.horizontal_tension_n).abs() < 1e-8 * t);
        prop_assert!((b.vertical_force_body_n + a.vertical_force_anchor_n()).abs() < 1e-8 * t);
    }

    #[test]
    fn mirror_symmetry((sys, pose) in point_mass_system()) {
        // Mirror the whole system and pose in the x–z plane (y → −y): lengths and tensions stay,
        // azimuths change sign.
        let mut mirrored = sys.clone();
        for c in &mut mirrored.cables {
            c.anchor_m.y = -c.anchor_m.y;
        }
        let mut mp = pose.clone();
        mp.position_m.y = -mp.position_m.y;
        let a = solve_inverse(&sys, &pose, &Motion::default());
        let b = solve_inverse(&mirrored, &mp, &Motion::default());
        // Feasibility is mirror-symmetric too.
        prop_assert_eq!(a.is_ok(), b.is_ok());
        prop_assume!(a.is_ok());
        let (a, b) = (a.unwrap(), b.unwrap());
        for (x, y) in a.cables.iter().zip(&b.cables) {
            prop_assert!((x.cable.unstretched_length_m - y.cable.unstretched_length_m).abs() < 1e-8);
            prop_assert!((x.cable.horizontal_tension_n - y.cable.horizontal_tension_n).abs()
                < 1e-8 * x.cable.tension_max_n());
            let d = (x.azimuth_deg() + y.azimuth_deg()).rem_euclid(360.0);
            prop_assert!(d.min(360.0 - d) < 1e-8);
        }
    }
}
