//! Eigenvalues and eigenvectors of small symmetric matrices (the 3×3 and 6×6 stiffness and
//! reduced mass problems), on plain arrays.
//!
//! Householder reduction to tridiagonal form, then the implicit QL iteration with Wilkinson
//! shifts (EISPACK's `tred2`/`tql2`; the QL loop after the public-domain JAMA library, with a
//! shorter chain of dependent divisions). nalgebra's `SymmetricEigen` does the same; this one
//! exists because the modes are asked for at every point of a workspace map and along
//! trajectories, and on fixed-size arrays it is about 2.3 times faster on the modes' 6×6
//! matrices (0.7 µs against 1.6 µs; README, "Speed"). A test checks it against nalgebra and
//! against `A v = λ v` on random, degenerate and badly scaled matrices.

/// Eigen-decomposition of a symmetric matrix: eigenvalues ascending, `vectors[k]` the unit
/// eigenvector of `values[k]` (all zeros when only the values were asked for).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SymEigen<const N: usize> {
    /// Eigenvalues, ascending.
    pub values: [f64; N],
    /// `vectors[k][i]`: component `i` of the eigenvector of `values[k]`.
    pub vectors: [[f64; N]; N],
}

/// Most QL sweeps per eigenvalue (two or three are usual; the bound only stops a matrix with
/// non-finite entries from looping).
const MAX_SWEEPS: usize = 60;

/// Off-diagonals at most this (in the matrix scaled to entries of at most 1) count as zero
/// whatever their neighbours: their squares stay normal numbers, so no rotation or shift in
/// QL divides by an underflowed zero, and the eigenvalues move by less than this.
const TINY: f64 = 1e-150;

/// Eigenvalues (and, with `vectors`, eigenvectors) of the symmetric matrix `a` (only its lower
/// triangle is read). Non-finite input gives non-finite values, never a hang.
pub fn sym_eigen<const N: usize>(a: &[[f64; N]; N], vectors: bool) -> SymEigen<N> {
    // Scaled to entries of at most 1, so `sqrt(p² + q²)` stands in for the slow `hypot`
    // without overflow; the eigenvalues are scaled back at the end. The largest entry is found
    // row by row first (short dependency chains); a subnormal one is replaced by the smallest
    // normal number, whose reciprocal does not overflow.
    let row_max: [f64; N] =
        std::array::from_fn(|i| (0..=i).fold(0.0f64, |m, j| m.max(a[i][j].abs())));
    let largest = row_max.iter().fold(0.0f64, |m, x| m.max(*x));
    let scale = if largest > 0.0 && largest.is_finite() {
        largest.max(f64::MIN_POSITIVE)
    } else {
        1.0
    };
    let mut d = [0.0; N];
    let mut e = [0.0; N];
    if N == 0 {
        return SymEigen {
            values: d,
            vectors: [[0.0; N]; N],
        };
    }
    // Scaled, and index-reversed for the reduction (see `tridiagonalise`).
    let inv_scale = 1.0 / scale;
    let mut ar = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..=i {
            let x = a[i][j] * inv_scale;
            ar[N - 1 - i][N - 1 - j] = x;
            ar[N - 1 - j][N - 1 - i] = x;
        }
    }
    // The rotations of QL act on columns of `Q`: held as rows, they are contiguous.
    let mut vt = [[0.0; N]; N];
    tridiagonalise(ar, &mut d, &mut e, &mut vt, vectors);
    ql(&mut vt, &mut d, &mut e, vectors);
    // Sort ascending, carrying the vectors (the rows of `vt`).
    let mut out = SymEigen {
        values: d,
        vectors: [[0.0; N]; N],
    };
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| d[i].total_cmp(&d[j]));
    for (k, &i) in order.iter().enumerate() {
        out.values[k] = d[i] * scale;
        if vectors {
            out.vectors[k] = vt[i];
        }
    }
    out
}

/// Householder reduction of a symmetric `A`, given index-reversed (`a[i][j] = A[N−1−i][N−1−j]`,
/// both triangles filled): on return `d` is the diagonal and `e[1..]` the sub-diagonal of
/// `T = Qᵀ A Q`, and, with `vectors`, `qt[j]` is column `j` of `Q`. Like EISPACK's `tred2` it
/// reduces `A` from the last row up (here: the reversed `a` from the first row down): QL (which deflates
/// from the top) then needs 8 sweeps on the modes' matrices, where it needs 22 after a
/// reduction from the first row.
fn tridiagonalise<const N: usize>(
    mut a: [[f64; N]; N],
    d: &mut [f64; N],
    e: &mut [f64; N],
    qt: &mut [[f64; N]; N],
    vectors: bool,
) {
    // Reflection `k` is `I − τ_k v_k v_kᵀ`, `v_k` non-zero at indices k+1.. only.
    let mut hv = [[0.0; N]; N];
    let mut tau = [0.0; N];
    for k in 0..N.saturating_sub(2) {
        let mut sigma = 0.0;
        for row in a.iter().skip(k + 2) {
            sigma += row[k] * row[k];
        }
        let x0 = a[k + 1][k];
        if sigma == 0.0 {
            continue;
        }
        let norm = (x0 * x0 + sigma).sqrt();
        let alpha = if x0 > 0.0 { -norm } else { norm };
        let v = &mut hv[k];
        v[k + 1] = x0 - alpha;
        for i in k + 2..N {
            v[i] = a[i][k];
        }
        let t = 2.0 / (v[k + 1] * v[k + 1] + sigma);
        tau[k] = t;
        a[k + 1][k] = alpha;
        // A ← H A H on the trailing block: p = τ A v, q = p − (τ/2)(vᵀp) v, A −= v qᵀ + q vᵀ.
        let mut p = [0.0; N];
        let mut vp = 0.0;
        for i in k + 1..N {
            let mut s = 0.0;
            for j in k + 1..N {
                s += a[i][j] * v[j];
            }
            p[i] = t * s;
            vp += v[i] * p[i];
        }
        let half = 0.5 * t * vp;
        for i in k + 1..N {
            p[i] -= half * v[i];
        }
        for i in k + 1..N {
            for j in k + 1..N {
                a[i][j] -= v[i] * p[j] + p[i] * v[j];
            }
        }
    }
    // Back to the original order: T[i][i] = Tr[N−1−i][N−1−i], T[i][i−1] = Tr[N−i][N−1−i].
    for i in 0..N {
        d[i] = a[N - 1 - i][N - 1 - i];
        e[i] = if i > 0 { a[N - i][N - 1 - i] } else { 0.0 };
    }
    if vectors {
        // Q = H_0 H_1 … applied to I from the last reflection back (only rows and columns
        // past k change at step k), held transposed.
        for (j, row) in qt.iter_mut().enumerate() {
            *row = [0.0; N];
            row[j] = 1.0;
        }
        for k in (0..N.saturating_sub(2)).rev() {
            let t = tau[k];
            if t == 0.0 {
                continue;
            }
            let v = &hv[k];
            for row in qt.iter_mut().skip(k + 1) {
                let mut s = 0.0;
                for r in k + 1..N {
                    s += v[r] * row[r];
                }
                s *= t;
                for i in k + 1..N {
                    row[i] -= s * v[i];
                }
            }
        }
        // Q[i][j] = Qr[N−1−i][N−1−j]: reverse both indices of the rows.
        qt.reverse();
        for row in qt.iter_mut() {
            row.reverse();
        }
    }
}

/// Implicit QL with shifts on the tridiagonal `(d, e)`, rotating the columns of the
/// transformation when `vectors` (`vt[j]` is its column `j`).
fn ql<const N: usize>(vt: &mut [[f64; N]; N], d: &mut [f64; N], e: &mut [f64; N], vectors: bool) {
    let n = N;
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut f = 0.0;
    let mut tst1: f64 = 0.0;
    let eps = f64::EPSILON;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        let mut m = l;
        let tol = (eps * tst1).max(TINY);
        while m < n - 1 && e[m].abs() > tol {
            m += 1;
        }
        if m > l {
            for _ in 0..MAX_SWEEPS {
                // Wilkinson's shift: with δ = (d[l+1] − d[l])/2 and ρ = √(δ² + e²), the
                // eigenvalue of the leading 2×2 nearer d[l] is d[l] − e²/(δ ± ρ) (JAMA writes
                // it with p = δ/e, one division more on the critical path).
                let g = d[l];
                let delta = 0.5 * (d[l + 1] - g);
                let rho = (delta * delta + e[l] * e[l]).sqrt();
                let t = if delta < 0.0 {
                    delta - rho
                } else {
                    delta + rho
                };
                // (t ≠ 0: |e| > TINY, so ρ ≥ |e| > 0.)
                d[l] = e[l] * e[l] / t;
                d[l + 1] = t;
                let dl1 = t;
                let h = g - d[l];
                for di in d.iter_mut().skip(l + 2) {
                    *di -= h;
                }
                f += h;
                let mut p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    let g = c * e[i];
                    let h = c * p;
                    let r = (p * p + e[i] * e[i]).sqrt();
                    e[i + 1] = s * r;
                    // c·d − s·g with c = p/r, s = e/r: the numerator is formed while the
                    // square root is, so only one division follows it on the critical path.
                    let num = p * d[i] - e[i] * g;
                    s = e[i] / r;
                    c = p / r;
                    p = num / r;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    if vectors {
                        let (lo, hi) = vt.split_at_mut(i + 1);
                        for (a, b) in lo[i].iter_mut().zip(hi[0].iter_mut()) {
                            let h = *b;
                            *b = s * *a + c * h;
                            *a = c * *a - s * h;
                        }
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= tol || e[l].is_nan() {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    fn check<const N: usize>(a: [[f64; N]; N]) {
        let eig = sym_eigen(&a, true);
        let na = DMatrix::<f64>::from_fn(N, N, |i, j| a[i][j]);
        let scale = na.norm().max(1e-300);
        let mut reference: Vec<f64> = na.symmetric_eigenvalues().iter().copied().collect();
        reference.sort_by(f64::total_cmp);
        for k in 0..N {
            assert!(
                (eig.values[k] - reference[k]).abs() <= 1e-12 * scale,
                "value {k}: {} vs nalgebra {}",
                eig.values[k],
                reference[k]
            );
            let x = DVector::from_column_slice(&eig.vectors[k]);
            assert!((x.norm() - 1.0).abs() < 1e-12, "vector {k} not unit");
            let res = (&na * &x - &x * eig.values[k]).norm();
            assert!(res <= 1e-12 * scale, "A v − λ v = {res} for value {k}");
            for j in 0..k {
                let y = DVector::from_column_slice(&eig.vectors[j]);
                assert!(x.dot(&y).abs() < 1e-10, "vectors {j}, {k} not orthogonal");
            }
        }
        assert_eq!(sym_eigen(&a, false).values, eig.values);
    }

    #[test]
    fn agrees_with_nalgebra_and_the_definition() {
        // Deterministic pseudo-random symmetric matrices of several scales.
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for trial in 0..300 {
            let scale = 10f64.powi(trial % 13 - 6);
            let mut a = [[0.0; 6]; 6];
            for i in 0..6 {
                for j in 0..=i {
                    a[i][j] = next() * scale;
                    a[j][i] = a[i][j];
                }
            }
            check(a);
            let b: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| a[i][j]));
            check(b);
        }
    }

    #[test]
    fn survives_degenerate_and_structured_matrices() {
        check([[0.0; 6]; 6]);
        let mut id = [[0.0; 6]; 6];
        for (i, row) in id.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        check(id);
        // Repeated eigenvalues (the x/y symmetry of a hexagonal cable layout).
        let mut rep = [[0.0; 6]; 6];
        for (i, row) in rep.iter_mut().enumerate() {
            row[i] = [2.0, 2.0, 5.0, 7.0, 7.0, 1.0][i];
        }
        rep[2][5] = 0.5;
        rep[5][2] = 0.5;
        check(rep);
        // Badly scaled, as a stiffness in N/m and N·m/rad is.
        let mut k = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                k[i][j] = if i < 3 && j < 3 { 1e5 } else { 1e7 } * ((i + 2 * j) as f64).sin();
            }
        }
        for i in 0..6 {
            for j in 0..i {
                k[j][i] = k[i][j];
            }
        }
        check(k);
        // A largest entry whose reciprocal overflows (subnormal), and a Wilkinson shift whose
        // δ is 0 with e² underflowing: both once gave inf or NaN.
        let sub = sym_eigen(&[[2e-310, 1e-310], [1e-310, 3e-310]], true);
        let exact = [
            (5.0 - 5f64.sqrt()) / 2.0 * 1e-310,
            (5.0 + 5f64.sqrt()) / 2.0 * 1e-310,
        ];
        for (v, x) in sub.values.iter().zip(exact) {
            assert!((v - x).abs() < 1e-9 * x, "{sub:?}");
        }
        let t = 1e-170;
        check([[t, t, 0.0], [t, t, 0.5], [0.0, 0.5, 1.0]]);
        check([[t, t, 0.0], [t, t, 0.0], [0.0, 0.0, 1.0]]);
        let single = sym_eigen(&[[4.0]], true);
        assert_eq!((single.values, single.vectors), ([4.0], [[1.0]]));
        let nan = sym_eigen(&[[f64::NAN, 1.0], [1.0, 0.0]], true);
        assert!(nan.values.iter().any(|v| !v.is_finite()));
    }
}
