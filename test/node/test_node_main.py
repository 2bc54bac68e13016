"""Node-level tests of what every Hawk-eye node does: count what it publishes, announce itself with its match
counts, report the counts at the end; and of the sim's start barrier built on the announcements."""

from __future__ import annotations

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from rclpy.parameter import Parameter
from std_msgs.msg import String

from conftest import spin_until
from hawkeye_common import topics
from hawkeye_common.diagnostics import PUBLISHED_SUFFIX, RUN_COMPLETE, published_per_node, published_total
from hawkeye_common.node_main import HawkeyeNode
from hawkeye_common.readiness import Announcement
from hawkeye_common.topics import STATE_QOS
from hawkeye_sim.sim_node import SimNode


def _status(name: str, counts: dict[str, int]) -> DiagnosticStatus:
    return DiagnosticStatus(name=name, values=[KeyValue(key=t, value=str(n)) for t, n in counts.items()])


def test_published_counts_sums_the_last_report_of_each_node() -> None:
    reports = [
        _status("/a" + PUBLISHED_SUFFIX, {"/x": 1}),
        _status(RUN_COMPLETE, {"steps": 99}),  # not a publish report
        _status("/b" + PUBLISHED_SUFFIX, {"/x": 5, "/y": 2}),
        _status("/a" + PUBLISHED_SUFFIX, {"/x": 3, "/z": 1}),  # a's later report replaces its first
    ]
    assert published_per_node(reports) == {"/a": {"/x": 3, "/z": 1}, "/b": {"/x": 5, "/y": 2}}
    assert published_total(published_per_node(reports)) == {"/x": 8, "/y": 2, "/z": 1}


def _listen(node, msg_type, topic: str, qos) -> list:
    got: list = []
    node.create_subscription(msg_type, topic, got.append, qos)
    return got


def test_a_node_counts_announces_and_reports_what_it_publishes(ros_context, executor) -> None:
    talker = HawkeyeNode("talker", context=ros_context, namespace="/ns")
    pub = talker.create_counted_publisher(String, "chatter", 10)
    talker.create_subscription(String, "/input", lambda _m: None, 10)
    listener = rclpy.create_node("listener", context=ros_context)
    announcements = _listen(listener, DiagnosticStatus, topics.NODE_READY, topics.NODE_READY_QOS)
    reports = _listen(listener, DiagnosticArray, topics.DIAGNOSTICS, 10)
    executor.add_node(talker)
    executor.add_node(listener)

    talker.announce_ready()
    spin_until(executor, lambda: len(announcements) >= 1)
    first = Announcement.from_status(announcements[0])
    assert first.node == "/ns/talker"
    assert first.publications["/ns/chatter"] == "std_msgs/msg/String"
    assert first.subscriptions["/input"] == "std_msgs/msg/String"
    assert first.publications["/diagnostics"] == "diagnostic_msgs/msg/DiagnosticArray"
    assert "/parameter_events" not in first.publications  # rclpy's own publisher is not counted

    # A subscription that appears later is announced again as a higher match count.
    heard = _listen(listener, String, "/ns/chatter", 10)
    spin_until(executor, lambda: Announcement.from_status(announcements[-1]).subscribers_matched.get(
        "/ns/chatter") == 1)

    for k in range(3):
        pub.publish(String(data=str(k)))
    spin_until(executor, lambda: len(heard) == 3)
    assert talker.published["/ns/chatter"] == 3
    assert talker.report_published(timeout_s=10.0)
    spin_until(executor, lambda: len(reports) >= 1)
    (status,) = reports[-1].status
    assert status.name == "/ns/talker" + PUBLISHED_SUFFIX
    counts = {kv.key: int(kv.value) for kv in status.values}
    # The report counts itself on /diagnostics, and every announcement made so far.
    assert counts == {"/ns/chatter": 3, "/diagnostics": 1, topics.NODE_READY: len(announcements)}


def test_a_node_on_sim_time_stops_re_announcing_once_the_sim_steps(ros_context, executor) -> None:
    talker = HawkeyeNode("talker", context=ros_context, parameter_overrides=[Parameter("use_sim_time", value=True)])
    talker.create_counted_publisher(String, "chatter", 10)
    clock = rclpy.create_node("clock", context=ros_context)
    clock_pub = clock.create_publisher(ClockMsg, "/clock", 10)
    executor.add_node(talker)
    executor.add_node(clock)
    talker.announce_ready()
    assert talker._announce_timer is not None  # re-announcing while sim time stands at 0
    spin_until(executor, lambda: clock_pub.get_subscription_count() >= 1)
    talker.announce_ready()  # what the timer calls: sim time still 0, so it keeps on
    assert talker._announce_timer is not None
    clock_pub.publish(ClockMsg(clock=rclpy.time.Time(seconds=0, nanoseconds=50_000_000).to_msg()))
    spin_until(executor, lambda: talker._announce_timer is None)


def test_sim_holds_the_first_step_until_waited_nodes_announce_and_the_recorder_subscribes(ros_context,
                                                                                           executor) -> None:
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("wait_for_nodes", value="/watcher"), Parameter("recorder", value="/watcher"),
        Parameter("duration_s", value=1.0)])
    watcher = HawkeyeNode("watcher", context=ros_context)
    odom = _listen(watcher, Odometry, topics.UAV_ODOM, STATE_QOS)
    executor.add_node(sim)
    executor.add_node(watcher)
    checks: list[list[str]] = []
    pending = sim.barrier.pending
    sim.barrier.pending = lambda: checks.append(pending()) or checks[-1]  # type: ignore[method-assign]

    spin_until(executor, lambda: len(checks) >= 5)
    assert checks[-1] == ["announcement of /watcher"] and not odom

    # Announced, but as "recorder" it must also subscribe to every topic the sim and it publish.
    watcher.announce_ready()
    spin_until(executor, lambda: any(c and c[0].startswith("/watcher on ") for c in checks))
    assert not odom
    for pub in sim.counted:
        if pub.topic_name != "/" + topics.UAV_ODOM:
            watcher.create_subscription(pub.msg_type, pub.topic_name, lambda _m: None, STATE_QOS)
    spin_until(executor, lambda: len(odom) >= 1)
    assert checks[-1] == []
    assert sim.core.started


def test_a_recorder_limited_to_some_topics_holds_the_first_step_for_those_alone(ros_context, executor) -> None:
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("wait_for_nodes", value="/watcher"), Parameter("recorder", value="/watcher"),
        Parameter("recorder_topics", value=["/clock"]), Parameter("duration_s", value=1.0)])
    watcher = HawkeyeNode("watcher", context=ros_context)
    executor.add_node(sim)
    executor.add_node(watcher)
    watcher.announce_ready()
    spin_until(executor, lambda: sim.barrier.pending() == ["/watcher on /clock"])
    assert not sim.core.started
    clock = _listen(watcher, ClockMsg, "/clock", 10)
    spin_until(executor, lambda: len(clock) >= 1)
    assert sim.core.started


def test_a_container_names_its_members_as_module_stage_and_node():
    from hawkeye_common.stage_container import main, parse_member
    from hawkeye_control.controller_node import ControllerStage

    assert parse_member("hawkeye_control.controller_node:ControllerStage=usv_2/controller") == (
        ControllerStage, "controller", "/usv_2")
    assert parse_member("hawkeye_control.controller_node:ControllerStage=/planner")[1:] == ("planner", "/")
    for spec, message in (("hawkeye_control.controller_node=planner", "is not MODULE:STAGE=NAME"),
                          ("hawkeye_control.nothing:Stage=x", "No module named"),
                          ("hawkeye_control.controller_node:UsvController=x", "is not a Stage")):
        with pytest.raises(ValueError, match=message):
            parse_member(spec)
    assert main(["stage_container", "--ros-args"]) == 2
