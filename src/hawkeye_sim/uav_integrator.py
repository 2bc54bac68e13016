"""The paper's UAV (Eq. 9): a chain of four integrators per horizontal axis under the r1..r4 tracking law of its
flight plan, at constant altitude, yaw 0."""

from __future__ import annotations

import numpy as np

from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import UavConfig, rk4, tracking_law


class UavModel:
    """Closed-loop UAV: quadruple integrator per horizontal axis under tracking_law, constant altitude, yaw 0."""

    def __init__(self, cfg: UavConfig, plan: FlightPlanConfig) -> None:
        self.cfg, self.plan = cfg, plan
        self._x = np.zeros((2, 4))
        self._x[:, 0] = cfg.start_xy

    @property
    def state(self) -> np.ndarray:
        """Copy of the state (2, 4): rows x, y; columns p (m), v (m/s), a (m/s^2), j (m/s^3)."""
        return self._x.copy()

    def _rate(self, t: float, x: np.ndarray) -> np.ndarray:
        u = tracking_law(x, self.plan.at(t), self.cfg)
        return np.concatenate([x[:, 1:], u[:, None]], axis=1)

    def step(self, t: float, dt: float, substeps: int = 10) -> None:
        """Advance the closed loop from t to t + dt (s) with `substeps` RK4 steps; the law is evaluated inside."""
        self._x = rk4(self._rate, t, dt, self._x, substeps)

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


