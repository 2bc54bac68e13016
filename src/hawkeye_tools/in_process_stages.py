"""The stages of an in-process run (hawkeye_tools.in_process): each built from its node's parameters as its node
builds it (hawkeye_common.stage.build_stage), its ports' topics resolved as rcl resolves them, in an order where
each runs after the producers of its inputs; how a port takes a published message; what a run gives."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.expand_topic_name import expand_topic_name
from rclpy.logging import LoggingSeverity, get_logger
from rclpy.serialization import deserialize_message, serialize_message

from hawkeye_common.config import MappingParams
from hawkeye_common.stage import Port, Stage, build_stage
from hawkeye_common.stage_runner import StageRunner
from hawkeye_common.throttled_log import ThrottledLogger
from hawkeye_eval.evaluate import RunRecord
from hawkeye_tools.scenario_nodes import NodeSpec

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
class StageInProcess:
    """A stage with its topics as its node resolves them: inputs and latched inputs (key -> topic), outputs and
    extras (topic, port); `lead_ns`, its node's max_stamp_lead_s. Over links: its runner, and its pending waits."""

    spec: NodeSpec
    stage: Stage
    inputs: dict[Any, str]
    latched: dict[Any, str]
    outputs: list[tuple[str, Port]]
    extras: list[tuple[str, Port]]
    lead_ns: int = 0
    runner: StageRunner | None = None
    polled_at: int | None = None  # the virtual ns of the poll event queued for its runner
    next_check_ns: int = 0  # when its input timeout is checked next

    @property
    def fqn(self) -> str:
        return self.spec.fully_qualified_name


def type_name(msg_type: type) -> str:
    """ "pkg/msg/Type" of a message class."""
    module = msg_type.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_type.__name__}"


def as_port(msg: Any, port: Port) -> Any:
    """A published message (or its CDR) as `port` takes it, as DDS would hand it over."""
    if port.raw:
        return msg if isinstance(msg, bytes) else serialize_message(msg)
    return deserialize_message(msg, port.msg_type) if isinstance(msg, bytes) else msg


def build(spec: NodeSpec, params: dict[str, Any], log_level: str | None) -> StageInProcess:
    """The stage of node `spec` from its parameters, logging at `log_level` (default: rclpy's)."""
    factory = getattr(importlib.import_module(spec.module), spec.stage)
    logger = get_logger(spec.name.replace("/", "."))
    if log_level is not None:
        logger.set_level(LoggingSeverity[log_level.upper()])
    stage, inputs = build_stage(factory, MappingParams(params), ThrottledLogger(logger))

    def resolve(port: Port) -> str:
        return expand_topic_name(port.topic, spec.node_name, spec.namespace)

    return StageInProcess(spec, stage, {k: resolve(p) for k, p in stage.inputs.items()},
                          {k: resolve(p) for k, p in stage.latched.items()},
                          [(resolve(p), p) for p in stage.outputs], [(resolve(p), p) for p in stage.extras],
                          round(inputs.max_stamp_lead_s * 1e9))


def in_order(nodes: list[StageInProcess], available: set[str]) -> list[StageInProcess]:
    """The nodes in an order where each runs after the producers of its inputs (`available`: the topics published
    before any stage runs)."""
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
