"""APF planner node: from the UAV's odometry (the virtual leader is its ground projection) and the USV pose
estimates of one frame, publishes every USV's reference on `usv_<i>/reference`
(trajectory_msgs/MultiDOFJointTrajectory: the control point's reference, the slot and the intercept point; see
hawkeye_common.conversions.reference_msg; written serialized, reference_cdr). The work is
hawkeye_planner.planner.FormationPlanner. Sees no ground truth."""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params
from hawkeye_common.flight_plan import FlightPlanConfig, TrackingLawConfig
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.stage_node import run_stage
from hawkeye_common.usv import ControlPointConfig, SafetyConfig, UsvLimits
from hawkeye_planner.apf import ApfConfig
from hawkeye_planner.formation import FormationConfig
from hawkeye_planner.planner import FormationPlanner, PlannerConfig


class PlannerStage(Stage):
    name = "planner"

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        self.logger = logger
        self.formation = params.config(FormationConfig, "formation.")
        apf = params.config(ApfConfig, "apf.")
        self.core = FormationPlanner(params.config(PlannerConfig), self.formation, apf,
                                     params.config(FlightPlanConfig, "flight_plan."), params.config(UsvLimits),
                                     params.config(ControlPointConfig), params.config(SafetyConfig, "safety."),
                                     params.config(TrackingLawConfig, "uav."))
        n = self.formation.n_usv
        # All read from their CDR (hawkeye_common.cdr): rclpy's message objects cost more than the planning.
        self.inputs = {"uav": Port(topics.UAV_ODOM, Odometry, raw=True, read=cv.uav_observation),
                       **{i: Port(topics.pose(i + 1), PoseStamped, raw=True, read=cv.pose2d) for i in range(n)}}
        self.outputs = [Port(topics.reference(i + 1), MultiDOFJointTrajectory) for i in range(n)]
        logger.info(f"{n} USVs, slots {self.formation.slots.tolist()} m, APF a={apf.a} b={apf.b} c={apf.c}")

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        poses = np.full((self.formation.n_usv, 3), np.nan)  # NaN rows: not seen
        for i in range(len(poses)):
            if msgs[i] is not None:
                poses[i] = msgs[i]
        refs = self.core.step(stamp_ns, msgs["uav"], poses)
        return Answer([cv.reference_cdr(ref, topics.usv_name(i + 1)) for i, ref in enumerate(refs)])


def main(argv: list[str] | None = None) -> int:
    return run_stage(PlannerStage, argv)


if __name__ == "__main__":
    sys.exit(main())
