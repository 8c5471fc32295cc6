"""Type stubs of feedtrack (the package's public functions); see the docstrings in
``feedtrack/__init__.py``."""

from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

SystemLike = Union[str, Mapping[str, Any]]
ArrayLike = npt.ArrayLike

MAX_POSES: int
VIOLATION_KINDS: List[str]

class FeedtrackError(Exception):
    """An error of the feedtrack API."""

    code: str
    """The API's error code: ``invalid_request``, ``invalid_input``, ``infeasible``, ..."""
    message: str
    field: Optional[str]
    """The request field to blame (``pose.position_m``, ``quaternions[17]``), or None."""
    detail: Dict[str, Any]
    """The JSON API's whole ``error`` object."""

def request(op: str, req: Mapping[str, Any]) -> Dict[str, Any]: ...
def presets() -> List[Dict[str, Any]]: ...
def preset(name: str) -> Dict[str, Any]: ...
def system(name: str) -> Dict[str, Any]: ...
def catalogue() -> List[Dict[str, Any]]: ...
def workspace(
    preset: str, azimuth_step_deg: float = ..., zenith_step_deg: float = ...
) -> Dict[str, Any]: ...
def inverse(
    system: SystemLike,
    positions: ArrayLike,
    quaternions: Optional[ArrayLike] = ...,
    velocities: Optional[ArrayLike] = ...,
    accelerations: Optional[ArrayLike] = ...,
    angular_velocities: Optional[ArrayLike] = ...,
    angular_accelerations: Optional[ArrayLike] = ...,
    warm: bool = ...,
    verdicts: bool = ...,
) -> Dict[str, Any]:
    """N poses → dict of arrays: (N, C) ``unstretched_length_m``, ``horizontal_tension_n``,
    ``vertical_force_body_n``, ``vertical_force_anchor_n``, ``anchor_azimuth_deg``,
    ``tension_body_n``, ``tension_anchor_n``, ``tension_max_n``, ``tension_min_n``
    (+ ``length_rate_m_s`` when moving); (N,) ``feasible``, ``iterations``, ``residual_n``,
    ``status``; (N, 4) ``violations``; ``violation_kinds``; ``errors`` {row: message}."""
    ...

def forward(
    system: SystemLike,
    lengths: ArrayLike,
    initial_pose: Optional[Mapping[str, Any]] = ...,
    equilibria: str = ...,
    warm: bool = ...,
) -> Union[Dict[str, Any], List[Dict[str, Any]]]: ...
def modes(system: SystemLike, pose: Any, cable_model: str = ..., **fields: Any) -> Dict[str, Any]: ...
def cable(**fields: Any) -> Dict[str, Any]: ...
def columns(samples: Sequence[Mapping[str, Any]]) -> Dict[str, np.ndarray]: ...
def trajectory(system: SystemLike, spec: Mapping[str, Any], **fields: Any) -> Dict[str, Any]: ...
def simulate(req: Mapping[str, Any]) -> Dict[str, Any]: ...
def plan(req: Mapping[str, Any]) -> Dict[str, Any]: ...
