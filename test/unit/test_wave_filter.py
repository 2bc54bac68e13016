"""The wave filter (hawkeye_control.wave_filter) against closed forms and synthetic wave-plus-drift motion."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_control.prediction import LossConfig, PosePredictor
from hawkeye_control.wave_filter import WaveFilter, WaveFilterConfig, transition

DT = 0.05
OMEGA0 = 2.0 * math.pi / 3.0


def _expm_taylor(a: np.ndarray) -> np.ndarray:
    """Independent reference: scaling and squaring of a 40-term Taylor series."""
    squarings = 8
    m = a / 2 ** squarings
    term, total = np.eye(len(a)), np.eye(len(a))
    for k in range(1, 40):
        term = term @ m / k
        total = total + term
    for _ in range(squarings):
        total = total @ total
    return total


@pytest.mark.parametrize("zeta, dt", [(0.1, 0.05), (0.5, 0.3), (0.9, 1.0)])
def test_transition_is_the_matrix_exponential(zeta: float, dt: float) -> None:
    a = np.array([[0.0, 1.0, 0.0, 0.0], [-OMEGA0 ** 2, -2.0 * zeta * OMEGA0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(transition(OMEGA0, zeta, dt), _expm_taylor(a * dt), rtol=0, atol=1e-12)


def _run(t_end: float, wave_m: float, drift_mps: float, u_mps: float = 1.0):
    """Hull moving along x at u plus a drift, plus a wave displacement at the filter's peak frequency (y = 0)."""
    wf = WaveFilter(WaveFilterConfig(peak_period_s=3.0))
    times = np.arange(0.0, t_end, DT)
    p = (u_mps + drift_mps) * times
    xi = wave_m * np.sin(OMEGA0 * times + 0.3)
    est = np.array([wf.update(np.array([p[k] + xi[k], 0.0]), DT if k else 0.0, np.array([u_mps, 0.0]))
                    for k in range(len(times))])
    return times, p, xi, est


def test_drift_is_estimated_so_the_low_frequency_position_has_no_lag() -> None:
    # A current of 0.1 m/s the command does not know: the bias state takes it up, the estimate has no steady error.
    times, p, _, est = _run(60.0, 0.0, 0.1)
    late = times >= 30.0
    np.testing.assert_allclose(est[late, 0], p[late], rtol=0, atol=1e-3)
    np.testing.assert_allclose(est[:, 1], 0.0, rtol=0, atol=1e-12)


def test_wave_motion_is_removed_from_the_low_frequency_position() -> None:
    # 0.1 m of wave motion at the peak: the low-frequency estimate keeps under a fifth of it, and the filter's
    # wave state holds the rest.
    times, p, xi, est = _run(90.0, 0.1, 0.1)
    late = times >= 45.0
    residual = est[late, 0] - p[late]
    assert np.max(np.abs(residual)) <= 0.2 * 0.1, np.max(np.abs(residual))
    wf = WaveFilter(WaveFilterConfig(peak_period_s=3.0))
    for k, t in enumerate(times):
        wf.update(np.array([p[k] + xi[k], 0.0]), DT if k else 0.0, np.array([1.0, 0.0]))
    assert abs(wf.wave_motion[0] - xi[-1]) <= 0.2 * 0.1


def test_unseen_steps_predict_along_the_command_and_the_drift() -> None:
    times, p, _, est = _run(40.0, 0.0, 0.1)
    wf = WaveFilter(WaveFilterConfig(peak_period_s=3.0))
    for k in range(len(times)):
        wf.update(np.array([p[k], 0.0]), DT if k else 0.0, np.array([1.0, 0.0]))
    last = wf.update(None, DT, np.array([1.0, 0.0]))  # not seen: no correction
    np.testing.assert_allclose(last[0], p[-1] + 1.1 * DT, rtol=0, atol=2e-3)
    assert WaveFilter(WaveFilterConfig(peak_period_s=3.0)).update(None, DT, np.zeros(2)) is None


def test_pose_predictor_filters_the_position_and_keeps_the_heading() -> None:
    plain = PosePredictor(LossConfig())
    filtered = PosePredictor(LossConfig(), WaveFilterConfig(peak_period_s=3.0))
    off = PosePredictor(LossConfig(), WaveFilterConfig())
    first = np.array([1.0, 2.0, 0.3])
    for predictor in (plain, filtered, off):
        np.testing.assert_array_equal(predictor.pose(first, 0.0), first)  # the filter starts on the estimate
        predictor.commanded(1.0, 0.0)
    wave = np.array([1.0 + math.cos(0.3) * DT + 0.05, 2.0 + math.sin(0.3) * DT, 0.31])  # 5 cm of wave in x
    np.testing.assert_array_equal(plain.pose(wave, DT), wave)
    np.testing.assert_array_equal(off.pose(wave, DT), wave)
    out = filtered.pose(wave, DT)
    assert out[2] == wave[2]
    assert abs(out[0] - (1.0 + math.cos(0.3) * DT)) < 0.05  # pulled towards the commanded motion


def test_predicted_wave_velocity_is_the_free_oscillators() -> None:
    # Independent reference: the oscillator xi_ddot = -omega0^2 xi - 2 zeta omega0 xi_dot integrated with small
    # RK4 steps from the filter's present wave state.
    wf = WaveFilter(WaveFilterConfig(peak_period_s=3.0))
    times, p, xi, _ = _run(20.0, 0.1, 0.0)
    for k in range(len(times)):
        wf.update(np.array([p[k] + xi[k], -xi[k]]), DT if k else 0.0, np.array([1.0, 0.0]))
    zeta, lead = wf.cfg.damping, 0.5

    def f(x: np.ndarray) -> np.ndarray:
        return np.array([x[1], -OMEGA0 ** 2 * x[0] - 2.0 * zeta * OMEGA0 * x[1]])

    for axis in range(2):
        x = wf.x[axis, :2].copy()
        h = lead / 500
        for _ in range(500):
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + f(x + h * k3))
        np.testing.assert_allclose(wf.wave_velocity(lead)[axis], x[1], rtol=0, atol=1e-10)
    np.testing.assert_allclose(wf.wave_velocity(), wf.x[:, 1], rtol=0, atol=1e-15)
    assert WaveFilter(WaveFilterConfig(peak_period_s=3.0)).wave_velocity() is None


def _lagged_speed_step(lag_s: float) -> float:
    """Largest wave motion (m) the filter sees in a hull that answers a speed step 0 -> 1 m/s through a 0.4 s lag,
    with the filter's command lag at lag_s, and no waves at all."""
    wf = WaveFilter(WaveFilterConfig(peak_period_s=3.0, command_lag_s=lag_s))
    times = np.arange(0.0, 10.0, DT)
    # The exact position of the lagged hull: u = 1 - exp(-t / 0.4) from t = 0.
    x = times - 0.4 * (1.0 - np.exp(-times / 0.4))
    xi = [0.0]
    wf.update(np.array([0.0, 0.0]), 0.0, np.zeros(2))
    for k in range(1, len(times)):
        wf.update(np.array([x[k], 0.0]), DT, np.array([1.0, 0.0]))
        xi.append(abs(wf.wave_motion[0]))
    return max(xi)


def test_the_command_lag_keeps_the_hulls_own_answer_out_of_the_wave_motion() -> None:
    # Told the hull's lag, the filter puts its answer to the command in the low-frequency position; told it moves
    # at once, it takes much of the 0.4 m the hull falls behind for wave motion, which a surge compensation would
    # then feed on.
    assert _lagged_speed_step(0.4) <= 1e-9  # the lag is integrated exactly
    assert _lagged_speed_step(0.0) >= 0.1


def _compensated(times: np.ndarray, wave_m: float, yaw: float, compensation: float, saturated: bool = False,
                 seen_last: bool = True) -> list[float]:
    """compensated_speed(1 m/s) of a predictor tracking a hull at 1 m/s along `yaw` with a wave of wave_m at the
    filter's peak along its heading, with the hull's speed lag known to the filter."""
    cfg = WaveFilterConfig(peak_period_s=3.0, command_lag_s=0.4, surge_compensation=compensation)
    predictor = PosePredictor(LossConfig(predict_horizon_s=1.0), cfg)
    heading = np.array([math.cos(yaw), math.sin(yaw)])
    out = []
    for k, t in enumerate(times):
        xy = heading * (t + wave_m * math.sin(OMEGA0 * t))
        unseen = not seen_last and k == len(times) - 1
        predictor.pose(None if unseen else np.array([xy[0], xy[1], yaw]), DT if k else 0.0)
        v = predictor.compensated_speed(1.0, -0.5, 1.5, saturated=saturated)
        predictor.commanded(1.0, 0.0)  # the hull holds 1 m/s (the wave moves it), as the filter is told
        out.append(v)
    return out


def test_surge_compensation_takes_the_predicted_wave_velocity_off_the_speed() -> None:
    # 0.1 m of wave along the heading at the filter's peak: once the filter has locked on, the command is 1 m/s
    # less 0.8 of the wave's velocity 0.5 s ahead (its amplitude 0.21 m/s), within 30 % of that amplitude.
    times = np.arange(0.0, 60.0, DT)
    late = times >= 30.0
    truth = 1.0 - 0.8 * 0.1 * OMEGA0 * np.cos(OMEGA0 * (times + 0.5))
    for yaw in (0.0, 2.0):
        v = np.array(_compensated(times, 0.1, yaw, 0.8))
        assert np.max(np.abs(v[late] - truth[late])) <= 0.3 * 0.8 * 0.1 * OMEGA0, yaw
    # Off, while the law is saturated and while the USV is unseen, the speed is the law's.
    assert set(_compensated(times, 0.1, 0.0, 0.0)) == {1.0}
    assert set(_compensated(times, 0.1, 0.0, 0.8, saturated=True)) == {1.0}
    assert _compensated(times[:600], 0.1, 0.0, 0.8, seen_last=False)[-1] == 1.0
    # Within the limits: a 1 m wave at 2 s asks for more than 1.5 m/s.
    v = _compensated(times, 1.0, 0.0, 1.0)
    assert min(v) == -0.5 and max(v) == 1.5


@pytest.mark.parametrize("kwargs, key", [({"peak_period_s": -1.0}, "peak_period_s"), ({"damping": 1.0}, "damping"),
                                         ({"wave_noise": -0.1}, "wave_noise"), ({"bias_noise": float("nan")},
                                                                                "bias_noise"),
                                         ({"measurement_noise_m": 0.0}, "measurement_noise_m"),
                                         ({"command_lag_s": -0.1}, "command_lag_s"),
                                         ({"surge_compensation": 1.5}, "surge_compensation"),
                                         ({"compensation_lead_s": float("inf")}, "compensation_lead_s")])
def test_config_errors_name_the_key(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        WaveFilterConfig(**kwargs)
    assert info.value.key == key
    with pytest.raises(ValueError):
        WaveFilter(WaveFilterConfig())  # off: nothing to build
