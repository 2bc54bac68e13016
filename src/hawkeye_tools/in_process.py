"""The in-process mode: a scenario's graph in one Python process, without DDS.

The same stages the nodes run (hawkeye_common.stage), built from the same parameters (the scenario's sections that
name each node, as rcl matches them); the sim's plant (hawkeye_sim.plant) and its messages are the sim node's, the
evaluation is the evaluator node's (hawkeye_eval.evaluate). Messages go from stage to stage as they were published,
objects or CDR bytes, so there is no serialization except into the bag.

In lockstep (the default) the stages step in the order their topics feed each other: a run gives the graph's results
exactly, and is the fast path for sweeps and for the closed-loop tests. With `links` (hawkeye_tools.links: seeded
delays and losses per topic) it runs in virtual real time instead: the sim steps every step_s of virtual time and
applies each command from when it arrives, each message reaches each stage that takes it when its link delivers it,
if it does, and each stage runs under the StageRunner its node runs under (hawkeye_common.stage_runner), its waits
on the virtual clock. Work takes no time there, so what comes late is what the links make late: the failure modes of
real time, reproduced to the bit. The evaluator's links lose nothing, as in the graph.
"""

from __future__ import annotations

import heapq
import importlib
import itertools
import time
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.expand_topic_name import expand_topic_name
from rclpy.logging import LoggingSeverity, get_logger
from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message, serialize_message

from hawkeye_bag.writer import BagWriter, offered_qos_yaml
from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import MappingParams, from_params
from hawkeye_common.conversions import MessageError
from hawkeye_common.diagnostics import published_report, run_complete_report
from hawkeye_common.memory import retain_freed_memory
from hawkeye_common.scenario import parameters_of, read_scenario
from hawkeye_common.stage import Port, Stage
from hawkeye_common.stage_node import build_stage
from hawkeye_common.stage_runner import StageRunner
from hawkeye_common.throttled_log import ThrottledLogger
from hawkeye_common.usv import UsvLimits
from hawkeye_eval.evaluate import DEFAULT_BAND_M, RunRecord, StepTables, evaluate_run
from hawkeye_planner.formation import FormationConfig
from hawkeye_sim import sim_node
from hawkeye_tools.links import Link, Links
from hawkeye_tools.recorder_node import RecorderConfig, qos_profile_dict
from hawkeye_tools.scenario_nodes import NodeSpec, scenario_nodes

MAX_COMMAND_DELAY_S = 1.0  # of --command-delay: 20 steps of the paper's

# What a tap sees and may replace: every message on its way out of a node, by fully qualified topic name.
Tap = Callable[[str, Any], Any]


class InProcessError(RuntimeError):
    """A stage rejected its inputs (the graph would stall there) or the graph cannot be put in order."""


@dataclass(frozen=True)
class InProcessResult:
    """The run's metrics (the evaluator's keys), its per-step record, and with links what each stage did with its
    inputs (hawkeye_eval.step_timing.inputs_summary's form: node -> answers and refusals)."""

    metrics: dict
    record: RunRecord
    inputs: dict | None = None


@dataclass
class _Node:
    spec: NodeSpec
    stage: Stage
    inputs: dict[Any, str]  # key -> resolved topic
    latched: dict[Any, str]
    outputs: list[tuple[str, Port]]
    extras: list[tuple[str, Port]]
    lead_ns: int = 0
    runner: StageRunner | None = None
    polled_at: int | None = None  # the virtual ns of the poll event queued for its runner
    next_check_ns: int = 0  # when its input timeout is checked next


def _type_name(msg_type: type) -> str:
    module = msg_type.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_type.__name__}"


def _as_port(msg: Any, port: Port) -> Any:
    """A published message (or its CDR) as `port` takes it, as DDS would hand it over."""
    if port.raw:
        return msg if isinstance(msg, bytes) else serialize_message(msg)
    return deserialize_message(msg, port.msg_type) if isinstance(msg, bytes) else msg


class InProcessGraph:
    """A scenario (params file) with `overrides` (section key -> parameters, as a second params file that wins),
    optionally recorded into `bag_dir`; `tap` sees every message published (to collect or replace it); the stages
    log at `log_level` ("debug", "info", "warn" or "error"; default: rclpy's); each command reaches its hull
    `command_delay_s` after its frame (at most MAX_COMMAND_DELAY_S; 0: at the frame, as in the graph's lockstep);
    with `links`, the run is in virtual real time over them (module docstring)."""

    def __init__(self, scenario: Path, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                 bag_dir: Path | None = None, tap: Tap | None = None, log_level: str | None = None,
                 command_delay_s: float = 0.0, links: Links | None = None) -> None:
        self.scenario = Path(scenario)
        from_file = read_scenario(self.scenario)
        files = [from_file.data, {key: {"ros__parameters": dict(values)} for key, values in (overrides or {}).items()}]
        bringup = {**from_file.bringup, **parameters_of("/bringup", files[1:])}
        n_usv = from_file.n_usv
        self.tap = tap
        self.specs = scenario_nodes(bringup.get("perception", "camera"), n_usv, record=False)

        def params(name: str) -> dict[str, Any]:
            return parameters_of("/" + name, files)

        self.sim_cfg, self.plant = sim_node.configure(MappingParams(params("sim")))
        if not 0.0 <= command_delay_s <= MAX_COMMAND_DELAY_S:
            raise ValueError(f"command delay {command_delay_s} s must be in [0, {MAX_COMMAND_DELAY_S:g}] s")
        self.command_delay_s = command_delay_s
        if links is not None and command_delay_s:
            raise ValueError("a command delay is a delay on the links of /usv_*/cmd_vel when there are links")
        self.links = links
        evaluator = params("evaluator")
        self.slots = from_params(FormationConfig, evaluator, "formation.").slots
        self.limits = from_params(UsvLimits, evaluator)
        self.band_m = float(bringup.get("band_m", DEFAULT_BAND_M))
        self.nodes = [self._build(spec, params(spec.name), log_level) for spec in self.specs if spec.stage]
        self.nodes = self._ordered(self.nodes, {topic for topic, _ in self._sim_outputs()})
        self.counts: dict[str, dict[str, int]] = {}
        self.bag: BagWriter | None = None
        if bag_dir is not None:
            self.bag = BagWriter(bag_dir, compression=from_params(RecorderConfig, {**params("recorder"),
                                                                                  "output": str(bag_dir)}).compression)
            self.bag.keep_scenario(self.scenario)
        self._sequence: dict[str, int] = {}
        self._listening = bag_dir is not None or tap is not None
        self._latched = {topic for n in self.nodes for topic in n.latched.values()}
        self._latest: dict[str, Any] = {}  # the last message of each latched topic

    def _sim_outputs(self) -> list[tuple[str, Port]]:
        return [(expand_topic_name(p.topic, "sim", "/"), p) for p in sim_node.outputs(self.plant.n_usv)]

    @staticmethod
    def _build(spec: NodeSpec, params: dict[str, Any], log_level: str | None) -> _Node:
        factory = getattr(importlib.import_module(spec.module), spec.stage)
        logger = get_logger(spec.name.replace("/", "."))
        if log_level is not None:
            logger.set_level(LoggingSeverity[log_level.upper()])
        stage, inputs = build_stage(factory, MappingParams(params), ThrottledLogger(logger))

        def resolve(port: Port) -> str:
            return expand_topic_name(port.topic, spec.node_name, spec.namespace)

        return _Node(spec, stage, {k: resolve(p) for k, p in stage.inputs.items()},
                     {k: resolve(p) for k, p in stage.latched.items()},
                     [(resolve(p), p) for p in stage.outputs], [(resolve(p), p) for p in stage.extras],
                     round(inputs.max_stamp_lead_s * 1e9))

    @staticmethod
    def _ordered(nodes: list[_Node], available: set[str]) -> list[_Node]:
        """The nodes in an order where each runs after the producers of its inputs."""
        ordered, left, have = [], list(nodes), set(available)
        while left:
            ready = [n for n in left if set(n.inputs.values()) | set(n.latched.values()) <= have]
            if not ready:
                raise InProcessError("no order runs every stage after its inputs: "
                                     + ", ".join(f"{n.spec.name} waits for {sorted(set(n.inputs.values()) - have)}"
                                                 for n in left))
            for n in ready:
                ordered.append(n)
                left.remove(n)
                have |= {topic for topic, _ in n.outputs}
        return ordered

    def _publish(self, node: str, topic: str, port: Port, msg: Any, bus: dict[str, Any]) -> None:
        if self.tap is not None:
            msg = self.tap(topic, msg)
        counts = self.counts.setdefault(node, {})
        counts[topic] = counts.get(topic, 0) + 1
        bus[topic] = msg
        if topic in self._latched:
            self._latest[topic] = msg
        if self.bag is not None:
            if topic not in self._sequence:
                self.bag.add_topic(topic, _type_name(port.msg_type), offered_qos_yaml([qos_profile_dict(port.qos)]))
                self._sequence[topic] = 0
            self._sequence[topic] += 1
            now = time.time_ns()
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            self.bag.write(topic, data, now, now, sequence=self._sequence[topic])

    def run(self) -> InProcessResult:
        """Run the scenario to its end: in lockstep, or with links in virtual real time."""
        retain_freed_memory()  # as each node's process does
        return self._lockstep() if self.links is None else _Linked(self).run()

    def _lockstep(self) -> InProcessResult:
        """Step the scenario to its end in lockstep order: the sim's observations, the stages, the commands."""
        plant, n = self.plant, self.plant.n_usv
        tables = StepTables(n)
        sim_ports = self._sim_outputs()
        gt, pose = [f"/{topics.ground_truth(i + 1)}" for i in range(n)], [f"/{topics.pose(i + 1)}" for i in range(n)]
        ack, cmd = [f"/{topics.ack(i + 1)}" for i in range(n)], [f"/{topics.cmd_vel(i + 1)}" for i in range(n)]
        uav_odom = f"/{topics.UAV_ODOM}"
        rejected = 0
        on_the_way: deque[list[tuple[float, int, float, float]]] = deque()  # each step's commands, in order
        # Each command acts from its arrival, `late` steps on and a fraction f into that step.
        late, f = divmod(self.command_delay_s / plant.cfg.step_s, 1.0)
        evaluator = ThrottledLogger(get_logger("evaluator"))
        start = time.monotonic()
        try:
            while True:
                stamp, bus = plant.t_ns, {}
                for (topic, port), msg in zip(sim_ports, sim_node.observations(plant)):
                    self._publish("/sim", topic, port, msg, bus)
                plant.prepare()  # as the sim node does
                for node in self.nodes:
                    ports = {**node.stage.inputs, **node.stage.latched}
                    try:
                        msgs = {key: ports[key].take(_as_port(bus[topic], ports[key]))
                                for key, topic in node.inputs.items()}
                        msgs.update({key: ports[key].take(self._latest[topic]) for key, topic in node.latched.items()})
                    except ValueError as exc:
                        raise InProcessError(f"{node.spec.name} refused its inputs at t = {stamp * 1e-9:.2f} s: "
                                             f"{exc}") from None
                    answer = node.stage.step(stamp, msgs)
                    if answer is None:
                        raise InProcessError(f"{node.spec.name} rejected its inputs at t = {stamp * 1e-9:.2f} s")
                    fqn = node.spec.fully_qualified_name
                    for (topic, port), msg in zip(node.outputs, answer.messages):
                        self._publish(fqn, topic, port, msg, bus)
                    if self._listening:
                        for (topic, port), msg in zip(node.extras, answer.extras()):
                            self._publish(fqn, topic, port, msg, bus)
                tables.take_uav(bus[uav_odom])
                for i in range(n):
                    tables.take_ground_truth(i, bus[gt[i]])
                    tables.take_ack(i, bus[ack[i]])
                    try:
                        tables.take_pose(i, bus[pose[i]])
                    except MessageError as exc:  # as the evaluator node
                        evaluator.warning(f"usv_{i + 1} pose dropped: {exc}", throttle_duration_sec=1.0)
                if self.sim_cfg.is_last(stamp):
                    break
                on_the_way.append([(f, i, *sim_node.twist_command(bus[cmd[i]])) for i in range(n)])
                arriving = on_the_way.popleft() if len(on_the_way) > late else []
                rejected += plant.advance(arriving)
            wall = time.monotonic() - start
            values = sim_node.run_values(plant, "lockstep", wall, rejected=rejected)
            report = {k: str(v) for k, v in values.items()}
            metrics = evaluate_run(tables, plant.t_ns, report, self.slots, self.band_m, self.limits)
            self._finish_bag(plant.t_ns, values)
        finally:
            if self.bag is not None:
                self.bag.close()
        return InProcessResult(metrics, tables.record(tables.steps(plant.t_ns)))

    def _finish_bag(self, stamp_ns: int, values: Mapping[str, object]) -> None:
        """The sim's end-of-run report and every node's final count on /diagnostics, as the graph's bag holds them."""
        if self.bag is None:
            return
        port = Port(topics.DIAGNOSTICS, DiagnosticArray, QoSProfile(depth=10))
        self._publish("/sim", topics.DIAGNOSTICS, port, run_complete_report(stamp_ns, values), {})
        for node in sorted(self.counts):
            counts = dict(self.counts[node])
            counts[topics.DIAGNOSTICS] = counts.get(topics.DIAGNOSTICS, 0) + 1
            self._publish(node, topics.DIAGNOSTICS, port, published_report(node, counts, stamp_ns), {})


def run_in_process(scenario: Path, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                   bag_dir: Path | None = None, tap: Tap | None = None, log_level: str | None = None,
                   command_delay_s: float = 0.0, links: Links | None = None) -> InProcessResult:
    """`InProcessGraph(scenario, overrides, bag_dir, tap, log_level, command_delay_s, links).run()`."""
    return InProcessGraph(scenario, overrides, bag_dir, tap, log_level, command_delay_s, links).run()


# The order of events at one virtual time: the sim's step first (a command arriving at a step's start acts from that
# step on), then each stage's clock (its inputs of that stamp are due then), then deliveries and waits, in turn.
_TICK, _CLOCK, _EVENT = 0, 1, 2


class _Linked:
    """One run of an InProcessGraph in virtual real time over its links (the module docstring)."""

    def __init__(self, graph: InProcessGraph) -> None:
        self.g = graph
        self.links = graph.links
        self.plant = graph.plant
        n = self.plant.n_usv
        self.n = n
        self.now_ns = 0
        self._queue: list[tuple[int, int, int, Callable[[], None]]] = []
        self._seq = itertools.count()
        self.tables = StepTables(n)
        self.refused: dict[str, dict[str, int]] = {}
        self._links: dict[tuple[str, str], Link] = {}
        self._readers: dict[str, list[tuple[_Node, Any, bool]]] = {}  # topic -> (node, key, latched)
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
        self._switches: list[tuple[float, int, float, float]] = []  # the commands arrived within the step in hand
        self._taken = [0] * n  # cmd_vel taken per USV within the step in hand
        self._last_twist: list[tuple[float, float] | None] = [None] * n
        self._last_ack: list[tuple[int, tuple[float, float]] | None] = [None] * n
        self.stale = self.rejected = 0
        self._done = False
        self.evaluator = ThrottledLogger(get_logger("evaluator"))

    def _runner(self, node: _Node) -> StageRunner:
        fqn = node.spec.fully_qualified_name
        counts = self.refused.setdefault(fqn, {})

        def refuse(topic: str, reason: str, _detail: str) -> None:
            key = f"{topic}: {reason}"
            counts[key] = counts.get(key, 0) + 1

        def publish(index: int, msg: Any) -> None:
            topic, port = node.outputs[index]
            self._emit(fqn, topic, port, msg)

        def extras(answer: Any) -> None:
            if self.g._listening:
                for (topic, port), msg in zip(node.extras, answer.extras()):
                    self._emit(fqn, topic, port, msg)

        return StageRunner(node.stage, publish, refuse, {**node.inputs, **node.latched},
                           ThrottledLogger(get_logger(node.spec.name.replace("/", "."))), lead_ns=node.lead_ns,
                           sim_time=True, extras=extras)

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
        self.g._publish(node, topic, port, msg, bus)
        msg = bus[topic]  # as the tap left it
        self._evaluate(topic, msg)
        for reader, key, latched in self._readers.get(topic, ()):
            on_way = self._link(topic, reader.spec.fully_qualified_name).delivery_ns()
            if on_way is not None:
                self._at(self.now_ns + on_way, _EVENT,
                         lambda r=reader, k=key, m=msg, lat=latched: self._deliver(r, k, m, lat))
        if topic in self._cmd or topic in self._ack:
            on_way = self._link(topic, "/sim").delivery_ns()
            if on_way is not None:
                self._at(self.now_ns + on_way, _EVENT, lambda t=topic, m=msg: self._to_sim(t, m))

    def _deliver(self, node: _Node, key: Any, msg: Any, latched: bool) -> None:
        runner = node.runner
        port = (node.stage.latched if latched else node.stage.inputs)[key]
        msg = _as_port(msg, port)
        if latched:
            runner.take_latched(key, msg, self._clock_ns)
        else:
            runner.take(key, msg, self._clock_ns, self.now_ns)
        self._arm(node)

    def _arm(self, node: _Node) -> None:
        deadline = node.runner.deadline()
        due = None if deadline is None else max(deadline, self.now_ns)
        if due is not None and due != node.polled_at:
            node.polled_at = due
            self._at(due, _EVENT, lambda: self._poll(node))

    def _poll(self, node: _Node) -> None:
        if node.polled_at != self.now_ns:
            return  # a wait that a later one replaced
        node.polled_at = None
        node.runner.poll(self.now_ns)
        self._arm(node)

    # --- the sim ----------------------------------------------------------------------------------------------
    @property
    def _clock_ns(self) -> int:
        return self.plant.t_ns

    def _to_sim(self, topic: str, msg: Any) -> None:
        """A cmd_vel or an ack reaching the simulated autopilot, as the sim node takes them in real time."""
        plant = self.plant
        if topic in self._ack:
            stamp = cv.to_ns(msg.header.stamp)
            if stamp <= plant.t_ns:
                self._last_ack[self._ack[topic]] = (stamp, sim_node.twist_command(msg.twist))
            return
        i = self._cmd[topic]
        self._taken[i] += 1
        if self._taken[i] > self.g.sim_cfg.max_commands_per_step:
            counts = self.refused.setdefault("/sim", {})
            key = f"{topic}: {sim_node.TOO_MANY_COMMANDS}"
            counts[key] = counts.get(key, 0) + 1
            return
        v, w = sim_node.twist_command(msg)
        self._last_twist[i] = (v, w)
        self._switches.append(((self.now_ns - plant.t_ns) / plant.cfg.step_ns, i, v, w))

    def _publish_step(self) -> None:
        plant = self.plant
        self._taken = [0] * self.n
        for (topic, port), msg in zip(self.g._sim_outputs(), sim_node.observations(plant)):
            if topic == topics.CLOCK:
                self.g._publish("/sim", topic, port, msg, {})
                for node in self.g.nodes:
                    self._at(self.now_ns, _CLOCK, lambda node=node: self._clock(node))
            else:
                self._emit("/sim", topic, port, msg)
        plant.prepare()
        self._at(plant.t_ns + plant.cfg.step_ns, _TICK, self._tick)

    def _clock(self, node: _Node) -> None:
        runner, clock_ns = node.runner, self._clock_ns
        runner.clock(clock_ns, self.now_ns)
        policy = node.stage.policy
        period_ns = 0 if policy is None else round(policy.watch_period_s * 1e9)
        if period_ns > 0 and clock_ns >= node.next_check_ns:  # as the node's timer on its clock
            node.next_check_ns = clock_ns + period_ns
            runner.watch(clock_ns)
        self._arm(node)

    def _answered(self, i: int) -> bool:
        ack, twist = self._last_ack[i], self._last_twist[i]
        return ack is not None and ack[0] == self.plant.t_ns and ack[1] == twist

    def _tick(self) -> None:
        """The step in hand is over (its time on the virtual clock): the next one, or the run's end."""
        plant = self.plant
        self.stale += sum(not self._answered(i) for i in range(self.n))
        if self.g.sim_cfg.is_last(plant.t_ns):
            self._done = True
            return
        self.rejected += plant.advance(self._switches)
        self._switches = []
        self._publish_step()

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
        g, plant = self.g, self.plant
        start = time.monotonic()
        try:
            self._publish_step()
            while self._queue and not self._done:
                t_ns, _, _, event = heapq.heappop(self._queue)
                self.now_ns = t_ns
                event()
            wall = time.monotonic() - start
            values = sim_node.run_values(plant, "realtime", wall, self.stale, rejected=self.rejected)
            report = {k: str(v) for k, v in values.items()}
            metrics = evaluate_run(self.tables, plant.t_ns, report, g.slots, g.band_m, g.limits)
            g._finish_bag(plant.t_ns, values)
        finally:
            if g.bag is not None:
                g.bag.close()
        inputs = {n.spec.fully_qualified_name: {"answers": n.runner.counts.as_dict(),
                                                "refused": self.refused.get(n.spec.fully_qualified_name, {})}
                  for n in g.nodes}
        if self.refused.get("/sim"):
            inputs["/sim"] = {"refused": self.refused["/sim"]}
        return InProcessResult(metrics, self.tables.record(self.tables.steps(plant.t_ns)), inputs)
