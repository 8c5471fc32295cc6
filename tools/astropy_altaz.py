#!/usr/bin/env python3
"""Generates solver/tests/data/altaz_astropy.json: topocentric azimuth/elevation computed with
astropy's AltAz (refraction off: pressure 0), for many sources, sites and dates, with the
UT1-UTC and polar motion astropy used recorded beside each case (the Rust test passes the same).

    pip install astropy && python3 tools/astropy_altaz.py > solver/tests/data/altaz_astropy.json

Offline: astropy's bundled IERS-B table is used (no download), so dates are within its range.
"""
import json
import random

import astropy
import astropy.units as u
from astropy.coordinates import AltAz, EarthLocation, SkyCoord
from astropy.time import Time
from astropy.utils import iers

iers.conf.auto_download = False
iers.conf.auto_max_age = None
table = iers.IERS_B.open()  # bundled, covers 1962 to the package's release

random.seed(20261212)
sites = [
    ("FAST", 25.6529, 106.8566, 1110.0),
    ("Arecibo", 18.3442, -66.7527, 498.0),
    ("Effelsberg", 50.5247, 6.8828, 369.0),
    ("Parkes", -32.9984, 148.2635, 415.0),
    ("equator", 0.0, 0.0, 0.0),
    ("south", -70.0, -30.0, 100.0),
]
dates = ["2005-03-21T00:00:00", "2012-07-01T12:34:56", "2016-12-31T23:00:00",
         "2019-06-15T06:00:00", "2021-11-02T18:30:00"]
cases = []
for (name, lat, lon, h) in sites:
    loc = EarthLocation.from_geodetic(lon * u.deg, lat * u.deg, h * u.m)
    for date in dates:
        t = Time(date, scale="utc")
        dut1 = float(table.ut1_utc(t).to_value(u.s))
        xp, yp = table.pm_xy(t)
        t.delta_ut1_utc = dut1
        for _ in range(4):
            ra = random.uniform(0, 360)
            dec = random.uniform(-89, 89)
            c = SkyCoord(ra=ra * u.deg, dec=dec * u.deg, frame="icrs")
            aa = c.transform_to(AltAz(obstime=t, location=loc, pressure=0 * u.hPa))
            cases.append({
                "site": name, "latitude_deg": lat, "longitude_deg": lon, "height_m": h,
                "utc": date + "Z", "ra_deg": ra, "dec_deg": dec,
                "ut1_minus_utc_s": dut1,
                "polar_x_arcsec": float(xp.to_value(u.arcsec)), "polar_y_arcsec": float(yp.to_value(u.arcsec)),
                "azimuth_deg": float(aa.az.deg), "elevation_deg": float(aa.alt.deg),
            })
print(json.dumps({"source": f"astropy {astropy.__version__} AltAz, pressure 0 (no refraction), IERS-B",
                  "cases": cases}, indent=1))
