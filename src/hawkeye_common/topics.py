"""Topic names (relative, so a whole graph can be pushed into a namespace) and QoS profiles shared by the nodes."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions

CLOCK = "/clock"
DIAGNOSTICS = "/diagnostics"
UAV_ODOM = "uav/odom"
IMAGE = "uav/camera/image_raw"
CAMERA_INFO = "uav/camera/camera_info"
# diagnostic_msgs/DiagnosticStatus, transient local: a node is built (its publications, their match counts, its
# subscriptions; see hawkeye_common.node_main); absolute, one topic for the whole graph, like /diagnostics.
NODE_READY = "/hawkeye/node_ready"
EVALUATOR_DONE = "evaluator/step_done"  # std_msgs/Header: the evaluator has every message of the stamped step

# Reliable with room for a slow recorder or evaluator; lockstep itself never has more than one step in flight.
STATE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=200)
# What comes over the UAV's radio in real time: best effort, as a reliable stream would hold every later frame back
# until a lost one is sent again.
RADIO_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST, depth=200)
IMAGE_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=20)
# What a publisher or subscription takes to let a params file set its reliability, history and depth, as ROS 2's
# `qos_overrides` parameters (`qos_overrides./usv_1/pose.subscription.reliability: best_effort`); every stage's
# ports take it. rclpy writes the overrides into the QoSProfile it is given: give it a copy, never a shared profile
# such as STATE_QOS.
OVERRIDABLE = QoSOverridingOptions.with_default_policies()
# Like /rosout: a subscriber that joins later (the sim, the recorder) still gets every announcement, in order.
NODE_READY_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=1000,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)


def usv_name(i: int) -> str:
    """Name (and namespace) of USV i, counted from 1 as in the paper."""
    return f"usv_{i}"


def usv_index(name: str) -> int:
    """The 0-based index of the USV named `name` (usv_name(i) -> i - 1); ValueError for another name."""
    prefix, _, number = name.partition("_")
    if prefix != "usv" or not number.isdigit() or int(number) < 1:
        raise ValueError(f"'{name}' is not a USV's name (usv_1, usv_2, ...)")
    return int(number) - 1


def ground_truth(i: int) -> str:
    return f"{usv_name(i)}/ground_truth/odom"


def pose(i: int) -> str:
    return f"{usv_name(i)}/pose"


def reference(i: int) -> str:
    return f"{usv_name(i)}/reference"


def cmd_vel(i: int) -> str:
    return f"{usv_name(i)}/cmd_vel"


# Controller internals (geometry_msgs/Vector3Stamped, x and y per world axis, z = 0), published on the controller
# node's private topics `~/<name>`, stamped with the frame they answer: for plots and analysis only.
CONTROLLER_STATE = {"S": "sliding_surface", "R": "gain_r", "Pi": "gain_pi"}


def controller_state(i: int, key: str) -> str:
    """Full name of USV i's controller internal `key` (one of CONTROLLER_STATE)."""
    return f"{usv_name(i)}/controller/{CONTROLLER_STATE[key]}"


def ack(i: int) -> str:
    """geometry_msgs/TwistStamped: the command just published on cmd_vel, stamped with the observation time it
    answers; the sim's lockstep barrier and the evaluator's record of which step a command belongs to."""
    return f"{usv_name(i)}/lockstep/ack"
