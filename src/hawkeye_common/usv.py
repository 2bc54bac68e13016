"""What every stage knows of a USV: its command limits and the control point ahead of its hull centre.

The sim applies the limits, the controllers saturate their commands at them and the planner plans the approach at
v_max; the planner plans for the control point and the controllers steer it (T of Eq. 7)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_positive


@dataclass(frozen=True)
class UsvLimits:
    """Physical command limits of each USV (docs/design.md, "The paper's scenario")."""

    v_min_mps: float = param(0.0, "lower limit of the forward speed command (< 0 lets the USV back up)", "m/s")
    v_max_mps: float = param(1.5, "upper limit of the forward speed command", "m/s")
    w_max_radps: float = param(10.0, "limit of |yaw rate command|", "rad/s")

    def __post_init__(self) -> None:
        require_finite(self, "v_min_mps", "v_max_mps", "w_max_radps")
        require_positive(self, "v_max_mps", "w_max_radps")
        require(self.v_min_mps < self.v_max_mps, "v_min_mps",
                f"must be < v_max_mps = {self.v_max_mps}, got {self.v_min_mps}")


def saturate(v: ArrayLike, w: ArrayLike, limits: UsvLimits) -> tuple[np.ndarray, np.ndarray]:
    """Clip (v m/s, w rad/s) to [v_min, v_max] x [-w_max, w_max]; non-finite commands raise ValueError."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
        raise ValueError(f"commands must be finite, got v={v!r}, w={w!r}")
    return (
        np.clip(v, limits.v_min_mps, limits.v_max_mps),
        np.clip(w, -limits.w_max_radps, limits.w_max_radps),
    )


@dataclass(frozen=True)
class ControlPointConfig:
    lookahead_m: float = param(0.1, "distance l of the controlled point ahead of the hull centre (T of Eq. 7 "
                               "has l = 1 m; smaller settles the heading faster)", "m")

    def __post_init__(self) -> None:
        require_finite(self, "lookahead_m")
        require_positive(self, "lookahead_m")


def control_point(pose: ArrayLike, lookahead_m: float) -> np.ndarray:
    """World position(s) of the point lookahead_m ahead of the hull centre(s): pose [..., 3] [x, y, yaw] -> [..., 2]."""
    p = np.asarray(pose, dtype=float)
    point = p[..., :2].copy()
    point[..., 0] += lookahead_m * np.cos(p[..., 2])
    point[..., 1] += lookahead_m * np.sin(p[..., 2])
    return point
