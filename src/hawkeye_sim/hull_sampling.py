"""The hawk-eye camera's sub-pixel samples and which of them fall on a hull.

Each pixel takes `supersample x supersample` samples at the points of a rank-1 lattice (see `_sample_lattice`),
shifted per pixel, each back-projected onto the water plane z = 0 through pixel_to_ground and tested against the
hull rectangle (body, or the bow marker patch). Under motion blur each sample is taken at its own time within the
exposure. Pixel conventions are those of :mod:`hawkeye_common.camera_model`; the renderer
(:mod:`hawkeye_sim.renderer`) turns the masks into area fractions and colours.
"""

from __future__ import annotations

import math

import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_common.camera_model import (CameraIntrinsics, corner_grid_to_ground, pixel_to_ground, project,
                                         ray_plane_intersection)
from hawkeye_sim.occluder import Occluder
from hawkeye_sim.pixel_box import bounding_box

_SHIFT_SEED = 20240611
_TIME_SEED = 20261212

# One hull's motion during an exposure: (exposure s, hull rate [vx m/s, vy m/s, yaw rate rad/s], camera velocity
# (3,) m/s), all in the world frame.
Motion = tuple[float, np.ndarray, np.ndarray]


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


class HullSampler:
    """The sub-pixel samples of a camera with the given intrinsics, and the masks of those on a hull."""

    def __init__(self, intrinsics: CameraIntrinsics, supersample: int) -> None:
        self.intrinsics = intrinsics
        h, w = intrinsics.height_px, intrinsics.width_px
        self.lattice = _sample_lattice(supersample)
        # Per-pixel toroidal shifts of the lattice (Cranley-Patterson rotation) decorrelate the coverage errors of
        # neighbouring edge pixels, so they average out in a hull's centroid instead of adding up along an edge.
        # A fixed seed keeps rendering deterministic.
        self._shift = np.random.default_rng(_SHIFT_SEED).random((h, w, 2))
        # Motion blur: sample k of a pixel is taken at exposure fraction (perm_k + shift) / n - 1/2, shift in [0, 1)
        # per pixel: one sample in every 1/n of the exposure (stratified), the order decorrelated from position.
        time_rng = np.random.default_rng(_TIME_SEED)
        n = self.lattice.shape[0]
        self._time_slot = time_rng.permutation(n) / n - 0.5
        self._time_shift = time_rng.random((h, w)) / n

    def pixel_box(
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

    def motion_box(
        self, hull: HullAppearance, state: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray, motion: Motion | None,
    ) -> tuple[int, int, int, int] | None:
        """The pixel box of the hull over the whole exposure: the union of its boxes at the start and the end."""
        if motion is None or motion[0] == 0.0:
            return self.pixel_box(hull, state, cam_pos, R_wc)
        exposure, rate, cam_vel = motion
        boxes = [self.pixel_box(hull, state + tau * rate, cam_pos + tau * cam_vel, R_wc)
                 for tau in (-0.5 * exposure, 0.5 * exposure)]
        boxes = [b for b in boxes if b is not None]
        if not boxes:
            return None
        return (min(b[0] for b in boxes), max(b[1] for b in boxes), min(b[2] for b in boxes),
                max(b[3] for b in boxes))

    def box_samples(self, box: tuple[int, int, int, int], cam_pos: np.ndarray, R_wc: np.ndarray) -> np.ndarray:
        """Water points (h * w * S*S, 3) of the sub-pixel samples of the pixels in box, in (row, col, sample) order."""
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self.lattice.shape[0]
        # Column-major (M, 2) so that the u and v columns are contiguous for pixel_to_ground.
        samples = np.empty((2, h, w, n))
        for axis, start, stop in ((0, c0, c1), (1, r0, r1)):
            offset = samples[axis]
            np.add(self.lattice[:, axis], self._shift[r0:r1, c0:c1, axis, None], out=offset)
            offset -= offset >= 1.0  # wrap the shifted lattice back into the pixel
            if axis == 0:
                offset += np.arange(start, stop, dtype=np.float64)[None, :, None]
            else:
                offset += np.arange(start, stop, dtype=np.float64)[:, None, None]
        return pixel_to_ground(samples.reshape(2, -1).T, cam_pos, R_wc, self.intrinsics)

    def pixel_samples(self, rows: np.ndarray, cols: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray) -> np.ndarray:
        """Water points (P * S*S, 3) of the sub-pixel samples of the pixels (rows, cols) (P,), the same points as
        box_samples takes in those pixels."""
        out = np.empty((2, rows.size, self.lattice.shape[0]))
        for axis, index in ((0, cols), (1, rows)):
            offset = out[axis]
            np.add(self.lattice[:, axis], self._shift[rows, cols, axis, None], out=offset)
            offset -= offset >= 1.0
            offset += index.astype(np.float64)[:, None]
        return pixel_to_ground(out.reshape(2, -1).T, cam_pos, R_wc, self.intrinsics)

    def sample_masks(
        self,
        hull: HullAppearance,
        state: np.ndarray,
        box: tuple[int, int, int, int],
        cam_pos: np.ndarray,
        R_wc: np.ndarray,
        motion: Motion | None = None,
        occluder: Occluder | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Boolean (h, w, S*S) masks of the sub-pixel samples that fall on the body and on the marker.

        motion = (exposure s, hull rate [vx, vy, yaw rate], camera velocity (3,)): each sample sees the scene at its
        own time. The occluder, taken at the frame's time, hides the samples under it.
        """
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self.lattice.shape[0]
        still = motion is None or motion[0] == 0.0
        if still and occluder is None:
            return self._still_masks(hull, state, box, cam_pos, R_wc)
        ground = self.box_samples(box, cam_pos, R_wc)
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
        """sample_masks of a hull at rest with no occluder, the same to the bit: a pixel whose footprint on the
        water (the quadrilateral of its corners' rays; the samples lie inside it) lies wholly on the body, wholly on
        the bow marker or wholly beyond one side of the hull takes all or none of its samples there; only the
        others, along the hull's outline, are sampled."""
        r0, r1, c0, c1 = box
        h, w, n = r1 - r0, c1 - c0, self.lattice.shape[0]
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
            ground = self.pixel_samples(rows + r0, cols + c0, cam_pos, R_wc)
            dx, dy = ground[:, 0] - x, ground[:, 1] - y
            on_hull, bow = _on_hull(hull, c * dx + s * dy, -s * dx + c * dy)
            body[rows, cols] = (on_hull & ~bow).reshape(-1, n)
            marker[rows, cols] = (on_hull & bow).reshape(-1, n)
        return body, marker
