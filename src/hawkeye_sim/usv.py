"""The kinematic USV plant (paper Eq. 6-7): the unicycle, drifted by the sea and the current."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.kinematics import step_unicycle


def step_drifting_unicycle(state: ArrayLike, v: ArrayLike, w: ArrayLike, dt: float, drift: ArrayLike) -> np.ndarray:
    """step_unicycle plus a drift velocity (N, 2) in m/s (waves, current) held over dt: x_dot = v cos(yaw) + d_x,
    y_dot = v sin(yaw) + d_y, yaw_dot = w; exact for constant inputs, since the drift does not turn the hull."""
    out = step_unicycle(state, v, w, dt)
    d = np.asarray(drift, dtype=float)
    if d.shape != (out.shape[0], 2) or not np.all(np.isfinite(d)):
        raise ValueError(f"drift must be finite with shape ({out.shape[0]}, 2), got {d.shape}")
    out[:, :2] += dt * d
    return out
