"""Tracking: a hull's candidates (its seed components, placed on the water), the one its track takes, and the
tracks kept from frame to frame."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from hawkeye_common.camera_model import CameraIntrinsics, ray_plane_intersection
from hawkeye_perception.segmentation import Box, SeedLabels, seed_labels


@dataclass(frozen=True)
class Candidate:
    """A seed component: its label in the SeedLabels, area in px, box in image pixels, ground position (x, y) in m
    and depth along the camera's axis in m."""

    label: int
    area: int
    box: Box
    x: float
    y: float
    depth_m: float


def candidates(rows: np.ndarray, cols: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics,
               min_area_px: float) -> tuple[list[Candidate], SeedLabels]:
    """The seed components of at least min_area_px whose centre's ray meets the water, and the seeds' labels."""
    components = seed_labels(rows, cols)
    stats, r_min, c_min = components.stats, components.r_min, components.c_min
    keep = [k for k in range(1, len(stats)) if stats[k, cv2.CC_STAT_AREA] >= min_area_px]
    if not keep:
        return [], components
    # cv2 centroids are in pixel indices; +0.5 converts them to the continuous pixel convention.
    centres = components.centroids[keep] + np.array([c_min + 0.5, r_min + 0.5])
    ground, valid = ray_plane_intersection(centres, cam_pos, R_wc, intr, 0.0)
    out = []
    for n, k in enumerate(keep):
        if not valid[n]:
            continue
        left, top = stats[k, cv2.CC_STAT_LEFT] + c_min, stats[k, cv2.CC_STAT_TOP] + r_min
        box = (top, top + stats[k, cv2.CC_STAT_HEIGHT], left, left + stats[k, cv2.CC_STAT_WIDTH])
        depth = float((ground[n] - cam_pos) @ R_wc[:, 2])
        out.append(Candidate(k, int(stats[k, cv2.CC_STAT_AREA]), box, ground[n, 0], ground[n, 1], depth))
    return out, components


def candidate_seeds(chosen: Candidate, components: SeedLabels, box: Box) -> np.ndarray:
    """Mask over the patch `box` (r0, r1, c0, c1), which holds the candidate's box, of the candidate's seeds."""
    r0, r1, c0, c1 = box
    r_min, c_min = components.r_min, components.c_min
    mask = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    br0, br1, bc0, bc1 = chosen.box
    mask[br0 - r0 : br1 - r0, bc0 - c0 : bc1 - c0] = (
        components.labels[br0 - r_min : br1 - r_min, bc0 - c_min : bc1 - c_min] == chosen.label
    )
    return mask


@dataclass
class _Track:
    x: float
    y: float
    yaw: float = math.nan
    missed: int = 0


class Tracks:
    """One track per hull: its last position (m) and heading (rad), dropped after more than `max_missed_frames`
    frames in a row without a detection; a track takes the candidate nearest to it within `max_jump_m` (m)."""

    def __init__(self, n: int, max_jump_m: float, max_missed_frames: int) -> None:
        self._n = n
        self._max_jump_m = max_jump_m
        self._max_missed_frames = max_missed_frames
        self._tracks: list[_Track | None] = [None] * n

    def reset(self) -> None:
        """Forget all tracks."""
        self._tracks = [None] * self._n

    def heading(self, i: int) -> float | None:
        """Hull i's last heading (rad), None without a track or heading."""
        track = self._tracks[i]
        return track.yaw if track is not None and math.isfinite(track.yaw) else None

    def select(self, i: int, found: list[Candidate]) -> Candidate | None:
        """The candidate (of at least one) hull i takes: the one nearest its track within the gate, none if that is
        beyond it; without a track the largest."""
        track = self._tracks[i]
        if track is None:
            return max(found, key=lambda c: c.area)
        dist = [math.hypot(c.x - track.x, c.y - track.y) for c in found]
        best = int(np.argmin(dist))
        return found[best] if dist[best] <= self._max_jump_m else None

    def seen(self, i: int, x: float, y: float, yaw: float) -> None:
        """Hull i detected at (x, y) (m) with heading yaw (rad)."""
        self._tracks[i] = _Track(x, y, yaw)

    def missed(self, i: int) -> None:
        """Hull i not detected in this frame."""
        track = self._tracks[i]
        if track is not None:
            track.missed += 1
            if track.missed > self._max_missed_frames:
                self._tracks[i] = None
