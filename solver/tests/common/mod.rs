//! Helpers shared by the solver tests (and, by path, the contract crate's sky tests).
#![allow(dead_code)]

use feedtrack_solver::astro::sky::{Source, observe};
use feedtrack_solver::astro::{EarthOrientation, Utc};
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{Solution, System};
use nalgebra::Vector3;

/// The test's start time.
pub const START: &str = "2026-12-12T22:00:00Z";

/// A right ascension transiting (nearly) at FAST at `START`, found by scanning whole degrees.
pub fn transiting_ra(dec: f64) -> f64 {
    let site = fast_like().system.site.unwrap();
    let utc = Utc::parse(START, "t").unwrap();
    let el = |ra: f64| {
        observe(
            &site,
            utc,
            Source {
                ra_deg: ra,
                dec_deg: dec,
            },
            EarthOrientation::default(),
        )
        .unwrap()
        .1
    };
    (0..360)
        .map(|ra| ra as f64)
        .max_by(|a, b| el(*a).total_cmp(&el(*b)))
        .unwrap()
}

/// Recomputes the balance of a solution from its cables, independently of the solver:
/// returns (force residual, moment residual) relative to the weight.
pub fn balance(sys: &System, s: &Solution) -> (f64, f64) {
    let m = sys.body.mass_kg;
    let g = Vector3::new(0.0, 0.0, -sys.gravity_m_s2);
    let mut f = m * (g - s.motion.acceleration_m_s2);
    let mut mo = Vector3::zeros();
    if let Some(i) = &sys.body.inertia_kg_m2 {
        let r = s.pose.orientation.to_rotation_matrix();
        let iw = r.matrix() * i * r.matrix().transpose();
        let w = s.motion.angular_velocity_rad_s;
        mo -= iw * s.motion.angular_acceleration_rad_s2 + w.cross(&(iw * w));
    }
    for c in &s.cables {
        let d = c.anchor_m - c.attachment_world_m;
        let u = Vector3::new(d.x, d.y, 0.0).normalize();
        let fc = u * c.cable.horizontal_tension_n + Vector3::z() * c.cable.vertical_force_body_n;
        f += fc;
        mo += (c.attachment_world_m - s.pose.position_m).cross(&fc);
    }
    let w = m * sys.gravity_m_s2;
    (f.norm() / w, mo.norm() / w)
}
