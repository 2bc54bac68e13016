"""The live view's own parts (hawkeye_tools.foxglove_bridge): the formation errors and the scene of a step, the
address it serves on, and the layout kept in docs/."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hawkeye_common import topics
from hawkeye_common.config import ConfigError, from_params
from hawkeye_common.interfaces import Reference
from hawkeye_tools.foxglove_bridge import (ERROR_TOPIC, SCENE_TOPIC, FoxgloveConfig, FormationView, host_port,
                                           layout, scene_update)

ROOT = Path(__file__).resolve().parents[2]
SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0]])


def test_a_step_is_viewed_once_the_uav_and_every_hull_are_in_whatever_their_order() -> None:
    view = FormationView(SLOTS)
    hulls = np.array([[-4.0, -3.0, 0.1], [-9.5, 12.0, 0.0], [-11.0, -8.0, -0.2]])
    assert view.take_hull(7, 2, hulls[2]) is None
    assert view.take_hull(7, 0, hulls[0]) is None
    assert view.take_uav(7, np.array([1.0, 2.0, 30.0])) is None  # its z is the altitude: not in the error
    view.take_reference(1, Reference(7, np.array([-9.0, 12.5]), np.zeros(2), np.array([-9.0, 12.0]), np.zeros(2)))
    step = view.take_hull(7, 1, hulls[1])
    errors = step.errors
    # e_i = p_i - (p_A + delta_i), by hand: the slots at (1 - 5, 2 - 5), (1 - 10, 2 + 10), (1 - 10, 2 - 10).
    assert errors["error_x_m"] == pytest.approx([0.0, -0.5, -2.0])
    assert errors["error_y_m"] == pytest.approx([0.0, 0.0, 0.0])
    assert errors["error_m"] == pytest.approx([0.0, 0.5, 2.0]) and errors["max_error_m"] == pytest.approx(2.0)
    assert errors["timestamp"] == {"sec": 0, "nsec": 7}
    assert step.slots.tolist() == [[-4.0, -3.0], [-9.0, 12.0], [-9.0, -8.0]] and step.hulls.tolist() == hulls.tolist()
    assert step.references[0] is None and step.references[1].tolist() == [-9.0, 12.5] and step.references[2] is None
    assert len(scene_update(step).encode()) > 0  # foxglove.SceneUpdate takes it
    assert view.take_hull(7, 1, hulls[1]) is None  # a step is viewed once


def test_a_step_that_never_completes_is_let_go() -> None:
    view = FormationView(SLOTS, keep=3)
    view.take_uav(0, np.zeros(2))  # its hulls never come
    for k in range(1, 5):
        view.take_uav(k, np.zeros(2))
    assert sorted(view._leader) == [2, 3, 4]


def test_the_address_is_host_and_port() -> None:
    assert host_port("127.0.0.1:8765") == ("127.0.0.1", 8765)
    assert host_port("[::1]:0") == ("::1", 0)
    for bad in ("8765", "host:", ":8765", "host:99999", "host:x"):
        with pytest.raises(ConfigError, match="parameter 'address': must be HOST:PORT"):
            from_params(FoxgloveConfig, {"address": bad})


def test_the_layout_in_docs_is_the_one_the_code_makes_and_names_topics_the_graph_has() -> None:
    kept = json.loads((ROOT / "docs" / "foxglove" / "hawkeye_layout.json").read_text())
    assert kept == json.loads(layout())
    text = json.dumps(kept)
    for topic in ("/" + topics.IMAGE, "/" + topics.pose(4), SCENE_TOPIC, f"{ERROR_TOPIC}.error_m[3]",
                  f"/{topics.controller_state(1, 'S')}.vector.x"):
        assert topic in text, topic
