"""Unit tests for hawkeye_common.kinematics (the unicycle of Eq. 6-7, angle wrapping) and the command limits of
hawkeye_common.usv."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.kinematics import step_unicycle, wrap_angle
from hawkeye_common.usv import UsvLimits, saturate


def _rk4_unicycle(state: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float, n: int) -> np.ndarray:
    """Fine RK4 of x' = v cos th, y' = v sin th, th' = w (no wrapping)."""

    def f(s: np.ndarray) -> np.ndarray:
        return np.stack([v * np.cos(s[:, 2]), v * np.sin(s[:, 2]), w], axis=1)

    h = dt / n
    s = state.copy()
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + 0.5 * h * k1)
        k3 = f(s + 0.5 * h * k2)
        k4 = f(s + h * k3)
        s = s + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


def test_exact_step_matches_fine_rk4() -> None:
    rng = np.random.default_rng(5)
    n = 8
    state = np.column_stack([rng.normal(scale=5, size=(n, 2)), rng.uniform(-math.pi, math.pi, n)])
    v = rng.uniform(0.0, 1.5, n)
    w = rng.uniform(-3.0, 3.0, n)
    w[0] = 0.0
    w[1] = 1e-7
    dt = 0.8
    out = step_unicycle(state, v, w, dt)
    ref = _rk4_unicycle(state, v, w, dt, 400)
    np.testing.assert_allclose(out[:, :2], ref[:, :2], rtol=0, atol=1e-10)
    np.testing.assert_allclose(out[:, 2], wrap_angle(ref[:, 2]), rtol=0, atol=1e-12)


def test_matches_textbook_arc_formula() -> None:
    state = np.array([[1.0, -2.0, 0.4], [0.0, 0.0, -2.9]])
    v, w, dt = np.array([1.2, 0.5]), np.array([0.7, -4.0]), 0.3
    th = state[:, 2]
    x = state[:, 0] + v / w * (np.sin(th + w * dt) - np.sin(th))
    y = state[:, 1] - v / w * (np.cos(th + w * dt) - np.cos(th))
    out = step_unicycle(state, v, w, dt)
    np.testing.assert_allclose(out[:, :2], np.column_stack([x, y]), rtol=0, atol=1e-13)


def test_full_circle_returns_to_start() -> None:
    state = np.array([[3.0, -1.0, 0.5], [-2.0, 4.0, -3.0]])
    w = np.array([0.8, -2.5])
    v = np.array([1.5, 0.4])
    # Both hulls complete exactly one turn in their own period.
    out = np.array(
        [step_unicycle(state[i : i + 1], v[i : i + 1], w[i : i + 1], 2 * math.pi / abs(w[i]))[0] for i in range(2)]
    )
    np.testing.assert_allclose(out, state, rtol=0, atol=1e-12)
    # Half a turn lands one diameter (2 v / |w|) away, on the left for w > 0.
    half = step_unicycle(state[:1], v[:1], w[:1], math.pi / w[0])[0]
    left = np.array([-math.sin(0.5), math.cos(0.5)])
    np.testing.assert_allclose(half[:2], state[0, :2] + 2 * v[0] / w[0] * left, atol=1e-12)


def test_straight_line_and_zero_dt() -> None:
    state = np.array([[1.0, 2.0, math.pi / 3]])
    out = step_unicycle(state, np.array([1.5]), np.array([0.0]), 4.0)
    np.testing.assert_allclose(out[0], [1.0 + 6.0 * 0.5, 2.0 + 6.0 * math.sqrt(3) / 2, math.pi / 3], atol=1e-14)
    np.testing.assert_array_equal(step_unicycle(state, np.array([1.0]), np.array([2.0]), 0.0), state)
    tiny = step_unicycle(state, np.array([1.5]), np.array([1e-12]), 4.0)
    assert np.all(np.isfinite(tiny))
    np.testing.assert_allclose(tiny[0, :2], out[0, :2], atol=1e-10)


def test_yaw_wraps_to_half_open_interval() -> None:
    np.testing.assert_allclose(
        wrap_angle([math.pi, -math.pi, 1.5 * math.pi, -0.5, 7.0, 3 * math.pi]),
        [math.pi, math.pi, -0.5 * math.pi, -0.5, 7.0 - 2 * math.pi, math.pi],
        atol=1e-15,
    )
    out = step_unicycle(np.array([[0.0, 0.0, 3.0]]), np.array([0.0]), np.array([1.0]), 1.0)
    assert out[0, 2] == pytest.approx(4.0 - 2 * math.pi, abs=1e-15)


def test_shape_errors() -> None:
    with pytest.raises(ValueError, match="state"):
        step_unicycle(np.zeros((2, 2)), np.zeros(2), np.zeros(2), 0.1)
    with pytest.raises(ValueError, match="v and w"):
        step_unicycle(np.zeros((2, 3)), np.zeros(3), np.zeros(2), 0.1)
    with pytest.raises(ValueError, match="dt"):
        step_unicycle(np.zeros((2, 3)), np.zeros(2), np.zeros(2), -0.1)


def test_saturate_clips_to_paper_limits() -> None:
    lim = UsvLimits()
    v, w = saturate(np.array([-1.0, 0.7, 2.0]), np.array([-12.0, 3.0, 10.5]), lim)
    np.testing.assert_array_equal(v, [0.0, 0.7, 1.5])
    np.testing.assert_array_equal(w, [-10.0, 3.0, 10.0])
    with pytest.raises(ValueError, match="finite"):
        saturate(np.array([np.nan]), np.array([0.0]), lim)


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [({"v_max_mps": 0.0}, "v_max_mps"), ({"w_max_radps": -1.0}, "w_max_radps"), ({"v_min_mps": 2.0}, "v_min_mps")],
)
def test_limits_validation(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        UsvLimits(**kwargs)
    assert info.value.key == key
