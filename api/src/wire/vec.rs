//! `[f64; 3]` on the wire ↔ nalgebra vectors.

use nalgebra::Vector3;

/// A wire triple as a vector.
pub(crate) fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}
/// A vector as a wire triple.
pub(crate) fn a3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}
