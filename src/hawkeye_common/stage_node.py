"""A Stage (hawkeye_common.stage) as a ROS node: one subscription per port, inputs joined by stamp, answers published
and cached for re-sent steps.

Every input is judged where it arrives. A message that its port cannot read, or whose stamp is older than the step last
taken (for a latched input: than the message kept) or more than `max_stamp_lead_s` ahead of the node's clock, is
refused: counted per topic and reason on /diagnostics (hawkeye_common.diagnostics.REFUSED_SUFFIX), logged (throttled),
and it takes no part in any step. On sim time a step is taken only once /clock has reached its stamp, so that no
message, whatever its stamp, can complete a step the sim has not published; before the first /clock no stamp is too
far ahead, so that a node restarted in the middle of a run takes the step the sim re-sends to it."""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass
from typing import Any

from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg

from hawkeye_common import cdr
from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params, param, require_nonnegative
from hawkeye_common.lockstep import AHEAD_OF_CLOCK, OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage import Logger, Port, Stage, StageFactory

_CLOCK_HISTORY = 64  # stamps whose /clock arrival is kept (3 s at 20 Hz)
# Reasons for refusing a message besides the join's (hawkeye_common.lockstep): its port cannot read it, or reads a
# value beyond the bounds of hawkeye_common.conversions; a latched input's stamp is older than the one its node keeps.
MALFORMED = "malformed"
IMPLAUSIBLE = "implausible value"
OLDER_THAN_KEPT = "stamp older than the message kept"
STEP_REFUSED = "(step)"  # the topic under which a node counts the stamps its stage refused as a whole


@dataclass(frozen=True)
class InputConfig:
    """How far ahead of its clock a stage node takes what it is sent."""

    max_stamp_lead_s: float = param(0.5, "an input stamped further ahead of the node's clock is refused: on sim "
                                    "time, what a step's messages may run ahead of its /clock; on the system clock, "
                                    "how far the clocks of the hosts may disagree", "s")

    def __post_init__(self) -> None:
        require_nonnegative(self, "max_stamp_lead_s")


def build_stage(factory: StageFactory, params: Params, log: Logger) -> tuple[Stage, InputConfig]:
    """The stage and the input settings a stage node takes from `params`: every parameter it declares but the
    `qos_overrides` of its ports."""
    return factory(params, log), params.config(InputConfig)


class StageNode(HawkeyeNode):
    """Runs the stage `factory` builds from this node's parameters."""

    def __init__(self, factory: StageFactory, **kwargs: Any) -> None:
        super().__init__(factory.name, **kwargs)
        self.stage, inputs = build_stage(factory, NodeParams(self), self.log)
        stage = self.stage
        sim_time = self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.out = OutputCache([self._publisher(p) for p in stage.outputs])
        self.extra_pubs = [self._publisher(p) for p in stage.extras]
        self._latched: dict[Hashable, Any] = {key: None for key in stage.latched}
        self._answer_stamp = self.latest_only(self._answer) if stage.latest_only else self._answer
        self._lead_ns = round(inputs.max_stamp_lead_s * 1e9)
        self.join = StampJoin(stage.inputs, self._on_complete, self.out.publish, lead_ns=self._lead_ns,
                              hold=sim_time)
        for key, port in stage.inputs.items():  # refusals name the topic as resolved
            self._subscribe(port, self._on_input(key, port, self.resolve_topic_name(port.topic)), raw=port.raw)
        for key, port in stage.latched.items():
            self._subscribe(port, self._on_latched(key, port, self.resolve_topic_name(port.topic)))
        self._silent_stamp: int | None = None  # the stamp the clock reached last, while the silent timer runs
        if sim_time and stage.silent_after_s > 0.0:
            self._silent_timer = self._steady_timer(stage.silent_after_s, self._answer_silent)
        if sim_time:  # a step whose inputs came before its /clock is taken when the clock gets there
            self._jump = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None, on_clock_change=False),
                post_callback=lambda _jump: self._on_clock_jump())
        self._answered_ns: int | None = None  # stamp of the last step the stage answered
        # Before the first step, inputs are missed since the node began; on sim time since its first /clock, which
        # for a node restarted in the middle of a run is where it joins.
        self._since_ns: int | None = None if sim_time else self.get_clock().now().nanoseconds
        if stage.input_timeout_s > 0.0:  # on the node's clock: in lockstep, time waits for the inputs
            self._timed_out = False
            self.create_timer(stage.input_timeout_s / 4, self._check_inputs)
        self._first_input: dict[int, int] = {}  # pending stamp ns -> steady ns when its first input came
        if stage.partial_after_s > 0.0:  # runs only while a stamp waits for its other inputs
            self._partial_timer = self._steady_timer(stage.partial_after_s, self._complete_partial)
        self._clock_reached: dict[int, int] = {}  # stamp ns -> steady ns when the clock reached it
        if stage.wants_frame_age:
            self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, QoSProfile(depth=10))
            stage.frame_age_s = self._frame_age_s

    def _on_input(self, key: Hashable, port: Port, topic: str) -> Callable[[Any], None]:
        """The subscription callback of input `key`: read, then into the join by its header's stamp."""
        def on_data(msg: Any) -> None:
            try:
                stamp_ns = cdr.header_stamp_ns(msg) if port.raw else cv.to_ns(msg.header.stamp)
            except ValueError as exc:
                self.refuse(topic, MALFORMED, str(exc))
                return
            taken, value = self._read(port, msg, topic)
            if not taken:
                return
            refused = self.join.add(key, stamp_ns, value, self._now_ns())
            if refused is not None:
                self.refuse(topic, refused, f"stamped {stamp_ns * 1e-9:.3f} s")
            elif self.stage.partial_after_s > 0.0 and stamp_ns in self.join.incomplete():
                if key in self.stage.sufficient:
                    self.join.complete_partial(stamp_ns)
                elif stamp_ns not in self._first_input:
                    self._first_input[stamp_ns] = time.monotonic_ns()
                    if self._partial_timer.is_canceled():
                        self._partial_timer.reset()
        return on_data

    # A port's QoS is copied: rclpy writes a topic's qos_overrides parameters into the profile it is given.
    def _publisher(self, port: Port) -> Any:
        return self.create_counted_publisher(port.msg_type, port.topic, copy.copy(port.qos),
                                             qos_overriding_options=topics.OVERRIDABLE)

    def _subscribe(self, port: Port, callback: Callable[[Any], None], raw: bool = False) -> Any:
        return self.create_subscription(port.msg_type, port.topic, callback, copy.copy(port.qos), raw=raw,
                                        qos_overriding_options=topics.OVERRIDABLE)

    def _steady_timer(self, period_s: float, callback: Callable[[], None]) -> Any:
        """A timer on the steady clock, cancelled: it runs only while it has something to wait for."""
        timer = self.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))
        timer.cancel()
        return timer

    def _complete_partial(self) -> None:
        """Step the newest stamp whose first input came more than partial_after_s ago with the inputs it has."""
        pending = set(self.join.incomplete())
        cutoff = time.monotonic_ns() - round(self.stage.partial_after_s * 1e9)
        waited = [s for s, t in self._first_input.items() if s in pending and t <= cutoff]
        if waited:
            self.join.complete_partial(max(waited))
        last = self.join.last_completed
        self._first_input = {s: t for s, t in self._first_input.items()
                             if s in pending and (last is None or s > last)}
        if not self._first_input:
            self._partial_timer.cancel()

    def _on_clock_jump(self) -> None:
        now_ns = self.get_clock().now().nanoseconds
        if self._since_ns is None:
            self._since_ns = now_ns
        self.join.advance(now_ns)
        if self.stage.silent_after_s > 0.0:
            self._silent_stamp = now_ns
            self._silent_timer.reset()

    def _answer_silent(self) -> None:
        """Step the frame the clock reached silent_after_s ago with no inputs, if none of them has come."""
        self._silent_timer.cancel()
        stamp, last = self._silent_stamp, self.join.last_completed
        if stamp is None or last is None or stamp <= last or stamp in self.join.incomplete():
            return  # nothing answered yet to go on from, this one answered, or partial_after_s decides on it
        self.join.complete_partial(stamp)

    def _read(self, port: Port, msg: Any, topic: str) -> tuple[bool, Any]:
        """(True, what `port` reads of `msg`), or (False, None) with the message refused."""
        try:
            return True, port.take(msg)
        except cv.ImplausibleError as exc:
            self.refuse(topic, IMPLAUSIBLE, str(exc))
        except ValueError as exc:
            self.refuse(topic, MALFORMED, str(exc))
        return False, None

    def _now_ns(self) -> int | None:
        """The node's clock, None on sim time before its first /clock (a node started in the middle of a run)."""
        now_ns = self.get_clock().now().nanoseconds
        return None if now_ns == 0 and self._sim_time else now_ns

    def _check_inputs(self) -> None:
        last = self._answered_ns  # not a step the stage refused, such as a partial one it could not answer
        since = self._since_ns if last is None else last
        if since is None:
            return  # on sim time before the first /clock: no time has gone by
        age_s = (self.get_clock().now().nanoseconds - since) * 1e-9
        if age_s <= self.stage.input_timeout_s:
            if self._timed_out:
                self._timed_out = False
                self.get_logger().info("inputs again")
            return
        if not self._timed_out:
            self._timed_out = True
            self.get_logger().warning(f"no inputs for {age_s:.2f} s (more than input_timeout_s = "
                                      f"{self.stage.input_timeout_s:g} s): publishing the stage's safe state")
        for index, msg in self.stage.timed_out():
            self.out.publishers[index].publish(msg)

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_reached[cv.to_ns(msg.clock)] = time.monotonic_ns()
        while len(self._clock_reached) > _CLOCK_HISTORY:
            del self._clock_reached[next(iter(self._clock_reached))]

    def _frame_age_s(self, stamp_ns: int) -> float:
        """Steady-clock time since /clock reached stamp_ns (0 if it has not been seen: a stamp from the future, or
        a node on the system clock)."""
        reached = self._clock_reached.get(stamp_ns)
        return 0.0 if reached is None else max(time.monotonic_ns() - reached, 0) * 1e-9

    def _on_latched(self, key: Hashable, port: Port, topic: str) -> Callable[[Any], None]:
        """The subscription callback of latched input `key`: read, then kept as the latest, if its stamp is not
        older than the one kept and not more than the lead ahead of the clock."""
        kept_ns: list[int] = []

        def on_msg(msg: Any) -> None:
            stamp_ns = cv.to_ns(msg.header.stamp)
            taken, value = self._read(port, msg, topic)
            if not taken:
                return
            now_ns = self._now_ns()
            if now_ns is not None and stamp_ns > now_ns + self._lead_ns:
                self.refuse(topic, AHEAD_OF_CLOCK, f"stamped {stamp_ns * 1e-9:.3f} s")
                return
            if kept_ns and stamp_ns < kept_ns[0]:
                self.refuse(topic, OLDER_THAN_KEPT, f"stamped {stamp_ns * 1e-9:.3f} s")
                return
            kept_ns[:] = [stamp_ns]
            first = self._latched[key] is None
            self._latched[key] = value
            if first and all(v is not None for v in self._latched.values()):
                self.join.retry()  # a stamp completed before this first message is still pending
        return on_msg

    def _on_complete(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> bool:
        waiting = [self.stage.latched[k].topic for k, v in self._latched.items() if v is None]
        if waiting:
            self.log.info(f"waiting for {', '.join(waiting)}", throttle_duration_sec=2.0)
            return False  # keep the inputs: the first latched message retries them
        self.trace.mark(stamp_ns, "ready")
        self._answer_stamp(stamp_ns, msgs)
        return True

    def _answer(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> None:
        self.trace.mark(stamp_ns, "start")
        answer = self.stage.step(stamp_ns, {**msgs, **self._latched})
        if answer is None:
            self.refuse(STEP_REFUSED, "inputs refused by the stage", f"stamped {stamp_ns * 1e-9:.3f} s")
            return
        self.out.set(list(answer.messages))
        self._answered_ns = stamp_ns
        self.trace.mark(stamp_ns, "answered")
        if any(pub.get_subscription_count() > 0 for pub in self.extra_pubs):
            for pub, msg in zip(self.extra_pubs, answer.extras()):
                pub.publish(msg)
        self.trace.end(stamp_ns)


def run_stage(factory: StageFactory, argv: list[str] | None = None) -> int:
    """`main()` of a stage's node (hawkeye_common.node_main.run)."""
    return run(lambda: StageNode(factory), factory.name, argv)
