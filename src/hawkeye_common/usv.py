"""What every stage knows of a USV: its hull, its command limits, the control point ahead of its hull centre, and
how far the USVs keep apart.

The camera draws the hull and the detector expects it; the sim applies the limits, the controllers saturate their
commands at them and the planner plans the approach at v_max; the planner plans for the control point and the
controllers steer it (T of Eq. 7); the planner tells each controller which USVs are near and the controller keeps
clear of them (hawkeye_control.safety)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require, require_finite, require_positive


@dataclass(frozen=True)
class HullConfig:
    """The hull seen from above: a rectangle."""

    length_m: float = param(2.0, "hull length", "m")
    beam_m: float = param(1.0, "hull beam", "m")

    def __post_init__(self) -> None:
        require_finite(self, "length_m", "beam_m")
        require_positive(self, "length_m", "beam_m")


@dataclass(frozen=True)
class SafetyConfig:
    """How the USVs keep clear of each other (hawkeye_control.safety)."""

    margin_m: float = param(0.25, "the controllers keep hull centres at least the hull length (hull.length_m) plus "
                            "this apart", "m")
    barrier_rate: float = param(4.0, "rate gamma of the control barrier on each pair's distance: its margin over "
                                "the safety distance shrinks by at most gamma dt a step", "1/s")
    horizon_s: float = param(3.0, "each USV changes its velocity as little as keeps it clear of every other for "
                             "this long (reciprocal velocity obstacles)", "s")
    passing_margin_m: float = param(0.4, "the velocity obstacles keep hull centres this much further apart than the "
                                    "barrier does, so that USVs passing each other are not braked", "m")
    starboard_bias_rad: float = param(0.3, "while it avoids another USV, a USV takes the velocity nearest its law's "
                                      "turned this far clockwise: of two ways round the same, it goes to starboard, "
                                      "which breaks symmetric deadlocks", "rad")
    give_way_s: float = param(2.0, "of two USVs that come near, the one with the shorter way to its slot (in time "
                              "at full speed) gives way and the other stands on, until the giver's way is longer "
                              "than the other's by more than this; one with less way to go than this counts as in "
                              "its slot, and the giver expects it to keep to it", "s")
    age_margin_mps: float = param(1.0, "the barrier and the velocity obstacles keep the hull centres this much "
                                  "further apart per second of the picture's age when a command acts (the frame's "
                                  "delay, plus how far a lost reference was carried forward; no age in lockstep): "
                                  "how much the hulls' velocities may have changed since they were seen", "m/s")
    neighbour_range_m: float = param(12.0, "the planner tells each USV of the others whose hull centres are closer "
                                     "than this (at least the safety distance plus the two USVs' closing at full "
                                     "speed over horizon_s, or a threat is seen late)", "m")

    def __post_init__(self) -> None:
        require_finite(self, "margin_m", "barrier_rate", "horizon_s", "passing_margin_m", "starboard_bias_rad",
                       "give_way_s", "age_margin_mps", "neighbour_range_m")
        require_positive(self, "barrier_rate", "horizon_s", "neighbour_range_m")
        require(self.passing_margin_m >= 0.0, "passing_margin_m", f"must be >= 0, got {self.passing_margin_m}")
        require(self.give_way_s >= 0.0, "give_way_s", f"must be >= 0, got {self.give_way_s}")
        require(self.margin_m >= 0.0, "margin_m", f"must be >= 0, got {self.margin_m}")
        require(self.age_margin_mps >= 0.0, "age_margin_mps", f"must be >= 0, got {self.age_margin_mps}")
        require(0.0 <= self.starboard_bias_rad < 0.5 * math.pi, "starboard_bias_rad",
                f"must be in [0, pi/2), got {self.starboard_bias_rad}")

    def distance_m(self, hull: HullConfig) -> float:
        """The least distance between hull centres that the controllers keep, m."""
        return hull.length_m + self.margin_m


@dataclass(frozen=True)
class UsvLimits:
    """Physical command limits of each USV (docs/design.md, "The paper's scenario")."""

    v_min_mps: float = param(0.0, "lower limit of the forward speed command (< 0 lets the USV back up)", "m/s")
    v_max_mps: float = param(1.5, "upper limit of the forward speed command", "m/s")
    w_max_radps: float = param(10.0, "limit of |yaw rate command|", "rad/s")

    def __post_init__(self) -> None:
        require_finite(self, "v_min_mps", "v_max_mps", "w_max_radps")
        require_positive(self, "v_max_mps", "w_max_radps")
        require(self.v_min_mps < self.v_max_mps, "v_min_mps",
                f"must be < v_max_mps = {self.v_max_mps}, got {self.v_min_mps}")


def saturate(v: ArrayLike, w: ArrayLike, limits: UsvLimits) -> tuple[np.ndarray, np.ndarray]:
    """Clip (v m/s, w rad/s) to [v_min, v_max] x [-w_max, w_max]; non-finite commands raise ValueError."""
    v = np.asarray(v, dtype=float)
    w = np.asarray(w, dtype=float)
    if not (np.all(np.isfinite(v)) and np.all(np.isfinite(w))):
        raise ValueError(f"commands must be finite, got v={v!r}, w={w!r}")
    return (
        np.clip(v, limits.v_min_mps, limits.v_max_mps),
        np.clip(w, -limits.w_max_radps, limits.w_max_radps),
    )


@dataclass(frozen=True)
class ControlPointConfig:
    lookahead_m: float = param(0.1, "distance l of the controlled point ahead of the hull centre (T of Eq. 7 "
                               "has l = 1 m; smaller settles the heading faster)", "m")

    def __post_init__(self) -> None:
        require_finite(self, "lookahead_m")
        require_positive(self, "lookahead_m")


def control_point(pose: ArrayLike, lookahead_m: float) -> np.ndarray:
    """World position(s) of the point lookahead_m ahead of the hull centre(s): pose [..., 3] [x, y, yaw] -> [..., 2]."""
    p = np.asarray(pose, dtype=float)
    point = p[..., :2].copy()
    point[..., 0] += lookahead_m * np.cos(p[..., 2])
    point[..., 1] += lookahead_m * np.sin(p[..., 2])
    return point
