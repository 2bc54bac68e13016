"""The scenario generator (hawkeye_tools.scenario_generator): every scenario it writes is a valid params file with
the promised geometry, topology and duration, the same for the same seed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from hawkeye_common.scenario import load_scenario, parameters_of, read_params_file
from hawkeye_planner.formation import FormationConfig
from hawkeye_tools.in_process import InProcessGraph
from hawkeye_tools.scenario_generator import MAX_USVS, SHAPES, generate, main, write

FOOTPRINT_HALF_M = 0.5 * 512 * 30.0 / 214.81  # the paper camera's view at 30 m


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("n", [1, 4, 6, MAX_USVS])
def test_a_generated_scenario_keeps_its_promises(shape: str, n: int, tmp_path: Path) -> None:
    gen = generate(seed=11 * n + len(shape), n_usv=n, shape=shape)
    path = tmp_path / "scenario.yaml"
    write(gen, path)
    bringup, shared = load_scenario(path)  # a scenario the launcher takes
    assert bringup["perception"] == "ideal" and shared["n_usv"] == n
    formation = FormationConfig(tuple(shared["formation.slots_m"]), tuple(shared["formation.adjacency"]))
    slots = formation.slots
    if n > 1:
        gaps = np.linalg.norm(slots[:, None] - slots[None], axis=2)[np.triu_indices(n, 1)]
        assert gaps.min() >= 5.0 - 1e-3  # the default spacing
    sim = parameters_of("/sim", [read_params_file(path)])
    starts = np.array(sim["usv_initial_poses"]).reshape(n, 3)
    assert np.all(np.abs(starts[:, :2]) <= FOOTPRINT_HALF_M - 6.0 + 1e-9)  # inside the view, off its edge
    assert np.all(np.abs(starts[:, 2]) <= math.pi)
    if n > 1:
        assert np.linalg.norm(starts[:, None, :2] - starts[None, :, :2], axis=2)[np.triu_indices(n, 1)].min() >= 3.0
    assert sim["duration_s"] >= 1.1 * gen.bound_s + 20.0
    InProcessGraph(path)  # every node's configuration is valid


def test_the_same_seed_gives_the_same_scenario_and_another_seed_another() -> None:
    a, b, c = generate(5, 6, "random"), generate(5, 6, "random"), generate(6, 6, "random")
    assert a.params == b.params
    assert a.params["/sim"]["ros__parameters"]["usv_initial_poses"] != c.params["/sim"]["ros__parameters"][
        "usv_initial_poses"]


def test_impossible_requests_are_refused() -> None:
    with pytest.raises(ValueError, match="1 to 8"):
        generate(1, 9, "v")
    with pytest.raises(ValueError, match="4.0 m apart"):
        generate(1, 4, "v", spacing_m=3.0)
    with pytest.raises(ValueError, match="shape"):
        generate(1, 4, "star")


def test_the_command_writes_the_file(tmp_path: Path, capsys) -> None:
    out = tmp_path / "ring.yaml"
    assert main(["--seed", "3", "--usvs", "8", "--shape", "ring", "-o", str(out)]) == 0
    assert "scenario written" in capsys.readouterr().out
    text = out.read_text()
    assert text.startswith("# Generated: seed 3, 8 USVs, shape ring")
    assert yaml.safe_load(text)["/**"]["ros__parameters"]["n_usv"] == 8
    assert main(["--seed", "3", "--usvs", "12"]) == 1
    assert "1 to 8" in capsys.readouterr().err
