"""Unit tests for hawkeye_planner.planner.FormationPlanner (slots, look-ahead reference, feed-forward)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.interfaces import UavObservation
from hawkeye_common.usv import ControlPointConfig
from hawkeye_planner.apf import ApfConfig
from hawkeye_planner.formation import FormationConfig
from hawkeye_planner.planner import FormationPlanner, Meetings, PlannerConfig, lead_in

SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])  # paper defaults, USV 1..4
# Paper Fig. 3 among the USVs (either direction of communication): 1-2, 1-3, 2-4, 3-4.
PAPER_NEIGHBOUR_PAIRS = {(0, 1), (0, 2), (1, 3), (2, 3)}


def _planner(l: float = 1.0, **kwargs) -> FormationPlanner:
    return FormationPlanner(PlannerConfig(**kwargs), FormationConfig(), ApfConfig(), point=ControlPointConfig(l))


def _far_poses(leader: np.ndarray) -> np.ndarray:
    """USVs spread out (>> 1 m apart) near their slots, with assorted headings."""
    hulls = leader + SLOTS + np.array([[1.0, -2.0], [-3.0, 0.5], [2.0, 2.0], [0.0, -1.5]])
    return np.column_stack([hulls, [0.3, -1.2, 2.9, 0.0]])


def _expected_gradient(poses: np.ndarray, points: np.ndarray, l: float, apf: ApfConfig,
                       pairs: set[tuple[int, int]] | None = None) -> np.ndarray:
    """a (cp_i - r_i) - sum_j b (h_i - h_j) exp(-|h_i - h_j|^2 / c), by loops; NaN rows for unseen USVs."""
    n = len(poses)
    grad = np.full((n, 2), np.nan)
    seen = [bool(np.all(np.isfinite(p))) for p in poses]
    for i in range(n):
        if not seen[i]:
            continue
        cp = poses[i, :2] + l * np.array([math.cos(poses[i, 2]), math.sin(poses[i, 2])])
        g = apf.a * (cp - points[i])
        for j in range(n):
            if j == i or not seen[j] or (pairs is not None and (min(i, j), max(i, j)) not in pairs):
                continue
            d = poses[i, :2] - poses[j, :2]
            g = g - apf.b * d * math.exp(-(d @ d) / apf.c)
        grad[i] = g
    return grad


def test_config_validation() -> None:
    with pytest.raises(ConfigError) as info:
        PlannerConfig(repulsion="nearest")
    assert info.value.key == "repulsion"
    for key in ("crab_time_constant_s", "feedforward_lead_s"):
        with pytest.raises(ConfigError) as info:
            PlannerConfig(**{key: -1.0})
        assert info.value.key == key
    for key in ("min_path_speed_mps", "crab_max_rad"):
        with pytest.raises(ConfigError) as info:
            PlannerConfig(**{key: 0.0})
        assert info.value.key == key


def test_slots_are_leader_plus_offsets() -> None:
    leader, vel = np.array([3.0, -2.0]), np.array([1.0, 0.5])
    out = _planner().plan(leader, vel, np.zeros(2), _far_poses(leader))
    np.testing.assert_allclose(out.slot, leader + SLOTS, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(out.slot_velocity, np.tile(vel, (4, 1)))


@pytest.mark.parametrize("l", [0.3, 1.0])
def test_point_is_slot_ahead_along_leader_direction(l: float) -> None:
    leader, vel = np.array([3.0, -2.0]), np.array([-0.6, 0.8])
    out = _planner(l).plan(leader, vel, np.zeros(2), _far_poses(leader))
    np.testing.assert_allclose(out.point, leader + SLOTS + l * np.array([-0.6, 0.8]), rtol=0, atol=1e-14)


def test_direction_is_held_while_leader_is_slow() -> None:
    pl = _planner(1.0, min_path_speed_mps=0.05, initial_direction_rad=0.7)
    leader = np.zeros(2)
    poses = _far_poses(leader)
    # Before the leader moves: the configured initial direction.
    out = pl.plan(leader, np.zeros(2), np.zeros(2), poses)
    np.testing.assert_allclose(out.point, SLOTS + [math.cos(0.7), math.sin(0.7)], atol=1e-14)
    # Moving north: t_hat follows.
    out = pl.plan(leader, np.array([0.0, 0.2]), np.zeros(2), poses)
    np.testing.assert_allclose(out.point, SLOTS + [0.0, 1.0], atol=1e-14)
    # Slower than min_path_speed_mps eastwards, with a large acceleration: t_hat and theta_dot are not taken from it.
    slow, acc = np.array([0.03, -0.02]), np.array([0.0, 5.0])
    out = pl.plan(leader, slow, acc, poses)
    np.testing.assert_allclose(out.point, SLOTS + [0.0, 1.0], atol=1e-14)
    grad = _expected_gradient(poses, out.point, 1.0, ApfConfig())
    np.testing.assert_allclose(out.velocity, slow - grad, atol=1e-12)  # no l theta_dot n_hat term


def test_feedforward_is_leader_velocity_plus_turn_term_minus_gradient() -> None:
    l = 0.8
    apf = ApfConfig()
    pl = _planner(l)
    leader, vel, acc = np.array([1.0, 2.0]), np.array([1.0, 0.6]), np.array([-0.3, 0.9])
    poses = _far_poses(leader)
    poses[3, :2] = poses[0, :2] + [0.4, -0.3]  # USV 4 within repulsion range of USV 1
    out = pl.plan(leader, vel, acc, poses)
    theta_dot = (vel[0] * acc[1] - vel[1] * acc[0]) / (vel @ vel)
    n_hat = np.array([-vel[1], vel[0]]) / np.linalg.norm(vel)
    grad = _expected_gradient(poses, out.point, l, apf)
    assert np.linalg.norm(grad[0] - apf.a * (poses[0, :2] + l * np.array([math.cos(0.3), math.sin(0.3)])
                                             - out.point[0])) > 0.1  # the repulsion matters here
    np.testing.assert_allclose(out.velocity, vel + l * theta_dot * n_hat - grad, rtol=0, atol=1e-12)


def _on_sine(t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Leader on (t, sin t): position, velocity, acceleration."""
    return np.array([t, math.sin(t)]), np.array([1.0, math.cos(t)]), np.array([0.0, -math.sin(t)])


def _poses_on_points(points: np.ndarray, l: float) -> np.ndarray:
    """Hulls placed so that each control point sits exactly on its reference (zero attraction)."""
    yaw = np.array([0.4, -0.8, 2.0, -2.5])
    return np.column_stack([points - l * np.column_stack([np.cos(yaw), np.sin(yaw)]), yaw])


@pytest.mark.parametrize("t", [0.0, 0.7, 1.6, 2.9, 4.4])
def test_turn_rate_matches_finite_difference_on_sine_path(t: float) -> None:
    l, h = 1.0, 1e-5
    pl = _planner(l)
    pos, vel, acc = _on_sine(t)
    nan_poses = np.full((4, 3), np.nan)
    points = pl.plan(pos, vel, acc, nan_poses).point
    out = pl.plan(pos, vel, acc, _poses_on_points(points, l))
    np.testing.assert_allclose(out.point, points, rtol=0, atol=0)

    def direction(tt: float) -> float:
        _, v, _ = _on_sine(tt)
        return math.atan2(v[1], v[0])

    theta_dot_fd = (direction(t + h) - direction(t - h)) / (2 * h)
    t_hat = vel / np.linalg.norm(vel)
    n_hat = np.array([-t_hat[1], t_hat[0]])
    turn = out.velocity - vel  # = l theta_dot n_hat with the attraction and repulsion at zero
    np.testing.assert_allclose(turn @ t_hat, 0.0, atol=1e-9)
    np.testing.assert_allclose(turn @ n_hat / l, theta_dot_fd, rtol=1e-6, atol=1e-9)

    # The feed-forward is the time derivative of the reference point itself (flatness of the unicycle).
    p_plus = _planner(l).plan(*_on_sine(t + h), nan_poses).point
    p_minus = _planner(l).plan(*_on_sine(t - h), nan_poses).point
    np.testing.assert_allclose(out.velocity, (p_plus - p_minus) / (2 * h), rtol=0, atol=1e-7)


def test_unseen_usv_gets_nan_velocity_and_exerts_no_repulsion() -> None:
    l, apf = 1.0, ApfConfig()
    leader, vel = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    poses = _far_poses(leader)
    poses[1, :2] = poses[0, :2] + [0.3, 0.2]  # would repel USV 1 if it were seen
    poses[1, 2] = np.nan  # partly NaN row: not seen
    poses[2] = np.nan
    out = _planner(l).plan(leader, vel, np.zeros(2), poses)
    assert np.all(np.isnan(out.velocity[[1, 2]]))
    assert np.all(np.isfinite(out.velocity[[0, 3]]))
    np.testing.assert_allclose(out.velocity[[0, 3]], (vel - _expected_gradient(poses, out.point, l, apf))[[0, 3]],
                               atol=1e-12)
    # The unseen USV neither moved nor blurred the seen USV 1's feed-forward: only attraction remains.
    cp0 = poses[0, :2] + l * np.array([math.cos(poses[0, 2]), math.sin(poses[0, 2])])
    np.testing.assert_allclose(out.velocity[0], vel - apf.a * (cp0 - out.point[0]), atol=1e-12)
    assert np.all(np.isfinite(out.slot)) and np.all(np.isfinite(out.point))


def test_topology_repulsion_uses_only_neighbour_pairs() -> None:
    l, apf = 1.0, ApfConfig()
    leader, vel = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    poses = _far_poses(leader)
    poses[3, :2] = poses[0, :2] + [0.3, -0.2]  # USV 1 - USV 4: not neighbours in Fig. 3
    poses[1, :2] = poses[2, :2] + [-0.25, 0.35]  # USV 2 - USV 3: not neighbours either
    all_visible = _planner(l).plan(leader, vel, np.zeros(2), poses)
    topology = _planner(l, repulsion="topology").plan(leader, vel, np.zeros(2), poses)
    np.testing.assert_allclose(all_visible.velocity, vel - _expected_gradient(poses, all_visible.point, l, apf),
                               atol=1e-12)
    np.testing.assert_allclose(topology.velocity,
                               vel - _expected_gradient(poses, topology.point, l, apf, PAPER_NEIGHBOUR_PAIRS),
                               atol=1e-12)
    assert np.all(np.linalg.norm(all_visible.velocity - topology.velocity, axis=1) > 0.1)

    # A neighbour pair close together repels in both modes alike.
    poses = _far_poses(leader)
    poses[1, :2] = poses[0, :2] + [0.3, 0.3]  # USV 1 - USV 2: neighbours
    a = _planner(l).plan(leader, vel, np.zeros(2), poses)
    b = _planner(l, repulsion="topology").plan(leader, vel, np.zeros(2), poses)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.velocity, vel - _expected_gradient(poses, a.point, l, apf), atol=1e-12)


def _brute_force_intercept(t: float, leader: np.ndarray, cp: np.ndarray, slot: np.ndarray, l: float,
                           v_max: float = 1.5) -> np.ndarray:
    """Earliest meeting point by a fine scan of the flight plan (t, sin t) shifted by the leader's offset."""
    tau = np.arange(0.0, 120.0, 1e-4)
    x, y = t + tau, np.sin(t + tau)
    heading = np.arctan2(np.cos(t + tau), np.ones_like(tau))
    offset = leader - np.array([t, math.sin(t)])
    target = np.stack([x, y], 1) + offset + slot + l * np.stack([np.cos(heading), np.sin(heading)], 1)
    k = int(np.flatnonzero(np.linalg.norm(target - cp, axis=1) <= v_max * tau)[0])
    return target[k]


@pytest.mark.parametrize("t", [0.0, 3.0, 17.5])
def test_intercept_is_the_earliest_reachable_point_of_the_predicted_slot_path(t: float) -> None:
    l = 0.3
    leader = np.array([t - 1.2, math.sin(t) + 0.4])  # the UAV lags its plan
    poses = np.array([[leader[0] - 20.0, -2.5, 0.0], [leader[0] - 20.0, 7.5, 0.5], [np.nan] * 3,
                      [leader[0] - 5.0, 5.0 + leader[1], 0.0]])
    out = _planner(l).intercepts(t, leader, poses).point
    assert np.all(np.isnan(out[2]))
    for i in (0, 1, 3):
        cp = poses[i, :2] + l * np.array([math.cos(poses[i, 2]), math.sin(poses[i, 2])])
        np.testing.assert_allclose(out[i], _brute_force_intercept(t, leader, cp, SLOTS[i], l), atol=2e-3)


def test_intercept_is_on_the_path_the_uav_will_fly_after_its_start() -> None:
    """3 s after a start at rest the UAV lags its plan and will outrun it: with its tracking error the meeting points
    are on the path it then flies (the sim's UAV, Eq. 9); its present offset carried forward misplaces them."""
    from hawkeye_common.flight_plan import FlightPlanConfig
    from hawkeye_sim.uav import UavConfig
    from hawkeye_sim.uav_integrator import UavModel

    l, dt, plan = 0.3, 0.01, FlightPlanConfig()
    uav = UavModel(UavConfig(), plan)
    t = 0.0
    for _ in range(300):
        uav.step(t, dt)
        t += dt
    t0, leader, error = t, uav.position[:2], uav.state - plan.at(t)[:, :4]
    path, velocity = [uav.position[:2]], [uav.velocity[:2]]
    for _ in range(6000):
        uav.step(t, dt)
        t += dt
        path.append(uav.position[:2])
        velocity.append(uav.velocity[:2])
    path, velocity = np.array(path), np.array(velocity)
    tau = np.arange(len(path)) * dt
    ahead = l * velocity / np.linalg.norm(velocity, axis=1)[:, None]
    poses = np.array([[-25.0, -2.5, 0.0], [-22.0, 7.5, 0.5], [-12.0, -9.0, 1.0], [-2.0, 5.0, 0.0]])
    planner = _planner(l)
    with_error = planner.intercepts(t0, leader, poses, error).point
    carried = planner.intercepts(t0, leader, poses).point
    misses = []
    for i in range(4):
        cp = poses[i, :2] + l * np.array([math.cos(poses[i, 2]), math.sin(poses[i, 2])])
        target = path + SLOTS[i] + ahead
        k = int(np.flatnonzero(np.linalg.norm(target - cp, axis=1) <= 1.5 * tau)[0])
        np.testing.assert_allclose(with_error[i], target[k], atol=0.02)
        misses.append(float(np.linalg.norm(carried[i] - target[k])))
    assert max(misses) > 1.0


def test_a_hull_that_turns_slowly_heads_for_the_corner_where_its_way_in_joins_the_reference_path() -> None:
    """Turn radius 5 m, the reference moving along +x and met at the origin: from behind, the aim is the meeting
    point; from the side (a quarter turn) 5 m back along the path (R tan 45 deg); from ahead the same, the turn
    counted up to a quarter; from close by at most half the way; unseen USVs stay NaN."""
    cp = np.array([[-10.0, 0.0], [0.0, -20.0], [8.0, -8.0], [-2.0, -2.0], [np.nan, np.nan]])
    direction = np.tile([1.0, 0.0], (5, 1))
    direction[4] = np.nan
    point = np.zeros((5, 2))
    point[4] = np.nan
    aims = lead_in(cp, Meetings(point, direction), 5.0)
    np.testing.assert_allclose(aims[:4], [[0.0, 0.0], [-5.0, 0.0], [-5.0, 0.0], [-math.sqrt(2.0), 0.0]],
                               atol=1e-12)
    assert np.all(np.isnan(aims[4]))
    oblique = lead_in(np.array([[-10.0, -10.0]]), Meetings(np.zeros((1, 2)), np.array([[1.0, 0.0]])), 5.0)
    np.testing.assert_allclose(oblique, [[-5.0 * math.tan(math.pi / 8.0), 0.0]], atol=1e-12)


def test_intercepts_off_without_a_flight_plan() -> None:
    poses = np.array([[-20.0, -2.5, 0.0]] * 4)
    assert np.all(np.isnan(_planner(0.3, use_flight_plan=False).intercepts(0.0, np.zeros(2), poses).point))


def test_a_usv_lost_from_view_keeps_repelling_from_where_it_was_last_seen() -> None:
    slots = FormationConfig().slots
    leader = np.zeros(2)
    poses = np.column_stack([slots, np.zeros(4)])
    poses[1, :2] = poses[0, :2] + [0.3, 0.0]  # USV 2 right next to USV 1
    planner = FormationPlanner(PlannerConfig(repulsion="all_visible"), FormationConfig(), ApfConfig())
    seen = planner.plan(leader, np.zeros(2), np.zeros(2), poses)
    lost = poses.copy()
    lost[1] = np.nan  # USV 2 not seen in the next frame
    held = planner.plan(leader, np.zeros(2), np.zeros(2), lost)
    np.testing.assert_allclose(held.velocity[0], seen.velocity[0], rtol=1e-12)  # still pushed away from USV 2
    assert np.all(np.isnan(held.velocity[1]))
    fresh = FormationPlanner(PlannerConfig(repulsion="all_visible"), FormationConfig(), ApfConfig())
    never = fresh.plan(leader, np.zeros(2), np.zeros(2), lost)  # never seen: nothing to hold
    assert not np.allclose(never.velocity[0], seen.velocity[0])


def test_crab_filter_follows_the_heading_offset_as_a_first_order_lag() -> None:
    # Every USV holds a heading beta off the path (crabbing in a cross current); the reference's direction follows
    # beta_bar_k = beta (1 - (1 - dt / tau)^k), and the hull centre on its slot at heading beta then has E = 0.
    l, tau, dt, beta = 1.0, 2.0, 0.05, 0.2
    pl = _planner(l, crab_time_constant_s=tau)
    leader, vel = np.zeros(2), np.array([1.0, 0.0])
    poses = np.column_stack([leader + SLOTS, np.full(4, beta)])
    for k in range(1, 201):
        out = pl.plan(leader, vel, np.zeros(2), poses, dt)
        bar = beta * (1.0 - (1.0 - dt / tau) ** k)
        np.testing.assert_allclose(out.point, leader + SLOTS + l * np.array([math.cos(bar), math.sin(bar)]),
                                   rtol=0, atol=1e-12)
    hull_cp = poses[:, :2] + l * np.array([math.cos(beta), math.sin(beta)])
    np.testing.assert_allclose(out.point, hull_cp, rtol=0, atol=l * beta * (1.0 - dt / tau) ** 200 + 1e-12)
    # The turn term of the feed-forward is along the filtered normal.
    acc = np.array([0.0, 0.3])
    out = pl.plan(leader, vel, acc, poses, 0.0)  # dt = 0: the filter holds
    bar = beta * (1.0 - (1.0 - dt / tau) ** 200)
    grad = _expected_gradient(poses, out.point, l, ApfConfig())
    np.testing.assert_allclose(out.velocity, vel + l * 0.3 * np.array([-math.sin(bar), math.cos(bar)]) - grad,
                               rtol=0, atol=1e-12)


def test_crab_filter_is_limited_holds_unseen_usvs_and_is_off_by_default() -> None:
    leader, vel = np.zeros(2), np.array([1.0, 0.0])
    poses = np.column_stack([leader + SLOTS, [2.5, -2.5, 0.1, 0.0]])  # two hulls turned far off the path
    pl = _planner(1.0, crab_time_constant_s=0.05, crab_max_rad=0.3)
    out = pl.plan(leader, vel, np.zeros(2), poses, 0.05)  # dt = tau: one step reaches the target
    direction = np.arctan2(*(out.point - leader - SLOTS)[:, ::-1].T)
    np.testing.assert_allclose(direction, [0.3, -0.3, 0.1, 0.0], rtol=0, atol=1e-12)
    lost = poses.copy()
    lost[2] = np.nan
    lost[3, 2] = -0.2
    out = pl.plan(leader, vel, np.zeros(2), lost, 0.05)
    direction = np.arctan2(*(out.point - leader - SLOTS)[:, ::-1].T)
    np.testing.assert_allclose(direction, [0.3, -0.3, 0.1, -0.2], rtol=0, atol=1e-12)  # USV 3 held at 0.1
    off = _planner(1.0).plan(leader, vel, np.zeros(2), poses, 0.05)
    np.testing.assert_allclose(off.point, leader + SLOTS + [1.0, 0.0], rtol=0, atol=1e-14)


def test_feedforward_lead_predicts_the_slot_velocity() -> None:
    leader, vel, acc = np.zeros(2), np.array([1.0, 0.2]), np.array([0.1, -0.3])
    poses = _far_poses(leader)
    lag = _planner(1.0).plan(leader, vel, acc, poses)
    lead = _planner(1.0, feedforward_lead_s=0.4).plan(leader, vel, acc, poses)
    np.testing.assert_allclose(lead.velocity - lag.velocity, np.tile(0.4 * acc, (4, 1)), rtol=0, atol=1e-14)
    np.testing.assert_array_equal(lead.point, lag.point)


def _uav_at(leader: np.ndarray) -> UavObservation:
    return UavObservation(0, np.array([leader[0], leader[1], 30.0]), np.zeros(3), (0.0, 0.0, 0.0))


def test_each_usv_hears_of_the_others_near_it_with_their_roles() -> None:
    planner = _planner(0.1, use_flight_plan=False)
    leader = np.zeros(2)
    poses = np.column_stack([leader + SLOTS, np.zeros(4)])  # all in their slots...
    poses[1, :2] = poses[3, :2] + [-4.0, 0.0]  # ... but USV 2, 4 m behind USV 4, far from its slot
    first = planner.step(0, _uav_at(leader), poses)
    moved = poses.copy()
    moved[1, 0] += 0.05
    refs = planner.step(50_000_000, _uav_at(leader), moved)  # a frame later: USV 2 moved 5 cm, at 1 m/s
    assert first[0].neighbour_ids == (1, 2, 3)  # within neighbour_range_m (12 m) of USV 1, none of them in view lost
    near_4 = refs[3]
    np.testing.assert_array_equal(near_4.own[:3], moved[3])
    np.testing.assert_allclose(near_4.own[3:], 0.0, atol=1e-12)
    k = near_4.neighbour_ids.index(1)
    # USV 4 has no way to go, USV 2 has 10 m: USV 4 gives way, and avoids where USV 2 means to go (at v_max to its
    # slot), not just where it is going.
    assert near_4.shares[k] == 1.0
    to_slot = (leader + SLOTS[1]) - moved[1, :2]
    np.testing.assert_allclose(near_4.neighbours[k, 3:5], 1.5 * to_slot / np.hypot(*to_slot), rtol=1e-3)
    near_2 = refs[1]
    k2 = near_2.neighbour_ids.index(3)
    assert near_2.shares[k2] == 0.0  # and USV 2 stands on, seeing USV 4 as it is
    np.testing.assert_array_equal(near_2.neighbours[k2], [*moved[3], 0.0, 0.0, 0.0])
    np.testing.assert_allclose(near_2.own[3:5], [1.0, 0.0], atol=1e-9)  # its velocity from the two frames
    # Of USVs 1 and 3, both in their slots, USV 1 (the lower index of equals) gives way.
    assert refs[0].shares[refs[0].neighbour_ids.index(2)] == 1.0
    assert refs[2].shares[refs[2].neighbour_ids.index(0)] == 0.0


def test_a_pair_keeps_who_gives_way_until_the_giver_is_far_behind() -> None:
    """Roles that followed every change in the ways to go would flap while two USVs with about the same way to go
    pass each other: a pair keeps its roles until the giver has give_way_s (2 s) more way to go than the other."""
    planner = _planner(0.1, use_flight_plan=False)
    leader = np.zeros(2)
    poses = np.column_stack([leader + SLOTS, np.zeros(4)])
    poses[0, :2] = leader + SLOTS[0] + [-3.0, 0.0]  # USV 1 has 3 m to go, USV 3 4 m: USV 1 gives way
    poses[2, :2] = leader + SLOTS[2] + [-4.0, 0.0]
    stamps = itertools.count(0, 50_000_000)

    def roles(offset_1_m: float) -> tuple[float, float]:
        moved = poses.copy()
        moved[0, :2] = leader + SLOTS[0] + [-offset_1_m, 0.0]
        refs = planner.step(next(stamps), _uav_at(leader), moved)
        return refs[0].shares[refs[0].neighbour_ids.index(2)], refs[2].shares[refs[2].neighbour_ids.index(0)]

    assert roles(3.0) == (1.0, 0.0)
    assert roles(6.5) == (1.0, 0.0)  # USV 1 now has 2.5 m (1.7 s) more to go: it still gives way
    assert roles(7.5) == (0.0, 1.0)  # 3.5 m (2.3 s) more: the roles change
    assert roles(3.0) == (0.0, 1.0)  # and stay when USV 1 is back ahead by less than 2 s


def test_a_usv_out_of_view_is_an_obstacle_where_it_was_last_seen() -> None:
    planner = _planner(0.1, use_flight_plan=False)
    leader = np.zeros(2)
    poses = np.column_stack([leader + SLOTS, np.zeros(4)])
    planner.step(0, _uav_at(leader), poses)
    lost = poses.copy()
    lost[3] = np.nan
    refs = planner.step(50_000_000, _uav_at(leader), lost)
    assert refs[3].own is None
    assert 3 not in refs[0].neighbour_ids and refs[0].obstacle_ids == (3,)
    np.testing.assert_array_equal(refs[0].obstacles, [poses[3, :2]])
