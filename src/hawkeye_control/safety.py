"""Keeping clear of the other USVs (pure; no clock, no ROS), on top of any control law and inactive while no other
USV is in the way, so that a formation's own motion is not touched.

The planner tells each controller, in its reference (hawkeye_common.interfaces.Reference), the hull states the
camera saw this frame: its own, its `neighbours` (the other USVs seen near it, which keep clear of it as it keeps
clear of them) and its `obstacles` (USVs not seen, held where they were last seen, which do not). Two parts act on
the command:

- `orca`: optimal reciprocal collision avoidance (van den Berg, Guy, Lin, Manocha 2011, "Reciprocal n-body
  collision avoidance") on the control points, which move as commanded (T of Eq. 7 makes them holonomic): each
  neighbour whose present relative velocity would bring the two points within R of each other within `horizon_s`
  gives a half-plane of velocities that avoids that, half the change each (the whole against an obstacle); the
  control point takes the velocity nearest the law's that lies in all of them, at most v_max. It deviates early and
  little, where braking at the last moment would stop both. R = D + 2 l keeps the hull centres D apart.
- `brake`: the guarantee, a discrete control barrier on the distance of every pair of hull centres,
  h = |c_i - c_j|^2 - D^2, which must keep h(k+1) >= (1 - gamma dt) h(k) >= 0. Under a command (v, w) held over a
  step the unicycle's hull centre moves by v g exactly, g = dt sinc(w dt / 2) (cos, sin)(yaw + w dt / 2), so
  h(k+1) >= h(k) + 2 (c_i - c_j).(v_i g_i - v_j g_j). Each USV of a pair takes half,
  2 (c_i - c_j).g_i v_i >= -(gamma dt / 2) h(k), and the whole towards an obstacle: a bound on v alone, with the
  turn rate already chosen. v = 0 keeps every bound while h >= 0, so a USV can always stop. Inside D (a start too
  close) no v may keep every bound; it then takes the v that comes nearest to all (the largest least slack): it
  moves apart as fast as it may, or stands.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

from hawkeye_common.usv import SafetyConfig, UsvLimits

# A bound on v is taken only from a pair whose coefficient of v is above this (m^2 per m/s): a hull moving across
# the line to the other neither closes nor opens the distance, and its bound would be numerically meaningless.
_EPS = 1e-9


def control_point_state(state: np.ndarray, lookahead_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(position (2,), velocity (2,)) of the point lookahead_m ahead of the hull of state [x, y, yaw, vx, vy, yaw
    rate]."""
    c, s = math.cos(state[2]), math.sin(state[2])
    return (np.array([state[0] + lookahead_m * c, state[1] + lookahead_m * s]),
            np.array([state[3] - lookahead_m * s * state[5], state[4] + lookahead_m * c * state[5]]))


def _det(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _orca_line(rel_pos: np.ndarray, rel_vel: np.ndarray, radius: float, horizon_s: float, dt: float,
               velocity: np.ndarray, share: float) -> tuple[np.ndarray, np.ndarray]:
    """(point, direction) of the half-plane of allowed velocities (to the left of the direction) for a pair at
    relative position rel_pos = p_other - p and relative velocity rel_vel = v - v_other: RVO2's construction."""
    dist_sq = float(rel_pos @ rel_pos)
    r_sq = radius * radius
    if dist_sq > r_sq:
        w = rel_vel - rel_pos / horizon_s  # from the centre of the truncation circle to the relative velocity
        w_len_sq = float(w @ w)
        dot = float(w @ rel_pos)
        if dot < 0.0 and dot * dot > r_sq * w_len_sq:  # the truncation circle is nearest
            w_len = math.sqrt(w_len_sq)
            unit = w / w_len
            direction = np.array([unit[1], -unit[0]])
            u = (radius / horizon_s - w_len) * unit
        else:  # a leg of the cone is nearest
            leg = math.sqrt(dist_sq - r_sq)
            if _det(rel_pos, w) > 0.0:
                direction = np.array([rel_pos[0] * leg - rel_pos[1] * radius,
                                      rel_pos[0] * radius + rel_pos[1] * leg]) / dist_sq
            else:
                direction = -np.array([rel_pos[0] * leg + rel_pos[1] * radius,
                                       -rel_pos[0] * radius + rel_pos[1] * leg]) / dist_sq
            u = float(rel_vel @ direction) * direction - rel_vel
    else:  # already within R: get out within one step
        w = rel_vel - rel_pos / dt
        w_len = max(math.hypot(w[0], w[1]), 1e-12)
        unit = w / w_len
        direction = np.array([unit[1], -unit[0]])
        u = (radius / dt - w_len) * unit
    return velocity + share * u, direction


def _closest(pref: np.ndarray, lines: list[tuple[np.ndarray, np.ndarray]], v_max: float) -> np.ndarray:
    """The velocity nearest pref in every half-plane and the disc |v| <= v_max; where none is, the one that breaks
    them least (the smallest largest violation, _least_violating). Exact: the nearest point of a convex polygon cut by
    a disc is pref scaled into the disc, its projection on an edge, or a vertex (two edges, or an edge and the
    circle)."""

    def violation(v: np.ndarray) -> float:
        return max(_det(d, p - v) for p, d in lines)

    candidates = [pref * min(1.0, v_max / max(math.hypot(pref[0], pref[1]), 1e-12)), np.zeros(2)]
    for p, d in lines:
        candidates.append(p + float((pref - p) @ d) * d)
        along = float(p @ d)  # |p + t d| = v_max at t = -along +/- sqrt(along^2 - |p|^2 + v_max^2)
        disc = along * along - float(p @ p) + v_max * v_max
        if disc >= 0.0:
            candidates += [p + (-along + sign * math.sqrt(disc)) * d for sign in (1.0, -1.0)]
    for (p1, d1), (p2, d2) in combinations(lines, 2):
        denom = _det(d1, d2)
        if abs(denom) > 1e-12:
            candidates.append(p1 + (_det(d2, p1 - p2) / denom) * d1)
    inside = [c for c in candidates if math.hypot(c[0], c[1]) <= v_max + 1e-9]
    feasible = [c for c in inside if violation(c) <= 1e-9]
    if feasible:
        return min(feasible, key=lambda c: float((c - pref) @ (c - pref)))
    return min(inside + _least_violating(lines, v_max), key=violation)


def _least_violating(lines: list[tuple[np.ndarray, np.ndarray]], v_max: float) -> list[np.ndarray]:
    """The candidates for the velocity within |v| <= v_max that minimises the largest violation of the half-planes
    (a line's violation at v is c - n.v, n its unit normal into the allowed side): v_max along one line's normal,
    a point of the circle where two lines' violations are equal, or a point inside where three are."""
    normals = [(np.array([-d[1], d[0]]), _det(d, p)) for p, d in lines]
    out = [v_max * n for n, _ in normals]
    for (n1, c1), (n2, c2) in combinations(normals, 2):
        a, c = n1 - n2, c1 - c2  # a.v = c where the two are equal
        a_sq = float(a @ a)
        if a_sq > 1e-12:
            foot = a * (c / a_sq)
            h_sq = v_max * v_max - float(foot @ foot)
            if h_sq >= 0.0:
                along = np.array([-a[1], a[0]]) * math.sqrt(h_sq / a_sq)
                out += [foot + along, foot - along]
    for (n1, c1), (n2, c2), (n3, c3) in combinations(normals, 3):
        m = np.array([n1 - n2, n1 - n3])
        if abs(np.linalg.det(m)) > 1e-12:
            v = np.linalg.solve(m, np.array([c1 - c2, c1 - c3]))
            if math.hypot(v[0], v[1]) <= v_max + 1e-9:
                out.append(v)
    return out


def orca(pref: np.ndarray, own: np.ndarray, neighbours: np.ndarray, shares: np.ndarray, obstacles: np.ndarray,
         cfg: SafetyConfig, distance_m: float, lookahead_m: float, dt: float, v_max: float) -> np.ndarray | None:
    """The control point's velocity (2,) in m/s nearest the law's `pref` that keeps clear of the neighbours (hull
    states (K, 6), this USV taking `shares` (K,) of each change) and obstacles (hull centres (M, 2)) for
    `horizon_s`, from this USV's hull state `own` (6,); None when pref already does (the command stays as it is)."""
    p, v = control_point_state(own, lookahead_m)
    lines = []
    for state, share in zip(neighbours, shares):
        if share > 0.0:
            q, u = control_point_state(state, lookahead_m)
            lines.append(_orca_line(q - p, v - u, distance_m + cfg.passing_margin_m + 2.0 * lookahead_m, cfg.horizon_s,
                                    dt, v, share))
    for centre in obstacles:
        lines.append(_orca_line(centre - p, v, distance_m + cfg.passing_margin_m + lookahead_m, cfg.horizon_s, dt, v,
                                1.0))
    if not lines or all(_det(d, q - pref) <= 0.0 for q, d in lines):
        return None
    c, s = math.cos(cfg.starboard_bias_rad), math.sin(cfg.starboard_bias_rad)
    return _closest(np.array([c * pref[0] + s * pref[1], -s * pref[0] + c * pref[1]]), lines, v_max)


def brake(v: float, w: float, pose: np.ndarray, neighbours: np.ndarray, obstacles: np.ndarray, cfg: SafetyConfig,
          distance_m: float, limits: UsvLimits, dt: float) -> float:
    """The speed command (m/s) nearest v that keeps every barrier (module docstring) for turn rate w (rad/s) held
    over dt (s), from the hull at `pose` [x, y, yaw] and the other hull centres `neighbours` (K, >= 2) and
    `obstacles` (M, 2)."""
    if dt <= 0.0 or (len(neighbours) == 0 and len(obstacles) == 0):
        return v
    half = 0.5 * w * dt
    g = dt * math.sin(half) / half if half != 0.0 else dt
    heading = pose[2] + half
    g_xy = np.array([g * math.cos(heading), g * math.sin(heading)])
    a, b = [], []  # the bounds a v >= b, one per pair that v moves
    for others, share in ((neighbours, 0.5), (obstacles, 1.0)):
        if len(others):
            d = pose[:2] - others[:, :2]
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
