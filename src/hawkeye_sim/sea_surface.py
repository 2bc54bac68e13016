"""What the hawk-eye camera sees of the water itself: wave texture and sun glint, from the same RandomSea as the
plant (pure; no clock, no ROS).

Every `step_px`-th pixel's ray (the centres of step_px x step_px blocks; the rest is interpolated bilinearly) is
intersected with the mean water level z = 0 (the waves' height, < 1 m, is neglected against the
30 m range) and the surface slope (d eta/dx, d eta/dy) of the RandomSea is looked up there at the frame's time:
evaluated on a regular ground grid of `grid_m` spacing (one complex matrix product, RandomSea.slope_grid) and
interpolated bilinearly to the pixels. The facet normal is n = (-s_x, -s_y, 1) / |.|.

* Texture: the sea colour is scaled by 1 + contrast ((n . l) / l_z - 1), l the unit vector to the sun: Lambert
  shading of the facet relative to a flat sea, so a calm sea (or contrast 0) keeps the configured colour exactly.
* Glint: a facet mirrors the sun into the camera when its normal is the half vector h = (l + v) / |l + v|, v the
  unit vector to the camera. The waves finer than the grid are a Gaussian slope distribution of rms `roughness`
  per axis around the resolved slope (Cox and Munk 1954), so the glint radiance is
  peak_dn exp(-|s_h - s|^2 / (2 roughness^2)), s_h = (-h_x / h_z, -h_y / h_z) the slope that mirrors the sun.
  It is the sun's (white) light: added equally to all channels, before the light's gain, and may exceed 255 so that
  the sensor saturates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_sim.sea import RandomSea


def sun_direction(azimuth_rad: float, elevation_rad: float) -> np.ndarray:
    """Unit vector (3,) from the water to the sun; azimuth from +x (east) counter-clockwise, elevation above the
    horizon."""
    ce = math.cos(elevation_rad)
    return np.array([ce * math.cos(azimuth_rad), ce * math.sin(azimuth_rad), math.sin(elevation_rad)])


class SeaSurface:
    """Per-pixel sea radiance (rgb8 units, float32, before the light's gain) of a camera with given intrinsics."""

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        sea: RandomSea,
        sea_rgb: Sequence[int],
        sun_azimuth_rad: float,
        sun_elevation_rad: float,
        texture_contrast: float,
        glint_peak_dn: float,
        glint_roughness: float,
        grid_m: float,
        step_px: int = 1,
    ) -> None:
        if not 0.0 < sun_elevation_rad <= 0.5 * math.pi:
            raise ValueError(f"sun_elevation_rad must be in (0, pi/2], got {sun_elevation_rad!r}")
        if isinstance(step_px, bool) or not isinstance(step_px, (int, np.integer)) or step_px < 1:
            raise ValueError(f"step_px must be an integer >= 1, got {step_px!r}")
        if texture_contrast < 0.0 or glint_peak_dn < 0.0 or glint_roughness <= 0.0 or grid_m <= 0.0:
            raise ValueError("texture_contrast and glint_peak_dn must be >= 0, glint_roughness and grid_m > 0")
        self.intrinsics = intrinsics
        self.sea = sea
        self.sea_rgb = np.asarray(sea_rgb, dtype=np.float32)
        self.sun = sun_direction(sun_azimuth_rad, sun_elevation_rad)
        self.texture_contrast = float(texture_contrast)
        self.glint_peak_dn = float(glint_peak_dn)
        self.glint_roughness = float(glint_roughness)
        self.grid_m = float(grid_m)
        self.step_px = int(step_px)
        intr, step = intrinsics, self.step_px
        # Camera-frame ray directions (a_u, b_v, 1) of the centres of the step x step blocks.
        cols, rows = -(-intr.width_px // step), -(-intr.height_px // step)
        self._a = ((step * (np.arange(cols) + 0.5) - intr.cx) / intr.fx).astype(np.float32)
        self._b = ((step * (np.arange(rows) + 0.5) - intr.cy) / intr.fy).astype(np.float32)

    def _rays(self, R_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World ray directions (H, W) x, y, z of every pixel centre (not normalised)."""
        r = np.asarray(R_wc, dtype=np.float32)
        return tuple(r[k, 0] * self._a[None, :] + (r[k, 1] * self._b[:, None] + r[k, 2]) for k in range(3))

    def slopes(self, t: float, cam_pos: np.ndarray, R_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Surface slope x and y components (each (ceil(H / step_px), ceil(W / step_px))) at time t under the block
        centres (the grid interpolated)."""
        dx, dy, dz = self._rays(R_wc)
        if np.any(dz >= 0.0):
            raise ValueError("the horizon is in view: the sea surface needs every pixel ray to meet the water")
        s = np.float32(-cam_pos[2]) / dz
        gx = np.float32(cam_pos[0]) + s * dx
        gy = np.float32(cam_pos[1]) + s * dy
        if self.sea.calm:
            zero = np.zeros_like(gx)
            return zero, zero
        x0, y0 = float(gx.min()) - self.grid_m, float(gy.min()) - self.grid_m
        nx = int(math.ceil((float(gx.max()) - x0) / self.grid_m)) + 2
        ny = int(math.ceil((float(gy.max()) - y0) / self.grid_m)) + 2
        grid = self.sea.slope_grid(t, x0 + self.grid_m * np.arange(nx), y0 + self.grid_m * np.arange(ny))
        inv = np.float32(1.0 / self.grid_m)
        map_x = (gx - np.float32(x0)) * inv
        map_y = (gy - np.float32(y0)) * inv
        out = cv2.remap(np.ascontiguousarray(grid, dtype=np.float32), map_x, map_y, cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        return out[..., 0], out[..., 1]

    def radiance(self, t: float, cam_pos: np.ndarray, R_wc: np.ndarray) -> np.ndarray:
        """Sea radiance (H, W, 3) float32 in rgb8 units at time t seen from cam_pos (m) with rotation R_wc."""
        cam_pos = np.asarray(cam_pos, dtype=float)
        sx, sy = self.slopes(t, cam_pos, R_wc)
        lx, ly, lz = (np.float32(c) for c in self.sun)
        out = np.empty(sx.shape + (3,), dtype=np.float32)
        if self.texture_contrast > 0.0:
            inv_norm = 1.0 / np.sqrt(1.0 + sx * sx + sy * sy)
            cos_ratio = np.maximum((lz - lx * sx - ly * sy) * inv_norm, 0.0) / lz  # (n . l) / l_z
            factor = 1.0 + np.float32(self.texture_contrast) * (cos_ratio - 1.0)
            for c in range(3):  # by channel: broadcast over 3 channels, numpy loops once per pixel
                np.multiply(factor, self.sea_rgb[c], out=out[..., c])
        else:
            out[:] = self.sea_rgb
        if self.glint_peak_dn > 0.0:
            dx, dy, dz = self._rays(R_wc)
            inv_d = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
            hx, hy, hz = lx - dx * inv_d, ly - dy * inv_d, lz - dz * inv_d  # l + v, v = -d / |d|
            ex, ey = -hx / hz - sx, -hy / hz - sy
            glint = np.exp((ex * ex + ey * ey) * np.float32(-0.5 / self.glint_roughness**2))
            glint *= np.float32(self.glint_peak_dn)
            for c in range(3):
                out[..., c] += glint
        intr, step = self.intrinsics, self.step_px
        if step == 1:
            return out
        # Block centre i sits at step (i + 0.5): cv2.resize's own convention for an integer scale, so the
        # upscaled image is the bilinear interpolation between block centres at every pixel centre.
        rows, cols = out.shape[:2]
        fine = cv2.resize(out, (cols * step, rows * step), interpolation=cv2.INTER_LINEAR)
        return np.ascontiguousarray(fine[: intr.height_px, : intr.width_px])
