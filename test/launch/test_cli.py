"""The `hawkeye` command against a live graph: a publisher in this process, the command as a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import threading

import pytest
import rclpy
import yaml
from geometry_msgs.msg import Twist
from rclpy.executors import SingleThreadedExecutor

DOMAIN = 153


@pytest.fixture(scope="module")
def chatter():
    """A node publishing geometry_msgs/Twist on /chatter at 50 Hz, spun in a background thread."""
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN)
    node = rclpy.create_node("talker", context=ctx)
    pub = node.create_publisher(Twist, "/chatter", 10)
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.75, -0.25
    node.create_timer(0.02, lambda: pub.publish(msg))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield
    executor.shutdown()
    node.destroy_node()
    ctx.try_shutdown()
    thread.join(timeout=5)


def hawkeye(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, "-m", "hawkeye_tools.cli", *args], capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_topic_list_shows_types(chatter):
    out = hawkeye("topic", "list", "-t")
    assert out.returncode == 0, out.stderr
    assert "/chatter [geometry_msgs/msg/Twist]" in out.stdout.splitlines()


def test_topic_echo_once_prints_yaml(chatter):
    out = hawkeye("topic", "echo", "/chatter", "--once")
    assert out.returncode == 0, out.stderr
    doc = yaml.safe_load(out.stdout.split("---")[0])
    assert doc == {"linear": {"x": 0.75, "y": 0.0, "z": 0.0}, "angular": {"x": 0.0, "y": 0.0, "z": -0.25}}
    field = hawkeye("topic", "echo", "/chatter", "-n", "2", "--field", "angular.z")
    assert field.stdout.split() == ["-0.25", "---", "-0.25", "---"]


def test_topic_hz_reports_statistics(chatter):
    out = hawkeye("topic", "hz", "/chatter", "--duration", "2.5", "--window", "20")
    assert out.returncode == 0, out.stderr
    assert "average rate:" in out.stdout and "window: " in out.stdout


def test_node_list_and_unknown_topic(chatter):
    assert "/talker" in hawkeye("node", "list").stdout.split()
    out = hawkeye("topic", "echo", "/no_such_topic", "--once")
    assert out.returncode == 1
    assert out.stderr.strip() == "hawkeye: topic '/no_such_topic' does not appear to be published yet"


def test_message_yaml_summarises_long_arrays():
    from sensor_msgs.msg import Image

    from hawkeye_tools.cli import message_yaml

    img = Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(12))
    doc = yaml.safe_load(message_yaml(img))
    assert doc["encoding"] == "rgb8" and doc["data"] == [0] * 12
    img.data = bytes(300)
    assert yaml.safe_load(message_yaml(img))["data"] == "<sequence of 300 values>"
    assert yaml.safe_load(message_yaml(Image(data=bytes(3)), no_arr=True))["data"] == "<sequence of 3 values>"
