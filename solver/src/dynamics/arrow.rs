//! The linear systems of the lumped-mass model: one 6×6 block for the body, and per cable a
//! block-tridiagonal chain of 3×3 node blocks whose first node couples to the body (an
//! "arrowhead" of chains). Solved in `O(nodes)` by eliminating each chain from its anchor end
//! toward the body (block Thomas), then the body's 6×6 Schur complement; the same elimination
//! counts the negative pivots, which by Sylvester's law of inertia is the number of eigenvalues
//! of `K − λ M` below `λ` (the Sturm count the modes use).

use nalgebra::{Matrix3, Matrix3x6, Matrix6, Vector3, Vector6};

/// One cable's chain: `diag[j]` the block of interior node `j` (0 = next to the body),
/// `off[j]` the block `(j, j + 1)` (its transpose is `(j + 1, j)`), `couple` the block
/// `(node 0, body)` (its transpose is `(body, node 0)`).
#[derive(Debug, Clone, Default)]
pub struct Chain {
    /// Node blocks.
    pub diag: Vec<Matrix3<f64>>,
    /// Couplings between consecutive nodes.
    pub off: Vec<Matrix3<f64>>,
    /// Coupling of the first node to the body.
    pub couple: Matrix3x6<f64>,
}

impl Chain {
    /// Resizes to `n` nodes, zeroed.
    pub fn reset(&mut self, n: usize) {
        self.diag.clear();
        self.diag.resize(n, Matrix3::zeros());
        self.off.clear();
        self.off.resize(n.saturating_sub(1), Matrix3::zeros());
        self.couple = Matrix3x6::zeros();
    }
}

/// The whole system: the body block and the chains.
#[derive(Debug, Clone, Default)]
pub struct Arrow {
    /// The body's 6×6 block.
    pub body: Matrix6<f64>,
    /// One chain per cable.
    pub chains: Vec<Chain>,
}

/// A right-hand side (or solution) in the arrow's layout.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ArrowVec {
    /// The body's six components.
    pub body: Vector6<f64>,
    /// Per cable, per node.
    pub nodes: Vec<Vec<Vector3<f64>>>,
}

impl ArrowVec {
    /// A zero vector shaped like `arrow`.
    pub fn zeros_like(arrow: &Arrow) -> Self {
        ArrowVec {
            body: Vector6::zeros(),
            nodes: arrow
                .chains
                .iter()
                .map(|c| vec![Vector3::zeros(); c.diag.len()])
                .collect(),
        }
    }
    /// `Σ aᵢ bᵢ`.
    pub fn dot(&self, other: &ArrowVec) -> f64 {
        let mut s = self.body.dot(&other.body);
        for (a, b) in self.nodes.iter().zip(&other.nodes) {
            for (x, y) in a.iter().zip(b) {
                s += x.dot(y);
            }
        }
        s
    }
    /// `self += f · other`.
    pub fn axpy(&mut self, f: f64, other: &ArrowVec) {
        self.body += other.body * f;
        for (a, b) in self.nodes.iter_mut().zip(&other.nodes) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y * f;
            }
        }
    }
    /// `self *= f`.
    pub fn scale(&mut self, f: f64) {
        self.body *= f;
        for a in &mut self.nodes {
            for x in a {
                *x *= f;
            }
        }
    }
    /// Largest absolute component.
    pub fn max_abs(&self) -> f64 {
        let mut m = self.body.amax();
        for a in &self.nodes {
            for x in a {
                m = m.max(x.amax());
            }
        }
        m
    }
}

/// The elimination of an [`Arrow`]: the chains' Schur blocks (inverted) and the body's LU.
#[derive(Debug, Clone, Default)]
pub struct Factor {
    /// Per cable, per node: the inverse of the node's Schur block.
    inv: Vec<Vec<Matrix3<f64>>>,
    /// The body's Schur complement, LU-factorised.
    body: Option<nalgebra::LU<f64, nalgebra::U6, nalgebra::U6>>,
    /// Negative pivots met (the inertia count; meaningful for a symmetric arrow).
    pub negative: usize,
    /// `coupleᵀ S₀⁻¹` per cable (reused by the solves).
    reduce: Vec<Matrix6x3>,
}

type Matrix6x3 = nalgebra::Matrix6x3<f64>;

/// Number of negative eigenvalues of a symmetric 3×3 (by the signs of its `LDLᵀ` pivots; a
/// zero pivot counts as positive, its neighbours decide).
fn negative3(s: &Matrix3<f64>) -> usize {
    let d0 = s[(0, 0)];
    if d0 == 0.0 {
        // Rare: fall back on the eigenvalues.
        return s
            .symmetric_eigenvalues()
            .iter()
            .filter(|&&e| e < 0.0)
            .count();
    }
    let l10 = s[(1, 0)] / d0;
    let l20 = s[(2, 0)] / d0;
    let d1 = s[(1, 1)] - l10 * s[(1, 0)];
    if d1 == 0.0 {
        return s
            .symmetric_eigenvalues()
            .iter()
            .filter(|&&e| e < 0.0)
            .count();
    }
    let l21 = (s[(2, 1)] - l20 * s[(1, 0)]) / d1;
    let d2 = s[(2, 2)] - l20 * s[(2, 0)] - l21 * l21 * d1;
    [d0, d1, d2].iter().filter(|&&d| d < 0.0).count()
}

/// Number of negative eigenvalues of a symmetric 6×6 (its lower triangle is read).
fn negative6(a: &Matrix6<f64>) -> usize {
    let s = 0.5 * (a + a.transpose());
    s.symmetric_eigenvalues()
        .iter()
        .filter(|&&e| e < 0.0)
        .count()
}

impl Factor {
    /// Eliminates `arrow`; `None` when a block is singular. With `count`, the negative pivots
    /// are counted (the arrow must then be symmetric).
    pub fn new(arrow: &Arrow, count: bool) -> Option<Factor> {
        let mut f = Factor::default();
        f.refactor(arrow, count)?;
        Some(f)
    }

    /// [`Factor::new`] into an existing factor (no allocation once sized).
    pub fn refactor(&mut self, arrow: &Arrow, count: bool) -> Option<()> {
        self.negative = 0;
        self.inv.resize(arrow.chains.len(), Vec::new());
        self.reduce.resize(arrow.chains.len(), Matrix6x3::zeros());
        let mut body = arrow.body;
        for (c, chain) in arrow.chains.iter().enumerate() {
            let n = chain.diag.len();
            let inv = &mut self.inv[c];
            inv.clear();
            inv.resize(n, Matrix3::zeros());
            if n == 0 {
                continue;
            }
            // From the anchor end toward the body.
            let mut s = chain.diag[n - 1];
            for j in (0..n).rev() {
                if j < n - 1 {
                    let b = chain.off[j];
                    s = chain.diag[j] - b * inv[j + 1] * b.transpose();
                }
                if count {
                    self.negative += negative3(&s);
                }
                inv[j] = s.try_inverse()?;
            }
            let r = chain.couple.transpose() * inv[0];
            body -= r * chain.couple;
            self.reduce[c] = r;
        }
        if count {
            self.negative += negative6(&body);
        }
        let lu = body.lu();
        if !lu.is_invertible() {
            return None;
        }
        self.body = Some(lu);
        Some(())
    }

    /// Solves `arrow · x = rhs` with the elimination (`arrow` the one factorised).
    pub fn solve(&self, arrow: &Arrow, rhs: &ArrowVec) -> Option<ArrowVec> {
        let mut g: Vec<Vec<Vector3<f64>>> = rhs.nodes.clone();
        let mut b = rhs.body;
        for (c, chain) in arrow.chains.iter().enumerate() {
            let n = chain.diag.len();
            if n == 0 {
                continue;
            }
            let inv = &self.inv[c];
            let gc = &mut g[c];
            for j in (0..n - 1).rev() {
                let t = chain.off[j] * (inv[j + 1] * gc[j + 1]);
                gc[j] -= t;
            }
            b -= self.reduce[c] * gc[0];
        }
        let u = self.body.as_ref()?.solve(&b)?;
        let mut nodes = g;
        for (c, chain) in arrow.chains.iter().enumerate() {
            let n = chain.diag.len();
            if n == 0 {
                continue;
            }
            let inv = &self.inv[c];
            let xs = &mut nodes[c];
            xs[0] = inv[0] * (xs[0] - chain.couple * u);
            for j in 1..n {
                let prev = xs[j - 1];
                xs[j] = inv[j] * (xs[j] - chain.off[j - 1].transpose() * prev);
            }
        }
        let x = ArrowVec { body: u, nodes };
        (x.max_abs().is_finite()).then_some(x)
    }
}

/// `arrow · x`.
pub fn multiply(arrow: &Arrow, x: &ArrowVec) -> ArrowVec {
    let mut y = ArrowVec {
        body: arrow.body * x.body,
        nodes: Vec::with_capacity(arrow.chains.len()),
    };
    for (c, chain) in arrow.chains.iter().enumerate() {
        let n = chain.diag.len();
        let xs = &x.nodes[c];
        let mut ys = vec![Vector3::zeros(); n];
        for j in 0..n {
            ys[j] += chain.diag[j] * xs[j];
            if j + 1 < n {
                ys[j] += chain.off[j] * xs[j + 1];
                ys[j + 1] += chain.off[j].transpose() * xs[j];
            }
        }
        if n > 0 {
            ys[0] += chain.couple * x.body;
            y.body += chain.couple.transpose() * xs[0];
        }
        y.nodes.push(ys);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A random symmetric positive-definite-ish arrow of two chains (3 and 1 nodes) and one empty.
    fn sample(shift: f64) -> Arrow {
        let mut seed = 7u64;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        let mut sym3 = |d: f64| {
            let a = Matrix3::from_fn(|_, _| r());
            a * a.transpose() + Matrix3::identity() * d
        };
        let mut arrow = Arrow {
            body: Matrix6::identity() * 4.0,
            chains: vec![Chain::default(), Chain::default(), Chain::default()],
        };
        for (c, n) in [3usize, 1, 0].iter().enumerate() {
            arrow.chains[c].reset(*n);
            for j in 0..*n {
                arrow.chains[c].diag[j] = sym3(2.0) - Matrix3::identity() * shift;
            }
        }
        let mut seed2 = 11u64;
        let mut r2 = || {
            seed2 = seed2
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed2 >> 11) as f64 / (1u64 << 53) as f64) - 0.5
        };
        for chain in &mut arrow.chains {
            for o in &mut chain.off {
                *o = Matrix3::from_fn(|_, _| r2() * 0.5);
            }
            if !chain.diag.is_empty() {
                chain.couple = Matrix3x6::from_fn(|_, _| r2() * 0.5);
            }
        }
        arrow.body -= Matrix6::identity() * shift;
        arrow
    }

    /// The arrow as a dense matrix (body first, then the chains' nodes in order).
    fn dense(arrow: &Arrow) -> DMatrix<f64> {
        let n = 6 + arrow.chains.iter().map(|c| c.diag.len() * 3).sum::<usize>();
        let mut d = DMatrix::zeros(n, n);
        d.view_mut((0, 0), (6, 6)).copy_from(&arrow.body);
        let mut at = 6;
        for chain in &arrow.chains {
            for j in 0..chain.diag.len() {
                let o = at + 3 * j;
                d.view_mut((o, o), (3, 3)).copy_from(&chain.diag[j]);
                if j + 1 < chain.diag.len() {
                    d.view_mut((o, o + 3), (3, 3)).copy_from(&chain.off[j]);
                    d.view_mut((o + 3, o), (3, 3))
                        .copy_from(&chain.off[j].transpose());
                }
            }
            if !chain.diag.is_empty() {
                d.view_mut((at, 0), (3, 6)).copy_from(&chain.couple);
                d.view_mut((0, at), (6, 3))
                    .copy_from(&chain.couple.transpose());
            }
            at += 3 * chain.diag.len();
        }
        d
    }

    #[test]
    fn solves_like_a_dense_lu_and_counts_like_the_eigenvalues() {
        for shift in [0.0, 1.3, 2.9] {
            let arrow = sample(shift);
            let d = dense(&arrow);
            let mut rhs = ArrowVec::zeros_like(&arrow);
            rhs.body = Vector6::from_fn(|i, _| i as f64 - 2.5);
            for (c, ns) in rhs.nodes.iter_mut().enumerate() {
                for (j, x) in ns.iter_mut().enumerate() {
                    *x = Vector3::new(1.0 + c as f64, -(j as f64), 0.5);
                }
            }
            let f = Factor::new(&arrow, true).expect("factor");
            let x = f.solve(&arrow, &rhs).expect("solve");
            let back = multiply(&arrow, &x);
            let mut err = back.clone();
            err.axpy(-1.0, &rhs);
            assert!(err.max_abs() < 1e-10, "residual {}", err.max_abs());
            let eig = d.symmetric_eigenvalues();
            let neg = eig.iter().filter(|&&e| e < 0.0).count();
            assert_eq!(f.negative, neg, "shift {shift}: {eig}");
        }
    }
}
