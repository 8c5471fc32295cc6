#!/usr/bin/env python3
"""Generates solver/tests/data/altaz_astropy_iers.json: topocentric azimuth/elevation from
astropy's AltAz (refraction off: pressure 0) with astropy's own default Earth orientation
(IERS_Auto on the tables bundled by astropy-iers-data, no download). The Rust test computes the
same positions with feedtrack's compiled IERS table (no UT1-UTC or polar motion given) and
must agree to 0.05 arcsec.

    pip install astropy astropy-iers-data && python3 tools/astropy_altaz_iers.py > solver/tests/data/altaz_astropy_iers.json
"""
import json
import random

import astropy
import astropy.units as u
import astropy_iers_data
from astropy.coordinates import AltAz, EarthLocation, SkyCoord
from astropy.time import Time
from astropy.utils import iers

iers.conf.auto_download = False
iers.conf.auto_max_age = None

random.seed(20261214)
sites = [("FAST", 25.6529, 106.8566, 1110.0), ("Parkes", -32.9984, 148.2635, 415.0),
         ("Effelsberg", 50.5247, 6.8828, 369.0)]
# Across the table: early finals, a leap-second day, recent finals, and predictions.
dates = ["1975-06-01T03:00:00", "1998-12-31T23:30:00", "1999-01-01T00:30:00",
         "2008-08-08T08:08:08", "2016-12-31T12:00:00", "2021-03-15T18:45:00",
         "2026-12-13T10:00:00", "2027-06-30T20:00:00"]
cases = []
for (name, lat, lon, h) in sites:
    loc = EarthLocation.from_geodetic(lon * u.deg, lat * u.deg, h * u.m)
    for date in dates:
        t = Time(date, scale="utc")
        for _ in range(4):
            ra = random.uniform(0, 360)
            dec = random.uniform(-89, 89)
            c = SkyCoord(ra=ra * u.deg, dec=dec * u.deg, frame="icrs")
            aa = c.transform_to(AltAz(obstime=t, location=loc, pressure=0 * u.hPa))
            cases.append({"site": name, "latitude_deg": lat, "longitude_deg": lon, "height_m": h,
                          "utc": date + "Z", "ra_deg": ra, "dec_deg": dec,
                          "azimuth_deg": float(aa.az.deg), "elevation_deg": float(aa.alt.deg)})
print(json.dumps({"source": f"astropy {astropy.__version__} AltAz, pressure 0, default IERS "
                  f"(astropy-iers-data {astropy_iers_data.__version__}, IERS_Auto, no download)",
                  "cases": cases}, indent=1))
