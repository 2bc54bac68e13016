"""Keeping clear of the other USVs (pure; no clock, no ROS), on top of any control law and inactive while the others
are far, so that a formation's own motion is not touched.

The planner tells each controller where the USVs near its own are (hawkeye_common.interfaces.Reference): its
`neighbours`, which are seen and so keep clear of it as it keeps clear of them, and its `obstacles`, USVs not seen,
held where they were last seen, which do not. Two parts act on the command:

- `steer`: within `avoid_range_m` of another hull the control point's velocity gets a push away from it, turned
  `avoid_angle_rad` counter-clockwise so that both of a head-on pair turn to starboard and pass each other (a
  symmetric pair or ring would otherwise brake to a standstill); it grows from 0 at the range to `avoid_speed_mps` at
  the safety distance D.
- `brake`: a discrete control barrier on the distance of every pair of hull centres, h = |c_i - c_j|^2 - D^2, which
  must keep h(k+1) >= (1 - gamma dt) h(k) >= 0. Under a command (v, w) held over a step the unicycle's hull centre
  moves by v g exactly, g = dt sinc(w dt / 2) (cos, sin)(yaw + w dt / 2), so h(k+1) >= h(k) + 2 (c_i - c_j).(v_i g_i
  - v_j g_j). Each USV of a pair takes half, 2 (c_i - c_j).g_i v_i >= -(gamma dt / 2) h(k), and the whole towards an
  obstacle: a bound on v alone, with the turn rate already chosen. v = 0 keeps every bound while h >= 0, so a USV
  can always stop. Inside D (a start too close) no v may keep every bound; it then takes the v that comes nearest
  to all (the largest least slack): it moves apart as fast as it may, or stands.
"""

from __future__ import annotations

import math

import numpy as np

from hawkeye_common.usv import SafetyConfig, UsvLimits

# A bound on v is taken only from a pair whose coefficient of v is above this (m^2 per m/s): a hull moving across
# the line to the other neither closes nor opens the distance, and its bound would be numerically meaningless.
_EPS = 1e-9


def steer(pose: np.ndarray, others: np.ndarray, cfg: SafetyConfig, distance_m: float) -> np.ndarray:
    """The velocity (2,) in m/s added to the control point's demand for hull centre pose[:2] and the hull centres
    `others` (K, 2) of the USVs near it."""
    d = pose[:2] - others
    dist = np.hypot(d[:, 0], d[:, 1])
    near = (dist < cfg.avoid_range_m) & (dist > 0.0)
    if not np.any(near):
        return np.zeros(2)
    span = max(cfg.avoid_range_m - distance_m, 1e-6)
    size = cfg.avoid_speed_mps * np.minimum((cfg.avoid_range_m - dist[near]) / span, 1.0) ** 2
    away = d[near] / dist[near, None]
    c, s = math.cos(cfg.avoid_angle_rad), math.sin(cfg.avoid_angle_rad)
    turned = np.column_stack([c * away[:, 0] - s * away[:, 1], s * away[:, 0] + c * away[:, 1]])
    return (size[:, None] * turned).sum(axis=0)


def brake(v: float, w: float, pose: np.ndarray, neighbours: np.ndarray, obstacles: np.ndarray, cfg: SafetyConfig,
          distance_m: float, limits: UsvLimits, dt: float) -> float:
    """The speed command (m/s) nearest v that keeps every barrier (module docstring) for turn rate w (rad/s) held
    over dt (s); 0 (stop) if none does."""
    if dt <= 0.0 or (len(neighbours) == 0 and len(obstacles) == 0):
        return v
    half = 0.5 * w * dt
    g = dt * math.sin(half) / half if half != 0.0 else dt
    heading = pose[2] + half
    g_xy = np.array([g * math.cos(heading), g * math.sin(heading)])
    a, b = [], []  # the bounds a v >= b, one per pair that v moves
    for others, share in ((neighbours, 0.5), (obstacles, 1.0)):
        if len(others):
            d = pose[:2] - others
            a.append(2.0 * (d @ g_xy))  # coefficient of v in h(k+1) - h(k)
            b.append(-share * cfg.barrier_rate * dt * (np.sum(d * d, axis=1) - distance_m ** 2))
    a_all, b_all = np.concatenate(a), np.concatenate(b)
    moved = np.abs(a_all) > _EPS
    a_all, b_all = a_all[moved], b_all[moved]
    lo, hi = limits.v_min_mps, limits.v_max_mps
    closing, opening = a_all < 0.0, a_all > 0.0
    if np.any(closing):
        hi = min(hi, float(np.min(b_all[closing] / a_all[closing])))
    if np.any(opening):
        lo = max(lo, float(np.max(b_all[opening] / a_all[opening])))
    if lo <= hi:
        return min(max(v, lo), hi)
    # No v keeps every bound: the one with the largest least slack a v - b, at a limit or where two slacks cross.
    candidates = [limits.v_min_mps, limits.v_max_mps]
    for i in range(len(a_all)):
        for j in range(i + 1, len(a_all)):
            if a_all[i] != a_all[j]:
                candidates.append((b_all[i] - b_all[j]) / (a_all[i] - a_all[j]))
    candidates = [c for c in candidates if limits.v_min_mps <= c <= limits.v_max_mps]
    return float(max(candidates, key=lambda c: float(np.min(a_all * c - b_all))))
