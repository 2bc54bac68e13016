"""The occluder: an opaque convex polygon held horizontal above the water (a footbridge or pier deck) that hides
the hulls and the sea under it.

Holds its geometry (which camera rays it blocks, used by the renderer to drop the hull samples under it) and the
area fractions of the pixels it covers (used to draw it in front of the sea and the hulls).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hawkeye_common.appearance import check_rgb
from hawkeye_common.camera_model import CameraIntrinsics, corner_grid_to_ground, project
from hawkeye_sim.pixel_box import bounding_box


@dataclass(frozen=True)
class Occluder:
    """An opaque convex polygon (M, 2) of world xy in m, horizontal at height_m above the water (a footbridge or
    pier deck, say), of colour rgb (rgb8)."""

    polygon: np.ndarray
    height_m: float
    rgb: tuple[int, int, int]

    def __post_init__(self) -> None:
        poly = np.asarray(self.polygon, dtype=float)
        if poly.ndim != 2 or poly.shape[1] != 2 or len(poly) < 3:
            raise ValueError(f"occluder polygon needs at least 3 (x, y) vertices, got shape {poly.shape}")
        edges = np.roll(poly, -1, axis=0) - poly
        cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
        if not (np.all(cross > 0.0) or np.all(cross < 0.0)):
            raise ValueError("occluder polygon must be convex, without repeated or collinear vertices")
        if not self.height_m >= 0.0:
            raise ValueError(f"occluder height_m must be >= 0, got {self.height_m!r}")
        object.__setattr__(self, "polygon", poly)
        object.__setattr__(self, "rgb", check_rgb("occluder rgb", self.rgb))

    def contains(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask of the points (x, y) inside the polygon (or on its edges)."""
        poly = self.polygon
        area2 = float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - poly[:, 1] * np.roll(poly[:, 0], -1)))
        sign = 1.0 if area2 > 0.0 else -1.0
        inside = np.ones(np.shape(x), dtype=bool)
        for (ax, ay), (bx, by) in zip(poly, np.roll(poly, -1, axis=0)):
            inside &= sign * ((bx - ax) * (y - ay) - (by - ay) * (x - ax)) >= 0.0
        return inside

    def covers(self, gx: np.ndarray, gy: np.ndarray, cam_pos: np.ndarray) -> np.ndarray:
        """Mask of the rays from cam_pos through the water points (gx, gy) that the polygon blocks."""
        scale = (cam_pos[2] - self.height_m) / cam_pos[2]  # where the ray crosses z = height_m (similar triangles)
        return self.contains(cam_pos[0] + (gx - cam_pos[0]) * scale, cam_pos[1] + (gy - cam_pos[1]) * scale)


@dataclass(frozen=True)
class OccluderCoverage:
    """Area fractions in [0, 1] of the pixels [row0, row0 + h) x [col0, col0 + w) covered by the occluder."""

    row0: int
    col0: int
    fraction: np.ndarray  # (h, w)


def occluder_coverage(
    occluder: Occluder,
    cam_pos: np.ndarray,
    R_wc: np.ndarray,
    intr: CameraIntrinsics,
    pixel_samples: Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray],
) -> OccluderCoverage | None:
    """Pixel area fractions of the occluder in the image of a camera with intrinsics intr (None if not in it).

    A pixel whose four corners' rays all meet the (convex) polygon is covered; one with some corners in, or
    holding a vertex, is sampled like a hull, at the water points (P * S*S, 3) that
    pixel_samples(rows, cols, cam_pos, R_wc) gives for the pixels (rows, cols) (P,); the rest is not covered
    (features narrower than a pixel are not resolved).
    """
    cam_pos = np.asarray(cam_pos, dtype=float)
    R_wc = np.asarray(R_wc, dtype=float)
    if not occluder.height_m < cam_pos[2]:
        raise ValueError(f"occluder at {occluder.height_m} m is not below the camera at {cam_pos[2]} m")
    vertices = np.column_stack((occluder.polygon, np.full(len(occluder.polygon), occluder.height_m)))
    pixels, depth = project(vertices, cam_pos, R_wc, intr)
    if np.any(depth <= 0.0):
        r0, r1, c0, c1 = 0, intr.height_px, 0, intr.width_px  # reaching behind the camera: test every pixel
    else:
        box = bounding_box(pixels, intr)
        if box is None:
            return None
        r0, r1, c0, c1 = box
    gx, gy = corner_grid_to_ground((r0, r1, c0, c1), cam_pos, R_wc, intr)
    inside = occluder.covers(gx.ravel(), gy.ravel(), cam_pos).reshape(gx.shape)
    all_in = inside[:-1, :-1] & inside[1:, :-1] & inside[:-1, 1:] & inside[1:, 1:]
    partial = (inside[:-1, :-1] | inside[1:, :-1] | inside[:-1, 1:] | inside[1:, 1:]) & ~all_in
    if np.all(depth > 0.0):
        for u, v in pixels:
            row, col = int(math.floor(v)) - r0, int(math.floor(u)) - c0
            if 0 <= row < r1 - r0 and 0 <= col < c1 - c0 and not all_in[row, col]:
                partial[row, col] = True
    fraction = all_in.astype(np.float64)
    rows, cols = np.nonzero(partial)
    if rows.size:
        water = pixel_samples(rows + r0, cols + c0, cam_pos, R_wc)
        hidden = occluder.covers(water[:, 0], water[:, 1], cam_pos).reshape(rows.size, -1)
        fraction[rows, cols] = hidden.mean(axis=1)
    if not fraction.any():
        return None
    return OccluderCoverage(r0, c0, fraction)
