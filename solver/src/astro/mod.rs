//! Astronomy: UTC instants, the Earth's orientation from the IERS, and where a source stands in
//! a site's sky (IAU SOFA via `sofars`). Depends only on the site's description and
//! [`crate::error`].

pub mod iers;
pub mod sky;
pub mod utc;

pub use iers::EarthOrientation;
pub use utc::Utc;
