"""Checking a scenario params file against the graph it runs, before any node starts.

Each node of the graph is configured from the file as its process would be (the same functions its node calls,
from the parameters rcl would hand it, hawkeye_common.config.RecordingParams), which gives every parameter it
declares. A key of a section that no node the section names declares, a section that names no node, a bad value:
each is a problem naming the file, the section and the key. The launcher stops on any (exit 2), as do
`hawkeye config check` and `hawkeye config show` (hawkeye_tools.config_verbs).
"""

from __future__ import annotations

import difflib
import importlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rclpy import qos as rclpy_qos
from rclpy.expand_topic_name import expand_topic_name

from hawkeye_common import topics
from hawkeye_common.config import ConfigError, RecordingParams
from hawkeye_common.scenario import (PERCEPTIONS, Scenario, ScenarioError, flattened, matches, parameters_of,
                                     read_scenario)
from hawkeye_common.stage import Port, build_stage
from hawkeye_eval.evaluate import DEFAULT_BAND_M
from hawkeye_tools.scenario_nodes import FOXGLOVE, NodeSpec, scenario_nodes

# Parameters rclpy declares on every node.
ROS_PARAMETERS = {"use_sim_time": (False, "take the time from /clock (rclpy)"),
                  "start_type_description_service": (True, "serve the node's type descriptions (rclpy)")}
SET_BY_LAUNCHER = "(set by the launcher)"
LAUNCHER = "launcher"
DEFAULT = "default"
QOS_PREFIX = "qos_overrides."
ALIGN_COLUMNS = 60  # of `config show`'s comments, unless a value runs past them


@dataclass(frozen=True)
class Declared:
    """A parameter a node declares: its value from the file (or its default), where that comes from (the
    section's key, `launcher` or `default`) and its description with its units."""

    value: Any
    source: str
    description: str


@dataclass(frozen=True)
class ScenarioCheck:
    """The parameters each node of a scenario's graph declares (by fully qualified name, in start order) and the
    file's problems (empty: the file is good)."""

    path: Path
    nodes: dict[str, dict[str, Declared]]
    problems: list[str]
    pacing: str = "lockstep"


class _Silent:
    """A stage's logger that drops what a stage says while it is built."""

    def info(self, message: str, **kwargs: Any) -> None:
        return None

    warning = info


def _qos_parameters(spec: NodeSpec, ports: list[tuple[str, Port]], values: dict[str, Any]
                    ) -> dict[str, tuple[Any, str]]:
    """The `qos_overrides` parameters rclpy declares for a stage node's ports (hawkeye_common.topics.OVERRIDABLE):
    their values from `values`, else the port's QoS."""
    out = {}
    for entity, port in ports:
        topic = expand_topic_name(port.topic, spec.node_name, spec.namespace)
        for kind in topics.OVERRIDABLE.policy_kinds:
            policy = kind.name.lower()
            name, own = f"{QOS_PREFIX}{topic}.{entity}.{policy}", getattr(port.qos, policy)
            out[name] = (values.get(name, own.name.lower() if hasattr(own, "name") else own),
                         f"{policy} for {entity} `{topic}` (rclpy)")
    return out


def _qos_problem(name: str, value: Any) -> str | None:
    """Why rclpy would refuse `value` for qos_overrides parameter `name`, or None."""
    policy = name.rsplit(".", 1)[1]
    if policy == "depth":
        ok = isinstance(value, int) and not isinstance(value, bool) and value >= 0
        return None if ok else f"must be an integer >= 0, got {value!r}"
    enum = getattr(rclpy_qos, f"{policy.capitalize()}Policy")
    names = [m.lower() for m in enum.__members__ if m not in ("UNKNOWN", "SYSTEM_DEFAULT")] + ["system_default"]
    return None if isinstance(value, str) and value.lower() in names else f"must be one of {names}, got {value!r}"


def declared_parameters(spec: NodeSpec, values: dict[str, Any]) -> dict[str, tuple[Any, str]]:
    """{name: (value, description)} of every parameter node `spec` declares when it takes `values` (its
    parameters by name): what its node builds from them, rclpy's own and its ports' qos_overrides. Raises
    ConfigError naming a bad value's key, as the node would."""
    params = RecordingParams(values)
    module = importlib.import_module(spec.module)
    qos: dict[str, tuple[Any, str]] = {}
    if spec.stage:
        stage, _ = build_stage(getattr(module, spec.stage), params, _Silent())
        qos = _qos_parameters(spec, [*[("subscription", p) for p in (*stage.inputs.values(), *stage.latched.values())],
                                     *[("publisher", p) for p in (*stage.outputs, *stage.extras)]], values)
    else:
        module.configure(params)
    ros = {name: (values.get(name, default), text) for name, (default, text) in ROS_PARAMETERS.items()}
    return {**ros, **params.declared(), **qos}


def _launcher_sets(bringup: dict, pacing: str, nodes: list[str]) -> dict[str, dict]:
    """What the launcher sets that a node requires, as a params file that wins over the scenario's: the outputs, the
    band and the run's `pacing` (given to each of `nodes`; a node that does not declare it does not take it)."""
    out: dict[str, dict] = {fqn: {"ros__parameters": {"pacing": pacing}} for fqn in nodes}
    out["/evaluator"]["ros__parameters"].update(output=SET_BY_LAUNCHER,
                                                band_m=float(bringup.get("band_m", DEFAULT_BAND_M)))
    out["/recorder"]["ros__parameters"]["output"] = SET_BY_LAUNCHER
    return out


def _sources(fqn: str, flat: dict[str, dict[str, Any]], launcher: dict) -> dict[str, str]:
    """Where each parameter node `fqn` takes from the file or the launcher comes from: the last section of the file
    that names the node and sets it (`flat`: each section's parameters by name), or `launcher`."""
    found = {name: key for key, params in flat.items() if matches(key, fqn) for name in params}
    return {**found, **{name: LAUNCHER for name in parameters_of(fqn, [launcher])}}


def _unknown(path: Path, key: str, name: str, named: list[str], known: set[str], everyone: bool) -> str:
    close = difflib.get_close_matches(name, sorted(known), n=1)
    who = ("no node of the graph declares it" if everyone else
           f"{named[0]} declares no such parameter" if len(named) == 1 else "no node it names declares it")
    return (f"{path}: section '{key}': unknown parameter '{name}' ({who}"
            + (f"; did you mean '{close[0]}'?)" if close else ")"))


def check_scenario(scenario: Path | Scenario, pacing: str | None = None) -> ScenarioCheck:
    """Every node's parameters from a scenario (or the file at a path) for a run at `pacing` (default: the sim's in
    the file), and the file's problems. Raises ScenarioError if a file is not a scenario at all (unreadable, no
    n_usv, an unknown /bringup key)."""
    if not isinstance(scenario, Scenario):
        scenario = read_scenario(scenario)
    pacing = pacing or scenario.pacing
    path, data = scenario.path, scenario.data
    perception, n_usv = scenario.perception, scenario.n_usv
    specs = scenario_nodes(perception, n_usv, record=True)
    # Checked by name only: the other perception's nodes (a file whose perception is switched keeps their keys)
    # and the live view, which runs on request.
    others = [s for p in PERCEPTIONS if p != perception for s in scenario_nodes(p, n_usv, record=False)
              if s not in specs] + [FOXGLOVE]
    launcher = _launcher_sets(scenario.bringup, pacing, [s.fully_qualified_name for s in specs + others])
    problems: list[str] = []
    flat: dict[str, dict[str, Any]] = {}  # each good section's parameters by name
    for key in data:
        if key == "/bringup":
            continue
        try:
            flat[key] = flattened(scenario.section(key))
        except ScenarioError as exc:  # not a mapping of parameters
            problems.append(str(exc))
    nodes: dict[str, dict[str, Declared]] = {}
    known: dict[str, set[str]] = {}  # node -> the names of the parameters it declares
    for spec in specs + others:
        fqn = spec.fully_qualified_name
        try:
            declared = declared_parameters(spec, parameters_of(fqn, [data, launcher]))
        except ConfigError as exc:
            if spec in specs:
                problems.append(f"{path}: node {fqn}: {exc}")
            try:  # the names it declares with its defaults, to check the keys by
                known[fqn] = set(declared_parameters(spec, parameters_of(fqn, [launcher])))
            except ConfigError:
                pass
            continue
        known[fqn] = set(declared)
        if spec in specs:
            source = _sources(fqn, flat, launcher)
            nodes[fqn] = {name: Declared(value, source.get(name, DEFAULT), text)
                          for name, (value, text) in sorted(declared.items())}
    for key, params in flat.items():
        named = [s.fully_qualified_name for s in specs + others if matches(key, s.fully_qualified_name)]
        if not named:
            problems.append(f"{path}: section '{key}' names no node of the graph (its nodes: "
                            f"{', '.join(s.fully_qualified_name for s in specs)})")
            continue
        if not set(named) <= set(known):  # a node whose parameters a bad value hides
            continue
        names = set().union(*(known[n] for n in named))
        for name, value in params.items():
            if name not in names:
                problems.append(_unknown(path, key, name, named, names, len(named) == len(specs + others)))
            elif name.startswith(QOS_PREFIX) and (why := _qos_problem(name, value)):
                problems.append(f"{path}: section '{key}': parameter '{name}': {why}")
    return ScenarioCheck(path, nodes, problems, pacing)


def require_valid(scenario: Path | Scenario, pacing: str | None = None) -> ScenarioCheck:
    """check_scenario, raising ScenarioError with every problem (one a line) unless there are none."""
    checked = check_scenario(scenario, pacing)
    if checked.problems:
        raise ScenarioError("\n".join(checked.problems))
    return checked


def _yaml_value(value: Any) -> str:
    return json.dumps(list(value) if isinstance(value, tuple) else value)


def render(checked: ScenarioCheck, only: list[str] | None = None) -> str:
    """The nodes' effective parameters as a params file, each line's comment its source and description."""
    lines = [f"# Each node's parameters as {checked.path} sets them for a run at {checked.pacing} pacing; a comment "
             f"says where a value comes from (the section, '{LAUNCHER}' or '{DEFAULT}') and what it means.",
             "# The launcher also sets each run's output paths and the sim's start-up waits (in the params file it "
             "writes beside the summary)."]
    for fqn in only or checked.nodes:
        lines += [f"{fqn}:", "  ros__parameters:"]
        entries = [(f"    {name}: {_yaml_value(d.value)}", f"# {d.source}: {d.description}")
                   for name, d in checked.nodes[fqn].items()]
        width = min(max(len(entry) for entry, _ in entries), ALIGN_COLUMNS)
        lines += [f"{entry:<{width}}  {comment}" for entry, comment in entries]
    return "\n".join(lines) + "\n"
