"""The scenario check (hawkeye_tools.scenario_check): each shipped scenario is clean; a misspelt key, a section
that names no node, a bad value each give one problem naming the file, the section and the key; `config show`
prints a params file that gives the same parameters back."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from hawkeye_common.scenario import ScenarioError, flattened
from hawkeye_tools.config_verbs import main as config
from hawkeye_tools.scenario_check import DEFAULT, LAUNCHER, check_scenario, render, require_valid

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "config").glob("*.yaml"))


def _edited(tmp_path: Path, base: str, edit) -> Path:
    data = yaml.safe_load((ROOT / "config" / base).read_text())
    edit(data)
    path = tmp_path / "edited.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def _set(section: str, key: str, value):
    def edit(data: dict) -> None:
        data.setdefault(section, {"ros__parameters": {}})["ros__parameters"][key] = value
    return edit


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.name)
def test_every_shipped_scenario_is_clean(path: Path) -> None:
    checked = check_scenario(path)
    assert checked.problems == []
    for fqn, params in checked.nodes.items():
        assert params["use_sim_time"].value is (fqn != "/sim")  # as each file says, from two sections


@pytest.mark.parametrize("seed, n_usv, shape, perception", [(1, 1, "line", "ideal"), (2, 5, "ring", "camera"),
                                                          (3, 8, "random", "camera"), (4, 6, "grid", "ideal")])
def test_generated_scenarios_are_clean(tmp_path, seed, n_usv, shape, perception) -> None:
    from hawkeye_tools.scenario_generator import generate, write

    path = tmp_path / "generated.yaml"
    write(generate(seed, n_usv, shape, perception=perception), path)
    checked = check_scenario(path)
    assert checked.problems == []
    assert len([n for n in checked.nodes if n.endswith("/controller")]) == n_usv


@pytest.mark.parametrize("section, key, said", [
    ("/**", "v_mx_mps", "no node of the graph declares it; did you mean 'v_max_mps'?"),
    ("/sim", "duraton_s", "/sim declares no such parameter; did you mean 'duration_s'?"),
    ("/**/controller", "lamda1", "no node it names declares it; did you mean 'lambda1'?"),
    ("/usv_2/controller", "qos_overrides./usv_2/pose.subscriber.reliability", "/usv_2/controller declares no such"),
    ("/planner", "qos_overrides./usv_9/reference.publisher.depth", "/planner declares no such parameter"),
    ("/evaluator", "apf.a", "/evaluator declares no such parameter)"),
])
def test_a_key_no_node_of_its_section_declares_is_named_with_its_section_and_file(tmp_path, section, key, said):
    path = _edited(tmp_path, "paper.yaml", _set(section, key, 1.0))
    problems = check_scenario(path).problems
    assert len(problems) == 1 and problems[0].startswith(f"{path}: section '{section}': unknown parameter '{key}' (")
    assert said in problems[0]
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
        require_valid(path)


def test_nested_keys_are_checked_by_their_dotted_names(tmp_path) -> None:
    good = _edited(tmp_path, "paper.yaml", _set("/usv_1/controller", "qos_overrides",
                                                {"/usv_1/pose": {"subscription": {"reliability": "best_effort"}}}))
    checked = check_scenario(good)
    assert checked.problems == []
    chosen = checked.nodes["/usv_1/controller"]["qos_overrides./usv_1/pose.subscription.reliability"]
    assert (chosen.value, chosen.source) == ("best_effort", "/usv_1/controller")
    bad = _edited(tmp_path, "paper.yaml", _set("/usv_1/controller", "qos_overrides",
                                               {"/usv_1/pose": {"subscription": {"reliability": "best_efort"}}}))
    [problem] = check_scenario(bad).problems
    assert "'qos_overrides./usv_1/pose.subscription.reliability': must be one of" in problem
    assert flattened({"a": {"b": {"c": 1}, "d": [1, 2]}, "e.f": 2}) == {"a.b.c": 1, "a.d": [1, 2], "e.f": 2}


def test_sections_that_name_no_node_and_bad_values_are_problems(tmp_path) -> None:
    path = _edited(tmp_path, "paper.yaml", lambda d: d.update({
        "/simm": {"ros__parameters": {"step_s": 0.1}},
        "/usv_5/controller": {"ros__parameters": {"lambda1": 1.0}},
        "/planner": {"ros__parameters": {**d["/planner"]["ros__parameters"], "apf.c": -1.0}}}))
    problems = sorted(check_scenario(path).problems)
    assert len(problems) == 3, problems
    assert f"{path}: node /planner: parameter 'apf.c'" in problems[0]
    assert f"{path}: section '/simm' names no node of the graph (its nodes: /recorder, /evaluator" in problems[1]
    assert "section '/usv_5/controller' names no node" in problems[2]


def test_a_section_that_is_no_mapping_or_whose_key_is_no_name_is_a_problem(tmp_path) -> None:
    path = _edited(tmp_path, "paper.yaml", lambda d: d.update({"/planner": 5}))
    assert check_scenario(path).problems == [f"{path}: section '/planner' needs a 'ros__parameters' mapping"]
    path = _edited(tmp_path, "paper.yaml", lambda d: d.update({123: {"ros__parameters": {"a": 1}}}))
    with pytest.raises(ScenarioError, match="section 123: a section's key must be a node name"):
        check_scenario(path)


def test_a_switched_perception_keeps_the_other_ones_keys_checked_by_name(tmp_path) -> None:
    ideal = _edited(tmp_path, "harsh.yaml", _set("/bringup", "perception", "ideal"))
    checked = check_scenario(ideal)
    assert checked.problems == [] and "/camera" not in checked.nodes and "/ideal_sensor" in checked.nodes
    typo = _edited(tmp_path, "harsh.yaml", lambda d: (_set("/bringup", "perception", "ideal")(d),
                                                      _set("/camera", "exposre", 1.0)(d)))
    [problem] = check_scenario(typo).problems
    assert "section '/camera': unknown parameter 'exposre' (/camera declares no such parameter" in problem


def test_a_bad_value_does_not_hide_a_misspelt_key_of_the_same_nodes(tmp_path) -> None:
    def edit(data: dict) -> None:
        _set("/**/controller", "lambda1", -1.0)(data)
        _set("/**/controller", "lamda2", 3.0)(data)
    problems = check_scenario(_edited(tmp_path, "paper.yaml", edit)).problems
    assert sum("parameter 'lambda1': must be > 0" in p for p in problems) == 4
    assert sum("unknown parameter 'lamda2'" in p for p in problems) == 1


def test_hull_colours_the_detector_cannot_tell_apart_are_a_problem_of_camera_scenarios_only(tmp_path) -> None:
    red = [220, 40, 40, 40, 200, 60, 235, 205, 30, 225, 45, 40]
    camera = _edited(tmp_path, "paper.yaml", _set("/**", "appearance.hull_rgb", red))
    [problem] = check_scenario(camera).problems
    assert "node /detector: parameter 'appearance.hull_rgb'" in problem
    ideal = _edited(tmp_path, "paper.yaml", lambda d: (_set("/**", "appearance.hull_rgb", red)(d),
                                                       _set("/bringup", "perception", "ideal")(d)))
    assert check_scenario(ideal).problems == []


def test_an_unknown_bringup_key_stops_the_check(tmp_path) -> None:
    path = _edited(tmp_path, "paper.yaml", _set("/bringup", "band", 0.1))
    with pytest.raises(ScenarioError, match=r"section '/bringup': unknown key 'band' \(the launcher reads band_m, "):
        check_scenario(path)


def test_show_prints_a_params_file_that_gives_the_same_parameters(tmp_path) -> None:
    checked = check_scenario(ROOT / "config" / "harsh.yaml")
    shown = yaml.safe_load(render(checked))
    assert list(shown) == list(checked.nodes)
    again = tmp_path / "shown.yaml"
    shown["/bringup"] = {"ros__parameters": {"perception": "camera", "band_m": 0.1}}
    shown["/**"] = {"ros__parameters": {"n_usv": 4}}
    again.write_text(yaml.safe_dump(shown))
    rechecked = check_scenario(again)
    assert rechecked.problems == []
    for fqn, params in checked.nodes.items():
        for name, declared in params.items():
            value = rechecked.nodes[fqn][name].value
            assert (list(value) if isinstance(value, tuple) else value) == \
                (list(declared.value) if isinstance(declared.value, tuple) else declared.value), (fqn, name)
    sim = checked.nodes["/sim"]
    assert sim["duration_s"].source == "/sim" and sim["uav.r1"].source == "/**"
    assert sim["progress_period_s"].source == DEFAULT and checked.nodes["/evaluator"]["output"].source == LAUNCHER
    fossen = [name for name in sim if name.startswith("fossen.")]  # declared only for Fossen hulls, as harsh's
    assert fossen and not any(name.startswith("fossen.") for name in check_scenario(
        ROOT / "config" / "paper.yaml").nodes["/sim"])


def test_the_verbs_exit_0_on_a_good_file_and_2_naming_each_problem(tmp_path, capsys) -> None:
    assert config(["check", str(ROOT / "config" / "paper_ideal.yaml")]) == 0
    assert "paper_ideal.yaml: OK: 9 nodes" in capsys.readouterr().out
    bad = _edited(tmp_path, "paper.yaml", _set("/sim", "duraton_s", 5.0))
    assert config(["check", str(bad)]) == 2
    assert "unknown parameter 'duraton_s'" in capsys.readouterr().err
    assert config(["show", str(ROOT / "config" / "paper.yaml"), "usv_2/controller"]) == 0
    out = capsys.readouterr().out
    assert "/usv_2/controller:\n  ros__parameters:\n" in out and "/planner:" not in out
    assert "    lambda1: 1.0" in out and "# /**/controller: gain of the sgn^(1+1/delta)(E) term" in out
    assert config(["show", str(ROOT / "config" / "paper.yaml"), "usv_9/controller"]) == 2
    assert "no node /usv_9/controller" in capsys.readouterr().err
