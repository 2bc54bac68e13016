"""The quadrotor of Eq. (8) in the Newton-Euler form it abbreviates (position, velocity, ZYX Euler attitude, body
rates, four rotor thrusts within their limits, linear and angular drag), closed by its cascaded controller
(hawkeye_sim.uav_controller). See docs/experiments/uav-rigid-body.md."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.rotations import rotation_zyx
from hawkeye_sim.uav import ETA, J_C, OMEGA, P, V, UavConfig, allocation_matrix, rk4
from hawkeye_sim.uav_controller import CascadedController


def euler_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """E (3x3) with (roll, pitch, yaw)_dot = E omega_body for ZYX angles (singular at pitch = +/-pi/2)."""
    cr, sr, cp, tp = math.cos(roll), math.sin(roll), math.cos(pitch), math.tan(pitch)
    return np.array([[1.0, sr * tp, cr * tp], [0.0, cr, -sr], [0.0, sr / cp, cr / cp]])


def body_rate_matrix(roll: float, pitch: float) -> np.ndarray:
    """W = E^-1 (3x3): omega_body = W (roll, pitch, yaw)_dot."""
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    return np.array([[1.0, 0.0, -sp], [0.0, cr, sr * cp], [0.0, -sr, cr * cp]])


def rigid_body_rates(x: ArrayLike, thrust_n: float, torque_nm: ArrayLike, cfg: UavConfig) -> np.ndarray:
    """d/dt of the rigid-body state x (12,) under the total rotor thrust (N, along body z) and body torque (3,) N m.

    Eq. (8) in the Newton-Euler form it abbreviates:
      m p_dd = R(eta) [0, 0, T] - diag(K_x, K_y, K_z) p_d - m g e_z,
      I omega_d = tau - omega x I omega - diag(K_phi, K_theta, K_psi) omega,    eta_d = E(eta) omega.
    """
    _, _, _, vx, vy, vz, roll, pitch, yaw, p, q, r = (float(v) for v in x)
    tx, ty, tz = (float(v) for v in torque_nm)
    ix, iy, iz = cfg.inertia_kgm2
    kx, ky, kz = cfg.linear_drag_nspm
    kp, kq, kr = cfg.angular_drag_nmsprad
    m = cfg.mass_kg
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    tp = sp / cp
    a = thrust_n / m
    return np.array([
        vx, vy, vz,
        (cy * sp * cr + sy * sr) * a - kx * vx / m,
        (sy * sp * cr - cy * sr) * a - ky * vy / m,
        cp * cr * a - kz * vz / m - G_MPS2,
        p + sr * tp * q + cr * tp * r,  # eta_d = E omega
        cr * q - sr * r,
        (sr * q + cr * r) / cp,
        (tx - (q * iz * r - r * iy * q) - kp * p) / ix,  # Euler's equations with drag
        (ty - (r * ix * p - p * iz * r) - kq * q) / iy,
        (tz - (p * iy * q - q * ix * p) - kr * r) / iz,
    ])


class RigidBodyUav:
    """Closed-loop quadrotor of Eq. (8): the rigid body under the cascaded controller, with UavModel's interface."""

    def __init__(self, cfg: UavConfig, plan: FlightPlanConfig) -> None:
        self.cfg = cfg
        self.controller = CascadedController(cfg, plan)
        self._x = np.zeros(16)
        self._x[0:2] = cfg.start_xy
        self._x[2] = cfg.altitude_m
        self._t = 0.0
        self._m = allocation_matrix(cfg)

    def _rate(self, t: float, x: np.ndarray) -> np.ndarray:
        rotors, snap, _ = self.controller.control(t, x)
        wrench = self._m @ rotors
        return np.concatenate([rigid_body_rates(x[:12], wrench[0], wrench[1:], self.cfg), x[J_C], snap])

    def step(self, t: float, dt: float, substeps: int = 10) -> None:
        """Advance the closed loop from t to t + dt (s) with `substeps` RK4 steps; the controller runs inside."""
        self._x = rk4(self._rate, t, dt, self._x, substeps, self.controller.project)
        self._t = t + dt

    @property
    def full_state(self) -> np.ndarray:
        """Copy of the state (16,): p (m), v (m/s), (roll, pitch, yaw) (rad), body rates (rad/s), the controller's
        a_c (m/s^2) and j_c (m/s^3) per horizontal axis."""
        return self._x.copy()

    def _acceleration(self, t: float, x: np.ndarray) -> np.ndarray:
        return self._rate(t, x)[V]

    @property
    def state(self) -> np.ndarray:
        """(2, 4) as UavModel.state, of the true motion: rows x, y; columns p (m), v (m/s), a (m/s^2), j (m/s^3).
        The jerk is a central difference along the closed loop's flow."""
        x, t, eps = self._x, self._t, 1e-5
        xd = self._rate(t, x)
        jerk = (self._acceleration(t + eps, x + eps * xd) - self._acceleration(t - eps, x - eps * xd)) / (2 * eps)
        acc = xd[V]
        return np.array([[x[0], x[3], acc[0], jerk[0]], [x[1], x[4], acc[1], jerk[1]]])

    @property
    def position(self) -> np.ndarray:
        """(x, y, z) in m in the map frame."""
        return self._x[P].copy()

    @property
    def velocity(self) -> np.ndarray:
        """(vx, vy, vz) in m/s in the map frame."""
        return self._x[V].copy()

    @property
    def acceleration(self) -> np.ndarray:
        """(ax, ay, az) in m/s^2 in the map frame, from the forces at the present state."""
        return self._acceleration(self._t, self._x)

    @property
    def attitude(self) -> np.ndarray:
        """True (roll, pitch, yaw) in rad, ZYX (REP-103)."""
        return self._x[ETA].copy()

    @property
    def angular_velocity(self) -> np.ndarray:
        """True angular velocity in rad/s in the map frame (R omega_body), as the sim's odometry expects."""
        return rotation_zyx(*self._x[ETA]) @ self._x[OMEGA]

    @property
    def body_rates(self) -> np.ndarray:
        """True body angular velocity (p, q, r) in rad/s."""
        return self._x[OMEGA].copy()

    @property
    def rotor_thrusts(self) -> np.ndarray:
        """Rotor thrusts (4,) in N the controller applies at the present state."""
        return self.controller.control(self._t, self._x)[0]
