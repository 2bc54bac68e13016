"""`hawkeye bag play`: a bag's serialized CDR messages republished as they were recorded (no decode/encode), with
their original spacing in log time divided by the rate.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import TYPE_CHECKING

from mcap.reader import make_reader

from hawkeye_common.dds import default_environment
from hawkeye_bag.messages import message_class
from hawkeye_tools.bag_info import BagError, bag_mcap_file, read_info

if TYPE_CHECKING:
    from builtin_interfaces.msg import Time


def play(bag_dir: Path, rate: float = 1.0, clock: bool = False, topics: list[str] | None = None,
         wait_for_subscribers_s: float = 2.0, loop: bool = False, start_offset_s: float = 0.0) -> int:
    """Republish the bag's messages with their recorded spacing, from `start_offset_s` (s) after the bag's first
    message, again and again with `loop` (until Ctrl-C); returns the number published. Playing starts once every
    topic has a subscriber, or after wait_for_subscribers_s (s) at the latest. With `clock` the player's own /clock
    takes the place of a recorded one, so that the nodes see one clock."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    if rate <= 0:
        raise BagError(f"--rate must be > 0, got {rate}")
    if start_offset_s < 0:
        raise BagError(f"--start-offset must be >= 0 s, got {start_offset_s}")
    info = read_info(bag_dir)
    known = {t.name for t in info.topics}
    wanted = set(topics) if topics else known
    unknown = wanted - known
    if unknown:
        raise BagError(f"topics not in the bag: {', '.join(sorted(unknown))}")
    if clock:
        wanted.discard("/clock")
    default_environment()
    rclpy.init()
    node = rclpy.create_node("hawkeye_bag_player")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
    pubs = {t.name: node.create_publisher(message_class(t.type), t.name, qos)
            for t in info.topics if t.name in wanted and t.type.count("/") == 2}
    clock_pub = node.create_publisher(Clock, "/clock", 10) if clock else None
    sent = 0
    try:
        deadline = time.monotonic() + wait_for_subscribers_s
        while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.05)
        start_ns = info.start_ns + round(start_offset_s * 1e9)
        while True:
            t0_wall, t0_bag = time.monotonic(), None
            with open(bag_mcap_file(bag_dir), "rb") as f:
                for _schema, channel, message in make_reader(f).iter_messages(topics=sorted(pubs),
                                                                              start_time=start_ns):
                    if t0_bag is None:
                        t0_bag = message.log_time
                    due = t0_wall + (message.log_time - t0_bag) / 1e9 / rate
                    while (wait := due - time.monotonic()) > 0:
                        rclpy.spin_once(node, timeout_sec=min(wait, 0.05))
                    if clock_pub is not None:
                        clock_pub.publish(Clock(clock=_stamp(message.log_time)))
                    pubs[channel.topic].publish(message.data)
                    sent += 1
            if not loop or t0_bag is None:
                break
        for pub in pubs.values():
            pub.wait_for_all_acked()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return sent


def _stamp(ns: int) -> Time:
    """The ROS time of ns nanoseconds."""
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
