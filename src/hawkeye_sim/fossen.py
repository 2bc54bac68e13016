"""3-DOF surge/sway/yaw USV dynamics in Fossen's form, with two thrusters and the USV's own speed autopilot (pure).

    M nu_dot + C(nu_r) nu_r + D(nu_r) nu_r = tau        (Fossen 2021, Handbook of Marine Craft Hydrodynamics and
                                                         Motion Control, 2nd ed.; nu = [u, v, r] in the body frame,
                                                         nu_r = nu - nu_water)

The parameters are those of the Otter, a 2 m twin-hull USV by Maritime Robotics, as Fossen models it in the MSS
toolbox (VESSELS/otter.m): 55 kg hull plus a 25 kg payload, yaw radius of gyration L/4, added mass
X_udot = -2.7 rho nabla^(5/3) / L^2 (Soding 1982, MSS addedMassSurge), Y_vdot = -1.5 m, N_rdot = -1.7 I_z; linear
damping from the top speed (6 knots at full thrust) and from time constants of 1 s in sway and yaw, yaw damping
N_r (1 + 10 |r|) r; two propellers 0.395 m either side of the centre line, up to 119.7 N ahead and 66.7 N astern
each (MSS's k n|n| at its propeller speed limits). Thrust follows its demand with a first-order lag of 0.1 s, in
place of the propeller speed's. The centre of gravity is taken at the origin (MSS offsets it by a few cm), and Fossen's
strip-theory cross-flow drag is replaced by a quadratic sway damping of the same order, 0.5 rho C_d (2 L T) |v| v.

Frames: ROS's ENU world (x east, y north, yaw counter-clockwise) and a body frame x forward, y left, so a right
propeller pushing harder turns the hull to the left (positive r).

The water's velocity (current plus the waves' orbital velocity) enters through nu_r, so the damping acts on the
hull's motion relative to the water. The first-order wave force is that on a body small against the wavelength
(a 2 m hull in the 14 m waves of T_p = 3 s; Faltinsen 1990, Sea Loads on Ships and Offshore Structures, Sec. 3.4,
the long-wave limit): the Froude-Krylov force rho nabla a_water = m a_water on the water's acceleration at the hull,
and the added-mass force -X_udot, -Y_vdot times the water's acceleration as the moving hull meets it. With the
added mass in M acting on the hull's own acceleration, a hull without a force of its own rides the waves' orbital
motion in full, as small craft do; damping alone would let it lag and take a third to a half. The first-order yaw
moment (the pressure gradient's variation along the hull, a few per cent at k L = 0.9) is left out. The waves'
mean and slowly varying second-order drift force (hawkeye_sim.sea.RandomSea.drift_force) enters as a force.
`/usv_<i>/cmd_vel` stays the interface: the autopilot turns the commanded (v, w) into the two thrusts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_nonnegative, require_positive
from hawkeye_common.constants import G_MPS2
from hawkeye_common.kinematics import wrap_angle
from hawkeye_sim.sea import RHO_KGPM3, RandomSea


def _columns(*columns: np.ndarray | float) -> np.ndarray:
    """(N, len(columns)) from columns of N values each (the first one an array, the others arrays or scalars):
    np.column_stack for 1-D columns, at a third of its cost (this runs a hundred times per sim step)."""
    out = np.empty((len(columns[0]), len(columns)))
    for j, column in enumerate(columns):
        out[:, j] = column
    return out


@dataclass(frozen=True)
class FossenUsvConfig:
    hull_mass_kg: float = param(55.0, "hull mass (Otter, MSS otter.m)", "kg")
    payload_kg: float = param(25.0, "payload mass", "kg")
    length_m: float = param(2.0, "hull length L", "m")
    beam_m: float = param(1.08, "overall beam of the two hulls", "m")
    draft_m: float = param(0.195, "draft with the payload (MSS: 19.5 cm at 25 kg)", "m")
    yaw_gyration_radius_m: float = param(0.5, "radius of gyration in yaw (L / 4)", "m")
    sway_added_mass_ratio: float = param(1.5, "-Y_vdot / m")
    yaw_added_inertia_ratio: float = param(1.7, "-N_rdot / I_z")
    top_speed_mps: float = param(6 * 0.5144, "speed at full forward thrust (6 knots), sets X_u", "m/s")
    sway_time_constant_s: float = param(1.0, "M_22 / -Y_v", "s")
    yaw_time_constant_s: float = param(1.0, "M_33 / -N_r", "s")
    yaw_damping_quadratic: float = param(10.0, "k of the yaw damping N_r (1 + k |r|) r", "s/rad")
    sway_drag_coefficient: float = param(1.0, "C_d of the quadratic sway damping 0.5 rho C_d (2 L T) |v| v")
    thrust_ahead_max_n: float = param(0.5 * 24.4 * G_MPS2, "maximum forward thrust of one propeller", "N")
    thrust_astern_max_n: float = param(0.5 * 13.6 * G_MPS2, "maximum reverse thrust of one propeller", "N")
    propeller_arm_m: float = param(0.395, "distance of each propeller from the centre line", "m")
    thrust_time_constant_s: float = param(0.1, "first-order lag of each propeller's thrust", "s")
    surge_bandwidth_radps: float = param(2.0, "autopilot: bandwidth of the surge speed loop", "rad/s")
    yaw_rate_bandwidth_radps: float = param(5.0, "autopilot: bandwidth of the yaw rate loop", "rad/s")
    substeps: int = param(10, "integration substeps (RK4) per sim step")

    def __post_init__(self) -> None:
        require_positive(self, "hull_mass_kg", "length_m", "beam_m", "draft_m", "yaw_gyration_radius_m",
                         "top_speed_mps", "sway_time_constant_s", "yaw_time_constant_s", "thrust_ahead_max_n",
                         "thrust_astern_max_n", "propeller_arm_m", "thrust_time_constant_s",
                         "surge_bandwidth_radps", "yaw_rate_bandwidth_radps")
        require_nonnegative(self, "payload_kg", "sway_added_mass_ratio", "yaw_added_inertia_ratio",
                            "yaw_damping_quadratic", "sway_drag_coefficient")
        require(self.substeps >= 1, "substeps", f"must be >= 1, got {self.substeps}")

    @property
    def mass_kg(self) -> float:
        return self.hull_mass_kg + self.payload_kg

    @property
    def inertia_matrix(self) -> np.ndarray:
        """M = M_RB + M_A, diagonal for the centre of gravity at the origin (kg, kg, kg m^2)."""
        m, L = self.mass_kg, self.length_m
        x_udot = 2.7 * RHO_KGPM3 * (m / RHO_KGPM3) ** (5.0 / 3.0) / L ** 2  # -X_udot
        i_z = m * self.yaw_gyration_radius_m ** 2
        return np.diag([m + x_udot, m * (1.0 + self.sway_added_mass_ratio),
                        i_z * (1.0 + self.yaw_added_inertia_ratio)])

    @property
    def linear_damping(self) -> np.ndarray:
        """-[X_u, Y_v, N_r]: surge from the top speed at full thrust, sway and yaw from their time constants."""
        M = np.diag(self.inertia_matrix)
        return np.array([2.0 * self.thrust_ahead_max_n / self.top_speed_mps, M[1] / self.sway_time_constant_s,
                         M[2] / self.yaw_time_constant_s])


class FossenUsvs:
    """N USVs: their body velocities nu (N, 3) [u m/s, v m/s, r rad/s] and thrusts (N, 2) [left, right] in N."""

    def __init__(self, cfg: FossenUsvConfig, n: int) -> None:
        self.cfg = cfg
        self.M = np.diag(cfg.inertia_matrix)  # (3,) diagonal
        self.D_lin = cfg.linear_damping
        self.sway_quadratic = 0.5 * RHO_KGPM3 * cfg.sway_drag_coefficient * 2.0 * cfg.length_m * cfg.draft_m
        self.nu = np.zeros((n, 3))
        self.thrust = np.zeros((n, 2))

    def damping(self, nu_r: np.ndarray) -> np.ndarray:
        """D(nu_r) nu_r (N, 3): linear, quadratic in sway, N_r (1 + k |r|) r in yaw."""
        u, v, r = nu_r[:, 0], nu_r[:, 1], nu_r[:, 2]
        return _columns(self.D_lin[0] * u, self.D_lin[1] * v + self.sway_quadratic * np.abs(v) * v,
                        self.D_lin[2] * (1.0 + self.cfg.yaw_damping_quadratic * np.abs(r)) * r)

    def coriolis(self, nu_r: np.ndarray) -> np.ndarray:
        """C(nu_r) nu_r (N, 3) of the diagonal M (rigid body and added mass together, CG at the origin)."""
        m11, m22 = self.M[0], self.M[1]
        u, v, r = nu_r[:, 0], nu_r[:, 1], nu_r[:, 2]
        return _columns(-m22 * v * r, m11 * u * r, (m22 - m11) * u * v)

    def generalized_force(self, thrust: np.ndarray) -> np.ndarray:
        """tau (N, 3) of the thrusts [left, right]: surge force and yaw moment, no sway force."""
        arm = self.cfg.propeller_arm_m
        return _columns(thrust[:, 0] + thrust[:, 1], 0.0, arm * (thrust[:, 1] - thrust[:, 0]))

    def thrust_demand(self, v_cmd: np.ndarray, w_cmd: np.ndarray) -> np.ndarray:
        """The autopilot: surge and yaw-rate loops with damping feed-forward, allocated to the two propellers and
        clipped to their limits (N, 2). It uses the USV's own speed and yaw rate, as an onboard autopilot does."""
        c = self.cfg
        u, r = self.nu[:, 0], self.nu[:, 2]
        X = self.M[0] * c.surge_bandwidth_radps * (v_cmd - u) + self.D_lin[0] * v_cmd
        N = (self.M[2] * c.yaw_rate_bandwidth_radps * (w_cmd - r)
             + self.D_lin[2] * (1.0 + c.yaw_damping_quadratic * np.abs(w_cmd)) * w_cmd)
        diff = N / c.propeller_arm_m
        thrust = _columns(0.5 * (X - diff), 0.5 * (X + diff))
        return np.clip(thrust, -c.thrust_astern_max_n, c.thrust_ahead_max_n)

    def _derivatives(self, yaw: np.ndarray, nu: np.ndarray, thrust: np.ndarray, demand: np.ndarray,
                     water_xy: np.ndarray, force_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(d pose, d nu, d thrust) / dt for world-frame water velocity water_xy and external force force_xy
        (N, 2)."""
        c, s = np.cos(yaw), np.sin(yaw)

        def to_body(xy: np.ndarray) -> np.ndarray:
            return _columns(c * xy[:, 0] + s * xy[:, 1], -s * xy[:, 0] + c * xy[:, 1], 0.0)

        nu_r = nu - to_body(water_xy)
        tau = self.generalized_force(thrust) + to_body(force_xy)
        nu_dot = (tau - self.coriolis(nu_r) - self.damping(nu_r)) / self.M
        pose_dot = _columns(c * nu[:, 0] - s * nu[:, 1], s * nu[:, 0] + c * nu[:, 1], nu[:, 2])
        return pose_dot, nu_dot, (demand - thrust) / self.cfg.thrust_time_constant_s

    def step(self, pose: ArrayLike, v_cmd: ArrayLike, w_cmd: ArrayLike, dt: float,
             water_xy: ArrayLike | None = None, force_xy: ArrayLike | None = None,
             substeps: int | None = None) -> np.ndarray:
        """Advance by dt (s) with the commands, the water velocity (N, 2) m/s and an external world-frame force
        (N, 2) N (wave drift) held: returns the new poses (N, 3) [x, y, yaw] and updates nu and the thrusts (RK4 in
        `substeps` steps, by default the configured number)."""
        x = np.asarray(pose, dtype=float).copy()
        n = len(self.nu)
        if x.shape != (n, 3):
            raise ValueError(f"pose must have shape ({n}, 3), got {x.shape}")
        v_cmd, w_cmd = np.asarray(v_cmd, dtype=float), np.asarray(w_cmd, dtype=float)
        water = np.zeros((n, 2)) if water_xy is None else np.asarray(water_xy, dtype=float)
        force = np.zeros((n, 2)) if force_xy is None else np.asarray(force_xy, dtype=float)
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be finite and >= 0, got {dt!r}")
        substeps = self.cfg.substeps if substeps is None else substeps
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        h = dt / substeps
        for _ in range(substeps):
            demand = self.thrust_demand(v_cmd, w_cmd)  # the autopilot runs at the substep rate
            state = (x, self.nu, self.thrust)
            k1 = self._derivatives(state[0][:, 2], state[1], state[2], demand, water, force)
            mid = [s + 0.5 * h * k for s, k in zip(state, k1)]
            k2 = self._derivatives(mid[0][:, 2], mid[1], mid[2], demand, water, force)
            mid = [s + 0.5 * h * k for s, k in zip(state, k2)]
            k3 = self._derivatives(mid[0][:, 2], mid[1], mid[2], demand, water, force)
            end = [s + h * k for s, k in zip(state, k3)]
            k4 = self._derivatives(end[0][:, 2], end[1], end[2], demand, water, force)
            x, self.nu, self.thrust = (s + h / 6.0 * (a + 2.0 * b + 2.0 * cc + d)
                                       for s, a, b, cc, d in zip(state, k1, k2, k3, k4))
        x[:, 2] = wrap_angle(x[:, 2])
        return x

    def wave_force(self, sea: RandomSea, t: float, pose: np.ndarray) -> np.ndarray:
        """First-order wave force (N, 2) in N, world frame, at time t (s) on hulls at poses (N, 3) moving at their
        present velocity: m a_water (Froude-Krylov) plus the added mass times the water's acceleration met along
        the hull's path (module docstring)."""
        c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
        u, v = self.nu[:, 0], self.nu[:, 1]
        met = sea.orbital_acceleration(t, pose[:, :2], _columns(c * u - s * v, s * u + c * v))
        # The added mass differs in surge and sway: -X_udot, -Y_vdot act on the body-frame components.
        surge, sway = self.M[:2] - self.cfg.mass_kg
        along, across = surge * (c * met[:, 0] + s * met[:, 1]), sway * (-s * met[:, 0] + c * met[:, 1])
        added = _columns(c * along - s * across, s * along + c * across)
        return self.cfg.mass_kg * sea.orbital_acceleration(t, pose[:, :2]) + added

    def step_in_sea(self, sea: RandomSea, t: float, pose: ArrayLike, v_cmd: ArrayLike, w_cmd: ArrayLike,
                    dt: float, substeps: int | None = None) -> np.ndarray:
        """`step` from t to t + dt (s) in `sea`: its water velocity, first-order wave force and drift force taken
        at mid-step, at the poses (N, 3) and velocities the step starts from, and held over it."""
        pose = np.asarray(pose, dtype=float)
        mid = t + 0.5 * dt
        force = (sea.drift_force(mid, pose[:, :2], pose[:, 2], self.cfg.length_m, self.cfg.beam_m)
                 + self.wave_force(sea, mid, pose))
        return self.step(pose, v_cmd, w_cmd, dt, sea.water_velocity(mid, pose[:, :2]), force, substeps)
