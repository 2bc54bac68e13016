"""The paper's UAV (Eq. 9): a chain of four integrators per horizontal axis under the r1..r4 tracking law of its
flight plan, at constant altitude, yaw 0.

With the plan's derivatives as feed-forward (hawkeye_sim.uav.tracking_law) the tracking error e = x - P_A obeys the
linear ODE e'''' + r4 e''' + r3 e'' + r2 e' + r1 e = 0 whatever the plan, so a step is solved exactly:
e(t + dt) = exp(A dt) e(t).
"""

from __future__ import annotations

import math

import numpy as np

from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import UavConfig


def error_propagator(cfg: UavConfig, dt: float, substeps: int = 1024) -> np.ndarray:
    """exp(A dt) (4, 4) of the tracking error's dynamics (state: the error and its first three derivatives), as the
    product of `substeps` fourth-order Taylor steps (what RK4 does to a linear ODE): its truncation error is far
    below rounding."""
    h, eye = cfg.error_matrix * (dt / substeps), np.eye(4)
    return np.linalg.matrix_power(eye + h @ (eye + h @ (eye + h @ (eye + h / 4.0) / 3.0) / 2.0), substeps)


class UavModel:
    """Closed-loop UAV: quadruple integrator per horizontal axis under the tracking law, constant altitude, yaw 0."""

    def __init__(self, cfg: UavConfig, plan: FlightPlanConfig) -> None:
        self.cfg, self.plan = cfg, plan
        self._x = np.zeros((2, 4))
        self._x[:, 0] = cfg.start_xy
        self._propagators: dict[float, np.ndarray] = {}

    @property
    def state(self) -> np.ndarray:
        """Copy of the state (2, 4): rows x, y; columns p (m), v (m/s), a (m/s^2), j (m/s^3)."""
        return self._x.copy()

    def step(self, t: float, dt: float) -> None:
        """Advance the closed loop from t to t + dt (s), exactly."""
        if not (math.isfinite(t) and math.isfinite(dt) and dt > 0.0):
            raise ValueError(f"need finite t and dt > 0, got t={t!r}, dt={dt!r}")
        phi = self._propagators.get(dt)
        if phi is None:
            phi = self._propagators[dt] = error_propagator(self.cfg, dt)
        error = self._x - self.plan.at(t)[:, :4]
        self._x = self.plan.at(t + dt)[:, :4] + error @ phi.T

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
        g = G_MPS2
        return np.array([-self._x[1, 2] / g, self._x[0, 2] / g, 0.0])

    @property
    def angular_velocity(self) -> np.ndarray:
        """(roll_rate, pitch_rate, 0) in rad/s from the jerks: (-j_y / g, j_x / g, 0)."""
        g = G_MPS2
        return np.array([-self._x[1, 3] / g, self._x[0, 3] / g, 0.0])


