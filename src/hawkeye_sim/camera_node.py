"""Simulated hawk-eye camera: renders the true scene at each sim step and publishes it as sensor_msgs/Image (rgb8)
with its CameraInfo, stamped with the step's time. It reads ground truth: it is part of the simulated world. The
work is hawkeye_sim.camera_sim.CameraSimulator."""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import Params
from hawkeye_common.scene import AppearanceConfig, CameraConfig
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.usv import HullConfig
from hawkeye_common.stage_node import run_stage
from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig
from hawkeye_sim.sea import RandomSea, SeaConfig

OPTICAL_FRAME = "uav/camera_optical_frame"


def _hull_state(data: bytes) -> tuple[np.ndarray, np.ndarray]:
    """A hull's [x, y, yaw] and [vx, vy, yaw rate] (world frame) from its ground truth's CDR."""
    return cv.odometry_pose2d(data), cv.odometry_rates2d(data)


def _hull_pose(data: bytes) -> tuple[np.ndarray, None]:
    """_hull_state without the rates, for a camera that needs none (no exposure blur)."""
    return cv.odometry_pose2d(data), None


class CameraStage(Stage):
    name = "camera"
    latest_only = True

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        self.cfg = params.config(RenderConfig)
        self.camera = params.config(CameraConfig, "camera.")
        look = params.config(AppearanceConfig, "appearance.")
        # The same sea as the sim's (set the camera's sea.* as the sim's): the waves the camera sees.
        sea = RandomSea(params.config(SeaConfig, "sea."))
        n = self.cfg.n_usv
        self.sim = CameraSimulator(self.cfg, self.camera, look.hulls(n, params.config(HullConfig, "hull.")),
                                   tuple(look.sea_rgb), sea)
        hull = _hull_state if self.cfg.exposure_s > 0.0 else _hull_pose
        self.inputs = {"uav": Port(topics.UAV_ODOM, Odometry, raw=True, read=cv.uav_observation),
                       **{i: Port(topics.ground_truth(i + 1), Odometry, raw=True, read=hull) for i in range(n)}}
        self.outputs = [Port(topics.CAMERA_INFO, CameraInfo), Port(topics.IMAGE, Image, topics.IMAGE_QOS)]
        intr = self.camera.intrinsics
        logger.info(f"{intr.width_px}x{intr.height_px} px, fx = {intr.fx:.2f} px, {n} hulls")
        if self.cfg.wave_texture_contrast > 0.0 and sea.calm:
            logger.warning("wave_texture_contrast > 0 but the camera's sea.spectrum is none: a flat sea (give the "
                           "camera the sim's sea.* parameters)")

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        n = self.cfg.n_usv
        uav = msgs["uav"]
        states = np.array([msgs[i][0] for i in range(n)])
        rates = np.array([msgs[i][1] for i in range(n)]) if self.cfg.exposure_s > 0.0 else None
        rgb = self.sim.frame(stamp_ns, uav.position, uav.attitude, states, uav.velocity, rates)
        intr = self.camera.intrinsics
        info = cv.camera_info_msg(stamp_ns, OPTICAL_FRAME, intr.width_px, intr.height_px, intr.fx, intr.fy,
                                  intr.cx, intr.cy)
        return Answer([info, cv.image_msg(stamp_ns, OPTICAL_FRAME, rgb)])


def main(argv: list[str] | None = None) -> int:
    return run_stage(CameraStage, argv)


if __name__ == "__main__":
    sys.exit(main())
