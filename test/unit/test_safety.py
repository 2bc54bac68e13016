"""Keeping clear (hawkeye_control.safety): the barrier holds for any pair and any commands over the exact unicycle
step and a USV can always stop; the reciprocal velocity obstacles keep any pair that takes them apart over the
horizon, pass a head-on pair and untangle a symmetric swap; neither part acts on USVs far apart or moving
together."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hawkeye_common.kinematics import step_unicycle
from hawkeye_common.usv import HullConfig, SafetyConfig, UsvLimits
from hawkeye_control.safety import brake, control_point_state, orca

CFG = SafetyConfig()
LIMITS = UsvLimits()
D = CFG.distance_m(HullConfig())  # m, the safety distance (2.25 m for a 2 m hull)
DT = 0.05
L = 0.1  # m, the control point's lookahead
R = D + 2.0 * L  # the control points' distance that keeps the hull centres D apart
NONE = np.zeros((0, 2))
HALF = np.array([0.5])

coordinate = st.floats(-6.0, 6.0)
heading = st.floats(-math.pi, math.pi)
speed = st.floats(0.0, 1.5)
turn = st.floats(-10.0, 10.0)


def _h(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sum((a[:2] - b[:2]) ** 2) - D ** 2)


@settings(max_examples=400, deadline=None)
@given(coordinate, coordinate, heading, coordinate, coordinate, heading, speed, turn, speed, turn)
def test_a_pair_that_both_brake_keeps_the_barrier(x1, y1, th1, x2, y2, th2, v1, w1, v2, w2) -> None:
    a, b = np.array([x1, y1, th1]), np.array([x2, y2, th2])
    h0 = _h(a, b)
    if h0 < 0.0:
        return  # the barrier is a promise about pairs that start apart
    va = brake(v1, w1, a, b[None, :2], np.zeros((0, 2)), CFG, D, LIMITS, DT)
    vb = brake(v2, w2, b, a[None, :2], np.zeros((0, 2)), CFG, D, LIMITS, DT)
    assert LIMITS.v_min_mps <= va <= LIMITS.v_max_mps and LIMITS.v_min_mps <= vb <= LIMITS.v_max_mps
    moved = step_unicycle(np.array([a, b]), np.array([va, vb]), np.array([w1, w2]), DT)
    assert _h(moved[0], moved[1]) >= (1.0 - CFG.barrier_rate * DT) * h0 - 1e-9


@settings(max_examples=300, deadline=None)
@given(coordinate, coordinate, heading, coordinate, coordinate, speed, turn)
def test_a_usv_alone_keeps_clear_of_an_obstacle(x1, y1, th1, x2, y2, v1, w1) -> None:
    """An obstacle (a USV not seen, which does not brake) is kept clear of by this USV alone."""
    a, obstacle = np.array([x1, y1, th1]), np.array([x2, y2, 0.0])
    h0 = _h(a, obstacle)
    if h0 < 0.0:
        return
    v = brake(v1, w1, a, np.zeros((0, 2)), obstacle[None, :2], CFG, D, LIMITS, DT)
    moved = step_unicycle(a[None, :], np.array([v]), np.array([w1]), DT)[0]
    assert _h(moved, obstacle) >= (1.0 - CFG.barrier_rate * DT) * h0 - 1e-9


def test_far_apart_nothing_changes() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    other = np.array([[3.5, 0.0]])  # head-on, 3.5 m ahead: the barrier is not binding yet at 1.5 m/s
    assert brake(1.5, 0.0, pose, other, np.zeros((0, 2)), CFG, D, LIMITS, DT) == 1.5
    # Two USVs of a formation 4 m apart, moving together: nothing to avoid.
    own, mate = np.array([0.0, 0.0, 0.3, 1.0, 0.2, 0.0]), np.array([0.0, 4.0, 0.3, 1.0, 0.2, 0.0])
    assert orca(np.array([1.0, 0.2]), own, mate[None, :], HALF, NONE, CFG, D, L, DT, LIMITS.v_max_mps) is None
    # Head-on but further apart than their closing over the horizon.
    far = np.array([10.0, 0.0, math.pi, -1.0, 0.0, 0.0])
    assert orca(np.array([1.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]), far[None, :], HALF, NONE, CFG, D, L, DT,
                LIMITS.v_max_mps) is None


def test_closing_head_on_it_slows_and_stops_short_of_the_safety_distance() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    speeds = [brake(1.5, 0.0, pose, np.array([[x, 0.0]]), np.zeros((0, 2)), CFG, D, LIMITS, DT)
              for x in (D + 0.8, D + 0.5, D + 0.2, D)]
    assert speeds[0] < 1.5 and all(a > b for a, b in zip(speeds, speeds[1:]))
    assert speeds[-1] == 0.0
    # Moving away from a USV behind it, it is not held back.
    assert brake(1.5, 0.0, pose, np.array([[-D, 0.0]]), np.zeros((0, 2)), CFG, D, LIMITS, DT) == 1.5


def test_inside_the_safety_distance_it_stops_or_moves_apart() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    ahead, behind = np.array([[2.0, 0.0]]), np.array([[-2.0, 0.0]])
    assert brake(1.0, 0.0, pose, ahead, np.zeros((0, 2)), CFG, D, LIMITS, DT) == 0.0  # cannot back up: stop
    assert brake(0.0, 0.0, pose, behind, np.zeros((0, 2)), CFG, D, LIMITS, DT) > 0.0  # must move apart
    backing = UsvLimits(v_min_mps=-0.5)
    assert brake(1.0, 0.0, pose, ahead, np.zeros((0, 2)), CFG, D, backing, DT) < 0.0  # backs up, if it can


def _min_distance(p: np.ndarray, u: np.ndarray, horizon_s: float) -> float:
    """Least distance over [0, horizon_s] of two points starting at relative position p moving at relative velocity
    u (closed form)."""
    t = 0.0 if float(u @ u) == 0.0 else min(max(-float(p @ u) / float(u @ u), 0.0), horizon_s)
    return float(np.hypot(*(p + t * u)))


velocity = st.floats(-1.0, 1.0)


@settings(max_examples=400, deadline=None)
@given(coordinate, coordinate, heading, velocity, velocity, coordinate, coordinate, heading, velocity, velocity,
       velocity, velocity, velocity, velocity)
# Within the padded radius, the second USV cannot take its half of the change at v_max: it must still come nearest.
@example(1.4375, 2.0, 1.0, 0.0, -1.0, 3.375, 0.0, 1.0, 1.0, -1.0, 1.0, 0.0, 0.0, 0.0)
def test_a_pair_that_both_take_their_velocity_obstacles_stays_apart(x1, y1, th1, vx1, vy1, x2, y2, th2, vx2, vy2,
                                                                    px1, py1, px2, py2) -> None:
    a, b = np.array([x1, y1, th1, vx1, vy1, 0.0]), np.array([x2, y2, th2, vx2, vy2, 0.0])
    pa, _ = control_point_state(a, L)
    pb, _ = control_point_state(b, L)
    if np.hypot(*(pa - pb)) <= R:
        return  # the horizon's promise is about pairs that start apart
    prefs = np.array([px1, py1]), np.array([px2, py2])
    new = [orca(prefs[0], a, b[None, :], HALF, NONE, CFG, D, L, DT, LIMITS.v_max_mps),
           orca(prefs[1], b, a[None, :], HALF, NONE, CFG, D, L, DT, LIMITS.v_max_mps)]
    va, vb = (pref if v is None else v for pref, v in zip(prefs, new))
    assert np.hypot(*va) <= LIMITS.v_max_mps + 1e-9 and np.hypot(*vb) <= LIMITS.v_max_mps + 1e-9
    assert _min_distance(pb - pa, vb - va, CFG.horizon_s) >= R - 1e-6


def _swap(n: int, radius_m: float, steps: int) -> tuple[float, float]:
    """n control points on a ring of radius_m, each heading for the point opposite at full speed (the symmetric
    deadlock: every straight path meets at the centre), each step taking its velocity obstacles' velocity. Returns
    (the least distance between any two, the largest distance of any from its goal at the end), m."""
    angles = 2.0 * math.pi * np.arange(n) / n
    p = radius_m * np.column_stack([np.cos(angles), np.sin(angles)])
    goal, v = -p, np.zeros((n, 2))
    least = math.inf
    for _ in range(steps):
        to_go = goal - p
        dist = np.hypot(*to_go.T)[:, None]
        pref = np.where(dist > 1e-9, to_go / np.maximum(dist, 1e-9) * np.minimum(LIMITS.v_max_mps, dist / DT), 0.0)
        states = np.column_stack([p, np.zeros(n), v, np.zeros(n)])  # yaw 0: the control point is l east of it
        new = np.empty_like(v)
        for i in range(n):
            clear = orca(pref[i], states[i], np.delete(states, i, axis=0), np.full(n - 1, 0.5), NONE, CFG, D, L, DT,
                         LIMITS.v_max_mps)
            new[i] = pref[i] if clear is None else clear
        v = new
        p = p + v * DT
        gaps = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
        least = min(least, float(np.min(gaps[~np.eye(n, dtype=bool)])))
    return least, float(np.max(np.hypot(*(goal - p).T)))


def test_a_head_on_pair_passes_and_a_symmetric_swap_untangles() -> None:
    # Six or eight need a ring wide enough for their roundabout: packed tighter they jam at the centre.
    for n, radius_m in ((2, 5.0), (4, 6.0), (6, 8.0), (8, 8.0)):
        least, left = _swap(n, radius_m, 800)
        assert least >= R - 0.05, (n, least)  # one step's discretisation of the horizon's promise
        assert left < 0.05, (n, left)


def test_a_head_on_pair_both_turn_to_the_same_side() -> None:
    east = np.array([0.0, 0.0, 0.0, 1.5, 0.0, 0.0])
    west = np.array([4.0, 0.0, math.pi, -1.5, 0.0, 0.0])
    v_east = orca(np.array([1.5, 0.0]), east, west[None, :], HALF, NONE, CFG, D, L, DT, LIMITS.v_max_mps)
    v_west = orca(np.array([-1.5, 0.0]), west, east[None, :], HALF, NONE, CFG, D, L, DT, LIMITS.v_max_mps)
    assert v_east is not None and v_west is not None
    # Each turns to its starboard (right of its heading): south for the one heading east, north for the other.
    assert v_east[1] < 0.0 < v_west[1]
