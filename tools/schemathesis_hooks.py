"""Schemathesis hooks for feedtrack's API (see tools/openapi_check.sh).

The built-in `positive_data_acceptance` check expects every schema-valid request to succeed.
For this API that cannot hold: a schema can say "a positive mass, three coordinates", but not
"a pose this cable system can hold". So this file replaces that check with a stricter-in-spirit
one: a schema-valid request must be answered with success, or refused with

* a *physics* verdict (`infeasible`, `no_equilibrium`, `cable_geometry`, `not_observable`),
* `not_finite` (inputs whose answer is beyond floating point, e.g. a 1e308 m span),
* a *budget* (`too_many_samples`), or
* `not_found` (an unknown preset name: the names are free strings in the schema), or
* `invalid_input` for one of the cross-field or non-linear constraints listed in
  INEXPRESSIBLE below (each with the reason JSON Schema cannot state it).

Anything else (a shape error, a range the schema could have stated) is a failure.
"""

import re

import schemathesis

PHYSICS = {
    "infeasible",
    "no_equilibrium",
    "cable_geometry",
    "not_observable",
    "not_finite",
    "too_many_samples",
    "time_limit",
}

# field regex -> why the schema cannot state it
INEXPRESSIBLE = {
    r"(^|\.)inertia_kg_m2$": "symmetric positive definite (a property of the matrix)",
    r"(^|\.)orientation(\.quaternion_wxyz|\.axis|\.angle_deg)?$": "unit norm / non-zero axis / consistent forms",
    r"(^|\.)tension_limits_n$": "min < max",
    r"(^|\.)weight_n_per_m$": "exactly one of weight_n_per_m and linear_density_kg_per_m",
    r"^(\[\d+\]\.)?unstretched_length_m$": "exactly one of unstretched_length_m and horizontal_tension_n",
    r"^unstretched_lengths_m$": "one length per cable of the chosen system",
    r"^(system\.)?cables$": "as many cables as the body's degrees of freedom (3 or 6)",
    r"(^|\.)(waypoints|samples)(\[\d+\])?(\.t_s)?$": "times strictly increasing",
    r"(^|\.)(start_utc|utc|from|to)$": "a UTC date SOFA accepts (1900..2100) in RFC 3339",
    r"^name$": "not blank once trimmed, no control or invisible characters (a schedule's name)",
    r"^after$": "a cursor the server gave (x-feedtrack-next-after), not any digits",
    r"^plan\.observations(\[\d+\]\.(start_utc|duration_s|source\.name))?$": "a stored schedule: at most 250 observations in time order without overlap, each longer than 0 s and ending within the sky models' dates, names without invisible characters",
    r"(^|\.)source\.name$": "no control or invisible characters",
    r"(^|\.)zenith_(start|end)_deg$": "within the chosen system's zenith limit",
    r"^trajectory\.type$": "the trajectory type needs a reflector/site the system may not have",
    r"^preset$": "a preset with a reflector and a site (plans, workspace maps)",
    r"^(system\.)?home_pose": "pose checks as for orientation",
}


def _allowed(status: int, body) -> bool:
    try:
        err = body["error"]
        code, field = err["code"], err.get("field") or ""
    except (TypeError, KeyError):
        return False
    if status == 404 and code == "not_found":
        return True
    if status == 422 and code in PHYSICS:
        return True
    if status == 422 and code in ("invalid_input", "invalid_request"):
        return any(re.search(rx, field) for rx in INEXPRESSIBLE)
    return False


@schemathesis.check
def schema_valid_requests_are_answered(ctx, response, case):
    meta = case.meta
    if meta is None or not meta.generation.mode.is_positive:
        return None
    if response.status_code < 400:
        return None
    try:
        body = response.json()
    except Exception:
        body = None
    if _allowed(response.status_code, body):
        return None
    raise AssertionError(
        f"a schema-valid request was refused with {response.status_code}: {response.text[:300]}"
    )
