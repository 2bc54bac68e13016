"""Unmixing: each pixel's colour c as the least-squares mix c = s + f_b (b - s) + f_m (m - s) of the sea s, a hull's
body b and its bow marker m (rgb8), the sea's fraction being 1 - f_b - f_m."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_common.appearance import HullAppearance


def mixing_matrix(hull: HullAppearance, sea: np.ndarray) -> np.ndarray:
    """[b - s, m - s] (3, 2) of a hull on the sea colour `sea` (3,)."""
    return np.column_stack((np.subtract(hull.body_rgb, sea), np.subtract(hull.marker_rgb, sea)))


@dataclass(frozen=True)
class Mixing:
    """A hull's colours on one sea colour: the sea s (3,), A = [b - s, m - s] (3, 2) and its pseudo-inverse (2, 3)."""

    sea: np.ndarray
    mix: np.ndarray
    unmix: np.ndarray

    @classmethod
    def of(cls, hull: HullAppearance, sea: np.ndarray) -> Mixing:
        """The mixing of `hull` on the sea colour `sea` (3,)."""
        mix = mixing_matrix(hull, sea)
        return cls(sea, mix, np.linalg.pinv(mix))


def local_mixing(hull: HullAppearance, patch: np.ndarray, mixing: Mixing, tolerance: float) -> Mixing:
    """The mixing against the sea around a patch (H, W, 3), for a sea textured by waves: the median of the sea-like
    pixels (within tolerance / 2 of the configured sea, mixing.sea) of its outer ring; `mixing` when fewer than a
    quarter of the ring, or 8, are sea-like."""
    ring = np.concatenate((patch[0], patch[-1], patch[1:-1, 0], patch[1:-1, -1]))
    # Only sea-like pixels of the ring: a glint or another hull in it must not shift the estimate.
    near = ring[np.sum((ring - mixing.sea) ** 2, axis=1) <= (0.5 * tolerance) ** 2]
    if len(near) < max(8, len(ring) // 4):
        return mixing
    return Mixing.of(hull, np.median(near, axis=0))


def unmixed(q: np.ndarray, mixing: Mixing, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares fractions (H, W, 2) of body and marker, unclipped, of the colours minus the sea q (H, W, 3), and
    the mask (H, W) of the colours they explain: residual at most `tolerance` (rgb8 units)."""
    f = q @ mixing.unmix.T
    resid = q - f @ mixing.mix.T
    return f, np.einsum("ijk,ijk->ij", resid, resid) <= tolerance**2


def clipped(f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fractions f (H, W, 2) clipped to [0, 1] and scaled to sum to one where they sum to more, and that sum: the
    hull fraction (H, W)."""
    f = np.clip(f, 0.0, 1.0)
    total = f.sum(axis=2)
    over = total > 1.0
    f[over] /= total[over, None]
    return f, np.minimum(total, 1.0)
