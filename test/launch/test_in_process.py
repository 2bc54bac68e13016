"""The in-process mode against the graph: the same scenario through `bringup.py --in-process` and through the
multi-process launcher gives the same summary, and the same messages in its bag."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from hawkeye_bag.layout import mcap_file
from hawkeye_bag.messages import message_class
from hawkeye_eval.summary import RUN_KEYS, metric_differences

# Multi-process runs; the module's tests share fixed DDS domains, so they run in one pytest-xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("domains 160-169")]

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "config").glob("*.yaml"))
# Topics only the graph has: ROS's own, the readiness protocol and the evaluator's lockstep acknowledgement.
GRAPH_ONLY = {"/rosout", "/parameter_events", "/hawkeye/node_ready", "/evaluator/step_done", "/diagnostics"}


def _bringup(*args: str) -> dict:
    summary = Path(args[args.index("--summary") + 1])
    proc = subprocess.run([sys.executable, "-m", "hawkeye_tools.bringup", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return json.loads(summary.read_text())


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_in_process_gives_the_graphs_summary_exactly(path: Path, tmp_path: Path) -> None:
    duration = "4"
    domain = str(160 + SCENARIOS.index(path))
    graph = _bringup("--config", str(path), "--duration", duration, "--no-record", "--domain-id", domain,
                     "--summary", str(tmp_path / "graph.json"))
    alone = _bringup("--config", str(path), "--duration", duration, "--in-process",
                     "--summary", str(tmp_path / "in_process.json"))
    assert (graph["mode"], alone["mode"]) == ("graph", "in_process")
    assert graph.keys() == alone.keys()
    assert metric_differences(graph, alone) == {}
    assert alone["steps"] == 81 and alone["stale_commands"] == 0


def test_a_graph_of_containers_gives_the_summary_exactly(tmp_path: Path) -> None:
    """The UAV's stages in one process and the USVs' controllers in another, as `--container` runs them."""
    path = ROOT / "config" / "paper.yaml"
    graph = _bringup("--config", str(path), "--duration", "4", "--no-record", "--domain-id", "168", "--container",
                     "camera,detector,planner", "--container", "usv_*/controller", "--summary",
                     str(tmp_path / "graph.json"))
    alone = _bringup("--config", str(path), "--duration", "4", "--in-process", "--summary",
                     str(tmp_path / "in_process.json"))
    assert metric_differences(graph, alone) == {}
    nodes = graph["timing"]["nodes"]
    assert nodes["camera"]["process"] == ["camera", "detector", "planner"]
    assert nodes["usv_1.controller"]["process"] == [f"usv_{i}.controller" for i in range(1, 5)]
    assert "process" not in nodes["sim"]


def _fields(value: Any) -> Any:
    """A message as nested tuples of its field values, NaN as a string (NaN != NaN), arrays as bytes or tuples."""
    if hasattr(value, "get_fields_and_field_types"):
        return tuple(_fields(getattr(value, f)) for f in value.get_fields_and_field_types())
    if isinstance(value, float):
        return "nan" if math.isnan(value) else value
    if hasattr(value, "tobytes"):
        return value.tobytes()
    if isinstance(value, (list, tuple)):
        return tuple(_fields(v) for v in value)
    return value


def _messages(bag: Path) -> dict[str, dict[int, Any]]:
    """topic -> {log order index: message fields} of a bag, GRAPH_ONLY topics left out. (Serialized bytes may
    differ in CDR's padding.)"""
    out: dict[str, list[Any]] = {}
    with open(mcap_file(bag), "rb") as stream:
        for schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
            if channel.topic not in GRAPH_ONLY:
                msg = deserialize_message(message.data, message_class(schema.name))
                out.setdefault(channel.topic, []).append(_fields(msg))
    return {topic: dict(enumerate(data)) for topic, data in out.items()}


def test_in_process_records_the_graphs_messages(tmp_path: Path) -> None:
    """With the camera in the loop: every topic, every message, serialized, in the order each was published (the
    graph re-sends no step here: its summary says so)."""
    path = ROOT / "config" / "paper.yaml"
    graph = _bringup("--config", str(path), "--duration", "2", "--domain-id", "169", "--bag",
                     str(tmp_path / "graph_bag"), "--summary", str(tmp_path / "graph.json"))
    assert graph["resent_steps"] == 0 and graph["recording"]["complete"]
    alone = _bringup("--config", str(path), "--duration", "2", "--in-process", "--bag", str(tmp_path / "bag"),
                     "--summary", str(tmp_path / "in_process.json"))
    assert alone["recording"]["complete"], alone["recording"]
    recorded, expected = _messages(tmp_path / "bag"), _messages(tmp_path / "graph_bag")
    assert recorded.keys() == expected.keys()
    for topic in expected:
        assert recorded[topic] == expected[topic], topic
    # `hawkeye analyze` reads the in-process bag as it reads the graph's.
    from hawkeye_eval.analyze import analyze

    offline = analyze(tmp_path / "bag", tmp_path / "analysis")
    for key in offline.keys() - RUN_KEYS - {"stepping_wall_time_s"}:
        assert offline[key] == alone[key], key
