//! The paper's example (its section 3 and Table 1), reproduced.
//!
//! [`TABLE1`] is the table as printed. [`reproduce`] solves the same cases with correct physics
//! (the net cable force is the centripetal `−m r ω²` toward the circle's centre; erratum 5) and
//! evaluates both the table and our solution in the paper's own equations:
//!
//! * eq. (14), the force balance: `Σ W_i − m g` and `Σ H_i (cos α_i, sin α_i) − F`, with `F` the
//!   required horizontal force — the paper's sign `+m r ω² (cos θ, sin θ)` and the correct one;
//! * eq. (15), each cable's closure, written as the rise it predicts from `(H_i, W_i, x0_i)`
//!   minus the true 50 m (`a [cosh(x0/a + asinh(W/H)) − sqrt(1 + (W/H)²)] − h`, eq. 3);
//! * eq. (16), the length it predicts minus the tabulated length.
//!
//! `W_i` in the table is the vertical force at the mass (the paper's eq. 14 sums it to the
//! weight), although the text calls it the anchors' force.

use std::fmt::Write;

use nalgebra::Vector3;

use crate::error::Result;
use crate::inverse::InverseSolver;
use crate::presets::paper_3_cable;
use crate::solution::Solution;
use crate::trajectory::Trajectory;

/// The paper's Table 1 as printed: rows by θ, columns cables 1…3.
#[derive(Debug, Clone, Copy)]
pub struct Table1 {
    /// θ, deg.
    pub theta_deg: [f64; 9],
    /// Vertical force `W_i`, N.
    pub w_n: [[f64; 3]; 9],
    /// Horizontal force `H_i`, N.
    pub h_n: [[f64; 3]; 9],
    /// Angle `α_i` of the horizontal force from +x, deg.
    pub alpha_deg: [[f64; 3]; 9],
    /// Cable length `L_i`, m.
    pub l_m: [[f64; 3]; 9],
}

/// Table 1 of Liu et al. (2005), as printed.
pub const TABLE1: Table1 = Table1 {
    theta_deg: [0.0, 30.0, 45.0, 60.0, 90.0, 120.0, 135.0, 150.0, 180.0],
    w_n: [
        [239.2, 425.1, 427.2],
        [249.9, 178.0, 363.5],
        [269.3, 192.9, 329.3],
        [297.8, 195.8, 297.8],
        [363.6, 177.9, 249.9],
        [129.5, 129.5, 232.5],
        [153.7, 397.5, 240.3],
        [178.0, 363.5, 330.4],
        [195.1, 298.1, 298.1],
    ],
    h_n: [
        [2431.9, 3145.0, 3145.0],
        [2490.2, 3234.3, 2927.0],
        [2572.9, 3253.0, 2802.5],
        [2689.3, 3268.7, 2689.3],
        [2928.7, 3236.1, 2491.7],
        [3121.7, 3121.7, 2412.3],
        [3194.2, 3088.8, 2437.0],
        [3234.2, 2927.0, 2490.2],
        [3273.8, 2692.9, 2692.9],
    ],
    alpha_deg: [
        [180.0, 65.20, -65.20],
        [182.63, 63.13, -65.71],
        [183.78, 61.64, -65.37],
        [184.72, 60.0, -64.72],
        [185.71, 56.87, -62.63],
        [185.20, 54.79, -60.00],
        [184.35, 54.33, -58.64],
        [183.13, 54.29, -57.37],
        [180.0, 55.28, -55.28],
    ],
    l_m: [
        [334.1, 290.5, 290.5],
        [330.4, 279.0, 305.7],
        [325.9, 275.8, 313.3],
        [320.2, 274.7, 320.2],
        [305.7, 279.0, 330.4],
        [290.6, 290.6, 334.0],
        [284.1, 298.0, 333.1],
        [279.0, 305.7, 330.4],
        [274.6, 320.2, 320.2],
    ],
};

/// Residuals of one set of forces in the paper's equations.
#[derive(Debug, Clone, Copy)]
pub struct PaperResiduals {
    /// eq. (14) vertical: `Σ W_i − m g`, N.
    pub vertical_n: f64,
    /// eq. (14) horizontal with the paper's (outward) sign: `|Σ H_i e(α_i) − m r ω² e(θ)|`, N.
    pub horizontal_paper_sign_n: f64,
    /// eq. (14) horizontal with the correct (centripetal) sign, N.
    pub horizontal_centripetal_n: f64,
    /// eq. (15)/(3): predicted rise minus 50 m, per cable, m.
    pub rise_m: [f64; 3],
    /// eq. (16): predicted length minus the length given, per cable, m.
    pub length_m: [f64; 3],
}

/// One θ of the reproduction.
#[derive(Debug, Clone)]
pub struct PaperRow {
    /// θ, deg.
    pub theta_deg: f64,
    /// Our solution (centripetal physics).
    pub ours: Solution,
    /// The table's values in its equations.
    pub table_residuals: PaperResiduals,
    /// Our values in the same equations.
    pub our_residuals: PaperResiduals,
}

/// Angle difference folded into (−180°, 180°].
pub fn angle_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    if d > 180.0 { d - 360.0 } else { d }
}

/// Evaluates forces `(W, H, α, L)` at angle θ in the paper's equations (14)–(16).
pub fn residuals(
    theta_deg: f64,
    w: [f64; 3],
    h: [f64; 3],
    alpha_deg: [f64; 3],
    l: [f64; 3],
) -> PaperResiduals {
    let pre = paper_3_cable();
    let sys = &pre.system;
    let (m, g) = (sys.body.mass_kg, sys.gravity_m_s2);
    let rho_g = sys.cables[0].params.weight_n_per_m;
    let Trajectory::Circle {
        radius_m: r,
        angular_velocity_rad_s: om,
        ..
    } = pre.default_trajectory
    else {
        unreachable!("the paper preset's trajectory is a circle")
    };
    let th = theta_deg.to_radians();
    let body = Vector3::new(r * th.cos(), r * th.sin(), 0.0);
    let e_th = Vector3::new(th.cos(), th.sin(), 0.0);
    let mut sum_h = Vector3::zeros();
    let mut rise = [0.0; 3];
    let mut length = [0.0; 3];
    for i in 0..3 {
        let a = alpha_deg[i].to_radians();
        sum_h += h[i] * Vector3::new(a.cos(), a.sin(), 0.0);
        let d = sys.cables[i].anchor_m - body;
        let x0 = d.x.hypot(d.y);
        let aa = h[i] / rho_g;
        let phi = (w[i] / h[i]).asinh();
        rise[i] = aa * ((x0 / aa + phi).cosh() - (1.0 + (w[i] / h[i]).powi(2)).sqrt()) - d.z;
        length[i] = aa * (x0 / aa + phi).sinh() - aa * w[i] / h[i] - l[i];
    }
    let f = m * r * om * om;
    PaperResiduals {
        vertical_n: w.iter().sum::<f64>() - m * g,
        horizontal_paper_sign_n: (sum_h - f * e_th).norm(),
        horizontal_centripetal_n: (sum_h + f * e_th).norm(),
        rise_m: rise,
        length_m: length,
    }
}

/// Solves the paper's nine cases and evaluates both sets of numbers.
pub fn reproduce() -> Result<Vec<PaperRow>> {
    let pre = paper_3_cable();
    let mut solver = InverseSolver::new(pre.system.clone())?;
    let Trajectory::Circle {
        angular_velocity_rad_s: om,
        ..
    } = pre.default_trajectory
    else {
        unreachable!("the paper preset's trajectory is a circle")
    };
    let mut rows = Vec::new();
    for (k, &theta) in TABLE1.theta_deg.iter().enumerate() {
        let (pose, motion) = pre.default_trajectory.at(theta.to_radians() / om);
        let ours = solver.solve(&pose, &motion)?;
        let get = |f: &dyn Fn(&crate::solution::CableResult) -> f64| {
            [f(&ours.cables[0]), f(&ours.cables[1]), f(&ours.cables[2])]
        };
        let our_residuals = residuals(
            theta,
            get(&|c| c.cable.vertical_force_body_n),
            get(&|c| c.cable.horizontal_tension_n),
            get(&|c| c.azimuth_deg()),
            get(&|c| c.cable.unstretched_length_m),
        );
        let table_residuals = residuals(
            theta,
            TABLE1.w_n[k],
            TABLE1.h_n[k],
            TABLE1.alpha_deg[k],
            TABLE1.l_m[k],
        );
        rows.push(PaperRow {
            theta_deg: theta,
            ours,
            table_residuals,
            our_residuals,
        });
    }
    Ok(rows)
}

/// The errata that explain the differences (physics.md).
pub const ERRATA: &str = "\
Why the forces differ (errata, see docs/physics.md):
 1. Eq. (14) has the wrong sign: on a circle the cables' net horizontal force must point to the
    centre (−m r ω²); the paper's points outward, and Table 1 follows it.
 2. Table 1's forces do not satisfy the paper's own eq. (15): e.g. at θ = 0°, cable 1 with
    H = 2431.9 N, W = 239.2 N over its 330 m span rises 54.6 m, not 50 m; the vertical forces do
    not sum to the 980 N weight. Its lengths and angles are consistent with the geometry to about
    0.1–0.6 m and 0.01°, so a correct solver matches the lengths and angles, not the forces.
 3. Eqs. (5), (13), (17): the cable's weight is ρ g L, not ρ L; eq. (6): H is constant along a
    cable; eq. (7): E has typos; eq. (10): dR/dt is garbled (we use ṗ + ω × R b).";

/// A Markdown report: the table and our solution side by side, residuals and errata.
pub fn report(rows: &[PaperRow]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Reproduction of Liu et al. (2005), Table 1: 100 kg point mass on a 30 m circle at \
         ω = π/12 rad/s, 50 m below three anchors on a 300 m circle, 0.1 kg/m inextensible \
         cables, g = 9.8.\n\"paper\" = Table 1 as printed; \"ours\" = feedtrack (centripetal \
         force toward the centre). W = vertical force at the mass, H = horizontal force, \
         α = angle of H from +x, L = cable length.\n"
    );
    let _ = writeln!(
        s,
        "| θ° | cable | W paper | W ours | H paper | H ours | α° paper | α° ours | L paper | L ours | ΔL m | Δα° |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (k, row) in rows.iter().enumerate() {
        for i in 0..3 {
            let c = &row.ours.cables[i];
            let alpha_ours = c.azimuth_deg();
            let alpha_table = TABLE1.alpha_deg[k][i];
            // Print our angle on the table's branch (e.g. 182.63 rather than −177.37).
            let shown = alpha_table + angle_diff_deg(alpha_ours, alpha_table);
            let _ = writeln!(
                s,
                "| {:.0} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.2} | {:.3} | {:.1} | {:.3} | {:+.3} | {:+.4} |",
                row.theta_deg,
                i + 1,
                TABLE1.w_n[k][i],
                c.cable.vertical_force_body_n,
                TABLE1.h_n[k][i],
                c.cable.horizontal_tension_n,
                alpha_table,
                shown,
                TABLE1.l_m[k][i],
                c.cable.unstretched_length_m,
                c.cable.unstretched_length_m - TABLE1.l_m[k][i],
                angle_diff_deg(alpha_ours, alpha_table),
            );
        }
    }
    let _ = writeln!(
        s,
        "\nResiduals in the paper's own equations (paper = Table 1's numbers, ours = our solution):\n"
    );
    let _ = writeln!(
        s,
        "| θ° | eq.14 ΣW−mg N paper | ours | eq.14 horiz., paper sign N paper | ours | eq.14 horiz., centripetal N paper | ours | eq.15 rise error m paper (cables 1,2,3) | ours (max) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for row in rows {
        let t = &row.table_residuals;
        let o = &row.our_residuals;
        let omax = o.rise_m.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        let _ = writeln!(
            s,
            "| {:.0} | {:+.1} | {:+.1e} | {:.1} | {:.1} | {:.1} | {:.1e} | {:+.2}, {:+.2}, {:+.2} | {:.1e} |",
            row.theta_deg,
            t.vertical_n,
            o.vertical_n,
            t.horizontal_paper_sign_n,
            o.horizontal_paper_sign_n,
            t.horizontal_centripetal_n,
            o.horizontal_centripetal_n,
            t.rise_m[0],
            t.rise_m[1],
            t.rise_m[2],
            omax,
        );
    }
    let _ = writeln!(s, "\n{ERRATA}");
    s
}
