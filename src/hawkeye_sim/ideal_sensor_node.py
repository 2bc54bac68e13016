"""Ideal sensor: publishes the USVs' true poses on the detector's topics (`usv_<i>/pose`, stamped with the step's
time), so that a scenario can run the paper's MATLAB terms (known positions) with the same planner and
controllers. Selected with `perception: ideal` in a scenario file."""

from __future__ import annotations

import sys
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import param, require
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config


@dataclass(frozen=True)
class IdealSensorConfig:
    n_usv: int = param(4, "number of USVs")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")


class IdealSensorNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("ideal_sensor", **kwargs)
        self.cfg = declare_config(self, IdealSensorConfig)
        n = self.cfg.n_usv
        self.out = OutputCache([self.create_publisher(PoseStamped, topics.pose(i + 1), topics.STATE_QOS)
                                for i in range(n)])
        self.join = StampJoin(range(n), self._publish, self.out.publish)
        for i in range(n):
            self.create_subscription(Odometry, topics.ground_truth(i + 1),
                                     lambda m, i=i: self.join.add(i, cv.to_ns(m.header.stamp), m), topics.STATE_QOS)

    def _publish(self, stamp_ns: int, msgs: dict) -> None:
        self.out.set([cv.pose_stamped(stamp_ns, cv.odometry_pose2d(msgs[i])) for i in range(self.cfg.n_usv)])


def main(argv: list[str] | None = None) -> int:
    return run(IdealSensorNode, "ideal_sensor", argv)


if __name__ == "__main__":
    sys.exit(main())
