"""bag info on a written bag, and the round trip record -> play -> re-record with identical contents."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import rclpy
from geometry_msgs.msg import Twist
from mcap.reader import make_reader
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Image

from hawkeye_bag.writer import BagWriter
from hawkeye_tools.bag_info import format_info, read_info
from hawkeye_tools.recorder_node import RecorderNode

# Multi-process runs; the module's tests share fixed DDS domains, so they run in one pytest-xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("domains 154-155")]

DOMAIN = 154


def _twist(i: int) -> Twist:
    t = Twist()
    t.linear.x, t.angular.z = 0.01 * i, -0.5 + 0.001 * i
    return t


def _write_bag(path: Path, n: int = 40) -> dict[str, list[bytes]]:
    sent: dict[str, list[bytes]] = {"/cmd": [], "/img": []}
    with BagWriter(path) as bag:
        bag.add_topic("/cmd", "geometry_msgs/msg/Twist")
        bag.add_topic("/img", "sensor_msgs/msg/Image")
        t0 = 1_700_000_000_000_000_000
        for i in range(n):
            cmd = serialize_message(_twist(i))
            bag.write("/cmd", cmd, t0 + i * 20_000_000, t0 + i * 20_000_000)
            sent["/cmd"].append(cmd)
            if i % 4 == 0:
                img = serialize_message(Image(height=4, width=4, encoding="rgb8", step=12, data=bytes([i]) * 48))
                bag.write("/img", img, t0 + i * 20_000_000 + 1, t0 + i * 20_000_000 + 1)
                sent["/img"].append(img)
    return sent


def _contents(bag_dir: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with open(next(bag_dir.glob("*.mcap")), "rb") as f:
        for _s, channel, message in make_reader(f, validate_crcs=True).iter_messages():
            out.setdefault(channel.topic, []).append(message.data)
    return out


def test_bag_info_summarises_topics(tmp_path):
    _write_bag(tmp_path / "a")
    info = read_info(tmp_path / "a")
    assert {(t.name, t.type, t.count) for t in info.topics} == {
        ("/cmd", "geometry_msgs/msg/Twist", 40), ("/img", "sensor_msgs/msg/Image", 10)}
    assert info.message_count == 50 and (info.end_ns - info.start_ns) == 39 * 20_000_000
    text = format_info(info)
    assert "Messages:          50" in text and "Duration:          0.780000000s" in text
    assert "Topic: /img | Type: sensor_msgs/msg/Image | Count: 10 | Serialization Format: cdr" in text
    missing = subprocess.run([sys.executable, "-m", "hawkeye_tools.bag_tools", "info", str(tmp_path / "none")],
                             capture_output=True, text=True)
    assert missing.returncode == 1 and missing.stderr.startswith("hawkeye bag: no .mcap file")


def test_play_then_record_gives_identical_messages(tmp_path):
    sent = _write_bag(tmp_path / "a")
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN)
    executor = SingleThreadedExecutor(context=ctx)
    recorder = RecorderNode(context=ctx, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "b")), Parameter("topics", value=["/cmd", "/img"]),
        Parameter("discovery_period_s", value=0.05)])
    executor.add_node(recorder)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    # On a loaded machine the recorder may take seconds to find the player's topics and subscribe.
    player = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.bag_tools", "play", str(tmp_path / "a"),
                               "--rate", "2", "--wait-for-subscribers", "30"], env=env, stderr=subprocess.PIPE,
                              text=True)
    try:
        deadline = time.monotonic() + 60
        while sum(recorder.counts.get(t, 0) for t in ("/cmd", "/img")) < 50:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                pytest.fail(f"recorded {recorder.counts} of 50 (player: {player.poll()})")
        recorder.close()
        assert player.wait(timeout=30) == 0
    finally:
        player.kill()
        executor.shutdown()
        recorder.destroy_node()
        ctx.try_shutdown()
    assert _contents(tmp_path / "b") == sent


@contextlib.contextmanager
def _recorder_process(bag: Path, topic: str, msg_type: type, *params: str):
    """A recorder process of `topic` into `bag` (with more `-p` params), killed at the end, and a publisher to it
    in a context of the same domain, once the recorder has subscribed: yields (recorder, publisher, executor)."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN + 1), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.recorder_node", "--ros-args", "-p",
                            f"output:={bag}", "-p", f"topics:=['{topic}']", *(a for p in params for a in ("-p", p))],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN + 1)
    node = rclpy.create_node("talker", context=ctx)
    pub = node.create_publisher(msg_type, topic, 50)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder never subscribed"
            executor.spin_once(timeout_sec=0.05)
        yield rec, pub, executor
    finally:
        rec.kill()
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def test_a_recorder_killed_with_sigkill_leaves_its_completed_chunks_readable(tmp_path):
    bag = tmp_path / "killed"
    img = Image(height=256, width=256, encoding="rgb8", step=768, data=bytes(256 * 768))  # 196 KiB
    with _recorder_process(bag, "/img", Image, "compression:=none") as (rec, pub, _):
        deadline = time.monotonic() + 60
        mcap = bag / "killed_0.mcap"
        sent = 0
        while not (mcap.exists() and mcap.stat().st_size > 3 * 4 * 1024 * 1024):  # three 4 MiB chunks on disk
            pub.publish(img)
            sent += 1
            pub.wait_for_all_acked(rclpy.duration.Duration(seconds=1.0))
            assert time.monotonic() < deadline, "the recorder wrote no chunks"
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
    info = read_info(bag)
    assert "not finalised" in info.files[0]
    # reindex makes it whole: a finished file with every message of its completed chunks, and its metadata.yaml.
    from rosbags.rosbag2 import Reader

    from hawkeye_tools.bag_reindex import reindex

    out = subprocess.run([sys.executable, "-m", "hawkeye_tools.bag_tools", "reindex", str(bag)], capture_output=True,
                         text=True)
    assert out.returncode == 0 and "reindexed" in out.stdout, out.stderr
    whole = read_info(bag)
    assert whole.files == ["killed_0.mcap"] and whole.message_count == info.message_count > 0
    with Reader(bag) as reader:
        assert reader.message_count == info.message_count
    assert (bag / "killed_0.mcap.torn").is_file()
    assert reindex(bag)[2] is None  # whole: left alone
    got = {t.name: t.count for t in info.topics}["/img"]
    # Every message of the three completed 4 MiB chunks (about 20 images each) can be read back.
    assert got >= 3 * (4 * 1024 * 1024 // len(img.data)) - 3 and got <= sent


def test_play_from_an_offset_loops_and_its_own_clock_replaces_the_recorded_one(tmp_path):
    """--start-offset 0.4 of a 0.78 s bag plays its last 20 /cmd and 5 /img messages; --loop plays them again;
    with --clock the recorded /clock (always 42 s) is not played, the player's own (the log times) is."""
    from rosgraph_msgs.msg import Clock

    sent = _write_bag(tmp_path / "a")
    with BagWriter(tmp_path / "c") as bag:
        bag.add_topic("/cmd", "geometry_msgs/msg/Twist")
        bag.add_topic("/img", "sensor_msgs/msg/Image")
        bag.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        with open(next((tmp_path / "a").glob("*.mcap")), "rb") as f:
            for _s, channel, message in make_reader(f).iter_messages():
                bag.write(channel.topic, message.data, message.log_time, message.publish_time)
                recorded = Clock()
                recorded.clock.sec = 42
                bag.write("/clock", serialize_message(recorded), message.log_time, message.log_time)
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN)
    node = rclpy.create_node("listener", context=ctx)
    got: dict[str, list] = {"/cmd": [], "/img": [], "/clock": []}
    for topic, msg_type in (("/cmd", Twist), ("/img", Image), ("/clock", Clock)):
        node.create_subscription(msg_type, topic, lambda m, t=topic: got[t].append(m), 100, raw=topic != "/clock")
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    player = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.bag_tools", "play", str(tmp_path / "c"),
                               "--start-offset", "0.4", "--loop", "--clock", "--rate", "2",
                               "--wait-for-subscribers", "30"], env=env, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while len(got["/cmd"]) < 40 or len(got["/img"]) < 10:
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                pytest.fail(f"got {({t: len(m) for t, m in got.items()})} (player: {player.poll()})")
        player.send_signal(signal.SIGINT)
        assert player.wait(timeout=30) == 130
    finally:
        player.kill()
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    assert got["/cmd"][:40] == sent["/cmd"][20:] * 2 and got["/img"][:10] == sent["/img"][5:] * 2
    assert got["/clock"] and all(c.clock.sec != 42 for c in got["/clock"])


def test_a_killed_recorder_loses_nothing_it_had_before_its_last_flush(tmp_path):
    """The recorder writes what it holds every `flush_period_s`: killed (SIGKILL) after a flush, its bag, reindexed,
    holds every message (the 4 MiB chunk would otherwise have kept them all in memory)."""
    from rclpy.duration import Duration
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "flushed"
    with _recorder_process(bag, "/small", Twist, "flush_period_s:=0.2") as (rec, pub, executor):
        deadline = time.monotonic() + 60
        for _ in range(30):
            pub.publish(Twist())
        assert pub.wait_for_all_acked(Duration(seconds=30))

        def on_disk() -> int:
            return {t.name: t.count for t in read_info(bag).topics}.get("/small", 0)
        while on_disk() < 30:  # until a flush has written them
            assert time.monotonic() < deadline, f"{on_disk()} of 30 on disk"
            executor.spin_once(timeout_sec=0.05)
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=10)
    out = subprocess.run([sys.executable, "-m", "hawkeye_tools.bag_tools", "reindex", str(bag)], capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stderr
    with Reader(bag) as reader:
        assert reader.message_count == 30
