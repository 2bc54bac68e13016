"""Unit tests for the Eq. 9 quadruple integrator under the r1..r4 tracking law (hawkeye_sim.uav, .uav_integrator)."""

from __future__ import annotations

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_sim.uav import UavConfig, tracking_law
from hawkeye_sim.uav_integrator import UavModel

CFG = UavConfig()
PLAN = FlightPlanConfig()


def _error_propagator(cfg: UavConfig, t: float) -> np.ndarray:
    """exp(A t) of the error dynamics e'''' = -r4 e''' - r3 e'' - r2 e' - r1 e, via eigen-decomposition."""
    a = np.zeros((4, 4))
    a[0, 1] = a[1, 2] = a[2, 3] = 1.0
    a[3] = [-cfg.r1, -cfg.r2, -cfg.r3, -cfg.r4]
    lam, vec = np.linalg.eig(a)
    return (vec @ np.diag(np.exp(lam * t)) @ np.linalg.inv(vec)).real


def _run(model: UavModel, t_end: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    ts, states = [0.0], [model.state]
    for k in range(round(t_end / dt)):
        model.step(k * dt, dt)
        ts.append((k + 1) * dt)
        states.append(model.state)
    return np.array(ts), np.array(states)


def test_tracking_law_formula() -> None:
    rng = np.random.default_rng(4)
    x, r = rng.normal(size=(2, 4)), rng.normal(size=(2, 5))
    cfg = UavConfig(r1=0.2, r2=0.5, r3=2.5, r4=2.2)
    gains = [0.2, 0.5, 2.5, 2.2]  # r1..r4 multiply the p, v, a, j errors
    expected = [r[i, 4] - sum(gains[k] * (x[i, k] - r[i, k]) for k in range(4)) for i in range(2)]
    np.testing.assert_allclose(tracking_law(x, r, cfg), expected, rtol=1e-13)


def test_a_step_is_the_closed_loop_under_the_tracking_law() -> None:
    """The exact step against a fine RK4 of x' = [v, a, j, u], u = tracking_law(x, plan(t)), over one sim step."""
    from hawkeye_sim.uav import rk4

    model = UavModel(CFG, PLAN)
    for k in range(40):  # into the transient, where every state is far from the plan's
        model.step(0.05 * k, 0.05)
    t, x0 = 2.0, model.state

    def rate(t: float, x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[:, 1:], tracking_law(x, PLAN.at(t), CFG)[:, None]], axis=1)

    model.step(t, 0.05)
    np.testing.assert_allclose(model.state, rk4(rate, t, 0.05, x0, 200), rtol=0, atol=1e-12)


def test_closed_loop_error_matches_analytic_solution() -> None:
    model = UavModel(CFG, PLAN)
    ts, states = _run(model, 20.0, 0.1)
    e0 = states[0] - PLAN.at(0.0)[:, :4]
    np.testing.assert_allclose(e0, [[0.0, -1.0, 0.0, 0.0], [0.0, -1.0, 0.0, 1.0]])  # starts at rest at (0, 0)
    for k in (10, 50, 100, 200):
        err = states[k] - PLAN.at(ts[k])[:, :4]
        expected = (_error_propagator(CFG, ts[k]) @ e0.T).T
        np.testing.assert_allclose(err, expected, rtol=0, atol=1e-7)


def test_tracks_sine_reference_after_transient() -> None:
    # With the paper's gains the slowest pole pair is -0.102 +/- 0.168j, so the lag from rest (peak 3.2 m near
    # 6 s) needs about 86 s to settle within 1e-3 m; check 90-100 s.
    model = UavModel(CFG, PLAN)
    ts, states = _run(model, 100.0, 0.2)
    late = ts >= 90.0
    pos_err = np.array([s[:, 0] - PLAN.at(t)[:, 0] for t, s in zip(ts[late], states[late])])
    assert np.max(np.abs(pos_err)) < 1e-3
    early = np.array([s[:, 0] - PLAN.at(t)[:, 0] for t, s in zip(ts, states)])
    assert np.max(np.abs(early)) > 1.0  # the transient is real, so the late check means something


def test_state_accessors_altitude_and_attitude_signs() -> None:
    cfg = UavConfig(start_xy=[-30.0, -30.0], altitude_m=25.0)
    model = UavModel(cfg, PLAN)
    np.testing.assert_allclose(model.position, [-30.0, -30.0, 25.0])
    np.testing.assert_allclose(model.attitude, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(model.velocity, [0.0, 0.0, 0.0])
    dt = 0.01
    for k in range(50):
        model.step(k * dt, dt)
    x = model.state
    # Starting 30 m south-west of the reference, the UAV first accelerates toward +x and +y.
    assert x[0, 2] > 0 and x[1, 2] > 0
    g = G_MPS2
    np.testing.assert_allclose(model.acceleration, [x[0, 2], x[1, 2], 0.0])
    roll, pitch, yaw = model.attitude
    assert pitch > 0  # REP-103: nose down accelerates +x
    assert roll < 0  # tilting toward +y is a negative roll about +x
    np.testing.assert_allclose([roll, pitch, yaw], [-x[1, 2] / g, x[0, 2] / g, 0.0], rtol=1e-15)
    assert model.position[2] == 25.0


def test_angular_velocity_is_attitude_rate() -> None:
    model = UavModel(CFG, PLAN)
    model.step(0.0, 2.0)
    dt = 1e-3
    att_prev = model.attitude
    model.step(2.0, dt)
    rate = model.angular_velocity
    model.step(2.0 + dt, dt)
    att_next = model.attitude
    np.testing.assert_allclose(rate, (att_next - att_prev) / (2 * dt), atol=1e-6)
    assert np.linalg.norm(rate[:2]) > 1e-3
    assert rate[2] == 0.0


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"r2": 7.0}, "r2"),  # r4 r3 = 6 <= r2
        ({"r1": 1.0}, "r1"),  # r4 r3 r2 = 3.6 <= r2^2 + r4^2 r1 = 4.36
        ({"r3": -1.0}, "r3"),
        ({"altitude_m": 0.0}, "altitude_m"),
        ({"start_xy": [1.0]}, "start_xy"),
    ],
)
def test_config_validation(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        UavConfig(**kwargs)
    assert info.value.key == key


def test_non_hurwitz_gains_really_are_unstable() -> None:
    for r1, r2 in ((1.0, 0.6), (0.1, 7.0)):
        roots = np.roots([1.0, 2.0, 3.0, r2, r1])
        assert np.max(roots.real) >= 0.0
    assert np.max(np.roots([1.0, 2.0, 3.0, 0.6, 0.1]).real) < 0.0


def test_step_argument_errors() -> None:
    model = UavModel(CFG, PLAN)
    with pytest.raises(ValueError, match="dt"):
        model.step(0.0, 0.0)
    with pytest.raises(ValueError, match="state"):
        tracking_law(np.zeros((2, 3)), np.zeros((2, 5)), CFG)
