"""Colour detector node: from the hawk-eye image and the UAV's own odometry only, publishes each USV's pose on
`usv_<i>/pose` (PoseStamped in `map`, stamped with the image's time). A USV not seen in a frame gets a report with
NaN position and orientation ("looked for, not seen"), never an invented pose."""

from __future__ import annotations

import sys
from dataclasses import dataclass

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.config import param, require
from hawkeye_common.lockstep import OutputCache, StampJoin
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import declare_config
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_perception.detector import ColourDetector, DetectorConfig
from hawkeye_common.scene import AppearanceConfig, CameraConfig


@dataclass(frozen=True)
class DetectorNodeConfig:
    n_usv: int = param(4, "number of USVs to look for")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")


def intrinsics_from_camera_info(msg: CameraInfo) -> CameraIntrinsics:
    """Inverse of conversions.camera_info_msg (ROS puts pixel centres at integers; our model at +0.5)."""
    k = msg.k
    if msg.width == 0 or msg.height == 0 or k[0] <= 0 or k[4] <= 0:
        raise cv.MessageError(f"camera_info has no usable intrinsics (size {msg.width}x{msg.height}, K {list(k)})")
    return CameraIntrinsics(int(msg.width), int(msg.height), float(k[0]), float(k[4]), float(k[2]) + 0.5,
                            float(k[5]) + 0.5)


class DetectorNode(HawkeyeNode):
    def __init__(self, **kwargs) -> None:
        super().__init__("detector", **kwargs)
        self.cfg = declare_config(self, DetectorNodeConfig)
        self.camera = declare_config(self, CameraConfig, "camera.")
        self.look = declare_config(self, AppearanceConfig, "appearance.")
        self.det_cfg = declare_config(self, DetectorConfig, "detector.")
        n = self.cfg.n_usv
        self.hulls = self.look.hulls(n)
        self.detector: ColourDetector | None = None
        self._intrinsics: CameraIntrinsics | None = None
        self.out = OutputCache([self.create_publisher(PoseStamped, topics.pose(i + 1), topics.STATE_QOS)
                                for i in range(n)])
        self.missing = [0] * n
        # The latest CameraInfo is used rather than one joined per frame: the intrinsics do not change, and a frame
        # must not wait for a small message that DDS may deliver late (seen here: seconds, until a heartbeat).
        self._info: CameraInfo | None = None
        self._detect_latest = self.latest_only(self._detect)
        self.join = StampJoin(["image", "uav"], self._on_frame, self.out.publish)
        self.create_subscription(Image, topics.IMAGE, lambda m: self._on("image", m), topics.IMAGE_QOS)
        self.create_subscription(CameraInfo, topics.CAMERA_INFO, self._on_info, topics.STATE_QOS)
        self.create_subscription(Odometry, topics.UAV_ODOM, lambda m: self._on("uav", m), topics.STATE_QOS)

    def _on(self, key: str, msg) -> None:
        self.join.add(key, cv.to_ns(msg.header.stamp), msg)

    def _on_info(self, msg: CameraInfo) -> None:
        first = self._info is None
        self._info = msg
        if first:
            self.join.retry()  # a frame that came before the first camera_info (another writer, no ordering)

    def _on_frame(self, stamp_ns: int, msgs: dict) -> bool:
        if self._info is None:
            self.get_logger().info("waiting for camera_info", throttle_duration_sec=2.0)
            return False  # keep the frame: the first camera_info retries it
        self._detect_latest(stamp_ns, msgs)
        return True

    def _detect(self, stamp_ns: int, msgs: dict) -> None:
        try:
            intr = intrinsics_from_camera_info(self._info)
            rgb = cv.image_array(msgs["image"])
            if rgb.shape[:2] != (intr.height_px, intr.width_px):
                raise cv.MessageError(f"image is {rgb.shape[1]}x{rgb.shape[0]} but camera_info says "
                                      f"{intr.width_px}x{intr.height_px}")
            uav = cv.uav_observation(msgs["uav"])
        except cv.MessageError as exc:
            self.get_logger().warn(f"frame at {stamp_ns * 1e-9:.3f} s dropped: {exc}", throttle_duration_sec=1.0)
            return
        if self.detector is None or intr != self._intrinsics:
            self.detector = ColourDetector(intr, self.hulls, tuple(self.look.sea_rgb), self.det_cfg)
            self._intrinsics = intr
        detections = self.detector.detect(rgb, uav.position, self.camera.rotation(uav.attitude))
        reports = []
        for i, det in enumerate(detections):
            if det is None:
                self.missing[i] += 1
                self.get_logger().warn(f"usv_{i + 1} not seen at t = {stamp_ns * 1e-9:.2f} s",
                                       throttle_duration_sec=2.0)
            pose = None if det is None else (det.x, det.y, det.yaw)
            reports.append(cv.pose_stamped(stamp_ns, pose))
        self.out.set(reports)


def main(argv: list[str] | None = None) -> int:
    return run(DetectorNode, "detector", argv)


if __name__ == "__main__":
    sys.exit(main())
