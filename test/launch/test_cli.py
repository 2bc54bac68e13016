"""The `hawkeye` command against a live graph: a publisher in this process, the command as a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest
import rclpy
import yaml
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.executors import SingleThreadedExecutor

# Multi-process runs; the module's tests share fixed DDS domains, so they run in one pytest-xdist worker.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("domain 153")]

DOMAIN = 153
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"


def _reject_negative_gain(params: list) -> SetParametersResult:
    for p in params:
        if p.name == "gain" and p.value < 0.0:
            return SetParametersResult(successful=False, reason="gain must be non-negative")
    return SetParametersResult(successful=True)


@pytest.fixture(scope="module")
def chatter():
    """A node publishing geometry_msgs/Twist on /chatter at 50 Hz and a node with parameters
    (/usv_1/controller), spun in a background thread; yields their context."""
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN)
    node = rclpy.create_node("talker", context=ctx)
    pub = node.create_publisher(Twist, "/chatter", 10)
    msg = Twist()
    msg.linear.x, msg.angular.z = 0.75, -0.25
    node.create_timer(0.02, lambda: pub.publish(msg))
    controller = rclpy.create_node("controller", namespace="/usv_1", context=ctx)
    controller.declare_parameter("gain", 1.5, ParameterDescriptor(description="the law's gain [1/s]",
                                                                  floating_point_range=[FloatingPointRange(
                                                                      from_value=-100.0, to_value=100.0)]))
    controller.declare_parameter("mode", "auto")
    controller.declare_parameter("limits.max_speed_mps", 2.0)
    controller.add_on_set_parameters_callback(_reject_negative_gain)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    executor.add_node(controller)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    yield ctx
    executor.shutdown()
    controller.destroy_node()
    node.destroy_node()
    ctx.try_shutdown()
    thread.join(timeout=5)


ENV = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def hawkeye(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hawkeye_tools.cli", *args], capture_output=True, text=True,
                          env=ENV, timeout=timeout)


def hawkeye_all(*commands: tuple[str, ...], timeout: float = 60) -> list[subprocess.CompletedProcess]:
    """Several commands at once: the unknown-name ones mostly wait out the discovery timeout."""
    procs = [subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", *c], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=ENV) for c in commands]
    outputs = [p.communicate(timeout=timeout) for p in procs]
    return [subprocess.CompletedProcess(p.args, p.returncode, *out) for p, out in zip(procs, outputs)]


def assert_one_line_error(out: subprocess.CompletedProcess, *words: str) -> None:
    assert out.returncode == 1, out.stdout + out.stderr
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hawkeye: "), out.stderr
    for word in words:
        assert word in lines[0]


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


def test_topic_echo_takes_what_a_latched_publisher_keeps_and_a_type_before_any_publisher(chatter):
    from rclpy.qos import DurabilityPolicy, QoSProfile

    node = rclpy.create_node("latcher", context=chatter)
    latched = node.create_publisher(Twist, "/latched", QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    msg = Twist()
    msg.linear.x = 4.5
    latched.publish(msg)  # once, before anybody listens
    executor = SingleThreadedExecutor(context=chatter)
    executor.add_node(node)
    try:
        out = hawkeye("topic", "echo", "/latched", "--once", "--field", "linear.x")
        assert out.returncode == 0 and out.stdout.split() == ["4.5", "---"], out.stderr
        early = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", "topic", "echo", "/not_yet",
                                  "geometry_msgs/msg/Twist", "--once", "--field", "angular.z"],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        later = node.create_publisher(Twist, "/not_yet", 10)
        msg.angular.z = -2.0
        deadline = time.monotonic() + 30.0
        while early.poll() is None and time.monotonic() < deadline:
            later.publish(msg)
            executor.spin_once(timeout_sec=0.1)
        out, err = early.communicate(timeout=30)
        assert early.returncode == 0 and out.split() == ["-2.0", "---"], err
    finally:
        executor.shutdown()
        node.destroy_node()


def test_topic_hz_reports_statistics(chatter):
    out = hawkeye("topic", "hz", "/chatter", "--duration", "2.5", "--window", "20")
    assert out.returncode == 0, out.stderr
    assert "average rate:" in out.stdout and "window: " in out.stdout


def test_topic_hz_by_header_stamp_and_topic_delay(chatter):
    """Messages sent at 20 Hz of the wall clock whose stamps step 0.1 s: hz by header stamp says 10 Hz. Messages
    stamped 0.25 s before they are sent: delay says at least that."""
    from geometry_msgs.msg import PoseStamped

    node = rclpy.create_node("stamper", context=chatter)
    pub = node.create_publisher(PoseStamped, "/stamped", 10)
    start, sent = time.time(), [0]

    def send() -> None:
        msg = PoseStamped()
        stamp_s = start + 0.1 * sent[0]
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(stamp_s % 1 * 1e9)
        sent[0] += 1
        pub.publish(msg)

    def lagging() -> None:
        msg = PoseStamped()
        stamp_s = time.time() - 0.25
        msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), int(stamp_s % 1 * 1e9)
        late.publish(msg)

    late = node.create_publisher(PoseStamped, "/late", 10)
    node.create_timer(0.05, send)
    node.create_timer(0.05, lagging)
    executor = SingleThreadedExecutor(context=chatter)
    executor.add_node(node)
    try:
        procs = [subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", "topic", *args, "--duration", "3"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
                 for args in (("hz", "/stamped", "--header-stamp"), ("delay", "/late"))]
        deadline = time.monotonic() + 60
        while any(p.poll() is None for p in procs) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.01)
        (hz, hz_err), (delay, delay_err) = (p.communicate(timeout=10) for p in procs)
    finally:
        executor.shutdown()
        node.destroy_node()
    rates = [float(line.split()[-1]) for line in hz.splitlines() if line.startswith("average rate:")]
    assert rates and rates[-1] == pytest.approx(10.0, rel=1e-3), hz + hz_err
    delays = [float(line.split()[-1]) for line in delay.splitlines() if line.startswith("average delay:")]
    assert delays and 0.25 <= delays[-1] < 1.0, delay + delay_err  # the lag, and the transport on top of it
    no_header = hawkeye("topic", "delay", "/chatter", "--duration", "1")
    assert_one_line_error(no_header, "/chatter", "no header")


def test_node_list_and_unknown_topic(chatter):
    assert "/talker" in hawkeye("node", "list").stdout.split()
    out = hawkeye("topic", "echo", "/no_such_topic", "--once")
    assert out.returncode == 1
    assert out.stderr.strip() == "hawkeye: topic '/no_such_topic' does not appear to be published yet"


def test_message_yaml_summarises_long_arrays():
    from sensor_msgs.msg import Image

    from hawkeye_tools.message_yaml import message_yaml

    img = Image(height=2, width=2, encoding="rgb8", step=6, data=bytes(12))
    doc = yaml.safe_load(message_yaml(img))
    assert doc["encoding"] == "rgb8" and doc["data"] == [0] * 12
    img.data = bytes(300)
    assert yaml.safe_load(message_yaml(img))["data"] == "<sequence of 300 values>"
    assert yaml.safe_load(message_yaml(Image(data=bytes(3)), no_arr=True))["data"] == "<sequence of 3 values>"


def test_topic_info_counts_and_verbose_qos(chatter):
    out = hawkeye("topic", "info", "/chatter")
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == ["Type: geometry_msgs/msg/Twist", "Publisher count: 1", "Subscription count: 0"]
    verbose = hawkeye("topic", "info", "/chatter", "-v").stdout
    assert "Node name: talker" in verbose and "Endpoint type: PUBLISHER" in verbose
    # DDS discovery does not carry a remote endpoint's history, so only reliability is checked
    assert "  Reliability: RELIABLE" in verbose and "  History (Depth): " in verbose


def test_topic_bw_prints_rate_line(chatter):
    out = hawkeye("topic", "bw", "/chatter", "--duration", "2.5", "--window", "20")
    assert out.returncode == 0, out.stderr
    rate_lines = [line for line in out.stdout.splitlines() if "/s from " in line]
    assert rate_lines and rate_lines[-1].endswith(" messages")
    # a serialized Twist is 4 bytes of CDR header + 6 float64
    assert "Message size mean: 52.00 B min: 52.00 B max: 52.00 B" in out.stdout


def test_topic_pub_once_is_received(chatter):
    node = rclpy.create_node("listener", context=chatter)
    received: list[Twist] = []
    node.create_subscription(Twist, "/hawkeye_pub_test", received.append, 10)
    executor = SingleThreadedExecutor(context=chatter)
    executor.add_node(node)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", "topic", "pub", "/hawkeye_pub_test",
                                 "geometry_msgs/msg/Twist", "{linear: {x: 2, y: -0.5}, angular: {z: 1.25}}", "--once"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        deadline = time.monotonic() + 30.0
        while not received and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        executor.spin_once(timeout_sec=0.0)  # a message that arrived as the publisher exited
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert len(received) == 1
        msg = received[0]
        assert (msg.linear.x, msg.linear.y, msg.linear.z, msg.angular.z) == (2.0, -0.5, 0.0, 1.25)
    finally:
        executor.shutdown()
        node.destroy_node()


def test_topic_pub_stamps_auto_headers_as_each_message_goes(chatter):
    from geometry_msgs.msg import PoseStamped

    node = rclpy.create_node("stamp_listener", context=chatter)
    received: list = []
    node.create_subscription(PoseStamped, "/hawkeye_stamped", received.append, 10)
    executor = SingleThreadedExecutor(context=chatter)
    executor.add_node(node)
    try:
        before = time.time()
        proc = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", "topic", "pub", "/hawkeye_stamped",
                                 "geometry_msgs/msg/PoseStamped", "{header: auto, pose: {position: {x: 1}}}",
                                 "-r", "20", "-t", "3", "-w", "1"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ENV)
        deadline = time.monotonic() + 30.0
        while len(received) < 3 and time.monotonic() < deadline and proc.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        executor.spin_once(timeout_sec=0.0)
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0 and len(received) == 3, err
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in received]
        assert before - 1.0 < stamps[0] < stamps[1] < stamps[2] < time.time() + 1.0  # the wall clock, each its own
    finally:
        executor.shutdown()
        node.destroy_node()


def test_set_message_fields_nested_and_errors():
    from geometry_msgs.msg import PoseArray

    from hawkeye_tools.cli_error import CliError
    from hawkeye_tools.message_yaml import set_message_fields

    msg = set_message_fields(PoseArray(), {"header": {"frame_id": "map", "stamp": {"sec": 3}},
                                           "poses": [{"position": {"x": 1}}, {"orientation": {"w": 0.5}}]})
    assert msg.header.frame_id == "map" and msg.header.stamp.sec == 3
    assert [p.position.x for p in msg.poses] == [1.0, 0.0] and msg.poses[1].orientation.w == 0.5
    with pytest.raises(CliError, match="'poses\\[0\\].position.q'"):
        set_message_fields(PoseArray(), {"poses": [{"position": {"q": 1}}]})
    with pytest.raises(CliError, match="'header.frame_id' needs a string"):
        set_message_fields(PoseArray(), {"header": {"frame_id": 7}})
    with pytest.raises(CliError, match="'header.stamp.sec' needs an integer"):
        set_message_fields(PoseArray(), {"header": {"stamp": {"sec": 1.5}}})
    # `auto` for a Header and `now` for a Time: stamped as each message is sent, by the setters handed back.
    from builtin_interfaces.msg import Time

    stamps: list = []
    msg = set_message_fields(PoseArray(), {"header": "auto"}, stamps=stamps)
    other = set_message_fields(PoseArray(), {"header": {"frame_id": "map", "stamp": "now"}}, stamps=stamps)
    for stamp in stamps:
        stamp(Time(sec=12, nanosec=34))
    assert (msg.header.stamp.sec, other.header.stamp.nanosec, other.header.frame_id) == (12, 34, "map")
    with pytest.raises(CliError, match="'header'.*only pub"):
        set_message_fields(PoseArray(), {"header": "auto"})
    assert set_message_fields(PoseArray(), {"header": {"frame_id": "now"}}, stamps=[]).header.frame_id == "now"


def test_node_info_lists_endpoints(chatter):
    out = hawkeye("node", "info", "/talker")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "/talker"
    publishers = lines[lines.index("  Publishers:") + 1:lines.index("  Service Servers:")]
    assert "    /chatter: geometry_msgs/msg/Twist" in publishers
    servers = lines[lines.index("  Service Servers:") + 1:lines.index("  Service Clients:")]
    assert "    /talker/get_parameters: rcl_interfaces/srv/GetParameters" in servers


def test_param_list_get_set_dump(chatter):
    node = "/usv_1/controller"
    names = hawkeye("param", "list", node).stdout.split()
    assert {"gain", "mode", "limits.max_speed_mps", "use_sim_time"} <= set(names)
    assert hawkeye("param", "get", node, "gain").stdout.strip() == "Double value is: 1.5"
    out = hawkeye("param", "set", node, "gain", "2.25")
    assert out.returncode == 0, out.stderr
    assert hawkeye("param", "get", node, "gain", "--hide-type").stdout.strip() == "2.25"
    rejected, undeclared, unset = hawkeye_all(("param", "set", node, "gain", "-1.0"),
                                              ("param", "set", node, "no_such_param", "1"),
                                              ("param", "get", node, "no_such_param"))
    assert_one_line_error(rejected, "gain must be non-negative")
    assert_one_line_error(undeclared, "no_such_param")
    assert_one_line_error(unset, "no_such_param")
    described = hawkeye("param", "describe", node, "gain", "mode")
    assert described.returncode == 0, described.stderr
    assert described.stdout.splitlines() == [
        "Parameter name: gain", "  Type: double", "  Description: the law's gain [1/s]", "  Constraints:",
        "    Min value: -100.0", "    Max value: 100.0", "Parameter name: mode", "  Type: string", "  Constraints:"]
    assert_one_line_error(hawkeye("param", "describe", node, "no_such_param"), "no_such_param")
    dump = hawkeye("param", "dump", node)
    assert dump.returncode == 0, dump.stderr
    params = yaml.safe_load(dump.stdout)[node]["ros__parameters"]
    assert params["gain"] == 2.25 and params["mode"] == "auto"
    assert params["limits"] == {"max_speed_mps": 2.0}


def test_unknown_node_topic_type_and_field_errors(chatter):
    cases = {("node", "info", "/usv_9/nobody"): "/usv_9/nobody",
             ("param", "list", "/usv_9/nobody"): "/usv_9/nobody",
             ("topic", "info", "/no_such_topic"): "/no_such_topic",
             ("topic", "pub", "/x", "no_pkg/msg/Nope", "{}", "--once"): "no_pkg/msg/Nope",
             ("topic", "pub", "/x", "geometry_msgs/msg/Twist", "{linear: {q: 1}}", "--once"): "linear.q"}
    for out, word in zip(hawkeye_all(*cases), cases.values()):
        assert_one_line_error(out, word)


def test_offline_verbs_need_no_graph(tmp_path):
    from hawkeye_bag.writer import BagWriter

    with BagWriter(tmp_path / "b") as bag:
        bag.add_topic("/x", "geometry_msgs/msg/Twist")
    out = hawkeye("bag", "info", str(tmp_path / "b"))
    assert out.returncode == 0 and "Storage id:        mcap" in out.stdout
    assert hawkeye("analyze", str(tmp_path / "nothing")).returncode == 1
    shown = hawkeye("interface", "show", "geometry_msgs/msg/Twist")
    assert shown.returncode == 0 and shown.stdout.startswith("# This expresses velocity")
    assert "\tfloat64 x" in shown.stdout


def test_bag_record_records_until_ctrl_c(chatter, tmp_path):
    """`hawkeye bag record TOPIC -o DIR` subscribes, and Ctrl-C finishes a bag holding every acknowledged message."""
    import signal

    from rclpy.duration import Duration

    from hawkeye_tools.bag_info import read_info

    node = rclpy.create_node("cli_record_source", context=chatter)
    pub = node.create_publisher(Twist, "/cli_record", 50)
    executor = SingleThreadedExecutor(context=chatter)  # this node's own; the fixture's thread spins the others
    executor.add_node(node)
    bag = tmp_path / "recorded"
    proc = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.cli", "bag", "record", "/cli_record", "-o",
                             str(bag)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV)
    try:
        deadline = time.monotonic() + 60
        while pub.get_subscription_count() == 0:
            assert proc.poll() is None and time.monotonic() < deadline, "the recorder never subscribed"
            executor.spin_once(timeout_sec=0.05)
        for k in range(20):
            msg = Twist()
            msg.linear.x = float(k)
            pub.publish(msg)
        assert pub.wait_for_all_acked(Duration(seconds=30))
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        executor.shutdown()
        node.destroy_node()
    assert proc.returncode == 0, err
    assert {t.name: t.count for t in read_info(bag).topics}["/cli_record"] == 20
    usage = hawkeye("bag", "record", "-o", str(tmp_path / "never"))
    assert usage.returncode == 2 and "either -a/--all, or topics and/or -e/--regex" in usage.stderr
