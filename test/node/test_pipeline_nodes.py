"""Node-level tests: each node kind in-process with a private Context, messages in, messages out."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
import math
import time

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped, Vector3Stamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from conftest import spin_until
from hawkeye_common import conversions as cv
from hawkeye_common.stage_node import StageNode
from hawkeye_common import topics
from hawkeye_common.config import ConfigError
from hawkeye_common.kinematics import step_unicycle
from hawkeye_common.topics import STATE_QOS
from hawkeye_control.controller_node import ControllerStage
from hawkeye_planner.apf_node import PlannerStage
from hawkeye_sim.ideal_sensor_node import IdealSensorStage
from hawkeye_sim.sim_node import SimNode
from hawkeye_sim.world import TOO_MANY_COMMANDS

SLOTS = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])


class Collector:
    """Subscriptions that keep every message per topic."""

    def __init__(self, node, specs: list[tuple[type, str]]) -> None:
        self.msgs: dict[str, list] = {name: [] for _, name in specs}
        for msg_type, name in specs:
            node.create_subscription(msg_type, name, lambda m, name=name: self.msgs[name].append(m), STATE_QOS)


def _gt(stamp_ns: int, i: int, xyyaw) -> Odometry:
    x, y, yaw = xyyaw
    return cv.odometry(stamp_ns, f"usv_{i}/base_link", np.array([x, y, 0.0]), (0.0, 0.0, yaw), np.zeros(3),
                       np.zeros(3))


def _uav(stamp_ns: int, xy=(0.0, 0.0), vel=(0.0, 0.0)) -> Odometry:
    return cv.odometry(stamp_ns, "uav/base_link", np.array([xy[0], xy[1], 30.0]), (0.0, 0.0, 0.0),
                       np.array([vel[0], vel[1], 0.0]), np.zeros(3))


def test_controller_answers_each_step_once_and_stops_when_unseen(ros_context, executor):
    # On the system clock, against stamps from 0: without inputs for input_timeout_s it would command stops too.
    ctrl = StageNode(ControllerStage, context=ros_context, namespace="/usv_1",
                     parameter_overrides=[Parameter("lookahead_m", value=0.3), Parameter("input_timeout_s", value=0.0)])
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(ctrl)
    executor.add_node(driver)
    pose_pub = driver.create_publisher(PoseStamped, "/usv_1/pose", STATE_QOS)
    ref_pub = driver.create_publisher(MultiDOFJointTrajectory, "/usv_1/reference", STATE_QOS)
    out = Collector(driver, [(Twist, "/usv_1/cmd_vel"), (TwistStamped, "/usv_1/lockstep/ack"),
                             *((Vector3Stamped, "/" + topics.controller_state(1, key)) for key in ("S", "R", "Pi"))])
    ref = cv.Reference(0, np.array([3.0, 0.0]), np.array([1.0, 0.0]), np.array([2.7, 0.0]), np.array([1.0, 0.0]))

    def send(stamp_ns: int, pose) -> None:
        pose_pub.publish(cv.pose_stamped(stamp_ns, pose))
        ref_pub.publish(cv.reference_msg(cv.Reference(stamp_ns, *list(vars(ref).values())[1:]), "usv_1"))

    send(0, np.array([0.0, 0.0, 0.0]))
    acks = out.msgs["/usv_1/lockstep/ack"]
    spin_until(executor, lambda: len(acks) >= 1, on_idle=lambda: send(0, np.array([0.0, 0.0, 0.0])))
    first = acks[0]
    assert cv.to_ns(first.header.stamp) == 0
    assert 0.0 < first.twist.linear.x <= 1.5
    spin_until(executor, lambda: len(out.msgs["/usv_1/cmd_vel"]) >= 1)
    assert out.msgs["/usv_1/cmd_vel"][0] == first.twist
    # The internals of that step: S = E (no integral yet) = control point (0.3, 0) - reference point (3, 0), and
    # the initial gains r0 = 2, pi0 = 1.
    state = {key: out.msgs["/" + topics.controller_state(1, key)] for key in ("S", "R", "Pi")}
    spin_until(executor, lambda: all(state.values()))
    assert all(cv.to_ns(msgs[0].header.stamp) == 0 for msgs in state.values())
    np.testing.assert_allclose([(m[0].vector.x, m[0].vector.y) for m in state.values()],
                               [(-2.7, 0.0), (2.0, 2.0), (1.0, 1.0)], rtol=0, atol=1e-12)
    # A re-sent step is answered again with the same command (no second integration of the controller state).
    integral = ctrl.stage.loop.core.law.integral.copy()
    n = len(acks)
    send(0, np.array([0.0, 0.0, 0.0]))
    spin_until(executor, lambda: len(acks) > n)
    assert acks[-1].twist == first.twist
    np.testing.assert_array_equal(ctrl.stage.loop.core.law.integral, integral)
    # A USV reported "not seen" is told to stop.
    n = len(acks)
    send(50_000_000, None)
    spin_until(executor, lambda: len(acks) > n and cv.to_ns(acks[-1].header.stamp) == 50_000_000)
    assert acks[-1].twist.linear.x == 0.0 and acks[-1].twist.angular.z == 0.0


def test_controller_drops_reference_bytes_it_cannot_read(ros_context, executor):
    ctrl = StageNode(ControllerStage, context=ros_context, namespace="/usv_1")
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(ctrl)
    executor.add_node(driver)
    pose_pub = driver.create_publisher(PoseStamped, "/usv_1/pose", STATE_QOS)
    ref_pub = driver.create_publisher(MultiDOFJointTrajectory, "/usv_1/reference", STATE_QOS)
    acks = Collector(driver, [(TwistStamped, "/usv_1/lockstep/ack")]).msgs["/usv_1/lockstep/ack"]

    def good(stamp_ns: int) -> bytes:
        return cv.reference_cdr(cv.Reference(stamp_ns, np.array([3.0, 0.0]), np.array([1.0, 0.0]),
                                              np.array([2.7, 0.0]), np.array([1.0, 0.0])), "usv_1")

    def send() -> None:
        # Stamp 0: a truncated reference; stamp 1: no CDR header at all; then stamp 2 whole.
        for stamp_ns, data in ((0, good(0)[:40]), (1, b"\x07" * 3), (2, good(2))):
            pose_pub.publish(cv.pose_stamped(stamp_ns, np.zeros(3)))
            ref_pub.publish(data)

    send()
    spin_until(executor, lambda: len(acks) >= 1, on_idle=send)
    assert {cv.to_ns(a.header.stamp) for a in acks} == {2}


def test_qos_overrides_make_a_controller_take_a_best_effort_stream(ros_context, executor):
    # A reliable subscription matches no best-effort publisher: the controller answers only if the overrides apply.
    fresh = [Parameter(f"qos_overrides./usv_1/{topic}.subscription.reliability", value="best_effort")
             for topic in ("pose", "reference")]
    ctrl = StageNode(ControllerStage, context=ros_context, namespace="/usv_1", parameter_overrides=fresh)
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(ctrl)
    executor.add_node(driver)
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    pose_pub = driver.create_publisher(PoseStamped, "/usv_1/pose", best_effort)
    ref_pub = driver.create_publisher(MultiDOFJointTrajectory, "/usv_1/reference", best_effort)
    acks = Collector(driver, [(TwistStamped, "/usv_1/lockstep/ack")]).msgs["/usv_1/lockstep/ack"]
    [sub] = driver.get_subscriptions_info_by_topic("/usv_1/pose")
    assert sub.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert ctrl.get_parameter("qos_overrides./usv_1/cmd_vel.publisher.reliability").value == "reliable"
    assert STATE_QOS.reliability == ReliabilityPolicy.RELIABLE  # the profile the ports share is left alone

    def send() -> None:
        pose_pub.publish(cv.pose_stamped(0, np.zeros(3)))
        ref_pub.publish(cv.reference_msg(cv.Reference(0, np.array([3.0, 0.0]), np.array([1.0, 0.0]),
                                                      np.array([2.7, 0.0]), np.array([1.0, 0.0])), "usv_1"))

    spin_until(executor, lambda: len(acks) >= 1, on_idle=send)
    assert cv.to_ns(acks[0].header.stamp) == 0


def test_a_controller_answers_a_frame_whose_report_or_reference_was_lost(ros_context, executor):
    # usv_1's controller waits for both inputs of each of three frames. usv_2's gets the second without its pose
    # report, and waits a minute for what is lost: a reference carries its report, so that frame is answered at
    # once. usv_3's, waiting a second (more than a loaded machine may put between a frame's two inputs), gets the
    # third without its reference, which it carries on from the second under the acceleration of the first two.
    # Each answers as usv_1's does.
    def controller(i: int, partial_after_s: float) -> StageNode:
        return StageNode(ControllerStage, context=ros_context, namespace=f"/usv_{i}", parameter_overrides=[
            Parameter("partial_after_s", value=partial_after_s), Parameter("input_timeout_s", value=0.0)])

    nodes = [controller(1, 0.0), controller(2, 60.0), controller(3, 1.0)]
    driver = rclpy.create_node("driver", context=ros_context)
    for node in (*nodes, driver):
        executor.add_node(node)
    pubs = {(i, t): driver.create_publisher(msg, f"/usv_{i}/{t}", STATE_QOS) for i in (1, 2, 3)
            for t, msg in (("pose", PoseStamped), ("reference", MultiDOFJointTrajectory))}
    acks = Collector(driver, [(TwistStamped, f"/usv_{i}/lockstep/ack") for i in (1, 2, 3)]).msgs
    step = 50_000_000
    poses = [np.array([0.1 * k, 0.02 * k, 0.05 * k]) for k in range(3)]

    def ref(k: int):  # on at 1 m/s, turning at 2 m/s^2; it carries the frame's pose report as the planner's do
        t = 0.05 * k
        turn, turn_rate = np.array([0.0, t * t]), np.array([0.0, 2.0 * t])
        return cv.reference_msg(cv.Reference(k * step, np.array([3.0 + t, 0.0]) + turn, np.array([1.0, 0.0]) +
                                             turn_rate, np.array([2.7 + t, 0.0]) + turn,
                                             np.array([1.0, 0.0]) + turn_rate,
                                             own=np.array([*poses[k], 0.0, 0.0, 0.0])), "usv_1")

    def answer(i: int, k: int, topics_sent: tuple[str, ...]) -> TwistStamped:
        def send() -> None:
            if "pose" in topics_sent:
                pubs[i, "pose"].publish(cv.pose_stamped(k * step, poses[k]))
            if "reference" in topics_sent:
                pubs[i, "reference"].publish(ref(k))

        answered = acks[f"/usv_{i}/lockstep/ack"]
        spin_until(executor, lambda: any(cv.to_ns(a.header.stamp) == k * step for a in answered), on_idle=send)
        return next(a for a in answered if cv.to_ns(a.header.stamp) == k * step)

    both = ("pose", "reference")
    for k, lossy in ((0, {2: both, 3: both}), (1, {2: ("reference",), 3: both}), (2, {2: both, 3: ("pose",)})):
        whole = answer(1, k, both)
        for i, sent in lossy.items():
            part = answer(i, k, sent)
            assert part.twist.linear.x == pytest.approx(whole.twist.linear.x, abs=1e-9), (i, k)
            assert part.twist.angular.z == pytest.approx(whole.twist.angular.z, abs=1e-9), (i, k)
    for i in (2, 3):  # once each
        assert [cv.to_ns(a.header.stamp) for a in acks[f"/usv_{i}/lockstep/ack"]] == [0, step, 2 * step]


def test_a_controller_answers_a_frame_of_which_nothing_came_on_its_dead_reckoned_pose(ros_context, executor):
    # usv_2's controller, on sim time, gets two frames whole and of the third only its /clock: a second after its
    # last command it commands blind, as usv_1 answers the frame's reference (the last one moved on along its
    # velocity) with the pose that the last report and the last command lead to; on cmd_vel alone, since it answered
    # no frame's inputs. (A second, not the launcher's 60 ms: on a loaded machine the whole frames' inputs can come
    # later than that, and would then be answered as lost.)
    def controller(i: int, *extra: Parameter) -> StageNode:
        return StageNode(ControllerStage, context=ros_context, namespace=f"/usv_{i}",
                         parameter_overrides=[Parameter("input_timeout_s", value=0.0), *extra])

    blind = controller(2, Parameter("use_sim_time", value=True), Parameter("partial_after_s", value=1.0),
                       Parameter("blind_after_s", value=1.0))
    nodes = [controller(1), blind]
    driver = rclpy.create_node("driver", context=ros_context)
    for node in (*nodes, driver):
        executor.add_node(node)
    clock_pub = driver.create_publisher(ClockMsg, topics.CLOCK, STATE_QOS)
    pubs = {(i, t): driver.create_publisher(msg, f"/usv_{i}/{t}", STATE_QOS) for i in (1, 2)
            for t, msg in (("pose", PoseStamped), ("reference", MultiDOFJointTrajectory))}
    out = Collector(driver, [(TwistStamped, f"/usv_{i}/lockstep/ack") for i in (1, 2)] + [(Twist, "/usv_2/cmd_vel")])
    acks = out.msgs
    step = 50_000_000
    poses = [np.array([0.1 * k, 0.02 * k, 0.05 * k]) for k in range(3)]

    def ref(k: int, own: np.ndarray):
        return cv.reference_msg(cv.Reference((k + 1) * step, np.array([3.0 + 0.05 * k, 0.0]), np.array([1.0, 0.0]),
                                             np.array([2.7 + 0.05 * k, 0.0]), np.array([1.0, 0.0]),
                                             own=np.array([*own, 0.0, 0.0, 0.0])), "usv_1")

    def answer(i: int, k: int, pose: np.ndarray | None, own: np.ndarray | None) -> TwistStamped:
        stamp = (k + 1) * step

        def send() -> None:
            clock_pub.publish(ClockMsg(clock=cv.to_stamp(stamp)))
            if pose is not None:
                pubs[i, "pose"].publish(cv.pose_stamped(stamp, pose))
            if own is not None:
                pubs[i, "reference"].publish(ref(k, own))

        answered = acks[f"/usv_{i}/lockstep/ack"]
        send()
        spin_until(executor, lambda: any(cv.to_ns(a.header.stamp) == stamp for a in answered), on_idle=send)
        return next(a for a in answered if cv.to_ns(a.header.stamp) == stamp)

    for k in (0, 1):
        whole = answer(1, k, poses[k], poses[k]).twist
        part = answer(2, k, poses[k], poses[k]).twist
        assert (part.linear.x, part.angular.z) == pytest.approx((whole.linear.x, whole.angular.z), abs=1e-9)
    last = whole
    reckoned = step_unicycle(poses[1][None, :], np.array([last.linear.x]), np.array([last.angular.z]), 0.05)[0]
    commands = acks["/usv_2/cmd_vel"]
    spin_until(executor, lambda: len(commands) == 2)
    clock_pub.publish(ClockMsg(clock=cv.to_stamp(3 * step)))
    spin_until(executor, lambda: len(commands) == 3)
    expected = answer(1, 2, reckoned, poses[1]).twist  # a report carried forward keeps its pose (no velocity)
    assert commands[-1].linear.x == pytest.approx(expected.linear.x, abs=1e-9)
    assert commands[-1].angular.z == pytest.approx(expected.angular.z, abs=1e-9)
    assert [cv.to_ns(a.header.stamp) for a in acks["/usv_2/lockstep/ack"]] == [step, 2 * step]
    assert blind.runner.counts.blind == 1 and blind.runner.counts.whole == 2


def test_planner_publishes_a_reference_per_usv(ros_context, executor):
    planner = StageNode(PlannerStage, context=ros_context, parameter_overrides=[Parameter("lookahead_m", value=0.3)])
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(planner)
    executor.add_node(driver)
    uav_pub = driver.create_publisher(Odometry, topics.UAV_ODOM, STATE_QOS)
    pose_pubs = [driver.create_publisher(PoseStamped, topics.pose(i), STATE_QOS) for i in range(1, 5)]
    out = Collector(driver, [(MultiDOFJointTrajectory, topics.reference(i)) for i in range(1, 5)])
    stamp = 1_500_000_000
    poses = [np.array([-20.0, y, 0.0]) for y in (-2.5, 7.5, -7.5, 2.5)]

    def send() -> None:
        uav_pub.publish(_uav(stamp, xy=(1.0, 0.5), vel=(1.0, 0.0)))
        for pub, pose in zip(pose_pubs, poses):
            pub.publish(cv.pose_stamped(stamp, pose if pub is not pose_pubs[2] else None))

    send()
    spin_until(executor, lambda: all(out.msgs[topics.reference(i)] for i in range(1, 5)), on_idle=send)
    for i in range(4):
        ref = cv.reference(out.msgs[topics.reference(i + 1)][0])
        assert ref.stamp_ns == stamp
        np.testing.assert_allclose(ref.slot, np.array([1.0, 0.5]) + SLOTS[i], atol=1e-12)
        np.testing.assert_allclose(ref.point, ref.slot + [0.3, 0.0], atol=1e-12)  # l along the leader's motion
        np.testing.assert_allclose(ref.slot_velocity, [1.0, 0.0], atol=1e-12)
    # Seen USVs are attracted towards their slots (ahead in +x); the unseen one gets the leader motion only.
    assert cv.reference(out.msgs[topics.reference(1)][0]).velocity[0] > 1.0
    np.testing.assert_allclose(cv.reference(out.msgs[topics.reference(3)][0]).velocity, [1.0, 0.0], atol=1e-12)


def test_ideal_sensor_republishes_ground_truth_as_pose_reports(ros_context, executor):
    node = StageNode(IdealSensorStage, context=ros_context)
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(node)
    executor.add_node(driver)
    gt_pubs = [driver.create_publisher(Odometry, topics.ground_truth(i), STATE_QOS) for i in range(1, 5)]
    out = Collector(driver, [(PoseStamped, topics.pose(i)) for i in range(1, 5)])
    truth = [(1.0 * i, -2.0 * i, 0.1 * i) for i in range(1, 5)]

    def send() -> None:
        for i, pub in enumerate(gt_pubs):
            pub.publish(_gt(7, i + 1, truth[i]))

    send()
    spin_until(executor, lambda: all(out.msgs[topics.pose(i)] for i in range(1, 5)), on_idle=send)
    for i in range(4):
        np.testing.assert_allclose(cv.pose2d(out.msgs[topics.pose(i + 1)][0]), truth[i], atol=1e-12)


def _run_sim_at_1_mps(ros_context, executor, *params: Parameter, strays: int = 0) -> tuple[SimNode, Collector]:
    """A two-USV sim of 0.5 s whose USVs are answered with v = 1 m/s, w = 0 at every step, and then sent `strays`
    more cmd_vel of v = 3 m/s; the Collector holds the ground truth and the UAV's odometry."""
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("duration_s", value=0.5), Parameter("lockstep_timeout_s", value=0.5),
        Parameter("usv_initial_poses", value=[0.0, 0.0, 0.0, 0.0, 5.0, math.pi / 2]), *params])
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(sim)
    executor.add_node(driver)
    cmd = [driver.create_publisher(Twist, topics.cmd_vel(i), STATE_QOS) for i in (1, 2)]
    ack = [driver.create_publisher(TwistStamped, topics.ack(i), STATE_QOS) for i in (1, 2)]
    gt = Collector(driver, [(Odometry, topics.ground_truth(1)), (Odometry, topics.ground_truth(2)),
                            (Odometry, topics.UAV_ODOM)])

    def answer(m: Odometry, i: int) -> None:
        tw = Twist()
        tw.linear.x, tw.angular.z = 1.0, 0.0
        cmd[i].publish(tw)
        a = TwistStamped()
        a.header.stamp, a.twist = m.header.stamp, tw
        ack[i].publish(a)
        stray = Twist()
        stray.linear.x = 3.0
        for _ in range(strays):
            cmd[i].publish(stray)

    for i in (0, 1):
        driver.create_subscription(Odometry, topics.ground_truth(i + 1), lambda m, i=i: answer(m, i), STATE_QOS)
    spin_until(executor, sim.finished.done, timeout_s=30.0)
    return sim, gt


def test_sim_steps_in_lockstep_and_finishes(ros_context, executor):
    sim, gt = _run_sim_at_1_mps(ros_context, executor)
    assert sim.finished.result() == 0
    assert sim.plant.k == 10 and sim.core.stale == 0
    # 10 steps of 0.05 s at 1 m/s (the first step may have been re-sent, never integrated twice)
    np.testing.assert_allclose(sim.plant.usv[0], [0.5, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(sim.plant.usv[1], [0.0, 5.5, math.pi / 2], atol=1e-12)
    def stamps() -> list[int]:
        return sorted({cv.to_ns(m.header.stamp) for m in gt.msgs[topics.ground_truth(1)]})

    spin_until(executor, lambda: stamps() and stamps()[-1] == 500_000_000)
    assert stamps() == [k * 50_000_000 for k in range(11)]


def test_the_sim_takes_at_most_max_commands_per_step_of_each_usv(ros_context, executor):
    """After the answer, a flood of other commands: the autopilot follows the first few and refuses the rest."""
    sim, _ = _run_sim_at_1_mps(ros_context, executor, Parameter("max_commands_per_step", value=1), strays=5)
    assert sim.finished.result() == 0 and sim.plant.k == 10
    np.testing.assert_allclose(sim.plant.usv[0], [0.5, 0.0, 0.0], atol=1e-12)  # as without the strays
    refused = sim.refused[("/" + topics.cmd_vel(1), TOO_MANY_COMMANDS)]
    assert 5 * 10 <= refused <= 5 * 11 + 5 * sim.core.resends  # the last step's answer may come after its publication


def test_sim_with_fossen_dynamics_and_waves_moves_the_hulls_as_the_core_does(ros_context, executor):
    from hawkeye_sim.fossen import FossenUsvConfig, FossenUsvs
    from hawkeye_sim.sea import RandomSea, SeaConfig

    sim, _ = _run_sim_at_1_mps(ros_context, executor, Parameter("usv_dynamics", value="fossen"),
                               Parameter("sea.spectrum", value="jonswap"))
    assert sim.finished.result() == 0 and sim.plant.k == 10
    core, sea = FossenUsvs(FossenUsvConfig(), 2), RandomSea(SeaConfig(spectrum="jonswap"))
    pose = np.array([[0.0, 0.0, 0.0], [0.0, 5.0, math.pi / 2]])
    for k in range(10):  # each step's answer (1 m/s) is applied over that step
        pose = core.step_in_sea(sea, k * 0.05, pose, np.ones(2), np.zeros(2), 0.05)
    np.testing.assert_allclose(sim.plant.usv, pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sim.plant.fossen.nu, core.nu, rtol=0, atol=1e-12)
    assert 0.0 < sim.plant.usv[0, 0] < 0.45  # from rest the hull lags a 1 m/s command


def test_sim_with_the_rigid_body_uav_publishes_its_true_attitude(ros_context, executor):
    from hawkeye_common.flight_plan import FlightPlanConfig
    from hawkeye_sim.uav import UavConfig
    from hawkeye_sim.uav_rigid_body import RigidBodyUav

    sim, got = _run_sim_at_1_mps(ros_context, executor, Parameter("uav.model", value="rigid_body"),
                                 Parameter("uav.start_xy", value=[-8.0, 6.0]))
    assert sim.finished.result() == 0 and sim.plant.k == 10
    core = RigidBodyUav(UavConfig(model="rigid_body", start_xy=[-8.0, 6.0]), FlightPlanConfig())
    for k in range(10):
        core.step(k * 0.05, 0.05)
    np.testing.assert_allclose(sim.plant.uav.full_state, core.full_state, rtol=0, atol=1e-12)

    def last() -> Odometry | None:
        msgs = [m for m in got.msgs[topics.UAV_ODOM] if cv.to_ns(m.header.stamp) == 500_000_000]
        return msgs[-1] if msgs else None

    spin_until(executor, lambda: last() is not None)
    seen = cv.uav_observation(last())
    np.testing.assert_allclose(seen.position, core.position, atol=1e-12)
    np.testing.assert_allclose(seen.attitude, core.attitude, atol=1e-12)
    np.testing.assert_allclose(seen.velocity, core.velocity, atol=1e-12)
    w = last().twist.twist.angular
    np.testing.assert_allclose([w.x, w.y, w.z], core.body_rates, atol=1e-12)  # body frame, as Odometry defines
    assert abs(seen.attitude[0]) > 0.01 and abs(seen.attitude[1]) > 0.01  # a real attitude, not Eq. (9)'s zeros


@pytest.mark.parametrize("factory,key,value", [
    (partial(StageNode, ControllerStage), "delta", 0.5),
    (partial(StageNode, ControllerStage), "wave_filter.damping", 1.5),
    (partial(StageNode, PlannerStage), "crab_time_constant_s", -1.0),
    (SimNode, "pacing", "fast"),
    (SimNode, "uav.model", "quadrotor"),
    (SimNode, "uav.inertia_kgm2", [0.02, 0.02]),
    (partial(StageNode, PlannerStage), "formation.adjacency", [0] * 25),
])
def test_bad_parameter_stops_startup_naming_the_key(ros_context, factory, key, value):
    with pytest.raises(ConfigError) as info:
        factory(context=ros_context, parameter_overrides=[Parameter(key, value=value)])
    assert key.split(".")[-1] in str(info.value)


@pytest.mark.parametrize("factory,ns", [(partial(StageNode, ControllerStage), "/usv_1"),
                                        (partial(StageNode, PlannerStage), None)])
def test_control_path_subscribes_to_no_ground_truth(ros_context, factory, ns):
    kwargs = {"namespace": ns} if ns else {}
    node = factory(context=ros_context, **kwargs)
    try:
        names = [s.topic_name for s in node.subscriptions]
        assert names, "the node should subscribe to something"
        assert not [n for n in names if "ground_truth" in n], names
    finally:
        node.destroy_node()


def _observed_sim(ros_context, executor, duration_s: float, observes: Callable[[int], bool]) -> SimNode:
    """A lockstep sim of one USV with an observer, and a driver that answers every step at once and observes the
    steps (stamps ns) for which `observes` holds."""
    from std_msgs.msg import Header

    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("duration_s", value=duration_s), Parameter("lockstep_timeout_s", value=0.3),
        Parameter("observer_topic", value="evaluator/step_done"),
        Parameter("usv_initial_poses", value=[0.0, 0.0, 0.0])])
    driver = rclpy.create_node("driver", context=ros_context)
    executor.add_node(sim)
    executor.add_node(driver)
    cmd = driver.create_publisher(Twist, topics.cmd_vel(1), STATE_QOS)
    ack = driver.create_publisher(TwistStamped, topics.ack(1), STATE_QOS)
    observer = driver.create_publisher(Header, "evaluator/step_done", STATE_QOS)

    def answer(m: Odometry) -> None:
        cmd.publish(Twist())
        a = TwistStamped()
        a.header.stamp = m.header.stamp
        ack.publish(a)
        if observes(cv.to_ns(m.header.stamp)):
            observer.publish(Header(stamp=m.header.stamp))

    driver.create_subscription(Odometry, topics.ground_truth(1), answer, STATE_QOS)
    return sim


def test_sim_waits_for_its_observer_in_lockstep(ros_context, executor):
    observed: list[int] = []

    def observes(stamp: int) -> bool:  # the observer takes in steps 0 and 1 only
        if stamp < 100_000_000:
            observed.append(stamp)
        return stamp < 100_000_000

    sim = _observed_sim(ros_context, executor, 1.0, observes)
    spin_until(executor, lambda: sim.core.resends >= 3 and sim.plant.k == 3)
    # One step behind: step 3 came once the observer had step 1; step 4 needs step 2, which it did not take in.
    assert sim.plant.k == 3 and not sim.finished.done()
    assert set(observed) == {0, 50_000_000}


def test_the_run_ends_only_once_its_observer_has_the_last_step(ros_context, executor):
    take_last = [False]
    sim = _observed_sim(ros_context, executor, 0.1, lambda stamp: stamp < 100_000_000 or take_last[0])
    spin_until(executor, lambda: sim.core.resends >= 2)
    assert sim.plant.k == 2 and not sim.finished.done()  # the last step (0.1 s) answered, but not observed
    take_last[0] = True  # the next re-send of the last step is observed
    spin_until(executor, lambda: sim.finished.done())


def test_realtime_sim_counts_every_unanswered_step_as_stale(ros_context, executor):
    sim = SimNode(context=ros_context, parameter_overrides=[
        Parameter("pacing", value="realtime"), Parameter("duration_s", value=0.3),
        Parameter("usv_initial_poses", value=[0.0, 0.0, 0.0, 0.0, 5.0, 0.0])])
    executor.add_node(sim)
    spin_until(executor, sim.finished.done)
    # Nobody answers: each of the 7 states (t = 0 .. 0.3 s) was followed by a step on the last (zero) commands.
    assert sim.plant.k == 6 and sim.core.stale == 2 * 7
    np.testing.assert_array_equal(sim.plant.usv[:, :2], [[0.0, 0.0], [0.0, 5.0]])


def test_a_controller_compensating_latency_times_each_frame_from_its_clock(ros_context, executor):
    from rosgraph_msgs.msg import Clock

    sim_time = Parameter("use_sim_time", value=True)
    node = StageNode(ControllerStage, context=ros_context, namespace="usv_2",
                     parameter_overrides=[sim_time, Parameter("compensate_latency", value=True)])
    driver = rclpy.create_node("driver", context=ros_context)
    for n in (node, driver):
        executor.add_node(n)
    clock = driver.create_publisher(Clock, topics.CLOCK, 10)
    stamp, later = 1_250_000_000, 1_300_000_000
    before = time.monotonic()
    spin_until(executor, lambda: node.get_clock().now().nanoseconds == stamp,
               on_idle=lambda: clock.publish(Clock(clock=cv.to_stamp(stamp))))
    reached = time.monotonic()
    spin_until(executor, lambda: time.monotonic() - reached >= 0.02)  # the frame ages by that until the next event
    spin_until(executor, lambda: node.get_clock().now().nanoseconds == later,
               on_idle=lambda: clock.publish(Clock(clock=cv.to_stamp(later))))
    age = node.stage.frame_age_s(stamp)  # as of the last event, the clock's reaching `later`
    assert 0.02 <= age <= time.monotonic() - before
    assert node.stage.frame_age_s(later + 1) == 0.0  # a stamp its clock has not reached
    for n in (node, driver):
        n.destroy_node()


class _SimTimeController:
    """USV 1's controller on sim time, with a driver that publishes its /clock and inputs and collects its cmd_vel
    and acks."""

    def __init__(self, ros_context, executor, *params: Parameter) -> None:
        from rosgraph_msgs.msg import Clock

        self.executor, self.Clock = executor, Clock
        self.node = StageNode(ControllerStage, context=ros_context, namespace="/usv_1",
                              parameter_overrides=[Parameter("use_sim_time", value=True), *params])
        self.driver = rclpy.create_node("driver", context=ros_context)
        executor.add_node(self.node)
        executor.add_node(self.driver)
        self.clock = self.driver.create_publisher(Clock, topics.CLOCK, 10)
        self.pose_pub = self.driver.create_publisher(PoseStamped, "/usv_1/pose", STATE_QOS)
        self.ref_pub = self.driver.create_publisher(MultiDOFJointTrajectory, "/usv_1/reference", STATE_QOS)
        out = Collector(self.driver, [(Twist, "/usv_1/cmd_vel"), (TwistStamped, "/usv_1/lockstep/ack")])
        self.cmds, self.acks = out.msgs["/usv_1/cmd_vel"], out.msgs["/usv_1/lockstep/ack"]
        spin_until(executor, lambda: all(p.get_subscription_count() for p in (self.clock, self.pose_pub, self.ref_pub))
                   and all(p.get_subscription_count() for p in self.node.out))

    def at(self, t_ns: int) -> None:
        """The sim's clock to t_ns, once the controller has it."""
        self.clock.publish(self.Clock(clock=cv.to_stamp(t_ns)))
        spin_until(self.executor, lambda: self.node.get_clock().now().nanoseconds == t_ns)

    @staticmethod
    def reference(stamp_ns: int) -> bytes:
        return cv.reference_cdr(cv.Reference(stamp_ns, np.array([3.0, 0.0]), np.array([1.0, 0.0]),
                                             np.array([2.7, 0.0]), np.array([1.0, 0.0])), "usv_1")

    def send(self, stamp_ns: int, ref: bytes | None = None) -> None:
        self.pose_pub.publish(cv.pose_stamped(stamp_ns, np.zeros(3)))
        self.ref_pub.publish(self.reference(stamp_ns) if ref is None else ref)


def test_refused_inputs_are_counted_per_reason_and_leave_the_step_to_the_good_ones(ros_context, executor):
    from diagnostic_msgs.msg import DiagnosticArray

    from hawkeye_common.diagnostics import refused_counts
    from hawkeye_common.lockstep import AHEAD_OF_CLOCK, OLD_STAMP
    from hawkeye_common.stage_runner import MALFORMED

    c = _SimTimeController(ros_context, executor)
    reports: list = []
    c.driver.create_subscription(DiagnosticArray, topics.DIAGNOSTICS, lambda m: reports.extend(m.status), 50)
    now = 1_000_000_000
    c.at(now)
    wall = 1_797_000_000 * 1_000_000_000  # a publisher on the system clock, against sim time
    c.send(wall)
    c.send(now, ref=c.reference(now)[:40])  # a truncated reference
    c.pose_pub.publish(cv.pose_stamped(now, np.array([np.inf, 0.0, 0.0])))
    c.send(now)  # the good ones, after the bad
    spin_until(executor, lambda: len(c.acks) == 1)
    assert cv.to_ns(c.acks[0].header.stamp) == now
    c.send(now - 50_000_000)  # older than the step taken
    # A step's inputs that come before its clock wait for it.
    c.send(now + 50_000_000)
    spin_until(executor, lambda: c.node.runner.join.held == [now + 50_000_000])
    c.clock.publish(c.Clock(clock=cv.to_stamp(now + 50_000_000)))
    spin_until(executor, lambda: len(c.acks) == 2)
    expected = {f"/usv_1/pose: {AHEAD_OF_CLOCK}": 1, f"/usv_1/reference: {AHEAD_OF_CLOCK}": 1,
                f"/usv_1/reference: {MALFORMED}": 1, f"/usv_1/pose: {MALFORMED}": 1,
                f"/usv_1/pose: {OLD_STAMP}": 1, f"/usv_1/reference: {OLD_STAMP}": 1}
    spin_until(executor, lambda: refused_counts(reports).get("/usv_1/controller") == expected)
    assert c.node.refused == {tuple(k.split(": ", 1)): n for k, n in expected.items()}


def test_a_controller_restarted_in_the_middle_of_a_run_misses_its_inputs_only_from_its_first_clock(
        ros_context, executor):
    c = _SimTimeController(ros_context, executor, Parameter("input_timeout_s", value=0.5))
    runner, policy = c.node.runner, c.node.stage.policy
    runner.watch(c.node.get_clock().now().nanoseconds)
    assert not policy.timed_out  # no /clock yet: no time has gone by
    c.at(15_000_000_000)  # it joins the run at 15 s
    runner.watch(c.node.get_clock().now().nanoseconds)
    assert not policy.timed_out
    c.at(15_600_000_000)
    runner.watch(c.node.get_clock().now().nanoseconds)
    assert policy.timed_out
    spin_until(executor, lambda: c.cmds and c.cmds[-1] == Twist())


def test_a_controller_without_inputs_commands_a_stop_until_they_come_again(ros_context, executor):
    c = _SimTimeController(ros_context, executor, Parameter("input_timeout_s", value=0.5))
    c.at(50_000_000)
    c.at(1_000_000_000)  # the run's first second went by without a step
    spin_until(executor, lambda: len(c.cmds) >= 1)
    assert c.cmds[-1] == Twist() and c.acks == []
    c.at(1_050_000_000)
    c.send(1_050_000_000)
    spin_until(executor, lambda: len(c.acks) == 1)
    spin_until(executor, lambda: c.cmds[-1] == c.acks[0].twist)
    assert c.acks[0].twist.linear.x > 0.0  # moving again
    n = len(c.cmds)
    c.at(1_800_000_000)  # 0.75 s without inputs
    spin_until(executor, lambda: len(c.cmds) > n and c.cmds[-1] == Twist())
    assert len(c.acks) == 1
