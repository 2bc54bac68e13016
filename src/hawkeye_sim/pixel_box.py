"""The pixel box around projected points: the image region a renderer samples for a hull or the occluder.

Shared by :mod:`hawkeye_sim.hull_sampling` and :mod:`hawkeye_sim.occluder`, so neither imports the other for it.
"""

from __future__ import annotations

import math

import numpy as np

from hawkeye_common.camera_model import CameraIntrinsics


def bounding_box(pixels: np.ndarray, intr: CameraIntrinsics) -> tuple[int, int, int, int] | None:
    """Pixel box (r0, r1, c0, c1), end-exclusive, around the points `pixels` (N, 2) plus 1 px, clipped to the
    image; None when it lies outside."""
    c0 = max(int(math.floor(pixels[:, 0].min())) - 1, 0)
    c1 = min(int(math.floor(pixels[:, 0].max())) + 2, intr.width_px)
    r0 = max(int(math.floor(pixels[:, 1].min())) - 1, 0)
    r1 = min(int(math.floor(pixels[:, 1].max())) + 2, intr.height_px)
    return None if c0 >= c1 or r0 >= r1 else (r0, r1, c0, c1)
