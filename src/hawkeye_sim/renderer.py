"""Simulated hawk-eye camera: draws the true USV hulls on a flat sea, anti-aliased by area coverage.

A hull is a flat rectangle on the water plane z = 0 centred on the USV position with its long axis along the
USV yaw; its bow patch (the front `marker_fraction` of the length) has a second colour so that heading is
observable from the image. Each pixel's colour is sea + sum_k frac_k (colour_k - sea), where frac_k is the
fraction of the pixel's area covered by region k (hull body or bow marker), estimated from
`supersample x supersample` sub-pixel samples per pixel, each back-projected onto the water plane through
pixel_to_ground (so tilted cameras are exact too) and tested against the hull rectangle. The samples form a
rank-1 lattice rather than a square grid, shifted per pixel; see :mod:`hawkeye_sim.hull_sampling`. Where hulls
overlap, the later hull wins sample by sample. Pixel conventions are those of :mod:`hawkeye_common.camera_model`.

`render` gives the rgb8 image on the flat sea colour, as the paper scenarios use it. `render_radiance` gives the
unrounded float image with the camera effects, each optional: a per-pixel sea radiance (wave texture and sun
glint, see :mod:`hawkeye_sim.sea_surface`) in place of the flat sea colour; motion blur, each sub-pixel sample
taken at its own time within an exposure centred on the frame's time (stratified per pixel, so the samples
integrate over space and time together); and an opaque occluder (:mod:`hawkeye_sim.occluder`) that hides
whatever lies under it, sample by sample. The sensor's gain and noise are applied afterwards, by
:mod:`hawkeye_sim.sensor`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_common.appearance import DEFAULT_SEA_RGB, HullAppearance, check_rgb
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_sim.hull_sampling import HullSampler, Motion
from hawkeye_sim.occluder import Occluder, OccluderCoverage, occluder_coverage


@dataclass(frozen=True)
class HullCoverage:
    """Area fractions in [0, 1] of the pixels [row0, row0 + h) x [col0, col0 + w) covered by one hull."""

    row0: int
    col0: int
    body: np.ndarray  # (h, w)
    marker: np.ndarray  # (h, w)


@dataclass(frozen=True)
class Exposure:
    """Motion during an exposure of duration_s centred on the frame's time: the hulls' rates (N, 3) [vx m/s,
    vy m/s, yaw rate rad/s] and the camera's velocity (3,) in m/s, all in the world frame and held constant."""

    duration_s: float
    usv_rates: np.ndarray
    cam_velocity: np.ndarray


def disjoint_boxes(boxes: Sequence[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Pairwise disjoint boxes (r0, r1, c0, c1), half-open, that cover `boxes`: the bounding boxes of the groups
    of boxes that overlap, directly or through others."""
    merged = list(boxes)
    while True:
        out: list[tuple[int, int, int, int]] = []
        for b in merged:
            for k, m in enumerate(out):
                if b[0] < m[1] and m[0] < b[1] and b[2] < m[3] and m[2] < b[3]:
                    out[k] = (min(b[0], m[0]), max(b[1], m[1]), min(b[2], m[2]), max(b[3], m[3]))
                    break
            else:
                out.append(b)
        if len(out) == len(merged):
            return out
        merged = out


def _motions(states: np.ndarray, exposure: Exposure | None) -> list[Motion | None]:
    """Per hull, its motion during the exposure; None for every hull without one or with a zero duration."""
    if exposure is None or not exposure.duration_s > 0.0:
        return [None] * len(states)
    rates = np.asarray(exposure.usv_rates, dtype=float)
    cam_vel = np.asarray(exposure.cam_velocity, dtype=float)
    if rates.shape != states.shape or cam_vel.shape != (3,):
        raise ValueError(f"exposure needs usv_rates of shape {states.shape} and cam_velocity (3,), got "
                         f"{rates.shape} and {cam_vel.shape}")
    return [(float(exposure.duration_s), rate, cam_vel) for rate in rates]


def _hide_overlaps(boxes: Sequence[tuple[int, int, int, int] | None],
                   masks: Sequence[tuple[np.ndarray, np.ndarray] | None]) -> None:
    """Clear, in place, the samples of each hull's (body, marker) masks that a later hull covers."""
    for j in range(len(boxes)):
        box_j, masks_j = boxes[j], masks[j]
        if box_j is None or masks_j is None:
            continue
        for k in range(j):
            box_k, masks_k = boxes[k], masks[k]
            if box_k is None or masks_k is None:
                continue
            r0, r1 = max(box_j[0], box_k[0]), min(box_j[1], box_k[1])
            c0, c1 = max(box_j[2], box_k[2]), min(box_j[3], box_k[3])
            if r0 >= r1 or c0 >= c1:
                continue
            # Samples are at the same sub-pixel points for every hull, so hiding works sample by sample.
            covered = (masks_j[0] | masks_j[1])[r0 - box_j[0] : r1 - box_j[0], c0 - box_j[2] : c1 - box_j[2]]
            for mask in masks_k:
                mask[r0 - box_k[0] : r1 - box_k[0], c0 - box_k[2] : c1 - box_k[2]] &= ~covered


def _fractions(boxes: Sequence[tuple[int, int, int, int] | None],
               masks: Sequence[tuple[np.ndarray, np.ndarray] | None], samples: int) -> list[HullCoverage | None]:
    """Per hull, the fraction of each pixel's `samples` sub-pixel samples in its box that fall on its body and on
    its marker; None for a hull with no box or with no sample on it."""
    out: list[HullCoverage | None] = []
    inv = 1.0 / samples
    for box, mask_pair in zip(boxes, masks):
        if box is None or mask_pair is None:
            out.append(None)
            continue
        body = np.count_nonzero(mask_pair[0], axis=2) * inv
        marker = np.count_nonzero(mask_pair[1], axis=2) * inv
        if not (body.any() or marker.any()):
            out.append(None)
            continue
        out.append(HullCoverage(box[0], box[2], body, marker))
    return out


class HawkEyeRenderer:
    """Renders rgb8 images of USV hulls seen by a camera with the given intrinsics.

    Not thread-safe: one scratch buffer is reused between calls.
    """

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        hulls: Sequence[HullAppearance],
        sea_rgb: Sequence[int] = DEFAULT_SEA_RGB,
        supersample: int = 8,
    ) -> None:
        if len(hulls) == 0:
            raise ValueError("HawkEyeRenderer needs at least one hull")
        if isinstance(supersample, bool) or not isinstance(supersample, (int, np.integer)) or supersample < 1:
            raise ValueError(f"supersample must be an integer >= 1, got {supersample!r}")
        self.intrinsics = intrinsics
        self.hulls = tuple(hulls)
        self.sea_rgb = check_rgb("sea_rgb", sea_rgb)
        self.supersample = int(supersample)
        h, w = intrinsics.height_px, intrinsics.width_px
        sea = np.asarray(self.sea_rgb, dtype=np.float64)
        self._sea_image = np.empty((h, w, 3), dtype=np.uint8)
        self._sea_image[:] = self.sea_rgb
        self._sea = sea
        self._body_delta = [np.asarray(hl.body_rgb, dtype=np.float64) - sea for hl in self.hulls]
        self._marker_delta = [np.asarray(hl.marker_rgb, dtype=np.float64) - sea for hl in self.hulls]
        # Colour offsets from the sea are accumulated here, then zeroed again in the touched boxes only.
        self._delta = np.zeros((h, w, 3), dtype=np.float64)
        self.sampler = HullSampler(intrinsics, self.supersample)

    def _check_states(self, usv_states: np.ndarray) -> np.ndarray:
        states = np.asarray(usv_states, dtype=float)
        if states.shape != (len(self.hulls), 3):
            raise ValueError(f"usv_states must have shape ({len(self.hulls)}, 3) [x, y, yaw], got {states.shape}")
        return states

    def coverage(
        self,
        cam_pos: np.ndarray,
        R_wc: np.ndarray,
        usv_states: np.ndarray,
        exposure: Exposure | None = None,
        occluder: Occluder | None = None,
    ) -> list[HullCoverage | None]:
        """Per hull, the pixel area fractions of its body and marker (None if not in the image), averaged over the
        exposure if one is given, with the samples under the occluder left out.

        Where hulls overlap, a later hull hides an earlier one sample by sample.
        """
        cam_pos = np.asarray(cam_pos, dtype=float)
        R_wc = np.asarray(R_wc, dtype=float)
        states = self._check_states(usv_states)
        if occluder is not None and not occluder.height_m < cam_pos[2]:
            raise ValueError(f"occluder at {occluder.height_m} m is not below the camera at {cam_pos[2]} m")
        boxes: list[tuple[int, int, int, int] | None] = []
        masks: list[tuple[np.ndarray, np.ndarray] | None] = []
        for hull, state, motion in zip(self.hulls, states, _motions(states, exposure)):
            box = self.sampler.motion_box(hull, state, cam_pos, R_wc, motion)
            boxes.append(box)
            masks.append(None if box is None else self.sampler.sample_masks(hull, state, box, cam_pos, R_wc, motion,
                                                                            occluder))
        _hide_overlaps(boxes, masks)
        return _fractions(boxes, masks, self.sampler.lattice.shape[0])

    def render(self, cam_pos: np.ndarray, R_wc: np.ndarray, usv_states: np.ndarray) -> np.ndarray:
        """rgb8 image (H, W, 3), row-major, of the hulls at usv_states (N, 3) [x m, y m, yaw rad]."""
        covs = self.coverage(cam_pos, R_wc, usv_states)
        image = self._sea_image.copy()
        touched: list[tuple[slice, slice]] = []
        for i, cov in enumerate(covs):
            if cov is None:
                continue
            h, w = cov.body.shape
            region = (slice(cov.row0, cov.row0 + h), slice(cov.col0, cov.col0 + w))
            for c in range(3):  # by channel: broadcast over 3 channels, numpy loops once per pixel
                self._delta[region + (c,)] += cov.body * self._body_delta[i][c] + cov.marker * self._marker_delta[i][c]
            touched.append(region)
        for region in touched:
            for c in range(3):
                colour = np.rint(self._sea[c] + self._delta[region + (c,)])
                image[region + (c,)] = np.clip(colour, 0.0, 255.0).astype(np.uint8)
        for region in touched:
            self._delta[region] = 0.0
        return image

    def occluder_coverage(self, cam_pos: np.ndarray, R_wc: np.ndarray, occluder: Occluder) -> OccluderCoverage | None:
        """Pixel area fractions of the occluder (None if not in the image), its edge pixels sampled at the same
        sub-pixel points as the hulls; see :func:`hawkeye_sim.occluder.occluder_coverage`."""
        return occluder_coverage(occluder, cam_pos, R_wc, self.intrinsics, self.sampler.pixel_samples)

    def render_radiance(
        self,
        cam_pos: np.ndarray,
        R_wc: np.ndarray,
        usv_states: np.ndarray,
        sea: np.ndarray | None = None,
        exposure: Exposure | None = None,
        occluder: Occluder | None = None,
    ) -> np.ndarray:
        """Unrounded image (H, W, 3) float32 in rgb8 units: the sea radiance `sea` (H, W, 3) (the flat sea colour if
        None) with the hulls, blurred over the exposure, and the occluder in front."""
        intr = self.intrinsics
        shape = (intr.height_px, intr.width_px, 3)
        image = np.empty(shape, dtype=np.float32)
        if sea is None:
            image[:] = self._sea
        else:
            if np.shape(sea) != shape:
                raise ValueError(f"sea radiance must have shape {shape}, got {np.shape(sea)}")
            image[:] = sea
        covered = np.zeros(shape[:2], dtype=np.float32)  # sum of the fractions of everything in front of the sea
        colour = np.zeros(shape, dtype=np.float32)  # sum of fraction x colour
        boxes: list[tuple[int, int, int, int]] = []
        occ = None if occluder is None else self.occluder_coverage(cam_pos, R_wc, occluder)
        if occ is not None:
            h, w = occ.fraction.shape
            covered[occ.row0 : occ.row0 + h, occ.col0 : occ.col0 + w] += occ.fraction
            rgb = np.asarray(occluder.rgb, dtype=np.float32)
            for c in range(3):  # by channel: broadcast over 3 channels, numpy loops once per pixel
                colour[occ.row0 : occ.row0 + h, occ.col0 : occ.col0 + w, c] += occ.fraction * rgb[c]
            boxes.append((occ.row0, occ.row0 + h, occ.col0, occ.col0 + w))
        for i, cov in enumerate(self.coverage(cam_pos, R_wc, usv_states, exposure, occluder)):
            if cov is None:
                continue
            h, w = cov.body.shape
            region = (slice(cov.row0, cov.row0 + h), slice(cov.col0, cov.col0 + w))
            covered[region] += cov.body + cov.marker
            body_rgb = np.asarray(self.hulls[i].body_rgb, dtype=np.float64)
            marker_rgb = np.asarray(self.hulls[i].marker_rgb, dtype=np.float64)
            for c in range(3):
                colour[region + (c,)] += cov.body * body_rgb[c] + cov.marker * marker_rgb[c]
            boxes.append((cov.row0, cov.row0 + h, cov.col0, cov.col0 + w))
        # Outside the boxes nothing covers the sea: image * 1 + 0 is the image.
        for r0, r1, c0, c1 in disjoint_boxes(boxes):
            region = (slice(r0, r1), slice(c0, c1))
            keep = 1.0 - covered[region]
            for c in range(3):
                channel = image[region + (c,)]
                channel *= keep
                channel += colour[region + (c,)]
        return image
