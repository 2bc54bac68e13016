"""Each node built from a scenario params file, as its process builds it (rcl reads the file), declares exactly the
parameters the scenario check (hawkeye_tools.scenario_check) says it does, with the same values; a key of its own
section that it does not declare stops it (hawkeye_common.node_main.check_own_sections)."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from conftest import new_context
from hawkeye_common.config import ConfigError
from hawkeye_common.node_main import check_own_sections
from hawkeye_common.scenario import load_scenario
from hawkeye_common.stage_node import StageNode
from hawkeye_eval.evaluator_node import EvaluatorNode
from hawkeye_sim.sim_node import SimNode
from hawkeye_tools.bringup.plan import as_params_file, paced
from hawkeye_tools.recorder_node import RecorderNode
from hawkeye_planner.apf_node import PlannerStage
from hawkeye_tools.scenario_check import LAUNCHER, SET_BY_LAUNCHER, check_scenario
from hawkeye_tools.scenario_nodes import NodeSpec, scenario_nodes

ROOT = Path(__file__).resolve().parents[2]
NODES = {"hawkeye_sim.sim_node": SimNode, "hawkeye_eval.evaluator_node": EvaluatorNode,
         "hawkeye_tools.recorder_node": RecorderNode}


def _node(spec: NodeSpec, ctx, tmp_path: Path):
    if spec.stage:
        factory = getattr(importlib.import_module(spec.module), spec.stage)
        return StageNode(factory, context=ctx, namespace=spec.namespace)
    output = {"hawkeye_eval.evaluator_node": SET_BY_LAUNCHER, "hawkeye_tools.recorder_node": str(tmp_path / "bag")}
    overrides = [Parameter("output", value=output[spec.module])] if spec.module in output else []
    return NODES[spec.module](context=ctx, parameter_overrides=overrides)


def _plain(value):
    return list(value) if isinstance(value, (tuple, list)) else value


@pytest.mark.parametrize(("scenario", "pacing"), [("harsh.yaml", "lockstep"), ("paper_ideal.yaml", "lockstep"),
                                                  ("paper_ideal.yaml", "realtime")])
def test_each_node_declares_what_the_check_says_with_the_same_values(scenario: str, pacing: str,
                                                                      tmp_path: Path) -> None:
    """Given the scenario and the pacing the launcher sets, every node declares what `config show --pacing` says,
    with the same values: real time's defaults included."""
    path = ROOT / "config" / scenario
    checked = check_scenario(path, pacing)
    assert checked.problems == []
    launcher = tmp_path / "launcher.yaml"
    launcher.write_text(yaml.safe_dump(as_params_file(paced(checked, pacing))))
    ctx = new_context(["--ros-args", "--params-file", str(path), "--params-file", str(launcher)])
    bringup, shared = load_scenario(path)
    specs = scenario_nodes(bringup["perception"], shared["n_usv"], record=True)
    assert [s.fully_qualified_name for s in specs] == list(checked.nodes)
    try:
        for spec in specs:
            node = _node(spec, ctx, tmp_path)
            try:
                expected = checked.nodes[spec.fully_qualified_name]
                assert set(node._parameters) == set(expected), spec.name
                for name, declared in expected.items():
                    if declared.source != LAUNCHER or name == "pacing":
                        assert _plain(node.get_parameter(name).value) == _plain(declared.value), (spec.name, name)
                check_own_sections(node, [str(path)])
            finally:
                node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_a_key_of_its_own_section_it_does_not_declare_stops_a_node(tmp_path: Path) -> None:
    path = tmp_path / "misspelt.yaml"
    path.write_text((ROOT / "config" / "paper.yaml").read_text().replace("    apf.a: 0.5", "    apf.aa: 0.5")
                    .replace("    v_max_mps: 1.5", "    v_mx_mps: 1.5"))
    ctx = new_context(["--ros-args", "--params-file", str(path)])
    planner = StageNode(PlannerStage, context=ctx)
    try:
        with pytest.raises(ConfigError, match=r"parameter 'apf\.aa': /planner declares no such parameter \(section "
                           rf"'/planner' of {path}\)"):
            check_own_sections(planner, [str(path)])
        # A key of `/**` may be meant for another node: the launcher checks those against the whole graph.
        assert not planner.has_parameter("v_mx_mps")
    finally:
        planner.destroy_node()
        ctx.try_shutdown()
