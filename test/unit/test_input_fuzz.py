"""Every input port of every pipeline stage against malformed, extreme and wrongly typed messages: its `read`
either refuses the message with a ValueError (the node then counts and drops it) or gives a value that the stage's
step takes without failing or overflowing; and the stamp join keeps the step in hand whatever else arrives."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import cdr
from hawkeye_common.lockstep import StampJoin
from hawkeye_tools.in_process import InProcessGraph
from hawkeye_tools.in_process_stages import as_port

ROOT = Path(__file__).resolve().parents[2]
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def graph() -> tuple[InProcessGraph, dict[str, Any]]:
    """paper.yaml's stages, and the first message published on each topic (stamp 0) of a short run."""
    first: dict[str, Any] = {}

    def tap(topic: str, msg: Any) -> Any:
        first.setdefault(topic, msg)
        return msg

    g = InProcessGraph(ROOT / "config" / "paper.yaml", {"/sim": {"duration_s": 0.1}}, tap=tap, log_level="error")
    g.run()
    return g, first


def _ports(g: InProcessGraph) -> list[tuple[str, Any, str]]:
    return [(node.spec.name, key, topic) for node in g.nodes
            for key, topic in [*node.inputs.items(), *node.latched.items()]]


def _mutated(data: bytes, draw: st.DrawFn) -> bytes:
    """`data` truncated, extended or with some bytes overwritten (the encapsulation header mostly kept)."""
    kind = draw(st.sampled_from(["truncate", "extend", "overwrite", "floats"]))
    if kind == "truncate":
        return data[:draw(st.integers(0, len(data) - 1))]
    if kind == "extend":
        return data + draw(st.binary(min_size=1, max_size=64))
    out = bytearray(data)
    if kind == "overwrite":
        for _ in range(draw(st.integers(1, 8))):
            out[draw(st.integers(4, len(out) - 1))] = draw(st.integers(0, 255))
        return bytes(out)
    # A double somewhere after the header replaced by an extreme or non-finite value.
    value = draw(st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300, 5e-324, 0.0]))
    at = draw(st.integers(4, max(len(out) - 8, 4)))
    out[at:at + 8] = np.float64(value).tobytes()
    return bytes(out[:len(data)])


@st.composite
def fuzzed(draw: st.DrawFn, good: Any, msg_type: type, raw: bool) -> Any:
    """A wrong message for a port that takes `good`: its CDR mutated, random bytes, or (for message objects)
    random field values."""
    data = good if isinstance(good, bytes) else serialize_message(good)
    if raw:
        kind = draw(st.sampled_from(["mutated", "bytes", "bytes after a header"]))
        if kind == "mutated":
            return _mutated(data, draw)
        return (b"\x00\x01\x00\x00" if kind != "bytes" else b"") + draw(st.binary(max_size=200))
    if msg_type is Image:
        msg = Image(height=draw(st.integers(0, 600)), width=draw(st.integers(0, 600)),
                    encoding=draw(st.sampled_from(["rgb8", "bgr8", "mono8", "", "rgb8\x00"])),
                    step=draw(st.integers(0, 2000)))
        size = draw(st.sampled_from([0, msg.step * msg.height, max(msg.step * msg.height - 1, 0)]))
        msg.data = bytes(size)
        return msg
    if msg_type is CameraInfo:
        number = st.floats(allow_nan=True, allow_infinity=True)
        return CameraInfo(height=draw(st.integers(0, 2**32 - 1)), width=draw(st.integers(0, 2**32 - 1)),
                          k=[draw(number) for _ in range(9)])
    raise AssertionError(f"no strategy for {msg_type}")


STAGES = ["camera", "detector", "planner", "usv_1/controller"]  # the kinds of paper.yaml's stages, one node each


def test_every_kind_of_stage_is_fuzzed(graph) -> None:
    g, _ = graph
    kinds = {n.spec.name for n in g.nodes} - {f"usv_{i}/controller" for i in range(2, 5)}
    assert kinds == set(STAGES)


@pytest.mark.parametrize("name", STAGES)
@pytest.mark.filterwarnings("error::RuntimeWarning")  # an overflow in a stage's arithmetic fails the test
def test_a_port_refuses_what_it_cannot_read_and_its_stage_takes_what_it_reads(graph, name: str) -> None:
    g, first = graph
    node = next(n for n in g.nodes if n.spec.name == name)
    ports = {**node.stage.inputs, **node.stage.latched}
    topics = {**node.inputs, **node.latched}
    good = {k: ports[k].take(as_port(first[t], ports[k])) for k, t in topics.items()}

    @FUZZ
    @given(st.data())
    def check(data: st.DataObject) -> None:
        key = data.draw(st.sampled_from(sorted(ports, key=str)))
        port = ports[key]
        msg = data.draw(fuzzed(as_port(first[topics[key]], port), port.msg_type, port.raw))
        if port.raw:
            try:
                cdr.header_stamp_ns(msg)
            except ValueError:
                event("refused: no stamp")
                return  # refused before its port reads it
        try:
            value = port.take(msg)
        except ValueError:
            event("refused by its port")
            return  # refused: counted and dropped by the node
        answer = node.stage.step(0, {**good, key: value})  # may reject the step (None), must not fail
        event("taken" if answer is not None else "taken, step refused")

    check()


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["uav", 0, 1]), st.integers(-10**19, 10**19)), max_size=60),
       st.permutations(["uav", 0, 1]))
def test_whatever_else_arrives_the_step_in_hand_completes_with_its_own_inputs(stray, order) -> None:
    now = 5_000_000_000
    completed: list[tuple[int, dict]] = []
    join = StampJoin(["uav", 0, 1], lambda s, d: completed.append((s, dict(d))), lead_ns=500_000_000, hold=True)
    real = iter(order)
    for i, (key, stamp) in enumerate(stray):
        if stamp == now:
            continue  # a stray message at the step's very stamp would take its place (see design.md)
        join.add(key, stamp, "stray", now_ns=now)
        if i % 20 == 0:
            k = next(real, None)
            if k is not None:
                join.add(k, now, "real", now_ns=now)
    for k in real:
        join.add(k, now, "real", now_ns=now)
    done = [d for s, d in completed if s == now]
    assert done == [{"uav": "real", 0: "real", 1: "real"}]
    assert all(s <= now for s, _ in completed)  # nothing ahead of the clock was taken
