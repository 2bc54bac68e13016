"""The rigid-body UAV's cascaded controller (docs/experiments/uav-rigid-body.md, "Controller").

Outer loop: tracking_law on [p, v, a_c, j_c] per horizontal axis, where p, v are the body's and a_c, j_c the
controller's desired acceleration and jerk, integrated from the law's snap (a_c bounded by g tan(tilt_max),
without wind-up). Force: f = m (a_c, a_z) + m g e_z + K v (drag feed-forward), a_z from the altitude hold.
Attitude reference: attitude_for_force(f) at yaw 0, its rates and accelerations from f's jerk and snap.
Inner loop: inverse dynamics, I omega_d = tau - omega x I omega - K_w omega, with the Euler-angle error obeying
e'' + 2 zeta w_n e' + w_n^2 e = 0. Thrust T = f . z_body. The rotor thrusts are clipped by `mix`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import A_C, J_C, V, UavConfig, allocation_matrix

# Time step of the central differences that give the attitude reference's rates and accelerations (s).
_FF_STEP_S = 5e-3


def mix(thrust_n: float, torque_nm: ArrayLike, cfg: UavConfig, m_inv: np.ndarray | None = None) -> np.ndarray:
    """Rotor thrusts (4,) in [0, rotor_thrust_max_n] for a wrench: the collective is clipped to what four rotors
    give, then the torque is scaled down (direction kept) until no rotor leaves its range."""
    m_inv = np.linalg.inv(allocation_matrix(cfg)) if m_inv is None else m_inv
    f_max = cfg.rotor_thrust_max_n
    base = min(max(float(thrust_n), 0.0), 4.0 * f_max) / 4.0
    d = (m_inv[:, 1:] @ np.asarray(torque_nm, dtype=float)).tolist()
    scale = 1.0
    for di in d:
        if di > 0.0:
            scale = min(scale, (f_max - base) / di)
        elif di < 0.0:
            scale = min(scale, base / -di)
    scale = max(scale, 0.0)
    return np.array([min(max(base + scale * di, 0.0), f_max) for di in d])


def attitude_for_force(force: ArrayLike, tilt_max_rad: float) -> tuple[float, float]:
    """(roll, pitch) in rad that point the body z axis along `force` (3,) at yaw 0, the tilt limited to
    tilt_max_rad: the exact inverse of R(roll, pitch, 0) e_z = force / |force| (Eq. 9 is its small-angle form)."""
    fx, fy, fz = (float(v) for v in force)
    fz = max(fz, 1e-9)
    h, h_max = math.hypot(fx, fy), fz * math.tan(tilt_max_rad)
    if h > h_max:
        fx, fy = fx * h_max / h, fy * h_max / h
    return math.atan2(-fy, math.hypot(fx, fz)), math.atan2(fx, fz)


class CascadedController:
    """The controller of the closed loop's state x (16,) (hawkeye_sim.uav's layout): rotor thrusts, and the snap
    that drives its own states a_c, j_c."""

    def __init__(self, cfg: UavConfig, plan: FlightPlanConfig) -> None:
        self.cfg, self.plan = cfg, plan
        self._m_inv = np.linalg.inv(allocation_matrix(cfg))
        self._k_lin = np.asarray(cfg.linear_drag_nspm)
        self._a_max = G_MPS2 * math.tan(cfg.tilt_max_rad)

    def force(self, x: np.ndarray) -> np.ndarray:
        """Desired force f (3,) in N in the map frame (before the tilt limit)."""
        c = self.cfg
        w, zeta = c.altitude_frequency_radps, c.altitude_damping
        a_z = -w * w * (x[2] - c.altitude_m) - 2.0 * zeta * w * x[5]
        return np.array([c.mass_kg * x[12], c.mass_kg * x[13], c.mass_kg * (G_MPS2 + a_z)]) + self._k_lin * x[V]

    def control(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rotor thrusts (4,) N, snap command (2,) m/s^4, attitude reference (3,) rad) at time t for state x (16,).

        Scalar arithmetic throughout: this runs 40 times per sim step."""
        c = self.cfg
        m = c.mass_kg
        kx, ky, _ = c.linear_drag_nspm
        (px, py, _, vx, vy, _, roll, pitch, yaw, p, q, r, ax, ay, jx, jy) = x.tolist()
        (rx, rvx, rax, rjx, rsx), (ry, rvy, ray, rjy, rsy) = self.plan.at(t).tolist()
        # Outer loop: the r1..r4 law on [p, v, a_c, j_c] (tracking_law, written out).
        snap_x = rsx - c.r4 * (jx - rjx) - c.r3 * (ax - rax) - c.r2 * (vx - rvx) - c.r1 * (px - rx)
        snap_y = rsy - c.r4 * (jy - rjy) - c.r3 * (ay - ray) - c.r2 * (vy - rvy) - c.r1 * (py - ry)
        f0 = self.force(x)
        fz = float(f0[2])
        # The force's time derivatives along the desired motion: f_d = m j_c + K a_c, f_dd = m snap + K j_c
        # (horizontal; the altitude hold's reference is constant).
        f1x, f1y = m * jx + kx * ax, m * jy + ky * ay
        f2x, f2y = m * snap_x + kx * jx, m * snap_y + ky * jy
        h = _FF_STEP_S
        hh = 0.5 * h * h
        tilt = c.tilt_max_rad
        rm = attitude_for_force((f0[0] - h * f1x + hh * f2x, f0[1] - h * f1y + hh * f2y, fz), tilt)
        r0 = attitude_for_force((f0[0], f0[1], fz), tilt)
        rp = attitude_for_force((f0[0] + h * f1x + hh * f2x, f0[1] + h * f1y + hh * f2y, fz), tilt)
        ref_r_d, ref_p_d = (rp[0] - rm[0]) / (2 * h), (rp[1] - rm[1]) / (2 * h)
        ref_r_dd, ref_p_dd = (rp[0] - 2 * r0[0] + rm[0]) / (h * h), (rp[1] - 2 * r0[1] + rm[1]) / (h * h)
        # Inner loop: Euler-angle error e'' + 2 zeta w e' + w^2 e = 0 by inverse dynamics.
        cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                                  math.cos(yaw), math.sin(yaw))
        tp = sp / cp
        dr = p + sr * tp * q + cr * tp * r  # eta_d = E omega
        dp = cr * q - sr * r
        dy = (sr * q + cr * r) / cp
        w = c.attitude_frequency_radps
        kp_att, kd_att = w * w, 2.0 * c.attitude_damping * w
        ddr = ref_r_dd + kd_att * (ref_r_d - dr) + kp_att * (r0[0] - roll)
        ddp = ref_p_dd + kd_att * (ref_p_d - dp) + kp_att * (r0[1] - pitch)
        ddy = -kd_att * dy + kp_att * math.remainder(-yaw, 2.0 * math.pi)  # yaw hold at 0
        # omega_d = W eta_dd + W_d eta_d
        wd0 = ddr - sp * ddy - cp * dp * dy
        wd1 = cr * ddp + sr * cp * ddy - sr * dr * dp + (cr * cp * dr - sr * sp * dp) * dy
        wd2 = -sr * ddp + cr * cp * ddy - cr * dr * dp - (sr * cp * dr + cr * sp * dp) * dy
        ix, iy, iz = c.inertia_kgm2
        kp_w, kq_w, kr_w = c.angular_drag_nmsprad
        torque = (ix * wd0 + (q * iz * r - r * iy * q) + kp_w * p,
                  iy * wd1 + (r * ix * p - p * iz * r) + kq_w * q,
                  iz * wd2 + (p * iy * q - q * ix * p) + kr_w * r)
        thrust = max(f0[0] * (cy * sp * cr + sy * sr) + f0[1] * (sy * sp * cr - cy * sr) + fz * cp * cr, 0.0)
        return (mix(thrust, torque, c, self._m_inv), np.array([snap_x, snap_y]),
                np.array([r0[0], r0[1], 0.0]))

    def project(self, x: np.ndarray) -> np.ndarray:
        """Anti-wind-up: keep |a_c| <= g tan(tilt_max) and, at that bound, drop the jerk that pushes outwards."""
        a = x[A_C]
        norm = math.hypot(a[0], a[1])
        if norm > self._a_max:
            x = x.copy()
            x[A_C] = a * (self._a_max / norm)
            n = x[A_C] / self._a_max
            outward = float(n @ x[J_C])
            if outward > 0.0:
                x[J_C] = x[J_C] - outward * n
        return x
