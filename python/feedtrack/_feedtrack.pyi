"""The native module (PyO3); use the functions of ``feedtrack`` instead."""

from typing import Any, Dict, List, Optional

import numpy as np
import numpy.typing as npt

MAX_POSES: int
VIOLATION_KINDS: List[str]
STATUSES: List[str]

class FeedtrackError(Exception):
    code: str
    message: str
    field: Optional[str]
    detail: Dict[str, Any]

def request(op: str, text: str) -> str: ...
def presets() -> str: ...
def preset(name: str) -> str: ...
def catalogue() -> str: ...
def workspace(preset: str, azimuth_step_deg: float, zenith_step_deg: float) -> str: ...
def inverse_batch(
    system: str,
    positions: npt.NDArray[np.float64],
    quaternions: Optional[npt.NDArray[np.float64]] = ...,
    velocities: Optional[npt.NDArray[np.float64]] = ...,
    accelerations: Optional[npt.NDArray[np.float64]] = ...,
    angular_velocities: Optional[npt.NDArray[np.float64]] = ...,
    angular_accelerations: Optional[npt.NDArray[np.float64]] = ...,
    warm: bool = ...,
    verdicts: bool = ...,
) -> Dict[str, Any]: ...
def forward_batch(
    system: str,
    lengths: npt.NDArray[np.float64],
    initial_pose: Optional[str] = ...,
    warm: bool = ...,
) -> Dict[str, Any]: ...
