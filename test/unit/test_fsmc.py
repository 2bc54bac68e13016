"""Unit tests for hawkeye_control.fsmc (fuzzy adaptive terminal sliding-mode controller, Eq. 26-35)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.usv import UsvLimits
from hawkeye_control.fsmc import FsmcConfig, FuzzySlidingModeController, sgn_pow


def _t_matrix(theta: float, l: float) -> np.ndarray:
    """T of Eq. 7: world velocity of the point l ahead of the hull from (v, w)."""
    return np.array([[math.cos(theta), -l * math.sin(theta)], [math.sin(theta), l * math.cos(theta)]])


def _f_e(e: np.ndarray, cfg: FsmcConfig) -> np.ndarray:
    """lambda1 |E|^(1+1/delta) sign E + lambda2 |E|^(1-1/delta) sign E, written per element."""
    out = []
    for x in e:
        s = 0.0 if x == 0.0 else math.copysign(1.0, x)
        out.append(cfg.lambda1 * s * abs(x) ** (1 + 1 / cfg.delta) + cfg.lambda2 * s * abs(x) ** (1 - 1 / cfg.delta))
    return np.array(out)


# --- sgn_pow ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("sigma", [1.0 + 1.0 / 3.0, 1.0 - 1.0 / 3.0, 0.5, 1.0, 2.5])
def test_sgn_pow_matches_signed_power(sigma: float) -> None:
    x = np.array([-7.3, -1.0, -0.2, -1e-9, 0.0, 1e-9, 0.2, 1.0, 7.3])
    expected = np.array([0.0 if v == 0.0 else math.copysign(abs(v) ** sigma, v) for v in x])
    out = sgn_pow(x, sigma)
    np.testing.assert_allclose(out, expected, rtol=1e-14, atol=0)
    assert out[4] == 0.0  # sgn(0) = 0 even for sigma < 1 (no NaN, no 0^sigma surprise)
    np.testing.assert_array_equal(sgn_pow(-x, sigma), -out)  # odd function


def test_sgn_pow_keeps_sign_and_is_finite_near_zero() -> None:
    x = np.array([-1e-300, 1e-300, -0.0])
    out = sgn_pow(x, 2.0 / 3.0)
    assert np.all(np.isfinite(out))
    assert out[0] < 0.0 < out[1] and out[2] == 0.0


# --- configuration ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"delta": 1.0}, "delta"),
        ({"delta": 0.5}, "delta"),
        ({"r0": 6.0}, "r0"),  # above r_max = 5
        ({"r0": 0.05}, "r0"),  # below r_min = 0.1
        ({"r_min": 2.0, "r0": 1.0}, "r0"),
        ({"pi0": 6.0}, "pi0"),
        ({"pi0": 0.01}, "pi0"),  # below pi_min = 0.05
        ({"lambda1": 0.0}, "lambda1"),
        ({"lambda2": -1.0}, "lambda2"),
        ({"alpha": 0.0}, "alpha"),
        ({"omega": -5.0}, "omega"),
        ({"s_deadzone_m": -0.01}, "s_deadzone_m"),
    ],
)
def test_config_validation_names_the_key(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        FsmcConfig(**kwargs)
    assert info.value.key == key
    assert f"'{key}'" in str(info.value)


def test_config_defaults_are_valid() -> None:
    cfg = FsmcConfig()
    assert cfg.delta > 1.0 and cfg.r_min <= cfg.r0 <= cfg.r_max and cfg.pi_min <= cfg.pi0 <= cfg.pi_max


# --- geometry ---------------------------------------------------------------------------------------------------
def test_control_point_is_lookahead_ahead_along_heading() -> None:
    rng = np.random.default_rng(11)
    for l in (0.3, 1.0, 2.5):
        ctl = FuzzySlidingModeController(FsmcConfig(), lookahead_m=l)
        for _ in range(20):
            pose = np.array([*rng.uniform(-50, 50, 2), rng.uniform(-math.pi, math.pi)])
            cp = ctl.control_point(pose)
            np.testing.assert_allclose(cp, [pose[0] + l * math.cos(pose[2]), pose[1] + l * math.sin(pose[2])],
                                       rtol=0, atol=1e-12)
            assert math.hypot(*(cp - pose[:2])) == pytest.approx(l, abs=1e-12)


def test_error_is_taken_at_the_control_point() -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg, lookahead_m=0.7)
    pose = np.array([2.0, -1.0, 2.0])
    ref = np.array([1.5, 0.2])
    out = ctl.step(0.05, pose, ref, np.zeros(2))
    np.testing.assert_allclose(out.E, [2.0 + 0.7 * math.cos(2.0) - 1.5, -1.0 + 0.7 * math.sin(2.0) - 0.2],
                               rtol=0, atol=1e-12)


# --- command ----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("theta", [0.0, 0.9, -2.4, math.pi])
@pytest.mark.parametrize("speed", [0.0, 0.4, 1.2])
def test_at_reference_command_is_feedforward(theta: float, speed: float) -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg, lookahead_m=0.3)
    pose = np.array([4.0, -3.0, theta])
    ref_point = np.array([4.0 + 0.3 * math.cos(theta), -3.0 + 0.3 * math.sin(theta)])
    u_ff = speed * np.array([math.cos(theta), math.sin(theta)])
    out = ctl.step(0.05, pose, ref_point, u_ff)
    np.testing.assert_allclose(out.E, 0.0, atol=1e-15)
    v_w = np.linalg.solve(_t_matrix(theta, 0.3), u_ff)  # T^-1 of the feed-forward
    np.testing.assert_allclose([out.v, out.w], v_w, rtol=0, atol=1e-12)
    assert out.v == pytest.approx(speed, abs=1e-12) and out.w == pytest.approx(0.0, abs=1e-12)
    assert not out.saturated


def test_unsaturated_command_realises_eq35_through_t() -> None:
    # terminal_step_fraction 0: the paper's terminal term, unlimited
    cfg = FsmcConfig(lambda1=1.0, lambda2=3.0, r0=2.0, pi0=1.0, terminal_step_fraction=0.0)
    ctl = FuzzySlidingModeController(cfg, lookahead_m=0.5)
    theta = 0.6
    pose = np.array([1.0, 2.0, theta])
    e = np.array([0.01, -0.02])
    ref_point = ctl.control_point(pose) - e
    u_ff = np.array([0.5, 0.4])
    out = ctl.step(0.05, pose, ref_point, u_ff)
    assert not out.saturated
    s = e  # integral starts at zero
    u = u_ff - _f_e(e, cfg) - cfg.r0 * np.clip(s, -1, 1) - cfg.pi0 * s  # Eq. 35
    np.testing.assert_allclose(_t_matrix(theta, 0.5) @ [out.v, out.w], u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(out.S, s, rtol=0, atol=1e-15)


@pytest.mark.parametrize("theta", [0.0, 0.8, -1.1])
def test_speed_limit_keeps_demanded_direction(theta: float) -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg, lookahead_m=1.0)
    pose = np.array([0.0, 0.0, theta])
    # Reference 12 m ahead and 3 m to the left of the heading: demand points forward-left, |u| >> v_max.
    c, s = math.cos(theta), math.sin(theta)
    e = -(12.0 * np.array([c, s]) + 3.0 * np.array([-s, c]))
    ref_point = ctl.control_point(pose) - e
    u_ff = np.array([0.3, 0.1])
    demand = u_ff - _f_e(e, cfg) - cfg.r0 * np.clip(e, -1, 1) - cfg.pi0 * e
    out = ctl.step(0.05, pose, ref_point, u_ff)
    assert out.saturated
    u_out = _t_matrix(theta, ctl.lookahead_m) @ [out.v, out.w]  # world velocity of the control point
    assert math.hypot(*u_out) == pytest.approx(ctl.limits.v_max_mps, rel=1e-12)
    np.testing.assert_allclose(u_out / np.linalg.norm(u_out), demand / np.linalg.norm(demand), rtol=0, atol=1e-12)


def test_reference_behind_gives_zero_speed_not_reverse() -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg)
    pose = np.array([0.0, 0.0, 0.0])
    out = ctl.step(0.05, pose, np.array([-5.0, 0.0]), np.zeros(2))
    assert out.v == ctl.limits.v_min_mps == 0.0
    assert out.saturated


def test_reference_just_behind_backs_up_when_reverse_is_allowed() -> None:
    # A hull that may back up (v_min < 0) corrects a small overshoot astern instead of turning round.
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg, UsvLimits(v_min_mps=-0.5), lookahead_m=1.0)
    pose = np.array([0.0, 0.0, 0.0])
    out = ctl.step(0.05, pose, np.array([0.9, 0.0]), np.zeros(2))  # control point 0.1 m ahead of its reference
    assert -0.5 <= out.v < 0.0
    assert out.w == pytest.approx(0.0, abs=1e-12)


def test_limits_hold_for_random_inputs() -> None:
    rng = np.random.default_rng(2024)
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg, UsvLimits(w_max_radps=0.8, v_max_mps=1.5), lookahead_m=0.3)
    hit_w = hit_v0 = 0
    for _ in range(2000):
        pose = np.array([*rng.normal(scale=3.0, size=2), rng.uniform(-math.pi, math.pi)])
        ref = rng.normal(scale=3.0, size=2)
        vel = rng.normal(scale=1.0, size=2)
        out = ctl.step(0.05, pose, ref, vel)
        assert ctl.limits.v_min_mps <= out.v <= ctl.limits.v_max_mps
        assert abs(out.w) <= ctl.limits.w_max_radps
        hit_w += abs(out.w) == ctl.limits.w_max_radps
        hit_v0 += out.v == 0.0
    assert hit_w > 0 and hit_v0 > 0  # both clips were exercised


# --- anti-windup and adaptation -----------------------------------------------------------------------------------
def test_saturated_step_freezes_integral_and_gains() -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg)
    ctl.integral = np.array([0.02, -0.01])
    ctl.R = np.array([1.3, 0.7])
    ctl.Pi = np.array([0.6, 0.9])
    before = (ctl.integral.copy(), ctl.R.copy(), ctl.Pi.copy())
    out = ctl.step(0.05, np.array([0.0, 0.0, 0.0]), np.array([15.0, 4.0]), np.zeros(2))
    assert out.saturated
    np.testing.assert_array_equal(ctl.integral, before[0])
    np.testing.assert_array_equal(ctl.R, before[1])
    np.testing.assert_array_equal(ctl.Pi, before[2])


def test_unsaturated_step_advances_integral_and_gains() -> None:
    cfg = FsmcConfig(omega=20.0)
    ctl = FuzzySlidingModeController(cfg, lookahead_m=0.3)
    dt = 0.05
    pose = np.array([1.0, 1.0, 0.0])
    e = np.array([0.05, -0.03])
    out = ctl.step(dt, pose, ctl.control_point(pose) - e, np.array([0.8, 0.0]))
    assert not out.saturated
    np.testing.assert_allclose(out.R, cfg.r0)  # the output reports the gains used in this step
    np.testing.assert_allclose(ctl.integral, dt * _f_e(e, cfg), rtol=1e-12)
    s = e
    np.testing.assert_allclose(ctl.R, cfg.r0 + dt * np.clip(s, -1, 1) * s / cfg.alpha, rtol=1e-12)
    np.testing.assert_allclose(ctl.Pi, cfg.pi0 + dt * s * s / cfg.omega, rtol=1e-12)
    assert np.all(ctl.R != cfg.r0) and np.all(ctl.Pi != cfg.pi0)
    # The next step's surface includes the integral.
    out2 = ctl.step(dt, pose, ctl.control_point(pose) - e, np.array([0.8, 0.0]))
    np.testing.assert_allclose(out2.S, e + dt * _f_e(e, cfg), rtol=1e-12)


def test_zero_dt_does_not_advance_state() -> None:
    ctl = FuzzySlidingModeController(FsmcConfig())
    pose = np.array([0.0, 0.0, 0.0])
    out = ctl.step(0.0, pose, ctl.control_point(pose) - np.array([-0.02, 0.02]), np.zeros(2))
    assert not out.saturated
    np.testing.assert_array_equal(ctl.integral, 0.0)
    np.testing.assert_array_equal(ctl.R, FsmcConfig().r0)


def test_deadzone_blocks_adaptation_not_integral() -> None:
    cfg = FsmcConfig(s_deadzone_m=0.1)
    ctl = FuzzySlidingModeController(cfg, UsvLimits(v_max_mps=10.0, w_max_radps=100.0))  # limits far: no saturation
    pose = np.array([0.0, 0.0, 0.0])
    e = np.array([0.05, 0.2])  # x inside the dead zone, y outside
    out = ctl.step(0.05, pose, ctl.control_point(pose) - e, np.array([1.0, 0.0]))
    assert not out.saturated
    assert ctl.R[0] == cfg.r0 and ctl.Pi[0] == cfg.pi0
    assert ctl.R[1] > cfg.r0 and ctl.Pi[1] > cfg.pi0
    assert np.all(ctl.integral != 0.0)


def test_adapted_gains_stay_within_bounds() -> None:
    # Huge limits so that no step saturates and the adaptation runs every step with a growing |S|.
    cfg = FsmcConfig(omega=5.0, alpha=0.5, r_max=3.0, pi_max=2.0)
    ctl = FuzzySlidingModeController(cfg, UsvLimits(v_max_mps=1e9, w_max_radps=1e9))
    pose = np.array([0.0, 0.0, 0.0])
    e = np.array([-4.0, 2.5])  # reference ahead: v stays positive
    s_max = 0.0
    for _ in range(2000):
        out = ctl.step(0.1, pose, ctl.control_point(pose) - e, np.zeros(2))
        assert not out.saturated
        assert np.all((cfg.r_min <= ctl.R) & (ctl.R <= cfg.r_max))
        assert np.all((cfg.pi_min <= ctl.Pi) & (ctl.Pi <= cfg.pi_max))
        s_max = max(s_max, float(np.max(np.abs(out.S))))
    assert s_max > 100.0
    np.testing.assert_array_equal(ctl.R, cfg.r_max)  # the projection was active
    np.testing.assert_array_equal(ctl.Pi, cfg.pi_max)


def test_reset_restores_initial_state() -> None:
    cfg = FsmcConfig()
    ctl = FuzzySlidingModeController(cfg)
    pose = np.array([0.0, 0.0, 0.0])
    ctl.step(0.05, pose, ctl.control_point(pose) - np.array([0.1, 0.1]), np.array([1.0, 0.0]))
    ctl.reset()
    np.testing.assert_array_equal(ctl.integral, 0.0)
    np.testing.assert_array_equal(ctl.R, cfg.r0)
    np.testing.assert_array_equal(ctl.Pi, cfg.pi0)


def test_terminal_term_never_asks_for_more_than_the_error_within_one_step() -> None:
    pose = np.array([0.0, 0.0, 0.0])
    for fraction, dt in ((1.0, 0.05), (0.5, 0.05), (0.0, 0.05), (1.0, 0.0)):
        cfg = FsmcConfig(lambda1=1.0, lambda2=3.0, r0=0.1, r_min=0.1, pi0=0.05, pi_min=0.05,
                         terminal_step_fraction=fraction)
        ctl = FuzzySlidingModeController(cfg)
        e = np.array([1e-4, -2e-4])  # tiny: 3 |E|^(2/3) far exceeds |E| / dt
        ref_point = ctl.control_point(pose) - e
        out = ctl.step(dt, pose, ref_point, np.array([0.5, 0.0]))
        terminal = 3.0 * np.sign(e) * np.abs(e) ** (2.0 / 3.0)
        if fraction > 0.0 and dt > 0.0:
            terminal = np.sign(e) * np.minimum(np.abs(terminal), fraction * np.abs(e) / dt)
        f_e = 1.0 * np.sign(e) * np.abs(e) ** (4.0 / 3.0) + terminal
        u = np.array([0.5, 0.0]) - f_e - 0.1 * e - 0.05 * e  # S = E at the first step
        np.testing.assert_allclose([out.v, out.w * ctl.lookahead_m], u, rtol=1e-12, atol=1e-15)
