"""feedtrack for Python: the feed-cabin solver over NumPy arrays.

Every answer comes from the Rust crates (``feedtrack-api``, ``feedtrack-solver``) through the
native module ``feedtrack._feedtrack``; this package has no physics of its own. Units are SI
and names are the JSON API's (``unstretched_length_m``, ``tension_anchor_n``, ...).

* ``inverse(system, positions, ...)`` and ``forward(system, lengths, ...)`` solve N poses or N
  sets of cable lengths on every core (the GIL released) and answer a dict of arrays.
* ``modes``, ``trajectory``, ``simulate``, ``plan``, ``cable``, ``request`` take the JSON API's
  requests as dicts and give its answers as dicts (``trajectory`` and ``simulate`` as columns
  of arrays); the request is parsed by the API's own code, so a wrong field gets the same
  ``FeedtrackError`` (``code``, ``message``, ``field``) as ``feedtrack solve`` would print.
* ``system`` arguments are a preset name (``"fast-like"``, ``"paper-3-cable"``) or a full
  system description dict (as ``system(name)`` returns).
"""

from __future__ import annotations

import json
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _feedtrack
from ._feedtrack import MAX_POSES, VIOLATION_KINDS, FeedtrackError

__all__ = [
    "FeedtrackError",
    "MAX_POSES",
    "VIOLATION_KINDS",
    "presets",
    "preset",
    "system",
    "catalogue",
    "workspace",
    "cable",
    "inverse",
    "forward",
    "modes",
    "trajectory",
    "simulate",
    "plan",
    "request",
    "columns",
]

SystemLike = Union[str, Mapping[str, Any]]


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"{type(o).__name__} is not a JSON value")


def _dumps(value: Any) -> str:
    # NaN and infinity are written as JSON cannot hold them, so that the API's parser refuses
    # them with its own error (malformed_json), as the command line would.
    return json.dumps(value, default=_default)


def _system_fields(system: SystemLike) -> Dict[str, Any]:
    if isinstance(system, str):
        return {"preset": system}
    if isinstance(system, Mapping):
        if "preset" in system or "system" in system:
            return dict(system)
        return {"system": dict(system)}
    raise _error("invalid_request", "system: a preset name or a system dict", "system")


def _error(code: str, message: str, field: Optional[str]) -> FeedtrackError:
    """A FeedtrackError raised by this package itself (argument types, before the API)."""
    e = FeedtrackError(message)
    e.code, e.message, e.field = code, message, field
    e.detail = {"code": code, "message": message, "field": field}
    return e


def request(op: str, req: Mapping[str, Any]) -> Dict[str, Any]:
    """Answers one JSON API request exactly as ``feedtrack solve <op>`` does.

    ``op`` is one of ``cable``, ``inverse``, ``forward``, ``modes``, ``trajectory``,
    ``simulate``, ``plan``; ``req`` is the request as a dict (NumPy arrays allowed). The answer
    is the JSON answer as a dict. Raises ``FeedtrackError`` with the API's code and field.
    """
    return json.loads(_feedtrack.request(op, _dumps(req)))


def presets() -> List[Dict[str, Any]]:
    """Every built-in preset (``GET /presets``): name, description, system, default
    trajectory and assumptions."""
    return json.loads(_feedtrack.presets())


def preset(name: str) -> Dict[str, Any]:
    """One preset in full (``GET /presets/{name}``)."""
    return json.loads(_feedtrack.preset(name))


def system(name: str) -> Dict[str, Any]:
    """The system description of preset ``name`` (a dict usable wherever a system is taken,
    e.g. to change a cable's ``ea_n`` and solve the modified system)."""
    return preset(name)["system"]


def catalogue() -> List[Dict[str, Any]]:
    """The built-in source catalogue (``GET /catalogue``): ``name``, ``ra_deg``, ``dec_deg``."""
    return json.loads(_feedtrack.catalogue())


def workspace(
    preset: str, azimuth_step_deg: float = 30.0, zenith_step_deg: float = 5.0
) -> Dict[str, Any]:
    """The tension-feasible region over a preset's focal cap
    (``GET /presets/{name}/workspace``), with ``columns`` of its points added."""
    answer = json.loads(_feedtrack.workspace(preset, float(azimuth_step_deg), float(zenith_step_deg)))
    answer["columns"] = columns(answer["points"])
    return answer


def _with_status(out: Dict[str, Any]) -> Dict[str, Any]:
    """The batch's ``status`` (N,) str array from its indices into the distinct names (the
    array ``np.asarray`` makes of the list of N names, without building that list)."""
    index = out.pop("status_index")
    names = out.pop("status_names")
    out["status"] = np.asarray(names)[index] if len(index) else np.asarray([])
    return out


def _array2(name: str, a: Any, width: Optional[int]) -> np.ndarray:
    """``a`` as a C-contiguous float64 (N, width) array; one row may be given as (width,)."""
    try:
        arr = np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise _error("invalid_request", f"must be an array of numbers: {e}", name) from None
    if arr.ndim == 1 and (width is None or arr.shape[0] == width):
        arr = arr.reshape(1, -1)
    if arr.ndim != 2:
        shape = f"(N, {width})" if width else "(N, C)"
        raise _error("invalid_request", f"must have shape {shape}, got {arr.shape}", name)
    return arr


def inverse(
    system: SystemLike,
    positions: Any,
    quaternions: Any = None,
    velocities: Any = None,
    accelerations: Any = None,
    angular_velocities: Any = None,
    angular_accelerations: Any = None,
    warm: bool = True,
    verdicts: bool = True,
) -> Dict[str, Any]:
    """Solves the inverse problem at N poses (``POST /inverse`` for each), on every core.

    ``positions`` (N, 3) m, ``quaternions`` (N, 4) ``[w, x, y, z]`` unit (default identity),
    optional motions (N, 3): ``velocities`` m/s, ``accelerations`` m/s², ``angular_velocities``
    rad/s, ``angular_accelerations`` rad/s² (world frame).

    Returns a dict of arrays: per pose × cable (N, C) ``unstretched_length_m``,
    ``horizontal_tension_n``, ``vertical_force_body_n``, ``vertical_force_anchor_n``,
    ``anchor_azimuth_deg``, ``tension_body_n``, ``tension_anchor_n``, ``tension_max_n``,
    ``tension_min_n`` (and ``length_rate_m_s``, the winch speeds, when a velocity is given);
    per pose ``feasible`` (N,) bool, ``violations`` (N, 4) bool with columns
    ``violation_kinds`` (min_tension, max_tension, clearance, unstable), ``iterations``,
    ``residual_n``, ``status`` (N,) str: ``ok``, ``limits`` (solved, a verdict broken) or the
    API's error code for that pose (``infeasible``, ``no_equilibrium``, ``cable_geometry``,
    ...), whose row is zeros and whose message is in ``errors`` {row: message}.

    ``warm=True`` (default) solves each pose from the previous one in its piece of the array,
    as a trajectory is solved (the equilibrium continuous with it; fast); ``warm=False`` runs
    the API's whole cold search at every pose, as ``POST /inverse`` does for one (~1 ms each).
    The verdicts (tension limits, clearance of every cable above the reflector, stability)
    are the kinds ``POST /inverse`` reports, each cable's clearance first cleared by a
    certified bound and searched exactly only where the bound cannot clear it; they add about
    1.4 µs of CPU a pose to the ~2 µs of a warm solve (fast-like, README "Python").
    ``verdicts=False`` skips them: the same numbers, without ``feasible``, ``violations`` and
    ``violation_kinds``, and ``status`` ``solved`` for a solved pose.

    An input the API would refuse raises ``FeedtrackError`` naming its row
    (``quaternions[17]``). At most ``MAX_POSES`` poses.
    """
    p = _array2("positions", positions, 3)
    arrays = {
        "quaternions": (quaternions, 4),
        "velocities": (velocities, 3),
        "accelerations": (accelerations, 3),
        "angular_velocities": (angular_velocities, 3),
        "angular_accelerations": (angular_accelerations, 3),
    }
    given = {k: None if a is None else _array2(k, a, w) for k, (a, w) in arrays.items()}
    out = _feedtrack.inverse_batch(
        _dumps(_system_fields(system)), p, warm=bool(warm), verdicts=bool(verdicts), **given
    )
    return _with_status(out)


def forward(
    system: SystemLike,
    lengths: Any,
    initial_pose: Optional[Mapping[str, Any]] = None,
    equilibria: str = "connected",
    warm: bool = False,
) -> Union[Dict[str, Any], List[Dict[str, Any]]]:
    """Solves the forward problem for N sets of unstretched lengths (``POST /forward`` each).

    ``lengths`` (N, C) m. ``equilibria="connected"`` (default): the equilibrium reached from
    the system's home pose (or ``initial_pose``, a pose dict as on the wire) for each row, on
    every core; a dict of arrays as ``inverse`` gives, plus ``position_m`` (N, 3) and
    ``quaternion_wxyz`` (N, 4) of the found pose. ``warm=True`` starts each row from the one
    before instead (faster along a path; the same branch when the rows are close).

    ``equilibria="all"``: every equilibrium of each row (24 starts and deflation, stable ones
    first), a list of N answers exactly as ``POST /forward`` gives them (dicts).
    """
    sysf = _system_fields(system)
    if equilibria == "all":
        rows = _array2("lengths", lengths, None)
        out = []
        for row in rows:
            req = dict(sysf, unstretched_lengths_m=row.tolist(), equilibria="all")
            if initial_pose is not None:
                req["initial_pose"] = initial_pose
            out.append(request("forward", req))
        return out
    if equilibria != "connected":
        raise _error(
            "invalid_request",
            f'unknown variant "{equilibria}", expected "connected" or "all"',
            "equilibria",
        )
    arr = _array2("lengths", lengths, None)
    init = None if initial_pose is None else _dumps(initial_pose)
    out = _feedtrack.forward_batch(_dumps(sysf), arr, init, warm=bool(warm))
    return _with_status(out)


def _pose(pose: Any) -> Any:
    if isinstance(pose, Mapping):
        return dict(pose)
    p = np.asarray(pose, dtype=np.float64).ravel()
    if p.shape[0] == 3:
        return {"position_m": p.tolist()}
    if p.shape[0] == 7:
        return {"position_m": p[:3].tolist(), "orientation": {"quaternion_wxyz": p[3:].tolist()}}
    raise _error(
        "invalid_request", "pose: a pose dict, a position (3) or position + quaternion (7)", "pose"
    )


def modes(
    system: SystemLike,
    pose: Any,
    cable_model: str = "dynamic",
    **fields: Any,
) -> Dict[str, Any]:
    """Stiffness, mass matrix, natural modes and (with ``load``) the deflection at a pose
    (``POST /modes``). ``pose``: a pose dict, a position (3,) or position + quaternion (7,).
    ``cable_model``: ``"dynamic"`` (the coupled cabin–cable lumped-mass model, default) or
    ``"quasi_static"``; further request fields (``count``, ``segments``, ``load``,
    ``motion``) as keywords. ``stiffness`` and ``mass_matrix`` come back as arrays."""
    req = dict(_system_fields(system), pose=_pose(pose), cable_model=cable_model, **fields)
    answer = request("modes", req)
    for k in ("stiffness", "mass_matrix"):
        answer[k] = np.asarray(answer[k], dtype=np.float64)
    return answer


def cable(**fields: Any) -> Dict[str, Any]:
    """One cable (``POST /cable``): ``span_m``, ``rise_m``, ``weight_n_per_m``, ``ea_n``, and
    ``unstretched_length_m`` or ``horizontal_tension_n``."""
    return request("cable", fields)


def columns(samples: Sequence[Mapping[str, Any]]) -> Dict[str, np.ndarray]:
    """A list of samples (dicts as the API gives them) as columns: each number or list of
    numbers becomes an array with one row per sample; a list of per-cable dicts
    (``cables``) becomes one (N, C) array per field; strings become arrays of str. Nested
    dicts (``pose``) are flattened with ``.``: ``pose.position_m`` (N, 3). A field missing
    from some samples is left out."""
    flat: List[Dict[str, Any]] = []
    for s in samples:
        row: Dict[str, Any] = {}
        _flatten(s, "", row)
        flat.append(row)
    if not flat:
        return {}
    keys = [k for k in flat[0] if all(k in r for r in flat)]
    out: Dict[str, np.ndarray] = {}
    for k in keys:
        try:
            out[k] = np.asarray([r[k] for r in flat])
        except ValueError:
            continue  # ragged (e.g. a per-sample list of violations): left to the samples
    return out


def _flatten(v: Any, prefix: str, out: Dict[str, Any]) -> None:
    if isinstance(v, Mapping):
        for k, x in v.items():
            _flatten(x, f"{prefix}{k}" if not prefix else f"{prefix}.{k}", out)
    elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
        if prefix.endswith("violations"):
            out[prefix] = [x.get("kind") for x in v]
            return
        per: Dict[str, List[Any]] = {}
        for x in v:
            row: Dict[str, Any] = {}
            _flatten(x, "", row)
            for k, val in row.items():
                per.setdefault(k, []).append(val)
        for k, vals in per.items():
            if len(vals) == len(v):
                out[f"{prefix}.{k}"] = vals
    else:
        out[prefix] = v


def trajectory(system: SystemLike, spec: Mapping[str, Any], **fields: Any) -> Dict[str, Any]:
    """A trajectory (``POST /trajectory``): ``spec`` is its ``trajectory`` object
    (``{"type": "circle", ...}``, ``waypoints``, ``samples``, ``track``, ``focal_arc``);
    further request fields (``detail``, ``modes``, ``curve_points``) as keywords.

    Returns the API's answer with ``columns`` added: the samples as arrays, one row per
    sample (``t_s`` (N,), ``status`` (N,) str, ``pose.position_m`` (N, 3),
    ``cables.unstretched_length_m`` and ``cables.length_rate_m_s`` (N, C), ...)."""
    req = dict(_system_fields(system), trajectory=dict(spec), **fields)
    answer = request("trajectory", req)
    answer["columns"] = columns(answer.get("samples", []))
    return answer


def simulate(req: Mapping[str, Any]) -> Dict[str, Any]:
    """A simulation of the cabin on its cables in motion (``POST /simulate``; the request as
    on the wire). Returns the API's answer with ``columns`` added: the samples as arrays
    (``t_s`` (N,), ``pose.position_m`` (N, 3), ``cables.tension_body_n`` (N, C), ...)."""
    answer = request("simulate", req)
    answer["columns"] = columns(answer.get("samples", []))
    return answer


def plan(req: Mapping[str, Any]) -> Dict[str, Any]:
    """A night's observing plan (``POST /plan``; the request as on the wire): observations of
    sky sources joined by slews, each item checked and reported."""
    return request("plan", req)
