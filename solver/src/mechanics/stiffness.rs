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

use nalgebra::{DMatrix, DVector, Matrix2, Matrix3, SMatrix, Vector3};

use crate::mechanics::body::{CableResult, Posed};
use crate::mechanics::cable::{Closure, closure, closure_from, hyp};
use crate::mechanics::eigen::sym_eigen;
pub use crate::mechanics::linalg::M6;
use crate::system::{CableSpec, System};

/// The closure of a solved cable at its end (`s = L0`): the flexibility `F` both its stiffness
/// and its quasi-static mass start from.
#[inline(always)]
pub(crate) fn end_closure(c: &CableResult) -> Closure {
    let cs = &c.cable;
    closure(
        &cs.params,
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    )
}

/// The span's flexibility with its backstay in series (physics.md, "Backstay"), and what the
/// backstay feeds: `F_eff = F + γ g gᵀ`, with `g = (H, V1)/T_anchor` the cable's direction at the
/// anchor, and `δL0 = κ gᵀ δ(H, V)` the length paid through the pulley.
#[derive(Debug, Clone, Copy)]
struct Flexibility {
    /// `F_eff` as its entries `(∂x/∂H, ∂x/∂V = ∂z/∂H, ∂z/∂V)`.
    f: (f64, f64, f64),
    /// The backstay: `(κ, g, L_b)` with `g = (g_H, g_V)`; `None` without one.
    backstay: Option<(f64, (f64, f64), f64)>,
}

#[inline(always)]
fn effective_flexibility(spec: &CableSpec, c: &CableResult, end: &Closure) -> Flexibility {
    let cs = &c.cable;
    let (h, v, l0) = (
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    );
    // The flexibility F = ∂(x, z)/∂(H, V), symmetric: [[a, b], [b, cc]].
    let (mut a, mut b, mut cc) = (end.dx[0], end.dx[1], end.dz[1]);
    let mut backstay = None;
    if let (Some(ea), Some(lb)) = (cs.params.ea_n, spec.backstay_length_m) {
        // δL0 = (L_b/EA) δT_anchor, δT_anchor = gᵀ (δH, δV + w δL0): δL0 = κ gᵀ δ(H, V).
        // The span's end then moves by F δ(H, V) + (1 + T/EA) g δL0 = F_eff δ(H, V).
        let w = cs.params.weight_n_per_m;
        let v1 = v + w * l0;
        let ta = hyp(h, v1);
        let (ita, iea) = (1.0 / ta, 1.0 / ea);
        let cb = lb * iea;
        let (gh, gv) = (h * ita, v1 * ita);
        let kappa = cb / (1.0 - cb * w * gv);
        let gamma = (1.0 + ta * iea) * kappa;
        a += gamma * gh * gh;
        b += gamma * gh * gv;
        cc += gamma * gv * gv;
        backstay = Some((kappa, (gh, gv), lb));
    }
    Flexibility {
        f: (a, b, cc),
        backstay,
    }
}

/// [`cable_end_stiffness`] from the cable's end closure.
#[inline]
fn end_stiffness(spec: &CableSpec, c: &CableResult, end: &Closure) -> Matrix3<f64> {
    end_stiffness_of(c, &effective_flexibility(spec, c, end))
}

/// [`end_stiffness`] from the span's effective flexibility.
#[inline]
fn end_stiffness_of(c: &CableResult, flex: &Flexibility) -> Matrix3<f64> {
    let cs = &c.cable;
    let h = cs.horizontal_tension_n;
    let (a, b, cc) = flex.f;
    // k in the plane is F⁻¹ (0 if F is singular).
    let det = a * cc - b * b;
    // (NaN propagates, as before: no zero stiffness hides a state without a finite flexibility.)
    let idet = if det != 0.0 { 1.0 / det } else { 0.0 };
    in_cable_frame(c.direction, cc * idet, -b * idet, a * idet, h / cs.span_m)
}

/// The 3×3 `[u e_z] P [u e_z]ᵀ + q n nᵀ` of a cable whose plane holds the horizontal unit `u`
/// and `e_z`, `n = e_z × u`, `P = [[p00, p01], [p01, p11]]`.
#[inline(always)]
fn in_cable_frame(u: Vector3<f64>, p00: f64, p01: f64, p11: f64, q: f64) -> Matrix3<f64> {
    let (ux, uy) = (u.x, u.y);
    let xy = (p00 - q) * ux * uy;
    Matrix3::new(
        p00 * ux * ux + q * uy * uy,
        xy,
        p01 * ux,
        xy,
        p00 * uy * uy + q * ux * ux,
        p01 * uy,
        p01 * ux,
        p01 * uy,
        p11,
    )
}

/// The 3×3 stiffness of one cable's end, N/m: `δf_on_body = −k δP`.
pub fn cable_end_stiffness(system: &System, index: usize, solution: &impl Posed) -> Matrix3<f64> {
    let c = &solution.cables()[index];
    end_stiffness(&system.cables[index], c, &end_closure(c))
}

/// A body's 6×6 summed over its cables by 3×3 blocks: `tt`, `tr` (the lower-left block is its
/// transpose) and `rr`.
#[derive(Clone, Copy)]
pub(crate) struct Blocks {
    tt: Matrix3<f64>,
    tr: Matrix3<f64>,
    rr: Matrix3<f64>,
}

impl Blocks {
    pub(crate) fn zeros() -> Self {
        Self::new(Matrix3::zeros(), Matrix3::zeros())
    }

    fn new(tt: Matrix3<f64>, rr: Matrix3<f64>) -> Self {
        Blocks {
            tt,
            tr: Matrix3::zeros(),
            rr,
        }
    }

    /// Adds a cable end's symmetric 3×3 `k` at its attachment (offset `r` from the reference
    /// point): `Tᵀ k T` with `T = [I  −[r]×]` for a rigid body (`r` given), plus `extra` in
    /// the rotation block; the translation block alone for a point mass.
    ///
    /// With `C = k [r]×` (row `i` of it is `kᵢ × r`, `kᵢ` the rows of `k`) and `k` symmetric,
    /// `[r]× k = −Cᵀ`, so the blocks are `k`, `−C`, `−Cᵀ` and `Cᵀ [r]×` (row `i`: column `i`
    /// of `C` crossed with `r`).
    #[inline(always)]
    fn add(&mut self, k: &Matrix3<f64>, r: Option<Vector3<f64>>, extra: Option<Matrix3<f64>>) {
        self.tt += k;
        let Some(r) = r else { return };
        let c = Matrix3::from_rows(&[
            k.row(0).transpose().cross(&r).transpose(),
            k.row(1).transpose().cross(&r).transpose(),
            k.row(2).transpose().cross(&r).transpose(),
        ]);
        self.tr -= c;
        self.rr += Matrix3::from_rows(&[
            c.column(0).cross(&r).transpose(),
            c.column(1).cross(&r).transpose(),
            c.column(2).cross(&r).transpose(),
        ]);
        if let Some(x) = extra {
            self.rr += x;
        }
    }

    /// The symmetric 6×6 (the rotation block symmetrised: the geometric terms are symmetric
    /// only summed at a static equilibrium).
    pub(crate) fn finish(&self) -> M6 {
        let mut out = M6::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.tt);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.tr);
        out.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&self.tr.transpose());
        out.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&((self.rr + self.rr.transpose()) * 0.5));
        out
    }
}

/// Calls `f` with every cable's spec, result, end closure and attachment offset from the
/// reference point (for a rigid body). The closures are evaluated six cables at a time before
/// `f` sees them: independent, their square roots and logarithms overlap.
#[inline(always)]
fn for_each_end(
    system: &System,
    solution: &impl Posed,
    mut f: impl FnMut(&CableSpec, &CableResult, &Closure, Option<Vector3<f64>>),
) {
    let rigid = system.body.dof() == 6;
    for (specs, cables) in system.cables.chunks(6).zip(solution.cables().chunks(6)) {
        let mut ends = [None; 6];
        for (e, c) in ends.iter_mut().zip(cables) {
            *e = Some(end_closure(c));
        }
        for ((spec, c), end) in specs.iter().zip(cables).zip(ends.iter().flatten()) {
            let r = rigid.then(|| c.attachment_world_m - solution.pose().position_m);
            f(spec, c, end, r);
        }
    }
}

/// The geometric term of a cable's force `f` turning with the body: `−[f]×[r]×`.
fn geometric(c: &CableResult, r: &Vector3<f64>) -> Matrix3<f64> {
    let f =
        c.direction * c.cable.horizontal_tension_n + Vector3::z() * c.cable.vertical_force_body_n;
    -(f.cross_matrix() * r.cross_matrix())
}

/// Stiffness of the body at a solved pose as a 6×6 (for a point mass only the translation
/// block is filled); see the module's documentation for the order and units.
pub fn stiffness6(system: &System, solution: &impl Posed) -> M6 {
    let mut k = Blocks::zeros();
    for_each_end(system, solution, |spec, c, end, r| {
        k.add(&end_stiffness(spec, c, end), r, r.map(|r| geometric(c, &r)));
    });
    k.finish()
}

impl Blocks {
    /// [`stiffness6`]'s term of one cable, its end closure given (what `verdict::Judge`
    /// shares with the clearance): the same operations in the same order, so the same sum.
    #[inline(always)]
    pub(crate) fn add_end(
        &mut self,
        system: &System,
        solution: &impl Posed,
        spec: &CableSpec,
        c: &CableResult,
        end: &Closure,
    ) {
        let r = (system.body.dof() == 6).then(|| c.attachment_world_m - solution.pose().position_m);
        self.add(&end_stiffness(spec, c, end), r, r.map(|r| geometric(c, &r)));
    }
}

/// [`stiffness6`] and [`mass6`] together, each cable's end closure computed once (what the
/// modes need).
pub fn stiffness_mass6(system: &System, solution: &impl Posed) -> (M6, M6) {
    let mut k = Blocks::zeros();
    let mut m = body_mass(system, solution);
    for_each_end(system, solution, |spec, c, end, r| {
        // The effective flexibility once for both.
        let flex = effective_flexibility(spec, c, end);
        k.add(&end_stiffness_of(c, &flex), r, r.map(|r| geometric(c, &r)));
        m.add(&end_mass_of(system.gravity_m_s2, c, end, &flex), r, None);
    });
    (k.finish(), m.finish())
}

/// [`stiffness6`] as a `dof × dof` matrix (6×6 for a rigid body, 3×3 for a point mass).
pub fn body_stiffness(system: &System, solution: &impl Posed) -> DMatrix<f64> {
    let d = system.body.dof();
    let k = stiffness6(system, solution);
    DMatrix::from_fn(d, d, |i, j| k[(i, j)])
}

/// A Lobatto rule with end slopes on [−1, 1], exact for polynomials of degree 9 (as 6-point
/// Gauss–Lobatto is) with three interior nodes:
/// `∫ f ≈ a (f(−1) + f(1)) + b (f′(−1) − f′(1)) + c₀ f(0) + c₁ (f(−τ) + f(τ))`, `τ = 1/√3`,
/// `a = 19/105`, `b = 1/105`, `c₀ = 64/105`, `c₁ = 18/35` (from exactness on 1, ξ², …, ξ⁸).
/// The cable's mass integrand and its slope are known at both ends without a closure, so a
/// cable costs three. A test checks the integral against 400 trapezoids.
const END_WEIGHT: f64 = 19.0 / 105.0;
const END_SLOPE_WEIGHT: f64 = 1.0 / 105.0;
const INNER: [(f64, f64); 3] = [
    (-0.577_350_269_189_625_8, 18.0 / 35.0),
    (0.0, 64.0 / 105.0),
    (0.577_350_269_189_625_8, 18.0 / 35.0),
];

/// [`cable_mass`] from the cable's end closure.
#[inline]
fn end_mass(gravity_m_s2: f64, spec: &CableSpec, c: &CableResult, end: &Closure) -> Matrix3<f64> {
    end_mass_of(gravity_m_s2, c, end, &effective_flexibility(spec, c, end))
}

/// [`end_mass`] from the span's effective flexibility.
#[inline]
fn end_mass_of(
    gravity_m_s2: f64,
    c: &CableResult,
    end: &Closure,
    flex: &Flexibility,
) -> Matrix3<f64> {
    let cs = &c.cable;
    let (h, v, l0) = (
        cs.horizontal_tension_n,
        cs.vertical_force_body_n,
        cs.unstretched_length_m,
    );
    let rho = cs.params.weight_n_per_m / gravity_m_s2;
    let (fa, fb, fc) = flex.f;
    let Some(finv) = Matrix2::new(fa, fb, fb, fc).try_inverse() else {
        return Matrix3::identity() * (rho * l0 / 3.0);
    };
    // In the cable's frame (u, e_z | n): G = [I₂ − J(s) F⁻¹, 0; 0, 1 − x(s)/span], so
    // ∫ Gᵀ G ds is a 2×2 block in the cable's plane and a scalar across it. At s = 0 both are
    // 1 (the end's own move), at s = L0 both 0 with a zero slope (G(L0) = 0). Their slopes at
    // s = 0 come from J′(0) = ∂J/∂s (J(0) = 0): with c = 1/EA,
    //   ∂x_H/∂s = c + V²/T0³,  ∂x_V/∂s = −H V/T0³,  ∂z_V/∂s = c + H²/T0³,
    // (GᵀG)′(0) = −(F⁻¹ J′(0) + J′(0) F⁻¹) and (t²)′(0) = −2 x′(0)/span, x′(0) = H c + H/T0.
    let half = 0.5 * l0;
    let t0 = hyp(h, v);
    let inv_span = 1.0 / cs.span_m;
    // The interior closures first (independent: their square roots and logarithms overlap).
    let points: [Closure; 3] =
        INNER.map(|(xi, _)| closure_from(&cs.params, h, v, t0, half * (xi + 1.0)));
    let cc = cs.params.compliance();
    let it0 = 1.0 / t0;
    let it03 = it0 * it0 * it0;
    let jp = Matrix2::new(
        cc + v * v * it03,
        -h * v * it03,
        -h * v * it03,
        cc + h * h * it03,
    );
    // f′(ξ) = (L0/2) g′(s): the slope term is b (L0/2)² g′(0) (g′(L0) = 0).
    let ds = END_SLOPE_WEIGHT * half * half;
    let mut plane = Matrix2::identity() * (END_WEIGHT * half) - (finv * jp + jp * finv) * ds;
    let mut across = END_WEIGHT * half - 2.0 * (h * cc + h * it0) * inv_span * ds;
    for (cl, (_, wt)) in points.iter().zip(INNER) {
        let j = Matrix2::new(cl.dx[0], cl.dx[1], cl.dz[0], cl.dz[1]);
        let g = Matrix2::identity() - j * finv;
        let w = wt * half;
        plane += g.transpose() * g * w;
        let t = 1.0 - cl.x * inv_span;
        across += t * t * w;
    }
    if let Some((kappa, (gh, gv), lb)) = flex.backstay {
        // With a backstay the anchor end is fed through the pulley: G(L0) = I − F F_eff⁻¹
        // (the material there moves along the cable, −(1 + T/EA) g δL0) and its slope is
        // G′(L0) = −J′(L0) F_eff⁻¹, J′ at the anchor's tension; both enter the rule's L0 end.
        let f = Matrix2::new(end.dx[0], end.dx[1], end.dz[0], end.dz[1]);
        let g1 = Matrix2::identity() - f * finv;
        let v1 = v + cs.params.weight_n_per_m * l0;
        let it1 = 1.0 / hyp(h, v1);
        let it13 = it1 * it1 * it1;
        let jp1 = Matrix2::new(
            cc + v1 * v1 * it13,
            -h * v1 * it13,
            -h * v1 * it13,
            cc + h * h * it13,
        );
        let gp1 = -(jp1 * finv);
        plane += g1.transpose() * g1 * (END_WEIGHT * half)
            - (gp1.transpose() * g1 + g1.transpose() * gp1) * ds;
        // The backstay's own material moves along its length, from 0 at the winch to δL0 at
        // the pulley: kinetic energy ρ (L_b/3) δL0², δL0 = q·δP, q = −κ F_eff⁻¹ g.
        let q = -(finv * nalgebra::Vector2::new(gh, gv)) * kappa;
        plane += q * q.transpose() * (lb / 3.0);
    }
    in_cable_frame(
        c.direction,
        plane[(0, 0)] * rho,
        0.5 * (plane[(0, 1)] + plane[(1, 0)]) * rho,
        plane[(1, 1)] * rho,
        across * rho,
    )
}

/// The 3×3 mass a cable adds at its attachment when it follows its static shape as the end
/// moves (Rayleigh's quasi-static estimate): `∫ ρ G(s)ᵀ G(s) ds`, where `G(s) = ∂X(s)/∂P` maps
/// a move of the end to the move of the cable's point at arc length `s` (the sag changing with
/// it), `G(0) = I`, `G(L0) = 0` (with a backstay, `G(L0)` is the pulley feeding the span, and
/// the backstay's own axial motion is added: physics.md, "Cable mass in the modes").
pub fn cable_mass(system: &System, index: usize, solution: &impl Posed) -> Matrix3<f64> {
    let c = &solution.cables()[index];
    end_mass(
        system.gravity_m_s2,
        &system.cables[index],
        c,
        &end_closure(c),
    )
}

/// The body's own mass matrix: its mass in the translation block, its world inertia in the
/// rotation block.
fn body_mass(system: &System, solution: &impl Posed) -> Blocks {
    let inertia = match &system.body.inertia_kg_m2 {
        Some(ib) => {
            let r = solution.pose().orientation.to_rotation_matrix();
            r.matrix() * ib * r.matrix().transpose()
        }
        None => Matrix3::zeros(),
    };
    Blocks::new(Matrix3::identity() * system.body.mass_kg, inertia)
}

/// The body's mass matrix as a 6×6 (a point mass fills the translation block), with every
/// cable's quasi-static mass ([`cable_mass`]) at its attachment.
pub fn mass6(system: &System, solution: &impl Posed) -> M6 {
    let mut m = body_mass(system, solution);
    for_each_end(system, solution, |spec, c, end, r| {
        m.add(&end_mass(system.gravity_m_s2, spec, c, end), r, None);
    });
    m.finish()
}

/// [`mass6`] as a `dof × dof` matrix.
pub fn mass_matrix(system: &System, solution: &impl Posed) -> DMatrix<f64> {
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

/// Stability of a solved equilibrium (as [`crate::Solution::stability`]).
pub fn stability(system: &System, solution: &impl Posed) -> Stability {
    stability_scaled(
        &stiffness6(system, solution),
        length_scale_m(system),
        system.body.dof(),
    )
}

/// The stiffness with rotations expressed as displacements at `l` (all entries in N/m): the
/// `dof × dof` block of `S K S`, `S = diag(1, 1, 1, 1/l, 1/l, 1/l)`.
fn scaled(k: &M6, l: f64) -> M6 {
    let d = [1.0, 1.0, 1.0, 1.0 / l, 1.0 / l, 1.0 / l];
    if d[3].is_finite() && k.iter().all(|x| x.is_finite()) {
        // Entry by entry, `(s_i k_ij) s_j`: the products with the diagonal's zeros add exact
        // zeros, so this is bitwise the matrix product below (a test checks), without its
        // 2 × 216 multiplications.
        M6::from_fn(|i, j| d[i] * k[(i, j)] * d[j])
    } else {
        let s = M6::from_diagonal(&nalgebra::SVector::<f64, 6>::from(d));
        s * k * s
    }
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
        eigen_range(&to_rows(&ks))
    } else {
        eigen_range(&to_rows(&ks.fixed_view::<3, 3>(0, 0).into_owned()))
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

/// Smallest eigenvalue and largest |eigenvalue| of a symmetric matrix (its lower triangle).
fn eigen_range<const D: usize>(a: &[[f64; D]; D]) -> (f64, f64) {
    let eig = sym_eigen(a, false).values;
    (
        eig.iter().copied().fold(f64::INFINITY, f64::min),
        eig.iter().copied().fold(0.0f64, |m, x| m.max(x.abs())),
    )
}

/// A fixed-size matrix as row arrays (for [`sym_eigen`]).
fn to_rows<const D: usize>(a: &SMatrix<f64, D, D>) -> [[f64; D]; D] {
    std::array::from_fn(|i| std::array::from_fn(|j| a[(i, j)]))
}

/// `L⁻¹` of the Cholesky factor `M = L Lᵀ` (lower triangular); `None` unless every pivot is
/// positive (`M` positive definite; NaN fails too).
fn cholesky_inverse<const D: usize>(m: &[[f64; D]; D]) -> Option<[[f64; D]; D]> {
    let mut l = [[0.0; D]; D];
    let mut inv = [0.0; D];
    for j in 0..D {
        let mut s = m[j][j];
        for p in 0..j {
            s -= l[j][p] * l[j][p];
        }
        if !(s > 0.0 && s.is_finite()) {
            return None;
        }
        inv[j] = 1.0 / s.sqrt();
        for i in j + 1..D {
            let mut s = m[i][j];
            for p in 0..j {
                s -= l[i][p] * l[j][p];
            }
            l[i][j] = s * inv[j];
        }
    }
    // Forward substitution on the columns of I.
    let mut li = [[0.0; D]; D];
    for j in 0..D {
        li[j][j] = inv[j];
        for i in j + 1..D {
            let mut s = 0.0;
            for p in j..i {
                s += l[i][p] * li[p][j];
            }
            li[i][j] = -s * inv[i];
        }
    }
    Some(li)
}

/// The lower triangle of `A = L⁻¹ K L⁻ᵀ` (what [`sym_eigen`] reads): the symmetric form of
/// `K φ = ω² M φ`, `A y = ω² y` with `φ = L⁻ᵀ y`.
fn reduce<const D: usize>(k: &[[f64; D]; D], li: &[[f64; D]; D]) -> [[f64; D]; D] {
    // B = L⁻¹ K, then A[i][j] = Σ_p B[i][p] L⁻¹[j][p] for j ≤ i.
    let mut b = [[0.0; D]; D];
    for i in 0..D {
        for p in 0..=i {
            for j in 0..D {
                b[i][j] += li[i][p] * k[p][j];
            }
        }
    }
    let mut a = [[0.0; D]; D];
    for i in 0..D {
        for j in 0..=i {
            let mut s = 0.0;
            for p in 0..=j {
                s += b[i][p] * li[j][p];
            }
            a[i][j] = s;
        }
    }
    a
}

/// Degree of freedom names in the stiffness's order.
pub const DOF_NAMES: [&str; 6] = ["x", "y", "z", "rx", "ry", "rz"];

/// One natural mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency, Hz; `None` for a direction without restoring stiffness
    /// (`ω² ≤ 0`: [`Mode::unstable`]), never a made-up 0 Hz.
    pub frequency_hz: Option<f64>,
    /// `ω²`, 1/s² (negative for an unstable direction).
    pub eigenvalue_s2: f64,
    /// True when `ω² ≤ 0`: a displacement along this shape is not pulled back (the
    /// equilibrium is a saddle, or neutral, in this direction).
    pub unstable: bool,
    /// Mode shape (m and rad), unit length, its largest component positive.
    pub shape: Vec<f64>,
    /// Index of the degree of freedom with the largest share of the mode's kinetic energy.
    pub dominant: usize,
}

/// All `D` natural modes on fixed-size arrays (no allocation; [`Mode`] one by one from
/// [`ModeSet::to_modes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeSet<const D: usize> {
    /// `ω²` ascending, 1/s² (negative for an unstable direction).
    pub eigenvalues_s2: [f64; D],
    /// `shapes[k]`: the shape of mode `k` (m and rad), unit length, its largest component
    /// positive.
    pub shapes: [[f64; D]; D],
    /// `dominant[k]`: the degree of freedom with the largest share of mode `k`'s kinetic
    /// energy.
    pub dominant: [usize; D],
}

/// `f = √(ω²)/2π`; `None` for a non-positive (or not finite) `ω²`.
fn frequency_of(lam: f64) -> Option<f64> {
    (lam > 0.0 && lam.is_finite()).then(|| lam.sqrt() / (2.0 * std::f64::consts::PI))
}

impl<const D: usize> ModeSet<D> {
    /// The modes one by one, in ascending order.
    pub fn to_modes(&self) -> Vec<Mode> {
        (0..D)
            .map(|k| Mode {
                frequency_hz: frequency_of(self.eigenvalues_s2[k]),
                eigenvalue_s2: self.eigenvalues_s2[k],
                unstable: frequency_of(self.eigenvalues_s2[k]).is_none(),
                shape: self.shapes[k].to_vec(),
                dominant: self.dominant[k],
            })
            .collect()
    }
}

/// Natural modes in ascending order of `ω²` (`K φ = ω² M φ`, by Cholesky reduction to a
/// symmetric eigenproblem), for a rigid body (6×6) or a point mass (3×3). `K` and `M` must be
/// symmetric (as [`stiffness6`] and [`mass6`] are): the reduction keeps the lower triangle of
/// `L⁻¹ K L⁻ᵀ`. `None` if the mass matrix is not positive definite or the matrices are of
/// another size.
pub fn modes(k: &DMatrix<f64>, m: &DMatrix<f64>) -> Option<Vec<Mode>> {
    fn fixed<const D: usize>(a: &DMatrix<f64>) -> SMatrix<f64, D, D> {
        SMatrix::from_fn(|i, j| a[(i, j)])
    }
    match (k.shape(), m.shape()) {
        ((6, 6), (6, 6)) => Some(mode_set(&fixed::<6>(k), &fixed::<6>(m))?.to_modes()),
        ((3, 3), (3, 3)) => Some(mode_set(&fixed::<3>(k), &fixed::<3>(m))?.to_modes()),
        _ => None,
    }
}

/// [`modes`] on fixed-size matrices (the fast path; [`M6`] for a rigid body).
pub fn mode_set<const D: usize>(
    k: &SMatrix<f64, D, D>,
    m: &SMatrix<f64, D, D>,
) -> Option<ModeSet<D>> {
    let m = to_rows(m);
    let li = cholesky_inverse(&m)?;
    let eig = sym_eigen(&reduce(&to_rows(k), &li), true);
    let mut set = ModeSet {
        eigenvalues_s2: eig.values,
        shapes: [[0.0; D]; D],
        dominant: [0; D],
    };
    for (kk, y) in eig.vectors.iter().enumerate() {
        // φ = L⁻ᵀ y.
        let mut phi = [0.0; D];
        for (i, x) in phi.iter_mut().enumerate() {
            for p in i..D {
                *x += li[p][i] * y[p];
            }
        }
        // The degree of freedom with the largest share φ_i (M φ)_i of the kinetic energy
        // (the same for φ scaled), the largest component, the length.
        let (mut dominant, mut best_share) = (0, f64::NEG_INFINITY);
        let (mut big, mut big_abs) = (0, -1.0);
        let mut norm2 = 0.0;
        for i in 0..D {
            let mut mphi = 0.0;
            for j in 0..D {
                mphi += m[i][j] * phi[j];
            }
            let share = phi[i] * mphi;
            // The last of equal shares (as the old `max_by`), the first of equal components.
            let better = share >= best_share;
            dominant = if better { i } else { dominant };
            best_share = if better { share } else { best_share };
            let bigger = phi[i].abs() > big_abs;
            big = if bigger { i } else { big };
            big_abs = if bigger { phi[i].abs() } else { big_abs };
            norm2 += phi[i] * phi[i];
        }
        // Unit length, the largest component positive.
        let sign = if phi[big] < 0.0 { -1.0 } else { 1.0 };
        let scale = if norm2 > 0.0 {
            sign / norm2.sqrt()
        } else {
            sign
        };
        for x in &mut phi {
            *x *= scale;
        }
        set.dominant[kk] = dominant;
        set.shapes[kk] = phi;
    }
    Some(set)
}

/// Lowest natural frequency at a solved pose, Hz (`None` when some direction has no restoring
/// stiffness, or the mass matrix is singular): the smallest eigenvalue of `L⁻¹ K L⁻ᵀ`,
/// `M = L Lᵀ`, on fixed-size matrices.
pub fn lowest_frequency_hz(system: &System, solution: &impl Posed) -> Option<f64> {
    fn lowest<const D: usize>(k: &SMatrix<f64, D, D>, m: &SMatrix<f64, D, D>) -> Option<f64> {
        let li = cholesky_inverse(&to_rows(m))?;
        Some(eigen_range(&reduce(&to_rows(k), &li)).0)
    }
    let (k, m) = stiffness_mass6(system, solution);
    // The smallest ω² of K φ = ω² M φ.
    let lam = if system.body.dof() == 6 {
        lowest(&k, &m)
    } else {
        lowest(
            &k.fixed_view::<3, 3>(0, 0).into_owned(),
            &m.fixed_view::<3, 3>(0, 0).into_owned(),
        )
    };
    lam.and_then(frequency_of)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The entry-by-entry scaling is bitwise the product with the diagonal matrices.
    #[test]
    fn scaling_by_entries_is_the_matrix_product() {
        let mut x = 0.123_f64;
        for case in 0..2000 {
            let k = M6::from_fn(|_, _| {
                x = (x * 7919.0 + 0.377).fract();
                (x - 0.5) * 10f64.powi((case % 13) - 6)
            });
            let l = 0.5 + 20.0 * x;
            let s = M6::from_diagonal(&nalgebra::SVector::<f64, 6>::from([
                1.0,
                1.0,
                1.0,
                1.0 / l,
                1.0 / l,
                1.0 / l,
            ]));
            let want = s * k * s;
            let got = scaled(&k, l);
            for (a, b) in got.iter().zip(want.iter()) {
                assert_eq!(a.to_bits(), b.to_bits(), "case {case}");
            }
        }
    }
}
