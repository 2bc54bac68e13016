"""What a busy message costs to write and to read: through rclpy's message objects, and as CDR bytes without them
(hawkeye_common.cdr, as the nodes do).

For a planner's reference (with the USV's own hull and two neighbours), an odometry and a pose report. Writing:
the message built from its numbers with rclpy's classes and `serialize_message`, against the bytes written from
the numbers. Reading: `deserialize_message` and the conversion to numpy (hawkeye_common.conversions), against the
same conversion from the bytes. Best of 5 repeats, in microseconds of this thread's CPU a message (other processes
on a shared machine do not count); each row's figures come from one run.

    .venv/bin/python benchmarks/messages.py [--number 2000]

Checked by test/bench/test_message_codec.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import time
import timeit
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, Transform, Twist, Vector3
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Header
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from hawkeye_common import cdr
from hawkeye_common import conversions as cv


def _header(stamp_ns: int, frame_id: str) -> Header:
    return Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame_id)


def _twist(r: tuple[float, ...]) -> Twist:
    return Twist(linear=Vector3(x=r[0], y=r[1], z=r[2]), angular=Vector3(x=r[3], y=r[4], z=r[5]))


def _pose(r: tuple[float, ...]) -> Pose:
    return Pose(position=Point(x=r[0], y=r[1], z=r[2]), orientation=Quaternion(x=r[3], y=r[4], z=r[5], w=r[6]))


Case = tuple[str, type, Callable[[], bytes], Callable[[], Any], Callable[[Any], Any], Callable[[bytes], Any]]


def _cases() -> list[Case]:
    """(name, type, the bytes from the numbers, the message built from the same numbers, the conversion of the
    message, that of the bytes)."""
    ref = cv.Reference(1_234_000_000, np.array([1.0, 2.0]), np.array([0.5, 0.1]), np.array([0.9, 2.0]),
                       np.array([0.5, 0.0]), np.array([4.0, 2.5]), own=np.array([0.8, 2.0, 0.3, 0.5, 0.1, 0.0]),
                       neighbours=np.array([[4.0, 2.0, 3.0, -1.0, 0.0, 0.1], [0.0, -3.0, -1.5, 0.0, 1.2, 0.0]]),
                       shares=np.array([0.5, 1.0]), neighbour_ids=(0, 2))
    traj = cdr.read_multi_dof_trajectory(cv.reference_cdr(ref, "usv_1"))

    def reference_msg() -> MultiDOFJointTrajectory:
        (point,) = traj.points
        return MultiDOFJointTrajectory(header=_header(traj.stamp_ns, traj.frame_id), joint_names=traj.joint_names,
                                       points=[MultiDOFJointTrajectoryPoint(
                                           transforms=[Transform(translation=Vector3(x=r[0], y=r[1], z=r[2]),
                                                                 rotation=Quaternion(x=r[3], y=r[4], z=r[5], w=r[6]))
                                                       for r in point.transforms],
                                           velocities=[_twist(r) for r in point.velocities])])

    odometry = (1_234_000_000, "usv_1/base_link", np.array([1.0, 2.0, 0.0]), (0.0, 0.0, 0.3),
                np.array([0.5, 0.1, 0.0]), np.array([0.0, 0.0, 0.2]))
    odom = cdr.read_odometry(cv.odometry_cdr(*odometry))

    def odometry_msg() -> Odometry:
        msg = Odometry(header=_header(odom.stamp_ns, odom.frame_id), child_frame_id=odom.child_frame_id)
        msg.pose.pose, msg.twist.twist = _pose(odom.pose), _twist(odom.twist)
        return msg

    pose = (1_234_000_000, np.array([1.0, 2.0, 0.3]))
    stamp, frame, fields = cdr.read_pose_stamped(cv.pose_stamped_cdr(*pose))
    return [("reference", MultiDOFJointTrajectory, lambda: cv.reference_cdr(ref, "usv_1"), reference_msg,
             cv.reference, cv.reference_from_cdr),
            ("odometry", Odometry, lambda: cv.odometry_cdr(*odometry), odometry_msg, cv.uav_observation,
             cv.uav_observation),
            ("pose", PoseStamped, lambda: cv.pose_stamped_cdr(*pose),
             lambda: PoseStamped(header=_header(stamp, frame), pose=_pose(fields)), cv.pose2d, cv.pose2d)]


def _us(stmt: Callable[[], Any], number: int) -> float:
    return min(timeit.repeat(stmt, timer=time.thread_time, number=number, repeat=5)) / number * 1e6


Row = tuple[str, int, float, float, float, float]


def figures(number: int) -> list[Row]:
    """Per message: (name, its bytes, us to write it through rclpy, as CDR bytes, us to read it through rclpy, from
    the bytes), each the best of 5 repeats of `number` calls."""
    rows = []
    for name, msg_type, write, build, convert, read in _cases():
        data = write()
        if deserialize_message(serialize_message(build()), msg_type) != deserialize_message(data, msg_type):
            raise RuntimeError(f"the {name} built with rclpy's classes is not the one written as bytes")
        rows.append((name, len(data), _us(lambda: serialize_message(build()), number), _us(write, number),
                     _us(lambda: convert(deserialize_message(data, msg_type)), number),
                     _us(lambda: read(data), number)))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--number", type=int, default=2000, help="calls per repeat")
    args = parser.parse_args(argv)
    print("us a message     bytes  write: rclpy   cdr   read: rclpy   cdr")
    for name, size, *us in figures(args.number):
        print(f"{name:16s} {size:5d}  {us[0]:11.1f} {us[1]:5.1f}  {us[2]:10.1f} {us[3]:5.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
