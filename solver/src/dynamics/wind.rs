//! Wind on the cabin (physics.md, "Tracking control"): an along-wind gust time series from the
//! Kaimal spectrum with a seed, and the drag it puts on the cabin. Every number of the model
//! that is not the request's is an assumption and named in [`WIND_ASSUMPTIONS`].
//!
//! Same seed, same series on every platform: the random phases come from ChaCha8 and every
//! trigonometric value from the `libm` crate (pure Rust, the same rounding everywhere), the
//! sum's phasors advanced by exact multiplications.

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

use crate::dynamics::simulate::LoadSeries;
use crate::error::{FieldPath, Result, SolverError};

/// Kaimal integral length `L_k = 8.1 Λ₁` with `Λ₁ = 42 m` (IEC 61400-1, heights above 60 m), m.
pub const KAIMAL_LENGTH_M: f64 = 340.2;
/// Air density, kg/m³ (assumed: the standard atmosphere near 1 000 m above sea level).
pub const AIR_DENSITY_KG_M3: f64 = 1.1;
/// Drag coefficient of the cabin (assumed: a bluff cylinder-like body).
pub const CABIN_DRAG_COEFFICIENT: f64 = 1.2;
/// Area the cabin shows the wind, m² (assumed: 13 m across × 4.5 m tall).
pub const CABIN_DRAG_AREA_M2: f64 = 58.5;
/// Highest gust frequency synthesised, Hz (the cabin's modes lie below 1 Hz; above 2 Hz the
/// Kaimal spectrum holds under 1 % of the variance at 8 m/s).
pub const GUST_MAX_FREQUENCY_HZ: f64 = 2.0;
/// Interval of the drag series handed to the integrator, s (linear in between).
pub const WIND_STEP_S: f64 = 0.1;
/// Most frequencies × instants of one synthesis (the bound of its work: an hour at 2 Hz and
/// 0.1 s is 2.6e8).
pub const SYNTHESIS_MAX: f64 = 3e8;

/// The wind model's assumed numbers, for answers.
pub const WIND_ASSUMPTIONS: [&str; 4] = [
    "along-wind gusts only, from the Kaimal spectrum S(f) = 4σ²(L/U)/(1 + 6fL/U)^(5/3) with \
     L = 340.2 m (IEC 61400-1 above 60 m), σ = I·U, frequencies up to 2 Hz",
    "drag on the cabin only, F = ½ρ·C_d·A·(U + u)|U + u| along the wind, with assumed \
     ρ = 1.1 kg/m³, C_d = 1.2, A = 58.5 m² (13 m × 4.5 m); none on the cables",
    "the wind's speed relative to the ground: the cabin's own velocity does not enter the drag \
     (no aerodynamic damping, which would lower the response)",
    "the same wind over the whole cabin (no spatial coherence model)",
];

/// Instants `k·step_s` up to the first at or past `duration_s` (a rounding's worth short is
/// on it).
fn instants(duration_s: f64, step_s: f64) -> usize {
    (duration_s / step_s * (1.0 - 1e-12)).ceil().max(0.0) as usize + 1
}

/// A steady wind with gusts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wind {
    /// Mean speed at the cabin, m/s (0 to 60).
    pub mean_speed_m_s: f64,
    /// Where the wind comes from, compass degrees (from north through east; 90: from the east,
    /// blowing toward the west).
    pub direction_deg: f64,
    /// Turbulence intensity `σ_u / U` (0 to 1).
    pub turbulence_intensity: f64,
    /// Seed of the gusts' random phases.
    pub seed: u64,
}

impl Wind {
    /// Checks every number (errors name the field under `at`).
    pub fn validate(&self, at: &FieldPath) -> Result<()> {
        let check = |name: &'static str, x: f64, lo: f64, hi: f64| {
            if x.is_finite() && (lo..=hi).contains(&x) {
                Ok(())
            } else {
                Err(SolverError::invalid(
                    at.clone().key(name),
                    format!("must be from {lo} to {hi}, got {x}"),
                ))
            }
        };
        check("mean_speed_m_s", self.mean_speed_m_s, 0.0, 60.0)?;
        check("direction_deg", self.direction_deg, -360.0, 360.0)?;
        check("turbulence_intensity", self.turbulence_intensity, 0.0, 1.0)
    }

    /// Unit vector the wind blows toward (world: x east, y north).
    pub fn toward(&self) -> Vector3<f64> {
        let d = self.direction_deg.to_radians();
        -Vector3::new(libm::sin(d), libm::cos(d), 0.0)
    }

    /// The Kaimal spectrum of the along-wind gusts at `f`, m²/s² per Hz.
    pub fn spectrum(&self, f: f64) -> f64 {
        let u = self.mean_speed_m_s;
        if u <= 0.0 {
            return 0.0;
        }
        let sigma = self.turbulence_intensity * u;
        let n = KAIMAL_LENGTH_M / u;
        4.0 * sigma * sigma * n / libm::pow(1.0 + 6.0 * f * n, 5.0 / 3.0)
    }

    /// Work of [`Wind::gusts`] over `duration_s` every `step_s` (frequencies × instants).
    pub fn synthesis_work(duration_s: f64, step_s: f64) -> f64 {
        let t = duration_s.max(step_s);
        let freqs = (GUST_MAX_FREQUENCY_HZ * t).ceil();
        freqs * instants(duration_s, step_s) as f64
    }

    /// The along-wind gust `u(t)` at `t = k·step_s` for `k = 0..=⌈duration_s/step_s⌉`, m/s:
    /// `Σ √(2 S(f_j) Δf) cos(2π f_j t + φ_j)` over `f_j = j Δf`, `Δf = 1/duration_s`, up to
    /// [`GUST_MAX_FREQUENCY_HZ`], with the phases `φ_j` uniform from the seed. Its variance
    /// is the spectrum's up to the highest frequency.
    pub fn gusts(&self, duration_s: f64, step_s: f64) -> Vec<f64> {
        let n = instants(duration_s, step_s);
        let mut u = vec![0.0; n];
        if self.mean_speed_m_s <= 0.0 || self.turbulence_intensity <= 0.0 {
            return u;
        }
        let t_total = duration_s.max(step_s);
        let df = 1.0 / t_total;
        let count = (GUST_MAX_FREQUENCY_HZ * t_total).ceil() as usize;
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let tau = 2.0 * std::f64::consts::PI;
        for j in 1..=count {
            let f = j as f64 * df;
            // 53 random bits → [0, 1).
            let phase = tau * (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            let a = (2.0 * self.spectrum(f) * df).sqrt();
            // cos(2π f k h + φ) by the phasor z_k = e^{i(2π f k h + φ)}, advanced by the step's
            // rotation and re-anchored every 256 instants (rounding stays below 1e-13).
            let (ds, dc) = (libm::sin(tau * f * step_s), libm::cos(tau * f * step_s));
            let (mut zc, mut zs) = (0.0, 0.0);
            for (k, x) in u.iter_mut().enumerate() {
                if k % 256 == 0 {
                    let arg = tau * f * (k as f64 * step_s) + phase;
                    zc = libm::cos(arg);
                    zs = libm::sin(arg);
                }
                *x += a * zc;
                let c = zc * dc - zs * ds;
                zs = zs * dc + zc * ds;
                zc = c;
            }
        }
        u
    }

    /// The drag on the cabin every [`WIND_STEP_S`] over `duration_s` (force only, N) as a load
    /// series.
    pub fn drag(&self, duration_s: f64) -> LoadSeries {
        let step = WIND_STEP_S;
        let gust = self.gusts(duration_s, step);
        let toward = self.toward();
        let k = 0.5 * AIR_DENSITY_KG_M3 * CABIN_DRAG_COEFFICIENT * CABIN_DRAG_AREA_M2;
        let t_s = (0..gust.len()).map(|i| i as f64 * step).collect();
        let force_n = gust
            .iter()
            .map(|g| {
                let s = self.mean_speed_m_s + g;
                toward * (k * s * s.abs())
            })
            .collect();
        LoadSeries {
            t_s,
            moment_n_m: vec![Vector3::zeros(); gust.len()],
            force_n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wind() -> Wind {
        Wind {
            mean_speed_m_s: 8.0,
            direction_deg: 0.0,
            turbulence_intensity: 0.15,
            seed: 7,
        }
    }

    #[test]
    fn gust_variance_is_the_spectrum_s() {
        // The series' variance against the spectrum's integral up to 2 Hz (trapezoid on a fine
        // grid): equal within the sampling scatter of one 600 s realisation's phases — an
        // identity of the synthesis (the variance of Σ a_j cos(...) over whole periods is
        // Σ a_j²/2), so it holds to rounding for every seed.
        let w = wind();
        let d = 600.0;
        let u = w.gusts(d, 0.05);
        let n = u.len() - 1; // the whole periods: drop the last instant (= the first)
        let mean = u[..n].iter().sum::<f64>() / n as f64;
        let var = u[..n].iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        let df = 1.0 / d;
        let expect: f64 = (1..=(GUST_MAX_FREQUENCY_HZ * d) as usize)
            .map(|j| w.spectrum(j as f64 * df) * df)
            .sum();
        assert!(mean.abs() < 1e-9, "mean {mean}");
        assert!((var / expect - 1.0).abs() < 1e-9, "{var} vs {expect}");
        // And the spectrum's variance is σ² up to what lies above 2 Hz and below 1/600 Hz.
        let sigma2 = (0.15f64 * 8.0).powi(2);
        assert!(
            expect > 0.85 * sigma2 && expect < sigma2,
            "{expect} vs {sigma2}"
        );
    }

    #[test]
    fn same_seed_same_gusts_other_seed_other_gusts() {
        let a = wind().gusts(100.0, 0.1);
        let b = wind().gusts(100.0, 0.1);
        assert_eq!(a, b);
        let c = Wind { seed: 8, ..wind() }.gusts(100.0, 0.1);
        assert!(a.iter().zip(&c).any(|(x, y)| (x - y).abs() > 0.1));
    }

    #[test]
    fn the_drag_blows_away_from_where_the_wind_comes_from() {
        // From the north: toward −y, ½ρC_dA U² on average.
        let w = Wind {
            turbulence_intensity: 0.0,
            ..wind()
        };
        let d = w.drag(10.0);
        let f = d.force_n[3];
        let mean = 0.5 * AIR_DENSITY_KG_M3 * CABIN_DRAG_COEFFICIENT * CABIN_DRAG_AREA_M2 * 64.0;
        assert!((f.y + mean).abs() < 1e-9 && f.x.abs() < 1e-9, "{f:?}");
        let east = Wind {
            direction_deg: 90.0,
            ..w
        };
        assert!((east.toward() - Vector3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
    }
}
