"""UAV plants and tracking law (paper Eq. 8-11, design.md "UAV model").

Under Assumption 2 (constant altitude, small angles, yaw 0) each horizontal axis of Eq. (9) is a chain of four
integrators: state [p, v, a, j] with a = g theta (x) or a = -g phi (y), j = da/dt, input u = dj/dt (snap).
The r1..r4 state feedback with the reference's derivatives as feedforward makes the tracking error obey
e'''' + r4 e''' + r3 e'' + r2 e' + r1 e = 0. `UavModel` is that chain.

`RigidBodyUav` is the full Newton-Euler quadrotor that Eq. (8) abbreviates: position, velocity, ZYX Euler attitude
and body rates, four rotor thrusts within their limits, linear and angular drag. Its controller keeps the r1..r4
law as the outer loop (integrating the snap into the desired acceleration and jerk), turns the desired force into
roll/pitch references for yaw 0 with their rates and accelerations as feed-forward, holds the altitude, and closes
an attitude loop by inverse dynamics with PD feedback. See docs/design-notes.md, "UAV rigid body".
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import ConfigError, param, require, require_finite, require_positive
from hawkeye_common.rotations import rotation_zyx

REFERENCES: tuple[str, ...] = ("sine", "line")
MODELS: tuple[str, ...] = ("integrator", "rigid_body")


def reference(t: float, kind: str = "sine", amplitude_m: float = 1.0, omega_radps: float = 1.0) -> np.ndarray:
    """Reference ground track at time t (s): rows x, y; columns p, v, a, j, snap (m, m/s, ... m/s^4).

    "sine": P_A(t) = (t, A sin(omega t)), the paper's (t, sin t) with A = 1 m and omega = 1 rad/s; its tightest
    turn has radius 1 / (A omega^2). "line": P_A(t) = (t, 0), the same forward speed without the sideways wave.
    """
    if kind not in REFERENCES:
        raise ValueError(f"unknown UAV reference {kind!r}; known: {REFERENCES}")
    if kind == "line":
        return np.array([[t, 1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0, 0.0]])
    a, w = amplitude_m, omega_radps
    s, c = math.sin(w * t), math.cos(w * t)
    return np.array([[t, 1.0, 0.0, 0.0, 0.0], [a * s, a * w * c, -a * w**2 * s, -a * w**3 * c, a * w**4 * s]])


def reference_track(times: np.ndarray, kind: str = "sine", amplitude_m: float = 1.0,
                    omega_radps: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Planned ground positions and velocities (K, 2) at `times` (K,) in s: `reference` vectorised over time."""
    if kind not in REFERENCES:
        raise ValueError(f"unknown UAV reference {kind!r}; known: {REFERENCES}")
    t = np.asarray(times, dtype=float)
    if kind == "line":
        return np.stack([t, np.zeros_like(t)], axis=1), np.stack([np.ones_like(t), np.zeros_like(t)], axis=1)
    a, w = amplitude_m, omega_radps
    return (np.stack([t, a * np.sin(w * t)], axis=1),
            np.stack([np.ones_like(t), a * w * np.cos(w * t)], axis=1))


# Holybro X500 V2 as PX4 models it (PX4-gazebo-models: models/x500_base/model.sdf, models/x500/model.sdf):
# base link 2.0 kg with I = diag(0.0216667, 0.0216667, 0.04) kg m^2, four 16.08 g rotors at (+/-0.174, +/-0.174) m,
# motor constant 8.54858e-6 N/(rad/s)^2 up to 1000 rad/s, moment constant 0.016 m, rotor drag coefficient
# 8.06428e-5 N/(m/s)/(rad/s) (horizontal air speed times rotor speed).
X500_MASS_KG = 2.064
X500_INERTIA_KGM2 = (0.02167, 0.02167, 0.04)
X500_ARM_M = 0.246  # hypot(0.174, 0.174)
X500_ROTOR_THRUST_MAX_N = 8.549  # 8.54858e-6 * 1000^2
# The gz multicopter motor model's drag -|omega| c_d v_perp per rotor, at the hover speed sqrt(m g / (4 k)) = 769 rad/s:
# K = 4 c_d omega_h = 0.248 N s/m. A yaw rate r moves each rotor at r l across the air: K_psi = K l^2 = 0.015 N m s/rad.
X500_LINEAR_DRAG_NSPM = 0.248
X500_ANGULAR_DRAG_NMSPRAD = 0.015


@dataclass(frozen=True)
class UavConfig:
    """UAV tracking gains, altitude, start and reference; the plant model and its rigid-body parameters."""

    r1: float = param(0.1, "Position gain r1 of the 4th-order tracking law", "1/s^4")
    r2: float = param(0.6, "Velocity gain r2 of the 4th-order tracking law", "1/s^3")
    r3: float = param(3.0, "Acceleration gain r3 of the 4th-order tracking law", "1/s^2")
    r4: float = param(2.0, "Jerk gain r4 of the 4th-order tracking law", "1/s")
    altitude_m: float = param(30.0, "Constant flight altitude z (Assumption 2)", "m")
    start_xy: tuple[float, ...] = param([0.0, 0.0], "Start position (x, y) in the map frame, at rest", "m")
    g_mps2: float = param(9.80665, "Gravitational acceleration g of Eq. (9)", "m/s^2")
    reference: str = param("sine", "Reference ground track: 'sine' = (t, A sin(omega t)), 'line' = (t, 0)", "")
    sine_amplitude_m: float = param(1.0, "A of the sine track (paper: 1)", "m")
    sine_omega_radps: float = param(1.0, "omega of the sine track (paper: 1)", "rad/s")
    model: str = param("integrator", "UAV plant: 'integrator' (Eq. 9, four integrators per axis: the paper) or "
                       "'rigid_body' (Eq. 8, Newton-Euler quadrotor with attitude, rotor limits and drag)", "")
    # Rigid body (model 'rigid_body' only). Defaults: the Holybro X500 V2 as PX4 models it (PX4-gazebo-models,
    # models/x500_base/model.sdf and models/x500/model.sdf); see docs/design-notes.md, "UAV rigid body".
    mass_kg: float = param(X500_MASS_KG, "Mass m of Eq. (8) (X500: 2.0 kg frame + 4 rotors of 16 g)", "kg")
    inertia_kgm2: tuple[float, ...] = param(list(X500_INERTIA_KGM2), "Principal moments of inertia I_x, I_y, I_z",
                                            "kg m^2")
    linear_drag_nspm: tuple[float, ...] = param(
        [X500_LINEAR_DRAG_NSPM] * 3, "Linear drag K_x, K_y, K_z of Eq. (8), world axes (X500: 4 rotors' drag "
        "coefficient times the hover rotor speed)", "N s/m")
    angular_drag_nmsprad: tuple[float, ...] = param(
        [X500_ANGULAR_DRAG_NMSPRAD] * 3, "Angular drag K_phi, K_theta, K_psi of Eq. (8), body axes", "N m s/rad")
    arm_m: float = param(X500_ARM_M, "Distance of each rotor from the centre (X configuration)", "m")
    rotor_thrust_max_n: float = param(X500_ROTOR_THRUST_MAX_N, "Maximum thrust of one rotor (X500: motor constant "
                                      "8.54858e-6 N s^2 at 1000 rad/s)", "N")
    rotor_moment_constant_m: float = param(0.016, "Reaction torque of a rotor per newton of its thrust", "m")
    tilt_max_rad: float = param(0.6, "Largest tilt the controller commands (the desired acceleration is limited "
                                "to g tan of it)", "rad")
    attitude_frequency_radps: float = param(20.0, "Natural frequency of the attitude loop's error dynamics",
                                            "rad/s")
    attitude_damping: float = param(0.9, "Damping ratio of the attitude loop's error dynamics", "")
    altitude_frequency_radps: float = param(4.0, "Natural frequency of the altitude hold", "rad/s")
    altitude_damping: float = param(1.0, "Damping ratio of the altitude hold", "")

    def __post_init__(self) -> None:
        require_finite(self, "r1", "r2", "r3", "r4", "altitude_m", "g_mps2")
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
        require_finite(self, "sine_amplitude_m", "sine_omega_radps")
        require_positive(self, "sine_omega_radps")
        require(self.model in MODELS, "model", f"unknown {self.model!r}; known: {MODELS}")
        for key in ("mass_kg", "arm_m", "rotor_thrust_max_n", "rotor_moment_constant_m", "tilt_max_rad",
                    "attitude_frequency_radps", "attitude_damping", "altitude_frequency_radps", "altitude_damping"):
            value = getattr(self, key)
            require(isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value) and
                    value > 0.0, key, f"must be a finite number > 0, got {value!r}")
        for key, positive in (("inertia_kgm2", True), ("linear_drag_nspm", False), ("angular_drag_nmsprad", False)):
            values = tuple(getattr(self, key))
            require(len(values) == 3, key, f"needs 3 entries (x, y, z axes), got {len(values)}")
            require(all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) and
                        (v > 0.0 if positive else v >= 0.0) for v in values), key,
                    f"entries must be finite numbers {'> 0' if positive else '>= 0'}, got {values!r}")
            object.__setattr__(self, key, tuple(float(v) for v in values))
        require(self.tilt_max_rad < 1.2, "tilt_max_rad", f"must be < 1.2 rad (far from the Euler singularity at "
                f"pi/2), got {self.tilt_max_rad!r}")
        weight = self.mass_kg * self.g_mps2
        require(4.0 * self.rotor_thrust_max_n * math.cos(self.tilt_max_rad) > weight, "rotor_thrust_max_n",
                f"four rotors of {self.rotor_thrust_max_n} N cannot hold the weight {weight:.2f} N at the tilt limit "
                f"{self.tilt_max_rad} rad")

    def ground_track(self, t: float) -> np.ndarray:
        """This UAV's reference at time t (s): `reference` with its kind and sine parameters."""
        return reference(t, self.reference, self.sine_amplitude_m, self.sine_omega_radps)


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


def rk4(rate: Callable[[float, np.ndarray], np.ndarray], t: float, dt: float, x: np.ndarray, substeps: int,
        project: Callable[[np.ndarray], np.ndarray] | None = None) -> np.ndarray:
    """x advanced from t to t + dt (s) by `substeps` classical Runge-Kutta steps of x_dot = rate(t, x); `project`
    (anti-wind-up) is applied after each."""
    if not (math.isfinite(t) and math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"need finite t and dt > 0, got t={t!r}, dt={dt!r}")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"substeps must be an int >= 1, got {substeps!r}")
    h = dt / substeps
    for k in range(substeps):
        tk = t + k * h
        k1 = rate(tk, x)
        k2 = rate(tk + 0.5 * h, x + 0.5 * h * k1)
        k3 = rate(tk + 0.5 * h, x + 0.5 * h * k2)
        k4 = rate(tk + h, x + h * k3)
        x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        if project is not None:
            x = project(x)
    return x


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
        u = tracking_law(x, self.cfg.ground_track(t), self.cfg)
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
        g = self.cfg.g_mps2
        return np.array([-self._x[1, 2] / g, self._x[0, 2] / g, 0.0])

    @property
    def angular_velocity(self) -> np.ndarray:
        """(roll_rate, pitch_rate, 0) in rad/s from the jerks: (-j_y / g, j_x / g, 0)."""
        g = self.cfg.g_mps2
        return np.array([-self._x[1, 3] / g, self._x[0, 3] / g, 0.0])


# --- Rigid body (Eq. 8) ----------------------------------------------------------------------------------------

# Indices of the rigid body's state (12,): position (m, map), velocity (m/s, map), ZYX Euler angles (roll, pitch,
# yaw) in rad, body angular velocity (p, q, r) in rad/s (REP-103 body frame: x forward, y left, z up).
P, V, ETA, OMEGA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
# The controller's own states, after the body's: desired horizontal acceleration (m/s^2) and jerk (m/s^3).
A_C, J_C = slice(12, 14), slice(14, 16)
# Time step of the central differences that give the attitude reference's rates and accelerations (s).
_FF_STEP_S = 5e-3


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
        cp * cr * a - kz * vz / m - cfg.g_mps2,
        p + sr * tp * q + cr * tp * r,  # eta_d = E omega
        cr * q - sr * r,
        (sr * q + cr * r) / cp,
        (tx - (q * iz * r - r * iy * q) - kp * p) / ix,  # Euler's equations with drag
        (ty - (r * ix * p - p * iz * r) - kq * q) / iy,
        (tz - (p * iy * q - q * ix * p) - kr * r) / iz,
    ])


def allocation_matrix(cfg: UavConfig) -> np.ndarray:
    """M (4x4) with [T, tau_x, tau_y, tau_z] = M f for rotor thrusts f (4,) in N.

    X configuration as the PX4 X500: rotors at (+, -), (-, +), (+, +), (-, -) times arm / sqrt(2); the first two
    spin counter-clockwise seen from above, so their reaction torque on the body is -k_m f about z.
    """
    d = cfg.arm_m / math.sqrt(2.0)
    x = d * np.array([1.0, -1.0, 1.0, -1.0])
    y = d * np.array([-1.0, 1.0, 1.0, -1.0])
    spin = np.array([-1.0, -1.0, 1.0, 1.0])
    return np.array([np.ones(4), y, -x, spin * cfg.rotor_moment_constant_m])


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


class RigidBodyUav:
    """Closed-loop quadrotor of Eq. (8): the rigid body under the cascaded controller, with UavModel's interface.

    Outer loop: tracking_law on [p, v, a_c, j_c] per horizontal axis, where p, v are the body's and a_c, j_c the
    controller's desired acceleration and jerk, integrated from the law's snap (a_c bounded by g tan(tilt_max),
    without wind-up). Force: f = m (a_c, a_z) + m g e_z + K v (drag feed-forward), a_z from the altitude hold.
    Attitude reference: attitude_for_force(f) at yaw 0, its rates and accelerations from f's jerk and snap.
    Inner loop: inverse dynamics, I omega_d = tau - omega x I omega - K_w omega, with the Euler-angle error obeying
    e'' + 2 zeta w_n e' + w_n^2 e = 0. Thrust T = f . z_body. The rotor thrusts are clipped by `mix`.
    """

    def __init__(self, cfg: UavConfig) -> None:
        self.cfg = cfg
        self._x = np.zeros(16)
        self._x[0:2] = cfg.start_xy
        self._x[2] = cfg.altitude_m
        self._t = 0.0
        self._m = allocation_matrix(cfg)
        self._m_inv = np.linalg.inv(self._m)
        self._k_lin = np.asarray(cfg.linear_drag_nspm)
        self._a_max = cfg.g_mps2 * math.tan(cfg.tilt_max_rad)

    # --- controller --------------------------------------------------------------------------------------------
    def _force(self, x: np.ndarray) -> np.ndarray:
        """Desired force f (3,) in N in the map frame (before the tilt limit)."""
        c = self.cfg
        w, zeta = c.altitude_frequency_radps, c.altitude_damping
        a_z = -w * w * (x[2] - c.altitude_m) - 2.0 * zeta * w * x[5]
        return np.array([c.mass_kg * x[12], c.mass_kg * x[13], c.mass_kg * (c.g_mps2 + a_z)]) + self._k_lin * x[V]

    def control(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rotor thrusts (4,) N, snap command (2,) m/s^4, attitude reference (3,) rad) at time t for state x (16,).

        Scalar arithmetic throughout: this runs 40 times per sim step."""
        c = self.cfg
        m = c.mass_kg
        kx, ky, _ = c.linear_drag_nspm
        (px, py, _, vx, vy, _, roll, pitch, yaw, p, q, r, ax, ay, jx, jy) = x.tolist()
        (rx, rvx, rax, rjx, rsx), (ry, rvy, ray, rjy, rsy) = c.ground_track(t).tolist()
        # Outer loop: the r1..r4 law on [p, v, a_c, j_c] (tracking_law, written out).
        snap_x = rsx - c.r4 * (jx - rjx) - c.r3 * (ax - rax) - c.r2 * (vx - rvx) - c.r1 * (px - rx)
        snap_y = rsy - c.r4 * (jy - rjy) - c.r3 * (ay - ray) - c.r2 * (vy - rvy) - c.r1 * (py - ry)
        f0 = self._force(x)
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

    def _rate(self, t: float, x: np.ndarray) -> np.ndarray:
        rotors, snap, _ = self.control(t, x)
        wrench = self._m @ rotors
        return np.concatenate([rigid_body_rates(x[:12], wrench[0], wrench[1:], self.cfg), x[J_C], snap])

    def _project(self, x: np.ndarray) -> np.ndarray:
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

    def step(self, t: float, dt: float, substeps: int = 10) -> None:
        """Advance the closed loop from t to t + dt (s) with `substeps` RK4 steps; the controller runs inside."""
        self._x = rk4(self._rate, t, dt, self._x, substeps, self._project)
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
        return self.control(self._t, self._x)[0]


def make_uav(cfg: UavConfig) -> UavModel | RigidBodyUav:
    """The UAV plant `cfg.model` names: UavModel (Eq. 9) or RigidBodyUav (Eq. 8)."""
    return RigidBodyUav(cfg) if cfg.model == "rigid_body" else UavModel(cfg)
