"""The simulated world's bodies (pure; no clock, no ROS): the UAV tracking its flight plan and the USVs (the paper's
unicycle, or the Otter's Fossen dynamics) in the sea and current, advanced one sim step at a time under the USVs'
latest commands. The sim node publishes its state and feeds it the commands; the in-process mode does the same."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import Params, param, require, require_nonnegative, require_positive
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.usv import UsvLimits, saturate
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.sea import RandomSea, SeaConfig
from hawkeye_sim.uav import UavConfig
from hawkeye_sim.uav_integrator import UavModel
from hawkeye_sim.uav_rigid_body import RigidBodyUav
from hawkeye_sim.usv import step_drifting_unicycle

DYNAMICS = ("kinematic", "fossen")


@dataclass(frozen=True)
class PlantConfig:
    step_s: float = param(0.05, "simulation (and camera, control) step", "s")
    usv_dynamics: str = param("kinematic", "USV plant: 'kinematic' (the paper's unicycle, Eq. 6-7) or 'fossen' "
                              "(3-DOF Otter model with thrusters and autopilot, fossen.* parameters)")
    usv_initial_poses: tuple[float, ...] = param(
        [-20.0, -2.5, 0.0, -20.0, 7.5, 0.0, -20.0, -7.5, 0.0, -20.0, 2.5, 0.0],
        "initial [x, y, yaw] of USV 1..N, flattened", "m, m, rad")
    command_timeout_s: float = param(1.0, "each USV's autopilot stops it (zero speed and turn rate) once no command "
                                     "has come for this long, as a real autopilot's failsafe does, checked at each "
                                     "step's start; the next command moves it again (0 = never)", "s")

    def __post_init__(self) -> None:
        require_positive(self, "step_s")
        require_nonnegative(self, "command_timeout_s")
        require(self.usv_dynamics in DYNAMICS, "usv_dynamics",
                f"must be one of {DYNAMICS}, got {self.usv_dynamics!r}")
        require(len(self.usv_initial_poses) >= 3 and len(self.usv_initial_poses) % 3 == 0, "usv_initial_poses",
                f"needs 3 numbers [x, y, yaw] per USV, got {len(self.usv_initial_poses)}")
        require(all(np.isfinite(self.usv_initial_poses)), "usv_initial_poses", "must be finite")

    @property
    def n_usv(self) -> int:
        return len(self.usv_initial_poses) // 3

    @property
    def step_ns(self) -> int:
        return int(round(self.step_s * 1e9))


def make_uav(cfg: UavConfig, plan: FlightPlanConfig) -> UavModel | RigidBodyUav:
    """The UAV plant `cfg.model` names, tracking `plan`: UavModel (Eq. 9) or RigidBodyUav (Eq. 8)."""
    return RigidBodyUav(cfg, plan) if cfg.model == "rigid_body" else UavModel(cfg, plan)


class Plant:
    """State: the step count k (time k step_s), the UAV, the USV poses usv (N, 3) [x, y, yaw], the commands (N, 2)
    [v, w] held over the current step, when each USV's last command came (s), which USVs their autopilots have
    stopped for want of commands (`stopped`, N), and the sea's drift velocity (N, 2) over the step that ended."""

    def __init__(self, cfg: PlantConfig, uav: UavConfig, plan: FlightPlanConfig, limits: UsvLimits, sea: SeaConfig,
                 fossen: FossenUsvConfig | None = None) -> None:
        n = cfg.n_usv
        self.cfg, self.limits = cfg, limits
        self.uav = make_uav(uav, plan)
        self.sea = RandomSea(sea)
        self.fossen = FossenUsvs(fossen or FossenUsvConfig(), n) if cfg.usv_dynamics == "fossen" else None
        self.usv = np.asarray(cfg.usv_initial_poses, float).reshape(n, 3)
        self.k = 0
        self.commands = np.zeros((n, 2))
        self.commanded_s = np.zeros(n)
        self.stopped = np.zeros(n, dtype=bool)
        self.drift = np.zeros((n, 2))
        self._uav_next: tuple[int, UavModel | RigidBodyUav] | None = None  # (k, the UAV at k + 1)

    @classmethod
    def from_params(cls, params: Params) -> Plant:
        """The plant the sim node's parameters describe (`fossen.*` only for the Fossen plant)."""
        cfg = params.config(PlantConfig)
        fossen = params.config(FossenUsvConfig, "fossen.") if cfg.usv_dynamics == "fossen" else None
        return cls(cfg, params.config(UavConfig, "uav."), params.config(FlightPlanConfig, "flight_plan."),
                   params.config(UsvLimits), params.config(SeaConfig, "sea."), fossen)

    @property
    def n_usv(self) -> int:
        return len(self.usv)

    @property
    def t_ns(self) -> int:
        return self.k * self.cfg.step_ns

    def command(self, i: int, v: float, w: float, at_s: float | None = None) -> bool:
        """Hold (v m/s, w rad/s) for USV i from now on (at `at_s`, s; default the present step's time); a
        non-finite command is refused (False) and the previous one kept."""
        if not (math.isfinite(v) and math.isfinite(w)):
            return False
        self.commands[i] = [v, w]
        self.commanded_s[i] = self.k * self.cfg.step_s if at_s is None else at_s
        self.stopped[i] = False
        return True

    def advance(self, switches: Sequence[tuple[float, int, float, float]] = ()) -> int:
        """One step of every body: the commands saturated at the USVs' limits, the sea and the current taken at
        mid-step (the drift of the unicycle; each stretch's own for the Otter). `switches` (real time: a command
        applied as it arrives, as a boat's autopilot does) are (f, i, v, w): USV i's command becomes (v m/s,
        w rad/s) a fraction f of the way through the step (f <= 0: from its start), in order of f; the step is
        integrated stretch by stretch between them. Returns how many switches were refused as non-finite."""
        dt = self.cfg.step_s
        t = self.k * dt
        refused, cuts = 0, []
        for f, i, v_cmd, w_cmd in sorted(switches, key=lambda e: e[0]):
            if not f < 1.0:
                raise ValueError(f"a command switch at f = {f} of the step belongs to a later step")
            if f <= 0.0:
                refused += not self.command(i, v_cmd, w_cmd, t)
            else:
                cuts.append((f, i, v_cmd, w_cmd))
        timeout = self.cfg.command_timeout_s
        if timeout > 0.0:
            silent = (t - self.commanded_s >= timeout - 1e-9) & ~self.stopped
            self.commands[silent] = 0.0
            self.stopped |= silent
        if self.fossen is None:
            self.drift = self.sea.velocity_disturbance(t + 0.5 * dt, self.usv[:, :2])
        start = 0.0
        for f, i, v_cmd, w_cmd in [*cuts, (1.0, -1, 0.0, 0.0)]:
            if f > start:
                self._integrate(t + start * dt, (f - start) * dt)
                start = f
            if i >= 0:
                refused += not self.command(i, v_cmd, w_cmd, t + f * dt)
        if self._uav_next is not None and self._uav_next[0] == self.k:
            self.uav = self._uav_next[1]
        else:
            self.uav.step(t, dt)
        self._uav_next = None
        self.k += 1
        return refused

    def prepare(self) -> None:
        """Integrate the UAV over the coming step ahead of advance(): nothing the step's commands change moves it,
        so the sim does this while it waits for them, and advance() has only the USVs left. `uav` stays the present
        one until then."""
        if self._uav_next is None:
            uav = copy.deepcopy(self.uav)
            uav.step(self.k * self.cfg.step_s, self.cfg.step_s)
            self._uav_next = (self.k, uav)

    def _integrate(self, t: float, dt: float) -> None:
        """The USVs from t over dt (s) under the present commands."""
        v, w = saturate(self.commands[:, 0], self.commands[:, 1], self.limits)
        if self.fossen is None:
            self.usv = step_drifting_unicycle(self.usv, v, w, dt, self.drift)
        else:
            # A stretch of a step takes its share of the step's substeps, so that a step cut where commands
            # arrive (real time) costs about what a whole one does, in substeps no longer.
            substeps = max(1, math.ceil(dt / self.cfg.step_s * self.fossen.cfg.substeps - 1e-9))
            self.usv = self.fossen.step_in_sea(self.sea, t, self.usv, v, w, dt, substeps)

    def usv_velocity(self, i: int) -> tuple[np.ndarray, float]:
        """USV i's world velocity (3,) m/s and yaw rate rad/s over the step that ended in its present state."""
        yaw = self.usv[i, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        if self.fossen is None:
            v, w = self.commands[i]
            return np.array([v * c + self.drift[i, 0], v * s + self.drift[i, 1], 0.0]), float(w)
        u, v, r = self.fossen.nu[i]
        return np.array([c * u - s * v, s * u + c * v, 0.0]), float(r)
