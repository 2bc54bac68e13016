"""The 3-DOF Fossen USV model (hawkeye_sim.fossen): structure of M, C, D, thrust allocation, and steady states
against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
from hawkeye_sim.sea import RandomSea, SeaConfig

CFG = FossenUsvConfig()


def _run(usvs: FossenUsvs, pose: np.ndarray, v: float, w: float, seconds: float, water=None) -> np.ndarray:
    n = len(pose)
    for _ in range(int(round(seconds / 0.05))):
        pose = usvs.step(pose, np.full(n, v), np.full(n, w), 0.05, water)
    return pose


def test_otter_parameters() -> None:
    assert CFG.mass_kg == 80.0
    m11, m22, m33 = np.diag(CFG.inertia_matrix)
    assert m22 == pytest.approx(2.5 * 80.0) and m33 == pytest.approx(2.7 * 80.0 * 0.25)
    assert 80.0 < m11 < 95.0  # a few kg of added mass in surge
    # Full thrust ahead on both propellers balances the surge damping at the top speed of 6 knots.
    assert 2 * CFG.thrust_ahead_max_n == pytest.approx(CFG.linear_damping[0] * 6 * 0.5144)
    np.testing.assert_allclose(CFG.linear_damping[1:], [m22, m33])  # time constants of 1 s


def test_coriolis_does_no_work_and_damping_dissipates() -> None:
    usvs = FossenUsvs(CFG, 50)
    nu = np.random.default_rng(0).normal(0.0, 1.0, (50, 3))
    np.testing.assert_allclose(np.sum(nu * usvs.coriolis(nu), axis=1), 0.0, atol=1e-9)
    assert np.all(np.sum(nu * usvs.damping(nu), axis=1) > 0.0)


def test_thrusts_make_surge_force_and_yaw_moment() -> None:
    usvs = FossenUsvs(CFG, 2)
    tau = usvs.generalized_force(np.array([[50.0, 50.0], [10.0, 30.0]]))
    np.testing.assert_allclose(tau, [[100.0, 0.0, 0.0], [40.0, 0.0, 0.395 * 20.0]])  # right pushes: turns left


def test_straight_run_settles_at_the_commanded_speed() -> None:
    usvs = FossenUsvs(CFG, 1)
    pose = _run(usvs, np.zeros((1, 3)), 1.5, 0.0, 10.0)
    np.testing.assert_allclose(usvs.nu[0], [1.5, 0.0, 0.0], atol=1e-6)  # the damping feed-forward is exact
    assert pose[0, 1] == pytest.approx(0.0, abs=1e-9) and pose[0, 2] == pytest.approx(0.0, abs=1e-12)
    assert 12.0 < pose[0, 0] < 15.0  # about 1.5 m/s for 10 s, less the start


@pytest.mark.slow
def test_full_thrust_reaches_the_top_speed() -> None:
    usvs = FossenUsvs(CFG, 1)
    _run(usvs, np.zeros((1, 3)), 10.0, 0.0, 60.0)  # more than it can do: both propellers saturate
    np.testing.assert_allclose(usvs.thrust[0], CFG.thrust_ahead_max_n, rtol=1e-6)
    assert usvs.nu[0, 0] == pytest.approx(CFG.top_speed_mps, rel=1e-4)


def test_turn_rate_is_limited_by_the_propellers() -> None:
    usvs = FossenUsvs(CFG, 1)
    _run(usvs, np.zeros((1, 3)), 0.0, 10.0, 20.0)  # a 10 rad/s demand in place: both propellers at their limits
    np.testing.assert_allclose(usvs.thrust[0], [-CFG.thrust_astern_max_n, CFG.thrust_ahead_max_n], rtol=1e-6)
    # Steady yaw: arm (T_ahead + T_astern) = -N_r (1 + k r) r, with the surge force T_ahead - T_astern moving it.
    moment = CFG.propeller_arm_m * (CFG.thrust_ahead_max_n + CFG.thrust_astern_max_n)
    d, k = CFG.linear_damping[2], CFG.yaw_damping_quadratic
    r_max = (-d + math.sqrt(d * d + 4.0 * d * k * moment)) / (2.0 * d * k)
    assert usvs.nu[0, 2] == pytest.approx(r_max, rel=0.05)  # the surge-sway coupling moves it slightly
    assert 0.2 < r_max < 0.5  # about 20 deg/s: a real hull turns far slower than the paper's 10 rad/s limit


@pytest.mark.slow
def test_a_hull_without_sway_force_drifts_with_the_water() -> None:
    usvs = FossenUsvs(CFG, 1)
    pose = np.array([[0.0, 0.0, math.pi / 2]])  # facing +y; the current runs along +x, across the hull
    water = np.array([[0.2, 0.0]])
    start = _run(usvs, pose, 0.0, 0.0, 30.0, water)
    end = _run(usvs, start, 0.0, 0.0, 10.0, water)
    np.testing.assert_allclose((end - start)[0, :2] / 10.0, [0.2, 0.0], atol=2e-3)
    np.testing.assert_allclose(usvs.nu[0], [0.0, -0.2, 0.0], atol=2e-3)  # sway to the right at the water's speed


def test_bad_config_names_the_key() -> None:
    with pytest.raises(ConfigError) as err:
        FossenUsvConfig(substeps=0)
    assert err.value.key == "substeps"
    with pytest.raises(ConfigError) as err:
        FossenUsvConfig(thrust_astern_max_n=-1.0)
    assert err.value.key == "thrust_astern_max_n"


@pytest.mark.slow
def test_a_steady_force_pushes_the_hull_to_the_speed_where_damping_balances_it() -> None:
    usvs = FossenUsvs(CFG, 1)
    pose = np.array([[0.0, 0.0, 0.0]])
    force = np.array([[0.0, 20.0]])  # 20 N to the north, across the hull: sway only, no thruster can resist
    start = _run_force(usvs, pose, force, 30.0)
    d_lin, d_quad = CFG.linear_damping[1], usvs.sway_quadratic
    v_eq = (-d_lin + math.sqrt(d_lin ** 2 + 4 * d_quad * 20.0)) / (2 * d_quad)  # D_v v + D_vv v^2 = 20 N
    assert usvs.nu[0, 1] == pytest.approx(v_eq, rel=1e-3)
    assert start[0, 1] > 0.0


def _run_force(usvs: FossenUsvs, pose: np.ndarray, force: np.ndarray, seconds: float) -> np.ndarray:
    for _ in range(int(round(seconds / 0.05))):
        pose = usvs.step(pose, np.zeros(1), np.zeros(1), 0.05, None, force)
    return pose


@pytest.mark.slow
def test_a_hull_without_sway_force_rides_the_orbital_motion_of_a_beam_sea_in_full() -> None:
    """A small body in long waves moves with the water (the long-wave limit of its first-order wave force): a hull
    across a regular wave, propellers idle, sways with the water's orbital velocity. On damping alone it would lag
    and take under half of it."""
    sea = RandomSea(SeaConfig(spectrum="jonswap", hs_m=0.3, tp_s=3.0, components=1, spread_rad=0.0,
                              direction_rad=math.pi / 2, drift_coefficient=0.0))
    amplitude = float(sea.amplitude[0] * sea.omega[0])
    for wave_force in (True, False):
        usvs = FossenUsvs(CFG, 1)
        pose = np.array([[0.0, 0.0, 0.0]])  # facing +x, the wave travels along +y: pure sway
        sway, water = [], []
        for k in range(int(round(30.0 / 0.05))):
            if wave_force:
                pose = usvs.step_in_sea(sea, k * 0.05, pose, np.zeros(1), np.zeros(1), 0.05)
            else:
                mid = (k + 0.5) * 0.05
                pose = usvs.step(pose, np.zeros(1), np.zeros(1), 0.05, sea.water_velocity(mid, pose[:, :2]))
            if k * 0.05 >= 15.0:
                sway.append(usvs.nu[0, 1])
                water.append(sea.orbital_velocity((k + 1) * 0.05, pose[:, :2])[0, 1])
        if wave_force:
            assert np.max(np.abs(sway)) == pytest.approx(amplitude, rel=0.03)
            np.testing.assert_allclose(sway, water, atol=0.05 * amplitude)
        else:  # the linear damping's lag alone: 1 / sqrt(1 + (omega T_v)^2) = 0.43; the quadratic one adds to it
            assert np.max(np.abs(sway)) < 0.43 * amplitude
