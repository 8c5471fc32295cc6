//! UTC instants as SOFA's two-part quasi Julian Date: parsing, arithmetic, ISO text.

use crate::error::{FieldPath, Result, SolverError};

/// First date the sky computations accept.
pub const FIRST_DATE: &str = "1900-01-01";
/// Last date the sky computations accept.
pub const LAST_DATE: &str = "2099-12-31";
/// Julian dates of [`FIRST_DATE`] 00:00 and [`LAST_DATE`] 24:00 UTC.
const FIRST_JD: f64 = 2_415_020.5;
const LAST_JD: f64 = 2_488_069.5;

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
    pub fn parse(text: &str, field: impl Into<FieldPath>) -> Result<Self> {
        Self::parse_text(text).map_err(|reason| SolverError::invalid(field, reason))
    }

    /// [`Utc::parse`], an error being only its reason.
    fn parse_text(text: &str) -> std::result::Result<Self, String> {
        let bad = || format!("'{text}' is not a UTC time like 2026-12-12T22:00:00Z");
        let t = text.trim().trim_end_matches('Z');
        let (date, time) = t.split_once(['T', ' ']).ok_or_else(bad)?;
        let d: Vec<&str> = date.split('-').collect();
        let h: Vec<&str> = time.split(':').collect();
        if d.len() != 3 || h.len() != 3 {
            return Err(bad());
        }
        let int = |s: &str| s.parse::<i32>().map_err(|_| bad());
        // The range first: sofars panics on some absurd years instead of refusing them.
        let year = int(d[0])?;
        if !(1900..=2099).contains(&year) {
            return Err(format!(
                "'{text}' is outside {FIRST_DATE} … {LAST_DATE}, the range of the Earth-orientation models"
            ));
        }
        let sec: f64 = h[2].parse().map_err(|_| bad())?;
        if !sec.is_finite() {
            return Err(bad());
        }
        // A 60th second only in the last minute of a day that ends with a leap second (SOFA
        // `dtf2d` only warns, and would carry it into the next day).
        if sec >= 60.0 {
            let (y, m, dd) = (int(d[0])?, int(d[1])?, int(d[2])?);
            let leap = (|| {
                let (a, b) = sofars::cal::cal2jd(y, m, dd).ok()?;
                let (y2, m2, d2, _) = sofars::cal::jd2cal(a, b + 1.0).ok()?;
                Some(sofars::ts::dat(y2, m2, d2, 0.0).ok()? - sofars::ts::dat(y, m, dd, 0.0).ok()?)
            })()
            .unwrap_or(0.0);
            if !(int(h[0])? == 23 && int(h[1])? == 59 && sec < 60.0 + leap) {
                return Err(format!(
                    "'{text}': seconds must be below 60 (a 60th second exists only at 23:59 \
                         of a day that ends with a leap second)"
                ));
            }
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
        let utc = Utc { jd1, jd2 };
        if !utc.in_sofa_range() {
            return Err(format!(
                "'{text}' is outside {FIRST_DATE} … {LAST_DATE}, the range of the Earth-orientation models"
            ));
        }
        Ok(utc)
    }

    /// True within [`FIRST_DATE`] … [`LAST_DATE`], where the SOFA models used here are
    /// defined (outside, `sofars` refuses, or panics in places).
    pub fn in_sofa_range(&self) -> bool {
        let jd = self.jd1 + self.jd2;
        jd.is_finite() && (FIRST_JD..=LAST_JD).contains(&jd)
    }

    /// Seconds from `earlier` to `self` (a UTC day counted as 86 400 s).
    pub fn seconds_since(&self, earlier: &Utc) -> f64 {
        ((self.jd1 - earlier.jd1) + (self.jd2 - earlier.jd2)) * 86_400.0
    }

    /// The instant `ms` milliseconds after the Unix epoch.
    pub fn from_unix_ms(ms: f64) -> Self {
        Utc {
            jd1: 2_440_587.5,
            jd2: ms / 86_400_000.0,
        }
    }

    /// Milliseconds since the Unix epoch (a UTC day counted as 86 400 s, as Unix time does).
    pub fn unix_ms(&self) -> f64 {
        self.seconds_since(&Utc::from_unix_ms(0.0)) * 1e3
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
