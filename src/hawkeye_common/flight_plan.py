"""The UAV's flight plan and tracking law, shared by the sim (the UAV tracks the plan, Eq. 10-11) and the planner (it
predicts the slots from them to aim each USV's approach): the parameter namespaces `flight_plan.*` and `uav.r1..r4`.

Under the tracking law, with the plan's derivatives as feed-forward, the UAV's tracking error e = p - P_A obeys
e'''' + r4 e''' + r3 e'' + r2 e' + r1 e = 0 whatever the plan, so its path ahead is the plan plus that error
propagated from its present value (`tracking_error_ahead`): what the UAV knows of its own motion. After a start at
rest the UAV lags the paper's plan and then outruns it (up to 1.8 m/s against the plan's 1.41 m/s), so the present
offset carried forward misplaces the slots of the next seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import ConfigError, param, require, require_finite, require_positive

KINDS: tuple[str, ...] = ("sine", "line")


@dataclass(frozen=True)
class TrackingLawConfig:
    """Gains of the UAV's 4th-order tracking law (Eq. 10-11): snap = snap_ref - r4 e''' - r3 e'' - r2 e' - r1 e."""

    r1: float = param(0.1, "Position gain r1 of the 4th-order tracking law", "1/s^4")
    r2: float = param(0.6, "Velocity gain r2 of the 4th-order tracking law", "1/s^3")
    r3: float = param(3.0, "Acceleration gain r3 of the 4th-order tracking law", "1/s^2")
    r4: float = param(2.0, "Jerk gain r4 of the 4th-order tracking law", "1/s")

    def __post_init__(self) -> None:
        require_finite(self, "r1", "r2", "r3", "r4")
        require_positive(self, "r1", "r2", "r3", "r4")
        roots = np.roots([1.0, self.r4, self.r3, self.r2, self.r1])
        if not np.all(roots.real < 0.0):
            # Routh-Hurwitz for s^4 + r4 s^3 + r3 s^2 + r2 s + r1 (all r > 0): r4 r3 > r2 and
            # r4 r3 r2 > r2^2 + r4^2 r1; name the gain the failing condition bounds from above.
            key = "r2" if self.r4 * self.r3 <= self.r2 else "r1"
            raise ConfigError(
                key,
                f"gains r1..r4 = ({self.r1}, {self.r2}, {self.r3}, {self.r4}) make "
                f"s^4 + r4 s^3 + r3 s^2 + r2 s + r1 non-Hurwitz (roots {np.round(roots, 4).tolist()}); "
                "need r4 r3 > r2 and r4 r3 r2 > r2^2 + r4^2 r1",
            )

    @property
    def error_matrix(self) -> np.ndarray:
        """A (4, 4) of the tracking error's dynamics z' = A z, z = [e, e', e'', e''']."""
        a = np.zeros((4, 4))
        a[0, 1] = a[1, 2] = a[2, 3] = 1.0
        a[3] = [-self.r1, -self.r2, -self.r3, -self.r4]
        return a

    @cached_property
    def error_modes(self) -> tuple[np.ndarray, np.ndarray]:
        """(roots (4,), eigenvectors (4, 4) as columns) of `error_matrix`: the distinct roots of a Hurwitz quartic,
        so it is diagonalisable. Computed once per config; the planner propagates the error every frame."""
        lam, vec = np.linalg.eig(self.error_matrix)
        lam.flags.writeable = vec.flags.writeable = False
        return lam, vec


def tracking_error_ahead(law: TrackingLawConfig, error: ArrayLike, tau: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """The UAV's tracking error (K, 2) in m and its rate (K, 2) in m/s at the times `tau` (K,) in s ahead, from its
    present error `error` (2, 4): per axis x, y its position, velocity, acceleration and jerk less the plan's."""
    return ErrorAhead(law, tau)(error_modes(law, error))


def error_modes(law: TrackingLawConfig, error: ArrayLike) -> np.ndarray:
    """The present tracking error `error` (2, 4) (as in tracking_error_ahead) in the law's modes: (4, 2) complex."""
    z0 = np.asarray(error, dtype=float)
    if z0.shape != (2, 4):
        raise ValueError(f"error must have shape (2, 4), got {z0.shape}")
    return np.linalg.solve(law.error_modes[1], z0.T)


class ErrorAhead:
    """tracking_error_ahead at fixed times `tau` (K,) s ahead, their modes' growth computed once: called with
    error_modes of the present error, gives the error (K, 2) and its rate (K, 2) there."""

    def __init__(self, law: TrackingLawConfig, tau: ArrayLike) -> None:
        lam, self._vec = law.error_modes
        self.growth = np.exp(np.outer(np.asarray(tau, dtype=float), lam))  # (K, 4)

    def __call__(self, modal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z = np.einsum("sm,km,ma->ksa", self._vec[:2], self.growth, modal).real  # (K, [e, e'], axis)
        return z[:, 0, :], z[:, 1, :]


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
