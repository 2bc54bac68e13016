"""Hull colours: the seed test, whether the detector can tell a set of hulls apart, and the frame's white balance."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_perception.unmixing import mixing_matrix

# Mixing fractions sampled along each edge a hull shows: 1/256 steps, the resolution of rgb8 coverage.
_EDGE_FRACTIONS = np.linspace(0.0, 1.0, 257)[:, None]


def channel_medians(pixels: np.ndarray) -> np.ndarray:
    """np.median(pixels, axis=0) of uint8 pixels (K, 3), K >= 1, from each channel's histogram."""
    n = len(pixels)
    ranks = [n // 2] if n % 2 else [n // 2 - 1, n // 2]  # the middle order statistics np.median averages
    out = np.empty(3)
    for c in range(3):
        cum = np.cumsum(np.bincount(pixels[:, c], minlength=256))
        out[c] = np.mean(np.searchsorted(cum, ranks, side="right"))
    return out


def white_balanced(image: np.ndarray, sea: np.ndarray) -> np.ndarray:
    """The rgb8 image (H, W, 3) with each channel scaled so that its median (of every 4th pixel each way) is the sea
    colour `sea` (3,); unchanged when it already is, as under the light the appearance was configured for."""
    median = channel_medians(image[::4, ::4].reshape(-1, 3))
    if np.all(median == sea):
        return image
    gain = np.where(median > 0.0, sea / np.maximum(median, 1.0), 1.0)
    # A per-channel look-up table: the same numbers as rint(image * gain), clipped, at a tenth of the cost.
    lut = np.clip(np.rint(np.arange(256, dtype=np.float64)[:, None] * gain), 0, 255).astype(np.uint8)
    return cv2.LUT(image, lut.reshape(256, 1, 3))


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
        sigma_min = float(np.linalg.svd(mixing_matrix(hull, sea), compute_uv=False)[-1])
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
