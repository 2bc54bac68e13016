"""Keeping clear (hawkeye_control.safety): the barrier holds for any pair and any commands over the exact unicycle
step, a USV can always stop, the steering turns a head-on pair to starboard, and neither part acts on USVs far
apart."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hawkeye_common.kinematics import step_unicycle
from hawkeye_common.usv import SafetyConfig, UsvLimits
from hawkeye_control.safety import brake, steer

CFG = SafetyConfig()
LIMITS = UsvLimits()
D = 2.5  # m, the safety distance of a 2 m hull
DT = 0.05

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
    np.testing.assert_array_equal(steer(pose, np.array([[CFG.avoid_range_m, 0.0]]), CFG, D), [0.0, 0.0])


def test_closing_head_on_it_slows_and_stops_short_of_the_safety_distance() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    speeds = [brake(1.5, 0.0, pose, np.array([[x, 0.0]]), np.zeros((0, 2)), CFG, D, LIMITS, DT)
              for x in (3.3, 3.0, 2.7, D)]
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


def test_a_head_on_pair_both_turn_to_starboard() -> None:
    east, west = np.array([0.0, 0.0, 0.0]), np.array([3.0, 0.0, math.pi])
    push_east = steer(east, west[None, :2], CFG, D)
    push_west = steer(west, east[None, :2], CFG, D)
    # Starboard is to the right of each heading: south for the one heading east, north for the one heading west.
    assert push_east[1] < 0.0 < push_west[1]
    assert push_east[0] < 0.0 < push_west[0]  # and away from each other
    closer = steer(east, np.array([[2.6, 0.0]]), CFG, D)
    assert np.hypot(*closer) > np.hypot(*push_east)
    assert np.hypot(*steer(east, np.array([[D, 0.0]]), CFG, D)) == CFG.avoid_speed_mps
