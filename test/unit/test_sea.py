"""The random sea and current (hawkeye_sim.sea) against closed forms and long-run statistics, and the drifting
unicycle step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_sim.sea import OMEGA_RANGE, RandomSea, SeaConfig, jonswap
from hawkeye_sim.usv import step_drifting_unicycle, step_unicycle

HS, TP = 0.5, 3.0
WP = 2.0 * math.pi / TP


def _m0(gamma: float) -> float:
    w = np.linspace(0.05, 40.0, 400_000)
    return float(np.trapezoid(jonswap(w, HS, TP, gamma), w))


@pytest.mark.parametrize("gamma", [1.0, 3.3, 7.0])
def test_spectrum_holds_the_energy_of_its_significant_height(gamma: float) -> None:
    # H_s = 4 sqrt(m0): DNV-RP-C205's normalising factor keeps that within about 1 % for 1 <= gamma <= 7.
    assert 4.0 * math.sqrt(_m0(gamma)) == pytest.approx(HS, rel=0.012)


def test_gamma_one_is_the_pierson_moskowitz_closed_form() -> None:
    w = np.linspace(0.3, 8.0, 500)
    pm = 5.0 / 16.0 * HS ** 2 * WP ** 4 / w ** 5 * np.exp(-1.25 * (WP / w) ** 4)
    np.testing.assert_allclose(jonswap(w, HS, TP, 1.0), pm, rtol=1e-12)
    peaked = jonswap(w, HS, TP, 3.3)
    assert abs(w[np.argmax(peaked)] - WP) < 0.02  # the peak enhancement sits at the peak frequency


def _series(sea: RandomSea, xy=(0.0, 0.0), duration_s: float = 1200.0, dt: float = 0.1):
    t = np.arange(0.0, duration_s, dt)
    eta = np.array([sea.elevation(tk, [xy])[0] for tk in t])
    d = np.array([sea.velocity_disturbance(tk, [xy])[0] for tk in t])
    return t, eta, d


def test_components_carry_the_spectrum_and_its_statistics() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", hs_m=HS, tp_s=TP, components=64, seed=3))
    assert np.all((sea.omega >= OMEGA_RANGE[0] * WP) & (sea.omega <= OMEGA_RANGE[1] * WP))
    # The components hold the spectrum's energy: 1 % lies outside their range, and a frequency drawn at random in
    # each bin makes the sum a random estimate of the integral.
    assert 0.5 * float(np.sum(sea.amplitude ** 2)) == pytest.approx(_m0(3.3), rel=0.05)
    _, eta, d = _series(sea)
    assert 4.0 * eta.std() == pytest.approx(HS, rel=0.08)
    # Amplitude 0.1 m/s is that of the equivalent regular wave: RMS |d| = 0.1 / sqrt(2), zero mean.
    assert math.sqrt(np.mean(np.sum(d ** 2, axis=1))) == pytest.approx(0.1 / math.sqrt(2.0), rel=0.08)
    np.testing.assert_allclose(d.mean(axis=0), 0.0, atol=0.01)


def test_one_regular_wave_repeats_with_its_period_and_wavelength() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", components=1, spread_rad=0.0, direction_rad=0.4,
                              velocity_amplitude_mps=0.2))
    (omega,), (k,) = sea.omega, sea.wavenumber
    assert k == pytest.approx(omega ** 2 / 9.81)  # deep-water dispersion
    period, wavelength = 2.0 * math.pi / omega, 2.0 * math.pi / k
    along = wavelength * np.array([math.cos(0.4), math.sin(0.4)])
    xy = np.array([[1.0, -2.0], [7.5, 3.0]])
    for t in (0.0, 1.3, 17.0):
        d = sea.velocity_disturbance(t, xy)
        np.testing.assert_allclose(sea.velocity_disturbance(t + period, xy), d, atol=1e-9)
        np.testing.assert_allclose(sea.velocity_disturbance(t, xy + along), d, atol=1e-9)
        # A regular wave's orbital speed is its amplitude, directed along (or against) the direction of travel.
        np.testing.assert_allclose(np.abs(d @ [math.cos(0.4), math.sin(0.4)]), 0.2 * np.abs(
            np.cos(sea._phases(t, xy)[:, 0])), atol=1e-12)
        np.testing.assert_allclose(d @ [-math.sin(0.4), math.cos(0.4)], 0.0, atol=1e-12)


def test_seed_makes_the_sea_reproducible() -> None:
    xy = np.array([[0.0, 0.0], [10.0, 5.0]])
    a, b = (RandomSea(SeaConfig(spectrum="jonswap", seed=7)) for _ in range(2))
    c = RandomSea(SeaConfig(spectrum="jonswap", seed=8))
    np.testing.assert_array_equal(a.velocity_disturbance(12.3, xy), b.velocity_disturbance(12.3, xy))
    assert not np.allclose(a.velocity_disturbance(12.3, xy), c.velocity_disturbance(12.3, xy))


def test_calm_sea_leaves_only_the_current() -> None:
    calm = RandomSea(SeaConfig())
    xy = np.array([[3.0, 4.0]])
    np.testing.assert_array_equal(calm.velocity_disturbance(5.0, xy), [[0.0, 0.0]])
    np.testing.assert_array_equal(calm.elevation(5.0, xy), [0.0])
    current = RandomSea(SeaConfig(current_mps=[0.1, -0.05], current_variation_mps=0.02, current_period_s=100.0))
    c = np.array([current.current(t) for t in np.arange(0.0, 100.0, 0.5)])
    np.testing.assert_allclose(c.mean(axis=0), [0.1, -0.05], atol=1e-12)  # the turning part averages out
    np.testing.assert_allclose(np.linalg.norm(c - [0.1, -0.05], axis=1), 0.02, rtol=1e-12)
    np.testing.assert_allclose(current.velocity_disturbance(20.0, xy), [current.current(20.0)])


@pytest.mark.parametrize("values, key", [
    ({"spectrum": "bretschneider"}, "spectrum"),
    ({"hs_m": 0.0}, "hs_m"),
    ({"gamma": 0.5}, "gamma"),
    ({"components": 0}, "components"),
    ({"current_mps": [0.1]}, "current_mps"),
    ({"velocity_amplitude_mps": -0.1}, "velocity_amplitude_mps"),
])
def test_bad_sea_config_names_the_key(values: dict, key: str) -> None:
    with pytest.raises(ConfigError) as err:
        SeaConfig(**values)
    assert err.value.key == key


def test_drifting_unicycle_adds_the_drift_to_the_exact_step() -> None:
    state = np.array([[0.0, 0.0, 0.3], [5.0, -1.0, -2.0]])
    v, w, dt = np.array([1.0, 0.5]), np.array([0.0, 2.0]), 0.05
    drift = np.array([[0.1, -0.2], [0.0, 0.3]])
    out = step_drifting_unicycle(state, v, w, dt, drift)
    np.testing.assert_allclose(out[:, :2], step_unicycle(state, v, w, dt)[:, :2] + dt * drift, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(out[:, 2], step_unicycle(state, v, w, dt)[:, 2])  # drift does not turn the hull
    with pytest.raises(ValueError, match="drift"):
        step_drifting_unicycle(state, v, w, dt, np.zeros((1, 2)))


def test_envelope_is_constant_for_one_wave_and_beats_at_the_difference_frequency_for_two() -> None:
    one = RandomSea(SeaConfig(spectrum="jonswap", components=1, spread_rad=0.0))
    xy = np.array([[0.0, 0.0], [3.0, 1.0]])
    for t in (0.0, 2.7, 9.1):
        np.testing.assert_allclose(one.envelope_squared(t, xy), one.amplitude[0] ** 2, rtol=1e-12)
    two = RandomSea(SeaConfig(spectrum="jonswap", components=2, spread_rad=0.0))
    a, psi = two.amplitude, lambda t: two._phases(t, xy)
    for t in (0.0, 1.3, 11.0):
        dpsi = psi(t)[:, 0] - psi(t)[:, 1]
        np.testing.assert_allclose(two.envelope_squared(t, xy), a[0] ** 2 + a[1] ** 2 + 2 * a[0] * a[1] * np.cos(dpsi),
                                   rtol=1e-12)


def test_drift_force_pushes_along_the_waves_in_proportion_to_the_width_across_them() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", components=1, spread_rad=0.0, direction_rad=0.3,
                              drift_coefficient=0.5))
    xy = np.zeros((2, 2))
    force = sea.drift_force(0.0, xy, np.array([0.3, 0.3 + math.pi / 2]), length_m=2.0, beam_m=1.0)
    mean = 0.5 * 1025.0 * 9.81 * 0.5 * sea.amplitude[0] ** 2  # per metre of width
    # Head seas meet the 1 m beam; beam seas the 2 m length.
    np.testing.assert_allclose(force, [[mean * math.cos(0.3), mean * math.sin(0.3)],
                                       [2 * mean * math.cos(0.3), 2 * mean * math.sin(0.3)]], rtol=1e-9)
    np.testing.assert_array_equal(RandomSea(SeaConfig()).drift_force(0.0, xy, np.zeros(2), 2.0, 1.0), 0.0)


def test_slope_is_the_gradient_of_the_elevation_and_the_grid_the_pointwise_slope() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", hs_m=HS, tp_s=TP, direction_rad=0.5, seed=4))
    rng = np.random.default_rng(2)
    xy = rng.uniform(-40.0, 90.0, (50, 2))
    h = 1e-5
    for t in (0.0, 3.3, 41.0):
        fd = np.column_stack([(sea.elevation(t, xy + d) - sea.elevation(t, xy - d)) / (2 * h)
                              for d in (np.array([h, 0.0]), np.array([0.0, h]))])
        np.testing.assert_allclose(sea.slope(t, xy), fd, atol=1e-8)
    x, y = np.linspace(20.0, 95.0, 31), np.linspace(-36.0, 36.0, 23)
    grid = sea.slope_grid(12.5, x, y)
    gx, gy = np.meshgrid(x, y)
    # Single precision in the grid product: slopes of about 0.1 to within 1e-6.
    np.testing.assert_allclose(grid.reshape(-1, 2), sea.slope(12.5, np.column_stack((gx.ravel(), gy.ravel()))),
                               atol=1e-6)
    assert sea.slope_grid(0.0, x, y).dtype == np.float32
    np.testing.assert_array_equal(RandomSea(SeaConfig()).slope_grid(1.0, x, y), 0.0)
    np.testing.assert_array_equal(RandomSea(SeaConfig()).mean_square_slope(), 0.0)


def test_mean_square_slope_is_that_of_the_surface_over_space_and_time() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", hs_m=HS, tp_s=TP, direction_rad=0.5, seed=4))
    rng = np.random.default_rng(5)
    slopes = np.concatenate([sea.slope(t, rng.uniform(-500.0, 500.0, (2000, 2))) for t in np.arange(0.0, 60.0, 3.0)])
    np.testing.assert_allclose(np.mean(slopes ** 2, axis=0), sea.mean_square_slope(), rtol=0.05)
    # Hs 0.5 m, Tp 3 s: an rms slope of about 0.1, mostly along the waves' mean direction.
    assert 0.08 < math.sqrt(sea.mean_square_slope().sum()) < 0.12


def test_orbital_acceleration_is_the_rate_of_change_of_the_orbital_velocity_at_fixed_and_moving_points() -> None:
    sea = RandomSea(SeaConfig(spectrum="jonswap", hs_m=HS, tp_s=TP, direction_rad=0.5, seed=4))
    xy = np.array([[1.0, -2.0], [7.5, 3.0], [-4.0, 0.5]])
    velocity = np.array([[1.0, 0.0], [0.0, -1.2], [0.6, 0.6]])
    h = 1e-5
    for t in (0.0, 2.7, 40.0):
        fixed = (sea.orbital_velocity(t + h, xy) - sea.orbital_velocity(t - h, xy)) / (2.0 * h)
        np.testing.assert_allclose(sea.orbital_acceleration(t, xy), fixed, atol=1e-6)
        moving = (sea.orbital_velocity(t + h, xy + h * velocity)
                  - sea.orbital_velocity(t - h, xy - h * velocity)) / (2.0 * h)
        np.testing.assert_allclose(sea.orbital_acceleration(t, xy, velocity), moving, atol=1e-6)
    calm = RandomSea(SeaConfig())
    np.testing.assert_array_equal(calm.orbital_acceleration(1.0, xy, velocity), np.zeros((3, 2)))
