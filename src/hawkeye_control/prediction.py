"""What a controller does while the camera does not see its USV (pure; no clock, no ROS): predict its pose from the
last estimate and its own commands for at most a horizon, then stop.

The USV has no sensor of its own, so dead reckoning on the commanded unicycle motion is all it has. It ignores the
sea's drift (about 0.1 m/s under the waves scenario) and the hull's lag, so the horizon should stay short: long
enough to sail through a short occlusion (out from under a footbridge deck), not so long that the prediction
wanders. A horizon of 0 stops the USV at once, the behaviour without prediction.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require
from hawkeye_common.kinematics import step_unicycle
from hawkeye_control.wave_filter import WaveFilter, WaveFilterConfig


_COMMANDS_KEPT = 64  # commands whose arrivals `PosePredictor.ahead` knows: 3.2 s of them at 20 Hz


@dataclass(frozen=True)
class LossConfig:
    predict_horizon_s: float = param(0.0, "while its USV is not seen, control on the pose dead-reckoned from the "
                                     "last estimate and the commands for at most this long, then stop (0 = stop "
                                     "at once)", "s")
    input_timeout_s: float = param(0.5, "once no step's inputs (pose and reference) have come for this long on the "
                                   "node's clock, command a stop and say so, until they come again (0 = never)", "s")

    def __post_init__(self) -> None:
        for key in ("predict_horizon_s", "input_timeout_s"):
            value = getattr(self, key)
            require(math.isfinite(value) and value >= 0.0, key, f"must be finite and >= 0, got {value!r}")


class PosePredictor:
    """The pose a controller acts on: the estimate when there is one (its position wave-filtered when `wave` is
    enabled, hawkeye_control.wave_filter), else the prediction within the horizon."""

    def __init__(self, cfg: LossConfig, wave: WaveFilterConfig | None = None) -> None:
        self.cfg = cfg
        self._wave = WaveFilter(wave) if wave is not None and wave.enabled else None
        self._pose: np.ndarray | None = None  # last estimate or prediction
        self._command = (0.0, 0.0)  # (v, w) last commanded
        # (time s it reaches the hull, v, w) of the latest commands, oldest first
        self._sent: deque[tuple[float, float, float]] = deque(maxlen=_COMMANDS_KEPT)
        self._unseen_s = 0.0

    def pose(self, estimate: np.ndarray | None, dt: float) -> np.ndarray | None:
        """The pose to control on after dt s since the last call, or None (stop)."""
        if self._wave is not None:
            # The command of the step just ended moved the hull along its heading then.
            yaw = 0.0 if self._pose is None else float(self._pose[2])
            u = self._command[0] * np.array([math.cos(yaw), math.sin(yaw)])
            low = self._wave.update(None if estimate is None else np.asarray(estimate[:2], dtype=float), dt, u)
            if estimate is not None:
                estimate = np.array([low[0], low[1], float(estimate[2])])
        if estimate is not None:
            self._pose, self._unseen_s = np.asarray(estimate, dtype=float), 0.0
            return self._pose
        self._unseen_s += dt
        horizon = self.cfg.predict_horizon_s
        if self._pose is None or horizon == 0.0 or self._unseen_s > horizon + 1e-9:  # 1e-9: sums of steps
            self._pose, self._command = None, (0.0, 0.0)
            self._sent.clear()
            return None
        self._pose = step_unicycle(self._pose[None, :], np.array([self._command[0]]),
                                   np.array([self._command[1]]), dt)[0]
        return self._pose

    @property
    def last_pose(self) -> np.ndarray | None:
        """The pose last returned by `pose` (the estimate, or the prediction), None while the USV is lost."""
        return self._pose

    def compensated_speed(self, v: float, v_min: float, v_max: float, *, saturated: bool) -> float:
        """The speed command v (m/s) less the wave filter's surge compensation (hawkeye_control.wave_filter), within
        [v_min, v_max]. v itself without the compensation, while the USV is unseen, and while the control law is
        `saturated`: then it approaches at full speed, where the waves' motion does not matter and a compensation
        clipped at v_max would only slow it."""
        wave = self._wave
        if (wave is None or wave.cfg.surge_compensation == 0.0 or saturated or self._pose is None
                or self._unseen_s > 0.0):
            return v
        yaw = float(self._pose[2])
        along = float(np.array([math.cos(yaw), math.sin(yaw)]) @ wave.wave_velocity(wave.cfg.compensation_lead_s))
        return min(max(v - wave.cfg.surge_compensation * along, v_min), v_max)

    def ahead(self, pose: np.ndarray, delay_s: float, t_s: float) -> np.ndarray:
        """`pose`, of time `t_s` (s), delay_s (s) later under the commands as they reach the hull (`commanded`): the
        one in force at t_s, then each that arrives before t_s + delay_s from its arrival on (the last command sent
        when none was given an arrival). When commands come more than a frame after their frames, several are on
        their way at once, and the last one sent reaches the hull only after the others."""
        if not self._sent:
            return _drive(pose, self._command, delay_s)
        end = t_s + delay_s
        in_force = next((c for c in reversed(self._sent) if c[0] <= t_s), self._sent[0])
        at = t_s
        for arrival, v, w in self._sent:
            if at < arrival < end:
                pose, at, in_force = _drive(pose, in_force[1:], arrival - at), arrival, (arrival, v, w)
        return _drive(pose, in_force[1:], end - at)

    def take_commands(self, other: PosePredictor) -> None:
        """The commands `other` sent (and their arrivals) as this one's: they are on their way to the hull whatever
        this predictor's estimates were (a step taken back, a blind answer worked out on a copy)."""
        self._command, self._sent = other._command, deque(other._sent, maxlen=_COMMANDS_KEPT)

    def commanded(self, v: float, w: float, arrival_s: float | None = None) -> None:
        """The command sent for the pose just returned: the motion the next prediction follows. `arrival_s`: when
        (s, the frames' time) it reaches the hull, for `ahead`."""
        self._command = (float(v), float(w))
        if arrival_s is not None:
            self._sent.append((float(arrival_s), float(v), float(w)))


def _drive(pose: np.ndarray, command: tuple[float, float], dt: float) -> np.ndarray:
    """`pose` dt (s) on under the unicycle command (v, w)."""
    return step_unicycle(pose[None, :], np.array([command[0]]), np.array([command[1]]), dt)[0]
