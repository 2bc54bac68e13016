"""Launcher: runs a scenario as one process per node, prefixes their log lines, records the run, writes a summary.

    python3 scripts/bringup.py [--config config/paper.yaml] [--duration S] [--realtime] [--no-record] ...
    python3 scripts/bringup.py --in-process [--config F] [--summary P] [--bag DIR] [--duration S]
        [--delay TOPICS[>NODES]=MS[~JITTER_MS] ...] [--loss TOPICS[>NODES]=PERCENT ...] [--link-seed N]

Each node is started as `python -m <module> --ros-args --params-file <scenario> -r __node:=<name> ...`; with
`--container NODES`, the pipeline stages it names run as the nodes of one process (hawkeye_common.stage_container,
like a ROS component container) instead, and `--prefix NODES=COMMAND` starts nodes under a command (a launch file's
`prefix`: `ip netns exec uav` puts them on another host, hawkeye_tools.hosts). The scenario file is an ordinary
ROS 2 params file; its `/bringup` section (ignored by the nodes) says which perception to run (`camera` or `ideal`)
and the headline band. Ctrl-C / SIGTERM are forwarded to every node, escalating to
SIGTERM (after the node has logged its Python stack) and SIGKILL for a node that does not exit. A pipeline stage
that dies is started again after `--respawn-delay` (as a ROS launch file's `respawn`, `respawn_delay`), by default
in real time only; one that dies more than `--max-restarts` times within a minute stops the run. `--in-process`
runs the same stages in this one process instead, in lockstep and without DDS (hawkeye_tools.in_process), with the
same results, or with `--delay` and `--loss` in virtual real time over links that delay and lose messages
(hawkeye_tools.links); it records only with `--bag`. Before any node starts, the scenario is checked against the graph
(hawkeye_tools.scenario_check: every section names a node, every key is a parameter of a node it names, every value
one that node takes, hull colours the detector can tell apart). `--foxglove HOST:PORT` serves the live graph to
Foxglove (hawkeye_tools.foxglove_bridge). Exit status: 0 on a complete run, 1 if a node failed, 2 on a bad scenario
file, 130 when interrupted. The summary counts each process's restarts.
"""

from __future__ import annotations

import argparse
import ctypes
import fnmatch
import functools
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from rclpy.expand_topic_name import expand_topic_name

from hawkeye_common import topics
from hawkeye_common.config import ConfigError
from hawkeye_common.dds import default_environment
from hawkeye_common.node_main import STACK_DUMP_SIGNAL
from hawkeye_common.scenario import Scenario, ScenarioError, flattened, read_scenario
from hawkeye_common.timing import TRACE_DIR_ENV
from hawkeye_eval.evaluate import DEFAULT_BAND_M
from hawkeye_tools.bag_tools import BagInfo, read_info
from hawkeye_tools.foxglove_bridge import host_port
from hawkeye_tools.links import Links
from hawkeye_tools.scenario_check import require_valid
from hawkeye_tools.scenario_nodes import FOXGLOVE, NodeSpec, scenario_nodes
from hawkeye_tools.step_timing import inputs_summary, load_traces, print_timing, timing_summary

ROOT = Path(__file__).resolve().parents[2]
EVALUATOR_TIMEOUT_S = 30.0
STACK_DUMP_WAIT_S = 0.5  # for a stuck node's stack to reach the log before it is sent SIGTERM


# Each process's Linux scheduling policy (one that needs no privileges): the sim, the world and its clock, stays
# SCHED_OTHER. The pipeline's stages take SCHED_BATCH: a stage woken by a message does not preempt the one that sent
# it, which finishes its burst (the planner's four references, say) before its consumers take its core, and every
# stage keeps its fair share of the cores. The nodes off the loop's path (they record and judge; nothing waits for
# them but the run's end) take SCHED_IDLE: they run on what the others leave and never preempt them, which a
# niceness of 10 did not achieve (docs/experiments/realtime.md).
BACKGROUND_NODES = ("recorder", "evaluator", "foxglove")
STAGE_POLICY, BACKGROUND_POLICY = "batch", "idle"
_POLICIES = {"batch": getattr(os, "SCHED_BATCH", None), "idle": getattr(os, "SCHED_IDLE", None)}
CONTROLLERS = "/**/controller"  # every USV's controller, as a params file names them
RESTART_WINDOW_S = 60.0  # wall time over which --max-restarts counts a node's deaths
# In real time, how long a controller waits for a frame's reference after its pose report before it takes it as lost
# on the radio: the reference follows the report by the planner's few milliseconds, more on a loaded machine (10 ms
# answered some lossless frames on a reference carried forward, docs/experiments/faults.md).
PARTIAL_AFTER_S = 0.02
UNSUPPORTED_RECORDER_KEYS = ("regex", "exclude_regex", "exclude_topics")
# The launcher warns that the loop ran blind when a controller answered more of its frames than this share without
# any of their inputs, or once went this long on no new input.
BLIND_WARN_SHARE = 0.05
BLIND_WARN_S = 0.25
# And how long a controller goes without sending a command before it commands blind, on the frame its clock has
# reached, as lost: a little more than the 50 ms between frames, so that a pipeline slower than a frame, whose
# answers all come late but regularly, is not interrupted by blind commands.
BLIND_AFTER_S = 0.06


@dataclass
class Child:
    """One process of the run: a node, or a container of `nodes`; `policy`: "other", "batch" or "idle";
    `respawn`: started again when it dies (RespawnPolicy)."""

    name: str
    argv: list[str]
    proc: subprocess.Popen | None = None
    reader: threading.Thread | None = None
    expected_exit: bool = False
    policy: str = "other"
    nodes: list[str] = field(default_factory=list)
    stage: bool = False
    respawn: bool = False
    restarts: int = 0
    deaths: list[float] = field(default_factory=list)  # monotonic s
    respawn_at: float | None = None  # monotonic s


@dataclass(frozen=True)
class RespawnPolicy:
    """When a dead child marked `respawn` starts again: `delay_s` after its death, unless that would be more than
    `max_restarts` restarts within `window_s` (then the run stops)."""

    delay_s: float = 0.5
    max_restarts: int = 3
    window_s: float = RESTART_WINDOW_S


def _child_setup(policy: str) -> None:
    """In the child before exec: get SIGTERM if the launcher dies, even by SIGKILL (Linux prctl
    PR_SET_PDEATHSIG), so that no node outlives it and keeps publishing into a later run's graph; and take its
    scheduling policy (inherited across exec and by every thread the node starts)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        pass
    if policy == "other":
        return
    try:
        os.sched_setscheduler(0, _POLICIES[policy], os.sched_param(0))
    except (AttributeError, TypeError, OSError):  # a system without the policy
        if policy == BACKGROUND_POLICY:
            os.nice(10)


def _pump(child: Child, width: int) -> None:
    assert child.proc is not None and child.proc.stdout is not None
    prefix = f"[{child.name}]".ljust(width)
    for line in child.proc.stdout:
        sys.stdout.write(f"{prefix} {line}")
        sys.stdout.flush()


def fully_qualified(child_name: str) -> str:
    return "/" + child_name


def overrides(args: argparse.Namespace, scenario: Scenario, metrics_path: Path, bag_dir: Path | None,
              nodes: list[str], recorded: list[str]) -> dict:
    """Per-node parameters the command line sets; written as a second params file, which wins over the scenario's
    node sections (a `-p` argument would not: it applies as `/**` and loses to them). `nodes` are the run's
    nodes other than the sim, which waits for all of them (and for the recorder's subscriptions, to `recorded`
    alone if the scenario limits it, see recorded_topics)."""
    sim: dict = {"wait_for_nodes": ",".join(fully_qualified(n) for n in nodes),
                 "recorder": fully_qualified("recorder") if bag_dir is not None else "",
                 "observer_topic": "evaluator/step_done"}
    if bag_dir is not None and recorded:
        sim["recorder_topics"] = recorded
    if args.duration is not None:
        sim["duration_s"] = float(args.duration)
    if args.realtime:
        sim["pacing"] = "realtime"
    out = {"/evaluator": {"output": str(metrics_path),
                          "band_m": float(scenario.bringup.get("band_m", DEFAULT_BAND_M))},
           "/sim": sim}
    if bag_dir is not None:
        out["/recorder"] = {"output": str(bag_dir), "scenario_file": str(scenario.path.resolve())}
    if args.foxglove:
        out[fully_qualified(FOXGLOVE.name)] = {"address": args.foxglove}
    latency = controller_latency(args, scenario)
    if latency:
        out[CONTROLLERS] = latency
    if args.realtime:
        out.update(radio_links(scenario))
    return {name: {"ros__parameters": params} for name, params in out.items()}


def radio_links(scenario: Scenario, qos: bool = True) -> dict:
    """What the launcher sets on each controller (by its fully qualified name) in real time for the UAV-boat radio,
    which may lose or delay what it carries: its subscriptions to its pose report and reference best effort (a
    reliable stream holds every later frame back until a lost one is sent again; not with `qos` False, for the
    in-process mode, which has no DDS), `partial_after_s` (a frame with one of the two lost is answered without it,
    and again with it if it comes late, hawkeye_control.controller.LatencyConfig) and `blind_after_s` (a frame of
    which nothing came). The publishers stay reliable: the recorder and the evaluator, on links that lose nothing,
    get every message. Not what the scenario sets itself (those keys, or `qos_overrides` of the topic)."""
    chosen = {name.split(".")[1] for section in scenario.data.values() if isinstance(section, dict)
              for name in flattened(section.get("ros__parameters") or {}) if name.startswith("qos_overrides.")}
    out = {}
    for i in range(1, scenario.n_usv + 1):
        name = f"/{topics.usv_name(i)}/controller"
        own = scenario.parameters_of(name)
        params: dict = {key: value for key, value in (("partial_after_s", PARTIAL_AFTER_S),
                                                      ("blind_after_s", BLIND_AFTER_S)) if key not in own}
        fresh = {topic: {"subscription": {"reliability": "best_effort"}}
                 for topic in ("/" + topics.pose(i), "/" + topics.reference(i)) if topic not in chosen}
        if fresh and qos:
            params["qos_overrides"] = fresh
        if params:
            out[name] = params
    return out


def realtime_overrides(scenario: Scenario) -> dict:
    """The controllers' parameters of real time for the in-process mode over delayed or lossy links: the latency
    compensation and the radio's (radio_links without the QoS), as overrides (section -> parameters)."""
    out = {name: dict(params) for name, params in radio_links(scenario, qos=False).items()}
    if "compensate_latency" not in scenario.parameters_of("/usv_1/controller"):
        out[CONTROLLERS] = {"compensate_latency": True}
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


def controller_latency(args: argparse.Namespace, scenario: Scenario) -> dict:
    """What the launcher sets on the controllers about latency: in real time and with --command-delay a command
    reaches its hull after its frame, so they compensate (hawkeye_control.controller.LatencyConfig), in process
    for the whole delay (no frame ages there), unless the scenario sets `compensate_latency` itself."""
    if not (args.realtime or args.command_delay) or "compensate_latency" in scenario.parameters_of(
            "/usv_1/controller"):
        return {}
    return {"compensate_latency": True, **({"command_delay_s": args.command_delay} if args.command_delay else {})}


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


def build_children(args: argparse.Namespace, specs: list[NodeSpec], overrides_file: Path) -> list[Child]:
    """One process per node, but one per `--container` for the stages it holds (hawkeye_common.stage_container),
    started where its first member would be."""
    groups = containers(args.container, specs)
    grouped = {spec.name: k for k, group in enumerate(groups) for spec in group}
    ros_args = ["--ros-args", "--params-file", str(args.config), "--params-file", str(overrides_file)]
    ros_args += ["--log-level", args.log_level] if args.log_level else []
    children = []
    for spec in specs:
        k = grouped.get(spec.name)
        if k is None:
            argv = [sys.executable, "-m", spec.module, *ros_args, "-r", f"__node:={spec.node_name}"]
            if spec.namespace != "/":
                argv += ["-r", f"__ns:={spec.namespace}"]
            policy = BACKGROUND_POLICY if spec.name in BACKGROUND_NODES else STAGE_POLICY if spec.stage else "other"
            children.append(Child(spec.name, argv, policy=policy, stage=bool(spec.stage)))
        elif groups[k][0] is spec:
            members = [f"{m.module}:{m.stage}={m.name}" for m in groups[k]]
            children.append(Child(f"container_{k + 1}", [sys.executable, "-m", "hawkeye_common.stage_container",
                                                         *members, *ros_args], policy=STAGE_POLICY,
                                  nodes=[m.name for m in groups[k]], stage=True))
    return children


def _matching(children: list[Child], pattern: str, option: str) -> list[Child]:
    """The children with a node that matches fnmatch `pattern`; ValueError naming `option` if there is none."""
    matched = [c for c in children if any(fnmatch.fnmatchcase(n, pattern) for n in c.nodes or [c.name])]
    if not matched:
        raise ValueError(f"{option}: {pattern!r} matches none of the nodes "
                         f"{', '.join(n for c in children for n in c.nodes or [c.name])}")
    return matched


def apply_prefixes(children: list[Child], options: list[str]) -> None:
    """Start the children that `options` name under a command, as a ROS launch file's `prefix`: each option is
    NODES=COMMAND, NODES comma-separated fnmatch patterns (a container matches if one of its nodes does), COMMAND
    a shell-quoted command line put before the node's own (`ip netns exec uav`, `valgrind`). ValueError for a
    malformed option, a pattern that matches nothing or a child that two options name."""
    prefixed: set[str] = set()
    for option in options:
        patterns, sep, command = option.partition("=")
        words = shlex.split(command)
        if not sep or not _split_patterns(patterns) or not words:
            raise ValueError(f"--prefix {option!r}: expected NODES=COMMAND, such as 'planner=ip netns exec uav'")
        for pattern in _split_patterns(patterns):
            for c in _matching(children, pattern, f"--prefix {option}"):
                if c.name in prefixed:
                    raise ValueError(f"--prefix {option}: {c.name} already has a prefix")
                prefixed.add(c.name)
                c.argv = [*words, *c.argv]


def mark_respawn(children: list[Child], patterns: str | None) -> None:
    """Mark the children that respawn: those with a node matching one of the comma-separated `patterns` (fnmatch;
    "*": every pipeline stage; None or empty: none). A container respawns, all its stages at once, if one of them
    matches. ValueError for a pattern that matches nothing or a node that is no stage: the sim holds the world,
    the evaluator and the recorder the run's record, none of which a new process could take up."""
    for pattern in _split_patterns(patterns or ""):
        for c in _matching(children, pattern, "--respawn"):
            if not c.stage:
                if pattern == "*":
                    continue
                raise ValueError(f"--respawn: {c.name} is not a pipeline stage and cannot be respawned: a new "
                                 "process would not have its state")
            c.respawn = True


def _exit_status(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with code {code}"


class Launcher:
    def __init__(self, children: list[Child], respawn: RespawnPolicy | None = None) -> None:
        self.children = children
        self.respawn = respawn or RespawnPolicy()
        self.interrupted = False
        self._env: dict[str, str] = {}
        self._width = 0

    def start(self, env: dict[str, str]) -> None:
        self._env = env
        self._width = max(len(c.name) for c in self.children) + 2
        for c in self.children:
            self._spawn(c)

    def _spawn(self, c: Child) -> None:
        c.proc = subprocess.Popen(c.argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                  bufsize=1, env=self._env, start_new_session=True,
                                  preexec_fn=functools.partial(_child_setup, c.policy))
        c.reader = threading.Thread(target=_pump, args=(c, self._width), daemon=True)
        c.reader.start()

    def child(self, name: str) -> Child:
        return next(c for c in self.children if c.name == name)

    def supervise(self, now: float) -> str | None:
        """Restart the dead children that respawn, once their delay is over; None, or why the run must stop: a
        child that died and does not respawn, or that died more than max_restarts times within the window."""
        policy = self.respawn
        for c in self.children:
            if c.respawn_at is not None:
                if now >= c.respawn_at:
                    c.respawn_at = None
                    c.restarts += 1
                    self._spawn(c)
                    print(f"[bringup] {c.name} restarted (pid {c.proc.pid}), restart {c.restarts}", flush=True)
                continue
            if c.proc is None or c.proc.poll() is None or c.expected_exit:
                continue
            status = _exit_status(c.proc.returncode)
            if not c.respawn:
                return f"{c.name} {status}"
            c.deaths = [t for t in c.deaths if now - t <= policy.window_s] + [now]
            if len(c.deaths) > policy.max_restarts:
                return (f"{c.name} {status}: {len(c.deaths)} deaths within {policy.window_s:g} s, more than "
                        f"--max-restarts {policy.max_restarts}: not restarting it again")
            c.respawn_at = now + policy.delay_s
            print(f"[bringup] {c.name} {status}; restarting it in {policy.delay_s:g} s", flush=True)
        return None

    def stop(self, grace_s: float = 10.0) -> None:
        """Stop every child; the recorder last, so that it takes in the others' final messages and reports."""
        for c in self.children:
            c.respawn_at = None
        last = [c for c in self.children if c.name == "recorder"]
        self._stop([c for c in self.children if c not in last], grace_s)
        self._stop(last, grace_s)
        for c in self.children:
            if c.reader is not None:
                c.reader.join(timeout=1.0)

    @staticmethod
    def _stop(children: list[Child], grace_s: float) -> None:
        """SIGINT the running ones, then SIGTERM, then SIGKILL, each after a grace period."""
        for sig, wait in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            running = [c for c in children if c.proc is not None and c.proc.poll() is None]
            if not running:
                break
            names = ", ".join(c.name for c in running)
            if sig == signal.SIGTERM:
                print(f"[bringup] {names} still running {grace_s:g} s after SIGINT; where each is stuck:", flush=True)
                Launcher._signal(running, STACK_DUMP_SIGNAL)
                time.sleep(STACK_DUMP_WAIT_S)
            if sig != signal.SIGINT:
                print(f"[bringup] {names} still running: sending {signal.Signals(sig).name}", flush=True)
            for c in running:
                c.expected_exit = True
            Launcher._signal(running, sig)
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(c.proc.poll() is None for c in running):
                time.sleep(0.05)

    @staticmethod
    def _signal(children: list[Child], sig: int) -> None:
        for c in children:
            try:
                c.proc.send_signal(sig)
            except ProcessLookupError:
                pass


# Summary keys of where and how long a run ran, not what it computed: they differ between any two runs.
RUN_KEYS = frozenset({"wall_time_s", "real_time_factor", "bag", "recording", "scenario", "mode", "timing",
                      "inputs", "links"})


def metric_differences(a: dict, b: dict, ignored: Collection[str] = ()) -> dict[str, tuple]:
    """The keys outside RUN_KEYS and `ignored` on which two runs' summaries differ: key -> (a's, b's)."""
    keys = (a.keys() | b.keys()) - RUN_KEYS - set(ignored)
    return {k: (a.get(k), b.get(k)) for k in sorted(keys) if a.get(k) != b.get(k)}


def finish_summary(metrics: dict, wall_s: float, bag_dir: Path | None, config: Path, mode: str,
                   timing: dict | None = None, recorded: Collection[str] = (),
                   restarts: Mapping[str, int] | None = None, restarted_nodes: Collection[str] = (),
                   inputs: dict | None = None, links: dict | None = None) -> dict:
    """The run's summary: the evaluator's metrics, the run's wall time (start-up and shut-down included), the
    real-time factor while stepping, the bag and how complete it is (on the `recorded` topics if the scenario limits
    the recorder; not on those published by one of `restarted_nodes`, fully qualified: a killed process leaves no
    count), the scenario, the mode ("graph" or "in_process"), the restarts of each process that respawns
    (`restarts`: name -> count), where the time went (hawkeye_tools.step_timing; None in process: no per-node
    traces), what each node did with its inputs (`inputs`, step_timing.inputs_summary's form; None in process in
    lockstep, where every stage steps every frame whole) and the links of an in-process run (`links`,
    hawkeye_tools.links.Links.describe)."""
    summary = dict(metrics)
    summary["wall_time_s"] = round(wall_s, 3)
    # Simulated seconds per wall second while the sim was stepping (from its first step to its last).
    summary["real_time_factor"] = round(summary["sim_time_s"] / summary.pop("stepping_wall_time_s"), 3)
    summary["bag"] = str(bag_dir) if bag_dir is not None else None
    if bag_dir is not None:
        summary["recording"] = recording_summary(read_info(bag_dir), recorded, restarted_nodes)
    summary["scenario"] = str(config)
    summary["mode"] = mode
    summary["restarts"] = dict(restarts or {})
    summary["timing"] = timing
    summary["inputs"] = inputs
    if links is not None:
        summary["links"] = links
    return summary


def report(summary: dict, summary_path: Path) -> None:
    if summary["timing"]:
        print_timing(summary["timing"])
    if summary.get("inputs"):
        print_inputs(summary["inputs"])
    print_table(summary)
    if summary["bag"] is not None:
        print_recording(summary["recording"])
    print(f"[bringup] summary written to {summary_path}", flush=True)


def recording_summary(info: BagInfo, only: Collection[str] = (), restarted_nodes: Collection[str] = ()) -> dict:
    """Recorded against published messages per topic; `complete` when equal on every topic a node reported (of
    `only`, the topics the recorder was limited to, if given), except those a restarted node (of `restarted_nodes`,
    fully qualified) published: its killed process never reported what it had published."""
    recorded = {t.name: t.count for t in info.topics}
    uncounted = {t for node in restarted_nodes for t in info.published_by.get(node, {})}
    published = {t: n for t, n in info.published.items() if (not only or t in only) and t not in uncounted}
    return {
        "messages": info.message_count,
        "complete": bool(published) and not info.incomplete().keys() & published.keys(),
        "topics": {topic: {"recorded": recorded.get(topic, 0), "published": published.get(topic)}
                   for topic in sorted(recorded.keys() | published.keys())},
    }


def print_recording(rec: dict) -> None:
    counted = {t: c for t, c in rec["topics"].items() if c["published"] is not None}
    uncounted = sorted(set(rec["topics"]) - set(counted))
    if rec["complete"]:
        print(f"[bringup] bag: {rec['messages']} messages; recorded = published on all {len(counted)} topics the "
              f"nodes report" + (f" (not counted: {', '.join(uncounted)})" if uncounted else ""), flush=True)
        return
    lost = ", ".join(f"{t} {c['recorded']}/{c['published']}" for t, c in counted.items()
                     if c["recorded"] != c["published"])
    print(f"[bringup] WARNING: the bag lacks messages (recorded/published): {lost or 'no publisher reports'}",
          flush=True)


def blind_running(inputs: dict) -> list[str]:
    """The nodes that ran blind (BLIND_WARN_SHARE, BLIND_WARN_S), each as a phrase for the launcher's warning."""
    out = []
    for node, what in inputs.items():
        answers = what.get("answers") or {}
        frames, blind, longest = answers.get("frames", 0), answers.get("blind", 0), answers.get("longest_blind_s", 0.0)
        if frames and (blind > BLIND_WARN_SHARE * frames or longest >= BLIND_WARN_S):
            out.append(f"{node} answered {blind} of {frames} frames blind ({100.0 * blind / frames:.0f} %), the "
                       f"longest stretch {longest:.2f} s")
    return out


def print_inputs(inputs: dict) -> None:
    """Per node, how its frames were answered and what it refused; a warning when the loop ran blind."""
    print("[bringup] inputs (frames: whole / in part / again, late / blind, the longest blind stretch; refused)")
    for node, what in inputs.items():
        answers, refused = what.get("answers") or {}, what.get("refused") or {}
        line = f"  {node:22s}"
        if answers.get("frames") or answers.get("whole"):
            line += (f" {answers['frames']:6d}: {answers['whole']} / {answers['partial']} / {answers['corrected']} / "
                     f"{answers['blind']}, {answers['longest_blind_s']:.2f} s;")
        elif not refused:
            continue
        worst = max(refused.items(), key=lambda item: item[1], default=None)
        line += f" refused {sum(refused.values())}" + (f" (most: {worst[0]}, {worst[1]})" if worst else "")
        print(line)
    blind = blind_running(inputs)
    if blind:
        print(f"[bringup] WARNING: the loop ran blind: {'; '.join(blind)}", flush=True)


def print_table(summary: dict) -> None:
    rows = [
        ("convergence time (band %g m)" % summary["band_m"], summary["convergence_time_s"], "s"),
        *[(f"  at +/-{band} m", t, "s") for band, t in summary["convergence_times_s"].items()],
        ("physical bound", summary["physical_bound_s"], "s"),
        ("max |error| after convergence", summary["max_abs_error_after_convergence_m"], "m"),
        ("steady-state max |error| (last 20 s)", summary["steady_state_max_error_m"], "m"),
        ("min separation", summary["min_separation_m"], "m"),
        ("every USV tracked to the end", {True: "yes", False: "no"}.get(summary.get("tracked_to_end")), ""),
        ("saturated commands", summary["saturation_fraction"], ""),
        ("perception RMS error", summary["perception_rms_error_m"], "m"),
        ("heading RMS error", summary["heading_rms_error_rad"], "rad"),
        ("stale commands", summary["stale_commands"], ""),
        ("restarts", ", ".join(f"{name} {n}" for name, n in summary["restarts"].items() if n) or "none", ""),
        ("sim time / wall time of the run", f"{summary['sim_time_s']:.2f} / {summary['wall_time_s']:.2f}", "s"),
        ("real-time factor while stepping", summary["real_time_factor"], ""),
    ]
    print("[bringup] summary")
    for label, value, unit in rows:
        text = "n/a" if value is None else (f"{value:.4g}" if isinstance(value, float) else str(value))
        print(f"  {label:<40} {text} {unit}".rstrip())


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="bringup", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper.yaml", help="scenario params file")
    p.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's sim duration_s)")
    p.add_argument("--realtime", action="store_true", help="pace the sim by the wall clock instead of lockstep")
    p.add_argument("--no-record", action="store_true", help="do not record an MCAP bag")
    p.add_argument("--bag", type=Path, help="bag directory (default results/<scenario>/bag, replaced each run)")
    p.add_argument("--summary", type=Path, help="summary JSON (default results/<scenario>/summary.json)")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the run's nodes")
    p.add_argument("--log-level", choices=["debug", "info", "warn", "error"], help="log level of every node")
    p.add_argument("--container", action="append", default=[], metavar="NODES",
                   help="run these pipeline stages (comma-separated names or patterns, e.g. "
                        "'camera,detector,planner' or 'usv_*/controller') as nodes of one process; repeatable "
                        "(default: one process per node)")
    p.add_argument("--prefix", action="append", default=[], metavar="NODES=COMMAND",
                   help="start these nodes (comma-separated names or patterns) under COMMAND, as a launch file's "
                        "prefix: 'usv_*/controller=ip netns exec boat'; repeatable")
    p.add_argument("--respawn", nargs="?", const="*", metavar="NODES",
                   help="start these pipeline stages again when they die (comma-separated names or patterns; "
                        "without NODES: every stage); default: every stage in real time, none in lockstep")
    p.add_argument("--no-respawn", action="store_true", help="restart no node: the first death stops the run")
    p.add_argument("--respawn-delay", type=float, default=RespawnPolicy.delay_s, metavar="S",
                   help="seconds between a node's death and its restart (default %(default)s)")
    p.add_argument("--max-restarts", type=int, default=RespawnPolicy.max_restarts, metavar="N",
                   help=f"a node that dies more than N times within {RESTART_WINDOW_S:g} s stops the run "
                        "(default %(default)s)")
    p.add_argument("--foxglove", metavar="HOST:PORT",
                   help="serve the live graph to Foxglove over WebSocket (hawkeye_tools.foxglove_bridge), e.g. "
                        "127.0.0.1:8765; connect Foxglove to ws://HOST:PORT")
    p.add_argument("--in-process", action="store_true",
                   help="run every stage in this process, in lockstep and without DDS (records only with --bag)")
    p.add_argument("--command-delay", type=float, default=0.0, metavar="S",
                   help="with --in-process: every command reaches its hull S seconds after its frame (at most 1 s; "
                        "beyond a step, several are on their way at once), as in real time")
    p.add_argument("--delay", action="append", default=[], metavar="TOPICS[>NODES]=MS[~JITTER_MS]",
                   help="with --in-process: run in virtual real time, the messages of these topics (to these nodes) "
                        "MS +/- JITTER_MS late (hawkeye_tools.links), e.g. '/usv_*/pose>/usv_*/controller=100~25'; "
                        "repeatable")
    p.add_argument("--loss", action="append", default=[], metavar="TOPICS[>NODES]=PERCENT",
                   help="with --in-process: ... and lost with this probability; repeatable")
    p.add_argument("--link-seed", type=int, default=0, metavar="N", help="the seed of the delays' and losses' draws")
    args = p.parse_args(argv)
    if args.duration is not None and not args.duration > 0:
        p.error("--duration must be > 0")
    if args.in_process and args.realtime:
        p.error("--in-process runs in lockstep; --realtime needs the graph")
    if args.in_process and args.container:
        p.error("--in-process runs every stage in this process already; --container is for the graph")
    if args.in_process and args.domain_id is not None:
        p.error("--in-process uses no DDS domain")
    if args.respawn is not None and args.no_respawn:
        p.error("--respawn and --no-respawn exclude each other")
    if args.in_process and args.prefix:
        p.error("--in-process starts no node processes to prefix")
    if args.in_process and args.foxglove:
        p.error("--in-process has no graph to serve; --foxglove is for the graph")
    if args.foxglove:
        try:
            host_port(args.foxglove)
        except ValueError as exc:
            p.error(f"--foxglove {exc}")
    if args.in_process and args.respawn is not None:
        p.error("--in-process runs no processes to respawn")
    if not args.respawn_delay >= 0.0:
        p.error("--respawn-delay must be >= 0")
    if args.max_restarts < 0:
        p.error("--max-restarts must be >= 0")
    if args.command_delay and not args.in_process:
        p.error("--command-delay needs --in-process (in the graph, commands arrive when they arrive)")
    if (args.delay or args.loss) and not args.in_process:
        p.error("--delay and --loss need --in-process (the graph's links delay and lose what they do)")
    if (args.delay or args.loss) and args.command_delay:
        p.error("--command-delay is a --delay of '/usv_*/cmd_vel>/sim' when there are links")
    try:
        args.links = Links.parse(args.delay, args.loss, args.link_seed) if args.delay or args.loss else None
    except ValueError as exc:
        p.error(f"--{exc}")
    if not args.command_delay >= 0.0:
        p.error("--command-delay must be >= 0")
    return args


def in_process(args: argparse.Namespace, scenario: Scenario, summary_path: Path, bag_dir: Path | None,
               recorded: list[str]) -> int:
    """The scenario in this process (hawkeye_tools.in_process): in lockstep the same summary as the graph's; over
    --delay and --loss links in virtual real time, with the controllers' real-time settings."""
    from hawkeye_tools.in_process import InProcessError, InProcessGraph

    overrides = {} if args.duration is None else {"/sim": {"duration_s": float(args.duration)}}
    latency = controller_latency(args, scenario)
    if latency:
        overrides[CONTROLLERS] = latency
    if args.links is not None:
        overrides.update(realtime_overrides(scenario))
    how = "in lockstep" if args.links is None else f"in virtual real time over links {args.links.describe()}"
    print(f"[bringup] scenario {args.config.name}, in process, {how}", flush=True)
    t0 = time.monotonic()
    try:
        try:
            graph = InProcessGraph(args.config, overrides, bag_dir, log_level=args.log_level,
                                   command_delay_s=args.command_delay, links=args.links)
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            print(f"[bringup] --command-delay: {exc}", file=sys.stderr)
            return 2
        result = graph.run()
    except ConfigError as exc:
        print(f"[bringup] configuration error in {args.config}: {exc}", file=sys.stderr)
        return 2
    except InProcessError as exc:
        print(f"[bringup] FAILED: {exc}", file=sys.stderr, flush=True)
        return 1
    summary = finish_summary(result.metrics, time.monotonic() - t0, bag_dir, args.config, "in_process",
                             recorded=recorded, inputs=result.inputs,
                             links=None if args.links is None else args.links.describe())
    summary_path.parent.mkdir(parents=True, exist_ok=True)
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    report(summary, summary_path)
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.config = args.config.resolve()
    try:
        scenario = read_scenario(args.config)
        require_valid(scenario)
        recorded = recorded_topics(scenario)
    except ScenarioError as exc:
        print("\n".join(f"[bringup] {line}" for line in str(exc).splitlines()), file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f"[bringup] configuration error in {args.config}: {exc}", file=sys.stderr)
        return 2
    run_dir = ROOT / "results" / args.config.stem
    summary_path = (args.summary or run_dir / "summary.json").resolve()
    metrics_path = summary_path.with_name(summary_path.stem + ".metrics.json")
    bag_dir = None
    if not (args.no_record or (args.in_process and args.bag is None)):
        bag_dir = (args.bag or run_dir / "bag").resolve()
        if args.bag is None and bag_dir.exists():
            shutil.rmtree(bag_dir)  # the default location holds only the previous run of this scenario
        elif bag_dir.exists() and any(bag_dir.iterdir()):
            print(f"[bringup] bag directory {bag_dir} exists and is not empty", file=sys.stderr)
            return 2
        bag_dir.parent.mkdir(parents=True, exist_ok=True)
    if args.in_process:
        return in_process(args, scenario, summary_path, bag_dir, recorded)
    metrics_path.parent.mkdir(parents=True, exist_ok=True)
    metrics_path.unlink(missing_ok=True)

    env = dict(default_environment(dict(os.environ)))
    env["PYTHONUNBUFFERED"] = "1"
    trace_dir = summary_path.with_name(summary_path.stem + ".trace")
    shutil.rmtree(trace_dir, ignore_errors=True)
    env[TRACE_DIR_ENV] = str(trace_dir)
    if args.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    overrides_file = summary_path.with_name(summary_path.stem + ".overrides.yaml")
    specs = scenario_nodes(scenario.perception, scenario.n_usv, bag_dir is not None)
    waited = [spec.name for spec in specs if spec.name != "sim"]
    specs += [FOXGLOVE] if args.foxglove else []
    try:
        children = build_children(args, specs, overrides_file)
        apply_prefixes(children, args.prefix)
        mark_respawn(children, None if args.no_respawn else args.respawn if args.respawn is not None
                     else "*" if args.realtime else None)
    except ValueError as exc:
        print(f"[bringup] {exc}", file=sys.stderr)
        return 2
    overrides_file.write_text(yaml.safe_dump(overrides(args, scenario, metrics_path, bag_dir, waited, recorded)))
    launcher = Launcher(children, RespawnPolicy(args.respawn_delay, args.max_restarts))

    def on_signal(signum, _frame) -> None:
        launcher.interrupted = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    described = [f"{c.name} ({', '.join(c.nodes)})" if c.nodes else c.name for c in children]
    print(f"[bringup] scenario {args.config.name}: {', '.join(described)}", flush=True)
    respawned = [c.name for c in children if c.respawn]
    if respawned:
        print(f"[bringup] restarted when they die (after {args.respawn_delay:g} s, at most {args.max_restarts} "
              f"times in {RESTART_WINDOW_S:g} s): {', '.join(respawned)}", flush=True)
    t0 = time.monotonic()
    launcher.start(env)
    sim, evaluator = launcher.child("sim"), launcher.child("evaluator")
    sim.expected_exit = evaluator.expected_exit = True
    failed: str | None = None
    sim_done_at: float | None = None
    while not launcher.interrupted:
        time.sleep(0.05)
        failed = launcher.supervise(time.monotonic())
        if failed:
            break
        if sim.proc.poll() not in (None, 0):
            failed = f"sim failed with code {sim.proc.returncode}"
            break
        if sim_done_at is None and sim.proc.poll() == 0:
            sim_done_at = time.monotonic()
        if sim_done_at is not None and time.monotonic() - sim_done_at > EVALUATOR_TIMEOUT_S:
            failed = f"evaluator did not finish within {EVALUATOR_TIMEOUT_S:g} s after the sim"
            break
        if evaluator.proc.poll() is not None:
            if evaluator.proc.returncode != 0:
                failed = f"evaluator failed with code {evaluator.proc.returncode}"
            break
    wall = time.monotonic() - t0
    launcher.stop()
    if launcher.interrupted:
        print("[bringup] interrupted: all nodes stopped", flush=True)
        return 130
    if failed:
        print(f"[bringup] FAILED: {failed}", file=sys.stderr, flush=True)
        return 1
    recorder = next((c for c in children if c.name == "recorder"), None)
    if recorder is not None and recorder.proc.returncode != 0:
        print(f"[bringup] FAILED: recorder exited with code {recorder.proc.returncode}", file=sys.stderr)
        return 1
    traces = load_traces(trace_dir)
    summary = finish_summary(json.loads(metrics_path.read_text()), wall, bag_dir, args.config, "graph",
                             timing_summary(traces), recorded, {c.name: c.restarts for c in children if c.respawn},
                             [fully_qualified(n) for c in children if c.restarts for n in c.nodes or [c.name]],
                             inputs_summary(traces))
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    metrics_path.unlink()
    overrides_file.unlink()
    report(summary, summary_path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
