"""The UAV's flight plan, shared by the sim (the UAV tracks it, Eq. 10-11) and the planner (it predicts the slots
from it to aim each USV's approach): one parameter namespace, `flight_plan.*`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_positive

KINDS: tuple[str, ...] = ("sine", "line")


@dataclass(frozen=True)
class FlightPlanConfig:
    """The planned ground track P_A(t) of the UAV. "sine": (t, A sin(omega t)), the paper's (t, sin t) with A = 1 m
    and omega = 1 rad/s, whose tightest turn has radius 1 / (A omega^2); "line": (t, 0), the same forward speed
    without the sideways wave."""

    kind: str = param("sine", f"the UAV's planned ground track: one of {KINDS} ('sine' = (t, A sin(omega t)), "
                      "'line' = (t, 0))")
    amplitude_m: float = param(1.0, "A of the sine track (paper: 1)", "m")
    omega_radps: float = param(1.0, "omega of the sine track (paper: 1)", "rad/s")

    def __post_init__(self) -> None:
        require(self.kind in KINDS, "kind", f"unknown {self.kind!r}; known: {KINDS}")
        require_finite(self, "amplitude_m", "omega_radps")
        require_positive(self, "omega_radps")

    def at(self, t: float) -> np.ndarray:
        """The plan at time t (s): rows x, y; columns p, v, a, j, snap (m, m/s, ... m/s^4)."""
        if self.kind == "line":
            return np.array([[t, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]])
        a, w = self.amplitude_m, self.omega_radps
        s, c = math.sin(w * t), math.cos(w * t)
        return np.array([[t, 1.0, 0.0, 0.0, 0.0], [a * s, a * w * c, -a * w**2 * s, -a * w**3 * c, a * w**4 * s]])

    def track(self, times: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Planned ground positions and velocities (K, 2) at `times` (K,) in s: `at` vectorised over time."""
        t = np.asarray(times, dtype=float)
        if self.kind == "line":
            return np.stack([t, np.zeros_like(t)], axis=1), np.stack([np.ones_like(t), np.zeros_like(t)], axis=1)
        a, w = self.amplitude_m, self.omega_radps
        return (np.stack([t, a * np.sin(w * t)], axis=1),
                np.stack([np.ones_like(t), a * w * np.cos(w * t)], axis=1))
