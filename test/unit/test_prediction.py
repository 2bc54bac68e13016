"""Dead reckoning of a USV the camera does not see (hawkeye_control.prediction) against the exact unicycle, and a
reference carried forward over a frame whose own was lost (hawkeye_control.controller.carried_forward)."""

from __future__ import annotations


import numpy as np
import pytest

from hawkeye_common.config import ConfigError
from hawkeye_common.kinematics import step_unicycle
from hawkeye_control.controller import FormationMotion, carried_forward
from hawkeye_control.prediction import LossConfig, PosePredictor


def test_predicts_within_the_horizon_then_stops() -> None:
    predictor = PosePredictor(LossConfig(predict_horizon_s=1.0))
    assert predictor.pose(None, 0.05) is None  # nothing seen yet: nothing to predict from
    seen = np.array([3.0, -1.0, 0.0])
    np.testing.assert_array_equal(predictor.pose(seen, 0.05), seen)
    predictor.commanded(1.2, 0.0)
    poses = []
    for _ in range(20):  # 1.0 s unseen
        pose = predictor.pose(None, 0.05)
        poses.append(pose)
        predictor.commanded(1.2, 0.0)
    np.testing.assert_allclose(poses[-1], [3.0 + 1.2, -1.0, 0.0], atol=1e-12)
    assert predictor.pose(None, 0.05) is None  # beyond the horizon: stop
    assert predictor.pose(None, 0.05) is None
    # Seen again: the estimate, and a fresh horizon.
    np.testing.assert_array_equal(predictor.pose(seen, 0.05), seen)
    predictor.commanded(1.0, 0.0)
    np.testing.assert_allclose(predictor.pose(None, 0.05), [3.05, -1.0, 0.0])


def test_a_zero_horizon_stops_at_once() -> None:
    predictor = PosePredictor(LossConfig())
    predictor.pose(np.zeros(3), 0.05)
    predictor.commanded(1.0, 0.3)
    assert predictor.pose(None, 0.0) is None
    assert predictor.pose(None, 0.05) is None


def test_validation() -> None:
    with pytest.raises(ConfigError, match="predict_horizon_s"):
        LossConfig(predict_horizon_s=-1.0)


@pytest.mark.parametrize("v, w", [(1.2, 0.0), (0.8, 0.4), (0.5, -1.1)])
def test_ahead_is_where_the_last_command_takes_the_hull(v: float, w: float) -> None:
    predictor = PosePredictor(LossConfig())
    x0, y0, yaw0, d = 2.0, -1.0, 0.3, 0.037
    pose = predictor.pose(np.array([x0, y0, yaw0]), 0.05)
    predictor.commanded(v, w)
    if w == 0.0:
        expected = [x0 + v * d * np.cos(yaw0), y0 + v * d * np.sin(yaw0), yaw0]
    else:  # the arc of radius v / w
        expected = [x0 + v / w * (np.sin(yaw0 + w * d) - np.sin(yaw0)),
                    y0 - v / w * (np.cos(yaw0 + w * d) - np.cos(yaw0)), yaw0 + w * d]
    np.testing.assert_allclose(predictor.ahead(pose, d, 0.05), expected, atol=1e-12)
    np.testing.assert_array_equal(predictor.pose(np.array([x0, y0, yaw0]), 0.05), [x0, y0, yaw0])  # unchanged


def test_a_controller_with_a_delay_acts_on_the_pose_and_reference_of_when_its_command_arrives() -> None:
    from dataclasses import replace

    from hawkeye_common.interfaces import Reference
    from hawkeye_common.usv import ControlPointConfig, UsvLimits
    from hawkeye_control.baselines import ControlLawConfig
    from hawkeye_control.controller import UsvController
    from hawkeye_control.fsmc import FsmcConfig
    from hawkeye_control.wave_filter import WaveFilterConfig

    def controller() -> UsvController:
        return UsvController(FsmcConfig(), ControlLawConfig(), UsvLimits(), ControlPointConfig(), LossConfig(),
                             WaveFilterConfig())

    delayed, by_hand, undelayed = controller(), controller(), controller()
    ref = Reference(0, np.array([1.0, 0.5]), np.array([1.0, 0.2]), np.array([1.0, 0.5]), np.array([1.0, 0.2]))
    first = [c.step(0, np.array([0.0, 0.0, 0.1]), ref) for c in (delayed, by_hand, undelayed)]
    assert len({(c.v, c.w) for c in first}) == 1
    d, pose = 0.03, np.array([0.06, 0.01, 0.12])
    ref2 = replace(ref, stamp_ns=50_000_000, point=np.array([1.05, 0.51]))
    v, w = first[0].v, first[0].w
    ahead = [pose[0] + v / w * (np.sin(pose[2] + w * d) - np.sin(pose[2])),
             pose[1] - v / w * (np.cos(pose[2] + w * d) - np.cos(pose[2])), pose[2] + w * d]
    got = delayed.step(50_000_000, pose, ref2, delay_s=d)
    want = by_hand.step(50_000_000, np.array(ahead), replace(ref2, point=ref2.point + d * ref2.velocity))
    assert got.v == pytest.approx(want.v, abs=1e-9) and got.w == pytest.approx(want.w, abs=1e-9)
    plain = undelayed.step(50_000_000, pose, ref2)
    assert abs(plain.v - got.v) + abs(plain.w - got.w) > 1e-3  # the delay does change the command


def test_ahead_follows_each_command_on_its_way_from_when_it_reaches_the_hull() -> None:
    """Commands 2.4 frames late: at a frame, the ones sent for the two frames before are still on their way."""
    predictor = PosePredictor(LossConfig())
    late_s = 0.12
    sent = [(0.0, (1.0, 0.0)), (0.05, (0.8, 0.5)), (0.10, (1.2, -0.4)), (0.15, (0.6, 0.9))]
    for t, (v, w) in sent:
        predictor.commanded(v, w, t + late_s)
    t_s, delay_s = 0.20, late_s
    # From t_s the hull sails on the command sent at 0.05 s (there since 0.17 s), then on that of 0.10 s from
    # 0.22 s and on that of 0.15 s from 0.27 s: integrated here in small steps.
    pose = np.array([1.0, 2.0, 0.4])
    expected = pose.copy()
    ticks = np.arange(t_s, t_s + delay_s, 1e-5)
    for tick in ticks:
        arrived = [cmd for t0, cmd in sent if t0 + late_s <= tick + 1e-12]
        v, w = arrived[-1]
        expected = expected + 1e-5 * np.array([v * np.cos(expected[2]), v * np.sin(expected[2]), w])
    np.testing.assert_allclose(predictor.ahead(pose, delay_s, t_s), expected, atol=1e-4)
    # The last command's motion alone ends elsewhere.
    last = step_unicycle(pose[None, :], np.array([sent[-1][1][0]]), np.array([sent[-1][1][1]]), delay_s)[0]
    assert np.linalg.norm(last[:2] - expected[:2]) > 0.01


def test_a_reference_carried_forward_moves_on_along_its_velocities() -> None:
    from hawkeye_common.interfaces import Reference

    ref = Reference(10**9, np.array([1.0, 2.0]), np.array([0.5, -1.0]), np.array([0.0, 0.0]), np.array([1.0, 0.0]),
                    own=np.array([1.0, 1.0, 0.1, 1.0, 0.0, 0.2]),
                    neighbours=np.array([[5.0, 5.0, 0.0, 0.0, -2.0, 0.0]]), shares=np.array([0.5]))
    moved = carried_forward(ref, 10**9 + 10**8)
    assert moved.stamp_ns == 10**9 + 10**8
    np.testing.assert_allclose(moved.point, [1.05, 1.9])
    np.testing.assert_allclose(moved.slot, [0.1, 0.0])
    np.testing.assert_allclose(moved.own, [1.1, 1.0, 0.12, 1.0, 0.0, 0.2])
    np.testing.assert_allclose(moved.neighbours, [[5.0, 4.8, 0.0, 0.0, -2.0, 0.0]])
    np.testing.assert_array_equal(ref.point, [1.0, 2.0])  # the original is left alone
    # Under the formation's acceleration: on the parabola, and the velocities turned with it.
    turning = carried_forward(ref, 10**9 + 10**8, FormationMotion(np.array([0.0, 2.0]), np.zeros(2)))
    np.testing.assert_allclose(turning.point, [1.05, 1.91])
    np.testing.assert_allclose(turning.velocity, [0.5, -0.8])
    np.testing.assert_allclose(turning.slot, [0.1, 0.01])
    np.testing.assert_allclose(turning.slot_velocity, [1.0, 0.2])
    np.testing.assert_allclose(turning.own, moved.own)
    # And its jerk: the velocity on a parabola, the position on a cubic.
    jerking = carried_forward(ref, 10**9 + 10**8, FormationMotion(np.array([0.0, 2.0]), np.array([6.0, 0.0])))
    np.testing.assert_allclose(jerking.slot_velocity, [1.0 + 0.5 * 6.0 * 0.01, 0.2])
    np.testing.assert_allclose(jerking.slot, [0.1 + 6.0 * 0.001 / 6.0, 0.01])


def test_the_formation_motion_of_three_references_is_exact_on_a_cubic_path() -> None:
    from hawkeye_common.interfaces import Reference

    def velocity(t: float) -> np.ndarray:  # of the path x = t^3 / 3 + t^2 (acceleration 2 t + 2, jerk 2)
        return np.array([t * t + 2.0 * t, 0.0])

    refs = [Reference(round(t * 1e9), np.zeros(2), np.zeros(2), np.zeros(2), velocity(t)) for t in (0.9, 1.0, 1.2)]
    motion = FormationMotion.at(refs[2], refs[1], refs[0])
    np.testing.assert_allclose(motion.acceleration, [2.0 * 1.2 + 2.0, 0.0])
    np.testing.assert_allclose(motion.jerk, [2.0, 0.0])
    np.testing.assert_allclose(refs[2].slot_velocity + motion.velocity_change(0.3), velocity(1.5))


def test_a_controller_with_a_delay_heads_for_the_meeting_point_of_when_its_command_arrives() -> None:
    """A USV just behind its reference, saturated, would head at v_max for where it meets the reference (here the
    reference itself). It meets it before its next command, so it keeps with the reference instead: with the delay
    the meeting point is behind it when the command arrives, and heading for it turned it on the spot (v = 0)."""
    from hawkeye_common.interfaces import Reference
    from hawkeye_common.usv import ControlPointConfig, UsvLimits
    from hawkeye_control.baselines import ControlLawConfig
    from hawkeye_control.controller import UsvController
    from hawkeye_control.fsmc import FsmcConfig
    from hawkeye_control.wave_filter import WaveFilterConfig

    ctrl = UsvController(FsmcConfig(), ControlLawConfig(), UsvLimits(), ControlPointConfig(lookahead_m=0.1),
                         LossConfig(), WaveFilterConfig())
    speed, d = 1.45, 0.05

    def ref(k: int) -> Reference:
        here = np.array([speed * 0.05 * k, 0.0])
        return Reference(k * 50_000_000, here, np.array([speed, 0.0]), here - [0.1, 0.0], np.array([speed, 0.0]),
                         intercept=here)

    first = ctrl.step(0, np.array([-0.12, 0.001, 0.0]), ref(0), delay_s=d)
    assert first.internals.saturated and first.v > 1.49
    second = ctrl.step(50_000_000, np.array([-0.12 + 1.5 * 0.05, 0.001, 0.0]), ref(1), delay_s=d)
    assert second.v > 1.0 and abs(second.w) < 1.0
