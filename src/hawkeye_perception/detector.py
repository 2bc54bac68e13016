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

ColourDetector composes the steps of the modules beside this one: ``colours`` (the seed test, the colour check and
the white balance), ``segmentation`` (seeds and support regions), ``tracking`` (candidates and tracks),
``unmixing``, ``neighbours`` (the pixels close hulls claim) and ``hull_geometry`` (ground cells, the hull strip with
glint rejection, the area seen, and the pose from the body alone when a glint touches the hull).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_common.camera_model import CameraIntrinsics, project
from hawkeye_common.config import param, require, require_positive
from hawkeye_perception.colours import check_colours, white_balanced
from hawkeye_perception.hull_geometry import (BodyAxis, GroundCells, centroid, ground_cells, hull_strip, median,
                                              partly_hidden, pose_from_body)
from hawkeye_perception.neighbours import claims
from hawkeye_perception.segmentation import Box, SeedFinder, Seeds, support_region, touches_border
from hawkeye_perception.tracking import Candidate, Tracks, candidate_seeds, candidates
from hawkeye_perception.unmixing import Mixing, clipped, local_mixing, unmixed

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
        self.config = cfg = config if config is not None else DetectorConfig()
        self._sea = np.asarray(tuple(sea_rgb), dtype=np.float64)
        if self._sea.shape != (3,) or np.any(self._sea < 0) or np.any(self._sea > 255):
            raise ValueError(f"sea_rgb must be 3 values in [0, 255], got {sea_rgb!r}")
        check_colours(self.hulls, tuple(sea_rgb), cfg.colour_tolerance, cfg.min_body_fraction)
        self._mixing = [Mixing.of(hull, self._sea) for hull in self.hulls]
        self._seed_finder = SeedFinder(self.hulls, self._sea, cfg.colour_tolerance, cfg.min_body_fraction,
                                       cfg.min_area_px)
        self._tracks = Tracks(len(self.hulls), cfg.max_jump_m, cfg.max_missed_frames)

    def reset(self) -> None:
        """Forget all tracks: the next detection of each USV is a first detection."""
        self._tracks.reset()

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
            image = white_balanced(image, self._sea)
        seeds = self._seed_finder.find(image)
        results: list[Detection | None] = []
        for i, (rows, cols) in enumerate(seeds):
            detection = self._detect_one(i, image, cam_pos, R_wc, seeds) if rows.size else None
            if detection is None:
                self._tracks.missed(i)
            else:
                self._tracks.seen(i, detection.x, detection.y, detection.yaw)
            results.append(detection)
        return results

    def _detect_one(self, i: int, image: np.ndarray, cam_pos: np.ndarray, R_wc: np.ndarray, seeds: Sequence[Seeds]
                    ) -> Detection | None:
        """Hull i in the (balanced) image, from every hull's seeds (hull i's not empty)."""
        cfg, hull = self.config, self.hulls[i]
        found, components = candidates(*seeds[i], cam_pos, R_wc, self.intrinsics, cfg.min_area_px)
        chosen = self._tracks.select(i, found) if found else None
        if chosen is None:
            return None
        box, grow = self._unmixing_box(i, chosen)
        r0, r1, c0, c1 = box
        patch = image[r0:r1, c0:c1].astype(np.float64)
        mixing = self._mixing[i]
        if cfg.local_sea:
            mixing = local_mixing(hull, patch, mixing, cfg.colour_tolerance)
        f, explained = unmixed(patch - mixing.sea, mixing, cfg.colour_tolerance)
        f, total = clipped(f)
        # A close neighbour's body may unmix as a mix of this hull's colours, and its bow patch usually has this
        # hull's marker colour; sensor noise on the water between them can join either to this hull's support.
        claimed, shared = claims(i, self.hulls, seeds, image, mixing.sea, box, grow, cfg.colour_tolerance)
        explained &= ~claimed
        region = support_region(explained, total, cfg.min_fraction, candidate_seeds(chosen, components, box))
        if region is None or (cfg.reject_truncated and touches_border(region, box, self.intrinsics)):
            return None
        cells = ground_cells(box, cam_pos, R_wc, self.intrinsics)
        if cells is None:
            return None
        return self._measure(i, f, region, shared & region, cells, box, cam_pos, R_wc)

    def _unmixing_box(self, i: int, chosen: Candidate) -> tuple[Box, int]:
        """The patch (r0, r1, c0, c1) of the image unmixed for hull i's candidate, and its growth (px) on each side
        of the candidate's box."""
        cfg, intr, hull = self.config, self.intrinsics, self.hulls[i]
        # The seeds cover at most the body: grow the box by the marker's length in px at the seeds' depth.
        px_per_m = max(intr.fx, intr.fy) / max(chosen.depth_m, 1e-6)
        grow = int(math.ceil(hull.marker_fraction * hull.length_m * px_per_m)) + cfg.roi_margin_px
        r0, r1 = max(chosen.box[0] - grow, 0), min(chosen.box[1] + grow, intr.height_px)
        c0, c1 = max(chosen.box[2] - grow, 0), min(chosen.box[3] + grow, intr.width_px)
        return (r0, r1, c0, c1), grow

    def _measure(self, i: int, f: np.ndarray, region: np.ndarray, shared: np.ndarray, cells: GroundCells,
                 box: Box, cam_pos: np.ndarray, R_wc: np.ndarray) -> Detection | None:
        """Hull i's detection from the fractions f (H, W, 2) of body and marker over its support `region` in the
        patch `box`, with the white `shared` with a touching neighbour; None if it shows too little area or
        marker, or is partly hidden."""
        cfg, hull = self.config, self.hulls[i]
        cell_area, gx, gy = cells
        w_body = np.where(region, f[..., 0], 0.0)
        w_marker = np.where(region, f[..., 1], 0.0)
        core_only = cfg.local_sea or cfg.reject_glint or cfg.min_area_ratio > 0.0
        strip, touched = hull_strip(hull, w_body * cell_area, w_marker * cell_area, cells, region, core_only,
                                    f[..., 1] if cfg.reject_glint else None, shared)
        if touched is not None:
            return self._from_body(i, touched, cam_pos, R_wc, median(cell_area[region]))
        if strip is not None:
            w_body *= strip
            w_marker *= strip
        w_hull = w_body + w_marker
        area, marker_area = float(w_hull.sum()), float(w_marker.sum())
        if area < cfg.min_area_px or marker_area < cfg.min_marker_area_px:
            return None
        if cfg.min_area_ratio > 0.0 and partly_hidden(hull, w_hull, w_body, cell_area, cfg.min_area_ratio):
            return None
        r0, r1, c0, c1 = box
        u_grid = np.arange(c0, c1, dtype=np.float64) + 0.5
        v_grid = np.arange(r0, r1, dtype=np.float64) + 0.5
        u = float(u_grid @ w_hull.sum(axis=0)) / area
        v = float(v_grid @ w_hull.sum(axis=1)) / area
        # World centroids weight each pixel by its ground area, which removes the perspective bias of
        # back-projecting an image centroid when the camera is tilted.
        x, y = centroid(w_hull * cell_area, gx, gy)
        x_m, y_m = centroid(w_marker * cell_area, gx, gy)
        return Detection(i, u, v, x, y, math.atan2(y_m - y, x_m - x), area)

    def _from_body(self, i: int, body: BodyAxis, cam_pos: np.ndarray, R_wc: np.ndarray, px_area_m2: float
                   ) -> Detection | None:
        """Hull i measured by its body alone (hull_geometry.pose_from_body), its pixel centroid projected from its
        world position and its area in px (pixels of px_area_m2 on the water); None if the body cannot tell."""
        pose = pose_from_body(self.hulls[i], body, self._tracks.heading(i), self.config.min_area_ratio)
        if pose is None:
            return None
        x, y, yaw, area_m2 = pose
        pixels, _ = project(np.array([[x, y, 0.0]]), cam_pos, R_wc, self.intrinsics)
        return Detection(i, float(pixels[0, 0]), float(pixels[0, 1]), x, y, yaw, area_m2 / px_area_m2)
