"""The UAV's configuration, tracking law and integrator (paper Eq. 8-11; docs/design.md, "Readings of the paper's
loose parts").

Under Assumption 2 (constant altitude, small angles, yaw 0) each horizontal axis of Eq. (9) is a chain of four
integrators: state [p, v, a, j] with a = g theta (x) or a = -g phi (y), j = da/dt, input u = dj/dt (snap).
The r1..r4 state feedback with the flight plan's derivatives as feedforward makes the tracking error obey
e'''' + r4 e''' + r3 e'' + r2 e' + r1 e = 0. The plants: `hawkeye_sim.uav_integrator` (that chain, the paper's)
and `hawkeye_sim.uav_rigid_body` (the quadrotor of Eq. 8 under `hawkeye_sim.uav_controller`).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_positive
from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import TrackingLawConfig

MODELS: tuple[str, ...] = ("integrator", "rigid_body")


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
class UavConfig(TrackingLawConfig):
    """UAV tracking gains (TrackingLawConfig, which the planner shares), altitude and start; the plant model and its
    rigid-body parameters (the flight plan it tracks is hawkeye_common.flight_plan)."""

    altitude_m: float = param(30.0, "Constant flight altitude z (Assumption 2)", "m")
    start_xy: tuple[float, ...] = param([0.0, 0.0], "Start position (x, y) in the map frame, at rest", "m")
    model: str = param("integrator", "UAV plant: 'integrator' (Eq. 9, four integrators per axis: the paper) or "
                       "'rigid_body' (Eq. 8, Newton-Euler quadrotor with attitude, rotor limits and drag)", "")
    # Rigid body (model 'rigid_body' only). Defaults: the Holybro X500 V2 as PX4 models it (PX4-gazebo-models,
    # models/x500_base/model.sdf and models/x500/model.sdf); see docs/experiments/uav-rigid-body.md, "Parameters:
    # Holybro X500 V2".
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
        super().__post_init__()
        require_finite(self, "altitude_m")
        require_positive(self, "altitude_m")
        start = tuple(self.start_xy)
        require(len(start) == 2, "start_xy", f"needs 2 entries (x, y), got {len(start)}")
        require(
            all(isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v) for v in start),
            "start_xy",
            f"entries must be finite numbers, got {start!r}",
        )
        object.__setattr__(self, "start_xy", tuple(float(v) for v in start))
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
        weight = self.mass_kg * G_MPS2
        require(4.0 * self.rotor_thrust_max_n * math.cos(self.tilt_max_rad) > weight, "rotor_thrust_max_n",
                f"four rotors of {self.rotor_thrust_max_n} N cannot hold the weight {weight:.2f} N at the tilt limit "
                f"{self.tilt_max_rad} rad")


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


# State of the rigid-body closed loop (16,). The body's (12,): position (m, map), velocity (m/s, map), ZYX Euler
# angles (roll, pitch, yaw) in rad, body angular velocity (p, q, r) in rad/s (REP-103 body frame: x forward, y left,
# z up).
P, V, ETA, OMEGA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
# Then its controller's: desired horizontal acceleration (m/s^2) and jerk (m/s^3).
A_C, J_C = slice(12, 14), slice(14, 16)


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
