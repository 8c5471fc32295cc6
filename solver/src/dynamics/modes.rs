//! Natural modes of the linearised lumped model about its static equilibrium: `K φ = ω² M φ`
//! with `K` the tangent stiffness of every segment (axial and geometric) and the body's, `M` the
//! node masses and the body's mass matrix. Found by subspace iteration with the arrow's
//! `O(nodes)` solve (`(K − σ M)⁻¹ M` on a block of vectors, Rayleigh–Ritz on the block), and
//! checked by the Sturm count (the number of eigenvalues below the highest one reported must
//! equal the number reported).

use nalgebra::{DMatrix, Matrix3, Matrix6, Vector3, Vector6};

use crate::dynamics::arrow::{Arrow, ArrowVec, Factor, multiply};
use crate::dynamics::lumped::{Lumped, TangentCoefficients};

/// One mode of the coupled cabin–cable system.
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledMode {
    /// `ω²`, 1/s² (negative: unstable).
    pub eigenvalue_s2: f64,
    /// Frequency, Hz (`None` for `ω² ≤ 0`).
    pub frequency_hz: Option<f64>,
    /// The cabin's part of the shape (x, y, z in m, rx, ry, rz in rad), scaled so that its
    /// largest component is +1 … or all zero when the cabin does not move.
    pub body_shape: [f64; 6],
    /// The cabin's degree of freedom with the largest share of the cabin's kinetic energy (0,
    /// `x`, when the cabin does not move at all).
    pub dominant: usize,
    /// Share of the mode's kinetic energy in the cables (0 … 1).
    pub cable_energy_share: f64,
}

/// What the subspace iteration reports besides the modes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModesReport {
    /// Iterations of the subspace iteration.
    pub iterations: usize,
    /// Degrees of freedom of the model.
    pub dof: usize,
    /// The Sturm count just above the highest mode reported: the number of modes when none was
    /// missed (one more when the highest reported is one of an equal pair, its twin cut off).
    pub sturm_count: usize,
}

/// The stiffness and mass of `model` at its current configuration (which should be an
/// equilibrium: [`crate::dynamics::integrate::settle`]) as arrows; the stiffness's body block
/// symmetrised, a point mass's rotation pinned (unit stiffness, zero mass).
pub fn stiffness_and_mass(model: &Lumped) -> (Arrow, Arrow) {
    let cfg = model.config();
    let mut k = Arrow::default();
    let mut m = Arrow::default();
    model.evaluate(
        &cfg,
        false,
        Some((
            TangentCoefficients {
                cm: 0.0,
                ck: 1.0,
                cc: 0.0,
            },
            &mut k,
        )),
    );
    model.evaluate(
        &cfg,
        false,
        Some((
            TangentCoefficients {
                cm: 1.0,
                ck: 0.0,
                cc: 0.0,
            },
            &mut m,
        )),
    );
    k.body = 0.5 * (k.body + k.body.transpose());
    if !model.rigid() {
        for i in 3..6 {
            for j in 0..6 {
                k.body[(i, j)] = 0.0;
                k.body[(j, i)] = 0.0;
                m.body[(i, j)] = 0.0;
                m.body[(j, i)] = 0.0;
            }
            k.body[(i, i)] = 1.0;
        }
    }
    (k, m)
}

/// `a − λ b` for arrows of one shape.
fn shifted(k: &Arrow, m: &Arrow, lambda: f64) -> Arrow {
    let mut s = k.clone();
    s.body -= m.body * lambda;
    for (sc, mc) in s.chains.iter_mut().zip(&m.chains) {
        for (d, md) in sc.diag.iter_mut().zip(&mc.diag) {
            *d -= md * lambda;
        }
        for (o, mo) in sc.off.iter_mut().zip(&mc.off) {
            *o -= mo * lambda;
        }
        sc.couple -= mc.couple * lambda;
    }
    s
}

/// Number of eigenvalues of `K φ = λ M φ` below `lambda` (`None` if `K − λ M` is singular).
pub fn sturm_count(k: &Arrow, m: &Arrow, lambda: f64) -> Option<usize> {
    Factor::new(&shifted(k, m, lambda), true).map(|f| f.negative)
}

/// A deterministic pseudo-random vector (a linear congruential generator, so that the same
/// model gives the same iteration on every platform).
fn start_vector(shape: &ArrowVec, seed: u64) -> ArrowVec {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1);
    let mut next = || {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) - 0.5
    };
    let mut v = shape.clone();
    for i in 0..6 {
        v.body[i] = next();
    }
    for ns in &mut v.nodes {
        for x in ns {
            *x = Vector3::new(next(), next(), next());
        }
    }
    v
}

/// The lowest `count` modes of `model` at its current configuration.
pub fn coupled_modes(model: &Lumped, count: usize) -> Option<(Vec<CoupledMode>, ModesReport)> {
    let (k, m) = stiffness_and_mass(model);
    let dof = 6 + k.chains.iter().map(|c| 3 * c.diag.len()).sum::<usize>();
    let count = count.min(dof.saturating_sub(if model.rigid() { 0 } else { 3 }));
    if count == 0 {
        return Some((
            Vec::new(),
            ModesReport {
                iterations: 0,
                dof,
                sturm_count: 0,
            },
        ));
    }
    // Shift below the lowest eigenvalue: a negative σ with no eigenvalue below it.
    let mut sigma = -1e-3;
    let mut tries = 0;
    while sturm_count(&k, &m, sigma)? > 0 {
        sigma *= 10.0;
        tries += 1;
        if tries > 12 {
            return None;
        }
    }
    let op = Factor::new(&shifted(&k, &m, sigma), false)?;
    let p = (count + 8).min(dof);
    let shape = ArrowVec::zeros_like(&k);
    let mut x: Vec<ArrowVec> = (0..p).map(|i| start_vector(&shape, i as u64)).collect();
    let mut values = vec![f64::INFINITY; p];
    let mut iterations = 0;
    let mut ritz: Vec<ArrowVec> = Vec::new();
    while iterations < 300 {
        iterations += 1;
        // Y = (K − σ M)⁻¹ M X, so K Y = M X + σ M Y: the projections need no product with K.
        let mx: Vec<ArrowVec> = x.iter().map(|xi| multiply(&m, xi)).collect();
        let y: Vec<ArrowVec> = mx.iter().map(|b| op.solve(&k, b)).collect::<Option<_>>()?;
        let my: Vec<ArrowVec> = y.iter().map(|yi| multiply(&m, yi)).collect();
        let mut mr = DMatrix::zeros(p, p);
        let mut kr = DMatrix::zeros(p, p);
        for i in 0..p {
            for j in 0..=i {
                let mij = y[i].dot(&my[j]);
                let kij = 0.5 * (y[i].dot(&mx[j]) + y[j].dot(&mx[i])) + sigma * mij;
                mr[(i, j)] = mij;
                mr[(j, i)] = mij;
                kr[(i, j)] = kij;
                kr[(j, i)] = kij;
            }
        }
        let l = mr.clone().cholesky()?;
        let linv = l.l().try_inverse()?;
        let a = &linv * &kr * linv.transpose();
        let a = 0.5 * (&a + a.transpose());
        let eig = a.symmetric_eigen();
        let mut order: Vec<usize> = (0..p).collect();
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        let coeffs = linv.transpose() * &eig.eigenvectors;
        let mut new_x = Vec::with_capacity(p);
        let mut new_values = Vec::with_capacity(p);
        for &o in &order {
            let mut v = shape.clone();
            for (i, yi) in y.iter().enumerate() {
                v.axpy(coeffs[(i, o)], yi);
            }
            new_x.push(v);
            new_values.push(eig.eigenvalues[o]);
        }
        let change = (0..count)
            .map(|i| ((new_values[i] - values[i]) / new_values[i].abs().max(1e-12)).abs())
            .fold(0.0f64, f64::max);
        x = new_x;
        values = new_values;
        if change < 1e-11 {
            ritz = x[..count].to_vec();
            break;
        }
    }
    if ritz.is_empty() {
        return None;
    }
    let top = values[count - 1];
    let sturm = sturm_count(&k, &m, top * (1.0 + 1e-7) + 1e-12)?;
    let cabin = cabin_mass(model);
    let modes = ritz
        .iter()
        .zip(&values)
        .map(|(phi, &lam)| describe(model, &m, &cabin, phi, lam))
        .collect();
    Some((
        modes,
        ModesReport {
            iterations,
            dof,
            sturm_count: sturm,
        },
    ))
}

/// The cabin's own 6×6 mass (no cable material).
fn cabin_mass(model: &Lumped) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * model.mass));
    if let Some(ib) = &model.inertia {
        let r = model.body.q.to_rotation_matrix();
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(r.matrix() * ib * r.matrix().transpose()));
    }
    m
}

fn describe(
    model: &Lumped,
    m: &Arrow,
    cabin: &Matrix6<f64>,
    phi: &ArrowVec,
    lam: f64,
) -> CoupledMode {
    let total = phi.dot(&multiply(m, phi));
    let b: Vector6<f64> = if model.rigid() {
        phi.body
    } else {
        let mut v = phi.body;
        v.fixed_rows_mut::<3>(3).fill(0.0);
        v
    };
    let mb = cabin * b;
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
    let shape: [f64; 6] = if big != 0.0 {
        std::array::from_fn(|i| b[i] / big)
    } else {
        [0.0; 6]
    };
    CoupledMode {
        eigenvalue_s2: lam,
        frequency_hz: (lam > 0.0 && lam.is_finite())
            .then(|| lam.sqrt() / (2.0 * std::f64::consts::PI)),
        body_shape: shape,
        dominant,
        cable_energy_share: share,
    }
}
