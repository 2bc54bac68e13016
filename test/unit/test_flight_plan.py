"""The UAV's flight plan (hawkeye_common.flight_plan): its columns are successive derivatives, its track is the same
plan vectorised, and the line is the sine without its sideways wave."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.flight_plan import FlightPlanConfig


def test_plan_columns_are_successive_derivatives() -> None:
    h, plan = 1e-4, FlightPlanConfig()
    for t in (0.0, 0.7, 2.5, 11.0):
        r0, rp, rm = plan.at(t), plan.at(t + h), plan.at(t - h)
        np.testing.assert_allclose((rp[:, :4] - rm[:, :4]) / (2 * h), r0[:, 1:], atol=1e-7)
        np.testing.assert_allclose(r0[:, 0], [t, np.sin(t)], rtol=1e-15)


def test_scaled_sine_columns_are_successive_derivatives_and_the_track_matches() -> None:
    h, a, w = 1e-4, 2.5, 0.2
    plan = FlightPlanConfig(amplitude_m=a, omega_radps=w)
    for t in (0.0, 3.1, 17.0):
        r0, rp, rm = (plan.at(s) for s in (t, t + h, t - h))
        np.testing.assert_allclose((rp[:, :4] - rm[:, :4]) / (2 * h), r0[:, 1:], atol=1e-9)
        np.testing.assert_allclose(r0[:, 0], [t, a * np.sin(w * t)], rtol=1e-15)
    times = np.array([0.0, 3.1, 17.0])
    pos, vel = plan.track(times)
    np.testing.assert_allclose(pos, [plan.at(t)[:, 0] for t in times], rtol=0, atol=1e-15)
    np.testing.assert_allclose(vel, [plan.at(t)[:, 1] for t in times], rtol=0, atol=1e-15)


def test_line_is_the_sine_without_its_sideways_wave() -> None:
    line, sine = FlightPlanConfig(kind="line"), FlightPlanConfig()
    for t in (0.0, 1.7, 12.0):
        np.testing.assert_array_equal(line.at(t), [[t, 1.0, 0.0, 0.0, 0.0], [0.0] * 5])
        np.testing.assert_array_equal(line.at(t)[0], sine.at(t)[0])
    pos, vel = line.track(np.array([0.0, 2.5]))
    np.testing.assert_array_equal(pos, [[0.0, 0.0], [2.5, 0.0]])
    np.testing.assert_array_equal(vel, [[1.0, 0.0], [1.0, 0.0]])


@pytest.mark.parametrize(("kwargs", "key"), [({"kind": "circle"}, "kind"), ({"omega_radps": 0.0}, "omega_radps"),
                                             ({"amplitude_m": float("nan")}, "amplitude_m")])
def test_config_validation_names_the_key(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        FlightPlanConfig(**kwargs)
    assert info.value.key == key
