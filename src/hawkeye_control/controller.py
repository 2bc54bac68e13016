"""One USV's controller, whole (pure; no clock, no ROS): from its pose estimate and reference of each frame to the
speed and turn-rate command.

The pose it acts on comes from the PosePredictor (the estimate, wave-filtered when the wave filter is on; while the
USV is unseen, its dead-reckoned pose for at most `predict_horizon_s`; then none, and the USV is stopped with its
controller state held). The control law (the fuzzy adaptive terminal SMC or a baseline) turns pose and reference into
(v, w); when that velocity of the control point would bring it too near another USV within the safety horizon, the
nearest velocity that does not replaces it (hawkeye_control.safety.orca); the wave filter's surge compensation then
comes off v; last, v is bounded so that no pair of hulls comes closer than the safety distance
(hawkeye_control.safety.brake). Both safety parts act on the hull states the camera saw (the planner's view, which
the neighbours' controllers share), moved on to when the command reaches the hull: this USV's under the commands it
sent, the others' along the velocities they were seen with, each pair kept further apart by how much their
velocities may have changed since the picture was taken (`safety.age_margin_mps` times its age). While this USV is
unseen, the barrier acts on its predicted pose.

`ControlLoop` runs the controller over frames whose inputs may come late, in part or not at all (real time over a
radio): what was lost is taken from what came (a pose report is in the reference; the last reference is carried
forward; a pose is dead-reckoned), a frame stepped in part is stepped again when the rest comes late, and a frame of
which nothing came is answered blind, on a copy of the controller, so that no step is taken on it.
"""

from __future__ import annotations

import copy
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


# In real time a reference follows its pose report by the planner's few milliseconds, more on a loaded machine (10 ms
# answered some lossless frames on a reference carried forward, docs/experiments/faults.md): hence 20 ms before a
# reference is taken as lost. A blind command waits a little more than the 50 ms between frames, so that a pipeline
# slower than a frame, whose answers all come late but regularly, is not interrupted by blind commands.
@dataclass(frozen=True)
class LatencyConfig:
    """How the controller deals with time in real time (each default of real-time pacing given with it)."""

    compensate_latency: bool = param(False, "act on the pose and reference predicted to when the command reaches "
                                     "the hull: the frame's age once its inputs are complete plus "
                                     "command_delay_s (off in lockstep, where the sim applies each command at its "
                                     "frame's time)", realtime=True)
    command_delay_s: float = param(0.002, "time from the inputs being complete to the command reaching the hull, "
                                   "beyond the frame's age: the controller's own work and the transport", "s")
    partial_after_s: float = param(0.0, "over a lossy radio: answer a frame whose reference came without its pose "
                                   "report at once, on the pose the reference carries (the planner's copy of the "
                                   "report), and one whose reference has not come this long (steady clock) after "
                                   "the report on the last reference carried forward (`carried_forward`), for at "
                                   "most input_timeout_s; a reference that comes later after all has the frame "
                                   "answered again with it (0 = wait for both, as lockstep must)", "s",
                                   realtime=0.02)
    blind_after_s: float = param(0.0, "once no command has been sent for this long (steady clock) and the clock has "
                                 "reached a frame of which nothing has come, command on the pose dead-reckoned "
                                 "under the commands sent and the last reference carried forward, without taking "
                                 "a step (0 = never, as lockstep must)", "s", realtime=0.06)

    def __post_init__(self) -> None:
        for key in ("command_delay_s", "partial_after_s", "blind_after_s"):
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

    def step(self, stamp_ns: int, estimate: np.ndarray | None, ref: Reference, delay_s: float = 0.0,
             carried_s: float = 0.0, motion: FormationMotion | None = None) -> Command:
        """The command for the frame of `stamp_ns` (ns): the USV's pose estimate [x, y, yaw] (None: not seen) and
        its reference. dt is the time since the previous frame (0 at the first). `delay_s`: how long after the
        frame's time the command reaches the hull (real time); the law then acts on the pose the commands on their
        way lead to by then (hawkeye_control.prediction.PosePredictor.ahead) and on the reference moved on along
        its velocity and the formation's `motion` (none: straight on), and the safety layers on the hulls moved on
        as far. `carried_s`: how much older than the frame the reference's picture of the hulls is (a reference
        carried forward)."""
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
        seen = ref.own[:3] if ref.own is not None else pose  # the hull as the camera saw it, waves and all
        neighbours = ref.neighbours
        if delay_s > 0.0:
            pose = self.predictor.ahead(pose, delay_s, t_s)
            seen = self.predictor.ahead(seen, delay_s, t_s)
            ref = replace(ref, point=ref.point + delay_s * ref.velocity + (
                0.0 if motion is None else motion.displacement(delay_s)))
            neighbours = _moved(neighbours, delay_s)
        # The others may have changed their velocities since the picture; the pair is kept apart by that much more.
        distance_m = self.safety_distance_m + self.safety.age_margin_mps * (delay_s + carried_s)
        out = self.law.step(dt, pose, ref.point, ref.velocity, ref.intercept)
        v, w = out.v, out.w
        if ref.own is not None and (len(neighbours) or len(ref.obstacles)):
            own = np.concatenate([seen, ref.own[3:]])
            clear = orca(self.law.velocity_of(pose, v, w), own, neighbours, ref.shares, ref.obstacles,
                         self.safety, distance_m, self.law.lookahead_m, step_s, self.limits.v_max_mps)
            if clear is not None:
                v, w, _ = self.law.command(clear, pose, None)
        v = self.predictor.compensated_speed(v, self.limits.v_min_mps, self.limits.v_max_mps,
                                             saturated=out.saturated)
        v = brake(v, w, seen, neighbours, ref.obstacles, self.safety, distance_m, self.limits, step_s)
        self.predictor.commanded(v, w, t_s + delay_s)
        return Command(v, w, out, Sighting.SEEN if estimate is not None else Sighting.PREDICTED)


def _moved(states: np.ndarray, dt: float) -> np.ndarray:
    """Hull states [x, y, yaw, vx, vy, yaw rate] (..., 6) dt (s) on along their velocities."""
    out = np.array(states, dtype=float)
    out[..., :3] += dt * out[..., 3:6]
    return out


@dataclass(frozen=True)
class FormationMotion:
    """How the formation's velocity changes (the leader's, which every slot shares): acceleration (2,) m/s^2 and jerk
    (2,) m/s^3 at the time of a reference, from the slot velocities of the last three references."""

    acceleration: np.ndarray
    jerk: np.ndarray

    @classmethod
    def still(cls) -> FormationMotion:
        return cls(np.zeros(2), np.zeros(2))

    @classmethod
    def at(cls, reference: Reference, previous: Reference, before: Reference | None) -> FormationMotion:
        """The motion at `reference`, which came after `previous` (and that after `before`, if known)."""
        dt = (reference.stamp_ns - previous.stamp_ns) * 1e-9
        acceleration = (reference.slot_velocity - previous.slot_velocity) / dt  # at the middle of dt
        jerk = np.zeros(2)
        if before is not None and previous.stamp_ns > before.stamp_ns:
            dt0 = (previous.stamp_ns - before.stamp_ns) * 1e-9
            jerk = (acceleration - (previous.slot_velocity - before.slot_velocity) / dt0) / (0.5 * (dt + dt0))
        return cls(acceleration + 0.5 * dt * jerk, jerk)

    def velocity_change(self, dt: float) -> np.ndarray:
        """How much the velocity changes over dt (s)."""
        return dt * self.acceleration + (0.5 * dt * dt) * self.jerk

    def displacement(self, dt: float) -> np.ndarray:
        """The displacement over dt (s) beyond the velocity's at its start."""
        return (0.5 * dt * dt) * self.acceleration + (dt * dt * dt / 6.0) * self.jerk


def carried_forward(ref: Reference, stamp_ns: int, motion: FormationMotion | None = None) -> Reference:
    """`ref` at `stamp_ns` (ns, not before its own stamp), for a frame whose own reference was lost on its way: its
    point and slot moved on along their velocities and under the formation's `motion` (its acceleration and jerk, as
    the slot velocities of the references before give them; none: straight on), which turns their velocities too,
    and the hulls it saw moved on along theirs. The meeting point moves with the slot: in formation it is a little
    ahead of the reference, and held still it would fall behind the hull, which would turn back for it; far from the
    slot it is far ahead, and a frame's motion of the slot hardly turns the way there."""
    dt = (stamp_ns - ref.stamp_ns) * 1e-9
    motion = motion or FormationMotion.still()
    turned, bent = motion.velocity_change(dt), motion.displacement(dt)
    slot_moved = dt * ref.slot_velocity + bent
    return replace(ref, stamp_ns=stamp_ns, point=ref.point + dt * ref.velocity + bent, velocity=ref.velocity + turned,
                   slot=ref.slot + slot_moved, slot_velocity=ref.slot_velocity + turned,
                   intercept=None if ref.intercept is None else ref.intercept + slot_moved,
                   own=None if ref.own is None else _moved(ref.own, dt), neighbours=_moved(ref.neighbours, dt))


class Lost(Enum):
    """An input of a frame that did not come (lost on the radio, or not yet)."""

    LOST = "lost"


LOST = Lost.LOST


class ControlLoop:
    """One USV's controller over frames whose pose report or reference may be lost, or come late (module
    docstring). State: the controller, the last two references that came and the formation's motion from them and
    the one before, the last frame stepped and, with `corrections`, the state before that step, to take it back when
    the rest of that frame comes late."""

    def __init__(self, core: UsvController, input_timeout_s: float, corrections: bool = False) -> None:
        self.core = core
        self.input_timeout_s = input_timeout_s
        self.corrections = corrections
        self._reference: Reference | None = None
        self._previous: Reference | None = None  # the one before it
        self._motion = FormationMotion.still()
        self._stamp: int | None = None
        self._before: tuple | None = None

    def step(self, stamp_ns: int, delay_s: float, reference: Reference | Lost = LOST,
             pose: np.ndarray | None | Lost = LOST) -> Command | None:
        """The command for the frame of `stamp_ns` (ns) on what came of it: its `reference` and its `pose` report
        (None: the camera did not see the USV), either LOST, not both. A reference lost is carried forward from the
        last one, for at most input_timeout_s (None beyond: nothing to go on); a report lost is the one the
        reference carries. The same frame stepped again is a correction: with `corrections`, the step before is
        taken back first (without, it is stepped on, as a frame 0 s after the last)."""
        if reference is LOST and pose is LOST:
            raise ValueError("a frame of which nothing came is answered blind, not stepped")
        if self._stamp is not None and stamp_ns == self._stamp and self._before is not None:
            sent = self.core
            self.core, self._reference, self._previous, self._motion = copy.deepcopy(self._before)
            self.core.predictor.take_commands(sent.predictor)  # what was sent is on its way regardless
        last = self._reference
        if reference is LOST:
            ref = self._carried(stamp_ns)
            if ref is None:
                return None
            carried_s = (stamp_ns - last.stamp_ns) * 1e-9
        else:
            ref, carried_s = reference, 0.0
        if self.corrections:
            self._before = copy.deepcopy((self.core, self._reference, self._previous, self._motion))
        if reference is not LOST:
            if last is not None and reference.stamp_ns > last.stamp_ns:
                self._motion = FormationMotion.at(reference, last, self._previous)
                self._previous = last
            self._reference = reference
        estimate = (None if ref.own is None else ref.own[:3]) if pose is LOST else pose
        self._stamp = stamp_ns
        return self.core.step(stamp_ns, estimate, ref, delay_s, carried_s, self._motion)

    def blind(self, stamp_ns: int, delay_s: float) -> Command | None:
        """The command for the frame of `stamp_ns` (ns), later than the last stepped, of which nothing came: the
        pose dead-reckoned under the commands sent and the last reference carried forward, worked out on a copy of
        the controller (no step is taken: the frame's inputs, if they come, are stepped as usual); the controller
        keeps only the command, which is on its way. None with nothing to go on."""
        if self._stamp is None or stamp_ns <= self._stamp:
            return None
        ref = self._carried(stamp_ns)
        if ref is None or self._reference is None:
            return None
        probe = copy.deepcopy(self.core)
        cmd = probe.step(stamp_ns, probe.dead_reckoned(stamp_ns), ref, delay_s,
                         (stamp_ns - self._reference.stamp_ns) * 1e-9, self._motion)
        self.core.predictor.take_commands(probe.predictor)
        return cmd

    def _carried(self, stamp_ns: int) -> Reference | None:
        """The last reference carried forward to `stamp_ns`, None if there is none within input_timeout_s."""
        last = self._reference
        if last is None or (stamp_ns - last.stamp_ns) * 1e-9 > (self.input_timeout_s or math.inf) + 1e-9:
            return None
        return carried_forward(last, stamp_ns, self._motion)
