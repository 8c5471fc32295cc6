//! Helpers shared by the solver tests (and, by path, the contract crate's sky tests).
#![allow(dead_code)]

use feedtrack_solver::astro::sky::{Source, observe};
use feedtrack_solver::astro::{EarthOrientation, Utc};
use feedtrack_solver::fixtures::presets::fast_like;
use feedtrack_solver::{Body, CableParams, Solution, System};
use nalgebra::{Matrix3, Vector3};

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

/// The fast-like geometry with six heavy cables (14.6 N/m over ~320 m: each weighs about 70 %
/// of the 690 kg body), no tension limits and no reflector; `ea_n: None` for inextensible ones.
pub fn heavy_with(ea_n: Option<f64>) -> System {
    let mut sys = fast_like().system;
    sys.name = "heavy".into();
    sys.body = Body {
        mass_kg: 690.0,
        inertia_kg_m2: Some(Matrix3::from_diagonal(&Vector3::new(8e3, 8e3, 1.4e4))),
    };
    for c in &mut sys.cables {
        c.params = CableParams {
            weight_n_per_m: 14.6,
            ea_n,
        };
        c.tension_limits_n = None;
    }
    sys.reflector = None;
    sys
}

/// [`heavy_with`] elastic: `EA` = 5e7 N.
pub fn heavy() -> System {
    heavy_with(Some(5e7))
}

/// A small deterministic generator (no dependency on a random crate's stream).
pub struct Lcg(pub u64);
impl Lcg {
    /// The next number in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    /// The next number in [a, b).
    pub fn u(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// The frequency of the highest peak of `x(t)` (evenly sampled) in `[lo, hi]` Hz: the mean
/// removed, a Hann window, the discrete-time Fourier transform's magnitude on a 1e-4 Hz grid,
/// then refined by golden-section search to 1e-7 Hz. Applied the same way to feedtrack's and the
/// reference's signals.
pub fn peak_frequency(t: &[f64], x: &[f64], lo: f64, hi: f64) -> f64 {
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let w: Vec<f64> = (0..n)
        .map(|k| {
            let hann = 0.5 - 0.5 * (2.0 * std::f64::consts::PI * k as f64 / (n - 1) as f64).cos();
            (x[k] - mean) * hann
        })
        .collect();
    let power = |f: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for k in 0..n {
            let a = 2.0 * std::f64::consts::PI * f * (t[k] - t[0]);
            re += w[k] * a.cos();
            im += w[k] * a.sin();
        }
        re * re + im * im
    };
    let steps = ((hi - lo) / 1e-4).ceil() as usize;
    let mut best = (lo, f64::NEG_INFINITY);
    for i in 0..=steps {
        let f = lo + (hi - lo) * i as f64 / steps as f64;
        let p = power(f);
        if p > best.1 {
            best = (f, p);
        }
    }
    let (mut a, mut b) = (best.0 - 1e-4, best.0 + 1e-4);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    while b - a > 1e-7 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if power(c) > power(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}
