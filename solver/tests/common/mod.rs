//! Helpers shared by the sky tests.

use feedtrack_solver::presets::fast_like;
use feedtrack_solver::sky::{EarthOrientation, Source, Utc, observe};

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
