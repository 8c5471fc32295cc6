//! A 6×6 linear solve for the Newton steps: Gaussian elimination with partial pivoting on a
//! stack array, about three times faster than nalgebra's generic LU at this size (measured with
//! `feedtrack bench`); a test checks it against nalgebra.

use nalgebra::{SMatrix, SVector};

/// A 6×6 matrix: the Newton systems, the stiffness and the mass (a point mass fills the 3×3
/// translation block).
pub type M6 = SMatrix<f64, 6, 6>;
/// A 6-vector: balance residuals and steps (a point mass uses the first three).
pub type V6 = SVector<f64, 6>;

/// Solves `a x = b`; `None` if `a` is singular (a pivot below `1e-14` of the largest entry).
#[inline]
pub(crate) fn solve6(a: &SMatrix<f64, 6, 6>, b: &SVector<f64, 6>) -> Option<SVector<f64, 6>> {
    let mut m = [[0.0f64; 7]; 6];
    let mut scale: f64 = 0.0;
    for (r, row) in m.iter_mut().enumerate() {
        for (c, x) in row.iter_mut().take(6).enumerate() {
            *x = a[(r, c)];
            scale = scale.max(x.abs());
        }
        row[6] = b[r];
    }
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for col in 0..6 {
        let mut p = col;
        for r in col + 1..6 {
            if m[r][col].abs() > m[p][col].abs() {
                p = r;
            }
        }
        if m[p][col].abs() <= 1e-14 * scale {
            return None;
        }
        m.swap(col, p);
        let inv = 1.0 / m[col][col];
        for r in col + 1..6 {
            let f = m[r][col] * inv;
            if f != 0.0 {
                for c in col..7 {
                    m[r][c] -= f * m[col][c];
                }
            }
        }
    }
    let mut x = SVector::<f64, 6>::zeros();
    for r in (0..6).rev() {
        let mut s = m[r][6];
        for c in r + 1..6 {
            s -= m[r][c] * x[c];
        }
        x[r] = s / m[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agrees_with_nalgebra_lu() {
        let mut seed = 7u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..200 {
            let a = SMatrix::<f64, 6, 6>::from_fn(|_, _| rnd() * 1e3);
            let b = SVector::<f64, 6>::from_fn(|_, _| rnd());
            let x = solve6(&a, &b).unwrap();
            let y = a.lu().solve(&b).unwrap();
            assert!((x - y).norm() <= 1e-9 * y.norm().max(1.0), "{x} vs {y}");
            assert!((a * x - b).norm() < 1e-9);
        }
    }

    #[test]
    fn singular_is_none() {
        let mut a = SMatrix::<f64, 6, 6>::identity();
        a[(3, 3)] = 0.0;
        assert!(solve6(&a, &SVector::<f64, 6>::zeros()).is_none());
        assert!(solve6(&SMatrix::<f64, 6, 6>::zeros(), &SVector::<f64, 6>::zeros()).is_none());
    }
}
