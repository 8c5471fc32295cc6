//! Sky → feed: where a source is in the sky of a site, and where the feed must be to observe it.
//!
//! The topocentric azimuth (from north through east) and elevation of a source given by its ICRS
//! right ascension and declination (J2000) come from the IAU SOFA algorithms as implemented by
//! the `sofars` crate (`atco13`: ICRS → observed), with refraction off (pressure 0) and
//! optional UT1−UTC and polar motion (0 by default). The feed then sits on the focal sphere at
//! `C − (R − f) s` (`Reflector::focal_pose`).

use nalgebra::Vector3;

use crate::astro::iers::EarthOrientation;
use crate::astro::utc::{FIRST_DATE, LAST_DATE, Utc};
use crate::error::{FieldPath, Result, SolverError};
use crate::system::Site;

/// A source in the ICRS.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Source {
    /// Right ascension (J2000), deg.
    pub ra_deg: f64,
    /// Declination (J2000), deg.
    pub dec_deg: f64,
}

/// The star-independent astrometry (SOFA `apco13`: precession-nutation, the Earth's position
/// and velocity, the site) of the last instant observed on this thread.
#[derive(Clone, Copy)]
struct SkyContext {
    site: (f64, f64, f64),
    eop: EarthOrientation,
    /// The whole minute it was computed for.
    grid: Utc,
    astrom: sofars::astro::IauAstrom,
}

thread_local! {
    static SKY: std::cell::RefCell<Option<SkyContext>> = const { std::cell::RefCell::new(None) };
}

/// The astrometry context is computed for the start of each UTC minute and used for every
/// instant of that minute, only its Earth rotation angle brought up to date (SOFA `aper13`),
/// s. What it leaves behind is the diurnal aberration's turn with the Earth, ≤ 0.32″ · 2π ·
/// 60 s / 1 sidereal day ≈ 0.0014″, and slower drifts (precession, nutation, annual
/// aberration) far below that. The answer depends only on the question (not on what was
/// asked before, nor on the thread): the context is a function of the minute, the site and
/// the Earth orientation.
pub const SKY_CONTEXT_S: f64 = 60.0;

/// For a source's pass ([`sky_pass`]: where it is over a day, when it is within a zenith
/// limit) the context is computed once an hour: what that leaves behind is the diurnal
/// aberration's turn, ≤ 0.32″ · 2π · 3600 s / 1 sidereal day ≈ 0.09″, and the annual
/// aberration's drift, ≈ 20.5″ · 2π / 8766 h ≈ 0.015″ — a few milliseconds of time at the
/// sidereal rate, far inside the windows' 1 s resolution.
pub const PASS_CONTEXT_S: f64 = 3600.0;

/// The start of `utc`'s `grid_s` interval (on the quasi-JD scale SOFA uses).
fn minute_of(utc: Utc, grid_s: f64) -> Utc {
    let days = (utc.jd1 - 2_451_545.0) + utc.jd2;
    let per_day = 86_400.0 / grid_s;
    Utc {
        jd1: 2_451_545.0,
        jd2: (days * per_day).floor() / per_day,
    }
}

/// Topocentric azimuth (from north through east) and elevation of `source` at `utc`, rad.
/// No refraction.
///
/// IAU SOFA (`sofars`): `apco13` + `atciq` + `atioq`, which is `atco13` with the expensive
/// astrometry context computed once per minute ([`SKY_CONTEXT_S`]) for the same site and Earth
/// orientation, so a track sampled every second computes the full precession-nutation once a
/// minute. A date the models refuse is an [`SolverError::InvalidInput`] of the empty path:
/// only the caller knows which field the instant came from, and puts it there
/// ([`SolverError::under`]).
pub fn observe(site: &Site, utc: Utc, source: Source, eop: EarthOrientation) -> Result<(f64, f64)> {
    #[cfg(test)]
    OBSERVED.with(|n| n.set(n.get() + 1));
    observe_on_grid(site, utc, source, eop, SKY_CONTEXT_S)
}

#[cfg(test)]
thread_local! {
    /// How many times [`observe`] ran on this thread (for the tests that a track's sample is
    /// observed once).
    pub(crate) static OBSERVED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// [`observe`] with the astrometry context computed once every `grid_s`.
fn observe_on_grid(
    site: &Site,
    utc: Utc,
    source: Source,
    eop: EarthOrientation,
    grid_s: f64,
) -> Result<(f64, f64)> {
    if !utc.in_sofa_range() {
        return Err(SolverError::invalid(
            FieldPath::root(),
            format!(
                "{} is outside {FIRST_DATE} … {LAST_DATE}, the range of the Earth-orientation models",
                utc.to_iso()
            ),
        ));
    }
    let das2r = std::f64::consts::PI / (180.0 * 3600.0);
    let key_site = (site.longitude_deg, site.latitude_deg, site.height_m);
    let grid = minute_of(utc, grid_s);
    let cached = SKY.with(|c| {
        c.borrow().as_ref().and_then(|k| {
            (k.site == key_site && k.eop == eop && k.grid == grid).then_some(k.astrom)
        })
    });
    let context = match cached {
        Some(a) => a,
        None => {
            // `sofars` panics on some inputs it should refuse: whatever slips past the checks
            // above becomes an error, never a panic of the caller (on targets that unwind).
            let call = std::panic::catch_unwind(|| {
                let mut astrom = sofars::astro::IauAstrom::default();
                let mut eo = 0.0;
                sofars::astro::apco13(
                    grid.jd1,
                    grid.jd2,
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
                    &mut astrom,
                    &mut eo,
                )
                .map(|_| astrom)
            });
            let astrom = call
                .map_err(|_| SolverError::invalid(FieldPath::root(), "SOFA failed on this date"))?
                .map_err(|j| {
                    SolverError::invalid(
                        FieldPath::root(),
                        format!("SOFA refused the date (status {j})"),
                    )
                })?;
            SKY.with(|c| {
                *c.borrow_mut() = Some(SkyContext {
                    site: key_site,
                    eop,
                    grid,
                    astrom,
                })
            });
            astrom
        }
    };
    // Brought to this instant: the Earth rotation angle from its own UT1.
    let mut astrom = context;
    let (u1, u2) = sofars::ts::utcut1(utc.jd1, utc.jd2, eop.ut1_minus_utc_s).map_err(|j| {
        SolverError::invalid(
            FieldPath::root(),
            format!("SOFA refused the date (status {j})"),
        )
    })?;
    sofars::astro::aper13(u1, u2, &mut astrom);
    let (ri, di) = sofars::astro::atciq(
        source.ra_deg.to_radians(),
        source.dec_deg.to_radians(),
        0.0,
        0.0,
        0.0,
        0.0,
        &mut astrom,
    );
    let (aob, zob, ..) = sofars::astro::atioq(ri, di, &astrom);
    Ok((
        aob.rem_euclid(std::f64::consts::TAU),
        std::f64::consts::FRAC_PI_2 - zob,
    ))
}

/// A short catalogue of well-known radio sources, J2000 positions rounded to about an
/// arcsecond. **Assumption:** typed from standard catalogues for demonstrations and defaults;
/// check a catalogue before using them for real pointing.
pub const CATALOGUE: [(&str, f64, f64); 11] = [
    ("Crab Nebula (Tau A)", 83.633_08, 22.014_5),
    ("Cas A", 350.850_0, 58.815_0),
    ("Cyg A", 299.868_2, 40.733_9),
    ("Vir A (M87)", 187.705_9, 12.391_1),
    ("3C 273", 187.277_9, 2.052_4),
    ("3C 286", 202.784_5, 30.509_2),
    ("3C 48", 24.422_1, 33.159_8),
    ("PSR B0329+54", 53.247_4, 54.578_8),
    ("PSR B1937+21", 294.910_7, 21.583_1),
    ("Orion Nebula (M42)", 83.822_1, -5.391_1),
    ("Sgr A*", 266.416_8, -29.007_8),
];

/// Seconds from `utc` until `source` is beyond `max_zenith_deg` (to 1 s, from its pass
/// sampled every `step_s` up to `horizon_s`; `horizon_s` if it stays observable, 0 if it is not
/// observable at `utc`).
pub fn observable_for(
    site: &Site,
    utc: Utc,
    source: Source,
    max_zenith_deg: f64,
    step_s: f64,
    horizon_s: f64,
) -> f64 {
    sky_pass(site, utc, source, max_zenith_deg, step_s, horizon_s)
        .windows
        .first()
        .filter(|w| w.0 == 0.0)
        .map_or(0.0, |w| w.1)
}

/// Where `source` stands over `site` from `from` on: `n` az/el points (rad) `step_s` apart, and
/// the windows (seconds from `from`, refined to 1 s) in which its zenith angle is within
/// `max_zenith_deg`. Instants the models refuse count as not observable.
#[derive(Debug, Clone, PartialEq)]
pub struct SkyPass {
    /// Azimuth and elevation, rad, at `k · step_s` from the start (`None` where refused).
    pub points: Vec<Option<(f64, f64)>>,
    /// Observable windows `[start, end]`, s from the start, in order.
    pub windows: Vec<(f64, f64)>,
}

/// The source's pass over `site` for `horizon_s` from `from` (see [`SkyPass`]).
pub fn sky_pass(
    site: &Site,
    from: Utc,
    source: Source,
    max_zenith_deg: f64,
    step_s: f64,
    horizon_s: f64,
) -> SkyPass {
    let step = step_s.max(1.0);
    let n = (horizon_s.max(0.0) / step).floor() as usize + 1;
    let at = |t: f64| {
        let u = from.plus_seconds(t);
        // The Earth orientation of the hour's start, as its context (UT1−UTC changes by
        // about a millisecond a day: nothing here).
        let eop = crate::astro::iers::EopChoice::TABLE
            .at(minute_of(u, PASS_CONTEXT_S))
            .0;
        observe_on_grid(site, u, source, eop, PASS_CONTEXT_S).ok()
    };
    let up =
        |p: Option<(f64, f64)>| p.is_some_and(|(_, el)| 90.0 - el.to_degrees() <= max_zenith_deg);
    let points: Vec<Option<(f64, f64)>> = (0..n).map(|k| at(k as f64 * step)).collect();
    // The instant where `up` changes between a and b (a's state differs from b's), to 1 s.
    let edge = |mut a: f64, mut b: f64| {
        let rising = !up(at(a));
        while b - a > 1.0 {
            let m = 0.5 * (a + b);
            if up(at(m)) == rising {
                b = m;
            } else {
                a = m;
            }
        }
        if rising { b } else { a }
    };
    // The windows from the grid, and the horizon's own end when it falls between two points.
    let mut times: Vec<f64> = (0..n).map(|k| k as f64 * step).collect();
    let mut states: Vec<bool> = points.iter().map(|&p| up(p)).collect();
    let end = horizon_s.max(0.0);
    if end > times[n - 1] + 1e-9 {
        times.push(end);
        states.push(up(at(end)));
    }
    let mut windows = Vec::new();
    let mut open = states[0].then_some(0.0);
    for k in 1..times.len() {
        let (was, is) = (states[k - 1], states[k]);
        let (a, b) = (times[k - 1], times[k]);
        if !was && is {
            open = Some(edge(a, b));
        } else if was
            && !is
            && let Some(s) = open.take()
        {
            windows.push((s, edge(a, b)));
        }
    }
    if let Some(s) = open {
        windows.push((s, times[times.len() - 1]));
    }
    SkyPass { points, windows }
}

/// Earth's rotation rate relative to the stars (sidereal), rad/s.
pub const EARTH_RATE_RAD_S: f64 = 7.292_115_146_706_979e-5;

/// Unit vector (east, north, up) of azimuth `az` (from north through east) and elevation `el`.
pub fn enu(az: f64, el: f64) -> Vector3<f64> {
    Vector3::new(el.cos() * az.sin(), el.cos() * az.cos(), el.sin())
}

/// Azimuth (from north through east) and zenith angle of a unit vector (east, north, up).
pub fn az_zen(s: &Vector3<f64>) -> (f64, f64) {
    (
        s.x.atan2(s.y).rem_euclid(std::f64::consts::TAU),
        s.z.clamp(-1.0, 1.0).acos(),
    )
}

/// The north celestial pole in the site's east-north-up frame.
pub fn celestial_pole(site: &Site) -> Vector3<f64> {
    let phi = site.latitude_deg.to_radians();
    Vector3::new(0.0, phi.cos(), phi.sin())
}
