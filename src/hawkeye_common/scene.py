"""Camera and appearance configuration shared by the simulated camera (hawkeye_sim) and the detector."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import ConfigError, param, require, require_positive
from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation
from hawkeye_common.appearance import DEFAULT_HULL_COLOURS, DEFAULT_SEA_RGB, RGB, HullAppearance
from hawkeye_common.usv import HullConfig


@dataclass(frozen=True)
class CameraConfig:
    width_px: int = param(512, "image width (paper: 512)", "px")
    height_px: int = param(512, "image height (paper: 512)", "px")
    perspective_angle_deg: float = param(100.0, "perspective angle (paper: 100 deg, so fx = 214.81)", "deg")
    near_m: float = param(15.0, "near clipping distance (paper: 15 m)", "m")
    far_m: float = param(35.0, "far clipping distance (paper: 35 m)", "m")
    gimbal_stabilised: bool = param(True, "camera on a self-stabilising gimbal (paper): it keeps only the UAV's "
                                    "yaw; false = rigidly mounted, it follows roll and pitch too")

    def __post_init__(self) -> None:
        require_positive(self, "width_px", "height_px", "near_m")
        require(0.0 < self.perspective_angle_deg < 180.0, "perspective_angle_deg", "must be in (0, 180)")
        require(self.far_m > self.near_m, "far_m", "must be > near_m")

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return CameraIntrinsics.from_perspective_angle(self.width_px, self.height_px, self.perspective_angle_deg)

    def rotation(self, attitude: tuple[float, float, float],
                 residual: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """R_wc of the camera for the UAV's (roll, pitch, yaw), plus a residual (roll, pitch) of the gimbal in rad."""
        roll, pitch, yaw = attitude
        if self.gimbal_stabilised:
            roll, pitch = 0.0, 0.0
        return camera_rotation(roll + residual[0], pitch + residual[1], yaw)


@dataclass(frozen=True)
class AppearanceConfig:
    hull_rgb: tuple[int, ...] = param([c for rgb in DEFAULT_HULL_COLOURS for c in rgb],
                                      "body colours of USV 1..N, flattened [r, g, b, ...]; USVs beyond those listed "
                                      "take the default colours not listed, in order", "rgb8")
    marker_rgb: tuple[int, ...] = param([255, 255, 255], "colour of the bow patch that makes heading observable",
                                        "rgb8")
    sea_rgb: tuple[int, ...] = param(list(DEFAULT_SEA_RGB), "colour of the calm sea", "rgb8")
    marker_fraction: float = param(0.3, "fraction of the hull length, from the bow, covered by the marker")

    def __post_init__(self) -> None:
        require(len(self.hull_rgb) >= 3 and len(self.hull_rgb) % 3 == 0, "hull_rgb",
                f"needs 3 integers per USV, got {len(self.hull_rgb)}")
        for key in ("hull_rgb", "marker_rgb", "sea_rgb"):
            require(all(0 <= c <= 255 for c in getattr(self, key)), key, "entries must be in [0, 255]")
        require(len(self.marker_rgb) == 3, "marker_rgb", "needs 3 integers")
        require(len(self.sea_rgb) == 3, "sea_rgb", "needs 3 integers")
        try:
            self.hulls()
        except ValueError as exc:
            raise ConfigError("hull_rgb", str(exc)) from None

    def body_colours(self, n: int | None = None) -> tuple[RGB, ...]:
        """Body colours of USV 1..n (the listed ones if n is None): those listed, then the default colours not
        listed, in order. ConfigError when n is more than both give."""
        listed = [tuple(int(c) for c in self.hull_rgb[k:k + 3]) for k in range(0, len(self.hull_rgb), 3)]
        if n is None or n <= len(listed):
            return tuple(listed[:n])
        extra = [rgb for rgb in DEFAULT_HULL_COLOURS if rgb not in listed][:n - len(listed)]
        if len(listed) + len(extra) < n:
            raise ConfigError("hull_rgb", f"{n} USVs, but {len(listed)} colours are listed and {len(extra)} more "
                                          f"defaults are left: list a colour for each USV")
        return tuple(listed + extra)

    def hulls(self, n: int | None = None, hull: HullConfig = HullConfig()) -> tuple[HullAppearance, ...]:
        """Appearance of USV 1..n (the listed ones if n is None; see body_colours) with hulls of size `hull`."""
        return tuple(HullAppearance(rgb, tuple(self.marker_rgb), hull.length_m, hull.beam_m, self.marker_fraction)
                     for rgb in self.body_colours(n))
