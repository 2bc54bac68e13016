"""Simulated hawk-eye camera: draws the true USV hulls on a flat sea, anti-aliased by area coverage.

A hull is a flat rectangle on the water plane z = 0 centred on the USV position with its long axis along the
USV yaw; its bow patch (the front `marker_fraction` of the length) has a second colour so that heading is
observable from the image. Each pixel's colour is sea + sum_k frac_k (colour_k - sea), where frac_k is the
fraction of the pixel's area covered by region k (hull body or bow marker), estimated from
`supersample x supersample` sub-pixel samples per pixel, each back-projected onto the water plane through
pixel_to_ground (so tilted cameras are exact too) and tested against the hull rectangle. The samples form a
rank-1 lattice rather than a square grid, shifted per pixel; see `_sample_lattice`. Where hulls overlap, the
later hull wins sample by sample. Pixel conventions are those of :mod:`hawkeye_perception.camera_model`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_perception.appearance import DEFAULT_SEA_RGB, HullAppearance, check_rgb
from hawkeye_perception.camera_model import CameraIntrinsics, ray_plane_intersection, pixel_to_ground, project

_SHIFT_SEED = 20240611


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


@dataclass(frozen=True)
class HullCoverage:
    """Area fractions in [0, 1] of the pixels [row0, row0 + h) x [col0, col0 + w) covered by one hull."""

    row0: int
    col0: int
    body: np.ndarray  # (h, w)
    marker: np.ndarray  # (h, w)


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
        c0 = max(int(math.floor(pixels[:, 0].min())) - 1, 0)
        c1 = min(int(math.floor(pixels[:, 0].max())) + 2, intr.width_px)
        r0 = max(int(math.floor(pixels[:, 1].min())) - 1, 0)
        r1 = min(int(math.floor(pixels[:, 1].max())) + 2, intr.height_px)
        if c0 >= c1 or r0 >= r1:
            return None
        box_corners = np.array([[c0, r0], [c1, r0], [c1, r1], [c0, r1]], dtype=float)
        _, valid = ray_plane_intersection(box_corners, cam_pos, R_wc, intr, 0.0)
        if not np.all(valid):
            return None  # the horizon crosses the box: only possible for a camera tilted beyond its half FOV
        return r0, r1, c0, c1

    def _sample_masks(
        self,
        hull: HullAppearance,
        state: np.ndarray,
        box: tuple[int, int, int, int],
        cam_pos: np.ndarray,
        R_wc: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Boolean (h, w, S*S) masks of the sub-pixel samples that fall on the body and on the marker."""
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
        ground = pixel_to_ground(samples.reshape(2, -1).T, cam_pos, R_wc, self.intrinsics)
        x, y, yaw = state
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = ground[:, 0] - x, ground[:, 1] - y
        along = c * dx + s * dy
        across = -s * dx + c * dy
        half_l = 0.5 * hull.length_m
        on_hull = (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= half_l)
        bow = along >= half_l - hull.marker_fraction * hull.length_m
        return (on_hull & ~bow).reshape(h, w, n), (on_hull & bow).reshape(h, w, n)

    def coverage(self, cam_pos: np.ndarray, R_wc: np.ndarray, usv_states: np.ndarray) -> list[HullCoverage | None]:
        """Per hull, the pixel area fractions of its body and marker (None if not in the image).

        Where hulls overlap, a later hull hides an earlier one sample by sample.
        """
        cam_pos = np.asarray(cam_pos, dtype=float)
        R_wc = np.asarray(R_wc, dtype=float)
        states = self._check_states(usv_states)
        boxes: list[tuple[int, int, int, int] | None] = []
        masks: list[tuple[np.ndarray, np.ndarray] | None] = []
        for hull, state in zip(self.hulls, states):
            box = self._pixel_box(hull, state, cam_pos, R_wc)
            boxes.append(box)
            masks.append(None if box is None else self._sample_masks(hull, state, box, cam_pos, R_wc))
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
            self._delta[region] += (
                cov.body[..., None] * self._body_delta[i] + cov.marker[..., None] * self._marker_delta[i]
            )
            touched.append(region)
        for region in touched:
            colour = np.rint(self._sea + self._delta[region])
            image[region] = np.clip(colour, 0.0, 255.0).astype(np.uint8)
        for region in touched:
            self._delta[region] = 0.0
        return image


def gimbal_residual(seed: int, stamp_ns: int, std_rad: float) -> tuple[float, float]:
    """The gimbal's residual (roll, pitch) in rad of the frame at stamp_ns: Gaussian, the same for a re-rendered
    frame and in every run (drawn from the seed and the stamp, not from a running generator)."""
    if std_rad == 0.0:
        return 0.0, 0.0
    roll, pitch = np.random.default_rng([seed, stamp_ns]).normal(0.0, std_rad, 2)
    return float(roll), float(pitch)


def expose(rgb: np.ndarray, gain_rgb: Sequence[float], noise_std_dn: float, seed: int, stamp_ns: int) -> np.ndarray:
    """What the sensor records of a rendered frame: each channel scaled by the light's gain (level and colour
    temperature), plus Gaussian noise of noise_std_dn (rgb8 units) drawn from the seed and the frame's stamp,
    rounded and clipped to uint8. The identity for unit gains and no noise."""
    gain = np.asarray(gain_rgb, dtype=float)
    if gain.shape != (3,) or np.any(gain < 0.0):
        raise ValueError(f"gain_rgb must be 3 values >= 0, got {gain_rgb!r}")
    if np.all(gain == 1.0) and noise_std_dn == 0.0:
        return rgb
    out = rgb * gain
    if noise_std_dn > 0.0:
        out = out + np.random.default_rng([seed, stamp_ns]).normal(0.0, noise_std_dn, rgb.shape)
    return np.clip(np.rint(out), 0, 255).astype(np.uint8)
