"""Schemathesis hooks for feedtrack's API (see tools/openapi_check.sh).

The built-in `positive_data_acceptance` check expects every schema-valid request to succeed.
For this API that cannot hold: a schema can say "a positive mass, three coordinates", but not
"a pose this cable system can hold". So this file replaces that check with a stricter-in-spirit
one: a schema-valid request must be answered with success, or refused with

* a *physics* verdict (`infeasible`, `no_equilibrium`, `cable_geometry`, `not_observable`),
* `not_finite` (inputs whose answer is beyond floating point, e.g. a 1e308 m span),
* a *budget* (`too_many_samples`), or
* `not_found` (a schedule id that is not stored), or
* `invalid_input` for one of the cross-field or non-linear constraints listed in
  INEXPRESSIBLE below (each with the reason JSON Schema cannot state it).

Anything else (a shape error, a range the schema could have stated) is a failure.

UTC instants: the schema states `format: date-time` with a pattern that narrows RFC 3339 to
what the server takes (`Z` only, 1900-2099, no 60th second, at most 9 decimals). The server's
parser is more lenient than that (it also takes a space for `T`, no `Z`, surrounding white
space), so a request the schema calls invalid may be answered: no check here relies on the
server refusing those.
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

# field regex -> why the schema cannot state it. Only constraints JSON Schema has no words for
# stay here: between fields or array items, non-linear, of the chosen system, of the server's
# configuration or of the time of the request. (Dates, durations, names, cursors, preset names
# and list lengths are in the schema; a schema-valid request refused for one of those is a
# failure.)
INEXPRESSIBLE = {
    r"(^|\.)inertia_kg_m2$": "symmetric positive definite (eigenvalues of the matrix)",
    r"(^|\.)orientation(\.quaternion_wxyz|\.axis|\.angle_deg)?$": "a unit quaternion (its norm), "
    "an axis of any length but zero with its angle, and when all three forms are given the same "
    "rotation (a relation between the fields' values)",
    r"(^|\.)tension_limits_n$": "min < max (a relation between two items)",
    r"(^|\.)weight_n_per_m$": "with linear_density_kg_per_m, its product with gravity_m_s2 must be a "
    "finite number > 0 (a product of two fields)",
    r"^unstretched_lengths_m$": "one length per cable: of the chosen system (forward), of the live "
    "preset in the server's configuration (telemetry)",
    r"^tensions_n$": "one tension per cable of the live preset (the server's configuration)",
    r"^(system\.)?cables$": "as many cables as the body's degrees of freedom (3 for a point mass, 6 "
    "with an inertia)",
    r"(^|\.)(waypoints|samples)(\[\d+\])?(\.t_s)?$": "times strictly increasing (a relation between "
    "items)",
    r"^utc$": "at most 5 s ahead of the server's clock (the time of the request)",
    r"^plan\.observations\[\d+\]\.(start_utc|duration_s)$": "a stored schedule's observations in "
    "time order without overlap, each ending within the sky models' dates (start plus duration)",
    r"(^|\.)zenith_(start|end)_deg$": "within the chosen system's zenith limit",
    r"^Idempotency-Key$": "not used in the last 24 h for another request (what the server stored)",
    r"^end_utc$": "activating a schedule that has not ended yet (the time of the request)",
    r"^plan\.preset$": "activating a schedule of the live run's preset (the server's configuration)",
    r"^equilibria$": '"all" for systems of at most 64 cables (the length of another field)',
    r"^preset$": "a preset with a reflector for the workspace map: the schema's enum states it, "
    "but stateful runs fill the path from GET /presets through an inferred link, past the enum",
    r"^trajectory\.type$": "a track needs a system with a reflector and a site, a focal arc one with "
    "a reflector (the preset or system chosen in another field)",
    r"^(winches|loads)\.t_s(\[\d+\])?$": "times strictly increasing (a relation between items)",
    r"^winches\.unstretched_lengths_m(\[\d+\])?$": "one row per instant of t_s and one length per "
    "cable of the chosen system (other fields); what the rows pay out within the model's segment bound "
    "(their ratio to the starting equilibrium's lengths)",
    r"^loads\.(force_n|moment_n_m)$": "one vector per instant of t_s (the length of another field)",
    r"^segments$": "at most 2400 segments over all the cables of the chosen system (a product with "
    "the cable count, another field)",
    r"^(winches|initial_pose)$": "not in a closed loop: a simulation with a trajectory starts in its "
    "first pose and makes its own winch commands (another field)",
    r"^(control|disturbances|budget)$": "only in a closed loop: with a trajectory (another field)",
    r"^control\.rate_hz$": "at most 36 000 controller updates per run (a product with duration_s)",
    r"^(plan\.)?simulate\.(duration_s|control\.rate_hz)$": "a plan's closed loops make at most "
    "36 000 controller updates in all (a sum over the observations' durations times the rate)",
}


# A simulation's cost grows with its simulated time, samples, segments and steps; a schema-valid
# one can take the server's whole budget (seconds of CPU, a 100 MB answer), which is what the
# budget tests are for, not the contract check. Positive cases of POST /simulate are kept small
# here: at most 5 s simulated and 51 samples, steps of at least 0.01 s, at most 20 segments per
# cable (each number stays within its schema's range, so the case stays schema-valid). Negative
# cases are left as generated.
SIMULATE = "/api/v1/simulate"
# A plan's closed-loop prediction likewise: at most 5 s of each observation simulated.
PLAN = "/api/v1/plan"
SCHEDULES = "/api/v1/schedules"


@schemathesis.hook
def map_case(ctx, case):
    meta = case.meta
    if (
        case.operation.path not in (SIMULATE, PLAN, SCHEDULES)
        or meta is None
        or not meta.generation.mode.is_positive
        or not isinstance(case.body, dict)
    ):
        return case
    body = case.body
    number = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool)
    if case.operation.path in (PLAN, SCHEDULES):
        plan = body.get("plan") if case.operation.path == SCHEDULES else body
        sim = plan.get("simulate") if isinstance(plan, dict) else None
        if isinstance(sim, dict):
            sim["duration_s"] = min(sim["duration_s"], 5) if number(sim.get("duration_s")) else 5
        return case
    if number(body.get("duration_s")):
        body["duration_s"] = min(body["duration_s"], 5)
        if number(body.get("output_step_s")):
            body["output_step_s"] = min(max(body["output_step_s"], body["duration_s"] / 50), 3600)
    step = body.get("step")
    if isinstance(step, dict) and number(step.get("max_step_s")):
        step["max_step_s"] = max(step["max_step_s"], 0.01)
    seg = body.get("segments")
    if number(seg):
        body["segments"] = min(seg, 20)
    elif isinstance(seg, dict) and number(seg.get("max_frequency_hz")):
        seg["max_frequency_hz"] = min(seg["max_frequency_hz"], 0.1)
    return case


def _allowed(status: int, body) -> bool:
    try:
        err = body["error"]
        code, field = err["code"], err.get("field") or ""
    except (TypeError, KeyError):
        return False
    if status == 404 and code == "not_found":
        return True
    # The server's state, not the request: the live run changed less than 500 ms ago (a
    # stateful sequence activates and deactivates schedules back to back).
    if status == 429 and code == "rate_limited":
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
