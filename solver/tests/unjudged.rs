//! `InverseSolver::solve_unjudged` gives the numbers of `solve` (the same code path), only
//! without the verdicts, and `solve_into` its cables and force residual (the Python batch's
//! hot path): checked bitwise along a path over the focal cap, warm and cold.

use feedtrack_solver::fixtures::presets;
use feedtrack_solver::{InverseSolver, Motion, Pose};
use nalgebra::Vector3;

#[test]
fn unjudged_is_the_solution_without_its_verdicts() {
    for name in ["fast-like", "paper-3-cable"] {
        let sys = presets::preset(name).unwrap().system;
        let mut judged = InverseSolver::new(sys.clone()).unwrap();
        let mut bare = InverseSolver::new(sys.clone()).unwrap();
        let mut into = InverseSolver::new(sys).unwrap();
        let mut cables = vec![];
        let motion = Motion {
            velocity_m_s: Vector3::new(0.01, -0.02, 0.0),
            ..Default::default()
        };
        let centre = if name == "fast-like" { -161.67 } else { 0.0 };
        for i in 0..40 {
            let a = i as f64 * 0.15;
            let r = 0.5 * i as f64;
            let pose = Pose::at(Vector3::new(
                r * a.cos(),
                r * a.sin(),
                centre + 0.01 * r * r,
            ));
            if i == 20 {
                judged.reset();
                bare.reset();
                into.reset();
            }
            let s = judged.solve(&pose, &motion).unwrap();
            let u = bare.solve_unjudged(&pose, &motion).unwrap();
            assert_eq!(s.cables, u.cables, "{name} pose {i}");
            let (it, residual) = into.solve_into(&pose, &motion, &mut cables).unwrap();
            assert_eq!(cables, u.cables, "{name} pose {i}");
            assert_eq!(
                (it, residual.to_bits()),
                (u.iterations, u.residual_n.to_bits()),
                "{name} pose {i}"
            );
            assert_eq!(
                (
                    s.residual_n,
                    s.moment_residual_n_m,
                    s.closure_residual_m,
                    s.iterations
                ),
                (
                    u.residual_n,
                    u.moment_residual_n_m,
                    u.closure_residual_m,
                    u.iterations
                ),
                "{name} pose {i}"
            );
            assert_eq!(
                judged.length_rates(&motion, Default::default()),
                bare.length_rates(&motion, Default::default())
            );
        }
    }
}
