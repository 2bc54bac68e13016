"""Simulated hawk-eye camera: renders the true scene at each sim step and publishes it as sensor_msgs/Image (rgb8)
with its CameraInfo, stamped with the step's time. It reads ground truth: it is part of the simulated world."""

from __future__ import annotations

import sys

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config
from hawkeye_common.scene import AppearanceConfig, CameraConfig
from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig
from hawkeye_sim.sea import RandomSea, SeaConfig

__all__ = ["CameraNode", "RenderConfig", "main"]

OPTICAL_FRAME = "uav/camera_optical_frame"


class CameraNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("camera", **kwargs)
        self.cfg = declare_config(self, RenderConfig)
        self.camera = declare_config(self, CameraConfig, "camera.")
        self.look = declare_config(self, AppearanceConfig, "appearance.")
        # The same sea as the sim's (set the camera's sea.* as the sim's): the waves the camera sees.
        self.sea = RandomSea(declare_config(self, SeaConfig, "sea."))
        n = self.cfg.n_usv
        intr = self.camera.intrinsics
        self.sim = CameraSimulator(self.cfg, self.camera, self.look.hulls(n), tuple(self.look.sea_rgb), self.sea)
        self.out = OutputCache([self.create_publisher(CameraInfo, topics.CAMERA_INFO, topics.STATE_QOS),
                                self.create_publisher(Image, topics.IMAGE, topics.IMAGE_QOS)])
        self.join = StampJoin(["uav", *range(n)], self.latest_only(self._render), self.out.publish)
        self.create_subscription(Odometry, topics.UAV_ODOM, lambda m: self._on_odom("uav", m), topics.STATE_QOS)
        for i in range(n):
            self.create_subscription(Odometry, topics.ground_truth(i + 1), lambda m, i=i: self._on_odom(i, m),
                                     topics.STATE_QOS)
        self.get_logger().info(f"{intr.width_px}x{intr.height_px} px, fx = {intr.fx:.2f} px, {n} hulls")
        if self.cfg.wave_texture_contrast > 0.0 and self.sea.calm:
            self.get_logger().warn("wave_texture_contrast > 0 but the camera's sea.spectrum is none: a flat sea "
                                   "(give the camera the sim's sea.* parameters)")

    def _on_odom(self, key: object, msg: Odometry) -> None:
        self.join.add(key, cv.to_ns(msg.header.stamp), msg)

    def _render(self, stamp_ns: int, msgs: dict) -> None:
        uav = cv.uav_observation(msgs["uav"])
        states = np.array([cv.odometry_pose2d(msgs[i]) for i in range(self.cfg.n_usv)])
        rates = None
        if self.cfg.exposure_s > 0.0:
            rates = np.array([cv.odometry_rates2d(msgs[i]) for i in range(self.cfg.n_usv)])
        rgb = self.sim.frame(stamp_ns, uav.position, uav.attitude, states, uav.velocity, rates)
        intr = self.camera.intrinsics
        image = cv.image_msg(stamp_ns, OPTICAL_FRAME, rgb)
        info = cv.camera_info_msg(stamp_ns, OPTICAL_FRAME, intr.width_px, intr.height_px, intr.fx, intr.fy,
                                  intr.cx, intr.cy)
        self.out.set([info, image])


def main(argv: list[str] | None = None) -> int:
    return run(CameraNode, "camera", argv)


if __name__ == "__main__":
    sys.exit(main())
