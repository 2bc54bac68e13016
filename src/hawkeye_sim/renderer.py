"""Simulated hawk-eye camera: draws the true USV hulls on a flat sea, anti-aliased by area coverage.

A hull is a flat rectangle on the water plane z = 0 centred on the USV position with its long axis along the
USV yaw; its bow patch (the front `marker_fraction` of the length) has a second colour so that heading is
observable from the image. Each pixel's colour is sea + sum_k frac_k (colour_k - sea), where frac_k is the
fraction of the pixel's area covered by region k (hull body or bow marker), estimated from
`supersample x supersample` sub-pixel samples per pixel, each back-projected onto the water plane through
pixel_to_ground (so tilted cameras are exact too) and tested against the hull rectangle. The samples form a
rank-1 lattice rather than a square grid, shifted per pixel; see `_sample_lattice`. Where hulls overlap, the
later hull wins sample by sample. Pixel conventions are those of :mod:`hawkeye_common.camera_model`.

`render` gives the rgb8 image on the flat sea colour, as the paper scenarios use it. `render_radiance` gives the
unrounded float image with the camera effects, each optional: a per-pixel sea radiance (wave texture and sun
glint, see :mod:`hawkeye_sim.sea_surface`) in place of the flat sea colour; motion blur, each sub-pixel sample
taken at its own time within an exposure centred on the frame's time (stratified per pixel, so the samples
integrate over space and time together); and an opaque occluder (:mod:`hawkeye_sim.occluder`) that hides
whatever lies under it, sample by sample. The sensor's gain and noise are applied afterwards, by
:mod:`hawkeye_sim.sensor`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_common.appearance import DEFAULT_SEA_RGB, HullAppearance, check_rgb
from hawkeye_common.camera_model import (CameraIntrinsics, corner_grid_to_ground, pixel_to_ground, project,
                                         ray_plane_intersection)
from hawkeye_sim.occluder import Occluder, OccluderCoverage, occluder_coverage
from hawkeye_sim.pixel_box import bounding_box

_SHIFT_SEED = 20240611
_TIME_SEED = 20261212


def _sample_lattice(supersample: int) -> np.ndarray:
    """Sub-pixel sample offsets (S*S, 2) in [0, 1): the rank-1 lattice (k, k g mod n) / n, n = S*S.

    g maximises the smallest toroidal distance between samples, so every straight edge, axis-aligned ones
    included, is resolved to about 1/n px (a regular S x S grid resolves axis-aligned edges only to 1/S px).
    """
    n = supersample * supersample
    k = np.arange(n)
    best_g, best_d = 1, -1.0
    for g in range(1, max(n, 2)):
        if math.gcd(g, n) != 1:
            continue
        x = k[1:] / n
        y = (k[1:] * g % n) / n
        d = float(np.min(np.hypot(np.minimum(x, 1.0 - x), np.minimum(y, 1.0 - y)))) if n > 1 else 1.0
        if d > best_d + 1e-12:
            best_g, best_d = g, d
    return np.column_stack(((k + 0.5) / n, ((k * best_g) % n + 0.5) / n))


# Distance (m) by which a pixel's footprint must clear the hull's outline to take all or none of its samples without
# sampling them: far above the rounding of the rays (about 1e-14 m at these ranges).
_FOOTPRINT_MARGIN_M = 1e-6


def _on_hull(hull: HullAppearance, along: np.ndarray, across: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Masks of the points at (along, across) m from the hull's centre in its frame that lie on the hull, and of
    those at or ahead of its bow patch's start."""
    half_l = 0.5 * hull.length_m
    on_hull = (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= half_l)
    return on_hull, along >= half_l - hull.marker_fraction * hull.length_m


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
        self._lattice = _sample_lattice(self.supersample)
        # Per-pixel toroidal shifts of the lattice (Cranley-Patterson rotation) decorrelate the coverage errors of
        # neighbouring edge pixels, so they average out in a hull's centroid instead of adding up along an edge.
        # A fixed seed keeps rendering deterministic.
        self._shift = np.random.default_rng(_SHIFT_SEED).random((h, w, 2))
        # Motion blur: sample k of a pixel is taken at exposure fraction (perm_k + shift) / n - 1/2, shift in [0, 1)
        # per pixel: one sample in every 1/n of the exposure (stratified), the order decorrelated from position.
        time_rng = np.random.default_rng(_TIME_SEED)
        n = self._lattice.shape[0]
        self._time_slot = time_rng.permutation(n) / n - 0.5
        self._time_shift = time_rng.random((h, w)) / n

    def _check_states(self, usv_states: np.ndarray) -> np.ndarray:
        states = np.asarray(usv_states, dtype=float)
        if states.shape != (len(self.hulls), 3):
            raise ValueError(f"usv_states must have shape ({len(self.hulls)}, 3) [x, y, yaw], got {states.shape}")
        return states

    def _pixel_box(
        self, hull: HullAppearance, state: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray
    ) -> tuple[int, int, int, int] | None:
        """Clipped pixel box (r0, r1, c0, c1), end-exclusive, around the projected hull (+1 px), or None."""
        intr = self.intrinsics
        pixels, depth = project(hull.corners(*state), cam_pos, R_wc, intr)
        if np.any(depth <= 0.0):
            return None  # a hull crossing behind the camera is not imaged by a real camera either
        box = bounding_box(pixels, intr)
        if box is None:
            return None
        r0, r1, c0, c1 = box
        box_corners = np.array([[c0, r0], [c1, r0], [c1, r1], [c0, r1]], dtype=float)
        _, valid = ray_plane_intersection(box_corners, cam_pos, R_wc, intr, 0.0)
        if not np.all(valid):
            return None  # the horizon crosses the box: only possible for a camera tilted beyond its half FOV
        return r0, r1, c0, c1

    def _box_samples(self, box: tuple[int, int, int, int], cam_pos: np.ndarray, R_wc: np.ndarray) -> np.ndarray:
        """Water points (h * w * S*S, 3) of the sub-pixel samples of the pixels in box, in (row, col, sample) order."""
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self._lattice.shape[0]
        # Column-major (M, 2) so that the u and v columns are contiguous for pixel_to_ground.
        samples = np.empty((2, h, w, n))
        for axis, start, stop in ((0, c0, c1), (1, r0, r1)):
            offset = samples[axis]
            np.add(self._lattice[:, axis], self._shift[r0:r1, c0:c1, axis, None], out=offset)
            offset -= offset >= 1.0  # wrap the shifted lattice back into the pixel
            if axis == 0:
                offset += np.arange(start, stop, dtype=np.float64)[None, :, None]
            else:
                offset += np.arange(start, stop, dtype=np.float64)[:, None, None]
        return pixel_to_ground(samples.reshape(2, -1).T, cam_pos, R_wc, self.intrinsics)

    def _sample_masks(
        self,
        hull: HullAppearance,
        state: np.ndarray,
        box: tuple[int, int, int, int],
        cam_pos: np.ndarray,
        R_wc: np.ndarray,
        motion: tuple[float, np.ndarray, np.ndarray] | None = None,
        occluder: Occluder | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Boolean (h, w, S*S) masks of the sub-pixel samples that fall on the body and on the marker.

        motion = (exposure s, hull rate [vx, vy, yaw rate], camera velocity (3,)): each sample sees the scene at its
        own time. The occluder, taken at the frame's time, hides the samples under it.
        """
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self._lattice.shape[0]
        still = motion is None or motion[0] == 0.0
        if still and occluder is None:
            return self._still_masks(hull, state, box, cam_pos, R_wc)
        ground = self._box_samples(box, cam_pos, R_wc)
        gx, gy = ground[:, 0], ground[:, 1]
        x, y, yaw = state
        if still:
            c, s = math.cos(yaw), math.sin(yaw)
            dx, dy = gx - x, gy - y
        else:
            exposure, rate, cam_vel = motion
            tau = (exposure * (self._time_slot + self._time_shift[r0:r1, c0:c1, None])).ravel()
            # A camera moved by D sees, along the same pixel ray, the water point moved by D_xy + D_z (g - c)_xy / c_z.
            dx = gx + tau * (cam_vel[0] + cam_vel[2] * (gx - cam_pos[0]) / cam_pos[2]) - (x + rate[0] * tau)
            dy = gy + tau * (cam_vel[1] + cam_vel[2] * (gy - cam_pos[1]) / cam_pos[2]) - (y + rate[1] * tau)
            heading = yaw + rate[2] * tau
            c, s = np.cos(heading), np.sin(heading)
        on_hull, bow = _on_hull(hull, c * dx + s * dy, -s * dx + c * dy)
        if occluder is not None:
            on_hull &= ~occluder.covers(gx, gy, cam_pos)
        return (on_hull & ~bow).reshape(h, w, n), (on_hull & bow).reshape(h, w, n)

    def _still_masks(self, hull: HullAppearance, state: np.ndarray, box: tuple[int, int, int, int],
                     cam_pos: np.ndarray, R_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """_sample_masks of a hull at rest with no occluder, the same to the bit: a pixel whose footprint on the
        water (the quadrilateral of its corners' rays; the samples lie inside it) lies wholly on the body, wholly on
        the bow marker or wholly beyond one side of the hull takes all or none of its samples there; only the
        others, along the hull's outline, are sampled."""
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self._lattice.shape[0]
        x, y, yaw = state
        c, s = math.cos(yaw), math.sin(yaw)
        gx, gy = corner_grid_to_ground(box, cam_pos, R_wc, self.intrinsics)
        dx, dy = gx - x, gy - y
        along, across = c * dx + s * dy, -s * dx + c * dy
        # Each pixel's extremes over its four corners: along and across are affine on the water plane, so they
        # bound the values at every point of the footprint.
        quad = [(a[:-1, :-1], a[:-1, 1:], a[1:, :-1], a[1:, 1:]) for a in (along, across)]
        lo_al, hi_al = np.minimum.reduce(quad[0]), np.maximum.reduce(quad[0])
        lo_ac, hi_ac = np.minimum.reduce(quad[1]), np.maximum.reduce(quad[1])
        half_l, half_b, eps = 0.5 * hull.length_m, 0.5 * hull.beam_m, _FOOTPRINT_MARGIN_M
        bow_from = half_l - hull.marker_fraction * hull.length_m
        within = (lo_ac >= eps - half_b) & (hi_ac <= half_b - eps) & (lo_al >= eps - half_l) & (hi_al <= half_l - eps)
        all_body = within & (hi_al <= bow_from - eps)
        all_marker = within & (lo_al >= bow_from + eps)
        beyond = (lo_ac > half_b + eps) | (hi_ac < -half_b - eps) | (lo_al > half_l + eps) | (hi_al < -half_l - eps)
        body = np.zeros((h, w, n), dtype=bool)
        marker = np.zeros((h, w, n), dtype=bool)
        body[all_body] = True
        marker[all_marker] = True
        rows, cols = np.nonzero(~(all_body | all_marker | beyond))
        if rows.size:
            ground = self._pixel_samples(rows + r0, cols + c0, cam_pos, R_wc)
            dx, dy = ground[:, 0] - x, ground[:, 1] - y
            on_hull, bow = _on_hull(hull, c * dx + s * dy, -s * dx + c * dy)
            body[rows, cols] = (on_hull & ~bow).reshape(-1, n)
            marker[rows, cols] = (on_hull & bow).reshape(-1, n)
        return body, marker

    def _motion_box(
        self, hull: HullAppearance, state: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray,
        motion: tuple[float, np.ndarray, np.ndarray] | None,
    ) -> tuple[int, int, int, int] | None:
        """The pixel box of the hull over the whole exposure: the union of its boxes at the start and the end."""
        if motion is None or motion[0] == 0.0:
            return self._pixel_box(hull, state, cam_pos, R_wc)
        exposure, rate, cam_vel = motion
        boxes = [self._pixel_box(hull, state + tau * rate, cam_pos + tau * cam_vel, R_wc)
                 for tau in (-0.5 * exposure, 0.5 * exposure)]
        boxes = [b for b in boxes if b is not None]
        if not boxes:
            return None
        return (min(b[0] for b in boxes), max(b[1] for b in boxes), min(b[2] for b in boxes),
                max(b[3] for b in boxes))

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
        motions: list[tuple[float, np.ndarray, np.ndarray] | None] = [None] * len(states)
        if exposure is not None and exposure.duration_s > 0.0:
            rates = np.asarray(exposure.usv_rates, dtype=float)
            cam_vel = np.asarray(exposure.cam_velocity, dtype=float)
            if rates.shape != states.shape or cam_vel.shape != (3,):
                raise ValueError(f"exposure needs usv_rates of shape {states.shape} and cam_velocity (3,), got "
                                 f"{rates.shape} and {cam_vel.shape}")
            motions = [(float(exposure.duration_s), rate, cam_vel) for rate in rates]
        boxes: list[tuple[int, int, int, int] | None] = []
        masks: list[tuple[np.ndarray, np.ndarray] | None] = []
        for hull, state, motion in zip(self.hulls, states, motions):
            box = self._motion_box(hull, state, cam_pos, R_wc, motion)
            boxes.append(box)
            masks.append(None if box is None else self._sample_masks(hull, state, box, cam_pos, R_wc, motion,
                                                                    occluder))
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
        out: list[HullCoverage | None] = []
        inv = 1.0 / self._lattice.shape[0]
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

    def _pixel_samples(self, rows: np.ndarray, cols: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray) -> np.ndarray:
        """Water points (P * S*S, 3) of the sub-pixel samples of the pixels (rows, cols) (P,), the same points as
        _box_samples takes in those pixels."""
        out = np.empty((2, rows.size, self._lattice.shape[0]))
        for axis, index in ((0, cols), (1, rows)):
            offset = out[axis]
            np.add(self._lattice[:, axis], self._shift[rows, cols, axis, None], out=offset)
            offset -= offset >= 1.0
            offset += index.astype(np.float64)[:, None]
        return pixel_to_ground(out.reshape(2, -1).T, cam_pos, R_wc, self.intrinsics)

    def occluder_coverage(self, cam_pos: np.ndarray, R_wc: np.ndarray, occluder: Occluder) -> OccluderCoverage | None:
        """Pixel area fractions of the occluder (None if not in the image), its edge pixels sampled at the same
        sub-pixel points as the hulls; see :func:`hawkeye_sim.occluder.occluder_coverage`."""
        return occluder_coverage(occluder, cam_pos, R_wc, self.intrinsics, self._pixel_samples)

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
