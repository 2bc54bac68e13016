"""One USV's controller, whole (pure; no clock, no ROS): from its pose estimate and reference of each frame to the
speed and turn-rate command.

The pose it acts on comes from the PosePredictor (the estimate, wave-filtered when the wave filter is on; while the
USV is unseen, its dead-reckoned pose for at most `predict_horizon_s`; then none, and the USV is stopped with its
controller state held). The control law (the fuzzy adaptive terminal SMC or a baseline) turns pose and reference into
(v, w); when that velocity of the control point would bring it too near another USV within the safety horizon, the
nearest velocity that does not replaces it (hawkeye_control.safety.orca); the wave filter's surge compensation then
comes off v; last, v is bounded so that no pair of hulls comes closer than the safety distance
(hawkeye_control.safety.brake). Both safety parts act on the hull states the camera saw (the planner's view, which
the neighbours' controllers share); while this USV is unseen, the barrier acts on its predicted pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from hawkeye_common.config import param, require
from hawkeye_common.interfaces import Reference
from hawkeye_common.usv import ControlPointConfig, HullConfig, SafetyConfig, UsvLimits
from hawkeye_control.baselines import ControlLawConfig, make_controller
from hawkeye_control.fsmc import FsmcConfig, FsmcOutput
from hawkeye_control.prediction import LossConfig, PosePredictor
from hawkeye_control.safety import brake, orca
from hawkeye_control.wave_filter import WaveFilterConfig

# The first frame's command holds for a frame period not known yet: the barrier takes the sim's default step.
FIRST_FRAME_PERIOD_S = 0.05


class Sighting(Enum):
    """What the command was computed on."""

    SEEN = "seen"  # this frame's estimate
    PREDICTED = "predicted"  # the dead-reckoned pose (unseen, within the horizon)
    LOST = "lost"  # nothing: the command is a stop


@dataclass(frozen=True)
class Command:
    """The command (v m/s, w rad/s) for one frame, the control law's internals (None when stopped) and what it was
    computed on."""

    v: float
    w: float
    internals: FsmcOutput | None
    sighting: Sighting


@dataclass(frozen=True)
class LatencyConfig:
    compensate_latency: bool = param(False, "act on the pose and reference predicted to when the command reaches "
                                     "the hull: the frame's age once its inputs are complete plus "
                                     "command_delay_s (real time; off in lockstep, where the sim applies each "
                                     "command at its frame's time)")
    command_delay_s: float = param(0.002, "time from the inputs being complete to the command reaching the hull, "
                                   "beyond the frame's age: the controller's own work and the transport", "s")
    partial_after_s: float = param(0.0, "over a lossy radio: answer a frame whose reference came without its pose "
                                   "report at once, on the pose the reference carries (the planner's copy of the "
                                   "report), and one whose reference has not come this long (steady clock) after "
                                   "the report on the last reference carried forward (`carried_forward`), for at "
                                   "most input_timeout_s (real time; 0 = wait for both, as lockstep must)", "s")
    silent_after_s: float = param(0.0, "over a lossy radio: answer a frame of which neither input has come this "
                                  "long (steady clock) after /clock reached it, on the pose dead-reckoned under "
                                  "the commands sent and the last reference carried forward (real time; 0 = "
                                  "never, as lockstep must)", "s")

    def __post_init__(self) -> None:
        for key in ("command_delay_s", "partial_after_s", "silent_after_s"):
            value = getattr(self, key)
            require(math.isfinite(value) and value >= 0.0, key, f"must be finite and >= 0, got {value!r}")


class UsvController:
    """State: the control law's, the predictor's and the stamp of the previous frame (the step length dt)."""

    def __init__(self, fsmc: FsmcConfig, law: ControlLawConfig, limits: UsvLimits, point: ControlPointConfig,
                 loss: LossConfig, wave: WaveFilterConfig, safety: SafetyConfig = SafetyConfig(),
                 hull: HullConfig = HullConfig()) -> None:
        self.limits, self.safety = limits, safety
        self.safety_distance_m = safety.distance_m(hull)
        self.law = make_controller(fsmc, law, limits, point.lookahead_m)
        self.predictor = PosePredictor(loss, wave)
        self._prev_stamp: int | None = None

    def dead_reckoned(self, stamp_ns: int) -> np.ndarray | None:
        """The pose [x, y, yaw] of the previous frame moved on to `stamp_ns` (ns) under the commands as they
        reached the hull (hawkeye_control.prediction.PosePredictor.ahead): for a frame of which no estimate came.
        None before the first frame, and while the USV is lost."""
        last = self.predictor.last_pose
        if last is None or self._prev_stamp is None:
            return None
        return self.predictor.ahead(last, (stamp_ns - self._prev_stamp) * 1e-9, self._prev_stamp * 1e-9)

    def step(self, stamp_ns: int, estimate: np.ndarray | None, ref: Reference, delay_s: float = 0.0) -> Command:
        """The command for the frame of `stamp_ns` (ns): the USV's pose estimate [x, y, yaw] (None: not seen) and
        its reference. dt is the time since the previous frame (0 at the first). `delay_s`: how long after the
        frame's time the command reaches the hull (real time); the law then acts on the pose the commands on their
        way lead to by then (hawkeye_control.prediction.PosePredictor.ahead) and on the reference moved on along
        its velocity."""
        dt = 0.0 if self._prev_stamp is None else (stamp_ns - self._prev_stamp) * 1e-9
        self._prev_stamp = stamp_ns
        pose = self.predictor.pose(estimate, dt)
        if pose is None:
            return Command(0.0, 0.0, None, Sighting.LOST)
        t_s = stamp_ns * 1e-9
        step_s = dt if dt > 0.0 else FIRST_FRAME_PERIOD_S
        if ref.intercept is not None and np.hypot(*(ref.intercept - self.law.control_point(pose))) <= (
                self.limits.v_max_mps * (delay_s + step_s)):
            # Met before the next command: heading for the meeting point would overshoot it and turn the USV
            # about (a point a few cm off the heading asks for the full turn rate); it keeps with its reference.
            ref = replace(ref, intercept=None)
        if delay_s > 0.0:
            pose = self.predictor.ahead(pose, delay_s, t_s)
            ref = replace(ref, point=ref.point + delay_s * ref.velocity)
        out = self.law.step(dt, pose, ref.point, ref.velocity, ref.intercept)
        v, w = out.v, out.w
        if ref.own is not None and (len(ref.neighbours) or len(ref.obstacles)):
            clear = orca(self.law.velocity_of(pose, v, w), ref.own, ref.neighbours, ref.shares, ref.obstacles,
                         self.safety, self.safety_distance_m, self.law.lookahead_m, step_s, self.limits.v_max_mps)
            if clear is not None:
                v, w, _ = self.law.command(clear, pose, None)
        v = self.predictor.compensated_speed(v, self.limits.v_min_mps, self.limits.v_max_mps,
                                             saturated=out.saturated)
        seen = ref.own[:3] if ref.own is not None else pose
        v = brake(v, w, seen, ref.neighbours, ref.obstacles, self.safety, self.safety_distance_m, self.limits, step_s)
        self.predictor.commanded(v, w, t_s + delay_s)
        return Command(v, w, out, Sighting.SEEN if estimate is not None else Sighting.PREDICTED)


def carried_forward(ref: Reference, stamp_ns: int, acceleration: np.ndarray | None = None) -> Reference:
    """`ref` at `stamp_ns` (ns, not before its own stamp), for a frame whose own reference was lost on its way: its
    point and slot moved on along their velocities and under `acceleration` (2,) (m/s^2, the formation's: the
    leader's, as the slot velocities of two references give it; none: straight on), which turns their velocities
    too, and the hulls it saw moved on along theirs. The meeting point stays where it is."""
    dt = (stamp_ns - ref.stamp_ns) * 1e-9
    a = np.zeros(2) if acceleration is None else np.asarray(acceleration, dtype=float)

    def moved(states: np.ndarray) -> np.ndarray:
        out = np.array(states, dtype=float)
        out[..., :3] += dt * out[..., 3:6]
        return out

    return replace(ref, stamp_ns=stamp_ns, point=ref.point + dt * ref.velocity + 0.5 * dt * dt * a,
                   velocity=ref.velocity + dt * a, slot=ref.slot + dt * ref.slot_velocity + 0.5 * dt * dt * a,
                   slot_velocity=ref.slot_velocity + dt * a, own=None if ref.own is None else moved(ref.own),
                   neighbours=moved(ref.neighbours))
