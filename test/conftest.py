"""Shared fixtures: every test that touches DDS uses its own domain and stays on loopback."""

from __future__ import annotations

import itertools
import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import strategies as st

from hawkeye_common.config import from_params
from hawkeye_common.dds import default_environment
from hawkeye_common.scenario import node_parameters

default_environment()

# Domains 73/74 are used by the recorder tests, 150-169 by the launcher tests (each module's tests in one
# pytest-xdist worker: its xdist_group); node tests draw from 110-149, each worker its own residue class.
_WORKER = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:])
_WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
_domains = (110 + (_WORKER + _WORKERS * k) % 40 for k in itertools.count())


def new_context(args: list[str] | None = None):
    """A private rclpy context in a domain of this worker's own, given command-line `args` (`--ros-args ...`)."""
    import rclpy

    ctx = rclpy.Context()
    ctx.init(args=args, domain_id=next(_domains))
    return ctx


@pytest.fixture
def ros_context():
    ctx = new_context()
    yield ctx
    ctx.try_shutdown()


@pytest.fixture
def executor(ros_context):
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    yield ex
    for node in list(ex.get_nodes()):
        ex.remove_node(node)
        node.destroy_node()
    ex.shutdown()


def spin_until(executor, condition: Callable[[], bool], timeout_s: float = 20.0, on_idle=None) -> None:
    """Spin until `condition()` holds; fail after `timeout_s` of wall time. `on_idle` runs every 0.5 s of
    waiting (to re-send inputs a fresh DDS match may have dropped)."""
    deadline = time.monotonic() + timeout_s
    last = time.monotonic()
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"condition not met within {timeout_s} s")
        executor.spin_once(timeout_sec=0.05)
        if on_idle is not None and time.monotonic() - last > 0.5:
            last = time.monotonic()
            on_idle()


def corrupted(data: bytes) -> st.SearchStrategy[bytes]:
    """`data` with one to six of its bytes overwritten, then cut to any length: inputs for fuzzing a reader."""
    def apply(args: tuple[list[tuple[int, int]], int]) -> bytes:
        edits, length = args
        raw = bytearray(data)
        for at, value in edits:
            raw[at] = value
        return bytes(raw[:length])
    edits = st.lists(st.tuples(st.integers(0, len(data) - 1), st.integers(0, 255)), min_size=1, max_size=6)
    return st.tuples(edits, st.integers(0, len(data))).map(apply)


def scenario_config(path: Path, node: str, cls: type, prefix: str = ""):
    """`cls` built from a scenario params file as node `node` (its section key, e.g. "/sim" or "/**/controller")
    would declare it: the /** parameters overlaid by the node's own, those named `prefix` + a field of cls."""
    return from_params(cls, node_parameters(path, node), prefix)


def scenario_sea(path: Path):
    """The SeaConfig the sim declares from a scenario params file (its /sim and /** sea.* parameters)."""
    from hawkeye_sim.sea import SeaConfig

    return scenario_config(path, "/sim", SeaConfig, "sea.")


def rosbags_copy(bag_dir: Path, out_dir: Path) -> None:
    """The messages of `bag_dir` (topics, types, offered QoS, times, bytes) and its custom_data as read by rosbags,
    written again by the
    rosbags writer (rosbag2 version 9, MCAP) to `out_dir`: an independent oracle for what a bag's metadata should be.
    Types and hashes come from rosbags' own Jazzy type store."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag_dir) as reader, Writer(out_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        copies = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=typestore,
                                              offered_qos_profiles=c.ext.offered_qos_profiles)
                  for c in reader.connections}
        for key, value in (reader.storage.metadata.custom or {}).items():
            writer.set_custom_data(key, value)
        for connection, t, raw in reader.messages():
            writer.write(copies[connection.id], t, raw)


def rosbag2_information(bag_dir: Path) -> tuple[dict, dict, dict]:
    """A bag's metadata.yaml, the bag information inside its MCAP file, and per channel (encoding, offered QoS,
    schema name, schema encoding), without what may differ between two writers of the same messages: the writer's
    name (`ros_distro`) and the file's (rosbag2 writes <bag>_0.mcap, rosbags <bag>.mcap)."""
    import yaml
    from mcap.reader import make_reader

    [path] = bag_dir.glob("*.mcap")
    meta = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    with open(path, "rb") as f:
        reader = make_reader(f)
        records = {m.name: m.metadata for m in reader.iter_metadata()}
        inside = yaml.safe_load(records["rosbag2"]["serialized_metadata"])
        summary = reader.get_summary()
        channels = {c.topic: (c.message_encoding, yaml.safe_load(c.metadata["offered_qos_profiles"]),
                              summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].encoding)
                    for c in summary.channels.values()}
    for info in (meta["rosbag2_bagfile_information"], inside):
        assert info.pop("ros_distro") in {"jazzy", "rosbags"}
        assert info["relative_file_paths"] == [f["path"] for f in info["files"]] == [path.name]
        info["relative_file_paths"], info["files"][0]["path"] = [], ""
    return meta, inside, channels

