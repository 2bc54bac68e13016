"""The launcher's pure parts alone: the plan (arguments and scenario -> processes and the parameters each node gets,
hawkeye_tools.bringup.plan), paced defaults (hawkeye_common.config) and the summary (hawkeye_eval.summary)."""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from types import SimpleNamespace

import pytest

from hawkeye_common.config import (ConfigError, MappingParams, PacingConfig, RecordingParams, field_description,
                                   from_params, param)
from hawkeye_common.scenario import read_scenario
from hawkeye_eval.summary import blind_running, metric_differences, recording_summary
from hawkeye_tools.bringup.plan import (CONTROLLERS, RunFiles, graph_parameters, in_process_parameters, paced,
                                        processes, run_pacing, with_respawn)
from hawkeye_tools.scenario_check import check_scenario
from hawkeye_tools.scenario_nodes import scenario_nodes

ROOT = Path(__file__).resolve().parents[2]
PAPER_IDEAL = ROOT / "config" / "paper_ideal.yaml"


@dataclasses.dataclass(frozen=True)
class _Paced:
    wait_s: float = param(0.0, "a wait", "s", realtime=0.02)
    plain: int = param(3, "the same in both")


def test_a_paced_field_takes_the_default_of_the_pacing_and_a_value_given_wins() -> None:
    assert from_params(_Paced, {}) == _Paced(0.0, 3)
    assert from_params(_Paced, {"pacing": "realtime"}) == _Paced(0.02, 3)
    assert from_params(_Paced, {"pacing": "realtime", "wait_s": 0.5, "plain": 4}) == _Paced(0.5, 4)
    with pytest.raises(ConfigError, match="parameter 'pacing': must be one of"):
        from_params(_Paced, {"pacing": "fast"})
    # A node that builds a paced config also declares the pacing, with its description.
    recorded = RecordingParams({"pacing": "realtime"})
    recorded.config(_Paced)
    declared = recorded.declared()
    assert declared["pacing"][0] == "realtime" and declared["wait_s"][0] == 0.02
    assert "(default 0.0 in lockstep, 0.02 in real time)" in field_description(dataclasses.fields(_Paced)[0])
    assert MappingParams({}).config(PacingConfig).pacing == "lockstep"


def _args(**given: object) -> argparse.Namespace:
    base = {"realtime": False, "duration": None, "foxglove": None, "in_process": False, "links": None,
            "command_delay": 0.0, "container": [], "config": PAPER_IDEAL, "log_level": None, "prefix": [],
            "respawn": None, "no_respawn": False}
    return argparse.Namespace(**{**base, **given})


def test_the_run_takes_its_pacing_from_the_options_or_else_the_sims_section() -> None:
    scenario = read_scenario(PAPER_IDEAL)
    assert run_pacing(_args(), scenario) == "lockstep"
    assert run_pacing(_args(realtime=True), scenario) == "realtime"
    assert run_pacing(_args(in_process=True), scenario) == "lockstep"
    assert run_pacing(_args(in_process=True, links=object()), scenario) == "realtime"


def test_the_graph_gets_outputs_waits_and_the_pacing_on_every_node_that_declares_it(tmp_path: Path) -> None:
    scenario = read_scenario(PAPER_IDEAL)
    checked = check_scenario(scenario, "realtime")
    files = RunFiles(tmp_path / "s.json", tmp_path / "bag")
    sets = graph_parameters(_args(realtime=True, duration=3), scenario, checked, files, ["planner", "recorder"],
                            ["/clock"])
    assert sets["/sim"] == {"pacing": "realtime", "wait_for_nodes": "/planner,/recorder", "recorder": "/recorder",
                            "observer_topic": "evaluator/step_done", "recorder_topics": ["/clock"],
                            "duration_s": 3.0}
    assert sets["/evaluator"] == {"output": str(tmp_path / "s.metrics.json"), "band_m": 0.005}
    assert sets["/recorder"]["output"] == str(tmp_path / "bag")
    assert {k for k, v in sets.items() if v.get("pacing")} == {"/sim", *(f"/usv_{i}/controller" for i in range(1, 5))}
    assert paced(checked, "lockstep") == {k: {"pacing": "lockstep"} for k in sets if sets[k].get("pacing")}
    assert files.parameters == tmp_path / "s.params.yaml" and files.traces == tmp_path / "s.trace"


def test_in_process_the_launcher_sets_the_pacing_the_duration_and_a_command_delay() -> None:
    scenario = read_scenario(PAPER_IDEAL)
    assert in_process_parameters(_args(in_process=True), scenario) == {"/**": {"pacing": "lockstep"}}
    delayed = in_process_parameters(_args(in_process=True, command_delay=0.12, duration=2), scenario)
    assert delayed == {"/**": {"pacing": "lockstep"}, "/sim": {"duration_s": 2.0},
                       CONTROLLERS: {"compensate_latency": True, "command_delay_s": 0.12}}


def test_every_process_takes_the_scenario_then_the_launchers_file_and_only_stages_respawn() -> None:
    specs = scenario_nodes("ideal", 2, record=False)
    procs = processes(_args(), specs, Path("p.yaml"))
    assert all(p.argv[-2:] != ["--params-file", "p.yaml"] for p in procs)  # the node's name comes last
    assert all(["--params-file", str(PAPER_IDEAL), "--params-file", "p.yaml"] == p.argv[4:8] for p in procs)
    assert [p.name for p in with_respawn(procs, "*") if p.respawn] == ["ideal_sensor", "planner",
                                                                      "usv_1/controller", "usv_2/controller"]
    assert not any(p.respawn for p in procs)  # marking returns new processes


def test_the_summary_compares_what_runs_computed_and_says_who_ran_blind() -> None:
    a = {"steps": 3, "wall_time_s": 1.0, "parameters": "x"}
    assert metric_differences(a, {**a, "wall_time_s": 2.0, "parameters": "y"}) == {}
    assert metric_differences(a, {**a, "steps": 4}) == {"steps": (3, 4)}
    inputs = {"/usv_1/controller": {"answers": {"frames": 100, "blind": 6, "longest_blind_s": 0.1}},
              "/usv_2/controller": {"answers": {"frames": 100, "blind": 1, "longest_blind_s": 0.3}},
              "/usv_3/controller": {"answers": {"frames": 100, "blind": 5, "longest_blind_s": 0.2}}}
    assert [line.split()[0] for line in blind_running(inputs)] == ["/usv_1/controller", "/usv_2/controller"]


def test_a_recording_is_complete_when_every_topic_a_node_reported_was_recorded_but_a_restarted_nodes() -> None:
    info = SimpleNamespace(message_count=9, topics=[SimpleNamespace(name="/a", count=5),
                                                    SimpleNamespace(name="/b", count=3)],
                           published={"/a": 5, "/b": 4}, published_by={"/n": {"/b": 4}},
                           incomplete=lambda: {"/b": (3, 4)})
    assert not recording_summary(info)["complete"]
    assert recording_summary(info, restarted_nodes=["/n"])["complete"]
    assert recording_summary(info, only=["/a"])["topics"]["/b"] == {"recorded": 3, "published": None}
