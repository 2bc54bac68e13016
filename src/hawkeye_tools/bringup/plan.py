"""What a run starts, without starting it: the processes (one per node, or one per `--container`), the command line
of each, and the parameters the launcher gives the nodes beyond the scenario's, as the params file it writes beside
the summary (`RunFiles.parameters`). Pure: no process is started and no file written here.

The launcher sets only what a run needs from it: output paths, the sim's start-up waits, the observer, the
duration, the live view's address, the run's `pacing` (on every node that declares it: the defaults of real time
are those nodes' own, hawkeye_common.config) and, in process, a command delay. `hawkeye config show --pacing`
prints what each node runs with.
"""

from __future__ import annotations

import argparse
import dataclasses
import fnmatch
import shlex
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.expand_topic_name import expand_topic_name

from hawkeye_common.config import ConfigError
from hawkeye_common.scenario import Scenario
from hawkeye_eval.evaluate import DEFAULT_BAND_M
from hawkeye_tools.scenario_check import ScenarioCheck
from hawkeye_tools.scenario_nodes import FOXGLOVE, NodeSpec

ROOT = Path(__file__).resolve().parents[3]
CONTROLLERS = "/**/controller"  # every USV's controller, as a params file names them
UNSUPPORTED_RECORDER_KEYS = ("regex", "exclude_regex", "exclude_topics")
# Each process's Linux scheduling policy (one that needs no privileges): the sim, the world and its clock, stays
# SCHED_OTHER. The pipeline's stages take SCHED_BATCH: a stage woken by a message does not preempt the one that sent
# it, which finishes its burst (the planner's four references, say) before its consumers take its core, and every
# stage keeps its fair share of the cores. The nodes off the loop's path (they record and judge; nothing waits for
# them but the run's end) take SCHED_IDLE: they run on what the others leave and never preempt them, which a
# niceness of 10 did not achieve (docs/experiments/realtime.md).
BACKGROUND_NODES = ("recorder", "evaluator", "foxglove")
STAGE_POLICY, BACKGROUND_POLICY = "batch", "idle"


@dataclass(frozen=True)
class Process:
    """One process of the run: a node, or a container of `nodes`; `policy`: "other", "batch" or "idle"; `stage`: it
    runs pipeline stages; `respawn`: started again when it dies."""

    name: str
    argv: list[str]
    policy: str = "other"
    nodes: list[str] = field(default_factory=list)
    stage: bool = False
    respawn: bool = False


@dataclass(frozen=True)
class RunFiles:
    """Where a run writes: the summary, and beside it the evaluator's metrics, the launcher's parameters file and the
    nodes' step traces; the bag directory (None: no recording)."""

    summary: Path
    bag: Path | None = None

    def beside(self, suffix: str) -> Path:
        return self.summary.with_name(self.summary.stem + suffix)

    @property
    def metrics(self) -> Path:
        return self.beside(".metrics.json")

    @property
    def parameters(self) -> Path:
        return self.beside(".params.yaml")

    @property
    def traces(self) -> Path:
        return self.beside(".trace")


def fully_qualified(name: str) -> str:
    return "/" + name


def run_pacing(args: argparse.Namespace, scenario: Scenario) -> str:
    """The run's pacing: real time with --realtime or with links in process, else the sim's in the scenario (the
    in-process mode without links is always lockstep)."""
    if args.in_process:
        return "realtime" if args.links is not None else "lockstep"
    return "realtime" if args.realtime else scenario.pacing


def paced(checked: ScenarioCheck, pacing: str) -> dict[str, dict[str, Any]]:
    """`pacing` for every node of the graph that declares it (a node refuses a parameter it does not declare)."""
    return {fqn: {"pacing": pacing} for fqn, params in checked.nodes.items() if "pacing" in params}


def paced_in_process(pacing: str) -> dict[str, dict[str, Any]]:
    """`pacing` for every stage of an in-process run (one that does not declare it ignores it there)."""
    return {"/**": {"pacing": pacing}}


def as_params_file(sections: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Sections (key -> parameters) as a params file's content."""
    return {key: {"ros__parameters": dict(params)} for key, params in sections.items()}


def graph_parameters(args: argparse.Namespace, scenario: Scenario, checked: ScenarioCheck, files: RunFiles,
                     waited: list[str], recorded: list[str]) -> dict[str, dict[str, Any]]:
    """What the launcher gives the graph's nodes, by section (node name) -> parameters. Written as a second params
    file, which wins over the scenario's node sections (a `-p` argument would not: it applies as `/**` and loses to
    them). The run's pacing is the one the scenario was checked at. The sim waits for `waited` (every node but
    itself) and, when recording, for the recorder's subscriptions (to `recorded` alone if the scenario limits it,
    see recorded_topics)."""
    out = paced(checked, checked.pacing)
    sim: dict[str, Any] = {**out.get("/sim", {}), "wait_for_nodes": ",".join(fully_qualified(n) for n in waited),
                           "recorder": fully_qualified("recorder") if files.bag is not None else "",
                           "observer_topic": "evaluator/step_done"}
    if files.bag is not None and recorded:
        sim["recorder_topics"] = recorded
    if args.duration is not None:
        sim["duration_s"] = float(args.duration)
    out["/sim"] = sim
    out["/evaluator"] = {"output": str(files.metrics), "band_m": float(scenario.bringup.get("band_m", DEFAULT_BAND_M))}
    if files.bag is not None:
        out["/recorder"] = {"output": str(files.bag), "scenario_file": str(scenario.path.resolve())}
    if args.foxglove:
        out[fully_qualified(FOXGLOVE.name)] = {"address": args.foxglove}
    return out


def in_process_parameters(args: argparse.Namespace, scenario: Scenario) -> dict[str, dict[str, Any]]:
    """What the launcher gives the in-process mode's nodes: the run's pacing, its duration and, with
    --command-delay, the controllers' latency compensation for it (unless the scenario sets compensate_latency)."""
    out = paced_in_process(run_pacing(args, scenario))
    if args.duration is not None:
        out.setdefault("/sim", {})["duration_s"] = float(args.duration)
    if args.command_delay and "compensate_latency" not in scenario.parameters_of("/usv_1/controller"):
        out[CONTROLLERS] = {"compensate_latency": True, "command_delay_s": args.command_delay}
    return out


def recorded_topics(scenario: Scenario) -> list[str]:
    """The topics the scenario's recorder section limits it to, fully qualified as the recorder (in `/`) resolves
    them; empty when it records every topic."""
    section = scenario.parameters_of(fully_qualified("recorder"))
    for key in UNSUPPORTED_RECORDER_KEYS:
        if section.get(key):
            raise ConfigError(key, f"{scenario.path}: the launcher's recorder takes `topics` only (the sim's start "
                              f"waits for it to subscribe to what it records); `{key}` is for `hawkeye bag record`")
    names = section.get("topics") or []
    try:
        return [expand_topic_name(str(name), "recorder", "/") for name in names]
    except (ValueError, RuntimeError) as exc:
        raise ConfigError("topics", f"invalid topic name in the recorder's section: {exc}") from None


def _split_patterns(option: str) -> list[str]:
    """The non-empty comma-separated patterns of an option's value."""
    return [p.strip() for p in option.split(",") if p.strip()]


def containers(patterns: list[str], specs: list[NodeSpec]) -> list[list[NodeSpec]]:
    """The run's nodes grouped as `--container` asks: per option, the pipeline stages whose names match one of its
    comma-separated patterns (fnmatch: usv_*/controller), in start order. ValueError for a pattern that matches
    nothing, a node that is no stage (the sim, evaluator and recorder keep their own processes: the launcher
    watches them) or a node in two containers."""
    groups, taken = [], set()
    for option in patterns:
        group = []
        for pattern in _split_patterns(option):
            matched = [spec for spec in specs if fnmatch.fnmatchcase(spec.name, pattern)]
            if not matched:
                raise ValueError(f"--container {option}: {pattern!r} matches none of the nodes "
                                 f"{', '.join(spec.name for spec in specs)}")
            for spec in matched:
                if not spec.stage:
                    raise ValueError(f"--container {option}: {spec.name} is not a pipeline stage and keeps its own "
                                     "process")
                if spec.name in taken:
                    raise ValueError(f"--container {option}: {spec.name} is already in a container")
                taken.add(spec.name)
                group.append(spec)
        if group:
            groups.append(sorted(group, key=specs.index))
    return groups


def processes(args: argparse.Namespace, specs: list[NodeSpec], parameters_file: Path) -> list[Process]:
    """One process per node, but one per `--container` for the stages it holds (hawkeye_common.stage_container),
    started where its first member would be; each takes the scenario and then `parameters_file`."""
    groups = containers(args.container, specs)
    grouped = {spec.name: k for k, group in enumerate(groups) for spec in group}
    ros_args = ["--ros-args", "--params-file", str(args.config), "--params-file", str(parameters_file)]
    ros_args += ["--log-level", args.log_level] if args.log_level else []
    out = []
    for spec in specs:
        k = grouped.get(spec.name)
        if k is None:
            argv = [sys.executable, "-m", spec.module, *ros_args, "-r", f"__node:={spec.node_name}"]
            if spec.namespace != "/":
                argv += ["-r", f"__ns:={spec.namespace}"]
            policy = BACKGROUND_POLICY if spec.name in BACKGROUND_NODES else STAGE_POLICY if spec.stage else "other"
            out.append(Process(spec.name, argv, policy=policy, stage=bool(spec.stage)))
        elif groups[k][0] is spec:
            members = [f"{m.module}:{m.stage}={m.name}" for m in groups[k]]
            out.append(Process(f"container_{k + 1}", [sys.executable, "-m", "hawkeye_common.stage_container",
                                                      *members, *ros_args], policy=STAGE_POLICY,
                               nodes=[m.name for m in groups[k]], stage=True))
    return out


def _matching(procs: list[Process], pattern: str, option: str) -> list[Process]:
    """The processes with a node that matches fnmatch `pattern`; ValueError naming `option` if there is none."""
    matched = [c for c in procs if any(fnmatch.fnmatchcase(n, pattern) for n in c.nodes or [c.name])]
    if not matched:
        raise ValueError(f"{option}: {pattern!r} matches none of the nodes "
                         f"{', '.join(n for c in procs for n in c.nodes or [c.name])}")
    return matched


def with_prefixes(procs: list[Process], options: list[str]) -> list[Process]:
    """`procs`, those that `options` name started under a command, as a ROS launch file's `prefix`: each option is
    NODES=COMMAND, NODES comma-separated fnmatch patterns (a container matches if one of its nodes does), COMMAND
    a shell-quoted command line put before the node's own (`ip netns exec uav`, `valgrind`). ValueError for a
    malformed option, a pattern that matches nothing or a process that two options name."""
    prefixes: dict[str, list[str]] = {}
    for option in options:
        patterns, sep, command = option.partition("=")
        words = shlex.split(command)
        if not sep or not _split_patterns(patterns) or not words:
            raise ValueError(f"--prefix {option!r}: expected NODES=COMMAND, such as 'planner=ip netns exec uav'")
        for pattern in _split_patterns(patterns):
            for c in _matching(procs, pattern, f"--prefix {option}"):
                if c.name in prefixes:
                    raise ValueError(f"--prefix {option}: {c.name} already has a prefix")
                prefixes[c.name] = words
    return [dataclasses.replace(c, argv=[*prefixes[c.name], *c.argv]) if c.name in prefixes else c for c in procs]


def with_respawn(procs: list[Process], patterns: str | None) -> list[Process]:
    """`procs`, those that respawn marked: those with a node matching one of the comma-separated `patterns`
    (fnmatch; "*": every pipeline stage; None or empty: none). A container respawns, all its stages at once, if one
    of them matches. ValueError for a pattern that matches nothing or a node that is no stage: the sim holds the
    world, the evaluator and the recorder the run's record, none of which a new process could take up."""
    marked: set[str] = set()
    for pattern in _split_patterns(patterns or ""):
        for c in _matching(procs, pattern, "--respawn"):
            if not c.stage:
                if pattern == "*":
                    continue
                raise ValueError(f"--respawn: {c.name} is not a pipeline stage and cannot be respawned: a new "
                                 "process would not have its state")
            marked.add(c.name)
    return [dataclasses.replace(c, respawn=True) if c.name in marked else c for c in procs]


def respawn_patterns(args: argparse.Namespace) -> str | None:
    """What respawns: --respawn's nodes, none with --no-respawn, else every stage in real time and none in lockstep."""
    if args.no_respawn:
        return None
    return args.respawn if args.respawn is not None else "*" if args.realtime else None


def graph_processes(args: argparse.Namespace, specs: list[NodeSpec], files: RunFiles) -> list[Process]:
    """The processes of a graph run: grouped (--container), prefixed (--prefix), marked to respawn."""
    procs = with_prefixes(processes(args, specs, files.parameters), args.prefix)
    return with_respawn(procs, respawn_patterns(args))
