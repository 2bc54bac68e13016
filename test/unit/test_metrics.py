"""Evaluation metrics against hand-made trajectories with analytic answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_eval import metrics

DT = 1e-3


def _decay_run(e0: float, t_end: float, n_usv: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """t and errors (K, N, 2) with e(t) = e0 exp(-t) on every component of every USV."""
    t = np.arange(0.0, t_end + DT / 2, DT)
    e = e0 * np.exp(-t)
    return t, np.repeat(np.repeat(e[:, None, None], n_usv, axis=1), 2, axis=2)


def test_formation_errors_matches_definition() -> None:
    rng = np.random.default_rng(3)
    leader = rng.normal(size=(5, 2))
    slots = rng.normal(size=(3, 2))
    usv = rng.normal(size=(5, 3, 2))
    e = metrics.formation_errors(leader, usv, slots)
    for k in range(5):
        for i in range(3):
            np.testing.assert_allclose(e[k, i], usv[k, i] - leader[k] - slots[i], rtol=0, atol=1e-15)


def test_formation_errors_rejects_mismatched_shapes() -> None:
    with pytest.raises(ValueError, match="slots"):
        metrics.formation_errors(np.zeros((4, 2)), np.zeros((4, 3, 2)), np.zeros((2, 2)))


def test_convergence_time_of_exponential_decay() -> None:
    e0, band = 2.0, 0.01
    t, e = _decay_run(e0, 40.0)
    t_c = metrics.convergence_time(t, e, band)
    # First sample at or after the analytic crossing ln(e0/band).
    assert t_c is not None
    assert math.log(e0 / band) <= t_c + 1e-12 < math.log(e0 / band) + DT


def test_convergence_time_none_when_tail_too_short() -> None:
    e0, band = 2.0, 0.01
    t_c_exact = math.log(e0 / band)
    t, e = _decay_run(e0, t_c_exact + 19.0)
    assert metrics.convergence_time(t, e, band) is None
    assert metrics.convergence_time(t, e, band, min_tail_s=18.0) is not None


def test_convergence_time_none_when_band_left_at_end() -> None:
    t, e = _decay_run(1.0, 40.0)
    e[-1, 1, 0] = 0.5
    assert metrics.convergence_time(t, e, 0.01) is None


def test_convergence_time_excursion_restarts_clock() -> None:
    t, e = _decay_run(1.0, 60.0)
    k = int(round(30.0 / DT))
    e[k, 0, 1] = -0.2  # one USV, one axis, one sample leaves the band
    assert metrics.convergence_time(t, e, 0.01) == pytest.approx(t[k + 1])


def test_convergence_time_inside_from_start_is_first_sample() -> None:
    t = np.linspace(5.0, 30.0, 101)
    e = np.full((t.size, 3, 2), 1e-4)
    assert metrics.convergence_time(t, e, 0.005) == 5.0


def test_convergence_time_nan_counts_as_outside() -> None:
    t, e = _decay_run(1.0, 60.0)
    e[-1, 0, 0] = np.nan
    assert metrics.convergence_time(t, e, 0.05) is None


def test_convergence_times_keys_and_order() -> None:
    e0 = 1.0
    t, e = _decay_run(e0, 40.0)
    out = metrics.convergence_times(t, e)
    assert list(out) == ["0.005", "0.01", "0.02", "0.05"]
    for key, value in out.items():
        assert value == pytest.approx(math.log(e0 / float(key)), abs=DT)


def _bound_closed_form(r: np.ndarray, u: np.ndarray, v: float) -> float:
    """Positive root of |r + u t| = v t, i.e. (|u|^2 - v^2) t^2 + 2 r.u t + |r|^2 = 0, for |u| < v."""
    a = u @ u - v * v
    b = 2.0 * r @ u
    c = r @ r
    return (-b - math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


def test_physical_bound_constant_velocity_slot() -> None:
    t = np.arange(0.0, 40.0, 0.01)
    u = np.array([0.6, -0.3])
    leader = np.array([1.0, 2.0]) + t[:, None] * u
    slots = np.array([[-5.0, -5.0], [-10.0, 10.0]])
    p0 = np.array([[-20.0, -2.5], [-20.0, 7.5]])
    got = metrics.physical_bound(t, leader, slots, p0, v_max_mps=1.5)
    expected = [_bound_closed_form(np.array([1.0, 2.0]) + slots[i] - p0[i], u, 1.5) for i in range(2)]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-5)


def test_physical_bound_uses_elapsed_time_since_first_sample() -> None:
    t = np.arange(0.0, 40.0, 0.01)
    u = np.array([0.6, -0.3])
    leader = t[:, None] * u
    slots, p0 = np.array([[-5.0, -5.0]]), np.array([[-20.0, -2.5]])
    base = metrics.physical_bound(t, leader, slots, p0)
    shifted = metrics.physical_bound(t + 100.0, leader, slots, p0)
    np.testing.assert_allclose(shifted, base + 100.0, rtol=0, atol=1e-9)


def test_physical_bound_nan_when_slot_outruns_usv() -> None:
    t = np.arange(0.0, 30.0, 0.1)
    leader = np.stack([2.0 * t, np.zeros_like(t)], axis=1)  # 2 m/s away from the USV
    got = metrics.physical_bound(t, leader, np.array([[0.0, 0.0]]), np.array([[-1.0, 0.0]]))
    assert np.isnan(got[0])


def test_physical_bound_zero_when_starting_in_slot() -> None:
    t = np.arange(0.0, 5.0, 0.1)
    got = metrics.physical_bound(t, np.zeros((t.size, 2)), np.array([[1.0, 1.0]]), np.array([[1.0, 1.0]]))
    assert got[0] == 0.0


def test_physical_bound_waits_until_the_slot_can_be_kept() -> None:
    # The leader runs at 2 m/s for its first 10 s, then at 1 m/s. A USV starting 6 m ahead meets its slot at
    # 1.71 s (|2 t - 6| = 1.5 t) but cannot keep it before 10 s; one starting in it falls behind and catches up when
    # 1.5 t = 20 + (t - 10), at 20 s; one starting 10 m behind would at 40 s, after the record's end.
    t = np.arange(0.0, 40.0, 0.01)
    x = np.where(t < 10.0, 2.0 * t, 20.0 + (t - 10.0))
    leader = np.column_stack([x, np.zeros_like(t)])
    got = metrics.physical_bound(t, leader, np.zeros((3, 2)), np.array([[6.0, 0.0], [0.0, 0.0], [-10.0, 0.0]]))
    assert got[0] == pytest.approx(10.0, abs=0.06)
    assert got[1] == pytest.approx(20.0, abs=1e-6)
    assert np.isnan(got[2])


def test_physical_bound_paper_scenario_ideal_reference() -> None:
    # The paper's case: max_i T_i = 30.26 s against the ideal reference (t, sin t) with the default slots and starts.
    t = np.arange(0.0, 40.0, 1e-3)
    leader = np.stack([t, np.sin(t)], axis=1)
    slots = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])
    p0 = np.array([[-20.0, -2.5], [-20.0, 7.5], [-20.0, -7.5], [-20.0, 2.5]])
    got = metrics.physical_bound(t, leader, slots, p0)
    assert np.max(got) == pytest.approx(30.26, abs=0.005)
    assert int(np.argmax(got)) == 0


def test_min_separation_against_brute_force() -> None:
    rng = np.random.default_rng(7)
    p = rng.uniform(-10, 10, size=(20, 4, 2))
    brute = min(
        math.dist(p[k, i], p[k, j]) for k in range(20) for i in range(4) for j in range(i + 1, 4)
    )
    assert metrics.min_separation(p) == pytest.approx(brute, rel=1e-12)


def test_min_separation_needs_two_usvs() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        metrics.min_separation(np.zeros((3, 1, 2)))


def test_max_abs_error_after() -> None:
    t, e = _decay_run(1.0, 10.0)
    e[:, 1, 1] *= -3.0
    assert metrics.max_abs_error_after(t, e, 2.0) == pytest.approx(3.0 * math.exp(-2.0), rel=1e-12)
    assert math.isnan(metrics.max_abs_error_after(t, e, None))
    assert math.isnan(metrics.max_abs_error_after(t, e, 11.0))


def test_steady_state_max_error_over_last_window() -> None:
    t, e = _decay_run(1.0, 50.0)
    # A window edge between samples (29.9995 s) makes the first included sample t = 30 s exactly.
    assert metrics.steady_state_max_error(t, e, window_s=20.0005) == pytest.approx(math.exp(-30.0), rel=1e-9)


def test_saturation_fraction_counts_commands_at_any_limit() -> None:
    v = np.array([[0.0, 0.7], [1.5, 0.7], [0.7, 0.7]])
    w = np.array([[0.0, 10.0], [0.0, -10.0], [3.0, 9.9]])
    # at a limit: (0,0) v low, (0,1) w high, (1,0) v high, (1,1) w low; (2,*) none.
    assert metrics.saturation_fraction(v, w) == pytest.approx(4 / 6)
    assert metrics.saturation_fraction(v, w, w_limits=(-9.9, 9.9)) == pytest.approx(5 / 6)


def test_rms_position_error_ignores_missing_detections() -> None:
    true = np.zeros((4, 2))
    est = np.array([[3.0, 4.0], [np.nan, np.nan], [0.0, 0.0], [np.nan, 1.0]])
    assert metrics.rms_position_error(est, true) == pytest.approx(math.sqrt(25.0 / 2.0))
    assert math.isnan(metrics.rms_position_error(np.full((2, 2), np.nan), np.zeros((2, 2))))


def test_rms_heading_error_wraps_around() -> None:
    est = np.array([math.pi - 0.1, -math.pi + 0.05, np.nan, 0.2])
    true = np.array([-math.pi + 0.1, math.pi - 0.05, 0.0, 0.0])
    assert metrics.rms_heading_error(est, true) == pytest.approx(math.sqrt((0.2**2 + 0.1**2 + 0.2**2) / 3.0))


def test_steady_state_rms_effort_and_chattering_against_hand_values() -> None:
    from hawkeye_eval.metrics import chattering, control_effort, steady_state_rms_error

    t = np.arange(0.0, 30.0, 1.0)  # 30 samples; the last 20 s window holds t >= 9
    e = np.zeros((30, 1, 2))
    e[9:, 0, 0] = 0.03  # constant 3 cm on x over the window, 0 on y
    assert steady_state_rms_error(t, e) == pytest.approx(0.03 / np.sqrt(2.0))
    v = np.array([[1.0, 0.0], [1.0, np.nan], [0.5, 2.0]])
    w = np.array([[0.0, 1.0], [2.0, np.nan], [-2.0, 1.0]])
    assert control_effort(v, w) == pytest.approx((1.0 + 1.0 + 5.0 + 4.25 + 5.0) / 5)  # NaN row left out
    assert chattering(w) == pytest.approx((2.0 + 4.0) / 2)  # USV 2's steps around its NaN do not count


def test_bound_paths_go_straight_to_each_slot_and_stay() -> None:
    t = np.arange(0.0, 20.0, 0.5)
    leader = np.column_stack([t, np.zeros_like(t)])  # 1 m/s along x
    slots = np.array([[-5.0, 5.0], [-5.0, -5.0]])
    p0 = np.array([[-5.0, -15.0], [-5.0, 15.0]])  # each starts on the far side: their ways cross
    bounds = np.array([10.0, 10.0])
    paths = metrics.bound_paths(t, leader, slots, p0, bounds)
    assert paths.shape == (t.size, 2, 2)
    np.testing.assert_allclose(paths[0], p0)
    k = int(np.flatnonzero(t == 5.0)[0])  # half way: both at the middle of start and slot at 10 s
    np.testing.assert_allclose(paths[k], [[0.0, -5.0], [0.0, 5.0]], atol=1e-12)
    late = t >= 10.0
    np.testing.assert_allclose(paths[late], leader[late][:, None, :] + slots[None], atol=1e-12)
    assert metrics.min_separation(paths) == pytest.approx(0.0, abs=1e-9)  # both at (2.5, 0) at 7.5 s
    abreast = metrics.bound_paths(t, leader, slots, np.array([[-5.0, -15.0], [-5.0, -25.0]]), bounds)
    assert metrics.min_separation(abreast) == pytest.approx(10.0)
    with pytest.raises(ValueError, match="finite"):
        metrics.bound_paths(t, leader, slots, p0, np.array([10.0, np.nan]))


def test_last_seen_is_the_last_step_with_an_estimate() -> None:
    t = np.arange(5) * 0.5
    est = np.zeros((5, 3, 3))
    est[3:, 0] = np.nan  # USV 1 lost from t = 1.5 s
    est[:, 2, 1] = np.nan  # USV 3 never seen
    assert metrics.last_seen(t, est) == [1.0, 2.0, None]
