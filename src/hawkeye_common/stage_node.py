"""A Stage (hawkeye_common.stage) as a ROS node: one subscription per port, inputs joined by stamp, answers published
and cached for re-sent steps."""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable, Mapping
from typing import Any

from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg

from hawkeye_common import cdr
from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage import Stage, StageFactory

_CLOCK_HISTORY = 64  # stamps whose /clock arrival is kept (3 s at 20 Hz)


class StageNode(HawkeyeNode):
    """Runs the stage `factory` builds from this node's parameters."""

    def __init__(self, factory: StageFactory, **kwargs: Any) -> None:
        super().__init__(factory.name, **kwargs)
        params: Params = NodeParams(self)
        self.stage: Stage = factory(params, self.get_logger())
        stage = self.stage
        self.out = OutputCache([self.create_counted_publisher(p.msg_type, p.topic, p.qos) for p in stage.outputs])
        self.extra_pubs = [self.create_counted_publisher(p.msg_type, p.topic, p.qos) for p in stage.extras]
        self._latched: dict[Hashable, Any] = {key: None for key in stage.latched}
        self._answer_stamp = self.latest_only(self._answer) if stage.latest_only else self._answer
        self.join = StampJoin(stage.inputs, self._on_complete, self.out.publish)
        for key, port in stage.inputs.items():
            self.create_subscription(port.msg_type, port.topic, self._on_input(key, port.raw), port.qos, raw=port.raw)
        for key, port in stage.latched.items():
            self.create_subscription(port.msg_type, port.topic, lambda m, key=key: self._on_latched(key, m),
                                     port.qos)
        self._clock_reached: dict[int, int] = {}  # stamp ns -> steady ns when the clock reached it
        if stage.wants_frame_age:
            self.create_subscription(ClockMsg, topics.CLOCK, self._on_clock, QoSProfile(depth=10))
            stage.frame_age_s = self._frame_age_s

    def _on_input(self, key: Hashable, raw: bool) -> Callable[[Any], None]:
        """The subscription callback of input `key`: into the join by its header's stamp."""
        if not raw:
            return lambda msg: self.join.add(key, cv.to_ns(msg.header.stamp), msg)

        def on_data(data: bytes) -> None:
            try:
                stamp_ns = cdr.header_stamp_ns(data)
            except cdr.CdrError as exc:
                self.get_logger().warning(f"input {key} dropped: {exc}", throttle_duration_sec=1.0)
                return
            self.join.add(key, stamp_ns, data)
        return on_data

    def _on_clock(self, msg: ClockMsg) -> None:
        self._clock_reached[cv.to_ns(msg.clock)] = time.monotonic_ns()
        while len(self._clock_reached) > _CLOCK_HISTORY:
            del self._clock_reached[next(iter(self._clock_reached))]

    def _frame_age_s(self, stamp_ns: int) -> float:
        """Steady-clock time since /clock reached stamp_ns (0 if it has not been seen: a stamp from the future, or
        a node on the system clock)."""
        reached = self._clock_reached.get(stamp_ns)
        return 0.0 if reached is None else max(time.monotonic_ns() - reached, 0) * 1e-9

    def _on_latched(self, key: Hashable, msg: Any) -> None:
        first = self._latched[key] is None
        self._latched[key] = msg
        if first and all(v is not None for v in self._latched.values()):
            self.join.retry()  # a stamp completed before this first message is still pending

    def _on_complete(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> bool:
        waiting = [self.stage.latched[k].topic for k, v in self._latched.items() if v is None]
        if waiting:
            self.get_logger().info(f"waiting for {', '.join(waiting)}", throttle_duration_sec=2.0)
            return False  # keep the inputs: the first latched message retries them
        self.trace.mark(stamp_ns, "ready")
        self._answer_stamp(stamp_ns, msgs)
        return True

    def _answer(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> None:
        self.trace.mark(stamp_ns, "start")
        answer = self.stage.step(stamp_ns, {**msgs, **self._latched})
        if answer is None:
            return
        self.out.set(list(answer.messages))
        self.trace.mark(stamp_ns, "answered")
        if any(pub.get_subscription_count() > 0 for pub in self.extra_pubs):
            for pub, msg in zip(self.extra_pubs, answer.extras()):
                pub.publish(msg)
        self.trace.end(stamp_ns)


def run_stage(factory: StageFactory, argv: list[str] | None = None) -> int:
    """`main()` of a stage's node (hawkeye_common.node_main.run)."""
    return run(lambda: StageNode(factory), factory.name, argv)
