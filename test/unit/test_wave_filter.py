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


@pytest.mark.parametrize("kwargs, key", [({"peak_period_s": -1.0}, "peak_period_s"), ({"damping": 1.0}, "damping"),
                                         ({"wave_noise": -0.1}, "wave_noise"), ({"bias_noise": float("nan")},
                                                                                "bias_noise"),
                                         ({"measurement_noise_m": 0.0}, "measurement_noise_m")])
def test_config_errors_name_the_key(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        WaveFilterConfig(**kwargs)
    assert info.value.key == key
    with pytest.raises(ValueError):
        WaveFilter(WaveFilterConfig())  # off: nothing to build
