"""The simulated hawk-eye camera's configuration and its frame pipeline (pure; the camera node only converts
messages): hulls on a flat or wave-textured sea with sun glint, motion blur over the exposure, an optional occluder,
the gimbal's residual, the light's gain and sensor noise.

Time convention: the frame stamped t integrates light over [t - exposure_s / 2, t + exposure_s / 2], so its stamp
is the mid-exposure time and a detector measures the positions at the stamp. Over the exposure the hulls and the
UAV move at the velocities of their odometry at t; the gimbal residual, the sea surface and the occluder are taken
at t (the sea's pattern moves under 0.4 px in 10 ms: its phase speed is at most 4.7 m/s at Tp = 3 s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_common.config import param, require, require_nonnegative
from hawkeye_common.appearance import HullAppearance
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_common.scene import CameraConfig
from hawkeye_sim.occluder import Occluder
from hawkeye_sim.renderer import Exposure, HawkEyeRenderer
from hawkeye_sim.sea import RandomSea
from hawkeye_sim.sea_surface import SeaSurface
from hawkeye_sim.sensor import NoiseAhead, expose, gimbal_residual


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
    exposure_s: float = param(0.0, "exposure time, centred on the frame's stamp; the hulls and the UAV move during "
                              "it (motion blur); 0 = instantaneous", "s")
    wave_texture_contrast: float = param(0.0, "contrast of the wave texture: Lambert shading of the sim's sea "
                                         "(the camera's sea.* must equal the sim's) by the sun, 1 = full Lambert; "
                                         "0 = the flat sea colour")
    sun_azimuth_rad: float = param(0.0, "direction to the sun, from +x (east) counter-clockwise", "rad")
    sun_elevation_rad: float = param(1.0, "sun elevation above the horizon, in (0, pi/2]", "rad")
    glint_peak_dn: float = param(0.0, "brightness added at the centre of a sun glint, before the light's gain; "
                                 "above 255 the sensor saturates (0 = no glint)", "rgb8 units")
    glint_roughness: float = param(0.05, "rms slope per axis of the waves finer than surface_grid_m, which spread "
                                   "each glint (Cox-Munk)")
    surface_grid_m: float = param(0.25, "spacing of the ground grid the sea's slope is evaluated on", "m")
    surface_step_px: int = param(2, "the sea's radiance is computed every surface_step_px pixels and interpolated")
    occluder_polygon_m: tuple[float, ...] = param([], "an opaque convex polygon above the water, e.g. a footbridge "
                                                  "deck, as world [x1, y1, x2, y2, ...]; empty = none", "m")
    occluder_height_m: float = param(5.0, "height of the occluder above the water", "m")
    occluder_rgb: tuple[int, ...] = param([70, 70, 75], "colour of the occluder (weathered concrete)", "rgb8")

    def __post_init__(self) -> None:
        require(self.n_usv >= 1, "n_usv", "must be >= 1")
        require(self.supersample >= 1, "supersample", "must be >= 1")
        require_nonnegative(self, "gimbal_jitter_rad", "noise_std_dn", "glint_peak_dn", "occluder_height_m")
        require(len(self.light_gain_rgb) == 3 and all(g >= 0.0 for g in self.light_gain_rgb), "light_gain_rgb",
                f"needs 3 gains >= 0, got {list(self.light_gain_rgb)}")
        require(0.0 <= self.light_variation < 1.0, "light_variation", f"must be in [0, 1), got {self.light_variation}")
        require(self.light_period_s > 0.0, "light_period_s", f"must be > 0, got {self.light_period_s}")
        require(0.0 <= self.exposure_s <= 0.5, "exposure_s", f"must be in [0, 0.5] s, got {self.exposure_s}")
        require(0.0 <= self.wave_texture_contrast <= 1.0, "wave_texture_contrast",
                f"must be in [0, 1], got {self.wave_texture_contrast}")
        require(math.isfinite(self.sun_azimuth_rad), "sun_azimuth_rad", f"must be finite, got {self.sun_azimuth_rad}")
        require(0.0 < self.sun_elevation_rad <= 0.5 * math.pi, "sun_elevation_rad",
                f"must be in (0, pi/2], got {self.sun_elevation_rad}")
        require(self.glint_roughness > 0.0, "glint_roughness", f"must be > 0, got {self.glint_roughness}")
        require(self.surface_grid_m > 0.0, "surface_grid_m", f"must be > 0, got {self.surface_grid_m}")
        require(isinstance(self.surface_step_px, int) and self.surface_step_px >= 1, "surface_step_px",
                f"must be an integer >= 1, got {self.surface_step_px!r}")
        poly = self.occluder_polygon_m
        require(len(poly) == 0 or (len(poly) >= 6 and len(poly) % 2 == 0), "occluder_polygon_m",
                f"needs at least 3 (x, y) vertices, got {len(poly)} numbers")
        require(len(self.occluder_rgb) == 3 and all(0 <= c <= 255 for c in self.occluder_rgb), "occluder_rgb",
                f"needs 3 integers in [0, 255], got {list(self.occluder_rgb)}")
        if poly:
            try:
                self.occluder()
            except ValueError as exc:
                require(False, "occluder_polygon_m", str(exc))

    def light_gain(self, t_s: float) -> np.ndarray:
        """The light's per-channel gain at time t_s."""
        level = 1.0 + self.light_variation * math.sin(2.0 * math.pi * t_s / self.light_period_s)
        return level * np.asarray(self.light_gain_rgb, dtype=float)

    def occluder(self) -> Occluder | None:
        """The configured occluder, or None."""
        if not self.occluder_polygon_m:
            return None
        polygon = np.asarray(self.occluder_polygon_m, dtype=float).reshape(-1, 2)
        return Occluder(polygon, self.occluder_height_m, tuple(int(c) for c in self.occluder_rgb))

    @property
    def sea_surface_on(self) -> bool:
        return self.wave_texture_contrast > 0.0 or self.glint_peak_dn > 0.0


class CameraSimulator:
    """Frames of the simulated camera: rgb8 images from the true scene at a stamp."""

    def __init__(
        self,
        cfg: RenderConfig,
        camera: CameraConfig,
        hulls: Sequence[HullAppearance],
        sea_rgb: Sequence[int],
        sea: RandomSea,
    ) -> None:
        self.cfg = cfg
        self.camera = camera
        intr: CameraIntrinsics = camera.intrinsics
        self.intrinsics = intr
        self.renderer = HawkEyeRenderer(intr, hulls, tuple(sea_rgb), cfg.supersample)
        self.occluder = cfg.occluder()
        self.surface: SeaSurface | None = None
        if cfg.sea_surface_on:
            self.surface = SeaSurface(intr, sea, sea_rgb, cfg.sun_azimuth_rad, cfg.sun_elevation_rad,
                                      cfg.wave_texture_contrast, cfg.glint_peak_dn, cfg.glint_roughness,
                                      cfg.surface_grid_m, cfg.surface_step_px)
        # With none of the scene effects (texture, glint, blur, occluder) the exact image of the paper scenarios
        # is rendered.
        self._plain = self.surface is None and self.occluder is None and cfg.exposure_s == 0.0
        self._noise = None
        if not self._plain and cfg.noise_std_dn > 0.0:
            self._noise = NoiseAhead((intr.height_px, intr.width_px, 3), cfg.noise_std_dn, cfg.noise_seed)

    def frame(
        self,
        stamp_ns: int,
        cam_pos: np.ndarray,
        attitude: tuple[float, float, float],
        usv_states: np.ndarray,
        cam_velocity: np.ndarray | None = None,
        usv_rates: np.ndarray | None = None,
    ) -> np.ndarray:
        """rgb8 image (H, W, 3) at stamp_ns (mid-exposure) of the UAV at cam_pos (m) with attitude (roll, pitch, yaw)
        and the hulls at usv_states (N, 3) [x, y, yaw]; for motion blur, the camera's velocity (3,) in m/s and the
        hulls' rates (N, 3) [vx, vy, yaw rate] (zero if None)."""
        cfg = self.cfg
        cam_pos = np.asarray(cam_pos, dtype=float)
        states = np.asarray(usv_states, dtype=float)
        # What the lens really looks along: the gimbal's rotation plus its residual error, unknown to the detector.
        residual = gimbal_residual(cfg.gimbal_jitter_seed, stamp_ns, cfg.gimbal_jitter_rad)
        rotation = self.camera.rotation(attitude, residual)
        t_s = stamp_ns * 1e-9
        # Before the render: the next frame's noise is then drawn beside it, on a core the render leaves free.
        noise = None if self._noise is None else self._noise(stamp_ns)
        if self._plain:
            rgb = self.renderer.render(cam_pos, rotation, states)
        else:
            exposure = None
            if cfg.exposure_s > 0.0:
                exposure = Exposure(cfg.exposure_s,
                                    np.zeros_like(states) if usv_rates is None else np.asarray(usv_rates, float),
                                    np.zeros(3) if cam_velocity is None else np.asarray(cam_velocity, float))
            sea = None if self.surface is None else self.surface.radiance(t_s, cam_pos, rotation)
            rgb = self.renderer.render_radiance(cam_pos, rotation, states, sea, exposure, self.occluder)
        return expose(rgb, cfg.light_gain(t_s), cfg.noise_std_dn, cfg.noise_seed, stamp_ns, noise)
