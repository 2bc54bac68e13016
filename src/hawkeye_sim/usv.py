"""USV plant: planar unicycle (paper Eq. 6-7, theta_dot = w) and its actuator limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_positive


def wrap_angle(theta: ArrayLike) -> np.ndarray:
    """Angle(s) wrapped to (-pi, pi] in rad; angles already inside are returned bit-for-bit."""
    th = np.asarray(theta, dtype=float)
    inside = (th > -math.pi) & (th <= math.pi)
    # Only wrap outside angles: the mod round trip would otherwise add an ulp of yaw noise every step.
    return np.where(inside, th, math.pi - np.mod(math.pi - th, 2.0 * math.pi))


def step_unicycle(state: ArrayLike, v: ArrayLike, w: ArrayLike, dt: float) -> np.ndarray:
    """Exact unicycle step for (v, w) held constant over dt (s): state (N, 3) [x m, y m, yaw rad] -> (N, 3).

    v (N,) in m/s along the heading, w (N,) in rad/s counter-clockwise. The hull moves on an arc of radius v/w
    (a straight line when w = 0); the yaw is wrapped to (-pi, pi].
    """
    x = np.asarray(state, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3:
        raise ValueError(f"state must have shape (N, 3) [x, y, yaw], got {x.shape}")
    n = x.shape[0]
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if v.shape != (n,) or w.shape != (n,):
        raise ValueError(f"v and w must have shape ({n},), got {v.shape} and {w.shape}")
    if not (math.isfinite(dt) and dt >= 0.0):
        raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
    theta = x[:, 2]
    half = 0.5 * w * dt
    # Chord form of the arc of radius v/w: |chord| = v dt sinc(w dt / 2) along the mid-step heading. It equals
    # (v/w)(sin(th + w dt) - sin th, cos th - cos(th + w dt)) without that form's cancellation at small w, and is
    # exactly the straight line at w = 0, so no small-|w| branch is needed.
    chord = v * dt * np.sinc(half / math.pi)
    heading = theta + half
    out = np.empty_like(x)
    out[:, 0] = x[:, 0] + chord * np.cos(heading)
    out[:, 1] = x[:, 1] + chord * np.sin(heading)
    out[:, 2] = wrap_angle(theta + w * dt)
    return out


def step_drifting_unicycle(state: ArrayLike, v: ArrayLike, w: ArrayLike, dt: float, drift: ArrayLike) -> np.ndarray:
    """step_unicycle plus a drift velocity (N, 2) in m/s (waves, current) held over dt: x_dot = v cos(yaw) + d_x,
    y_dot = v sin(yaw) + d_y, yaw_dot = w; exact for constant inputs, since the drift does not turn the hull."""
    out = step_unicycle(state, v, w, dt)
    d = np.asarray(drift, dtype=float)
    if d.shape != (out.shape[0], 2) or not np.all(np.isfinite(d)):
        raise ValueError(f"drift must be finite with shape ({out.shape[0]}, 2), got {d.shape}")
    out[:, :2] += dt * d
    return out


@dataclass(frozen=True)
class UsvLimits:
    """Physical command limits of each USV (design.md scenario table)."""

    v_min_mps: float = param(0.0, "Minimum forward speed", "m/s")
    v_max_mps: float = param(1.5, "Maximum forward speed", "m/s")
    w_max_radps: float = param(10.0, "Maximum yaw rate magnitude", "rad/s")

    def __post_init__(self) -> None:
        require_finite(self, "v_min_mps", "v_max_mps", "w_max_radps")
        require_positive(self, "v_max_mps", "w_max_radps")
        require(
            self.v_min_mps < self.v_max_mps,
            "v_min_mps",
            f"must be < v_max_mps = {self.v_max_mps}, got {self.v_min_mps}",
        )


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
