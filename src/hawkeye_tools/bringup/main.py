"""`python3 scripts/bringup.py`: check the scenario, plan the run, run it (as processes, or in this one), summarise."""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import sys
import time

import yaml

from hawkeye_common.config import ConfigError
from hawkeye_common.dds import default_environment
from hawkeye_common.scenario import Scenario, ScenarioError, read_scenario
from hawkeye_common.timing import TRACE_DIR_ENV
from hawkeye_eval.step_timing import inputs_summary, load_traces, timing_summary
from hawkeye_eval.summary import finish_summary, recording_summary, report
from hawkeye_tools.bag_info import read_info
from hawkeye_tools.bringup import plan
from hawkeye_tools.bringup.args import parse_args
from hawkeye_tools.bringup.supervisor import RESTART_WINDOW_S, Child, Launcher, RespawnPolicy, watch
from hawkeye_tools.scenario_check import ScenarioCheck, require_valid
from hawkeye_tools.scenario_nodes import FOXGLOVE, scenario_nodes


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    args.config = args.config.resolve()
    try:
        scenario = read_scenario(args.config)
        checked = require_valid(scenario, plan.run_pacing(args, scenario))
        recorded = plan.recorded_topics(scenario)
    except ScenarioError as exc:
        print("\n".join(f"[bringup] {line}" for line in str(exc).splitlines()), file=sys.stderr)
        return 2
    except ConfigError as exc:
        print(f"[bringup] configuration error in {args.config}: {exc}", file=sys.stderr)
        return 2
    files = _files(args)
    if files is None:
        return 2
    run = _in_process if args.in_process else _graph
    return run(args, scenario, checked, files, recorded)


def _files(args: argparse.Namespace) -> plan.RunFiles | None:
    """Where the run writes (its directories made, the default bag directory's previous run removed); None, said
    why, when the bag directory given holds something."""
    run_dir = plan.ROOT / "results" / args.config.stem
    summary = (args.summary or run_dir / "summary.json").resolve()
    summary.parent.mkdir(parents=True, exist_ok=True)
    if args.no_record or (args.in_process and args.bag is None):
        return plan.RunFiles(summary)
    bag = (args.bag or run_dir / "bag").resolve()
    if args.bag is None and bag.exists():
        shutil.rmtree(bag)  # the default location holds only the previous run of this scenario
    elif bag.exists() and any(bag.iterdir()):
        print(f"[bringup] bag directory {bag} exists and is not empty", file=sys.stderr)
        return None
    bag.parent.mkdir(parents=True, exist_ok=True)
    return plan.RunFiles(summary, bag)


def _write_parameters(files: plan.RunFiles, sections: dict) -> None:
    files.parameters.write_text(
        "# The parameters the launcher gave this run's nodes beyond the scenario's (a second params file, which wins "
        "over it).\n" + yaml.safe_dump(plan.as_params_file(sections)))
    print(f"[bringup] the launcher's parameters: {files.parameters}", flush=True)


def _graph(args: argparse.Namespace, scenario: Scenario, checked: ScenarioCheck, files: plan.RunFiles,
           recorded: list[str]) -> int:
    """The scenario as one process per node (or per container); the summary from the evaluator's metrics."""
    specs = scenario_nodes(scenario.perception, scenario.n_usv, files.bag is not None)
    waited = [spec.name for spec in specs if spec.name != "sim"]
    specs += [FOXGLOVE] if args.foxglove else []
    try:
        children = [Child.of(p) for p in plan.graph_processes(args, specs, files)]
    except ValueError as exc:
        print(f"[bringup] {exc}", file=sys.stderr)
        return 2
    files.metrics.unlink(missing_ok=True)
    shutil.rmtree(files.traces, ignore_errors=True)
    _write_parameters(files, plan.graph_parameters(args, scenario, checked, files, waited, recorded))
    launcher = Launcher(children, RespawnPolicy(args.respawn_delay, args.max_restarts))
    _say_processes(args, children)
    t0 = time.monotonic()
    failed = _run(launcher, _environment(args, files))
    wall = time.monotonic() - t0
    if launcher.interrupted:
        print("[bringup] interrupted: all nodes stopped", flush=True)
        return 130
    recorder = next((c for c in children if c.name == "recorder"), None)
    if not failed and recorder is not None and recorder.proc.returncode != 0:
        failed = f"recorder exited with code {recorder.proc.returncode}"
    if failed:
        print(f"[bringup] FAILED: {failed}", file=sys.stderr, flush=True)
        return 1
    traces = load_traces(files.traces)
    restarted = [plan.fully_qualified(n) for c in children if c.restarts for n in c.nodes or [c.name]]
    recording = None if files.bag is None else recording_summary(read_info(files.bag), recorded, restarted)
    summary = finish_summary(json.loads(files.metrics.read_text()), wall, args.config, "graph", bag=files.bag,
                             recording=recording, parameters=files.parameters, timing=timing_summary(traces),
                             restarts={c.name: c.restarts for c in children if c.respawn},
                             inputs=inputs_summary(traces))
    files.summary.write_text(json.dumps(summary, indent=2) + "\n")
    files.metrics.unlink()
    report(summary, files.summary)
    return 0


def _environment(args: argparse.Namespace, files: plan.RunFiles) -> dict[str, str]:
    env = dict(default_environment(dict(os.environ)))
    env["PYTHONUNBUFFERED"] = "1"
    env[TRACE_DIR_ENV] = str(files.traces)
    if args.domain_id is not None:
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    return env


def _say_processes(args: argparse.Namespace, children: list[Child]) -> None:
    described = [f"{c.name} ({', '.join(c.nodes)})" if c.nodes else c.name for c in children]
    print(f"[bringup] scenario {args.config.name}: {', '.join(described)}", flush=True)
    respawned = [c.name for c in children if c.respawn]
    if respawned:
        print(f"[bringup] restarted when they die (after {args.respawn_delay:g} s, at most {args.max_restarts} "
              f"times in {RESTART_WINDOW_S:g} s): {', '.join(respawned)}", flush=True)


def _run(launcher: Launcher, env: dict[str, str]) -> str | None:
    """Start the processes, watch them to the run's end (Ctrl-C and SIGTERM interrupt it), stop them all."""

    def on_signal(_signum: int, _frame: object) -> None:
        launcher.interrupted = True

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    launcher.start(env)
    try:
        return watch(launcher)
    finally:
        launcher.stop()


def _in_process(args: argparse.Namespace, scenario: Scenario, checked: ScenarioCheck, files: plan.RunFiles,
                recorded: list[str]) -> int:
    """The scenario in this process (hawkeye_tools.in_process): in lockstep the same summary as the graph's; over
    --delay and --loss links in virtual real time, at real-time pacing."""
    from hawkeye_tools.in_process import InProcessError, InProcessGraph

    sections = plan.in_process_parameters(args, scenario)
    how = "in lockstep" if args.links is None else f"in virtual real time over links {args.links.describe()}"
    print(f"[bringup] scenario {args.config.name}, in process, {how}", flush=True)
    _write_parameters(files, sections)
    t0 = time.monotonic()
    try:
        try:
            graph = InProcessGraph(args.config, sections, files.bag, log_level=args.log_level,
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
    recording = None if files.bag is None else recording_summary(read_info(files.bag), recorded)
    summary = finish_summary(result.metrics, time.monotonic() - t0, args.config, "in_process", bag=files.bag,
                             recording=recording, parameters=files.parameters, inputs=result.inputs,
                             links=None if args.links is None else args.links.describe())
    files.summary.write_text(json.dumps(summary, indent=2) + "\n")
    report(summary, files.summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
