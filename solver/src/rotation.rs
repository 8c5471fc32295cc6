//! Orientation as a unit quaternion: the paper's Euler parameters.
//!
//! `q = (θ0, θ1, θ2, θ3) = (cos β/2, γ sin β/2)` for a rotation by `β` about the unit axis `γ`.
//! The paper writes the rotation matrix as `R = E Gᵀ` (its eq. 7, with typos in `E` that
//! physics.md corrects). We use nalgebra's [`UnitQuaternion`]; [`paper_rotation`] builds `E Gᵀ`
//! literally so a test can show both agree.

use nalgebra::{Matrix3, SMatrix, UnitQuaternion, Vector3};

/// The paper's `E` (corrected), 3×4, from `(θ0, θ1, θ2, θ3)`.
pub fn paper_e(t: [f64; 4]) -> SMatrix<f64, 3, 4> {
    let [t0, t1, t2, t3] = t;
    SMatrix::<f64, 3, 4>::new(
        -t1, t0, -t3, t2, //
        -t2, t3, t0, -t1, //
        -t3, -t2, t1, t0,
    )
}

/// The paper's `G`, 3×4, from `(θ0, θ1, θ2, θ3)`.
pub fn paper_g(t: [f64; 4]) -> SMatrix<f64, 3, 4> {
    let [t0, t1, t2, t3] = t;
    SMatrix::<f64, 3, 4>::new(
        -t1, t0, t3, -t2, //
        -t2, -t3, t0, t1, //
        -t3, t2, -t1, t0,
    )
}

/// `R = E Gᵀ` for the Euler parameters of a rotation by `angle_rad` about `axis`.
pub fn paper_rotation(axis: Vector3<f64>, angle_rad: f64) -> Matrix3<f64> {
    let axis = axis.normalize();
    let (s, c) = (0.5 * angle_rad).sin_cos();
    let t = [c, axis.x * s, axis.y * s, axis.z * s];
    paper_e(t) * paper_g(t).transpose()
}

/// Tilt of the body's z axis from the world's vertical, rad.
pub fn tilt_rad(q: &UnitQuaternion<f64>) -> f64 {
    let axis = q * Vector3::z();
    axis.z.clamp(-1.0, 1.0).acos()
}
