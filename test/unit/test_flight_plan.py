"""The UAV's flight plan (hawkeye_common.flight_plan): its columns are successive derivatives, its track is the same
plan vectorised, and the line is the sine without its sideways wave."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.flight_plan import FlightPlanConfig, TrackingLawConfig, tracking_error_ahead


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


def _rk4_error(law_gains: tuple[float, float, float, float], z0: np.ndarray, t_end: float, h: float) -> np.ndarray:
    """e'''' = -r1 e - r2 e' - r3 e'' - r4 e''' integrated by classical RK4 with step h: [e, e'] at t_end."""
    r1, r2, r3, r4 = law_gains

    def rate(z: np.ndarray) -> np.ndarray:
        return np.array([z[1], z[2], z[3], -r1 * z[0] - r2 * z[1] - r3 * z[2] - r4 * z[3]])

    z = z0.astype(float)
    for _ in range(int(round(t_end / h))):
        k1 = rate(z)
        k2 = rate(z + 0.5 * h * k1)
        k3 = rate(z + 0.5 * h * k2)
        k4 = rate(z + h * k3)
        z = z + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    return z[:2]


@pytest.mark.parametrize("gains", [(0.1, 0.6, 3.0, 2.0), (0.2, 0.5, 2.5, 2.2)])
def test_tracking_error_ahead_solves_the_error_dynamics(gains: tuple[float, float, float, float]) -> None:
    law = TrackingLawConfig(*gains)
    error = np.array([[-1.3, 0.4, 0.2, -0.05], [0.6, -0.9, 0.3, 0.1]])  # x, y: e, e', e'', e'''
    tau = np.array([0.0, 0.5, 4.0, 20.0])
    e, rate = tracking_error_ahead(law, error, tau)
    assert e.shape == rate.shape == (4, 2)
    np.testing.assert_allclose(e[0], error[:, 0], atol=1e-12)
    np.testing.assert_allclose(rate[0], error[:, 1], atol=1e-12)
    for k, t in enumerate(tau[1:], start=1):
        for axis in range(2):
            np.testing.assert_allclose([e[k, axis], rate[k, axis]], _rk4_error(gains, error[axis], t, 1e-3),
                                       atol=1e-9)


def test_the_uav_flies_the_path_its_tracking_error_predicts() -> None:
    """The sim's UAV (the paper's, Eq. 9), 4 s after its start at rest: its path over the next 30 s is the plan plus
    its present error propagated, to rounding; the present offset carried forward misses it by metres."""
    from hawkeye_sim.uav import UavConfig
    from hawkeye_sim.uav_integrator import UavModel

    plan, dt = FlightPlanConfig(), 0.05
    uav = UavModel(UavConfig(), plan)
    t = 0.0
    for _ in range(80):
        uav.step(t, dt)
        t += dt
    t0, error = t, uav.state - plan.at(t)[:, :4]
    tau = np.arange(1, 601) * dt
    flown = []
    for _ in tau:
        uav.step(t, dt)
        t += dt
        flown.append(uav.position[:2].copy())
    ahead, _ = tracking_error_ahead(TrackingLawConfig(), error, tau)
    predicted = plan.track(t0 + tau)[0] + ahead
    np.testing.assert_allclose(predicted, np.array(flown), atol=1e-6)
    carried = plan.track(t0 + tau)[0] + error[:, 0]
    assert np.max(np.linalg.norm(carried - np.array(flown), axis=1)) > 1.0
