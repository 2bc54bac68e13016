"""The in-process mode: a scenario's graph in one Python process, without DDS.

The same stages the nodes run (hawkeye_common.stage), built from the same parameters (the scenario's sections that
name each node, as rcl matches them: hawkeye_tools.in_process_stages); the sim's world, its messages and its run
core are the sim node's (hawkeye_sim.world, world_messages, run_core), the evaluation is the evaluator node's
(hawkeye_eval.evaluate). Messages go from stage to stage as they were published, objects or CDR bytes, so there is
no serialization except into the bag.

In lockstep (the default) the stages step in the order their topics feed each other, and their answers go to the run
core as the sim node's subscriptions give them: a run gives the graph's results exactly, and is the fast path for
sweeps and for the closed-loop tests. With `links` (hawkeye_tools.links: seeded delays and losses per topic) it runs
in virtual real time instead (hawkeye_tools.in_process_linked).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.expand_topic_name import expand_topic_name
from rclpy.logging import get_logger
from rclpy.qos import QoSProfile
from rclpy.serialization import serialize_message

from hawkeye_bag.writer import BagWriter, offered_qos_yaml
from hawkeye_common import topics
from hawkeye_common.config import MappingParams, from_params
from hawkeye_common.conversions import MessageError
from hawkeye_common.diagnostics import published_report, run_complete_report
from hawkeye_common.memory import retain_freed_memory
from hawkeye_common.scenario import parameters_of, read_scenario
from hawkeye_common.stage import Port
from hawkeye_common.throttled_log import ThrottledLogger
from hawkeye_common.usv import UsvLimits
from hawkeye_eval.evaluate import DEFAULT_BAND_M, StepTables, evaluate_run
from hawkeye_planner.formation import FormationConfig
from hawkeye_sim import world_messages
from hawkeye_sim.run_core import RunCore
from hawkeye_sim.world import World, configure
from hawkeye_tools.in_process_linked import LinkedRun
from hawkeye_tools.in_process_stages import InProcessError, InProcessResult, Tap, as_port, build, in_order, type_name
from hawkeye_tools.links import Links
from hawkeye_tools.recording import RecorderConfig, qos_profile_dict
from hawkeye_tools.scenario_nodes import scenario_nodes

__all__ = ["MAX_COMMAND_DELAY_S", "InProcessError", "InProcessGraph", "InProcessResult", "Tap", "run_in_process"]

MAX_COMMAND_DELAY_S = 1.0  # of --command-delay: 20 steps of the paper's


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

        self.sim_cfg, self.plant = configure(MappingParams(params("sim")))
        if not 0.0 <= command_delay_s <= MAX_COMMAND_DELAY_S:
            raise ValueError(f"command delay {command_delay_s} s must be in [0, {MAX_COMMAND_DELAY_S:g}] s")
        self.command_delay_s = command_delay_s
        if links is not None and command_delay_s:
            raise ValueError("a command delay is a delay on the links of /usv_*/cmd_vel when there are links")
        self.links = links
        # The scenario's pacing is the graph's; here it is the mode's: lockstep, or real time on the virtual clock.
        pacing = "lockstep" if links is None else "realtime"
        self.world = World(dataclasses.replace(self.sim_cfg, pacing=pacing), self.plant, command_delay_s)
        evaluator = params("evaluator")
        self.slots = from_params(FormationConfig, evaluator, "formation.").slots
        self.limits = from_params(UsvLimits, evaluator)
        self.band_m = float(bringup.get("band_m", DEFAULT_BAND_M))
        self.nodes = [build(spec, params(spec.name), log_level) for spec in self.specs if spec.stage]
        # The sim's publications: (fully qualified topic, port).
        self.sim_ports = [(expand_topic_name(p.topic, "sim", "/"), p) for p in world_messages.outputs(self.plant.n_usv)]
        self.nodes = in_order(self.nodes, {topic for topic, _ in self.sim_ports})
        self.counts: dict[str, dict[str, int]] = {}
        self.bag: BagWriter | None = None
        if bag_dir is not None:
            self.bag = BagWriter(bag_dir, compression=from_params(RecorderConfig, {**params("recorder"),
                                                                                  "output": str(bag_dir)}).compression)
            self.bag.keep_scenario(self.scenario)
        self._sequence: dict[str, int] = {}
        self.listening = bag_dir is not None or tap is not None  # somebody takes the stages' extras
        self._latched = {topic for n in self.nodes for topic in n.latched.values()}
        self._latest: dict[str, Any] = {}  # the last message of each latched topic

    def publish(self, node: str, topic: str, port: Port, msg: Any, bus: dict[str, Any]) -> None:
        """`node` publishes `msg` on `topic` (fully qualified): tapped, counted, put on `bus`, recorded."""
        if self.tap is not None:
            msg = self.tap(topic, msg)
        counts = self.counts.setdefault(node, {})
        counts[topic] = counts.get(topic, 0) + 1
        bus[topic] = msg
        if topic in self._latched:
            self._latest[topic] = msg
        if self.bag is not None:
            if topic not in self._sequence:
                self.bag.add_topic(topic, type_name(port.msg_type), offered_qos_yaml([qos_profile_dict(port.qos)]))
                self._sequence[topic] = 0
            self._sequence[topic] += 1
            now = time.time_ns()
            data = msg if isinstance(msg, bytes) else serialize_message(msg)
            self.bag.write(topic, data, now, now, sequence=self._sequence[topic])

    def run(self) -> InProcessResult:
        """Run the scenario to its end: in lockstep, or with links in virtual real time."""
        retain_freed_memory()  # as each node's process does
        try:
            return self._lockstep() if self.links is None else LinkedRun(self).run()
        finally:
            if self.bag is not None:
                self.bag.close()

    def _lockstep(self) -> InProcessResult:
        """Step the scenario to its end in lockstep order: the sim's observations, the stages, their answers to the
        run core, which takes the next step once every USV has answered."""
        plant, n = self.plant, self.plant.n_usv
        tables = StepTables(n)
        gt, pose = [f"/{topics.ground_truth(i + 1)}" for i in range(n)], [f"/{topics.pose(i + 1)}" for i in range(n)]
        ack, cmd = [f"/{topics.ack(i + 1)}" for i in range(n)], [f"/{topics.cmd_vel(i + 1)}" for i in range(n)]
        uav_odom = f"/{topics.UAV_ODOM}"
        evaluator = ThrottledLogger(get_logger("evaluator"))
        bus: dict[str, Any] = {}  # the step's messages, by topic

        def publish() -> None:
            bus.clear()
            for (topic, port), msg in zip(self.sim_ports, world_messages.observations(plant)):
                self.publish("/sim", topic, port, msg, bus)

        core = RunCore(self.world, publish)
        start = time.monotonic()
        core.start(0)  # lockstep takes no time: the core's clock is the sim's
        while not core.done:
            stamp = plant.t_ns
            self._step_stages(stamp, bus)
            tables.take_uav(bus[uav_odom])
            for i in range(n):
                tables.take_ground_truth(i, bus[gt[i]])
                tables.take_ack(i, bus[ack[i]])
                try:
                    tables.take_pose(i, bus[pose[i]])
                except MessageError as exc:  # as the evaluator node
                    evaluator.warning(f"usv_{i + 1} pose dropped: {exc}", throttle_duration_sec=1.0)
            answers = [(world_messages.command(bus[cmd[i]]), world_messages.ack(bus[ack[i]])) for i in range(n)]
            for i, ((v, w, commanded), (acked_ns, acked)) in enumerate(answers):
                core.command(i, v, w, commanded, stamp)
                core.ack(i, acked_ns, acked, stamp)
            if not core.done and plant.t_ns == stamp:
                raise InProcessError(f"the step at t = {stamp * 1e-9:.2f} s is unanswered by the controllers of "
                                     f"{[f'usv_{i + 1}' for i in core.waiting().usvs]}")
        values = core.run_values(time.monotonic() - start)
        metrics = evaluate_run(tables, plant.t_ns, {k: str(v) for k, v in values.items()}, self.slots, self.band_m,
                               self.limits)
        self.finish_bag(plant.t_ns, values)
        return InProcessResult(metrics, tables.record(tables.steps(plant.t_ns)))

    def _step_stages(self, stamp: int, bus: dict[str, Any]) -> None:
        """Every stage, in order, on its inputs of `stamp` from `bus`; their answers onto it."""
        for node in self.nodes:
            ports = {**node.stage.inputs, **node.stage.latched}
            try:
                msgs = {key: ports[key].take(as_port(bus[topic], ports[key])) for key, topic in node.inputs.items()}
                msgs.update({key: ports[key].take(self._latest[topic]) for key, topic in node.latched.items()})
            except ValueError as exc:
                raise InProcessError(f"{node.spec.name} refused its inputs at t = {stamp * 1e-9:.2f} s: "
                                     f"{exc}") from None
            answer = node.stage.step(stamp, msgs)
            if answer is None:
                raise InProcessError(f"{node.spec.name} rejected its inputs at t = {stamp * 1e-9:.2f} s")
            for (topic, port), msg in zip(node.outputs, answer.messages):
                self.publish(node.fqn, topic, port, msg, bus)
            if self.listening:
                for (topic, port), msg in zip(node.extras, answer.extras()):
                    self.publish(node.fqn, topic, port, msg, bus)

    def finish_bag(self, stamp_ns: int, values: Mapping[str, object]) -> None:
        """The sim's end-of-run report and every node's final count on /diagnostics, as the graph's bag holds them."""
        if self.bag is None:
            return
        port = Port(topics.DIAGNOSTICS, DiagnosticArray, QoSProfile(depth=10))
        self.publish("/sim", topics.DIAGNOSTICS, port, run_complete_report(stamp_ns, values), {})
        for node in sorted(self.counts):
            counts = dict(self.counts[node])
            counts[topics.DIAGNOSTICS] = counts.get(topics.DIAGNOSTICS, 0) + 1
            self.publish(node, topics.DIAGNOSTICS, port, published_report(node, counts, stamp_ns), {})


def run_in_process(scenario: Path, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                   bag_dir: Path | None = None, tap: Tap | None = None, log_level: str | None = None,
                   command_delay_s: float = 0.0, links: Links | None = None) -> InProcessResult:
    """`InProcessGraph(scenario, overrides, bag_dir, tap, log_level, command_delay_s, links).run()`."""
    return InProcessGraph(scenario, overrides, bag_dir, tap, log_level, command_delay_s, links).run()
