"""The Foxglove bridge node (hawkeye_tools.foxglove_bridge) against a WebSocket client of the tests' own: a topic is
advertised as CDR with its ros2msg schema, subscribed only while a client wants it and passed through byte for
byte; the formation errors it derives are the evaluator's, and a malformed input is counted and dropped."""

from __future__ import annotations

import json

import numpy as np
import rclpy
import pytest
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from conftest import spin_until
from foxglove_client import FoxgloveClient
from hawkeye_bag.messages import message_definition
from hawkeye_common import conversions as cv
from hawkeye_common.config import ConfigError
from hawkeye_common.stage_runner import MALFORMED
from hawkeye_tools.foxglove_bridge import ERROR_TOPIC, FoxgloveBridge

SLOTS = [-5.0, -5.0, -10.0, 10.0]  # two USVs
ADJACENCY = [0, 1, 1, 0, 0, 1, 0, 1, 0]


@pytest.fixture
def bridge(ros_context, executor):
    node = FoxgloveBridge(context=ros_context, parameter_overrides=[
        Parameter("address", value="127.0.0.1:0"), Parameter("discovery_period_s", value=0.05),
        Parameter("formation.slots_m", value=SLOTS), Parameter("formation.adjacency", value=ADJACENCY)])
    executor.add_node(node)
    return node


def _pumping(client: FoxgloveClient, condition):
    def check() -> bool:
        client.pump(0.01)
        return condition()
    return check


def test_a_topic_is_served_as_cdr_with_its_schema_and_subscribed_only_while_a_client_wants_it(
        ros_context, executor, bridge):
    talker = rclpy.create_node("talker", context=ros_context)
    executor.add_node(talker)
    pub = talker.create_publisher(PoseStamped, "/usv_1/pose", 10)
    with FoxgloveClient.connect(f"ws://127.0.0.1:{bridge.port}") as client:
        spin_until(executor, _pumping(client, lambda: "/usv_1/pose" in client.channels))
        channel = client.channels["/usv_1/pose"]
        assert (channel["encoding"], channel["schemaEncoding"], channel["schemaName"]) == \
            ("cdr", "ros2msg", "geometry_msgs/msg/PoseStamped")
        assert channel["schema"] == message_definition("geometry_msgs/msg/PoseStamped")
        for _ in range(5):  # polls go by: still nobody wants it
            spin_until(executor, lambda: True)
        assert talker.count_subscribers("/usv_1/pose") == 0
        client.subscribe("/usv_1/pose")
        spin_until(executor, _pumping(client, lambda: talker.count_subscribers("/usv_1/pose") == 1))
        msg = PoseStamped()
        msg.header.frame_id, msg.pose.position.x, msg.pose.orientation.w = "map", 1.5, 1.0

        def got() -> bool:
            pub.publish(msg)
            client.pump(0.01)
            return bool(client.received("/usv_1/pose"))
        spin_until(executor, got)
        assert deserialize_message(client.received("/usv_1/pose")[0][1], PoseStamped) == msg
        client.unsubscribe("/usv_1/pose")
        spin_until(executor, _pumping(client, lambda: talker.count_subscribers("/usv_1/pose") == 0))


def test_the_formation_errors_are_the_evaluators_and_a_malformed_input_is_dropped(ros_context, executor, bridge):
    sim = rclpy.create_node("fake_sim", context=ros_context)
    executor.add_node(sim)
    uav = sim.create_publisher(Odometry, "/uav/odom", 10)
    hulls = [sim.create_publisher(Odometry, f"/usv_{i}/ground_truth/odom", 10) for i in (1, 2)]
    zero = np.zeros(3)
    with FoxgloveClient.connect(f"ws://127.0.0.1:{bridge.port}") as client:
        spin_until(executor, _pumping(client, lambda: ERROR_TOPIC in client.channels))
        assert client.channels[ERROR_TOPIC]["encoding"] == "json"
        client.subscribe(ERROR_TOPIC)
        spin_until(executor, _pumping(client, lambda: sim.count_subscribers("/uav/odom") == 1))
        k = 0

        def step() -> bool:  # UAV at (k, 1); USV 1 2 cm off its slot along x, USV 2 on its own
            nonlocal k
            k += 1
            t = k * 50_000_000
            uav.publish(b"\x00\x01\x00\x00 not an odometry")
            uav.publish(cv.odometry_cdr(t, "uav/base_link", np.array([k, 1.0, 30.0]), (0.0, 0.0, 0.0), zero, zero))
            hulls[0].publish(cv.odometry_cdr(t, "usv_1/base_link", np.array([k - 5.0 + 0.02, -4.0, 0.0]),
                                             (0.0, 0.0, 0.3), zero, zero))
            hulls[1].publish(cv.odometry_cdr(t, "usv_2/base_link", np.array([k - 10.0, 11.0, 0.0]),
                                             (0.0, 0.0, 0.0), zero, zero))
            client.pump(0.02)
            return bool(client.received(ERROR_TOPIC))
        spin_until(executor, step)
        errors = json.loads(client.received(ERROR_TOPIC)[0][1])
        assert errors["error_x_m"] == pytest.approx([0.02, 0.0], abs=1e-9)
        assert errors["error_y_m"] == pytest.approx([0.0, 0.0], abs=1e-9)
        assert errors["error_m"] == pytest.approx([0.02, 0.0], abs=1e-9) and errors["max_error_m"] == \
            pytest.approx(0.02, abs=1e-9)
        assert bridge.refused[("/uav/odom", MALFORMED)] >= 1


def test_an_address_it_cannot_serve_on_names_the_key(ros_context, bridge) -> None:
    for address, said in ((f"127.0.0.1:{bridge.port}", "cannot serve on"), ("no-port", "must be HOST:PORT")):
        with pytest.raises(ConfigError, match=f"parameter 'address': {said}"):
            FoxgloveBridge(context=ros_context, parameter_overrides=[Parameter("address", value=address)])
