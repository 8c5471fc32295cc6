//! Tangent stiffness of the body on its cables, its stability, natural modes and static
//! deflection (physics.md, "Stiffness and natural frequencies").
//!
//! Unstretched lengths held fixed (winches locked), the body moved by `δ = (δp, δθ)` — a
//! translation and a small rotation vector in world axes about the body's reference point (its
//! centre of mass). Cable end `i` moves by `δP_i = δp + δθ × r_i`, `r_i = R b_i`. In the cable's
//! vertical plane `(u_i, e_z)` the closure gives `δ(x0, h) = F δ(H, V)` with the flexibility
//! `F = ∂(x, z)/∂(H, V)` at fixed `L0` (the Newton loops' derivatives). A backstay of length
//! `L_b` behind the anchor feeds `δL0 = (L_b/EA) δT_anchor` into the span, which adds a rank-one
//! term to `F`. The force on the body changes by `δf = −k_i δP_i` with
//!
//! ```text
//! k_i = [u e_z] F⁻¹ [u e_z]ᵀ + (H / x0) (I − u uᵀ − e_z e_zᵀ)
//! ```
//!
//! (the second term: the cable's plane turning as the end moves sideways), and the body's
//! stiffness is `K = Σ T_iᵀ k_i T_i − Σ [f_i]× [r_i]×` (rotation block), `T_i = [I  −[r_i]×]`,
//! symmetrised (it is symmetric at a static equilibrium; the inertial moment of a moving body
//! makes it slightly not). Rows and columns in the order x, y, z, rx, ry, rz; N/m, N/rad,
//! N·m/m, N·m/rad. A point mass keeps the 3×3 translation block.
//!
//! Modes solve `K φ = ω² M φ`. `M` is the body's mass and world inertia plus, as a stated
//! approximation, each cable's quasi-static mass ([`cable_mass`]): the kinetic energy of the
//! cable if it kept its static shape as the end moves (sag changes included: a sagging span's
//! middle moves several times as far as its end, so the cables weigh in far beyond their mass
//! share). It ignores the cables' own transverse dynamics, so it is an estimate of the lowest
//! coupled mode, not of the cable modes above it.

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, SMatrix, SymmetricEigen, Vector3};

use crate::cable::closure;
use crate::eigen::sym_eigen;
use crate::solution::Solution;
use crate::system::System;

/// The 3×3 stiffness of one cable's end, N/m: `δf_on_body = −k δP`.
pub fn cable_end_stiffness(system: &System, index: usize, solution: &Solution) -> Matrix3<f64> {
    let c = &solution.cables[index];
    let spec = &system.cables[index];
    let cs = &c.cable;
    let (h, v, l0) = (
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    );
    let cl = closure(&cs.params, h, v, l0);
    let mut flex = Matrix2::new(cl.dx[0], cl.dx[1], cl.dz[0], cl.dz[1]);
    if let (Some(ea), Some(lb)) = (cs.params.ea_n, spec.backstay_length_m) {
        let w = cs.params.weight_n_per_m;
        let v1 = v + w * l0;
        let ta = h.hypot(v1);
        let cb = lb / ea;
        let g = nalgebra::Vector2::new(h / ta, v1 / ta);
        let denom = 1.0 - cb * w * v1 / ta;
        flex += g * g.transpose() * ((1.0 + ta / ea) * cb / denom);
    }
    let kp = flex
        .try_inverse()
        .unwrap_or_else(|| Matrix2::from_diagonal_element(0.0));
    let u = c.direction;
    let ez = Vector3::z();
    let basis = SMatrix::<f64, 3, 2>::from_columns(&[u, ez]);
    let normal = Matrix3::identity() - u * u.transpose() - ez * ez.transpose();
    basis * kp * basis.transpose() + normal * (h / cs.span_m)
}

/// 6×6 matrices of the stiffness and mass (a point mass fills the 3×3 translation block).
pub type M6 = SMatrix<f64, 6, 6>;

/// Stiffness of the body at a solved pose as a 6×6 (for a point mass only the translation
/// block is filled); see the module's documentation for the order and units.
pub fn stiffness6(system: &System, solution: &Solution) -> M6 {
    let rigid = system.body.dof() == 6;
    let mut k = M6::zeros();
    for (i, c) in solution.cables.iter().enumerate() {
        let ki = cable_end_stiffness(system, i, solution);
        let mut kv = k.fixed_view_mut::<3, 3>(0, 0);
        kv += ki;
        if rigid {
            let r = c.attachment_world_m - solution.pose.position_m;
            let rx = r.cross_matrix();
            let f = c.direction * c.cable.horizontal_tension_n
                + Vector3::z() * c.cable.vertical_force_body_n;
            let rk = rx * ki;
            let mut b = k.fixed_view_mut::<3, 3>(0, 3);
            b -= ki * rx;
            let mut b = k.fixed_view_mut::<3, 3>(3, 0);
            b += rk;
            let mut b = k.fixed_view_mut::<3, 3>(3, 3);
            b -= rk * rx + f.cross_matrix() * rx;
        }
    }
    (k + k.transpose()) * 0.5
}

/// [`stiffness6`] as a `dof × dof` matrix (6×6 for a rigid body, 3×3 for a point mass).
pub fn body_stiffness(system: &System, solution: &Solution) -> DMatrix<f64> {
    let d = system.body.dof();
    DMatrix::from_fn(d, d, |i, j| solution.stiffness[(i, j)])
}

/// Gauss–Legendre nodes and weights on [−1, 1] (4 points: exact for degree 7; the cable's
/// shape derivative is smooth, and a test checks the integral against 400 trapezoids).
const GAUSS: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_57),
    (-0.339_981_043_584_856_26, 0.652_145_154_862_546_4),
    (0.339_981_043_584_856_26, 0.652_145_154_862_546_4),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_57),
];

/// The 3×3 mass a cable adds at its attachment when it follows its static shape as the end
/// moves (Rayleigh's quasi-static estimate): `∫ ρ G(s)ᵀ G(s) ds`, where `G(s) = ∂X(s)/∂P` maps
/// a move of the end to the move of the cable's point at arc length `s` (the sag changing with
/// it), `G(0) = I`, `G(L0) = 0`.
pub fn cable_mass(system: &System, index: usize, solution: &Solution) -> Matrix3<f64> {
    let c = &solution.cables[index];
    let cs = &c.cable;
    let (h, v, l0) = (
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    );
    let rho = cs.params.weight_n_per_m / system.gravity_m_s2;
    let end = closure(&cs.params, h, v, l0);
    let Some(finv) = Matrix2::new(end.dx[0], end.dx[1], end.dz[0], end.dz[1]).try_inverse() else {
        return Matrix3::identity() * (rho * l0 / 3.0);
    };
    // In the cable's frame (u, e_z | n): G = [I₂ − J(s) F⁻¹, 0; 0, 1 − x(s)/span], so
    // ∫ Gᵀ G ds is a 2×2 block in the cable's plane and a scalar across it.
    let mut plane = Matrix2::zeros();
    let mut across = 0.0;
    for (xi, wt) in GAUSS {
        let sarc = 0.5 * l0 * (xi + 1.0);
        let cl = closure(&cs.params, h, v, sarc);
        let j = Matrix2::new(cl.dx[0], cl.dx[1], cl.dz[0], cl.dz[1]);
        let g = Matrix2::identity() - j * finv;
        let w = wt * 0.5 * l0;
        plane += g.transpose() * g * w;
        let t = 1.0 - cl.x / cs.span_m;
        across += t * t * w;
    }
    let u = c.direction;
    let n = Vector3::new(-u.y, u.x, 0.0);
    let basis = SMatrix::<f64, 3, 2>::from_columns(&[u, Vector3::z()]);
    (basis * plane * basis.transpose() + n * n.transpose() * across) * rho
}

/// The body's mass matrix as a 6×6 (a point mass fills the translation block), with every
/// cable's quasi-static mass ([`cable_mass`]) at its attachment.
pub fn mass6(system: &System, solution: &Solution) -> M6 {
    let rigid = system.body.dof() == 6;
    let mut m = M6::zeros();
    let mass = system.body.mass_kg;
    for i in 0..3 {
        m[(i, i)] = mass;
    }
    if let Some(ib) = &system.body.inertia_kg_m2 {
        let r = solution.pose.orientation.to_rotation_matrix();
        let iw = r.matrix() * ib * r.matrix().transpose();
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&iw);
    }
    for (i, c) in solution.cables.iter().enumerate() {
        let mc = cable_mass(system, i, solution);
        let mut t = m.fixed_view_mut::<3, 3>(0, 0);
        t += mc;
        if rigid {
            let rx = (c.attachment_world_m - solution.pose.position_m).cross_matrix();
            // Tᵀ mc T with T = [I  −[r]×].
            let rm = rx * mc;
            let mut b = m.fixed_view_mut::<3, 3>(0, 3);
            b -= mc * rx;
            let mut b = m.fixed_view_mut::<3, 3>(3, 0);
            b += rm;
            let mut b = m.fixed_view_mut::<3, 3>(3, 3);
            b -= rm * rx;
        }
    }
    m
}

/// [`mass6`] as a `dof × dof` matrix.
pub fn mass_matrix(system: &System, solution: &Solution) -> DMatrix<f64> {
    let d = system.body.dof();
    let m = mass6(system, solution);
    DMatrix::from_fn(d, d, |i, j| m[(i, j)])
}

/// Whether an equilibrium is stable: the smallest eigenvalue of the stiffness with rotations
/// expressed as displacements at `length_scale_m` (so every entry is in N/m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stability {
    /// True when the stiffness is positive definite.
    pub stable: bool,
    /// Smallest eigenvalue of `S K S`, `S = diag(1, 1, 1, 1/ℓ, 1/ℓ, 1/ℓ)`, N/m.
    pub min_eigenvalue_n_per_m: f64,
    /// `ℓ`: the largest attachment radius (at least 1 m), m.
    pub length_scale_m: f64,
}

/// Length used to express rotations as displacements: the largest attachment radius, ≥ 1 m.
pub fn length_scale_m(system: &System) -> f64 {
    system
        .cables
        .iter()
        .map(|c| c.attachment_m.norm())
        .fold(1.0, f64::max)
}

/// Stability of a solved equilibrium (see [`Solution::stability`]).
pub fn stability(system: &System, solution: &Solution) -> Stability {
    stability_scaled(
        &solution.stiffness,
        length_scale_m(system),
        system.body.dof(),
    )
}

/// The stiffness with rotations expressed as displacements at `l` (all entries in N/m): the
/// `dof × dof` block of `S K S`, `S = diag(1, 1, 1, 1/l, 1/l, 1/l)`.
fn scaled(k: &M6, l: f64) -> M6 {
    let s = M6::from_diagonal(&nalgebra::SVector::<f64, 6>::from([
        1.0,
        1.0,
        1.0,
        1.0 / l,
        1.0 / l,
        1.0 / l,
    ]));
    s * k * s
}

/// True when the (scaled) stiffness is positive definite beyond rounding: its Cholesky
/// factorisation exists and no pivot is below 10⁻¹² of the largest diagonal entry.
pub fn is_stable(k: &M6, l: f64, dof: usize) -> bool {
    let ks = scaled(k, l);
    if dof == 6 {
        positive_definite(ks)
    } else {
        positive_definite(ks.fixed_view::<3, 3>(0, 0).into_owned())
    }
}

/// Stability from a 6×6 stiffness (the translation block only when `dof` is 3), rotations
/// scaled by `l`: the full eigenvalues.
pub fn stability_scaled(k: &M6, l: f64, dof: usize) -> Stability {
    let ks = scaled(k, l);
    let (min, max) = if dof == 6 {
        eigen_range(ks)
    } else {
        eigen_range(ks.fixed_view::<3, 3>(0, 0).into_owned())
    };
    Stability {
        stable: min.is_finite() && min > 1e-12 * max,
        min_eigenvalue_n_per_m: if min.is_finite() { min } else { 0.0 },
        length_scale_m: l,
    }
}

/// Cholesky with every pivot above 10⁻¹² of the largest diagonal entry.
fn positive_definite<const D: usize>(a: SMatrix<f64, D, D>) -> bool {
    let scale = (0..D).map(|i| a[(i, i)].abs()).fold(0.0, f64::max);
    a.cholesky().is_some_and(|c| {
        let l = c.l();
        (0..D).all(|i| l[(i, i)] * l[(i, i)] > 1e-12 * scale)
    })
}

/// Smallest eigenvalue and largest |eigenvalue| of a symmetric matrix.
fn eigen_range<const D: usize>(a: SMatrix<f64, D, D>) -> (f64, f64) {
    let eig = sym_eigen(&to_rows(&a), false).values;
    (
        eig.iter().copied().fold(f64::INFINITY, f64::min),
        eig.iter().copied().fold(0.0f64, |m, x| m.max(x.abs())),
    )
}

/// A fixed-size matrix as row arrays (for [`sym_eigen`]).
fn to_rows<const D: usize>(a: &SMatrix<f64, D, D>) -> [[f64; D]; D] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]))
}

/// `L⁻¹ K L⁻ᵀ` with `M = L Lᵀ` (symmetrised): the symmetric form of `K φ = ω² M φ`; `None`
/// when `M` is not positive definite.
fn reduce<const D: usize>(
    k: SMatrix<f64, D, D>,
    m: SMatrix<f64, D, D>,
) -> Option<SMatrix<f64, D, D>> {
    let l = m.cholesky()?.l();
    let x = l.solve_lower_triangular(&k)?;
    let a = l.solve_lower_triangular(&x.transpose())?;
    Some((a + a.transpose()) * 0.5)
}

/// Degree of freedom names in the stiffness's order.
pub const DOF_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// One natural mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency, Hz (0 for a mode with a non-positive eigenvalue: unstable).
    pub frequency_hz: f64,
    /// `ω²`, 1/s² (negative for an unstable direction).
    pub eigenvalue_s2: f64,
    /// Mode shape (m and rad), unit length, its largest component positive.
    pub shape: Vec<f64>,
    /// Index of the degree of freedom with the largest share of the mode's kinetic energy.
    pub dominant: usize,
}

/// Natural modes in ascending order of `ω²` (`K φ = ω² M φ`, by Cholesky reduction to a
/// symmetric eigenproblem). `None` if the mass matrix is not positive definite.
pub fn modes(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Option<Vec<Mode>> {
    if k.nrows() == 6 && k.ncols() == 6 && m.nrows() == 6 && m.ncols() == 6 {
        return modes6(
            &M6::from_fn(|i, j| k[(i, j)]),
            &M6::from_fn(|i, j| m[(i, j)]),
        );
    }
    let chol = m.clone().cholesky()?;
    let l = chol.l();
    let x = l.solve_lower_triangular(k)?;
    let a = l.solve_lower_triangular(&x.transpose())?;
    let a = (&a + a.transpose()) * 0.5;
    let eig = SymmetricEigen::new(a);
    let n = k.nrows();
    let pairs: Vec<(f64, DVector<f64>)> = (0..n)
        .map(|i| {
            let y: DVector<f64> = eig.eigenvectors.column(i).into_owned();
            let phi = l.transpose().solve_upper_triangular(&y).unwrap_or(y);
            (eig.eigenvalues[i], phi)
        })
        .collect();
    Some(finish_modes(pairs, |phi| m * phi))
}

/// [`modes`] on fixed-size 6×6 matrices (the fast path of a rigid body).
pub fn modes6(k: &M6, m: &M6) -> Option<Vec<Mode>> {
    type V6 = nalgebra::SVector<f64, 6>;
    let chol = m.cholesky()?;
    let l = chol.l();
    let x = l.solve_lower_triangular(k)?;
    let a = l.solve_lower_triangular(&x.transpose())?;
    let a = (a + a.transpose()) * 0.5;
    let eig = sym_eigen(&to_rows(&a), true);
    let lt = l.transpose();
    let mut out = Vec::with_capacity(6);
    for (lam, y) in eig.values.into_iter().zip(eig.vectors) {
        let y = V6::from(y);
        let mut phi = lt.solve_upper_triangular(&y).unwrap_or(y);
        let norm = phi.norm();
        if norm > 0.0 {
            phi /= norm;
        }
        if phi[phi.iamax()] < 0.0 {
            phi = -phi;
        }
        let mphi = m * phi;
        let dominant = (0..6)
            .max_by(|&a, &b| (phi[a] * mphi[a]).total_cmp(&(phi[b] * mphi[b])))
            .unwrap_or(0);
        out.push(Mode {
            frequency_hz: if lam > 0.0 {
                lam.sqrt() / (2.0 * std::f64::consts::PI)
            } else {
                0.0
            },
            eigenvalue_s2: lam,
            shape: phi.as_slice().to_vec(),
            dominant,
        });
    }
    Some(out)
}

fn finish_modes(
    mut pairs: Vec<(f64, DVector<f64>)>,
    mass_times: impl Fn(&DVector<f64>) -> DVector<f64>,
) -> Vec<Mode> {
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = pairs.len();
    pairs
        .into_iter()
        .map(|(lam, mut phi)| {
            let norm = phi.norm();
            if norm > 0.0 {
                phi /= norm;
            }
            let big = phi.iamax();
            if phi[big] < 0.0 {
                phi = -phi;
            }
            let mphi = mass_times(&phi);
            let dominant = (0..n)
                .max_by(|&a, &b| (phi[a] * mphi[a]).total_cmp(&(phi[b] * mphi[b])))
                .unwrap_or(0);
            Mode {
                frequency_hz: if lam > 0.0 {
                    lam.sqrt() / (2.0 * std::f64::consts::PI)
                } else {
                    0.0
                },
                eigenvalue_s2: lam,
                shape: phi.iter().copied().collect(),
                dominant,
            }
        })
        .collect()
}

/// Lowest natural frequency at a solved pose, Hz (0 when unstable or undetermined): the
/// smallest eigenvalue of `L⁻¹ K L⁻ᵀ`, `M = L Lᵀ`, on fixed-size matrices.
pub fn lowest_frequency_hz(system: &System, solution: &Solution) -> f64 {
    let k = solution.stiffness;
    let m = mass6(system, solution);
    // The smallest ω² of K φ = ω² M φ.
    let lam = if system.body.dof() == 6 {
        reduce(k, m).map(|a| eigen_range(a).0)
    } else {
        reduce(
            k.fixed_view::<3, 3>(0, 0).into_owned(),
            m.fixed_view::<3, 3>(0, 0).into_owned(),
        )
        .map(|a| eigen_range(a).0)
    };
    match lam {
        Some(lam) if lam.is_finite() && lam > 0.0 => lam.sqrt() / (2.0 * std::f64::consts::PI),
        _ => 0.0,
    }
}

/// Static deflection `δ = K⁻¹ w` under an extra wrench `w` (force, then moment for a rigid
/// body); `None` when `K` is singular.
pub fn deflection(k: &DMatrix<f64>, wrench: &[f64]) -> Option<Vec<f64>> {
    let b = DVector::from_column_slice(wrench);
    let x = k.clone().lu().solve(&b)?;
    x.iter()
        .all(|v| v.is_finite())
        .then(|| x.iter().copied().collect())
}
