"""Unit tests for the rigid-body UAV of Eq. (8) (hawkeye_sim.uav_rigid_body.RigidBodyUav and its pure parts),
against analytic solutions, finite differences and the Eq. (9) chain of integrators."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.constants import G_MPS2
from hawkeye_common.flight_plan import FlightPlanConfig
from hawkeye_common.rotations import rotation_zyx
from hawkeye_sim.plant import make_uav
from hawkeye_sim.uav import UavConfig, allocation_matrix
from hawkeye_sim.uav_controller import attitude_for_force, mix
from hawkeye_sim.uav_integrator import UavModel
from hawkeye_sim.uav_rigid_body import RigidBodyUav, body_rate_matrix, euler_rate_matrix, rigid_body_rates

CFG = UavConfig(model="rigid_body")
PLAN = FlightPlanConfig()
M, G = CFG.mass_kg, G_MPS2
HOVER = np.array([1.0, -2.0, 30.0] + [0.0] * 9)


def _integrate(x0: np.ndarray, inputs: Callable[[float, np.ndarray], tuple[float, np.ndarray]], t_end: float,
               h: float, cfg: UavConfig = CFG) -> np.ndarray:
    """Open-loop RK4 of rigid_body_rates from x0 (12,) to t_end with (thrust, torque) = inputs(t, x)."""
    def f(t: float, x: np.ndarray) -> np.ndarray:
        thrust, torque = inputs(t, x)
        return rigid_body_rates(x, thrust, torque, cfg)

    x = np.asarray(x0, float)
    for k in range(round(t_end / h)):
        t = k * h
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


def _fly(cfg: UavConfig, t_end: float, dt: float, substeps: int) -> tuple[np.ndarray, list[RigidBodyUav], np.ndarray]:
    """Closed-loop run of RigidBodyUav and UavModel side by side: times, the rigid body's samples of
    (position (3), attitude (3), a_c (2)) and the integrator model's positions (K, 3)."""
    rb, im = RigidBodyUav(cfg, PLAN), UavModel(cfg, PLAN)
    ts, rows, ideal = [], [], []
    for k in range(round(t_end / dt)):
        rb.step(k * dt, dt, substeps)
        im.step(k * dt, dt)
        x = rb.full_state
        ts.append((k + 1) * dt)
        rows.append(np.concatenate([x[0:3], x[6:9], x[12:14], rb.rotor_thrusts]))
        ideal.append(im.position)
    return np.array(ts), np.array(rows), np.array(ideal)


def test_rotation_and_euler_rate_matrices() -> None:
    roll, pitch, yaw = 0.3, -0.2, 1.1
    r = rotation_zyx(roll, pitch, yaw)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    ry = np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
    rx = np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    np.testing.assert_allclose(r, rz @ ry @ rx, atol=1e-15)
    np.testing.assert_allclose(euler_rate_matrix(roll, pitch) @ body_rate_matrix(roll, pitch), np.eye(3), atol=1e-15)
    # omega_body from the time derivative of R: skew(omega) = R^T R_dot, for a random Euler-angle rate.
    rates, h = np.array([0.4, -0.7, 0.2]), 1e-6
    eta = np.array([roll, pitch, yaw])
    r_dot = (rotation_zyx(*(eta + h * rates)) - rotation_zyx(*(eta - h * rates))) / (2 * h)
    skew = r.T @ r_dot
    np.testing.assert_allclose([skew[2, 1], skew[0, 2], skew[1, 0]], body_rate_matrix(roll, pitch) @ rates,
                               atol=1e-8)


def test_hover_is_an_equilibrium() -> None:
    np.testing.assert_allclose(rigid_body_rates(HOVER, M * G, np.zeros(3), CFG), np.zeros(12), atol=1e-15)
    rotors = mix(M * G, np.zeros(3), CFG)
    np.testing.assert_allclose(rotors, [M * G / 4] * 4, rtol=1e-15)
    np.testing.assert_allclose(allocation_matrix(CFG) @ rotors, [M * G, 0, 0, 0], atol=1e-14)
    x = _integrate(HOVER, lambda t, x: (M * G, np.zeros(3)), 10.0, 0.01)
    np.testing.assert_allclose(x, HOVER, atol=1e-12)


def test_free_fall_and_drag_reach_the_analytic_terminal_velocity() -> None:
    # No thrust, a 3 m/s start eastwards: v_z(t) = -(m g / K_z)(1 - exp(-K_z t / m)), v_x(t) = 3 exp(-K_x t / m).
    k_x, _, k_z = CFG.linear_drag_nspm
    x0 = HOVER.copy()
    x0[3] = 3.0
    for t in (2.0, 10.0, 60.0):
        x = _integrate(x0, lambda t, x: (0.0, np.zeros(3)), t, 0.05)
        np.testing.assert_allclose(x[5], -(M * G / k_z) * (1 - math.exp(-k_z * t / M)), rtol=1e-9)
        np.testing.assert_allclose(x[3], 3.0 * math.exp(-k_x * t / M), rtol=1e-9)
        np.testing.assert_allclose(x[6:12], 0.0, atol=1e-15)
    assert x[5] < -0.99 * M * G / k_z  # 81.6 m/s: after 60 s (7 time constants) it is at the terminal velocity


def test_roll_torque_step_matches_the_analytic_response_with_drag() -> None:
    # Pure roll: I_x p_dot = tau - K_phi p, so p = tau/K (1 - e^(-K t/I)), phi = tau/K (t - I/K (1 - e^(-K t/I))).
    tau = 0.02
    i_x, k_phi = CFG.inertia_kgm2[0], CFG.angular_drag_nmsprad[0]
    for t in (0.5, 2.0, 5.0):
        x = _integrate(HOVER, lambda t, x: (M * G, np.array([tau, 0.0, 0.0])), t, 1e-3)
        decay = 1 - math.exp(-k_phi * t / i_x)
        np.testing.assert_allclose(x[9], tau / k_phi * decay, rtol=1e-9)
        np.testing.assert_allclose(x[6], tau / k_phi * (t - i_x / k_phi * decay), rtol=1e-9)
        np.testing.assert_allclose(x[[7, 8, 10, 11]], 0.0, atol=1e-15)
    assert x[9] > 0.5 * tau / k_phi  # the drag has visibly bent the response (time constant I/K = 1.44 s)


def _jacobian(f: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, h: float = 1e-6) -> np.ndarray:
    cols = [(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(len(x0))]
    return np.array(cols).T


@pytest.mark.parametrize("drag", [False, True])
def test_linearisation_at_hover_is_eq9(drag: bool) -> None:
    cfg = CFG if drag else UavConfig(model="rigid_body", linear_drag_nspm=[0.0] * 3, angular_drag_nmsprad=[0.0] * 3)
    inertia = np.array(cfg.inertia_kgm2)
    u0 = np.array([M * G, 0.0, 0.0, 0.0])
    a = _jacobian(lambda x: rigid_body_rates(x, u0[0], u0[1:], cfg), HOVER)
    b = _jacobian(lambda u: rigid_body_rates(HOVER, u[0], u[1:], cfg), u0)
    # Eq. (9): x_dd = g theta, y_dd = -g phi, z_dd = F_z/m - g, eta_dd = M/I; plus Eq. (8)'s linear drags.
    a_ref = np.zeros((12, 12))
    a_ref[0:3, 3:6] = a_ref[6:9, 9:12] = np.eye(3)
    a_ref[3, 7], a_ref[4, 6] = G, -G
    a_ref[3:6, 3:6] = -np.diag(cfg.linear_drag_nspm) / M
    a_ref[9:12, 9:12] = -np.diag(np.array(cfg.angular_drag_nmsprad) / inertia)
    b_ref = np.zeros((12, 4))
    b_ref[5, 0] = 1.0 / M
    b_ref[9:12, 1:4] = np.diag(1.0 / inertia)
    np.testing.assert_allclose(a, a_ref, atol=1e-8)
    np.testing.assert_allclose(b, b_ref, atol=1e-8)
    if drag:
        return
    # Without drag each horizontal axis in the coordinates [p, v, a, j] = [x, v_x, g theta, g q] (and
    # [y, v_y, -g phi, -g p]) is the chain of integrators of UavModel, driven by the snap g tau / I.
    for idx, sign, torque_col in (([0, 3, 7, 10], G, 2), ([1, 4, 6, 9], -G, 1)):
        t = np.diag([1.0, 1.0, sign, sign])
        chain = t @ a[np.ix_(idx, idx)] @ np.linalg.inv(t)
        np.testing.assert_allclose(chain, np.eye(4, k=1), atol=1e-8)
        np.testing.assert_allclose((t @ b[idx])[:, torque_col], [0, 0, 0, sign / inertia[torque_col - 1]],
                                   rtol=1e-7)


def test_mix_keeps_rotors_in_range_and_the_torque_direction() -> None:
    f_max = CFG.rotor_thrust_max_n
    alloc = allocation_matrix(CFG)
    torque = np.array([0.3, -0.2, 0.05])
    inside = mix(M * G, torque * 0.1, CFG)
    np.testing.assert_allclose(alloc @ inside, [M * G, *(0.1 * torque)], atol=1e-12)  # feasible: exact
    clipped = mix(M * G, torque * 100, CFG)
    assert np.all(clipped >= 0.0) and np.all(clipped <= f_max + 1e-12)
    wrench = alloc @ clipped
    assert wrench[0] == pytest.approx(M * G)  # the collective is kept
    cosine = wrench[1:] @ torque / (np.linalg.norm(wrench[1:]) * np.linalg.norm(torque))
    assert cosine == pytest.approx(1.0, abs=1e-12)
    assert np.isclose(clipped, f_max).any() or np.isclose(clipped, 0.0).any()  # a rotor is at its limit
    assert np.all(mix(1e3, np.zeros(3), CFG) == f_max) and np.all(mix(-5.0, np.zeros(3), CFG) == 0.0)


def test_attitude_for_force_inverts_the_thrust_direction() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        roll, pitch = rng.uniform(-0.5, 0.5, 2)
        force = rotation_zyx(roll, pitch, 0.0)[:, 2] * rng.uniform(5.0, 30.0)
        np.testing.assert_allclose(attitude_for_force(force, 1.0), (roll, pitch), atol=1e-12)
    # Small angles: the inverse of Eq. (9), pitch = a_x / g, roll = -a_y / g.
    r, p = attitude_for_force((M * 0.01, M * 0.02, M * G), 0.6)
    assert p == pytest.approx(0.01 / G, rel=1e-3) and r == pytest.approx(-0.02 / G, rel=1e-3)
    r, p = attitude_for_force((30.0, 40.0, 10.0), 0.3)
    tilt = math.acos(math.cos(r) * math.cos(p))
    assert tilt == pytest.approx(0.3, abs=1e-12)


def test_closed_loop_tracks_the_sine_like_the_integrator_model() -> None:
    ts, rows, ideal = _fly(CFG, 100.0, 0.1, 10)
    ref = np.array([PLAN.at(t)[:, 0] for t in ts])
    # The inverse-dynamics attitude loop with feed-forward realises the integrator model: same path within 1 um.
    np.testing.assert_allclose(rows[:, 0:2], ideal[:, 0:2], rtol=0, atol=1e-6)
    late = ts >= 90.0
    assert np.max(np.abs(rows[late, 0:2] - ref[late])) < 1e-3  # as test_uav's integrator bound
    assert np.max(np.abs(rows[:, 2] - CFG.altitude_m)) < 1e-6  # altitude held
    # Angles stay small: a_y = -sin t needs |roll| = atan(1 / g) = 0.102 rad; the drag's feed-forward adds a
    # pitch of K_x v_x / (m g) = 0.012 rad at 1 m/s; the transient from rest needs at most 0.111 rad.
    assert np.max(np.abs(rows[late, 3])) == pytest.approx(math.atan(1.0 / G), abs=2e-3)
    assert np.max(np.abs(rows[:, 3:5])) < 0.12
    assert np.max(np.abs(rows[late, 4])) == pytest.approx(math.atan(CFG.linear_drag_nspm[0] / (M * G)), abs=1e-3)
    assert np.max(np.abs(rows[:, 5])) < 1e-9  # yaw held at 0


def test_limits_hold_without_wind_up() -> None:
    # 117 m off the plan, 0.3 rad tilt and rotors of 5.6 N (hover needs 5.06 N): the acceleration demand, the tilt
    # and the rotors all reach their limits, and the loop still settles.
    cfg = UavConfig(model="rigid_body", start_xy=[-100.0, 60.0], tilt_max_rad=0.3, rotor_thrust_max_n=5.6)
    ts, rows, _ = _fly(cfg, 120.0, 0.1, 5)
    a_max = G * math.tan(0.3)
    a_c = np.hypot(rows[:, 6], rows[:, 7])
    assert np.max(a_c) <= a_max + 1e-9
    assert np.count_nonzero(a_c >= a_max - 1e-9) >= 10  # the bound was active for at least 1 s
    tilt = np.arccos(np.cos(rows[:, 3]) * np.cos(rows[:, 4]))
    assert np.max(tilt) < 0.3 + 0.03
    assert np.all(rows[:, 8:12] >= 0.0) and np.all(rows[:, 8:12] <= 5.6 + 1e-12)
    assert np.any(rows[:, 8:12] >= 5.6 - 1e-9)  # the rotor limit was reached
    assert np.max(np.abs(rows[:, 2] - 30.0)) < 0.05
    ref = np.array([PLAN.at(t)[:, 0] for t in ts])
    assert np.max(np.abs(rows[ts >= 110.0, 0:2] - ref[ts >= 110.0])) < 0.01


def test_interface_matches_uav_model() -> None:
    cfg = UavConfig(model="rigid_body", start_xy=[-3.0, 2.0], altitude_m=25.0)
    rb = make_uav(cfg, PLAN)
    assert isinstance(rb, RigidBodyUav) and isinstance(make_uav(UavConfig(), PLAN), UavModel)
    np.testing.assert_allclose(rb.position, [-3.0, 2.0, 25.0])
    np.testing.assert_allclose(rb.attitude, 0.0)
    np.testing.assert_allclose(rb.velocity, 0.0)
    for k in range(40):
        rb.step(k * 0.05, 0.05)
    s = rb.state
    assert s.shape == (2, 4)
    np.testing.assert_allclose(s[:, 0], rb.position[:2])
    np.testing.assert_allclose(s[:, 1], rb.velocity[:2])
    np.testing.assert_allclose(s[:, 2], rb.acceleration[:2])
    # acceleration and jerk against finite differences of the flown velocity.
    h = 1e-3
    probe = copy.deepcopy(rb)  # the same state, advanced by +h
    v0 = rb.velocity
    probe.step(2.0, h, 1)
    np.testing.assert_allclose((probe.velocity - v0) / h, rb.acceleration, atol=2e-3)
    np.testing.assert_allclose((probe.acceleration - rb.acceleration)[:2] / h, s[:, 3], atol=2e-3)
    # Angular velocity: the world-frame R omega_body that the odometry rotates back into the body frame.
    roll, pitch, yaw = rb.attitude
    np.testing.assert_allclose(rb.angular_velocity, rotation_zyx(roll, pitch, yaw) @ rb.body_rates, atol=1e-15)
    eta_dot = (probe.attitude - rb.attitude) / h
    np.testing.assert_allclose(rb.body_rates, body_rate_matrix(roll, pitch) @ eta_dot, atol=2e-3)
    assert np.linalg.norm(rb.body_rates) > 1e-2


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"model": "quadrotor"}, "model"),
        ({"mass_kg": 0.0}, "mass_kg"),
        ({"inertia_kgm2": [0.02, 0.02]}, "inertia_kgm2"),
        ({"inertia_kgm2": [0.02, 0.0, 0.04]}, "inertia_kgm2"),
        ({"linear_drag_nspm": [0.2, -0.1, 0.2]}, "linear_drag_nspm"),
        ({"angular_drag_nmsprad": [0.01, float("nan"), 0.01]}, "angular_drag_nmsprad"),
        ({"arm_m": -0.2}, "arm_m"),
        ({"rotor_thrust_max_n": 5.0}, "rotor_thrust_max_n"),  # 4 x 5 N < m g = 20.2 N
        ({"rotor_moment_constant_m": 0.0}, "rotor_moment_constant_m"),
        ({"tilt_max_rad": 1.4}, "tilt_max_rad"),
        ({"attitude_frequency_radps": 0.0}, "attitude_frequency_radps"),
        ({"attitude_damping": float("inf")}, "attitude_damping"),
        ({"altitude_frequency_radps": -1.0}, "altitude_frequency_radps"),
        ({"altitude_damping": 0.0}, "altitude_damping"),
    ],
)
def test_config_validation(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError) as info:
        UavConfig(**{"model": "rigid_body", **kwargs})
    assert info.value.key == key
    assert key in str(info.value)


def test_step_argument_errors() -> None:
    rb = RigidBodyUav(CFG, PLAN)
    with pytest.raises(ValueError, match="dt"):
        rb.step(0.0, -0.1)
    with pytest.raises(ValueError, match="substeps"):
        rb.step(0.0, 0.1, substeps=0)
