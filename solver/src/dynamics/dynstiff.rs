//! Coupled cabin–cable modes by dynamic stiffness (physics.md, "Cable dynamics", "Modes by
//! dynamic stiffness"): each cable, linearised about the catenary, condensed onto its end as a
//! 3×3 function of `λ = ω²`, the cabin's 6×6 `D(λ) = Σ Tᵢᵀ Dᵢ(λ) Tᵢ + K_geom − λ M_cabin`,
//! the modes the `λ` where `D(λ)` is singular, counted with Wittrick–Williams.
//!
//! A static cable lies in the vertical plane through its ends, and so does its linearisation:
//! the in-plane motion (along the horizontal `u` and `e_z`, 2 dof per node) and the
//! out-of-plane motion (along `n`, 1 dof per node) decouple. Each plane is a chain of `N`
//! two-node elements along the unstretched length — per element the tangent of the lumped
//! model (`k e eᵀ + (T/ℓ)(I − e eᵀ)`, `k = EA/ΔL`, `T` the catenary's tension at the element's
//! middle, a backstay in series with the anchor element) and the *mixed* mass
//! `μΔL/12 [[5, 1], [1, 5]]` (the mean of the lumped and the consistent mass, whose
//! second-order dispersion errors cancel: a string's frequencies come out within
//! `(κΔ)⁴/480`) — eliminated from the anchor toward the cabin in `O(N)` per `λ`.
//!
//! The count (Wittrick–Williams, here exactly Sylvester's law of inertia for the assembled
//! chains and cabin): the number of eigenvalues below `λ` is the negative pivots of the chains'
//! eliminations (the cables' modes with the cabin held, `J₀`) plus the negative eigenvalues of
//! `D(λ)`. Between two poles the sorted eigenvalues of `D(λ)` fall monotonically
//! (`D′(λ) = −Φᵀ M Φ` is negative definite), so the `k`-th mode is the zero of the
//! `(k − J₀)`-th of them. Each step solves the linearised problem `D φ = δ (−D′) φ` at the
//! newest sample (Newton on the matrix: `λ + δ`, with the same inertia as `D`), refined by a
//! rational fit of the curve `φᵀDφ/φᵀφ` through the sample before, inside a bracket kept by
//! the count (bisection when the steps stop shrinking). The mode's kinetic energy is
//! `−vᵀ D′(λ) v`, the cabin's part `vᵀ M_cabin v`.

use nalgebra::{DMatrix, Matrix2, Matrix3, Matrix6, Vector2, Vector3, Vector6};

use crate::dynamics::build::{SEGMENTS_MAX, SEGMENTS_MIN, Segments};
use crate::dynamics::modes::{CoupledMode, ModesReport};
use crate::error::{FieldPath, Result, SolverError};
use crate::mechanics::body::Posed;
use crate::mechanics::eigen::sym_eigen;
use crate::system::System;

/// The approximations behind the modes by dynamic stiffness, as the answers state them.
pub const APPROXIMATIONS: [&str; 4] = [
    "modes of the coupled cabin–cable system linearised about the catenary model's static \
     equilibrium; undamped",
    "each cable discretised along its unstretched length into two-node elements: the lumped \
     model's tangent (axial EA/ΔL, the tension T/ℓ across it, T the catenary's at the \
     element's middle) and the mixed mass (the mean of the lumped and the consistent mass); no \
     bending or torsional stiffness, no air drag or added mass",
    "a backstay is a massless spring in series with the anchor element",
    "the cables condensed onto the cabin as a function of ω² (dynamic stiffness, in-plane and \
     out-of-plane apart); the modes where the cabin's 6×6 is singular, counted with \
     Wittrick–Williams",
];

/// One element of a cable's chain.
#[derive(Debug, Clone, Copy)]
struct Element {
    /// In-plane tangent stiffness (coordinates `u`, `z`), N/m.
    k_in: Matrix2<f64>,
    /// Out-of-plane stiffness `T/ℓ`, N/m.
    k_out: f64,
    /// Mass `μ ΔL`, kg.
    mass: f64,
}

/// One cable, ready to be condensed at any `λ`.
#[derive(Debug, Clone)]
struct Chain {
    /// Body side first.
    el: Vec<Element>,
    /// `[u, e_z, n]`: the cable's frame (columns).
    frame: Matrix3<f64>,
    /// The attachment's offset from the centre of mass, world (zero for a point mass).
    r: Vector3<f64>,
    /// Per node `j` (0 the end, `N − 1` the last interior one), what the elimination needs at
    /// every `λ`, formed once.
    nodes: Vec<NodeData>,
    /// With the frame's columns lifted to the cabin, `F = Tᵀ f = [f; r × f]` (`[f; 0]` for a
    /// point mass), the end's `d` (cable frame) enters `D` as `Σ d_ab F_a F_bᵀ`: the packed lower
    /// triangles of `F_u F_uᵀ`, `F_u F_zᵀ + F_z F_uᵀ`, `F_z F_zᵀ` and `F_n F_nᵀ`, the
    /// weights of `d00`, `d01`, `d11` and `d22`.
    outer: [[f64; 21]; 4],
}

/// One node of a chain and the element towards the anchor (`j → j + 1`), symmetric 2×2s as
/// `[s00, s01, s11]`.
#[derive(Debug, Clone, Copy)]
struct NodeData {
    /// In-plane stiffness on the node (its two elements), out-of-plane, and its mass.
    a_in: [f64; 3],
    a_out: f64,
    m: f64,
    /// The element towards the anchor: in-plane, out-of-plane stiffness and the mass's
    /// off-diagonal `μΔL/12`.
    k_in: [f64; 3],
    k_out: f64,
    mo: f64,
}

/// Diagonal and off-diagonal weights of the element mass: `(5/12, 1/12)` mixed.
const MASS_DIAG: f64 = 5.0 / 12.0;
const MASS_OFF: f64 = 1.0 / 12.0;

/// One cable's elimination at one `λ`, for the pole search (symmetric 2×2s as
/// `[s00, s01, s11]`; the end itself is condensed by [`condense_lanes`]).
#[derive(Debug, Clone, Copy)]
struct Condensed {
    /// Negative pivots of the elimination (the cable's modes below `λ`, its end held), in
    /// plane and out of it.
    neg_in: usize,
    neg_out: usize,
    /// Node 1's pivot (in plane a 2×2) and its derivative: it turns singular at the cable's
    /// modes with its end held.
    p1_in: ([f64; 3], [f64; 3]),
    p1_out: (f64, f64),
}

/// Negative eigenvalues of a symmetric 2×2 with determinant `det`.
fn negatives2(s: &[f64; 3], det: f64) -> usize {
    if det < 0.0 {
        1
    } else if s[0] + s[2] < 0.0 {
        2
    } else {
        0
    }
}

impl Chain {
    /// The per-node data of the elements `el` (body side first).
    fn node_data(el: &[Element]) -> Vec<NodeData> {
        let sym = |k: &Matrix2<f64>| [k[(0, 0)], 0.5 * (k[(0, 1)] + k[(1, 0)]), k[(1, 1)]];
        (0..el.len())
            .map(|j| {
                let e = &el[j];
                let k = sym(&e.k_in);
                let (mut a_in, mut a_out, mut m) = (k, e.k_out, MASS_DIAG * e.mass);
                if j > 0 {
                    let p = &el[j - 1];
                    let kp = sym(&p.k_in);
                    for (a, b) in a_in.iter_mut().zip(kp) {
                        *a += b;
                    }
                    a_out += p.k_out;
                    m += MASS_DIAG * p.mass;
                }
                NodeData {
                    a_in,
                    a_out,
                    m,
                    k_in: k,
                    k_out: e.k_out,
                    mo: MASS_OFF * e.mass,
                }
            })
            .collect()
    }

    /// The elimination's counts and node 1's pivot at `lambda` (the end's stiffness as
    /// [`condense_lanes`] forms it).
    #[inline]
    fn condense(&self, lambda: f64) -> Option<Condensed> {
        let n = self.nodes.len();
        // S_j = A_j − C_j S_{j+1}⁻¹ C_j from the last interior node (n − 1) to the end node 0
        // (node n, the anchor, is fixed); in-plane 2×2 blocks, out-of-plane scalars, each with
        // its λ-derivative. With `C` symmetric and `Y = C S⁻¹`: `C S⁻¹ C = Y C` and
        // `S′_j = −m I + m_o (Y + Yᵀ) + Y S′_{j+1} Yᵀ` (`C′ = −m_o I`).
        let (mut neg_in, mut neg_out) = (0, 0);
        let mut p1_in = ([0.0; 3], [0.0; 3]);
        let mut p1_out = (0.0, 0.0);
        // Node j + 1's S⁻¹ and S′ (in plane), 1/s and s′ (out of plane).
        let (mut x, mut dx, mut xo, mut dxo) = ([0.0; 3], [0.0; 3], 0.0, 0.0);
        for j in (0..n).rev() {
            if j == 0 {
                // The end node itself: not needed.
                return Some(Condensed {
                    neg_in,
                    neg_out,
                    p1_in,
                    p1_out,
                });
            }
            let nd = &self.nodes[j];
            let lm = lambda * nd.m;
            let mut s = [nd.a_in[0] - lm, nd.a_in[1], nd.a_in[2] - lm];
            let mut ds = [-nd.m, 0.0, -nd.m];
            let mut so = nd.a_out - lm;
            let mut dso = -nd.m;
            if j + 1 < n {
                let mo = nd.mo;
                let lmo = lambda * mo;
                let c = [-nd.k_in[0] - lmo, -nd.k_in[1], -nd.k_in[2] - lmo];
                let y00 = c[0] * x[0] + c[1] * x[1];
                let y01 = c[0] * x[1] + c[1] * x[2];
                let y10 = c[1] * x[0] + c[2] * x[1];
                let y11 = c[1] * x[1] + c[2] * x[2];
                s[0] -= y00 * c[0] + y01 * c[1];
                s[1] -= y00 * c[1] + y01 * c[2];
                s[2] -= y10 * c[1] + y11 * c[2];
                let z00 = y00 * dx[0] + y01 * dx[1];
                let z01 = y00 * dx[1] + y01 * dx[2];
                let z10 = y10 * dx[0] + y11 * dx[1];
                let z11 = y10 * dx[1] + y11 * dx[2];
                ds[0] += 2.0 * mo * y00 + z00 * y00 + z01 * y01;
                ds[1] += mo * (y01 + y10) + z00 * y10 + z01 * y11;
                ds[2] += 2.0 * mo * y11 + z10 * y10 + z11 * y11;
                let co = -nd.k_out - lmo;
                let yo = co * xo;
                so -= yo * co;
                dso += 2.0 * mo * yo + yo * yo * dxo;
            }
            if j == 1 {
                p1_in = (s, ds);
                p1_out = (so, dso);
            }
            let det = s[0] * s[2] - s[1] * s[1];
            neg_in += negatives2(&s, det);
            neg_out += usize::from(so < 0.0);
            if so == 0.0 || det == 0.0 || !det.is_finite() {
                return None;
            }
            let inv = 1.0 / det;
            x = [s[2] * inv, -s[1] * inv, s[0] * inv];
            dx = ds;
            xo = 1.0 / so;
            dxo = dso;
        }
        None
    }

    /// Adds the condensed end `w` (`d00`, `d01`, `d11`, `d22`) lifted to the cabin to `d` and
    /// its derivative `dw` to `dd` (packed lower triangles).
    #[inline]
    fn add_lifted(&self, w: [f64; 4], dw: [f64; 4], d: &mut [f64; 21], dd: &mut [f64; 21]) {
        let [o0, o1, o2, o3] = &self.outer;
        for i in 0..21 {
            d[i] += w[0] * o0[i] + w[1] * o1[i] + w[2] * o2[i] + w[3] * o3[i];
            dd[i] += dw[0] * o0[i] + dw[1] * o1[i] + dw[2] * o2[i] + dw[3] * o3[i];
        }
    }
}

/// Chains condensed side by side in [`evaluate`](DynamicStiffness::evaluate): each chain's
/// elimination is one long dependency chain (a division per node), so several at once keep
/// the processor busy.
const LANES: usize = 6;

/// One node of up to [`LANES`] chains side by side (a lane per chain), as [`NodeData`]. A
/// chain shorter than the group's longest is padded on the anchor side with nodes of unit
/// stiffness, no mass and no coupling, and its last interior node's coupling (to the fixed
/// anchor) is zero: the padding changes none of its numbers. Lanes without a chain are all
/// padding.
#[derive(Debug, Clone, Copy)]
struct LaneNode {
    a_in: [[f64; LANES]; 3],
    a_out: [f64; LANES],
    m: [f64; LANES],
    k_in: [[f64; LANES]; 3],
    k_out: [f64; LANES],
    mo: [f64; LANES],
}

/// The ends of a group's chains at one `λ`, per lane.
#[derive(Debug, Clone, Copy)]
struct LaneEnds {
    d_in: [[f64; LANES]; 3],
    dd_in: [[f64; LANES]; 3],
    d_out: [f64; LANES],
    dd_out: [f64; LANES],
    /// Negative pivots, in plane and out of it together.
    neg: [usize; LANES],
}

/// The lanes of the chains `chains` (at most [`LANES`]).
fn lane_nodes(chains: &[Chain]) -> Vec<LaneNode> {
    let n = chains.iter().map(|c| c.nodes.len()).max().unwrap_or(0);
    (0..n)
        .map(|j| {
            let mut ln = LaneNode {
                a_in: [[1.0; LANES], [0.0; LANES], [1.0; LANES]],
                a_out: [1.0; LANES],
                m: [0.0; LANES],
                k_in: [[0.0; LANES]; 3],
                k_out: [0.0; LANES],
                mo: [0.0; LANES],
            };
            for (l, ch) in chains.iter().enumerate() {
                let Some(nd) = ch.nodes.get(j) else {
                    continue;
                };
                for r in 0..3 {
                    ln.a_in[r][l] = nd.a_in[r];
                }
                ln.a_out[l] = nd.a_out;
                ln.m[l] = nd.m;
                if j + 1 < ch.nodes.len() {
                    for r in 0..3 {
                        ln.k_in[r][l] = nd.k_in[r];
                    }
                    ln.k_out[l] = nd.k_out;
                    ln.mo[l] = nd.mo;
                }
            }
            ln
        })
        .collect()
}

/// [`Chain::condense`] of every lane of `nodes` at once, the same arithmetic lane by lane
/// (`None` when any meets an exactly singular pivot).
#[inline]
fn condense_lanes(nodes: &[LaneNode], lambda: f64) -> Option<LaneEnds> {
    let n = nodes.len();
    let mut neg = [0usize; LANES];
    let mut bad = false;
    let mut x = [[0.0; LANES]; 3];
    let mut dx = [[0.0; LANES]; 3];
    let mut xo = [0.0; LANES];
    let mut dxo = [0.0; LANES];
    for j in (0..n).rev() {
        let nd = &nodes[j];
        let mut s = [[0.0; LANES]; 3];
        let mut ds = [[0.0; LANES]; 3];
        let mut so = [0.0; LANES];
        let mut dso = [0.0; LANES];
        for l in 0..LANES {
            let lm = lambda * nd.m[l];
            s[0][l] = nd.a_in[0][l] - lm;
            s[1][l] = nd.a_in[1][l];
            s[2][l] = nd.a_in[2][l] - lm;
            ds[0][l] = -nd.m[l];
            ds[1][l] = 0.0;
            ds[2][l] = -nd.m[l];
            so[l] = nd.a_out[l] - lm;
            dso[l] = -nd.m[l];
        }
        if j + 1 < n {
            for l in 0..LANES {
                let mo = nd.mo[l];
                let lmo = lambda * mo;
                let c = [-nd.k_in[0][l] - lmo, -nd.k_in[1][l], -nd.k_in[2][l] - lmo];
                let xl = [x[0][l], x[1][l], x[2][l]];
                let dxl = [dx[0][l], dx[1][l], dx[2][l]];
                let y00 = c[0] * xl[0] + c[1] * xl[1];
                let y01 = c[0] * xl[1] + c[1] * xl[2];
                let y10 = c[1] * xl[0] + c[2] * xl[1];
                let y11 = c[1] * xl[1] + c[2] * xl[2];
                s[0][l] -= y00 * c[0] + y01 * c[1];
                s[1][l] -= y00 * c[1] + y01 * c[2];
                s[2][l] -= y10 * c[1] + y11 * c[2];
                let z00 = y00 * dxl[0] + y01 * dxl[1];
                let z01 = y00 * dxl[1] + y01 * dxl[2];
                let z10 = y10 * dxl[0] + y11 * dxl[1];
                let z11 = y10 * dxl[1] + y11 * dxl[2];
                ds[0][l] += 2.0 * mo * y00 + z00 * y00 + z01 * y01;
                ds[1][l] += mo * (y01 + y10) + z00 * y10 + z01 * y11;
                ds[2][l] += 2.0 * mo * y11 + z10 * y10 + z11 * y11;
                let co = -nd.k_out[l] - lmo;
                let yo = co * xo[l];
                so[l] -= yo * co;
                dso[l] += 2.0 * mo * yo + yo * yo * dxo[l];
            }
        }
        if j == 0 {
            return (!bad).then_some(LaneEnds {
                d_in: s,
                dd_in: ds,
                d_out: so,
                dd_out: dso,
                neg,
            });
        }
        for l in 0..LANES {
            let sl = [s[0][l], s[1][l], s[2][l]];
            let det = sl[0] * sl[2] - sl[1] * sl[1];
            neg[l] += negatives2(&sl, det) + usize::from(so[l] < 0.0);
            bad |= so[l] == 0.0 || det == 0.0 || !det.is_finite();
            let inv = 1.0 / det;
            x[0][l] = sl[2] * inv;
            x[1][l] = -sl[1] * inv;
            x[2][l] = sl[0] * inv;
            xo[l] = 1.0 / so[l];
        }
        dx = ds;
        dxo = dso;
    }
    None
}

/// Index of `(i, j)`, `j ≤ i`, in a packed lower triangle of a 6×6.
const fn packed(i: usize, j: usize) -> usize {
    i * (i + 1) / 2 + j
}

/// The cabin's system: every cable's chain, the cabin's own mass and the geometric stiffness.
#[derive(Debug, Clone)]
pub struct DynamicStiffness {
    chains: Vec<Chain>,
    /// The chains in groups of [`LANES`], side by side.
    lanes: Vec<Vec<LaneNode>>,
    /// The cabin's own 6×6 mass (for a point mass the rotation block is zero).
    cabin: Matrix6<f64>,
    /// `−Σ [fᵢ]× [rᵢ]×`, symmetrised (the moments' turn).
    geometric: Matrix6<f64>,
    rigid: bool,
}

/// `D(λ)` and what goes with it.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// `λ`, 1/s².
    pub lambda: f64,
    /// `D(λ)` (for a point mass the rotation block is the identity).
    pub d: Matrix6<f64>,
    /// `D′(λ)` (negative definite; zero in a point mass's rotation block).
    pub dd: Matrix6<f64>,
    /// The cables' modes below `λ` with the cabin held (`J₀`).
    pub j0: usize,
    /// Eigenvalues `δ` of the linearised problem `D(λ) φ = δ (−D′(λ)) φ`, ascending: as many
    /// negative as `D(λ)` has negative eigenvalues (Sylvester), and `λ + δ` Newton's estimates
    /// of the roots near `λ`.
    pub mu: Vector6<f64>,
    /// Their vectors `φ` (columns, same order), normalised to `φᵀ(−D′)φ = 1`.
    pub v: Matrix6<f64>,
    /// [`Evaluation::count`], counted once.
    below: usize,
}

impl Evaluation {
    /// The Wittrick–Williams count: eigenvalues below `λ`.
    pub fn count(&self) -> usize {
        self.below
    }
}

/// The lower eigenvalue of the symmetric 2×2 `[s00, s01, s11]` and its unit eigenvector.
fn lowest2(s: &[f64; 3]) -> (f64, [f64; 2]) {
    let half = 0.5 * (s[0] - s[2]);
    let rad = half.hypot(s[1]);
    let sigma = 0.5 * (s[0] + s[2]) - rad;
    // (s − σ I) v = 0: v ∝ (s01, σ − s00) or (σ − s11, s01), the better conditioned.
    let (a, b) = if half <= 0.0 {
        (rad - half, -s[1])
    } else {
        (-s[1], rad + half)
    };
    let norm = a.hypot(b);
    if norm > 0.0 {
        (sigma, [a / norm, b / norm])
    } else {
        (sigma, [1.0, 0.0])
    }
}

/// Elements per cable for the mixed-mass chain: a string's frequencies up to
/// `max_frequency_hz` within `tolerance` need `(κΔ)⁴/480 ≤ tolerance`.
pub fn element_count(rule: Segments, l0: f64, t_min: f64, mu: f64) -> usize {
    let n = match rule {
        Segments::Fixed(n) => n,
        Segments::Converged {
            max_frequency_hz,
            tolerance,
        } => {
            let c = (t_min.max(1.0) / mu).sqrt();
            let d = (480.0 * tolerance).powf(0.25) * c
                / (2.0 * std::f64::consts::PI * max_frequency_hz);
            (l0 / d).ceil() as usize
        }
    };
    n.clamp(SEGMENTS_MIN, SEGMENTS_MAX)
}

impl DynamicStiffness {
    /// The system at the catenary equilibrium `solution` (every cable elastic).
    pub fn new(system: &System, solution: &impl Posed, rule: Segments) -> Result<Self> {
        let g = system.gravity_m_s2;
        let rigid = system.body.dof() == 6 && system.body.inertia_kg_m2.is_some();
        let pose = solution.pose();
        let mut chains = Vec::with_capacity(system.cables.len());
        let mut geometric = Matrix6::zeros();
        for (i, (spec, c)) in system.cables.iter().zip(solution.cables()).enumerate() {
            let Some(ea) = spec.params.ea_n else {
                return Err(SolverError::invalid(
                    FieldPath::new("system").key("cables").at(i).key("ea_n"),
                    "the dynamic model needs an elastic cable: give ea_n",
                ));
            };
            let w = spec.params.weight_n_per_m;
            let mu = w / g;
            let cs = &c.cable;
            let (h, v) = (cs.horizontal_tension_n, cs.vertical_force_body_n);
            let l0 = cs.unstretched_length_m;
            let n = element_count(rule, l0, cs.tension_min_n(), mu);
            let dl = l0 / n as f64;
            let mut prev = Vector2::zeros();
            let mut el = Vec::with_capacity(n);
            for k in 0..n {
                let (x, z) =
                    crate::mechanics::cable::point_at(&spec.params, h, v, dl * (k + 1) as f64);
                let next = Vector2::new(x, z);
                let chord = next - prev;
                prev = next;
                let ell = chord.norm();
                if !(ell > 0.0 && ell.is_finite()) {
                    return Err(SolverError::NoConvergence {
                        reason: format!("cable {i}: a degenerate element in the dynamic model"),
                        iterations: 0,
                        residual: 0.0,
                    });
                }
                let e = chord / ell;
                let s_mid = dl * (k as f64 + 0.5);
                let t = (h * h + (v + w * s_mid).powi(2)).sqrt();
                let last = k + 1 == n;
                let ka = match (last, spec.backstay_length_m) {
                    (true, Some(lb)) => ea / (dl + lb),
                    _ => ea / dl,
                };
                let ee = e * e.transpose();
                el.push(Element {
                    k_in: ee * ka + (Matrix2::identity() - ee) * (t / ell),
                    k_out: t / ell,
                    mass: mu * dl,
                });
            }
            let u = c.direction;
            let nrm = u.cross(&Vector3::z());
            let frame = Matrix3::from_columns(&[u, Vector3::z(), nrm]);
            let r = if rigid {
                c.attachment_world_m - pose.position_m
            } else {
                Vector3::zeros()
            };
            if rigid {
                let f = u * h + Vector3::z() * v;
                let kg = -(f.cross_matrix() * r.cross_matrix());
                let mut b = geometric.fixed_view_mut::<3, 3>(3, 3);
                b += (kg + kg.transpose()) * 0.5;
            }
            let [fu, fz, fnr] = [u, Vector3::z(), nrm].map(|f| {
                let m = r.cross(&f);
                [f[0], f[1], f[2], m[0], m[1], m[2]]
            });
            let mut outer = [[0.0; 21]; 4];
            for i in 0..6 {
                for j in 0..=i {
                    let k = packed(i, j);
                    outer[0][k] = fu[i] * fu[j];
                    outer[1][k] = fu[i] * fz[j] + fz[i] * fu[j];
                    outer[2][k] = fz[i] * fz[j];
                    outer[3][k] = fnr[i] * fnr[j];
                }
            }
            let nodes = Chain::node_data(&el);
            chains.push(Chain {
                el,
                frame,
                r,
                nodes,
                outer,
            });
        }
        let mut cabin = Matrix6::zeros();
        cabin
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(Matrix3::identity() * system.body.mass_kg));
        if let (true, Some(ib)) = (rigid, &system.body.inertia_kg_m2) {
            let rot = pose.orientation.to_rotation_matrix();
            cabin
                .fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(rot.matrix() * ib * rot.matrix().transpose()));
        }
        let lanes = chains.chunks(LANES).map(lane_nodes).collect();
        Ok(DynamicStiffness {
            chains,
            lanes,
            cabin,
            geometric,
            rigid,
        })
    }

    /// Elements of each cable.
    pub fn elements(&self) -> Vec<usize> {
        self.chains.iter().map(|c| c.el.len()).collect()
    }

    /// Degrees of freedom of the discretised model: 3 per interior node, the end nodes ride on
    /// the cabin (3 or 6 dof).
    pub fn dof(&self) -> usize {
        (if self.rigid { 6 } else { 3 })
            + self
                .chains
                .iter()
                .map(|c| 3 * (c.el.len() - 1))
                .sum::<usize>()
    }

    /// The discretised model's stiffness and mass as dense matrices (the cabin's 6 dof, or 3
    /// for a point mass, first; then every cable's interior nodes, 3 world coordinates each):
    /// for checks of the condensation and the count against a dense eigensolver.
    pub fn assemble(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let nb = if self.rigid { 6 } else { 3 };
        let n = self.dof();
        let mut k = DMatrix::zeros(n, n);
        let mut m = DMatrix::zeros(n, n);
        k.view_mut((0, 0), (nb, nb))
            .copy_from(&self.geometric.view((0, 0), (nb, nb)));
        m.view_mut((0, 0), (nb, nb))
            .copy_from(&self.cabin.view((0, 0), (nb, nb)));
        let mut base = nb;
        for ch in &self.chains {
            let ne = ch.el.len();
            // World 3×3 blocks of an element's stiffness.
            let block = |e: &Element| {
                let mut local = Matrix3::zeros();
                local.fixed_view_mut::<2, 2>(0, 0).copy_from(&e.k_in);
                local[(2, 2)] = e.k_out;
                ch.frame * local * ch.frame.transpose()
            };
            // Node j's map to the model's dof: node 0 rides on the cabin (`T = [I −[r]×]`),
            // node ne is fixed.
            let t = {
                let mut t = DMatrix::zeros(3, nb);
                t.view_mut((0, 0), (3, 3)).fill_with_identity();
                if self.rigid {
                    t.view_mut((0, 3), (3, 3))
                        .copy_from(&(-ch.r.cross_matrix()));
                }
                t
            };
            let rows = |j: usize| base + 3 * (j - 1);
            for (idx, e) in ch.el.iter().enumerate() {
                let kb = block(e);
                let (a, b) = (idx, idx + 1);
                let md = MASS_DIAG * e.mass;
                let mo = MASS_OFF * e.mass;
                // [[K, −K], [−K, K]] and μΔ [[5, 1], [1, 5]]/12 on nodes a, b.
                let pairs = [
                    (a, a, 1.0, md),
                    (a, b, -1.0, mo),
                    (b, a, -1.0, mo),
                    (b, b, 1.0, md),
                ];
                for (p, q, sk, sm) in pairs {
                    if p == ne || q == ne {
                        continue;
                    }
                    let kp = DMatrix::from_fn(3, 3, |r, c| sk * kb[(r, c)]);
                    let mp = DMatrix::identity(3, 3) * sm;
                    let tp = if p == 0 {
                        t.clone()
                    } else {
                        DMatrix::identity(3, 3)
                    };
                    let tq = if q == 0 {
                        t.clone()
                    } else {
                        DMatrix::identity(3, 3)
                    };
                    let (rp, rq) = (
                        if p == 0 { 0 } else { rows(p) },
                        if q == 0 { 0 } else { rows(q) },
                    );
                    let kk = tp.transpose() * &kp * &tq;
                    let mm = tp.transpose() * &mp * &tq;
                    let mut kv = k.view_mut((rp, rq), (kk.nrows(), kk.ncols()));
                    kv += &kk;
                    let mut mv = m.view_mut((rp, rq), (mm.nrows(), mm.ncols()));
                    mv += &mm;
                }
            }
            base += 3 * (ne - 1);
        }
        (k, m)
    }

    /// `D(λ)`, `D′(λ)` and the count at `λ` (`None` when an elimination meets an exactly
    /// singular pivot).
    pub fn evaluate(&self, lambda: f64) -> Option<Evaluation> {
        // Packed lower triangles, accumulated on plain arrays.
        let mut dp = [0.0; 21];
        let mut ddp = [0.0; 21];
        for i in 0..6 {
            for j in 0..=i {
                dp[packed(i, j)] = self.geometric[(i, j)] - lambda * self.cabin[(i, j)];
                ddp[packed(i, j)] = -self.cabin[(i, j)];
            }
        }
        let mut j0 = 0;
        for (group, nodes) in self.chains.chunks(LANES).zip(&self.lanes) {
            let ends = condense_lanes(nodes, lambda)?;
            for (l, ch) in group.iter().enumerate() {
                j0 += ends.neg[l];
                ch.add_lifted(
                    [
                        ends.d_in[0][l],
                        ends.d_in[1][l],
                        ends.d_in[2][l],
                        ends.d_out[l],
                    ],
                    [
                        ends.dd_in[0][l],
                        ends.dd_in[1][l],
                        ends.dd_in[2][l],
                        ends.dd_out[l],
                    ],
                    &mut dp,
                    &mut ddp,
                );
            }
        }
        let mut d = [[0.0; 6]; 6];
        let mut dd = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..=i {
                d[i][j] = dp[packed(i, j)];
                dd[i][j] = ddp[packed(i, j)];
            }
        }
        if !self.rigid {
            for (i, row) in d.iter_mut().enumerate().skip(3) {
                row[..i].fill(0.0);
                row[i] = 1.0;
            }
        }
        for i in 0..6 {
            for j in 0..i {
                d[j][i] = d[i][j];
                dd[j][i] = dd[i][j];
            }
        }
        if !d.iter().flatten().all(|x| x.is_finite()) || !dd.iter().flatten().all(|x| x.is_finite())
        {
            return None;
        }
        let (mu, v) = linearised(&d, &dd, self.rigid).unwrap_or_else(|| by_eigen(&d, &dd));
        let below = j0 + mu.iter().filter(|m| **m < 0.0).count();
        Some(Evaluation {
            below,
            lambda,
            d: Matrix6::from_fn(|r, c| d[r][c]),
            dd: Matrix6::from_fn(|r, c| dd[r][c]),
            j0,
            mu,
            v,
        })
    }

    /// The mode's description from the cabin's part `b` of its shape at `lambda`.
    fn describe(&self, lambda: f64, b: Option<(&Vector6<f64>, &Matrix6<f64>)>) -> CoupledMode {
        let frequency_hz = (lambda > 0.0 && lambda.is_finite())
            .then(|| lambda.sqrt() / (2.0 * std::f64::consts::PI));
        let Some((b, dd)) = b else {
            return CoupledMode {
                eigenvalue_s2: lambda,
                frequency_hz,
                body_shape: [0.0; 6],
                dominant: 0,
                cable_energy_share: 1.0,
            };
        };
        let mut b = *b;
        if !self.rigid {
            b.fixed_rows_mut::<3>(3).fill(0.0);
        }
        let total = -b.dot(&(dd * b));
        let mb = self.cabin * b;
        let body_ke = b.dot(&mb);
        let share = if total > 0.0 {
            (1.0 - body_ke / total).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut dominant = 0;
        let mut best = f64::NEG_INFINITY;
        for i in 0..6 {
            let s = b[i] * mb[i];
            if s > best {
                best = s;
                dominant = i;
            }
        }
        let big = b
            .iter()
            .fold(0.0f64, |acc, v| if v.abs() > acc.abs() { *v } else { acc });
        let body_shape: [f64; 6] = if big != 0.0 {
            std::array::from_fn(|i| b[i] / big)
        } else {
            [0.0; 6]
        };
        CoupledMode {
            eigenvalue_s2: lambda,
            frequency_hz,
            body_shape,
            dominant,
            cable_energy_share: share,
        }
    }

    /// The lowest `count` modes (fewer when the model has fewer), with the count just above the
    /// highest (the report's `iterations` are the evaluations of `D(λ)`).
    pub fn modes(&self, count: usize) -> Option<(Vec<CoupledMode>, ModesReport)> {
        let dof = self.dof();
        let count = count.min(dof - if self.rigid { 0 } else { 3 });
        let mut evals = 0usize;
        // Every evaluation so far: the brackets of the next roots.
        let mut samples: Vec<Evaluation> = Vec::with_capacity(16 * count + 16);
        let mut eval = |l: f64, samples: &mut Vec<Evaluation>| -> Option<usize> {
            evals += 1;
            samples.push(self.evaluate(l)?);

            Some(samples.len() - 1)
        };
        // A lower bound: no eigenvalue below it.
        let mut lo0 = 0.0;
        let mut i0 = eval(0.0, &mut samples)?;
        let mut tries = 0;
        while samples[i0].count() > 0 {
            lo0 = if lo0 == 0.0 { -1e-3 } else { lo0 * 10.0 };
            i0 = eval(lo0, &mut samples)?;
            tries += 1;
            if tries > 12 {
                return None;
            }
        }
        let mut modes: Vec<CoupledMode> = Vec::with_capacity(count);
        // The poles found so far (cables' modes with the cabin held).
        let mut poles: Vec<f64> = Vec::new();
        // The count just above the highest mode so far (its probe's).
        let mut sturm_count = samples[i0].count();
        let mut retries = 0usize;
        while modes.len() < count {
            let k = modes.len() + 1;
            let root = self.find_root(k, &mut samples, &mut poles, &mut eval)?;
            let (lambda, at_pole) = match root {
                Root::Pole(p) => (p, true),
                Root::Curve(l) => (l, false),
            };
            // Every mode at this root (a multiple eigenvalue: to 1e-9), counted just above it:
            // by a sample already there when one counts the root (the last step's, or the
            // pole's upper side), else by a probe; for the highest root always by the probe
            // (its count is the report's).
            let near = 1e-9 * lambda.abs().max(1e-9);
            let above_root = (modes.len() + 1 < count)
                .then(|| {
                    (0..samples.len())
                        .filter(|&i| {
                            let e = &samples[i];
                            e.lambda >= lambda && e.lambda - lambda <= near && e.count() >= k
                        })
                        .max_by(|&a, &b| samples[a].lambda.total_cmp(&samples[b].lambda))
                })
                .flatten();
            let ip = match above_root {
                Some(i) => i,
                None => eval(lambda + near, &mut samples)?,
            };
            if samples[ip].count() < k {
                // The count just above does not hold the root: not converged yet (the probe
                // is the bracket's new lower end).
                retries += 1;
                if retries > 50 {
                    return None;
                }
                continue;
            }
            let probe = &samples[ip];
            sturm_count = probe.count();
            let above = probe.count().max(k);
            let m = above + 1 - k;
            let negative = probe.count() - probe.j0;
            for i in 0..m.min(count - modes.len()) {
                let idx = (negative + i).checked_sub(m);
                modes.push(match (at_pole, idx) {
                    (false, Some(idx)) if idx < 6 => {
                        let b = probe.v.column(idx).into_owned();
                        self.describe(lambda, Some((&b, &probe.dd)))
                    }
                    _ => self.describe(lambda, None),
                });
            }
        }
        Some((
            modes,
            ModesReport {
                iterations: evals,
                dof,
                sturm_count,
            },
        ))
    }

    /// The `k`-th eigenvalue (1-based) given `samples` (one of them with fewer than `k`
    /// eigenvalues below it).
    ///
    /// The curve: `φ(λ) = μ_{k − J₀(λ)}(λ)`, the eigenvalue of `D(λ)` whose zero is the root.
    /// It is continuous across a pole where `D` keeps its rank (the eigenvalue that dives to
    /// `−∞` below the pole comes back from `+∞` above it as the highest one, and `J₀` grows by
    /// one), so the iteration needs no pole unless the root sits at one. Each step fits
    /// `a + b/(p − λ)` to the curve's value and slope at the newest sample and its value at the
    /// one before (a pole `p` it finds itself; a straight line, Newton's step, when the samples
    /// show none), inside the bracket kept by the count.
    fn find_root(
        &self,
        k: usize,
        samples: &mut Vec<Evaluation>,
        poles: &mut Vec<f64>,
        eval: &mut impl FnMut(f64, &mut Vec<Evaluation>) -> Option<usize>,
    ) -> Option<Root> {
        let mut last: Option<usize> = None;
        // The sample the step to `last` was predicted from (none after a bisection).
        let mut before: Option<usize> = None;
        let mut prev_step = f64::INFINITY;
        let mut slow = 0usize;
        for _ in 0..200 {
            // The bracket: the highest sample below the root, the lowest at or above it.
            let mut lo: Option<usize> = None;
            let mut hi: Option<usize> = None;
            for (i, e) in samples.iter().enumerate() {
                if e.count() < k {
                    if lo.is_none_or(|j| e.lambda > samples[j].lambda) {
                        lo = Some(i);
                    }
                } else if hi.is_none_or(|j| e.lambda < samples[j].lambda) {
                    hi = Some(i);
                }
            }
            let lo = lo?;
            let (l_lo, j0_lo) = (samples[lo].lambda, samples[lo].j0);
            let l_hi = hi.map_or(f64::INFINITY, |h| samples[h].lambda);
            if hi.is_some() && hi_width_done(l_lo, l_hi) {
                return Some(Root::Curve(l_hi));
            }
            let from = last.filter(|&i| i == lo || Some(i) == hi).unwrap_or(lo);
            // From the newest sample in the bracket, else from its lower end; the second point
            // of the fit the sample the step came from, else the bracket's other end.
            let mut cand = None;
            let mut origin = from;
            for start in [from, lo] {
                let Some((f1, s1)) = curve(&samples[start], k) else {
                    continue;
                };
                let x1 = samples[start].lambda;
                let other = if start == lo { hi } else { Some(lo) };
                let mut x = x1 - f1 / s1;
                let prior = before.filter(|_| start == from);
                // A bracket that ends just below a pole found before: the curve as a line plus
                // that pole, through value and slope at `x1` and the value at the end.
                let at_pole = hi.and_then(|h| {
                    let l = samples[h].lambda;
                    let p = poles
                        .iter()
                        .copied()
                        .find(|&p| p >= l && p - l <= 1e-8 * p.abs().max(1e-9) && x1 < l)?;
                    let (f2, _) = curve(&samples[h], k)?;
                    pole_root(x1, f1, s1, l, f2, p).filter(|&r| r > l_lo && r < l_hi)
                });
                let seconds = if let Some(r) = at_pole {
                    x = r;
                    [None, None]
                } else {
                    [prior, other.filter(|_| prior.is_none())]
                };
                for b in seconds.into_iter().flatten() {
                    let Some((f2, _)) = curve(&samples[b], k) else {
                        continue;
                    };
                    if let Some(r) = rational_root(x1, f1, s1, samples[b].lambda, f2)
                        && r > l_lo
                        && r < l_hi
                    {
                        x = r;
                        break;
                    }
                }
                let step = (x - x1).abs();
                let scale = x1.abs().max(1e-9);
                if x > l_lo && x <= l_hi {
                    // Converged: the step itself, or the error it leaves (the steps shrinking
                    // quadratically, ten times over, after a step already within 1e-4), below
                    // the roots' precision (the probe just above then confirms it).
                    let prior = before
                        .filter(|_| start == from)
                        .map(|b| (x1 - samples[b].lambda).abs());
                    let tiny = step <= 1e-10 * scale
                        || prior.is_some_and(|p| {
                            p <= 1e-4 * scale
                                && step < 1e-2 * p
                                && 10.0 * step * (step / p).powi(2) <= 1e-13 * scale
                        });
                    if tiny {
                        return Some(Root::Curve(x));
                    }
                }
                if x > l_lo && x < l_hi {
                    cand = Some(x);
                    origin = start;
                    break;
                }
            }
            // Steps that stop shrinking (not yet converging fast): bisect, and look for a pole
            // in the bracket (the root may sit at one).
            if let Some(x) = cand {
                let step = (x - samples[origin].lambda).abs();
                if step > 0.5 * prev_step && l_hi.is_finite() {
                    slow += 1;
                    if slow >= 2 {
                        cand = None;
                        slow = 0;
                    }
                } else {
                    slow = 0;
                }
                prev_step = step;
            }
            if cand.is_none()
                && let Some(h) = hi
                && samples[h].j0 != j0_lo
                && !poles.iter().any(|&p| p > l_lo && p < l_hi)
            {
                // A pole (a cable's mode with the cabin held) in between: find it, and count
                // on either side of it.
                let p = self.lowest_pole(l_lo, l_hi)?;
                poles.push(p);
                let eps = 1e-9 * p.abs().max(1e-9);
                if !(p - eps > l_lo && p + eps < l_hi) {
                    // Not inside the bracket (the search met its end): bisect instead.
                    before = None;
                    last = Some(eval(0.5 * (l_lo + l_hi), samples)?);
                    continue;
                }
                let b = eval((p - eps).max(l_lo), samples)?;
                let a = eval((p + eps).min(l_hi), samples)?;
                if samples[b].count() < k && samples[a].count() >= k {
                    return Some(Root::Pole(p));
                }
                last = None;
                before = None;
                continue;
            }
            let x = match cand {
                Some(x) => {
                    before = Some(origin);
                    x
                }
                None => {
                    before = None;
                    if l_hi.is_finite() {
                        0.5 * (l_lo + l_hi)
                    } else {
                        2.0 * l_lo.abs().max(1e-3) + l_lo.abs()
                    }
                }
            };
            last = Some(eval(x, samples)?);
        }
        None
    }

    /// The lowest `λ` in `(a, b)` at which a cable's count with its end held grows (one of
    /// the cables' counts differs between `a` and `b`): Newton on node 1's pivot (the last
    /// eliminated before the end, which turns singular there), bracketed by the count.
    fn lowest_pole(&self, a: f64, b: f64) -> Option<f64> {
        let mut best = f64::INFINITY;
        for ch in &self.chains {
            let (Some(ca), Some(cb)) = (ch.condense(a), ch.condense(b)) else {
                continue;
            };
            for plane in 0..2 {
                let (na, nb) = if plane == 0 {
                    (ca.neg_in, cb.neg_in)
                } else {
                    (ca.neg_out, cb.neg_out)
                };
                if nb == na {
                    continue;
                }
                let (mut lo, mut hi) = (a, b.min(best));
                if hi < b {
                    // Only a pole below the lowest found so far matters.
                    let Some(ch_hi) = ch.condense(hi) else {
                        continue;
                    };
                    let n_hi = if plane == 0 {
                        ch_hi.neg_in
                    } else {
                        ch_hi.neg_out
                    };
                    if n_hi == na {
                        continue;
                    }
                }
                let mut x = a;
                for _ in 0..100 {
                    // Exactly singular at the pole itself: x is it.
                    let Some(c) = ch.condense(x) else {
                        break;
                    };
                    let (n, sigma, slope) = if plane == 0 {
                        let (s, ds) = c.p1_in;
                        let (sigma, v) = lowest2(&s);
                        let slope = v[0] * (ds[0] * v[0] + ds[1] * v[1])
                            + v[1] * (ds[1] * v[0] + ds[2] * v[1]);
                        (c.neg_in, sigma, slope)
                    } else {
                        (c.neg_out, c.p1_out.0, c.p1_out.1)
                    };
                    if n > na {
                        hi = x;
                    } else {
                        lo = x;
                    }
                    let mut next = x - sigma / slope;
                    if !(next > lo && next < hi && next.is_finite()) {
                        next = 0.5 * (lo + hi);
                    }
                    if (next - x).abs() <= 1e-14 * x.abs().max(1e-9)
                        || hi - lo <= 1e-14 * hi.abs().max(1e-9)
                    {
                        x = next;
                        break;
                    }
                    x = next;
                }
                best = best.min(x);
            }
        }
        best.is_finite().then_some(best)
    }
}

/// The eigenvalues `δ` (ascending) and vectors of `D(λ) φ = δ (−D′(λ)) φ`, the linearised
/// problem at `λ`: `λ + δ` are Newton's estimates of the roots near `λ`, taken on the matrix
/// rather than on each eigenvalue of `D` (two of which may nearly cross); by Sylvester's law
/// of inertia as many `δ` as eigenvalues of `D` are negative. For a point mass the rotation
/// block (identity in `D`) is given the identity in `−D′` too.
fn linearised(
    d: &[[f64; 6]; 6],
    dd: &[[f64; 6]; 6],
    rigid: bool,
) -> Option<(Vector6<f64>, Matrix6<f64>)> {
    // Cholesky of B = −D′ = L Lᵀ (lower triangles).
    let mut l = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..=i {
            let b = if !rigid && i >= 3 {
                f64::from(u8::from(i == j))
            } else {
                -dd[i][j]
            };
            let mut sum = b;
            for k in 0..j {
                sum -= l[i][k] * l[j][k];
            }
            if i == j {
                if sum.is_nan() || sum <= 0.0 {
                    return None;
                }
                l[i][i] = sum.sqrt();
            } else {
                l[i][j] = sum / l[j][j];
            }
        }
    }
    // C = L⁻¹ D L⁻ᵀ: W = L⁻¹ D (forward substitution on each column), then C = W L⁻ᵀ.
    let mut w = *d;
    for col in 0..6 {
        for i in 0..6 {
            let mut sum = w[i][col];
            for k in 0..i {
                sum -= l[i][k] * w[k][col];
            }
            w[i][col] = sum / l[i][i];
        }
    }
    let mut c = [[0.0; 6]; 6];
    for row in 0..6 {
        for i in 0..6 {
            let mut sum = w[row][i];
            for k in 0..i {
                sum -= l[i][k] * c[row][k];
            }
            c[row][i] = sum / l[i][i];
        }
    }
    let eig = sym_eigen(&c, true);
    // φ = L⁻ᵀ y (back substitution).
    let mut v = Matrix6::zeros();
    for (col, y) in eig.vectors.iter().enumerate() {
        let mut phi = [0.0; 6];
        for i in (0..6).rev() {
            let mut sum = y[i];
            for k in i + 1..6 {
                sum -= l[k][i] * phi[k];
            }
            phi[i] = sum / l[i][i];
        }
        for (i, p) in phi.iter().enumerate() {
            v[(i, col)] = *p;
        }
    }
    Some((Vector6::from(eig.values), v))
}

/// What [`linearised`] gives, from the eigenpairs `(μ, w)` of `D` alone: `δ = μ/s` and
/// `φ = w/√s` with `s = −wᵀD′w`, in the order of `μ` (when `−D′`, huge in a pole's direction
/// and rounded, fails its Cholesky factorisation).
fn by_eigen(d: &[[f64; 6]; 6], dd: &[[f64; 6]; 6]) -> (Vector6<f64>, Matrix6<f64>) {
    let eig = sym_eigen(d, true);
    let mut mu = Vector6::from(eig.values);
    let mut v = Matrix6::zeros();
    for (c, w) in eig.vectors.iter().enumerate() {
        let mut s = 0.0;
        for i in 0..6 {
            for j in 0..6 {
                s -= w[i] * dd[i][j] * w[j];
            }
        }
        let (scale, div) = if s > 0.0 && s.is_finite() {
            (1.0 / s.sqrt(), s)
        } else {
            (1.0, 1.0)
        };
        mu[c] /= div;
        for i in 0..6 {
            v[(i, c)] = w[i] * scale;
        }
    }
    (mu, v)
}

/// The curve whose zero is the `k`-th root at the sample `e`: its value and slope (`None`
/// when `D(λ)` there has no such eigenvalue, or it does not fall).
fn curve(e: &Evaluation, k: usize) -> Option<(f64, f64)> {
    if k <= e.j0 || k - e.j0 > 6 {
        return None;
    }
    let c = k - e.j0 - 1;
    // `φ` is normalised to `φᵀ(−D′)φ = 1`: `φᵀDφ/φᵀφ = δ/|φ|²` is the Rayleigh quotient of
    // `D` (it dives to −∞ at a pole, where `δ` itself would go to zero), its slope
    // `φᵀD′φ/φᵀφ = −1/|φ|²`, and Newton's step on it `δ`.
    let n2 = e.v.column(c).norm_squared();
    (n2 > 0.0 && e.mu[c].is_finite()).then(|| (e.mu[c] / n2, -1.0 / n2))
}

/// The zero of `a + b/(p − λ)` through value `f1` and slope `s1` at `x1` and value `f2` at
/// `x2` (`None` when the samples show no such curve, or its zero is beyond its pole).
fn rational_root(x1: f64, f1: f64, s1: f64, x2: f64, f2: f64) -> Option<f64> {
    // With u = p − λ: b = s1 u1², and f2 − f1 = b (1/u2 − 1/u1) gives u1 = Δ d / (Δ − s1 d).
    let d = x2 - x1;
    let delta = f2 - f1;
    let den = delta - s1 * d;
    if d == 0.0 || den == 0.0 {
        return None;
    }
    let u1 = delta * d / den;
    let b = s1 * u1 * u1;
    let a = f1 - b / u1;
    if a == 0.0 || !u1.is_finite() {
        return None;
    }
    let p = x1 + u1;
    let x = p + b / a;
    // The zero on the samples' side of the pole.
    let same_side = (x1 < p) == (x < p);
    (x.is_finite() && same_side).then_some(x)
}

/// The zero below the pole `p` of `a + c (λ − x1) + b/(p − λ)` through value `f1` and slope
/// `s1` at `x1` and value `f2` at `x2` (both below `p`).
fn pole_root(x1: f64, f1: f64, s1: f64, x2: f64, f2: f64, p: f64) -> Option<f64> {
    let (u1, u2, d) = (p - x1, p - x2, x2 - x1);
    let den = 1.0 / u2 - 1.0 / u1 - d / (u1 * u1);
    if !(u1 > 0.0 && u2 > 0.0 && den != 0.0) {
        return None;
    }
    let b = (f2 - f1 - s1 * d) / den;
    let c = s1 - b / (u1 * u1);
    let a = f1 - b / u1;
    // (a + c t)(u1 − t) + b = 0 with t = λ − x1: c t² + (a − c u1) t − (a u1 + b) = 0, the
    // root with 0 < t < u1 nearest x1.
    let (qa, qb, qc) = (c, a - c * u1, -(a * u1 + b));
    let roots: [f64; 2] = if qa.abs() <= 1e-300 {
        [-qc / qb, f64::NAN]
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (qb + qb.signum() * disc.sqrt());
        [q / qa, qc / q]
    };
    roots
        .into_iter()
        .filter(|t| t.is_finite() && *t > 0.0 && *t < u1)
        .min_by(f64::total_cmp)
        .map(|t| x1 + t)
}

/// Whether a bracket is narrower than the precision the roots are given to.
fn hi_width_done(lo: f64, hi: f64) -> bool {
    hi - lo <= 1e-12 * hi.abs().max(1e-9)
}

/// Where a root lies.
enum Root {
    /// At a pole of `D(λ)`: modes of the cables in which the cabin does not move.
    Pole(f64),
    /// A zero of one of `D(λ)`'s eigenvalues.
    Curve(f64),
}

/// The lowest `count` coupled modes of `system` at the catenary equilibrium `solution`, by
/// dynamic stiffness; also the elements of each cable.
pub fn modes_by_dynamic_stiffness(
    system: &System,
    solution: &impl Posed,
    count: usize,
    rule: Segments,
) -> Result<(Vec<CoupledMode>, ModesReport, Vec<usize>)> {
    let ds = DynamicStiffness::new(system, solution, rule)?;
    let (modes, report) = ds.modes(count).ok_or_else(|| SolverError::NoConvergence {
        reason: "the dynamic-stiffness modes did not converge".into(),
        residual: 0.0,
        iterations: 200,
    })?;
    Ok((modes, report, ds.elements()))
}
