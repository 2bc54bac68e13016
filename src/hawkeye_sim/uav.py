"""UAV plant and tracking law (paper Eq. 9-11, design.md "UAV model").

Under Assumption 2 (constant altitude, small angles, yaw 0) each horizontal axis of Eq. (9) is a chain of four
integrators: state [p, v, a, j] with a = g theta (x) or a = -g phi (y), j = da/dt, input u = dj/dt (snap).
The r1..r4 state feedback with the reference's derivatives as feedforward makes the tracking error obey
e'''' + r4 e''' + r3 e'' + r2 e' + r1 e = 0.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import ConfigError, param, require, require_positive

REFERENCES: tuple[str, ...] = ("sine", "line")


def reference(t: float, kind: str = "sine") -> np.ndarray:
    """Reference ground track at time t (s): rows x, y; columns p, v, a, j, snap (m, m/s, ... m/s^4).

    "sine": P_A(t) = (t, sin t) (paper scenario). "line": P_A(t) = (t, 0), the same forward speed without the
    sideways wave, for hulls that cannot turn at the sine's rate.
    """
    if kind not in REFERENCES:
        raise ValueError(f"unknown UAV reference {kind!r}; known: {REFERENCES}")
    if kind == "line":
        return np.array([[t, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]])
    s, c = math.sin(t), math.cos(t)
    return np.array([[t, 1.0, 0.0, 0.0, 0.0], [s, c, -s, -c, s]])


def reference_track(times: np.ndarray, kind: str = "sine") -> tuple[np.ndarray, np.ndarray]:
    """Planned ground positions and velocities (K, 2) at `times` (K,) in s: `reference` vectorised over time."""
    if kind not in REFERENCES:
        raise ValueError(f"unknown UAV reference {kind!r}; known: {REFERENCES}")
    t = np.asarray(times, dtype=float)
    if kind == "line":
        return np.stack([t, np.zeros_like(t)], axis=1), np.stack([np.ones_like(t), np.zeros_like(t)], axis=1)
    return np.stack([t, np.sin(t)], axis=1), np.stack([np.ones_like(t), np.cos(t)], axis=1)


@dataclass(frozen=True)
class UavConfig:
    """UAV tracking gains, altitude, start and reference."""

    r1: float = param(0.1, "Position gain r1 of the 4th-order tracking law", "1/s^4")
    r2: float = param(0.6, "Velocity gain r2 of the 4th-order tracking law", "1/s^3")
    r3: float = param(3.0, "Acceleration gain r3 of the 4th-order tracking law", "1/s^2")
    r4: float = param(2.0, "Jerk gain r4 of the 4th-order tracking law", "1/s")
    altitude_m: float = param(30.0, "Constant flight altitude z (Assumption 2)", "m")
    start_xy: tuple[float, ...] = param([0.0, 0.0], "Start position (x, y) in the map frame, at rest", "m")
    g_mps2: float = param(9.80665, "Gravitational acceleration g of Eq. (9)", "m/s^2")
    reference: str = param("sine", "Reference ground track: 'sine' = (t, sin t), 'line' = (t, 0)", "")

    def __post_init__(self) -> None:
        for key in ("r1", "r2", "r3", "r4", "altitude_m", "g_mps2"):
            require(math.isfinite(getattr(self, key)), key, f"must be finite, got {getattr(self, key)!r}")
        require_positive(self, "r1", "r2", "r3", "r4", "altitude_m", "g_mps2")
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
        start = tuple(self.start_xy)
        require(len(start) == 2, "start_xy", f"needs 2 entries (x, y), got {len(start)}")
        require(
            all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in start),
            "start_xy",
            f"entries must be finite numbers, got {start!r}",
        )
        object.__setattr__(self, "start_xy", tuple(float(v) for v in start))
        require(self.reference in REFERENCES, "reference", f"unknown {self.reference!r}; known: {REFERENCES}")


def tracking_law(state: ArrayLike, ref: ArrayLike, cfg: UavConfig) -> np.ndarray:
    """Snap command u (2,) in m/s^4 for state (2, 4) [p, v, a, j] and ref (2, 5) [p, v, a, j, snap].

    u = snap_ref - r4 (j - j_ref) - r3 (a - a_ref) - r2 (v - v_ref) - r1 (p - p_ref).
    """
    x = np.asarray(state, dtype=float)
    r = np.asarray(ref, dtype=float)
    if x.shape != (2, 4) or r.shape != (2, 5):
        raise ValueError(f"state must be (2, 4) and ref (2, 5), got {x.shape} and {r.shape}")
    e = x - r[:, :4]
    return r[:, 4] - cfg.r4 * e[:, 3] - cfg.r3 * e[:, 2] - cfg.r2 * e[:, 1] - cfg.r1 * e[:, 0]


class UavModel:
    """Closed-loop UAV: quadruple integrator per horizontal axis under tracking_law, constant altitude, yaw 0."""

    def __init__(self, cfg: UavConfig) -> None:
        self.cfg = cfg
        self._x = np.zeros((2, 4))
        self._x[:, 0] = cfg.start_xy

    @property
    def state(self) -> np.ndarray:
        """Copy of the state (2, 4): rows x, y; columns p (m), v (m/s), a (m/s^2), j (m/s^3)."""
        return self._x.copy()

    def _rate(self, t: float, x: np.ndarray) -> np.ndarray:
        u = tracking_law(x, reference(t, self.cfg.reference), self.cfg)
        return np.concatenate([x[:, 1:], u[:, None]], axis=1)

    def step(self, t: float, dt: float, substeps: int = 10) -> None:
        """Advance the closed loop from t to t + dt (s) with `substeps` RK4 steps; the law is evaluated inside."""
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"need finite t and dt > 0, got t={t!r}, dt={dt!r}")
        if not (isinstance(substeps, int) and substeps >= 1):
            raise ValueError(f"substeps must be an int >= 1, got {substeps!r}")
        h = dt / substeps
        x = self._x
        for k in range(substeps):
            tk = t + k * h
            k1 = self._rate(tk, x)
            k2 = self._rate(tk + 0.5 * h, x + 0.5 * h * k1)
            k3 = self._rate(tk + 0.5 * h, x + 0.5 * h * k2)
            k4 = self._rate(tk + h, x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        self._x = x

    @property
    def position(self) -> np.ndarray:
        """(x, y, z) in m in the map frame; z = altitude_m."""
        return np.array([self._x[0, 0], self._x[1, 0], self.cfg.altitude_m])

    @property
    def velocity(self) -> np.ndarray:
        """(vx, vy, 0) in m/s in the map frame."""
        return np.array([self._x[0, 1], self._x[1, 1], 0.0])

    @property
    def acceleration(self) -> np.ndarray:
        """(ax, ay, 0) in m/s^2 in the map frame."""
        return np.array([self._x[0, 2], self._x[1, 2], 0.0])

    @property
    def attitude(self) -> np.ndarray:
        """(roll, pitch, yaw) in rad from Eq. (9): pitch = a_x / g, roll = -a_y / g, yaw = 0.

        REP-103: positive pitch noses down and accelerates along +x; positive roll tilts toward -y.
        """
        g = self.cfg.g_mps2
        return np.array([-self._x[1, 2] / g, self._x[0, 2] / g, 0.0])

    @property
    def angular_velocity(self) -> np.ndarray:
        """(roll_rate, pitch_rate, 0) in rad/s from the jerks: (-j_y / g, j_x / g, 0)."""
        g = self.cfg.g_mps2
        return np.array([-self._x[1, 3] / g, self._x[0, 3] / g, 0.0])
