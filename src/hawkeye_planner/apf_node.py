"""APF planner node: from the UAV's odometry (the virtual leader is its ground projection) and the USV pose
estimates of one frame, publishes every USV's reference on `usv_<i>/reference`
(trajectory_msgs/MultiDOFJointTrajectory, see docs/interfaces.md). Sees no ground truth."""

from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.usv import ControlPointConfig, UsvLimits
from hawkeye_planner.apf import ApfConfig
from hawkeye_planner.formation import FormationConfig
from hawkeye_planner.planner import FormationPlanner, PlannerConfig


class PlannerNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("planner", **kwargs)
        self.formation = declare_config(self, FormationConfig, "formation.")
        self.apf = declare_config(self, ApfConfig, "apf.")
        self.cfg = declare_config(self, PlannerConfig)
        self.core = FormationPlanner(self.cfg, self.formation, self.apf,
                                     declare_config(self, FlightPlanConfig, "flight_plan."),
                                     declare_config(self, UsvLimits), declare_config(self, ControlPointConfig))
        self._prev_stamp: int | None = None
        n = self.formation.n_usv
        self.out = OutputCache([self.create_publisher(MultiDOFJointTrajectory, topics.reference(i + 1),
                                                      topics.STATE_QOS) for i in range(n)])
        self.join = StampJoin(["uav", *range(n)], self._plan, self.out.publish)
        self.create_subscription(Odometry, topics.UAV_ODOM, lambda m: self._on("uav", m), topics.STATE_QOS)
        for i in range(n):
            self.create_subscription(PoseStamped, topics.pose(i + 1), lambda m, i=i: self._on(i, m),
                                     topics.STATE_QOS)
        self.get_logger().info(f"{n} USVs, slots {self.formation.slots.tolist()} m, APF a={self.apf.a} "
                               f"b={self.apf.b} c={self.apf.c}")

    def _on(self, key: object, msg) -> None:
        self.join.add(key, cv.to_ns(msg.header.stamp), msg)

    def _plan(self, stamp_ns: int, msgs: dict) -> None:
        n = self.formation.n_usv
        try:
            uav = cv.uav_observation(msgs["uav"])
            poses = np.full((n, 3), np.nan)
            for i in range(n):
                pose = cv.pose2d(msgs[i])
                if pose is not None:
                    poses[i] = pose
        except cv.MessageError as exc:
            self.get_logger().warn(f"inputs at {stamp_ns * 1e-9:.3f} s dropped: {exc}", throttle_duration_sec=1.0)
            return
        dt = 0.0 if self._prev_stamp is None else (stamp_ns - self._prev_stamp) * 1e-9
        self._prev_stamp = stamp_ns
        out = self.core.plan(uav.position[:2], uav.velocity[:2], uav.acceleration_xy, poses, dt)
        intercepts = self.core.intercepts(stamp_ns * 1e-9, uav.position[:2], poses)
        refs = []
        for i in range(n):
            # A USV not seen in this frame still gets its slot; its feed-forward then lacks the APF terms.
            vel = out.velocity[i] if np.all(np.isfinite(out.velocity[i])) else out.slot_velocity[i]
            ref = cv.Reference(stamp_ns, out.point[i], vel, out.slot[i], out.slot_velocity[i], intercepts[i])
            refs.append(cv.reference_msg(ref, topics.usv_name(i + 1)))
        self.out.set(refs)


def main(argv: list[str] | None = None) -> int:
    return run(PlannerNode, "planner", argv)


if __name__ == "__main__":
    sys.exit(main())
