"""Segmentation: each hull's seed pixels in a frame, and the 8-connected regions that hold seeds."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_perception.colours import is_seed

KERNEL_3X3 = np.ones((3, 3), dtype=np.uint8)

# Largest share of the image outside the sea box for which seeds are found by the exact test on those pixels alone
# (SeedFinder._sparse); above it a float32 projection of the whole image thins them out first.
_SPARSE_SHARE = 0.05

Seeds = tuple[np.ndarray, np.ndarray]  # rows and columns of a hull's seed pixels
Box = tuple[int, int, int, int]  # r0, r1, c0, c1 of a patch in image pixels, end-exclusive


def has_label(labels: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """np.isin(labels, keep) for a label image: one comparison for the usual single label."""
    if keep.size == 1:
        return labels == keep[0]
    return np.isin(labels, keep)


def components_holding(mask: np.ndarray, at: np.ndarray | Seeds) -> np.ndarray:
    """Mask of the 8-connected components of the uint8 `mask` that hold a pixel of `at` (a boolean mask of the same
    shape, or rows and columns)."""
    _, labels = cv2.connectedComponents(mask, connectivity=8)
    held = np.unique(labels[at])
    return has_label(labels, held[held > 0])


def support_region(explained: np.ndarray, total: np.ndarray, min_fraction: float, seed_mask: np.ndarray
                   ) -> np.ndarray | None:
    """A hull's support in its patch: the 8-connected regions of explained pixels with a hull fraction `total` of at
    least `min_fraction` that hold its seeds (`seed_mask`), grown by one pixel within the explained pixels so that
    faint anti-aliased edges count too; None when no seed is in such a region."""
    support = (explained & (total >= max(min_fraction, 1e-12))).astype(np.uint8)
    region = components_holding(support, seed_mask)
    if not region.any():
        return None
    return (cv2.dilate(region.astype(np.uint8), KERNEL_3X3) > 0) & explained


def touches_border(region: np.ndarray, box: Box, intr: CameraIntrinsics) -> bool:
    """Whether the mask `region` over the patch `box` (r0, r1, c0, c1) of the image reaches the image border."""
    r0, r1, c0, c1 = box
    return bool((r0 == 0 and region[0].any()) or (c0 == 0 and region[:, 0].any())
                or (r1 == intr.height_px and region[-1].any()) or (c1 == intr.width_px and region[:, -1].any()))


@dataclass(frozen=True)
class SeedLabels:
    """The 8-connected components of a set of seed pixels: label image, cv2 stats and centroids over the seeds'
    bounding box, whose top-left pixel is (r_min, c_min) in the image."""

    labels: np.ndarray
    stats: np.ndarray
    centroids: np.ndarray
    r_min: int
    c_min: int


def seed_labels(rows: np.ndarray, cols: np.ndarray) -> SeedLabels:
    """The components of the seed pixels (rows, cols), at least one."""
    r_min, c_min = int(rows.min()), int(cols.min())
    mask = np.zeros((int(rows.max()) - r_min + 1, int(cols.max()) - c_min + 1), dtype=np.uint8)
    mask[rows - r_min, cols - c_min] = 1
    _, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    return SeedLabels(labels, stats, centroids, r_min, c_min)


class SeedFinder:
    """Finds each hull's seeds in an rgb8 frame: pixels within `tolerance` of the segment sea -> body that lie at
    least `min_body_fraction` of the way to the body, in 8-connected components of at least `min_area_px` (a lone
    pixel of another mix, a corner where sea, body and marker meet, is no hull)."""

    def __init__(self, hulls: Sequence[HullAppearance], sea: np.ndarray, tolerance: float, min_body_fraction: float,
                 min_area_px: float) -> None:
        self._hulls = tuple(hulls)
        self._sea = sea
        self._tolerance = tolerance
        self._min_body_fraction = min_body_fraction
        self._min_area_px = min_area_px
        body_dir = [np.subtract(hull.body_rgb, sea) for hull in self._hulls]  # d_i = b_i - s
        # Seeds are at least min_body_fraction |b - s| - tol from the sea in RGB, so at least that / sqrt(3) in
        # the largest channel: a cheap box test around the sea colour discards the water before per-USV tests.
        reach = min(min_body_fraction * float(np.linalg.norm(d)) for d in body_dir) - tolerance
        box = math.ceil(reach / math.sqrt(3.0)) - 1  # inRange is inclusive: keep box strictly below the bound
        self._sea_box: tuple[np.ndarray, np.ndarray] | None = None
        if box >= 0:
            self._sea_box = (np.clip(sea - box, 0, 255), np.clip(sea + box, 0, 255))
        # t = (c - s) . d / |d|^2 of a pixel colour c as one affine row for cv2.transform.
        self._projection = [np.append(d / float(d @ d), -float(sea @ d) / float(d @ d)).astype(np.float32)[None, :]
                            for d in body_dir]

    def find(self, image: np.ndarray) -> list[Seeds]:
        """Rows and columns of every hull's seed pixels in the (balanced, C-contiguous) image, in hull order."""
        if self._sea_box is None:
            not_sea = np.full(image.shape[:2], 255, dtype=np.uint8)
        else:
            not_sea = cv2.bitwise_not(cv2.inRange(image, *self._sea_box))
            points = cv2.findNonZero(not_sea)
            if points is None or len(points) <= _SPARSE_SHARE * not_sea.size:
                return self._sparse(image, points)
        image_f = image.astype(np.float32)
        return [self._dense(i, image, image_f, not_sea) for i in range(len(self._hulls))]

    def _is_seed(self, i: int, colours: np.ndarray) -> np.ndarray:
        """Mask of colours (K, 3) that are sea/body mixes of hull i with at least min_body_fraction body."""
        return is_seed(colours, self._hulls[i].body_rgb, self._sea, self._tolerance, self._min_body_fraction)

    def _dense(self, i: int, image: np.ndarray, image_f: np.ndarray, not_sea: np.ndarray) -> Seeds:
        """Hull i's seeds among the pixels off the sea box (`not_sea`, 255 there)."""
        # Seeds are at least min_body_fraction of the way to the body along b - s: a cheap float32 projection
        # (with a margin below that bound) leaves few pixels for the exact test.
        t = cv2.transform(image_f, self._projection[i])
        near = cv2.bitwise_and(not_sea, cv2.compare(t, self._min_body_fraction - 1e-3, cv2.CMP_GE))
        points = cv2.findNonZero(near)
        if points is None:
            empty = np.zeros(0, dtype=np.intp)
            return empty, empty
        points = points.reshape(-1, 2)  # (x, y) = (column, row); OpenCV 4 adds a middle axis, 5 does not
        cols, rows = points[:, 0].astype(np.intp), points[:, 1].astype(np.intp)
        keep = self._is_seed(i, image[rows, cols].astype(np.float64))
        return self._components(rows[keep], cols[keep])

    def _sparse(self, image: np.ndarray, points: np.ndarray | None) -> list[Seeds]:
        """Every hull's seeds when few pixels lie off the sea box (`points`, cv2.findNonZero of them): the exact test
        on those pixels alone gives the same seeds as _dense, whose projection test only passes pixels on to it and
        lets through every pixel it accepts."""
        if points is None:
            empty = np.zeros(0, dtype=np.intp)
            return [(empty, empty)] * len(self._hulls)
        points = points.reshape(-1, 2)
        cols, rows = points[:, 0].astype(np.intp), points[:, 1].astype(np.intp)
        colours = image[rows, cols].astype(np.float64)
        return [self._components(rows[keep], cols[keep])
                for keep in (self._is_seed(i, colours) for i in range(len(self._hulls)))]

    def _components(self, rows: np.ndarray, cols: np.ndarray) -> Seeds:
        """The seed pixels (rows, cols) that lie in 8-connected components of at least min_area_px."""
        if rows.size == 0:
            return rows, cols
        components = seed_labels(rows, cols)
        at = components.labels[rows - components.r_min, cols - components.c_min]
        large = components.stats[at, cv2.CC_STAT_AREA] >= self._min_area_px
        return rows[large], cols[large]
