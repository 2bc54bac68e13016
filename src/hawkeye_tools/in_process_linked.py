"""An in-process run in virtual real time over delayed and lossy links (hawkeye_tools.links).

The sim's run core (hawkeye_sim.run_core) runs in real time on the virtual clock: a step every step_s, each command
applied from when it arrives, a stale command counted for each USV whose answer has not arrived when the next step
is due. Each message reaches each stage that takes it when its link delivers it, if it does, and each stage runs
under the StageRunner its node runs under (hawkeye_common.stage_runner), its waits on the virtual clock. Work takes
no time there, so what comes late is what the links make late: the failure modes of real time, reproduced to the
bit. The evaluator's links lose nothing, as in the graph.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from rclpy.logging import get_logger

from hawkeye_common import topics
from hawkeye_common.conversions import MessageError
from hawkeye_common.stage import Port
from hawkeye_common.stage_runner import StageRunner
from hawkeye_common.throttled_log import ThrottledLogger
from hawkeye_eval.evaluate import StepTables, evaluate_run
from hawkeye_sim import world_messages
from hawkeye_sim.run_core import RunCore
from hawkeye_tools.in_process_stages import InProcessResult, StageInProcess, as_port
from hawkeye_tools.links import Link

if TYPE_CHECKING:
    from hawkeye_tools.in_process import InProcessGraph

# The order of events at one virtual time: the sim's step first (a command arriving at a step's start acts from that
# step on), then each stage's clock (its inputs of that stamp are due then), then deliveries and waits, in turn.
_TICK, _CLOCK, _EVENT = 0, 1, 2


class LinkedRun:
    """One run of an InProcessGraph in virtual real time over its links (the module docstring)."""

    def __init__(self, graph: InProcessGraph) -> None:
        if graph.links is None:
            raise ValueError("a run in virtual real time needs links")
        self.g = graph
        self.links = graph.links
        self.plant = graph.plant
        n = self.plant.n_usv
        self.now_ns = 0
        self._queue: list[tuple[int, int, int, Callable[[], None]]] = []
        self._seq = itertools.count()
        self.tables = StepTables(n)
        self.refused: dict[str, dict[str, int]] = {}
        self._links: dict[tuple[str, str], Link] = {}
        self._readers: dict[str, list[tuple[StageInProcess, Any, bool]]] = {}  # topic -> (node, key, latched)
        for node in graph.nodes:
            for key, topic in node.inputs.items():
                self._readers.setdefault(topic, []).append((node, key, False))
            for key, topic in node.latched.items():
                self._readers.setdefault(topic, []).append((node, key, True))
            node.runner = self._runner(node)
        self._pose = {f"/{topics.pose(i + 1)}": i for i in range(n)}
        self._ack = {f"/{topics.ack(i + 1)}": i for i in range(n)}
        self._cmd = {f"/{topics.cmd_vel(i + 1)}": i for i in range(n)}
        self._truth = {f"/{topics.ground_truth(i + 1)}": i for i in range(n)}
        self.core = RunCore(graph.world, self._publish_step)
        self.evaluator = ThrottledLogger(get_logger("evaluator"))

    def _runner(self, node: StageInProcess) -> StageRunner:
        def refuse(topic: str, reason: str, _detail: str) -> None:
            self._count_refused(node.fqn, topic, reason)

        def publish(index: int, msg: Any) -> None:
            topic, port = node.outputs[index]
            self._emit(node.fqn, topic, port, msg)

        def extras(answer: Any) -> None:
            if self.g.listening:
                for (topic, port), msg in zip(node.extras, answer.extras()):
                    self._emit(node.fqn, topic, port, msg)

        return StageRunner(node.stage, publish, refuse, {**node.inputs, **node.latched},
                           ThrottledLogger(get_logger(node.spec.name.replace("/", "."))), lead_ns=node.lead_ns,
                           sim_time=True, extras=extras)

    def _count_refused(self, node: str, topic: str, reason: str) -> None:
        counts = self.refused.setdefault(node, {})
        key = f"{topic}: {reason}"
        counts[key] = counts.get(key, 0) + 1

    # --- the queue --------------------------------------------------------------------------------------------
    def _at(self, t_ns: int, order: int, event: Callable[[], None]) -> None:
        heapq.heappush(self._queue, (t_ns, order, next(self._seq), event))

    def _link(self, topic: str, receiver: str) -> Link:
        pair = (topic, receiver)
        if pair not in self._links:
            self._links[pair] = self.links.link(topic, receiver)
        return self._links[pair]

    def _emit(self, node: str, topic: str, port: Port, msg: Any) -> None:
        """A message published now: recorded, taken by the evaluator, and sent on every link that reads it."""
        bus: dict[str, Any] = {}
        self.g.publish(node, topic, port, msg, bus)
        msg = bus[topic]  # as the tap left it
        self._evaluate(topic, msg)
        for reader, key, latched in self._readers.get(topic, ()):
            on_way = self._link(topic, reader.fqn).delivery_ns()
            if on_way is not None:
                self._at(self.now_ns + on_way, _EVENT,
                         lambda r=reader, k=key, m=msg, lat=latched: self._deliver(r, k, m, lat))
        if topic in self._cmd or topic in self._ack:
            on_way = self._link(topic, "/sim").delivery_ns()
            if on_way is not None:
                self._at(self.now_ns + on_way, _EVENT, lambda t=topic, m=msg: self._to_sim(t, m))

    def _deliver(self, node: StageInProcess, key: Any, msg: Any, latched: bool) -> None:
        runner = node.runner
        port = (node.stage.latched if latched else node.stage.inputs)[key]
        msg = as_port(msg, port)
        if latched:
            runner.take_latched(key, msg, self.plant.t_ns)
        else:
            runner.take(key, msg, self.plant.t_ns, self.now_ns)
        self._arm(node)

    def _arm(self, node: StageInProcess) -> None:
        deadline = node.runner.deadline()
        due = None if deadline is None else max(deadline, self.now_ns)
        if due is not None and due != node.polled_at:
            node.polled_at = due
            self._at(due, _EVENT, lambda: self._poll(node))

    def _poll(self, node: StageInProcess) -> None:
        if node.polled_at != self.now_ns:
            return  # a wait that a later one replaced
        node.polled_at = None
        node.runner.poll(self.now_ns)
        self._arm(node)

    # --- the sim ----------------------------------------------------------------------------------------------
    def _to_sim(self, topic: str, msg: Any) -> None:
        """A cmd_vel or an ack reaching the simulated autopilot, as the sim node's subscriptions take them."""
        if topic in self._ack:
            stamp_ns, answer = world_messages.ack(msg)
            refused = self.core.ack(self._ack[topic], stamp_ns, answer, self.now_ns)
        else:
            refused = self.core.command(self._cmd[topic], *world_messages.command(msg), self.now_ns)
        if refused is not None:
            self._count_refused("/sim", topic, refused)

    def _publish_step(self) -> None:
        """The run core sends the world's present step: /clock reaches every stage at once, as the nodes' clocks."""
        plant = self.plant
        for (topic, port), msg in zip(self.g.sim_ports, world_messages.observations(plant)):
            if topic == topics.CLOCK:
                self.g.publish("/sim", topic, port, msg, {})
                for node in self.g.nodes:
                    self._at(self.now_ns, _CLOCK, lambda node=node: self._clock(node))
            else:
                self._emit("/sim", topic, port, msg)
        self._at(plant.t_ns + plant.cfg.step_ns, _TICK, lambda: self.core.tick(self.now_ns))

    def _clock(self, node: StageInProcess) -> None:
        runner, clock_ns = node.runner, self.plant.t_ns
        runner.clock(clock_ns, self.now_ns)
        policy = node.stage.policy
        period_ns = 0 if policy is None else round(policy.watch_period_s * 1e9)
        if period_ns > 0 and clock_ns >= node.next_check_ns:  # as the node's timer on its clock
            node.next_check_ns = clock_ns + period_ns
            runner.watch(clock_ns)
        self._arm(node)

    def _evaluate(self, topic: str, msg: Any) -> None:
        """The evaluator's view of what was published (its links lose nothing)."""
        tables = self.tables
        if topic == f"/{topics.UAV_ODOM}":
            tables.take_uav(msg)
        elif topic in self._ack:
            tables.take_ack(self._ack[topic], msg)
        elif topic in self._pose:
            try:
                tables.take_pose(self._pose[topic], msg)
            except MessageError as exc:  # as the evaluator node
                self.evaluator.warning(f"{topic} dropped: {exc}", throttle_duration_sec=1.0)
        elif topic in self._truth:
            tables.take_ground_truth(self._truth[topic], msg)

    def run(self) -> InProcessResult:
        """The run to its end (the graph closes its bag)."""
        g, plant = self.g, self.plant
        start = time.monotonic()
        self.core.start(self.now_ns)
        while self._queue and not self.core.done:
            t_ns, _, _, event = heapq.heappop(self._queue)
            self.now_ns = t_ns
            event()
        values = self.core.run_values(time.monotonic() - start)
        metrics = evaluate_run(self.tables, plant.t_ns, {k: str(v) for k, v in values.items()}, g.slots, g.band_m,
                               g.limits)
        g.finish_bag(plant.t_ns, values)
        inputs = {n.fqn: {"answers": n.runner.counts.as_dict(), "refused": self.refused.get(n.fqn, {})}
                  for n in g.nodes}
        if self.refused.get("/sim"):
            inputs["/sim"] = {"refused": self.refused["/sim"]}
        return InProcessResult(metrics, self.tables.record(self.tables.steps(plant.t_ns)), inputs)
