"""Planar kinematics shared by the plant, the controllers' dead reckoning and the planner: angle wrapping and the
exact unicycle step (paper Eq. 6-7, theta_dot = w)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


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
