"""Colour detector node: from the hawk-eye image and the UAV's own odometry only, publishes each USV's pose on
`usv_<i>/pose` (PoseStamped in `map`, stamped with the image's time). A USV not seen in a frame gets a report with
NaN position and orientation ("looked for, not seen"), never an invented pose. The work is
hawkeye_perception.detector.ColourDetector."""

from __future__ import annotations

import sys
from collections.abc import Hashable, Mapping
from dataclasses import dataclass
from typing import Any

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image

from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_common.appearance import HullAppearance
from hawkeye_common.config import ConfigError, Params, param, require
from hawkeye_common.scene import AppearanceConfig, CameraConfig
from hawkeye_common.stage import Answer, Logger, Port, Stage
from hawkeye_common.usv import HullConfig
from hawkeye_common.stage_node import run_stage
from hawkeye_perception.colours import check_colours
from hawkeye_perception.detector import ColourDetector, DetectorConfig


@dataclass(frozen=True)
class DetectorNodeConfig:
    n_usv: int = param(4, "number of USVs to look for")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")


@dataclass(frozen=True)
class DetectorHulls:
    """What the detector node reads from its parameters about the hulls: their number, appearance and thresholds."""

    node: DetectorNodeConfig
    look: AppearanceConfig
    hulls: tuple[HullAppearance, ...]
    detector: DetectorConfig


def detector_hulls(params: Params) -> DetectorHulls:
    """The hulls the detector looks for and its thresholds, as its node reads them from `params` (each parameter
    once). ConfigError naming appearance.hull_rgb when there are too few colours or the detector cannot tell two
    hulls apart. Needs no camera, so that the node's start-up and the launcher check a scenario with it before any
    frame arrives."""
    node = params.config(DetectorNodeConfig)
    look = params.config(AppearanceConfig, "appearance.")
    det_cfg = params.config(DetectorConfig, "detector.")
    try:
        hulls = look.hulls(node.n_usv, params.config(HullConfig, "hull."))
        check_colours(hulls, tuple(look.sea_rgb), det_cfg.colour_tolerance, det_cfg.min_body_fraction)
    except ValueError as exc:  # ConfigError too: its key is AppearanceConfig's own, without the prefix
        message = str(exc).split(": ", 1)[1] if isinstance(exc, ConfigError) else str(exc)
        raise ConfigError("appearance.hull_rgb", message) from None
    return DetectorHulls(node, look, hulls, det_cfg)


class DetectorStage(Stage):
    name = "detector"
    latest_only = True

    def __init__(self, params: Params, logger: Logger) -> None:
        super().__init__()
        self.logger = logger
        setup = detector_hulls(params)
        self.cfg, self.look, self.hulls, self.det_cfg = setup.node, setup.look, setup.hulls, setup.detector
        self.camera = params.config(CameraConfig, "camera.")
        n = self.cfg.n_usv
        self.detector: ColourDetector | None = None
        self._intrinsics: CameraIntrinsics | None = None
        self.missing = [0] * n
        self.inputs = {"image": Port(topics.IMAGE, Image, topics.IMAGE_QOS, read=cv.image_array),
                       "uav": Port(topics.UAV_ODOM, Odometry, raw=True, read=cv.uav_observation)}
        # The latest CameraInfo rather than one joined per frame: the intrinsics do not change, and a frame must not
        # wait for a small message that DDS may deliver late (seen here: seconds, until a heartbeat).
        self.latched = {"info": Port(topics.CAMERA_INFO, CameraInfo, read=cv.camera_intrinsics)}
        self.outputs = [Port(topics.pose(i + 1), PoseStamped) for i in range(n)]

    def step(self, stamp_ns: int, msgs: Mapping[Hashable, Any]) -> Answer | None:
        intr, rgb, uav = msgs["info"], msgs["image"], msgs["uav"]
        if rgb.shape[:2] != (intr.height_px, intr.width_px):
            self.logger.warning(f"frame at {stamp_ns * 1e-9:.3f} s dropped: image is {rgb.shape[1]}x{rgb.shape[0]} "
                                f"but camera_info says {intr.width_px}x{intr.height_px}", throttle_duration_sec=1.0)
            return None
        if self.detector is None or intr != self._intrinsics:
            self.detector = ColourDetector(intr, self.hulls, tuple(self.look.sea_rgb), self.det_cfg)
            self._intrinsics = intr
        detections = self.detector.detect(rgb, uav.position, self.camera.rotation(uav.attitude))
        reports = []
        for i, det in enumerate(detections):
            if det is None:
                self.missing[i] += 1
                self.logger.warning(f"usv_{i + 1} not seen at t = {stamp_ns * 1e-9:.2f} s", throttle_duration_sec=2.0)
            pose = None if det is None else (det.x, det.y, det.yaw)
            reports.append(cv.pose_stamped_cdr(stamp_ns, pose))
        return Answer(reports)


def main(argv: list[str] | None = None) -> int:
    return run_stage(DetectorStage, argv)


if __name__ == "__main__":
    sys.exit(main())
