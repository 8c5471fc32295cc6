//! Earth orientation from the IERS: UT1−UTC and polar motion, daily, 1973-01-02 to the end of
//! the predictions (physics.md, "Earth orientation"). The table (`data/iers_eop.csv`) is made
//! by `tools/iers_table.py` from the `astropy-iers-data` package (IERS finals2000A: Bulletin B
//! where final, Bulletin A and its predictions after) and compiled in: nothing is downloaded.
//!
//! Between two days the values are interpolated linearly (at the start of each UTC minute), UT1−UTC as UT1−TAI so that a leap
//! second inside the interval does not smear (TAI−UTC from SOFA's `dat`).

use std::sync::OnceLock;

use crate::astro::utc::Utc;

const TABLE: &str = include_str!("../../data/iers_eop.csv");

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

/// One day of the table: MJD (0h UTC), UT1−UTC (s), polar motion x, y (arcsec).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Day {
    mjd: i64,
    ut1_utc_s: f64,
    x_arcsec: f64,
    y_arcsec: f64,
}

fn table() -> &'static [Day] {
    static DAYS: OnceLock<Vec<Day>> = OnceLock::new();
    DAYS.get_or_init(|| parse(TABLE).unwrap_or_default())
}

/// Decodes the table (see `tools/iers_table.py`): the first MJD from the second header line,
/// then per day three integers, each column differenced twice; summing twice restores
/// UT1−UTC in 10 µs and polar motion in 100 µas. `None` if it is malformed.
fn parse(text: &str) -> Option<Vec<Day>> {
    let mut lines = text.lines();
    lines.next()?;
    let first_mjd: i64 = lines
        .next()?
        .trim_start_matches("# first_mjd ")
        .split(';')
        .next()?
        .trim()
        .parse()
        .ok()?;
    let mut first = [0i64; 3];
    let mut value = [0i64; 3];
    let mut days = Vec::with_capacity(20_100);
    for (k, l) in lines.filter(|l| !l.trim().is_empty()).enumerate() {
        let mut it = l.split(',');
        for c in 0..3 {
            let d: i64 = it.next()?.trim().parse().ok()?;
            first[c] += d;
            value[c] += first[c];
        }
        days.push(Day {
            mjd: first_mjd + k as i64,
            ut1_utc_s: value[0] as f64 * 1e-5,
            x_arcsec: value[1] as f64 * 1e-4,
            y_arcsec: value[2] as f64 * 1e-4,
        });
    }
    Some(days)
}

/// Source line of the compiled table (which package version it came from).
pub fn table_source() -> &'static str {
    TABLE.lines().next().unwrap_or("").trim_start_matches("# ")
}

/// First and last MJD of the table.
pub fn table_range_mjd() -> Option<(i64, i64)> {
    let t = table();
    Some((t.first()?.mjd, t.last()?.mjd))
}

/// TAI − UTC at 0h UTC of `mjd`, s (SOFA).
fn tai_minus_utc(mjd: i64) -> Option<f64> {
    let (y, m, d, _) = sofars::cal::jd2cal(2_400_000.5, mjd as f64).ok()?;
    sofars::ts::dat(y, m, d, 0.0).ok()
}

/// UT1−UTC and polar motion at `utc` from the table; `None` outside it.
pub fn lookup(utc: Utc) -> Option<EarthOrientation> {
    let t = table();
    // Interpolated at the start of the minute (leap seconds fall at a minute's end, so the
    // day and TAI−UTC are unchanged): the values drift by at most a few µs and 10⁻⁶″ a
    // minute, and every instant of a minute shares them, so the sky's astrometry context is
    // computed once a minute (`sky::observe`).
    let mjd = ((utc.jd1 - 2_400_000.5 + utc.jd2) * 1440.0).floor() / 1440.0;
    if !mjd.is_finite() {
        return None;
    }
    let (first, last) = (t.first()?.mjd as f64, t.last()?.mjd as f64);
    if mjd < first || mjd > last {
        return None;
    }
    let i = ((mjd.floor() as i64 - t[0].mjd).max(0) as usize).min(t.len() - 1);
    let a = t[i];
    let Some(&b) = t.get(i + 1) else {
        return Some(EarthOrientation {
            ut1_minus_utc_s: a.ut1_utc_s,
            polar_x_arcsec: a.x_arcsec,
            polar_y_arcsec: a.y_arcsec,
        });
    };
    let f = (mjd - a.mjd as f64) / (b.mjd - a.mjd) as f64;
    let (da, db) = (tai_minus_utc(a.mjd)?, tai_minus_utc(b.mjd)?);
    // UT1 − TAI is continuous across leap seconds.
    let ut1_tai = (a.ut1_utc_s - da) + f * ((b.ut1_utc_s - db) - (a.ut1_utc_s - da));
    let (y, m, d, fd) = sofars::cal::jd2cal(utc.jd1, utc.jd2).ok()?;
    let dat_now = sofars::ts::dat(y, m, d, fd).ok()?;
    Some(EarthOrientation {
        ut1_minus_utc_s: ut1_tai + dat_now,
        polar_x_arcsec: a.x_arcsec + f * (b.x_arcsec - a.x_arcsec),
        polar_y_arcsec: a.y_arcsec + f * (b.y_arcsec - a.y_arcsec),
    })
}

/// Where the Earth-orientation values of a computation came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EopSource {
    /// The compiled IERS table.
    Table,
    /// Given by the request.
    Request,
    /// Some from the request, the rest from the table.
    Mixed,
    /// Zero: the date is outside the table (and the request gave none).
    Zero,
}

impl EopSource {
    /// Name on the wire.
    pub fn as_str(&self) -> &'static str {
        match self {
            EopSource::Table => "iers_table",
            EopSource::Request => "request",
            EopSource::Mixed => "request_and_iers_table",
            EopSource::Zero => "zero_outside_iers_table",
        }
    }
}

/// Earth orientation as a request asks for it: each part given, or from the table.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EopChoice {
    /// UT1 − UTC, s; `None`: the table's.
    pub ut1_minus_utc_s: Option<f64>,
    /// Polar motion `(x, y)`, arcsec; `None`: the table's.
    pub polar_motion_arcsec: Option<(f64, f64)>,
}

impl EopChoice {
    /// Everything from the table.
    pub const TABLE: EopChoice = EopChoice {
        ut1_minus_utc_s: None,
        polar_motion_arcsec: None,
    };

    /// The values at `utc` and where they came from.
    pub fn at(&self, utc: Utc) -> (EarthOrientation, EopSource) {
        let need_table = self.ut1_minus_utc_s.is_none() || self.polar_motion_arcsec.is_none();
        let tab = if need_table { lookup(utc) } else { None };
        let base = tab.unwrap_or_default();
        let eo = EarthOrientation {
            ut1_minus_utc_s: self.ut1_minus_utc_s.unwrap_or(base.ut1_minus_utc_s),
            polar_x_arcsec: self
                .polar_motion_arcsec
                .map_or(base.polar_x_arcsec, |p| p.0),
            polar_y_arcsec: self
                .polar_motion_arcsec
                .map_or(base.polar_y_arcsec, |p| p.1),
        };
        let source = match (need_table, tab.is_some()) {
            (false, _) => EopSource::Request,
            (true, false) => EopSource::Zero,
            (true, true)
                if self.ut1_minus_utc_s.is_none() && self.polar_motion_arcsec.is_none() =>
            {
                EopSource::Table
            }
            (true, true) => EopSource::Mixed,
        };
        (eo, source)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_decodes_to_plausible_values_for_every_day() {
        let t = table();
        assert!(t.len() > 19_000, "{}", t.len());
        assert_eq!(t[0].mjd, 41_684);
        for d in t {
            assert!(d.ut1_utc_s.abs() < 0.95, "{d:?}");
            assert!(d.x_arcsec.abs() < 0.7 && d.y_arcsec.abs() < 0.7, "{d:?}");
        }
        // A leap second (2016-12-31 → 2017-01-01, MJD 57753 → 57754): UT1−UTC jumps by +1 s.
        let a = t[(57_753 - 41_684) as usize];
        let b = t[(57_754 - 41_684) as usize];
        assert!(
            (b.ut1_utc_s - a.ut1_utc_s - 1.0).abs() < 0.01,
            "{a:?} {b:?}"
        );
    }

    #[test]
    fn each_source_is_said_and_a_date_off_the_table_gets_zeros() {
        let at = |t: &str| Utc::parse(t, "t").unwrap();
        let inside = at("2016-12-31T23:59:00Z");
        let (e, s) = EopChoice::TABLE.at(inside);
        assert_eq!(s, EopSource::Table);
        // Across the leap second the interpolation holds UT1 − TAI: no half-second smear.
        let (e2, _) = EopChoice::TABLE.at(at("2017-01-01T00:01:00Z"));
        assert!(
            (e2.ut1_minus_utc_s - e.ut1_minus_utc_s - 1.0).abs() < 1e-3,
            "{e:?} {e2:?}"
        );
        for far in ["1950-06-01T00:00:00Z", "2090-06-01T00:00:00Z"] {
            let (e, s) = EopChoice::TABLE.at(at(far));
            assert_eq!(
                (s, e),
                (EopSource::Zero, EarthOrientation::default()),
                "{far}"
            );
        }
        let given = EopChoice {
            ut1_minus_utc_s: Some(0.25),
            polar_motion_arcsec: None,
        };
        let (e, s) = given.at(inside);
        assert_eq!((s, e.ut1_minus_utc_s), (EopSource::Mixed, 0.25));
        let both = EopChoice {
            ut1_minus_utc_s: Some(0.25),
            polar_motion_arcsec: Some((0.1, 0.2)),
        };
        assert_eq!(both.at(at("2090-06-01T00:00:00Z")).1, EopSource::Request);
    }
}
