"""Ideal sensor: publishes the USVs' true poses on the detector's topics (`usv_<i>/pose`, stamped with the step's
time), so that a scenario can run the paper's MATLAB terms (known positions) with the same planner and
controllers. Selected with `perception: ideal` in a scenario file."""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params, param, require
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.stage_node import run_stage


@dataclass(frozen=True)
class IdealSensorConfig:
    n_usv: int = param(4, "number of USVs")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")


class IdealSensorStage(Stage):
    name = "ideal_sensor"

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        n = params.config(IdealSensorConfig).n_usv
        self.inputs = {i: Port(topics.ground_truth(i + 1), Odometry, raw=True, read=cv.odometry_pose2d)
                       for i in range(n)}
        self.outputs = [Port(topics.pose(i + 1), PoseStamped) for i in range(n)]

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        return Answer([cv.pose_stamped_cdr(stamp_ns, msgs[i]) for i in range(len(self.outputs))])


def main(argv: list[str] | None = None) -> int:
    return run_stage(IdealSensorStage, argv)


if __name__ == "__main__":
    sys.exit(main())
