"""The sim's messages: its publications and the messages of the world's present step (hawkeye_sim.world), and what
it reads of a USV's cmd_vel and lockstep ack. The sim node and the in-process mode publish and read the same."""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock as ClockMsg

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.stage import Port
from hawkeye_sim.plant import Plant

Answer = tuple[float, ...]  # a Twist's six components: what an ack and its cmd_vel must agree on


def outputs(n_usv: int) -> list[Port]:
    """The sim's publications, in the order `observations` gives their messages."""
    return [Port(topics.CLOCK, ClockMsg, QoSProfile(depth=10)), Port(topics.UAV_ODOM, Odometry),
            *[Port(topics.ground_truth(i + 1), Odometry) for i in range(n_usv)]]


def observations(plant: Plant) -> list[Any]:
    """The messages of the plant's present step, one per `outputs` port: /clock, the UAV's odometry, the USVs'
    ground truth (the odometries serialized: hawkeye_common.cdr)."""
    t_ns, uav = plant.t_ns, plant.uav
    msgs: list[Any] = [ClockMsg(clock=cv.to_stamp(t_ns)),
                       cv.odometry_cdr(t_ns, "uav/base_link", uav.position, tuple(uav.attitude), uav.velocity,
                                       uav.angular_velocity)]
    for i in range(plant.n_usv):
        x, y, yaw = plant.usv[i]
        velocity, w = plant.usv_velocity(i)
        msgs.append(cv.odometry_cdr(t_ns, f"{topics.usv_name(i + 1)}/base_link", np.array([x, y, 0.0]),
                                    (0.0, 0.0, float(yaw)), velocity, np.array([0.0, 0.0, w])))
    return msgs


def command(msg: Twist) -> tuple[float, float, Answer]:
    """(v m/s, w rad/s, the whole Twist) of a USV's cmd_vel: the unicycle's forward speed and turn rate."""
    return msg.linear.x, msg.angular.z, answer(msg)


def ack(msg: TwistStamped) -> tuple[int, Answer]:
    """(stamp ns, the Twist) of a USV's lockstep ack: the step it answers and the command it answered with."""
    return cv.to_ns(msg.header.stamp), answer(msg.twist)


def answer(t: Twist) -> Answer:
    return (t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z)
