"""Recorder node: in-process recording on a private context, and the process entry point (exit codes, SIGTERM)."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
import rclpy
import yaml
from geometry_msgs.msg import Twist
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from conftest import rosbag2_information, rosbags_copy
from hawkeye_common.config import ConfigError
from hawkeye_tools.recorder_node import RecorderNode

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
pytestmark = pytest.mark.xdist_group("domains 73-74")  # fixed domains: the tests run in one worker
DOMAIN_IN_PROCESS = 73
DOMAIN_SUBPROCESS = 74
DEADLINE_S = 20.0
N = 25


@pytest.fixture
def ctx() -> Iterator[rclpy.Context]:
    context = rclpy.Context()
    context.init(domain_id=DOMAIN_IN_PROCESS)
    yield context
    context.try_shutdown()


def _spin_until(executor: SingleThreadedExecutor, done: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + DEADLINE_S
    while not done():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        executor.spin_once(timeout_sec=0.05)


def _twist(i: int) -> Twist:
    msg = Twist()
    msg.linear.x = float(i)
    msg.angular.z = -0.25 * i
    return msg


def _read_bag(bag_dir: Path) -> dict[str, list[tuple[int, int, int, bytes]]]:
    """topic -> [(log_time, publish_time, sequence, data)] read with CRC validation."""
    out: dict[str, list[tuple[int, int, int, bytes]]] = {}
    with open(bag_dir / f"{bag_dir.name}_0.mcap", "rb") as f:
        for schema, channel, message in make_reader(f, validate_crcs=True).iter_messages():
            assert schema is not None and schema.encoding == "ros2msg"
            assert channel.message_encoding == "cdr"
            out.setdefault(channel.topic, []).append(
                (message.log_time, message.publish_time, message.sequence, message.data)
            )
    return out


def test_records_topic_created_after_start(ctx: rclpy.Context, tmp_path: Path) -> None:
    bag_dir = tmp_path / "bag"
    executor = SingleThreadedExecutor(context=ctx)
    recorder = RecorderNode(
        context=ctx,
        parameter_overrides=[Parameter("output", value=str(bag_dir)), Parameter("discovery_period_s", value=0.05)],
    )
    talker = Node("talker", context=ctx)
    try:
        executor.add_node(recorder)
        executor.add_node(talker)
        executor.spin_once(timeout_sec=0.05)
        # Both topics appear only now, after the recorder started.
        reliable = talker.create_publisher(Twist, "/test/cmd_vel", QoSProfile(depth=N))
        lossy = talker.create_publisher(
            Twist, "/test/lossy", QoSProfile(depth=N, reliability=ReliabilityPolicy.BEST_EFFORT)
        )
        _spin_until(
            executor,
            lambda: reliable.get_subscription_count() >= 1 and lossy.get_subscription_count() >= 1,
            "the recorder to subscribe to both topics",
        )
        sent = [_twist(i) for i in range(N)]
        for msg in sent:
            reliable.publish(msg)
        _spin_until(executor, lambda: recorder.counts.get("/test/cmd_vel", 0) >= N, f"{N} recorded messages")
        lossy_sent: list[Twist] = []
        while recorder.counts.get("/test/lossy", 0) == 0:
            lossy_sent.append(_twist(1000 + len(lossy_sent)))
            lossy.publish(lossy_sent[-1])
            executor.spin_once(timeout_sec=0.05)
            assert len(lossy_sent) < 400, "best-effort topic never recorded"
        counts = recorder.counts
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()

    assert counts["/test/cmd_vel"] == N
    assert sorted(p.name for p in bag_dir.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    recorded = _read_bag(bag_dir)
    got = recorded["/test/cmd_vel"]
    assert [deserialize_message(data, Twist) for *_, data in got] == sent
    assert all(log > 0 and pub == log for log, pub, _, _ in got)
    assert [seq for _, _, seq, _ in got] == list(range(1, N + 1))
    lossy_got = [deserialize_message(data, Twist) for *_, data in recorded["/test/lossy"]]
    assert lossy_got and all(m in lossy_sent for m in lossy_got)

    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert topics["/test/cmd_vel"]["message_count"] == N
    assert topics["/test/cmd_vel"]["topic_metadata"]["type"] == "geometry_msgs/msg/Twist"
    offered = {name: t["topic_metadata"]["offered_qos_profiles"] for name, t in topics.items()}
    assert [q["reliability"] for q in offered["/test/cmd_vel"]] == ["reliable"]
    assert [q["reliability"] for q in offered["/test/lossy"]] == ["best_effort"]
    assert info["message_count"] == sum(t["message_count"] for t in topics.values())


def test_topic_list_limits_recording(ctx: rclpy.Context, tmp_path: Path) -> None:
    bag_dir = tmp_path / "only"
    executor = SingleThreadedExecutor(context=ctx)
    recorder = RecorderNode(
        context=ctx,
        parameter_overrides=[
            Parameter("output", value=str(bag_dir)),
            Parameter("topics", value=["wanted"]),  # relative names resolve against the recorder's namespace
            Parameter("compression", value="zstd"),
        ],
    )
    talker = Node("talker", context=ctx)
    try:
        executor.add_node(recorder)
        executor.add_node(talker)
        wanted = talker.create_publisher(Twist, "/wanted", 10)
        other = talker.create_publisher(Twist, "/other", 10)
        _spin_until(executor, lambda: wanted.get_subscription_count() >= 1, "the recorder to subscribe to /wanted")
        wanted.publish(_twist(1))
        other.publish(_twist(2))
        _spin_until(executor, lambda: recorder.counts.get("/wanted", 0) == 1, "one message on /wanted")
        assert other.get_subscription_count() == 0
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()
    recorded = _read_bag(bag_dir)
    assert list(recorded) == ["/wanted"]
    assert deserialize_message(recorded["/wanted"][0][3], Twist) == _twist(1)


@pytest.mark.parametrize(
    ("extra", "key"),
    [
        ({"output": ""}, "output"),
        ({"compression": "gzip"}, "compression"),
        ({"discovery_period_s": 0.0}, "discovery_period_s"),
        ({"topics": ["bad topic"]}, "topics"),
        ({"scenario_file": "/nonexistent/scenario.yaml"}, "scenario_file"),
    ],
)
def test_bad_parameters_name_the_key(ctx: rclpy.Context, tmp_path: Path, extra: dict, key: str) -> None:
    values = {"output": str(tmp_path / "x"), **extra}
    with pytest.raises(ConfigError) as info:
        RecorderNode(context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in values.items()])
    assert info.value.key == key
    assert not (tmp_path / "x").exists()


def test_the_topics_recorded_are_those_named_or_found_less_the_excluded(ctx: rclpy.Context, tmp_path: Path) -> None:
    def chosen(*params: Parameter) -> list[str]:
        recorder = RecorderNode(context=ctx, parameter_overrides=[
            Parameter("output", value=str(tmp_path / f"b{len(list(tmp_path.iterdir()))}")), *params])
        try:
            return [t for t in ("/a/image", "/a/pose", "/b/image", "/b/pose", "/_hidden/pose") if recorder._chosen(t)]
        finally:
            recorder.close()
            recorder.destroy_node()

    assert chosen() == ["/a/image", "/a/pose", "/b/image", "/b/pose"]
    assert chosen(Parameter("exclude_regex", value="image$")) == ["/a/pose", "/b/pose"]
    assert chosen(Parameter("regex", value="^/a/"), Parameter("exclude_topics", value=["/a/image"])) == ["/a/pose"]
    assert chosen(Parameter("regex", value="pose"), Parameter("topics", value=["/b/image"])) == [
        "/a/pose", "/b/image", "/b/pose"]
    assert chosen(Parameter("topics", value=["/_hidden/pose"]), Parameter("regex", value="image")) == [
        "/a/image", "/b/image", "/_hidden/pose"]
    with pytest.raises(ConfigError) as info:
        chosen(Parameter("exclude_regex", value="(unclosed"))
    assert info.value.key == "exclude_regex"


def test_bag_record_hands_its_choices_to_the_recorder_as_ros_arguments(ctx: rclpy.Context, tmp_path: Path) -> None:
    from hawkeye_tools.bag_tools import recorder_arguments

    args = recorder_arguments(["/a/pose"], tmp_path / "out", "zstd", regex=r"^/b/(x|y)\d+$",
                              exclude_regex="image'raw", exclude_topics=["/b/x1", "c"])
    recorder = RecorderNode(context=ctx, cli_args=args)
    try:
        cfg = recorder.config
        assert (cfg.topics, cfg.regex, cfg.exclude_regex, cfg.exclude_topics, cfg.compression) == (
            ("/a/pose",), r"^/b/(x|y)\d+$", "image'raw", ("/b/x1", "c"), "zstd")
        assert recorder.get_name() == "hawkeye_bag_recorder"
    finally:
        recorder.close()
        recorder.destroy_node()


def test_the_bag_keeps_the_scenario_it_is_given(ctx: rclpy.Context, tmp_path: Path) -> None:
    from hawkeye_bag.layout import bag_scenario

    scenario = tmp_path / "mine.yaml"
    scenario.write_text("/**:\n  ros__parameters:\n    n_usv: 2\n")
    recorder = RecorderNode(context=ctx, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "bag")), Parameter("scenario_file", value=str(scenario))])
    recorder.close()
    recorder.destroy_node()
    assert bag_scenario(tmp_path / "bag") == ("mine.yaml", scenario.read_bytes())
    meta = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"] == {"hawkeye.scenario": "mine.yaml"}


def test_refuses_existing_non_empty_output(ctx: rclpy.Context, tmp_path: Path) -> None:
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "keep.txt").write_text("data")
    with pytest.raises(ConfigError, match="not empty") as info:
        RecorderNode(context=ctx, parameter_overrides=[Parameter("output", value=str(tmp_path / "old"))])
    assert info.value.key == "output"


def _process_env() -> dict[str, str]:
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(DOMAIN_SUBPROCESS),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        RCUTILS_LOGGING_BUFFERED_STREAM="0",
        PYTHONUNBUFFERED="1",
    )
    return env


def _recorder_process(*params: str) -> subprocess.Popen[str]:
    args = [sys.executable, "-m", "hawkeye_tools.recorder_node", "--ros-args"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, env=_process_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)


def test_process_bad_parameter_exits_2() -> None:
    proc = _recorder_process("output:=/nonexistent/never", "compression:=gzip")
    _, err = proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == 2
    assert "[recorder] configuration error: parameter 'compression'" in err


def test_process_dumps_its_stack_on_request_and_sigterm_closes_bag(tmp_path: Path) -> None:
    from hawkeye_common.node_main import STACK_DUMP_SIGNAL

    bag_dir = tmp_path / "proc_bag"
    proc = _recorder_process(f"output:={bag_dir}")
    try:
        assert proc.stderr is not None
        deadline = time.monotonic() + DEADLINE_S

        def read_until(text: str, what: str) -> None:
            seen = ""
            while text not in seen:
                ready, _, _ = select.select([proc.stderr], [], [], max(0.0, deadline - time.monotonic()))
                line = proc.stderr.readline() if ready else ""
                if not line:
                    raise AssertionError(f"{what}; output so far: {seen!r}")
                seen += line

        read_until("recording all topics", "recorder did not start")
        # What the launcher sends a node that does not stop on SIGINT: the stack of its spin loop, and it goes on.
        proc.send_signal(STACK_DUMP_SIGNAL)
        read_until('node_main.py", line', "no stack dump")
        assert proc.poll() is None
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "closed" in err
    assert sorted(p.name for p in bag_dir.iterdir()) == ["metadata.yaml", "proc_bag_0.mcap"]
    _read_bag(bag_dir)  # CRC-validated read of a properly finished file
    info = yaml.safe_load((bag_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap"


def test_process_sigint_takes_in_everything_delivered_before_it_finishes(tmp_path: Path) -> None:
    """A burst acknowledged by the recorder's reader just before SIGINT is all in the bag, and so is the
    publisher's final report: `bag info` finds published = recorded."""
    from hawkeye_common.node_main import HawkeyeNode
    from hawkeye_tools.bag_info import read_info

    bag_dir = tmp_path / "burst"
    proc = _recorder_process(f"output:={bag_dir}")
    context = rclpy.Context()
    context.init(domain_id=DOMAIN_SUBPROCESS)
    node = HawkeyeNode("burst", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    n = 300
    try:
        pub = node.create_counted_publisher(Twist, "/burst",
                                            QoSProfile(depth=n, reliability=ReliabilityPolicy.RELIABLE))
        # /diagnostics too, or the final report could leave before the recorder's reader of it has matched.
        _spin_until(executor, lambda: pub.get_subscription_count() >= 1
                    and node.diagnostics_pub.get_subscription_count() >= 1, "the recorder to subscribe")
        for i in range(n):
            pub.publish(_twist(i))
        assert node.report_published(timeout_s=DEADLINE_S)  # every sample is in the recorder's reader
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=DEADLINE_S)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    assert proc.returncode == 0, err
    info = read_info(bag_dir)
    assert {t.name: t.count for t in info.topics}["/burst"] == n
    # Two reports on /diagnostics: the burst node's and the recorder's own, made before it drained its queues.
    assert info.published["/burst"] == n and info.published["/diagnostics"] == 2
    assert info.incomplete() == {}


def test_an_independent_reader_decodes_every_message_from_the_bag_alone(ctx: rclpy.Context, tmp_path: Path) -> None:
    """rosbags (not rclpy, not the mcap library) reads the recorder's lz4 bag and decodes every message with types
    built only from the schemas in the bag: the ros2msg definitions carry all their dependencies."""
    from nav_msgs.msg import Odometry
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    bag_dir = tmp_path / "indep"
    executor = SingleThreadedExecutor(context=ctx)
    recorder = RecorderNode(context=ctx, parameter_overrides=[
        Parameter("output", value=str(bag_dir)), Parameter("topics", value=["/odom", "/cmd"])])
    talker = Node("talker", context=ctx)
    try:
        executor.add_node(recorder)
        executor.add_node(talker)
        odom_pub = talker.create_publisher(Odometry, "/odom", N)
        cmd_pub = talker.create_publisher(Twist, "/cmd", N)
        _spin_until(executor, lambda: odom_pub.get_subscription_count() and cmd_pub.get_subscription_count(),
                    "the recorder to subscribe")
        odoms = []
        for i in range(N):
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = "map", f"usv_{i}/base_link"
            odom.header.stamp.sec, odom.header.stamp.nanosec = i, 500
            odom.pose.pose.position.x, odom.pose.covariance[35] = 0.5 * i, 1.0 + i
            odoms.append(odom)
            odom_pub.publish(odom)
            cmd_pub.publish(_twist(i))
        _spin_until(executor, lambda: recorder.counts.get("/odom", 0) == N and recorder.counts.get("/cmd", 0) == N,
                    f"{N} messages on each topic")
        recorder.close()
    finally:
        executor.shutdown()
        recorder.destroy_node()
        talker.destroy_node()

    typestore = get_typestore(Stores.EMPTY)
    with Reader(bag_dir) as reader:
        assert reader.message_count == 2 * N
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        decoded: dict[str, list] = {}
        for connection, _t, raw in reader.messages():
            decoded.setdefault(connection.topic, []).append(typestore.deserialize_cdr(raw, connection.msgtype))
    assert [(m.child_frame_id, m.header.stamp.sec, m.pose.pose.position.x, m.pose.covariance[35])
            for m in decoded["/odom"]] == [(o.child_frame_id, o.header.stamp.sec, o.pose.pose.position.x,
                                            o.pose.covariance[35]) for o in odoms]
    assert [(m.linear.x, m.angular.z) for m in decoded["/cmd"]] == [(t.linear.x, t.angular.z)
                                                                   for t in map(_twist, range(N))]
    # The rosbags writer, given the same messages, writes the same rosbag2 metadata (apart from its name and the
    # file's): the bag's information inside the file too, the type hashes and the offered QoS.
    theirs = tmp_path / "theirs" / "indep"
    theirs.parent.mkdir()
    rosbags_copy(bag_dir, theirs)
    ours = rosbag2_information(bag_dir)
    assert ours == rosbag2_information(theirs)
    topics = ours[0]["rosbag2_bagfile_information"]["topics_with_message_count"]
    assert {t["topic_metadata"]["type_description_hash"][:7] for t in topics} == {"RIHS01_"}
