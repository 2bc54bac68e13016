"""Colour detector: finds each USV hull in a hawk-eye image and measures its world position and heading.

Per USV i, with sea colour s, body colour b_i and bow-marker colour m_i (all rgb8):

1. Seeds: pixels whose colour lies within ``colour_tolerance`` of the segment s -> b_i and at least
   ``min_body_fraction`` of the way to b_i (a mix of sea and body, not sea itself).
2. Connected components (8-connected) of the seeds with at least ``min_area_px`` pixels are candidates. With a
   live track the candidate nearest to the last position within ``max_jump_m`` is taken, otherwise none; without a
   track the largest one is.
3. In the candidate's box, grown by the marker length and ``roi_margin_px``, every pixel is unmixed by least
   squares into fractions of {s, b_i, m_i} summing to one, clipped to [0, 1]. The hull's support is the
   8-connected region of explained pixels (residual <= ``colour_tolerance``) with a hull fraction of at least
   ``min_fraction`` that contains the seeds, grown by one pixel so faint anti-aliased edges count too.
4. Touching hulls usually share the marker colour, so a neighbour's marker can join the support. The body colour
   is unique: pixels farther than a pixel's size outside the hull rectangle placed on the body's centroid and
   principal axis (bow towards the marker) are dropped.
5. Image centroid (u, v) = centroid of f_body + f_marker at pixel centres (i + 0.5, j + 0.5). The world position
   is the same centroid taken on the water plane, each pixel's ground centre (via the pixel rays) weighted by
   its ground area, which is exact for any camera rotation (back-projecting the image centroid is biased by
   perspective when the camera is tilted). The heading points from it to the marker's world centroid.

Pixel conventions are those of :mod:`hawkeye_common.camera_model`. A USV that is not seen, is only seen
beyond the gate, is cut by the image border (``reject_truncated``), shows less than ``min_area_ratio`` of its area
(partly hidden) or shows no marker is reported as None.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hawkeye_common.config import param, require, require_positive
from hawkeye_common.camera_model import CameraIntrinsics, corner_grid_on_plane, project, ray_plane_intersection
from hawkeye_common.appearance import HullAppearance

_KERNEL_3X3 = np.ones((3, 3), dtype=np.uint8)
# Smallest ratio of the body's principal second moments for its long axis to be trusted; a 0.7 L x B body
# with the default 2 m x 1 m hull has (1.4 / 1.0)^2 = 1.96.
_MIN_AXIS_RATIO = 1.3
# Marker fraction from which a pixel counts as white for glint rejection: a glint of 30 rgb8 units over the sea
# unmixes to about 0.17 marker, the marker's own anti-aliased edge to anything in (0, 1].
_WHITE_FRACTION = 0.3
# Hull fraction from which a pixel joins another hull's region when this hull's support leaves it out: sea pixels
# with sensor noise unmix to a few hundredths, a hull's faint edge (which one pixel's growth takes) to anything.
_CLAIM_FRACTION = 0.3


# Largest share of the image outside the sea box for which seeds are found by the exact test on those pixels alone
# (ColourDetector._sparse_seeds); above it a float32 projection of the whole image thins them out first.
_SPARSE_SHARE = 0.05


def channel_medians(pixels: np.ndarray) -> np.ndarray:
    """np.median(pixels, axis=0) of uint8 pixels (K, 3), K >= 1, from each channel's histogram."""
    n = len(pixels)
    ranks = [n // 2] if n % 2 else [n // 2 - 1, n // 2]  # the middle order statistics np.median averages
    out = np.empty(3)
    for c in range(3):
        cum = np.cumsum(np.bincount(pixels[:, c], minlength=256))
        out[c] = np.mean(np.searchsorted(cum, ranks, side="right"))
    return out


def _has_label(labels: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """np.isin(labels, keep) for a label image: one comparison for the usual single label."""
    if keep.size == 1:
        return labels == keep[0]
    return np.isin(labels, keep)


def _median(values: np.ndarray) -> float:
    """float(np.median(values)) of a non-empty 1-D float array, without np.median's overhead on small arrays."""
    n = values.size
    k = n // 2
    if n % 2:
        return float(np.partition(values, k)[k])
    part = np.partition(values, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2.0)


def _centroid(weights: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    total = float(weights.sum())
    return float((weights * x).sum()) / total, float((weights * y).sum()) / total


@dataclass(frozen=True)
class DetectorConfig:
    """Thresholds of the colour detector."""

    min_area_px: float = param(4.0, "smallest seed component, and smallest hull area, taken as a USV", "px")
    colour_tolerance: float = param(
        40.0, "largest RGB distance of a pixel from the sea/body/marker mixtures of a USV (at 40, the eight default "
        "hull colours are told apart)", "rgb8 units"
    )
    min_body_fraction: float = param(0.5, "smallest body fraction of a seed pixel (separates hulls from sea)")
    min_fraction: float = param(
        0.02, "hull fraction below which a pixel does not connect the support region (rejects sensor noise)"
    )
    min_marker_area_px: float = param(1.0, "smallest bow-marker area that defines a heading", "px")
    max_jump_m: float = param(3.0, "gate: largest distance from the track's last position to a candidate", "m")
    max_missed_frames: int = param(
        10, "consecutive frames without a detection after which a track is dropped and re-acquired afresh"
    )
    roi_margin_px: int = param(3, "margin around a candidate's box, beyond the marker length, for unmixing", "px")
    reject_truncated: bool = param(True, "report a hull touching the image border as not seen (biased centroid)")
    white_balance: bool = param(True, "rescale each channel so that the frame's median is the configured sea "
                                "colour: calibrates out the light's level and colour temperature, frame by frame "
                                "(the sea fills most of the view)")
    local_sea: bool = param(False, "for a sea textured by waves: unmix each candidate against the local sea colour "
                            "(median of the sea-like pixels of its region's outer ring) instead of the configured "
                            "one")
    reject_glint: bool = param(False, "drop marker-coloured (white) patches that reach beyond the hull's rectangle: "
                               "sun glints on the water; a hull such a patch reaches into is measured by its body "
                               "alone (bow from the track's heading) or reported missing (a neighbour's marker "
                               "touching it counts as a glint too)")
    min_area_ratio: float = param(0.9, "smallest hull area seen, on the water, as a fraction of length x beam: a "
                                  "hull partly hidden (by an occluder or another hull) gives a biased centroid, so "
                                  "below this it is reported missing (0 = off)")

    def __post_init__(self) -> None:
        require_positive(self, "min_area_px", "colour_tolerance", "max_jump_m", "min_marker_area_px")
        require(
            0.0 < self.min_body_fraction <= 1.0,
            "min_body_fraction",
            f"must be in (0, 1], got {self.min_body_fraction!r}",
        )
        require(0.0 <= self.min_fraction < 1.0, "min_fraction", f"must be in [0, 1), got {self.min_fraction!r}")
        require(0.0 <= self.min_area_ratio < 1.0, "min_area_ratio", f"must be in [0, 1), got {self.min_area_ratio!r}")
        require(
            isinstance(self.max_missed_frames, int) and self.max_missed_frames >= 0,
            "max_missed_frames",
            f"must be an integer >= 0, got {self.max_missed_frames!r}",
        )
        require(
            isinstance(self.roi_margin_px, int) and self.roi_margin_px >= 0,
            "roi_margin_px",
            f"must be an integer >= 0, got {self.roi_margin_px!r}",
        )


def is_seed(colours: np.ndarray, body_rgb: Sequence[float], sea_rgb: Sequence[float], tolerance: float,
            min_body_fraction: float) -> np.ndarray:
    """Mask of colours (K, 3) the detector seeds a hull of body colour `body_rgb` on sea `sea_rgb` with: within
    `tolerance` of the segment sea -> body, at least `min_body_fraction` of the way to the body."""
    d = np.subtract(body_rgb, sea_rgb, dtype=np.float64)
    colours, sea = np.asarray(colours, dtype=np.float64), np.asarray(sea_rgb, dtype=np.float64)
    q = np.empty(colours.shape)
    for c in range(3):  # by channel: broadcast over 3 channels, numpy loops once per colour
        np.subtract(colours[:, c], sea[c], out=q[:, c])
    t = (q @ d) / float(d @ d)
    along = np.clip(t, 0.0, 1.0)
    off = np.empty(q.shape)  # q - along d
    for c in range(3):
        np.multiply(along, d[c], out=off[:, c])
        np.subtract(q[:, c], off[:, c], out=off[:, c])
    return (t >= min_body_fraction) & (np.einsum("ij,ij->i", off, off) <= tolerance**2)


def seed_distance(colours: np.ndarray, body_rgb: Sequence[float], sea_rgb: Sequence[float], tolerance: float,
                  min_body_fraction: float) -> np.ndarray:
    """RGB distance of each colour (K, 3) from the set is_seed accepts (0 inside it): how far from a seed."""
    d = np.subtract(body_rgb, sea_rgb, dtype=np.float64)
    length = float(np.linalg.norm(d))
    q = np.asarray(colours, dtype=np.float64) - np.asarray(sea_rgb, dtype=np.float64)
    t = (q @ d) / (length * length)
    radial = np.linalg.norm(q - t[:, None] * d, axis=1)  # from the sea -> body line
    beyond = np.maximum(np.linalg.norm(q - d, axis=1) - tolerance, 0.0)  # past the body: a ball around it
    along = np.maximum(radial - tolerance, 0.0)  # the cylinder around the segment's seed part
    short = np.hypot((min_body_fraction - t) * length, along)  # before it: to the disc at min_body_fraction
    return np.where(t >= 1.0, beyond, np.where(t >= min_body_fraction, along, short))


# Mixing fractions sampled along each edge a hull shows: 1/256 steps, the resolution of rgb8 coverage.
_EDGE_FRACTIONS = np.linspace(0.0, 1.0, 257)[:, None]


def hull_colours(hull: HullAppearance, sea_rgb: Sequence[int], own: bool = False
                 ) -> list[tuple[bool, str, np.ndarray]]:
    """The colours (K, 3) of a hull's pixels, as (marker?, what, colours): its bow marker and the marker's edge on
    the sea (a glint shows those too), and unless `own`, its body, the body's edge on the sea and the boundary
    between body and marker. A hull's own seeds must take none of the marker's, another hull's none of these; a
    corner, where sea, body and marker meet in one pixel, is too small for a seed component."""
    sea = np.asarray(tuple(sea_rgb), dtype=np.float64)
    body, marker = np.asarray(hull.body_rgb, float), np.asarray(hull.marker_rgb, float)
    f = _EDGE_FRACTIONS
    out = [(True, "the bow marker or its edge on the sea", sea + f * (marker - sea))]
    if not own:
        out += [(False, "the body", body[None, :]), (False, "the body's edge on the sea", sea + f * (body - sea)),
                (False, "the boundary of body and bow marker", body + f * (marker - body))]
    return out


def check_colours(hulls: Sequence[HullAppearance], sea_rgb: Sequence[int], tolerance: float,
                  min_body_fraction: float) -> None:
    """ValueError naming the first hull whose body, marker and the sea are too close to collinear to unmix, or the
    first two the detector cannot tell apart: a colour one shows (hull_colours) seeds the other. Hulls are named
    usv_1.. in order."""
    sea = np.asarray(tuple(sea_rgb), dtype=np.float64)
    for i, hull in enumerate(hulls):
        a = np.column_stack((np.subtract(hull.body_rgb, sea), np.subtract(hull.marker_rgb, sea)))
        sigma_min = float(np.linalg.svd(a, compute_uv=False)[-1])
        if sigma_min < 0.5 * tolerance:
            raise ValueError(f"usv_{i + 1}: sea {tuple(sea_rgb)}, body {hull.body_rgb} and marker {hull.marker_rgb} "
                             f"are too close to collinear to unmix (smallest singular value {sigma_min:.1f} < "
                             f"colour_tolerance / 2)")
    for i, hull in enumerate(hulls):
        for j, other in enumerate(hulls):
            for marker, what, colours in hull_colours(other, sea_rgb, own=i == j):
                if not is_seed(colours, hull.body_rgb, sea, tolerance, min_body_fraction).any():
                    continue
                pair = f"the bow marker {other.marker_rgb}" if marker else f"usv_{j + 1} {other.body_rgb}"
                owner = "" if marker else f"usv_{j + 1}: "
                raise ValueError(f"usv_{i + 1} {hull.body_rgb} and {pair} cannot be told apart at detector "
                                 f"colour_tolerance {tolerance:g} and min_body_fraction {min_body_fraction:g} "
                                 f"({owner}{what} would be taken for usv_{i + 1}'s body); choose colours farther "
                                 f"apart (the defaults are told apart) or a smaller colour_tolerance")


def colour_margins(hulls: Sequence[HullAppearance], sea_rgb: Sequence[int], tolerance: float,
                   min_body_fraction: float) -> np.ndarray:
    """(N, N) RGB distance by which the colours hull j shows (hull_colours; its marker's only, on the diagonal) stay
    out of hull i's seeds, row i, column j: 0 where check_colours refuses them."""
    n = len(hulls)
    out = np.zeros((n, n))
    for i, hull in enumerate(hulls):
        for j, other in enumerate(hulls):
            colours = np.concatenate([c for _, _, c in hull_colours(other, sea_rgb, own=i == j)])
            out[i, j] = float(seed_distance(colours, hull.body_rgb, sea_rgb, tolerance, min_body_fraction).min())
    return out


@dataclass(frozen=True)
class Detection:
    """One USV seen in one image: hull centroid (u, v) in px, world position (x, y) in m, yaw in rad, area in px."""

    index: int
    u: float
    v: float
    x: float
    y: float
    yaw: float
    area_px: float


@dataclass
class _Track:
    x: float
    y: float
    yaw: float = math.nan
    missed: int = 0


@dataclass(frozen=True)
class _BodyAxis:
    """The body's core centroid (x, y) in m, its long axis (unit, either sign), ground area in m^2, and the marker
    area in m^2 (glints left out) in the bow-patch windows at the axis' + and - ends."""

    x: float
    y: float
    axis: np.ndarray
    area_m2: float
    marker_ahead_m2: float
    marker_behind_m2: float


@dataclass(frozen=True)
class _Candidate:
    label: int
    area: int
    box: tuple[int, int, int, int]  # r0, r1, c0, c1 in image pixels, end-exclusive
    x: float
    y: float
    depth_m: float


class ColourDetector:
    """Finds the configured USVs by colour in rgb8 images of the given camera; keeps one track per USV."""

    def __init__(
        self,
        intrinsics: CameraIntrinsics,
        hulls: Sequence[HullAppearance],
        sea_rgb: Sequence[int],
        config: DetectorConfig | None = None,
    ) -> None:
        if len(hulls) == 0:
            raise ValueError("ColourDetector needs at least one hull")
        self.intrinsics = intrinsics
        self.hulls = tuple(hulls)
        self.config = config if config is not None else DetectorConfig()
        self._sea = np.asarray(tuple(sea_rgb), dtype=np.float64)
        if self._sea.shape != (3,) or np.any(self._sea < 0) or np.any(self._sea > 255):
            raise ValueError(f"sea_rgb must be 3 values in [0, 255], got {sea_rgb!r}")
        tol = self.config.colour_tolerance
        check_colours(self.hulls, tuple(sea_rgb), tol, self.config.min_body_fraction)
        self._body_dir: list[np.ndarray] = []  # b_i - s
        self._unmix: list[np.ndarray] = []  # pseudo-inverse of [b_i - s, m_i - s], (2, 3)
        self._mix: list[np.ndarray] = []  # [b_i - s, m_i - s], (3, 2)
        for hull in self.hulls:
            a = np.column_stack((np.subtract(hull.body_rgb, self._sea), np.subtract(hull.marker_rgb, self._sea)))
            self._mix.append(a)
            self._unmix.append(np.linalg.pinv(a))
            self._body_dir.append(a[:, 0].copy())
        # Seeds are at least min_body_fraction |b - s| - tol from the sea in RGB, so at least that / sqrt(3) in
        # the largest channel: a cheap box test around the sea colour discards the water before per-USV tests.
        reach = min(self.config.min_body_fraction * float(np.linalg.norm(d)) for d in self._body_dir) - tol
        box = math.ceil(reach / math.sqrt(3.0)) - 1  # inRange is inclusive: keep box strictly below the bound
        self._sea_box: tuple[np.ndarray, np.ndarray] | None = None
        if box >= 0:
            self._sea_box = (np.clip(self._sea - box, 0, 255), np.clip(self._sea + box, 0, 255))
        self._tracks: list[_Track | None] = [None] * len(self.hulls)
        # t = (c - s) . d / |d|^2 of a pixel colour c as one affine row for cv2.transform, d = b_i - s.
        self._seed_projection = [
            np.append(d / float(d @ d), -float(self._sea @ d) / float(d @ d)).astype(np.float32)[None, :]
            for d in self._body_dir
        ]

    def reset(self) -> None:
        """Forget all tracks: the next detection of each USV is a first detection."""
        self._tracks = [None] * len(self.hulls)

    def _is_seed(self, i: int, colours: np.ndarray) -> np.ndarray:
        """Mask of colours (K, 3) that are sea/body mixes of hull i with at least min_body_fraction body."""
        return is_seed(colours, self.hulls[i].body_rgb, self._sea, self.config.colour_tolerance,
                       self.config.min_body_fraction)

    def _balance(self, image: np.ndarray) -> np.ndarray:
        """The image with each channel scaled so that its median (of every 4th pixel each way) is the sea colour;
        unchanged when it already is, as under the light the appearance was configured for."""
        median = channel_medians(image[::4, ::4].reshape(-1, 3))
        if np.all(median == self._sea):
            return image
        gain = np.where(median > 0.0, self._sea / np.maximum(median, 1.0), 1.0)
        # A per-channel look-up table: the same numbers as rint(image * gain), clipped, at a tenth of the cost.
        lut = np.clip(np.rint(np.arange(256, dtype=np.float64)[:, None] * gain), 0, 255).astype(np.uint8)
        return cv2.LUT(image, lut.reshape(256, 1, 3))

    def detect(self, image: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray) -> list[Detection | None]:
        """Detections in index order (None = not seen) in an rgb8 image (H, W, 3) taken from cam_pos (m), R_wc."""
        intr = self.intrinsics
        if image.shape != (intr.height_px, intr.width_px, 3) or image.dtype != np.uint8:
            raise ValueError(
                f"image must be uint8 of shape ({intr.height_px}, {intr.width_px}, 3), got {image.dtype} {image.shape}"
            )
        cam_pos = np.asarray(cam_pos, dtype=float)
        R_wc = np.asarray(R_wc, dtype=float)
        if cam_pos.shape != (3,) or R_wc.shape != (3, 3):
            raise ValueError(f"cam_pos must be (3,) and R_wc (3, 3), got {cam_pos.shape} and {R_wc.shape}")
        image = np.ascontiguousarray(image)
        if self.config.white_balance:
            image = self._balance(image)
        seeds = None
        if self._sea_box is None:
            not_sea = np.full(image.shape[:2], 255, dtype=np.uint8)
        else:
            not_sea = cv2.bitwise_not(cv2.inRange(image, *self._sea_box))
            points = cv2.findNonZero(not_sea)
            if points is None or len(points) <= _SPARSE_SHARE * not_sea.size:
                seeds = self._sparse_seeds(image, points)
        if seeds is None:
            image_f = image.astype(np.float32)
            seeds = [self._seeds(i, image, image_f, not_sea) for i in range(len(self.hulls))]
        results: list[Detection | None] = []
        for i, (rows, cols) in enumerate(seeds):
            detection = None
            if rows.size:
                detection = self._detect_one(i, image, rows, cols, cam_pos, R_wc, seeds)
            self._update_track(i, detection)
            results.append(detection)
        return results

    def _seeds(self, i: int, image: np.ndarray, image_f: np.ndarray, not_sea: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns of the seed pixels of hull i in the (balanced) image, in 8-connected components of at
        least min_area_px (a lone pixel of another mix, a corner where sea, body and marker meet, is no hull)."""
        # Seeds are at least min_body_fraction of the way to the body along b - s: a cheap float32 projection
        # (with a margin below that bound) leaves few pixels for the exact test.
        t = cv2.transform(image_f, self._seed_projection[i])
        near = cv2.bitwise_and(not_sea, cv2.compare(t, self.config.min_body_fraction - 1e-3, cv2.CMP_GE))
        points = cv2.findNonZero(near)
        if points is None:
            empty = np.zeros(0, dtype=np.intp)
            return empty, empty
        points = points.reshape(-1, 2)  # (x, y) = (column, row); OpenCV 4 adds a middle axis, 5 does not
        cols, rows = points[:, 0].astype(np.intp), points[:, 1].astype(np.intp)
        keep = self._is_seed(i, image[rows, cols].astype(np.float64))
        return self._components(rows[keep], cols[keep])

    def _sparse_seeds(self, image: np.ndarray, points: np.ndarray | None) -> list[tuple[np.ndarray, np.ndarray]]:
        """_seeds for every hull when few pixels lie outside the sea box (`points`, cv2.findNonZero of them): the
        exact test on those pixels alone gives the same seeds, since the projection test of _seeds only passes
        pixels on to it and lets through every pixel it accepts."""
        if points is None:
            empty = np.zeros(0, dtype=np.intp)
            return [(empty, empty)] * len(self.hulls)
        points = points.reshape(-1, 2)
        cols, rows = points[:, 0].astype(np.intp), points[:, 1].astype(np.intp)
        colours = image[rows, cols].astype(np.float64)
        return [self._components(rows[keep], cols[keep])
                for keep in (self._is_seed(i, colours) for i in range(len(self.hulls)))]

    def _components(self, rows: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The seed pixels (rows, cols) that lie in 8-connected components of at least min_area_px."""
        if rows.size == 0:
            return rows, cols
        r_min, c_min = int(rows.min()), int(cols.min())
        mask = np.zeros((int(rows.max()) - r_min + 1, int(cols.max()) - c_min + 1), dtype=np.uint8)
        mask[rows - r_min, cols - c_min] = 1
        _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        large = stats[labels[rows - r_min, cols - c_min], cv2.CC_STAT_AREA] >= self.config.min_area_px
        return rows[large], cols[large]

    def _claimed(self, i: int, seeds: Sequence[tuple[np.ndarray, np.ndarray]], image: np.ndarray, sea: np.ndarray,
                 box: tuple[int, int, int, int], reach: int) -> tuple[np.ndarray, np.ndarray]:
        """Masks over the patch `box` (r0, r1, c0, c1) of the pixels that belong to other hulls rather than to hull
        i (each other hull's pixels grown by one pixel, its faint anti-aliased edge, where they are not hull i's),
        and of the white that hull i shares with a touching neighbour.

        A hull's blob is the 8-connected region of pixels its colours explain (against `sea`) with at least
        _CLAIM_FRACTION of hull that holds its seeds: body, bow patch and the boundary between them. Hulls apart
        by a few pixels of sea have disjoint blobs. Touching ones share the pixels both explain: the white of their
        bow patches stays hull i's (its rectangle sorts out a neighbour's), anything hull i takes for more body
        than marker goes to the neighbour (the mixes along its edge, which would tilt hull i's axis). A
        neighbour's seeds up to `reach` px outside the patch count, so that its bow patch in the patch is claimed
        while its body is not in it.
        """
        r0, r1, c0, c1 = box
        claimed = np.zeros((r1 - r0, c1 - c0), dtype=bool)
        shared = np.zeros_like(claimed)
        for j in range(len(self.hulls)):
            if j == i:
                continue
            rows, cols = seeds[j]
            near = (rows >= r0 - reach) & (rows < r1 + reach) & (cols >= c0 - reach) & (cols < c1 + reach)
            if not near.any():
                continue
            rows, cols = rows[near], cols[near]
            # Both blobs are found in the patch and hull j's seeds' box together, then cut back to the patch.
            b0, b1 = min(r0, int(rows.min())), max(r1, int(rows.max()) + 1)
            d0, d1 = min(c0, int(cols.min())), max(c1, int(cols.max()) + 1)
            q = image[b0:b1, d0:d1].astype(np.float64) - sea
            theirs, _ = self._blob(j, (rows, cols), q, sea, b0, d0)
            ours, f = self._blob(i, seeds[i], q, sea, b0, d0)
            white = f[..., 1] >= f[..., 0]
            ours &= ~theirs | white
            grown = (cv2.dilate((theirs & ~ours).astype(np.uint8), _KERNEL_3X3) > 0) & ~ours
            claimed |= grown[r0 - b0:r1 - b0, c0 - d0:c1 - d0]
            shared |= (ours & theirs)[r0 - b0:r1 - b0, c0 - d0:c1 - d0]
        return claimed, shared

    def _blob(self, j: int, seeds: tuple[np.ndarray, np.ndarray], q: np.ndarray, sea: np.ndarray, r0: int, c0: int
              ) -> tuple[np.ndarray, np.ndarray]:
        """Hull j's blob (see _claimed) over a box (q: its colours minus `sea`; rows r0.., columns c0..; empty
        without seeds there), and the box's fractions (H, W, 2) of body and marker in hull j's colours."""
        rows, cols = seeds
        h, w = q.shape[:2]
        hull = self.hulls[j]
        mix = np.column_stack((np.subtract(hull.body_rgb, sea), np.subtract(hull.marker_rgb, sea)))
        f = q @ np.linalg.pinv(mix).T
        inside = (rows >= r0) & (rows < r0 + h) & (cols >= c0) & (cols < c0 + w)
        if not inside.any():
            return np.zeros((h, w), dtype=bool), f
        rows, cols = rows[inside] - r0, cols[inside] - c0
        resid = q - f @ mix.T
        blob = (np.einsum("ijk,ijk->ij", resid, resid) <= self.config.colour_tolerance**2) & (
            np.clip(f, 0.0, 1.0).sum(axis=2) >= _CLAIM_FRACTION)
        blob[rows, cols] = True
        _, labels = cv2.connectedComponents(blob.astype(np.uint8), connectivity=8)
        held = np.unique(labels[rows, cols])
        return _has_label(labels, held[held > 0]), f

    def _update_track(self, i: int, detection: Detection | None) -> None:
        track = self._tracks[i]
        if detection is not None:
            self._tracks[i] = _Track(detection.x, detection.y, detection.yaw)
        elif track is not None:
            track.missed += 1
            if track.missed > self.config.max_missed_frames:
                self._tracks[i] = None

    def _candidates(
        self, rows: np.ndarray, cols: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray
    ) -> tuple[list[_Candidate], np.ndarray, int, int]:
        """Seed components of sufficient area, their label image over the seeds' bounding box and its origin."""
        r_min, c_min = int(rows.min()), int(cols.min())
        mask = np.zeros((int(rows.max()) - r_min + 1, int(cols.max()) - c_min + 1), dtype=np.uint8)
        mask[rows - r_min, cols - c_min] = 1
        count, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
        keep = [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= self.config.min_area_px]
        if not keep:
            return [], labels, r_min, c_min
        # cv2 centroids are in pixel indices; +0.5 converts them to the continuous pixel convention.
        centres = centroids[keep] + np.array([c_min + 0.5, r_min + 0.5])
        ground, valid = ray_plane_intersection(centres, cam_pos, R_wc, self.intrinsics, 0.0)
        out = []
        for n, k in enumerate(keep):
            if not valid[n]:
                continue
            left, top = stats[k, cv2.CC_STAT_LEFT] + c_min, stats[k, cv2.CC_STAT_TOP] + r_min
            box = (top, top + stats[k, cv2.CC_STAT_HEIGHT], left, left + stats[k, cv2.CC_STAT_WIDTH])
            depth = float((ground[n] - cam_pos) @ R_wc[:, 2])
            out.append(_Candidate(k, int(stats[k, cv2.CC_STAT_AREA]), box, ground[n, 0], ground[n, 1], depth))
        return out, labels, r_min, c_min

    def _select(self, i: int, candidates: list[_Candidate]) -> _Candidate | None:
        track = self._tracks[i]
        if track is None:
            return max(candidates, key=lambda c: c.area)
        dist = [math.hypot(c.x - track.x, c.y - track.y) for c in candidates]
        best = int(np.argmin(dist))
        return candidates[best] if dist[best] <= self.config.max_jump_m else None

    def _detect_one(
        self, i: int, image: np.ndarray, rows: np.ndarray, cols: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray,
        seeds: Sequence[tuple[np.ndarray, np.ndarray]],
    ) -> Detection | None:
        candidates, labels, r_min, c_min = self._candidates(rows, cols, cam_pos, R_wc)
        if not candidates:
            return None
        chosen = self._select(i, candidates)
        if chosen is None:
            return None
        cfg, intr, hull = self.config, self.intrinsics, self.hulls[i]
        # The seeds cover at most the body: grow the box by the marker's length in px at the seeds' depth.
        px_per_m = max(intr.fx, intr.fy) / max(chosen.depth_m, 1e-6)
        grow = int(math.ceil(hull.marker_fraction * hull.length_m * px_per_m)) + cfg.roi_margin_px
        r0, r1 = max(chosen.box[0] - grow, 0), min(chosen.box[1] + grow, intr.height_px)
        c0, c1 = max(chosen.box[2] - grow, 0), min(chosen.box[3] + grow, intr.width_px)
        patch = image[r0:r1, c0:c1].astype(np.float64)
        mix, unmix = self._mix[i], self._unmix[i]
        sea = self._sea
        if cfg.local_sea:
            ring = np.concatenate((patch[0], patch[-1], patch[1:-1, 0], patch[1:-1, -1]))
            # Only sea-like pixels of the ring: a glint or another hull in it must not shift the estimate.
            near = ring[np.sum((ring - self._sea) ** 2, axis=1) <= (0.5 * cfg.colour_tolerance) ** 2]
            if len(near) >= max(8, len(ring) // 4):
                sea = np.median(near, axis=0)
                mix = np.column_stack((np.subtract(hull.body_rgb, sea), np.subtract(hull.marker_rgb, sea)))
                unmix = np.linalg.pinv(mix)
        q = patch - sea
        f = q @ unmix.T  # least-squares fractions of body and marker, sea = 1 - sum
        resid = q - f @ mix.T
        explained = np.einsum("ijk,ijk->ij", resid, resid) <= cfg.colour_tolerance**2
        f = np.clip(f, 0.0, 1.0)
        total = f.sum(axis=2)
        over = total > 1.0
        f[over] /= total[over, None]
        total = np.minimum(total, 1.0)
        # A close neighbour's body may unmix as a mix of this hull's colours, and its bow patch usually has this
        # hull's marker colour; sensor noise on the water between them can join either to this hull's support.
        claimed, shared = self._claimed(i, seeds, image, sea, (r0, r1, c0, c1), grow)
        explained &= ~claimed
        support = (explained & (total >= max(cfg.min_fraction, 1e-12))).astype(np.uint8)
        _, regions = cv2.connectedComponents(support, connectivity=8)
        seed_mask = np.zeros(support.shape, dtype=bool)
        br0, br1, bc0, bc1 = chosen.box  # inside the ROI by construction
        seed_mask[br0 - r0 : br1 - r0, bc0 - c0 : bc1 - c0] = (
            labels[br0 - r_min : br1 - r_min, bc0 - c_min : bc1 - c_min] == chosen.label
        )
        keep_labels = np.unique(regions[seed_mask & (regions > 0)])
        if keep_labels.size == 0:
            return None
        region = _has_label(regions, keep_labels).astype(np.uint8)
        region = (cv2.dilate(region, _KERNEL_3X3) > 0) & explained
        if cfg.reject_truncated and (
            (r0 == 0 and region[0].any())
            or (c0 == 0 and region[:, 0].any())
            or (r1 == intr.height_px and region[-1].any())
            or (c1 == intr.width_px and region[:, -1].any())
        ):
            return None
        cells = self._ground_cells(cam_pos, R_wc, r0, r1, c0, c1)
        if cells is None:
            return None
        cell_area, gx, gy = cells
        w_body = np.where(region, f[..., 0], 0.0)
        w_marker = np.where(region, f[..., 1], 0.0)
        strip, touched = self._hull_strip(i, w_body * cell_area, w_marker * cell_area, cell_area, gx, gy, region,
                                          f[..., 1] if cfg.reject_glint else None, shared & region)
        if touched is not None:
            return self._from_body(i, touched, cam_pos, R_wc, _median(cell_area[region]))
        if strip is not None:
            w_body *= strip
            w_marker *= strip
        w_hull = w_body + w_marker
        area, marker_area = float(w_hull.sum()), float(w_marker.sum())
        if area < cfg.min_area_px or marker_area < cfg.min_marker_area_px:
            return None
        if cfg.min_area_ratio > 0.0 and self._seen_area_m2(w_hull, cell_area) < (
                cfg.min_area_ratio * hull.length_m * hull.beam_m):
            return None  # partly hidden: its centroid would be biased towards the part still seen
        # A hull covered by another may still show its full area in white: the other's bow patch lies where its
        # own was. Its body colour is unique, so its body's area tells.
        if cfg.min_area_ratio > 0.0 and self._seen_area_m2(w_body, cell_area) < (
                cfg.min_area_ratio * (1.0 - hull.marker_fraction) * hull.length_m * hull.beam_m):
            return None
        u_grid = np.arange(c0, c1, dtype=np.float64) + 0.5
        v_grid = np.arange(r0, r1, dtype=np.float64) + 0.5
        u = float(u_grid @ w_hull.sum(axis=0)) / area
        v = float(v_grid @ w_hull.sum(axis=1)) / area
        # World centroids weight each pixel by its ground area, which removes the perspective bias of
        # back-projecting an image centroid when the camera is tilted.
        x, y = _centroid(w_hull * cell_area, gx, gy)
        x_m, y_m = _centroid(w_marker * cell_area, gx, gy)
        yaw = math.atan2(y_m - y, x_m - x)
        return Detection(i, u, v, x, y, yaw, area)

    @staticmethod
    def _seen_area_m2(w_hull: np.ndarray, cell_area: np.ndarray) -> float:
        """Ground area of the hull seen: its fractions summed over its core (pixels at least half hull) and the
        core's edge pixels. An occluder's colour may unmix to a fraction of a few tenths of hull; left out this
        way, it does not make a partly hidden hull look whole."""
        core = cv2.dilate((w_hull >= 0.5).astype(np.uint8), _KERNEL_3X3) > 0
        return float((w_hull * cell_area)[core].sum())

    def _from_body(
        self, i: int, body: _BodyAxis, cam_pos: np.ndarray, R_wc: np.ndarray, px_area_m2: float
    ) -> Detection | None:
        """Hull i measured by its body alone, for a frame where a glint touches it: the body's colour is unique and
        a glint only mixes with it as the marker would, so its core centroid and axis hold; the bow is the axis end
        nearer the track's heading, or without one the end whose window holds at least half a bow patch of marker
        when the other holds under a tenth. Otherwise None, and with too little body (min_area_ratio)."""
        track, hull, cfg = self._tracks[i], self.hulls[i], self.config
        body_share = (1.0 - hull.marker_fraction) * hull.length_m * hull.beam_m
        if body.area_m2 < max(cfg.min_area_ratio, 0.5) * body_share:
            return None
        if track is not None and math.isfinite(track.yaw):
            ahead = math.cos(math.atan2(body.axis[1], body.axis[0]) - track.yaw) >= 0.0
        else:
            patch = hull.marker_fraction * hull.length_m * hull.beam_m
            hi, lo = max(body.marker_ahead_m2, body.marker_behind_m2), min(body.marker_ahead_m2, body.marker_behind_m2)
            if not (hi >= 0.5 * patch and lo <= 0.1 * patch):
                return None
            ahead = body.marker_ahead_m2 > body.marker_behind_m2
        axis = body.axis if ahead else -body.axis
        # The body's centroid lies half the marker's length behind the hull's centre.
        x, y = body.x + 0.5 * hull.marker_fraction * hull.length_m * axis[0], body.y + 0.5 * (
            hull.marker_fraction * hull.length_m * axis[1])
        pixels, _ = project(np.array([[x, y, 0.0]]), cam_pos, R_wc, self.intrinsics)
        area_px = body.area_m2 / body_share * hull.length_m * hull.beam_m / px_area_m2  # the whole hull's
        return Detection(i, float(pixels[0, 0]), float(pixels[0, 1]), x, y, math.atan2(axis[1], axis[0]), area_px)

    def _ground_cells(
        self, cam_pos: np.ndarray, R_wc: np.ndarray, r0: int, r1: int, c0: int, c1: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Ground area (m^2) and ground centroid x, y (m) of every pixel in rows r0:r1, columns c0:c1."""
        gx, gy, valid = corner_grid_on_plane((r0, r1, c0, c1), cam_pos, R_wc, self.intrinsics, 0.0)
        if not np.all(valid):
            return None
        # A pixel maps to a ground quadrilateral (a homography keeps lines straight): two triangles give its
        # area and centroid.
        ax, ay = gx[:-1, :-1], gy[:-1, :-1]
        bx, by = gx[:-1, 1:], gy[:-1, 1:]
        cx, cy = gx[1:, 1:], gy[1:, 1:]
        dx, dy = gx[1:, :-1], gy[1:, :-1]
        a1 = 0.5 * np.abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax))
        a2 = 0.5 * np.abs((cx - ax) * (dy - ay) - (cy - ay) * (dx - ax))
        area = a1 + a2
        mx = (a1 * (ax + bx + cx) + a2 * (ax + cx + dx)) / (3.0 * area)
        my = (a1 * (ay + by + cy) + a2 * (ay + cy + dy)) / (3.0 * area)
        return area, mx, my

    def _hull_strip(
        self,
        i: int,
        body: np.ndarray,
        marker: np.ndarray,
        cell_area: np.ndarray,
        gx: np.ndarray,
        gy: np.ndarray,
        region: np.ndarray,
        marker_fraction: np.ndarray | None = None,
        shared: np.ndarray | None = None,
    ) -> tuple[np.ndarray | None, _BodyAxis | None]:
        """Mask of the pixels that can belong to hull i given its body's position and long axis (None when the
        body is too close to isotropic for an axis), and the body's axis if a glint or a neighbour's white touches
        the hull (else None).

        Markers usually share one colour, so a touching neighbour's marker joins the support region; the body
        colour is unique, and the body's principal axis tells where this hull's marker can be. None when the
        body is too close to isotropic for an axis. With marker_fraction (glint rejection), white patches that
        reach beyond the hull's rectangle in either orientation are glints: those in the slack band around it are
        left out; one reaching into it may hide or mimic the bow patch, and the body's axis is returned instead of
        a mask. The bow is the end whose marker window holds more marker. White `shared` with a touching
        neighbour (ColourDetector._claimed) that reaches into the rectangle is taken as such a glint: the bow
        patches of the two may have run together, and which white is whose is unknown.
        """
        hull = self.hulls[i]
        # With any of the options for a harsh scene, moments of the body's core (pixels at least half body) and
        # its edge pixels only: faint fractions elsewhere (waves unmix to a few percent of body, a grey occluder
        # next to the hull to a third) would shift and tilt it, their weight growing with their distance squared.
        cfg = self.config
        if cfg.local_sea or cfg.reject_glint or cfg.min_area_ratio > 0.0:
            core = cv2.dilate((body >= 0.5 * cell_area).astype(np.uint8), _KERNEL_3X3) > 0
            body = np.where(core, body, 0.0)
        total = float(body.sum())
        if total <= 0.0:
            return None, None
        bx, by = _centroid(body, gx, gy)
        ex, ey = gx - bx, gy - by
        cov = np.array([[(body * ex * ex).sum(), (body * ex * ey).sum()], [0.0, (body * ey * ey).sum()]]) / total
        cov[1, 0] = cov[0, 1]
        evals, evecs = np.linalg.eigh(cov)
        if evals[1] < _MIN_AXIS_RATIO * evals[0]:
            return None, None
        axis = evecs[:, 1]
        along = ex * axis[0] + ey * axis[1]
        across = -ex * axis[1] + ey * axis[0]
        # One pixel's ground size of slack keeps the anti-aliased edge pixels, whose centres lie up to
        # sqrt(2)/2 px beyond the edge.
        slack = math.sqrt(_median(cell_area[region]))
        in_beam = np.abs(across) <= 0.5 * hull.beam_m + slack
        # Relative to the body centroid the hull spans [-(1 - mf) L / 2, (1 + mf) L / 2] along the axis.
        half_l, shift = 0.5 * hull.length_m, 0.5 * hull.marker_fraction * hull.length_m
        keep = in_beam
        # Only marker within the hull's reach from its body, either way round, votes for the bow: a close
        # neighbour's bow patch just beyond this hull's stern would outweigh its own with its longer lever.
        reach = np.abs(along) <= half_l + shift + slack
        if shared is not None and np.any(shared & (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= half_l
                                                                                            + shift)):
            clean = np.where(shared | ~in_beam, 0.0, marker)
            ends = np.abs(along) >= half_l - shift - slack
            return None, _BodyAxis(bx, by, axis.copy(), total, float(clean[ends & (along > 0.0)].sum()),
                                   float(clean[ends & (along < 0.0)].sum()))
        if marker_fraction is None:
            if (marker * along * (in_beam & reach)).sum() < 0.0:
                along = -along  # the marker is at the bow: point the axis at it
        else:
            # A bow patch lies inside the hull's rectangle; a white patch reaching out of it (either orientation)
            # is a glint on the water, or one touching the hull, and is dropped whole.
            white = (region & (marker_fraction >= _WHITE_FRACTION)).astype(np.uint8)
            _, labels = cv2.connectedComponents(white, connectivity=8)
            inside = in_beam & (np.abs(along) <= half_l + shift + slack)
            outside = np.unique(labels[(white > 0) & ~inside])
            glint = _has_label(labels, outside[outside > 0])
            if np.any(glint & (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= half_l + shift)):
                # It reaches into the rectangle either orientation gives the hull: it may hide or mimic the bow
                # patch, so only the body is to be trusted.
                clean = np.where(glint | ~in_beam, 0.0, marker)
                ends = np.abs(along) >= half_l - shift - slack
                return None, _BodyAxis(bx, by, axis.copy(), total, float(clean[ends & (along > 0.0)].sum()),
                                       float(clean[ends & (along < 0.0)].sum()))
            keep = in_beam & ~glint
            window = (np.abs(along) >= half_l - shift - slack) & reach  # where either end's bow patch would be
            if (marker * keep * window * along).sum() < 0.0:
                along = -along
        return keep & (along >= -half_l + shift - slack) & (along <= half_l + shift + slack), None
