"""Simulated hawk-eye camera: renders the true scene at each sim step and publishes it as sensor_msgs/Image (rgb8)
with its CameraInfo, stamped with the step's time. It reads ground truth: it is part of the simulated world."""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import param, require
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config
from hawkeye_perception.scene import AppearanceConfig, CameraConfig
from hawkeye_sim.renderer import HawkEyeRenderer, expose, gimbal_residual

OPTICAL_FRAME = "uav/camera_optical_frame"


@dataclass(frozen=True)
class RenderConfig:
    n_usv: int = param(4, "number of USVs to draw")
    supersample: int = param(8, "sub-samples per pixel side for anti-aliasing (area coverage)")
    gimbal_jitter_rad: float = param(0.0, "standard deviation of the gimbal's residual roll and pitch, drawn anew "
                                     "for every frame; the detector does not know it (0 = the paper's ideal gimbal)",
                                     "rad")
    gimbal_jitter_seed: int = param(1, "seed of the gimbal jitter")
    light_gain_rgb: tuple[float, ...] = param([1.0, 1.0, 1.0], "per-channel gain of the scene's light against the "
                                              "configured colours: its level and colour temperature (e.g. "
                                              "[1.1, 1.0, 0.8] for a warm, bright light)")
    light_variation: float = param(0.0, "relative amplitude of a slow sine change of the light level")
    light_period_s: float = param(60.0, "period of that change", "s")
    noise_std_dn: float = param(0.0, "standard deviation of the sensor noise per pixel and channel", "rgb8 units")
    noise_seed: int = param(1, "seed of the sensor noise")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")
        require(self.supersample >= 1, "supersample", "must be >= 1")
        require(self.gimbal_jitter_rad >= 0.0, "gimbal_jitter_rad", f"must be >= 0, got {self.gimbal_jitter_rad}")
        require(len(self.light_gain_rgb) == 3 and all(g >= 0.0 for g in self.light_gain_rgb), "light_gain_rgb",
                f"needs 3 gains >= 0, got {list(self.light_gain_rgb)}")
        require(0.0 <= self.light_variation < 1.0, "light_variation", f"must be in [0, 1), got {self.light_variation}")
        require(self.light_period_s > 0.0, "light_period_s", f"must be > 0, got {self.light_period_s}")
        require(self.noise_std_dn >= 0.0, "noise_std_dn", f"must be >= 0, got {self.noise_std_dn}")

    def light_gain(self, t_s: float) -> np.ndarray:
        """The light's per-channel gain at time t_s."""
        level = 1.0 + self.light_variation * math.sin(2.0 * math.pi * t_s / self.light_period_s)
        return level * np.asarray(self.light_gain_rgb, dtype=float)


class CameraNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("camera", **kwargs)
        self.cfg = declare_config(self, RenderConfig)
        self.camera = declare_config(self, CameraConfig, "camera.")
        self.look = declare_config(self, AppearanceConfig, "appearance.")
        n = self.cfg.n_usv
        intr = self.camera.intrinsics
        self.renderer = HawkEyeRenderer(intr, self.look.hulls(n), tuple(self.look.sea_rgb), self.cfg.supersample)
        self.out = OutputCache([self.create_publisher(CameraInfo, topics.CAMERA_INFO, topics.STATE_QOS),
                                self.create_publisher(Image, topics.IMAGE, topics.IMAGE_QOS)])
        self.join = StampJoin(["uav", *range(n)], self.latest_only(self._render), self.out.publish)
        self.create_subscription(Odometry, topics.UAV_ODOM, lambda m: self._on_odom("uav", m), topics.STATE_QOS)
        for i in range(n):
            self.create_subscription(Odometry, topics.ground_truth(i + 1), lambda m, i=i: self._on_odom(i, m),
                                     topics.STATE_QOS)
        self.get_logger().info(f"{intr.width_px}x{intr.height_px} px, fx = {intr.fx:.2f} px, {n} hulls")

    def _on_odom(self, key: object, msg: Odometry) -> None:
        self.join.add(key, cv.to_ns(msg.header.stamp), msg)

    def _render(self, stamp_ns: int, msgs: dict) -> None:
        uav = cv.uav_observation(msgs["uav"])
        states = np.array([cv.odometry_pose2d(msgs[i]) for i in range(self.cfg.n_usv)])
        # What the lens really looks along: the gimbal's rotation plus its residual error, unknown to the detector.
        residual = gimbal_residual(self.cfg.gimbal_jitter_seed, stamp_ns, self.cfg.gimbal_jitter_rad)
        rotation = self.camera.rotation(uav.attitude, residual)
        rgb = expose(self.renderer.render(uav.position, rotation, states), self.cfg.light_gain(stamp_ns * 1e-9),
                     self.cfg.noise_std_dn, self.cfg.noise_seed, stamp_ns)
        intr = self.camera.intrinsics
        image = cv.image_msg(stamp_ns, OPTICAL_FRAME, rgb)
        info = cv.camera_info_msg(stamp_ns, OPTICAL_FRAME, intr.width_px, intr.height_px, intr.fx, intr.fy,
                                  intr.cx, intr.cy)
        self.out.set([info, image])


def main(argv: list[str] | None = None) -> int:
    return run(CameraNode, "camera", argv)


if __name__ == "__main__":
    sys.exit(main())
