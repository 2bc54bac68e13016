"""Hull geometry on the water plane: each pixel's ground cell, the body's long axis, the strip of a patch the hull
can cover (glints left out), the area it shows, and its pose from the body alone."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_common.camera_model import CameraIntrinsics, corner_grid_on_plane
from hawkeye_perception.segmentation import KERNEL_3X3, Box, has_label

# Smallest ratio of the body's principal second moments for its long axis to be trusted; a 0.7 L x B body
# with the default 2 m x 1 m hull has (1.4 / 1.0)^2 = 1.96.
_MIN_AXIS_RATIO = 1.3
# Marker fraction from which a pixel counts as white for glint rejection: a glint of 30 rgb8 units over the sea
# unmixes to about 0.17 marker, the marker's own anti-aliased edge to anything in (0, 1].
_WHITE_FRACTION = 0.3


class GroundCells(NamedTuple):
    """Ground area (m^2) and ground centroid x, y (m) of every pixel of a patch, each (H, W)."""

    area_m2: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray


@dataclass(frozen=True)
class BodyAxis:
    """The body's core centroid (x, y) in m, its long axis (unit, either sign), ground area in m^2, and the marker
    area in m^2 (glints left out) in the bow-patch windows at the axis' + and - ends."""

    x: float
    y: float
    axis: np.ndarray
    area_m2: float
    marker_ahead_m2: float
    marker_behind_m2: float


def median(values: np.ndarray) -> float:
    """float(np.median(values)) of a non-empty 1-D float array, without np.median's overhead on small arrays."""
    n = values.size
    k = n // 2
    if n % 2:
        return float(np.partition(values, k)[k])
    part = np.partition(values, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2.0)


def centroid(weights: np.ndarray, x: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Centroid of the points (x, y) under `weights`, all of one shape."""
    total = float(weights.sum())
    return float((weights * x).sum()) / total, float((weights * y).sum()) / total


def ground_cells(box: Box, cam_pos: np.ndarray, R_wc: np.ndarray, intr: CameraIntrinsics) -> GroundCells | None:
    """The ground cells of the pixels in rows r0:r1, columns c0:c1 of `box`; None if a pixel corner's ray misses the
    water plane."""
    gx, gy, valid = corner_grid_on_plane(box, cam_pos, R_wc, intr, 0.0)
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
    return GroundCells(area, mx, my)


def _body_axis(body: np.ndarray, cells: GroundCells, core_only: bool
               ) -> tuple[float, float, np.ndarray, float] | None:
    """Centroid x, y (m), long axis (unit, either sign) and ground area (m^2) of a body's ground area per pixel
    `body` (m^2); None without body or when it is too close to isotropic for an axis."""
    # With any of the options for a harsh scene, moments of the body's core (pixels at least half body) and
    # its edge pixels only: faint fractions elsewhere (waves unmix to a few percent of body, a grey occluder
    # next to the hull to a third) would shift and tilt it, their weight growing with their distance squared.
    if core_only:
        core = cv2.dilate((body >= 0.5 * cells.area_m2).astype(np.uint8), KERNEL_3X3) > 0
        body = np.where(core, body, 0.0)
    total = float(body.sum())
    if total <= 0.0:
        return None
    bx, by = centroid(body, cells.x_m, cells.y_m)
    ex, ey = cells.x_m - bx, cells.y_m - by
    cov = np.array([[(body * ex * ex).sum(), (body * ex * ey).sum()], [0.0, (body * ey * ey).sum()]]) / total
    cov[1, 0] = cov[0, 1]
    evals, evecs = np.linalg.eigh(cov)
    if evals[1] < _MIN_AXIS_RATIO * evals[0]:
        return None
    return bx, by, evecs[:, 1], total


def _glints(region: np.ndarray, marker_fraction: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Mask of the white patches (8-connected, marker fraction at least _WHITE_FRACTION) of `region` that reach
    outside `inside`, the hull's rectangle in either orientation with its slack."""
    # A bow patch lies inside the hull's rectangle; a white patch reaching out of it (either orientation) is a
    # glint on the water, or one touching the hull, and is dropped whole.
    white = (region & (marker_fraction >= _WHITE_FRACTION)).astype(np.uint8)
    _, labels = cv2.connectedComponents(white, connectivity=8)
    outside = np.unique(labels[(white > 0) & ~inside])
    return has_label(labels, outside[outside > 0])


def hull_strip(hull: HullAppearance, body: np.ndarray, marker: np.ndarray, cells: GroundCells, region: np.ndarray,
               core_only: bool, marker_fraction: np.ndarray | None, shared: np.ndarray
               ) -> tuple[np.ndarray | None, BodyAxis | None]:
    """Mask of the pixels that can belong to the hull given its body's position and long axis (None when the body
    is too close to isotropic for an axis), and the body's axis if a glint or a neighbour's white touches the hull
    (else None). `body` and `marker` are the ground areas (m^2) per pixel of its support `region`; `core_only`
    takes the body's axis from its core.

    Markers usually share one colour, so a touching neighbour's marker joins the support region; the body
    colour is unique, and the body's principal axis tells where this hull's marker can be. With marker_fraction
    (glint rejection), white patches that reach beyond the hull's rectangle in either orientation are glints: those
    in the slack band around it are left out; one reaching into it may hide or mimic the bow patch, and the body's
    axis is returned instead of a mask. The bow is the end whose marker window holds more marker. White `shared`
    with a touching neighbour (neighbours.claims) that reaches into the rectangle is taken as such a glint: the bow
    patches of the two may have run together, and which white is whose is unknown.
    """
    found = _body_axis(body, cells, core_only)
    if found is None:
        return None, None
    bx, by, axis, total = found
    ex, ey = cells.x_m - bx, cells.y_m - by
    along = ex * axis[0] + ey * axis[1]
    across = -ex * axis[1] + ey * axis[0]
    # One pixel's ground size of slack keeps the anti-aliased edge pixels, whose centres lie up to
    # sqrt(2)/2 px beyond the edge.
    slack = math.sqrt(median(cells.area_m2[region]))
    in_beam = np.abs(across) <= 0.5 * hull.beam_m + slack
    # Relative to the body centroid the hull spans [-(1 - mf) L / 2, (1 + mf) L / 2] along the axis.
    half_l, shift = 0.5 * hull.length_m, 0.5 * hull.marker_fraction * hull.length_m
    # Only marker within the hull's reach from its body, either way round, votes for the bow: a close
    # neighbour's bow patch just beyond this hull's stern would outweigh its own with its longer lever.
    reach = np.abs(along) <= half_l + shift + slack
    ends = np.abs(along) >= half_l - shift - slack  # where either end's bow patch would be
    rectangle = (np.abs(across) <= 0.5 * hull.beam_m) & (np.abs(along) <= half_l + shift)  # either orientation's

    def body_alone(dropped: np.ndarray) -> BodyAxis:
        """The body's axis, with the marker at either end outside `dropped` and within the beam."""
        clean = np.where(dropped | ~in_beam, 0.0, marker)
        return BodyAxis(bx, by, axis.copy(), total, float(clean[ends & (along > 0.0)].sum()),
                        float(clean[ends & (along < 0.0)].sum()))

    if np.any(shared & rectangle):
        return None, body_alone(shared)
    keep = in_beam
    if marker_fraction is None:
        if (marker * along * (in_beam & reach)).sum() < 0.0:
            along = -along  # the marker is at the bow: point the axis at it
    else:
        glint = _glints(region, marker_fraction, in_beam & reach)
        if np.any(glint & rectangle):
            # It reaches into the rectangle either orientation gives the hull: it may hide or mimic the bow
            # patch, so only the body is to be trusted.
            return None, body_alone(glint)
        keep = in_beam & ~glint
        if (marker * keep * (ends & reach) * along).sum() < 0.0:
            along = -along
    return keep & (along >= -half_l + shift - slack) & (along <= half_l + shift + slack), None


def seen_area_m2(w_hull: np.ndarray, cell_area: np.ndarray) -> float:
    """Ground area of the hull seen: its fractions summed over its core (pixels at least half hull) and the
    core's edge pixels. An occluder's colour may unmix to a fraction of a few tenths of hull; left out this
    way, it does not make a partly hidden hull look whole."""
    core = cv2.dilate((w_hull >= 0.5).astype(np.uint8), KERNEL_3X3) > 0
    return float((w_hull * cell_area)[core].sum())


def partly_hidden(hull: HullAppearance, w_hull: np.ndarray, w_body: np.ndarray, cell_area: np.ndarray,
                  min_area_ratio: float) -> bool:
    """Whether the hull, with fractions w_hull of hull and w_body of body per pixel, shows less than min_area_ratio
    of its area or of its body's on the water: its centroid would be biased towards the part still seen."""
    if seen_area_m2(w_hull, cell_area) < min_area_ratio * hull.length_m * hull.beam_m:
        return True
    # A hull covered by another may still show its full area in white: the other's bow patch lies where its
    # own was. Its body colour is unique, so its body's area tells.
    body_m2 = min_area_ratio * (1.0 - hull.marker_fraction) * hull.length_m * hull.beam_m
    return seen_area_m2(w_body, cell_area) < body_m2


def pose_from_body(hull: HullAppearance, body: BodyAxis, heading: float | None, min_area_ratio: float
                   ) -> tuple[float, float, float, float] | None:
    """World position x, y (m), heading (rad) and ground area (m^2, the whole hull's, scaled from its body's) of
    the hull measured by its body alone, for a frame where a glint touches it: the body's colour is unique and a
    glint only mixes with it as the marker would, so its core centroid and axis hold; the bow is the axis end nearer
    the track's `heading`, or without one the end whose window holds at least half a bow patch of marker when the
    other holds under a tenth. Otherwise None, and with too little body (min_area_ratio)."""
    body_share = (1.0 - hull.marker_fraction) * hull.length_m * hull.beam_m
    if body.area_m2 < max(min_area_ratio, 0.5) * body_share:
        return None
    if heading is not None:
        ahead = math.cos(math.atan2(body.axis[1], body.axis[0]) - heading) >= 0.0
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
    return x, y, math.atan2(axis[1], axis[0]), body.area_m2 / body_share * hull.length_m * hull.beam_m
