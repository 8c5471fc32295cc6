//! Eigenvalues and eigenvectors of small symmetric matrices (the 3×3 and 6×6 stiffness and
//! reduced mass problems), on plain arrays.
//!
//! Householder reduction to tridiagonal form, then the implicit QL iteration with Wilkinson
//! shifts (EISPACK's `tred2`/`tql2`, in the form of the public-domain JAMA library). nalgebra's
//! `SymmetricEigen` does the same; this one exists because the modes are asked for at every
//! point of a workspace map and along trajectories, and on fixed-size arrays it is about four
//! times faster (`feedtrack bench fast-like-modes`). A test checks it against nalgebra and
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

/// Eigenvalues (and, with `vectors`, eigenvectors) of the symmetric matrix `a` (only its lower
/// triangle is read). Non-finite input gives non-finite values, never a hang.
pub fn sym_eigen<const N: usize>(a: &[[f64; N]; N], vectors: bool) -> SymEigen<N> {
    // Scaled to entries of at most 1, so `sqrt(p² + q²)` stands in for the slow `hypot`
    // without overflow; the eigenvalues are scaled back at the end.
    let mut scale = 0.0f64;
    for i in 0..N {
        for j in 0..=i {
            scale = scale.max(a[i][j].abs());
        }
    }
    if !(scale > 0.0 && scale.is_finite()) {
        scale = 1.0;
    }
    let mut v = *a;
    for i in 0..N {
        for j in 0..=i {
            v[i][j] = a[i][j] / scale;
            v[j][i] = v[i][j];
        }
    }
    let mut d = [0.0; N];
    let mut e = [0.0; N];
    if N == 0 {
        return SymEigen {
            values: d,
            vectors: v,
        };
    }
    tridiagonalise(&mut v, &mut d, &mut e);
    ql(&mut v, &mut d, &mut e, vectors);
    // Sort ascending (selection sort: N ≤ 6), carrying the vectors (columns of v).
    let mut out = SymEigen {
        values: d,
        vectors: [[0.0; N]; N],
    };
    let mut order: [usize; N] = std::array::from_fn(|i| i);
    order.sort_by(|&i, &j| d[i].total_cmp(&d[j]));
    for (k, &i) in order.iter().enumerate() {
        out.values[k] = d[i] * scale;
        if vectors {
            for (r, row) in v.iter().enumerate() {
                out.vectors[k][r] = row[i];
            }
        }
    }
    out
}

/// Householder reduction: on return `d` is the diagonal, `e[1..]` the sub-diagonal and `v` the
/// orthogonal transformation.
fn tridiagonalise<const N: usize>(v: &mut [[f64; N]; N], d: &mut [f64; N], e: &mut [f64; N]) {
    let n = N;
    d.copy_from_slice(&v[n - 1]);
    for i in (1..n).rev() {
        let mut scale = 0.0;
        let mut h = 0.0;
        for dk in d.iter().take(i) {
            scale += dk.abs();
        }
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = v[i - 1][j];
                v[i][j] = 0.0;
                v[j][i] = 0.0;
            }
        } else {
            for dk in d.iter_mut().take(i) {
                *dk /= scale;
                h += *dk * *dk;
            }
            let f = d[i - 1];
            let mut g = h.sqrt();
            if f > 0.0 {
                g = -g;
            }
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            for ej in e.iter_mut().take(i) {
                *ej = 0.0;
            }
            for j in 0..i {
                let f = d[j];
                v[j][i] = f;
                let mut g = e[j] + v[j][j] * f;
                for k in j + 1..i {
                    g += v[k][j] * d[k];
                    e[k] += v[k][j] * f;
                }
                e[j] = g;
            }
            let mut f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                let (f, g) = (d[j], e[j]);
                for k in j..i {
                    v[k][j] -= f * e[k] + g * d[k];
                }
                d[j] = v[i - 1][j];
                v[i][j] = 0.0;
            }
        }
        d[i] = h;
    }
    // Accumulate the transformations.
    for i in 0..n - 1 {
        v[n - 1][i] = v[i][i];
        v[i][i] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = v[k][i + 1] / h;
            }
            for j in 0..=i {
                let mut g = 0.0;
                for row in v.iter().take(i + 1) {
                    g += row[i + 1] * row[j];
                }
                for k in 0..=i {
                    v[k][j] -= g * d[k];
                }
            }
        }
        for row in v.iter_mut().take(i + 1) {
            row[i + 1] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = v[n - 1][j];
        v[n - 1][j] = 0.0;
    }
    v[n - 1][n - 1] = 1.0;
    e[0] = 0.0;
}

/// Implicit QL with shifts on the tridiagonal `(d, e)`, rotating `v` when `vectors`.
fn ql<const N: usize>(v: &mut [[f64; N]; N], d: &mut [f64; N], e: &mut [f64; N], vectors: bool) {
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
        while m < n - 1 && e[m].abs() > eps * tst1 {
            m += 1;
        }
        if m > l {
            for _ in 0..MAX_SWEEPS {
                let g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = (p * p + 1.0).sqrt();
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let h = g - d[l];
                for di in d.iter_mut().skip(l + 2) {
                    *di -= h;
                }
                f += h;
                p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    let g = c * e[i];
                    let h = c * p;
                    r = (p * p + e[i] * e[i]).sqrt();
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    if vectors {
                        for row in v.iter_mut() {
                            let h = row[i + 1];
                            row[i + 1] = s * row[i] + c * h;
                            row[i] = c * row[i] - s * h;
                        }
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= eps * tst1 || e[l].is_nan() {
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
        let single = sym_eigen(&[[4.0]], true);
        assert_eq!((single.values, single.vectors), ([4.0], [[1.0]]));
        let nan = sym_eigen(&[[f64::NAN, 1.0], [1.0, 0.0]], true);
        assert!(nan.values.iter().any(|v| !v.is_finite()));
    }
}
