"""What the hawk-eye camera sees of a USV: hull size, body colour and the bow marker that makes heading observable.

Shared by the simulated camera (hawkeye_sim.renderer) and the colour detector.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

RGB = tuple[int, int, int]

# Eight hull colours the colour detector tells apart at its default thresholds, against the default sea and the
# white bow markers: red, green, yellow, magenta (the paper scenarios' four), cyan, blue, spring green, rose. The
# last four were searched for the largest margin by which every colour a hull shows (its body, its marker and the
# mixes of each with the sea and with each other along its edges) stays out of every other hull's seeds; the
# margins are in docs/experiments/hull-identities.md.
DEFAULT_HULL_COLOURS: tuple[RGB, ...] = ((220, 40, 40), (40, 200, 60), (235, 205, 30), (210, 60, 210),
                                         (60, 255, 255), (60, 15, 255), (0, 251, 154), (232, 0, 131))
DEFAULT_SEA_RGB: RGB = (28, 72, 118)


def check_rgb(name: str, rgb: Sequence[int]) -> RGB:
    values = tuple(rgb)
    if len(values) != 3 or not all(isinstance(c, (int, np.integer)) and 0 <= c <= 255 for c in values):
        raise ValueError(f"{name} must be 3 integers in [0, 255], got {rgb!r}")
    return (int(values[0]), int(values[1]), int(values[2]))


@dataclass(frozen=True)
class HullAppearance:
    """Look of one USV from above: body and bow-marker colours (rgb8), hull length and beam in m."""

    body_rgb: RGB
    marker_rgb: RGB = (255, 255, 255)
    length_m: float = 2.0
    beam_m: float = 1.0
    marker_fraction: float = 0.3

    def __post_init__(self) -> None:
        object.__setattr__(self, "body_rgb", check_rgb("body_rgb", self.body_rgb))
        object.__setattr__(self, "marker_rgb", check_rgb("marker_rgb", self.marker_rgb))
        if self.body_rgb == self.marker_rgb:
            raise ValueError(f"body_rgb and marker_rgb must differ, both are {self.body_rgb}")
        if not (self.length_m > 0.0 and self.beam_m > 0.0):
            raise ValueError(f"hull length_m and beam_m must be > 0, got {self.length_m!r}, {self.beam_m!r}")
        if not 0.0 < self.marker_fraction < 1.0:
            raise ValueError(f"marker_fraction must be in (0, 1), got {self.marker_fraction!r}")

    def corners(self, x: float, y: float, yaw: float) -> np.ndarray:
        """World corners (4, 3) in m of the hull centred at (x, y) with heading `yaw` in rad, on z = 0."""
        c, s = math.cos(yaw), math.sin(yaw)
        half_l, half_b = 0.5 * self.length_m, 0.5 * self.beam_m
        local = np.array([[half_l, half_b], [-half_l, half_b], [-half_l, -half_b], [half_l, -half_b]])
        out = np.zeros((4, 3))
        out[:, 0] = x + c * local[:, 0] - s * local[:, 1]
        out[:, 1] = y + s * local[:, 0] + c * local[:, 1]
        return out


def default_hulls(count: int = 4) -> tuple[HullAppearance, ...]:
    """`count` hulls (at most len(DEFAULT_HULL_COLOURS)) in DEFAULT_HULL_COLOURS with white bow markers."""
    if not 0 < count <= len(DEFAULT_HULL_COLOURS):
        raise ValueError(f"default_hulls supports 1..{len(DEFAULT_HULL_COLOURS)} hulls, got {count}")
    return tuple(HullAppearance(body_rgb=c) for c in DEFAULT_HULL_COLOURS[:count])
