"""A Stage (hawkeye_common.stage) as a ROS node: one subscription per port, the node's clocks and one steady timer
given to its hawkeye_common.stage_runner.StageRunner, which joins, judges and steps; the answers published.

Every input is judged where it arrives (the runner's docstring says what is refused): refusals are counted per topic
and reason on /diagnostics (hawkeye_common.diagnostics.REFUSED_SUFFIX) and logged, throttled. On sim time a step is
taken only once /clock has reached its stamp, so that no message, whatever its stamp, can complete a step the sim
has not published; before the first /clock no stamp is too far ahead, so that a node restarted in the middle of a
run takes the step the sim re-sends to it."""

from __future__ import annotations

import copy
import time
from collections.abc import Hashable, Mapping
from typing import Any

from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration

from hawkeye_common import topics
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage import Answer, Port, StageFactory, build_stage
from hawkeye_common.stage_runner import StageRunner

_MIN_WAIT_NS = 100_000  # the timer's shortest wait: a deadline already past is polled at once


class StageNode(HawkeyeNode):
    """Runs the stage `factory` builds from this node's parameters."""

    def __init__(self, factory: StageFactory, **kwargs: Any) -> None:
        super().__init__(factory.name, **kwargs)
        self.stage, inputs = build_stage(factory, NodeParams(self), self.log)
        stage = self.stage
        sim_time = self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self.out = [self._publisher(p) for p in stage.outputs]
        self.extra_pubs = [self._publisher(p) for p in stage.extras]
        ports = {**stage.inputs, **stage.latched}
        self.runner = StageRunner(stage, lambda index, msg: self.out[index].publish(msg), self.refuse,
                                  {key: self.resolve_topic_name(p.topic) for key, p in ports.items()}, self.log,
                                  lead_ns=round(inputs.max_stamp_lead_s * 1e9), sim_time=sim_time,
                                  extras=self._publish_extras, trace=self.trace)
        runner = self.runner
        if stage.latest_only:
            latest = self.latest_only(lambda stamp, msgs, kind: self._step_now(stamp, msgs, kind))
            runner.on_complete = latest
        for key, port in stage.inputs.items():
            self._subscribe(port, lambda msg, key=key: self._take(key, msg), raw=port.raw)
        for key, port in stage.latched.items():
            self._subscribe(port, lambda msg, key=key: runner.take_latched(key, msg, self._clock_ns()))
        # One steady timer, set to the runner's next deadline after every event (its policy's waits).
        self._timer = self.create_timer(1.0, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._timer.cancel()
        if sim_time:  # a step whose inputs came before its /clock is taken when the clock gets there
            self._jump = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None, on_clock_change=False),
                post_callback=lambda _jump: self._on_clock())
        else:
            runner.started(self.get_clock().now().nanoseconds)
        if stage.policy is not None and stage.policy.watch_period_s > 0.0:
            # On the node's clock: in lockstep, time waits for the inputs.
            self.create_timer(stage.policy.watch_period_s, lambda: runner.watch(self.get_clock().now().nanoseconds))

    def _take(self, key: Hashable, msg: Any) -> None:
        self.runner.take(key, msg, self._clock_ns(), time.monotonic_ns())
        self._arm()

    def _on_clock(self) -> None:
        self.runner.clock(self.get_clock().now().nanoseconds, time.monotonic_ns())
        self._arm()

    def _poll(self) -> None:
        self._timer.cancel()
        self.runner.poll(time.monotonic_ns())
        self._arm()

    def _arm(self) -> None:
        """The timer to the runner's next deadline, or off."""
        deadline = self.runner.deadline()
        if deadline is None:
            if not self._timer.is_canceled():
                self._timer.cancel()
            return
        self._timer.timer_period_ns = max(deadline - time.monotonic_ns(), _MIN_WAIT_NS)
        self._timer.reset()

    def _step_now(self, stamp_ns: int, msgs: Mapping[Hashable, Any], kind: str) -> None:
        """A step deferred by latest_only, on the steady clock of when it runs."""
        self.runner.step(stamp_ns, msgs, kind, time.monotonic_ns())

    def _publish_extras(self, answer: Answer) -> None:
        if any(pub.get_subscription_count() > 0 for pub in self.extra_pubs):
            for pub, msg in zip(self.extra_pubs, answer.extras()):
                pub.publish(msg)

    # A port's QoS is copied: rclpy writes a topic's qos_overrides parameters into the profile it is given.
    def _publisher(self, port: Port) -> Any:
        return self.create_counted_publisher(port.msg_type, port.topic, copy.copy(port.qos),
                                             qos_overriding_options=topics.OVERRIDABLE)

    def _subscribe(self, port: Port, callback: Any, raw: bool = False) -> Any:
        return self.create_subscription(port.msg_type, port.topic, callback, copy.copy(port.qos), raw=raw,
                                        qos_overriding_options=topics.OVERRIDABLE)

    def _clock_ns(self) -> int | None:
        """The node's clock, None on sim time before its first /clock (a node started in the middle of a run)."""
        now_ns = self.get_clock().now().nanoseconds
        return None if now_ns == 0 and self._sim_time else now_ns

    def trace_notes(self) -> dict[str, Any]:
        return {**super().trace_notes(), "answers": self.runner.counts.as_dict()}


def run_stage(factory: StageFactory, argv: list[str] | None = None) -> int:
    """`main()` of a stage's node (hawkeye_common.node_main.run)."""
    return run(lambda: StageNode(factory), factory.name, argv)
