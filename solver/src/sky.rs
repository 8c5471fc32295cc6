//! Sky → feed: where a source is in the sky of a site, and where the feed must be to observe it.
//!
//! The topocentric azimuth (from north through east) and elevation of a source given by its ICRS
//! right ascension and declination (J2000) come from the IAU SOFA algorithms as implemented by
//! the `sofars` crate (`atco13`: ICRS → observed), with refraction off (pressure 0) and
//! optional UT1−UTC and polar motion (0 by default). The feed then sits on the focal sphere at
//! `C − (R − f) s` (`presets::focal_pose`).

use crate::error::{Result, SolverError};
use crate::system::Site;

/// A source in the ICRS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    /// Right ascension (J2000), deg.
    pub ra_deg: f64,
    /// Declination (J2000), deg.
    pub dec_deg: f64,
}

/// Earth orientation beyond the models: UT1−UTC and polar motion.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EarthOrientation {
    /// UT1 − UTC, s.
    pub ut1_minus_utc_s: f64,
    /// Polar motion x, arcsec.
    pub polar_x_arcsec: f64,
    /// Polar motion y, arcsec.
    pub polar_y_arcsec: f64,
}

/// A UTC instant as SOFA's two-part quasi Julian Date.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Utc {
    /// Whole part, days.
    pub jd1: f64,
    /// Fraction, days.
    pub jd2: f64,
}

impl Utc {
    /// Parses `YYYY-MM-DDTHH:MM:SS[.fff][Z]` (UTC); `field` names it in errors.
    pub fn parse(text: &str, field: &str) -> Result<Self> {
        let bad = || {
            SolverError::invalid(
                field,
                format!("'{text}' is not a UTC time like 2026-12-12T22:00:00Z"),
            )
        };
        let t = text.trim().trim_end_matches('Z');
        let (date, time) = t.split_once(['T', ' ']).ok_or_else(bad)?;
        let d: Vec<&str> = date.split('-').collect();
        let h: Vec<&str> = time.split(':').collect();
        if d.len() != 3 || h.len() != 3 {
            return Err(bad());
        }
        let int = |s: &str| s.parse::<i32>().map_err(|_| bad());
        let sec: f64 = h[2].parse().map_err(|_| bad())?;
        if !sec.is_finite() {
            return Err(bad());
        }
        let (jd1, jd2) = sofars::ts::dtf2d(
            "UTC",
            int(d[0])?,
            int(d[1])?,
            int(d[2])?,
            int(h[0])?,
            int(h[1])?,
            sec,
        )
        .map_err(|_| bad())?;
        Ok(Utc { jd1, jd2 })
    }

    /// This instant plus `seconds` (a UTC day is taken as 86 400 s: off by at most the one
    /// second of a leap second inserted in between).
    pub fn plus_seconds(&self, seconds: f64) -> Self {
        Utc {
            jd1: self.jd1,
            jd2: self.jd2 + seconds / 86_400.0,
        }
    }

    /// ISO 8601 text, to the millisecond.
    pub fn to_iso(&self) -> String {
        match sofars::ts::d2dtf("UTC", 3, self.jd1, self.jd2) {
            Ok((y, m, d, f)) => format!(
                "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
                f[0], f[1], f[2], f[3]
            ),
            Err(_) => format!("JD {}", self.jd1 + self.jd2),
        }
    }
}

/// Topocentric azimuth (from north through east) and elevation of `source` at `utc`, rad.
/// No refraction.
pub fn observe(site: &Site, utc: Utc, source: Source, eop: EarthOrientation) -> Result<(f64, f64)> {
    let das2r = std::f64::consts::PI / (180.0 * 3600.0);
    let (aob, zob, ..) = sofars::astro::atco13(
        source.ra_deg.to_radians(),
        source.dec_deg.to_radians(),
        0.0,
        0.0,
        0.0,
        0.0,
        utc.jd1,
        utc.jd2,
        eop.ut1_minus_utc_s,
        site.longitude_deg.to_radians(),
        site.latitude_deg.to_radians(),
        site.height_m,
        eop.polar_x_arcsec * das2r,
        eop.polar_y_arcsec * das2r,
        0.0,
        0.0,
        0.0,
        1.0,
    )
    .map_err(|j| {
        SolverError::invalid("start_utc", format!("SOFA refused the date (status {j})"))
    })?;
    Ok((
        aob.rem_euclid(std::f64::consts::TAU),
        std::f64::consts::FRAC_PI_2 - zob,
    ))
}
