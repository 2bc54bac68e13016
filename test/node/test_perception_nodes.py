"""Node-level tests of the camera, the detector and the evaluator (private Context, messages in, messages out)."""

from __future__ import annotations

import json

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Header

from conftest import spin_until
from hawkeye_common import conversions as cv
from hawkeye_common.stage_node import StageNode
from hawkeye_common import topics
from hawkeye_common.diagnostics import RUN_COMPLETE
from hawkeye_common.topics import IMAGE_QOS, STATE_QOS
from hawkeye_perception.detector_node import DetectorStage
from hawkeye_sim.camera_node import CameraStage
from hawkeye_common.stage_runner import MALFORMED
from hawkeye_eval.evaluator_node import REPORT_AHEAD, REPORT_OVERTAKEN, REPORT_PENDING, EvaluatorNode

TRUTH = np.array([[-20.0, -2.5, 0.0], [-12.3, 7.52, 0.4], [-20.0, -7.5, -0.3], [-18.77, 2.5, 3.0]])


def _uav(stamp_ns: int, xy=(0.0, 0.0)) -> Odometry:
    return cv.odometry(stamp_ns, "uav/base_link", np.array([xy[0], xy[1], 30.0]), (0.0, 0.0, 0.0), np.zeros(3),
                       np.zeros(3))


def _gt(stamp_ns: int, i: int, pose) -> Odometry:
    return cv.odometry(stamp_ns, f"usv_{i}/base_link", np.array([pose[0], pose[1], 0.0]), (0.0, 0.0, pose[2]),
                       np.zeros(3), np.zeros(3))


def test_camera_renders_the_truth_and_the_detector_finds_it(ros_context, executor):
    camera, detector = StageNode(CameraStage, context=ros_context), StageNode(DetectorStage, context=ros_context)
    driver = rclpy.create_node("driver", context=ros_context)
    for n in (camera, detector, driver):
        executor.add_node(n)
    uav_pub = driver.create_publisher(Odometry, topics.UAV_ODOM, STATE_QOS)
    gt_pubs = [driver.create_publisher(Odometry, topics.ground_truth(i), STATE_QOS) for i in range(1, 5)]
    images, infos, poses = [], [], {i: [] for i in range(1, 5)}
    driver.create_subscription(Image, topics.IMAGE, images.append, IMAGE_QOS)
    driver.create_subscription(CameraInfo, topics.CAMERA_INFO, infos.append, STATE_QOS)
    for i in range(1, 5):
        driver.create_subscription(PoseStamped, topics.pose(i), poses[i].append, STATE_QOS)
    stamp = 250_000_000
    truth = TRUTH.copy()
    truth[3] = [60.0, 0.0, 0.0]  # outside the 71.5 m footprint: reported "not seen"

    def send() -> None:
        uav_pub.publish(_uav(stamp))
        for i, pub in enumerate(gt_pubs):
            pub.publish(_gt(stamp, i + 1, truth[i]))

    send()
    spin_until(executor, lambda: all(poses[i] for i in range(1, 5)), on_idle=send)
    assert images[0].encoding == "rgb8" and (images[0].width, images[0].height) == (512, 512)
    assert cv.to_ns(images[0].header.stamp) == stamp
    intr = cv.camera_intrinsics(infos[0])
    assert abs(intr.fx - 214.81) < 0.01 and intr.cx == 256.0
    for i in range(3):
        msg = poses[i + 1][0]
        assert cv.to_ns(msg.header.stamp) == stamp
        est = cv.pose2d(msg)
        np.testing.assert_allclose(est[:2], truth[i, :2], atol=0.01)
        assert abs(np.angle(np.exp(1j * (est[2] - truth[i, 2])))) < 0.02
    assert cv.pose2d(poses[4][0]) is None
    assert detector.stage.missing == [0, 0, 0, 1]


def _detector_rig(ros_context, executor):
    """A detector node and a driver with image, camera_info and UAV odometry publishers; the list the driver
    collects USV 1's pose reports in."""
    detector = StageNode(DetectorStage, context=ros_context)
    driver = rclpy.create_node("driver", context=ros_context)
    for n in (detector, driver):
        executor.add_node(n)
    img_pub = driver.create_publisher(Image, topics.IMAGE, IMAGE_QOS)
    info_pub = driver.create_publisher(CameraInfo, topics.CAMERA_INFO, STATE_QOS)
    uav_pub = driver.create_publisher(Odometry, topics.UAV_ODOM, STATE_QOS)
    got: list[PoseStamped] = []
    driver.create_subscription(PoseStamped, topics.pose(1), got.append, STATE_QOS)
    return detector, img_pub, info_pub, uav_pub, got


def test_detector_drops_a_malformed_image_and_keeps_going(ros_context, executor):
    detector, img_pub, info_pub, uav_pub, got = _detector_rig(ros_context, executor)
    info = cv.camera_info_msg(0, "cam", 512, 512, 214.81, 214.81, 256.0, 256.0)
    bad = cv.image_msg(0, "cam", np.zeros((512, 512, 3), np.uint8))
    bad.encoding = "bgr8"
    good = cv.image_msg(50_000_000, "cam", np.full((512, 512, 3), (28, 72, 118), np.uint8))

    def send() -> None:
        info_pub.publish(info)
        for img in (bad, good):
            info.header.stamp = img.header.stamp
            uav_pub.publish(_uav(cv.to_ns(img.header.stamp)))
            img_pub.publish(img)

    send()
    spin_until(executor, lambda: any(cv.to_ns(m.header.stamp) == 50_000_000 for m in got), on_idle=send)
    assert all(cv.to_ns(m.header.stamp) != 0 for m in got)  # the bgr8 frame produced no report
    assert cv.pose2d(got[-1]) is None  # an empty sea: not seen, nothing invented


def run_complete(stamp_ns: int, steps: int) -> DiagnosticArray:
    """The sim's end-of-run report as a stranger could send it too."""
    diag = DiagnosticArray()
    diag.header.stamp = cv.to_stamp(stamp_ns)
    diag.status = [DiagnosticStatus(name=RUN_COMPLETE, values=[
        KeyValue(key="steps", value=str(steps)), KeyValue(key="sim_time_s", value=str(stamp_ns * 1e-9)),
        KeyValue(key="stale_commands", value="0"), KeyValue(key="resent_steps", value="0"),
        KeyValue(key="pacing", value="lockstep"), KeyValue(key="wall_time_s", value="12.5")])]
    return diag


def test_evaluator_writes_metrics_from_ground_truth(ros_context, executor, tmp_path):
    out = tmp_path / "metrics.json"
    node = EvaluatorNode(context=ros_context, parameter_overrides=[Parameter("output", value=str(out)),
                                                                    Parameter("band_m", value=0.01)])
    driver = rclpy.create_node("driver", context=ros_context)
    for n in (node, driver):
        executor.add_node(n)
    uav_pub = driver.create_publisher(Odometry, topics.UAV_ODOM, STATE_QOS)
    gt_pubs = [driver.create_publisher(Odometry, topics.ground_truth(i), STATE_QOS) for i in range(1, 5)]
    ack_pubs = [driver.create_publisher(TwistStamped, topics.ack(i), STATE_QOS) for i in range(1, 5)]
    pose_pubs = [driver.create_publisher(PoseStamped, topics.pose(i), STATE_QOS) for i in range(1, 5)]
    diag_pub = driver.create_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
    done: list[int] = []
    driver.create_subscription(Header, topics.EVALUATOR_DONE, lambda m: done.append(cv.to_ns(m.stamp)), STATE_QOS)
    slots = np.array([[-5.0, -5.0], [-10.0, 10.0], [-10.0, -10.0], [-5.0, 5.0]])
    steps, dt_ns = 500, 100_000_000  # 50 s at 10 Hz; USV 2 is 0.5 m off its slot until t = 10 s

    def state(k: int) -> None:
        t = k * dt_ns
        leader = np.array([0.1 * k, 0.0])
        uav_pub.publish(_uav(t, leader))
        for i, pub in enumerate(gt_pubs):
            off = 0.5 if (i == 1 and k < 100) else 0.0
            pub.publish(_gt(t, i + 1, (*(leader + slots[i] + [off, 0.0]), 0.0)))
            a = TwistStamped()
            a.header.stamp = cv.to_stamp(t)
            a.twist.linear.x = 1.5 if k < 10 else 1.0
            ack_pubs[i].publish(a)

    spin_until(executor, lambda: gt_pubs[3].get_subscription_count() > 0 and diag_pub.get_subscription_count() > 0)
    for pub in (uav_pub, *gt_pubs, *pose_pubs):  # bytes that are none of these messages: dropped, nothing else
        pub.publish(b"\x00\x01\x00\x00\x07")
    for k in range(steps + 1):  # paced like lockstep: the next step once this one has been taken in
        state(k)
        # The evaluator has the whole step (no pose reports in this run, so "whole" = odometry, truth, acks) only
        # once it says so; pose reports are sent as "not seen".
        for i in range(1, 5):
            pose_pubs[i - 1].publish(cv.pose_stamped(k * dt_ns, None))
        spin_until(executor, lambda: k * dt_ns in done, on_idle=lambda: state(k))
        if k == 250:  # a stranger says the run is over in its middle: the next whole step refutes it
            diag_pub.publish(run_complete(k * dt_ns, k))
            spin_until(executor, lambda: node.final_stamp == 250 * dt_ns)
            diag_pub.publish(run_complete(249 * dt_ns, k))  # while that one is pending
            spin_until(executor, lambda: (topics.DIAGNOSTICS, REPORT_PENDING) in node.refused)
        if k == 260:  # far ahead of the run
            diag_pub.publish(run_complete(10**15, k))
            spin_until(executor, lambda: (topics.DIAGNOSTICS, REPORT_AHEAD) in node.refused)
        assert not node.finished.done()
    diag_pub.publish(run_complete(steps * dt_ns, steps))
    spin_until(executor, node.finished.done)
    assert node.finished.result() == 0
    assert node.refused == {**{("/" + t, MALFORMED): 1 for t in (topics.UAV_ODOM, *(
        f(i) for f in (topics.ground_truth, topics.pose) for i in range(1, 5)))},
        (topics.DIAGNOSTICS, REPORT_OVERTAKEN): 1, (topics.DIAGNOSTICS, REPORT_PENDING): 1,
        (topics.DIAGNOSTICS, REPORT_AHEAD): 1}
    m = json.loads(out.read_text())
    assert m["convergence_time_s"] == 10.0 and m["band_m"] == 0.01
    assert m["convergence_times_s"]["0.05"] == 10.0
    assert m["steady_state_max_error_m"] < 1e-9
    assert abs(m["saturation_fraction"] - 10 / 501) < 1e-12
    assert m["perception_rms_error_m"] is None  # every pose report said "not seen"
    assert m["missed_detections"] == 4 * (steps + 1)
    assert sorted(set(done)) == [k * dt_ns for k in range(steps + 1)]
    assert m["steps"] == steps + 1


def test_a_frame_that_comes_before_the_first_camera_info_is_detected_when_it_arrives(ros_context, executor):
    detector, img_pub, info_pub, uav_pub, got = _detector_rig(ros_context, executor)
    spin_until(executor, lambda: all(p.get_subscription_count() for p in (img_pub, info_pub, uav_pub)))
    img_pub.publish(cv.image_msg(0, "cam", np.full((512, 512, 3), (28, 72, 118), np.uint8)))
    uav_pub.publish(_uav(0))
    spin_until(executor, lambda: detector.runner.join._pending.get(0, {}).keys() == {"image", "uav"})
    assert got == []  # held: no intrinsics yet
    info_pub.publish(cv.camera_info_msg(0, "cam", 512, 512, 214.81, 214.81, 256.0, 256.0))
    spin_until(executor, lambda: len(got) >= 1)  # no re-send of the frame needed
    assert cv.to_ns(got[0].header.stamp) == 0


def test_camera_and_detector_with_the_harsh_camera_options(ros_context, executor):
    """The camera node with the sim's sea, wave texture, glint, blur and noise renders what its core renders, and
    the detector node with the harsh-scene options finds the hulls in it."""
    import math

    from hawkeye_common.appearance import default_hulls
    from hawkeye_common.scene import CameraConfig
    from hawkeye_sim.camera_sim import CameraSimulator, RenderConfig
    from hawkeye_sim.sea import RandomSea, SeaConfig

    render = dict(wave_texture_contrast=1.0, sun_azimuth_rad=-math.pi / 2, sun_elevation_rad=1.0,
                  glint_peak_dn=1000.0, noise_std_dn=2.0, exposure_s=0.01)
    sea = dict(spectrum="jonswap", hs_m=0.5, tp_s=3.0, direction_rad=0.5)
    camera = StageNode(CameraStage, context=ros_context,
                       parameter_overrides=[Parameter(k, value=v) for k, v in render.items()]
                       + [Parameter(f"sea.{k}", value=v) for k, v in sea.items()])
    detector = StageNode(DetectorStage, context=ros_context, parameter_overrides=[
        Parameter("detector.local_sea", value=True), Parameter("detector.reject_glint", value=True),
        Parameter("detector.min_area_ratio", value=0.9)])
    driver = rclpy.create_node("driver", context=ros_context)
    for n in (camera, detector, driver):
        executor.add_node(n)
    uav_pub = driver.create_publisher(Odometry, topics.UAV_ODOM, STATE_QOS)
    gt_pubs = [driver.create_publisher(Odometry, topics.ground_truth(i), STATE_QOS) for i in range(1, 5)]
    images, poses = [], {i: [] for i in range(1, 5)}
    driver.create_subscription(Image, topics.IMAGE, images.append, IMAGE_QOS)
    for i in range(1, 5):
        driver.create_subscription(PoseStamped, topics.pose(i), poses[i].append, STATE_QOS)
    stamp = 3_250_000_000
    velocity = np.array([1.2, 0.3, 0.0])

    def send() -> None:
        uav_pub.publish(cv.odometry(stamp, "uav/base_link", np.array([0.0, 0.0, 30.0]), (0.0, 0.0, 0.0), velocity,
                                    np.zeros(3)))
        for i, pub in enumerate(gt_pubs):
            x, y, yaw = TRUTH[i]
            pub.publish(cv.odometry(stamp, f"usv_{i + 1}/base_link", np.array([x, y, 0.0]), (0.0, 0.0, yaw),
                                    velocity, np.array([0.0, 0.0, 0.2])))

    send()
    spin_until(executor, lambda: all(poses[i] for i in range(1, 5)), on_idle=send)
    rates = np.column_stack((np.tile(velocity[:2], (4, 1)), np.full(4, 0.2)))
    core = CameraSimulator(RenderConfig(**render), CameraConfig(), default_hulls(4), (28, 72, 118),
                           RandomSea(SeaConfig(**sea)))
    expected = core.frame(stamp, np.array([0.0, 0.0, 30.0]), (0.0, 0.0, 0.0), TRUTH, velocity, rates)
    np.testing.assert_array_equal(cv.image_array(images[0]), expected)
    assert np.count_nonzero(np.all(expected == 255, axis=2)) > 100  # glints
    for i in range(1, 5):
        est = cv.pose2d(poses[i][0])
        np.testing.assert_allclose(est[:2], TRUTH[i - 1, :2], atol=0.03)


def test_camera_node_names_a_bad_realism_parameter(ros_context):
    import pytest

    from hawkeye_common.config import ConfigError

    for key, value in (("exposure_s", -0.01), ("occluder_polygon_m", [0.0, 0.0, 1.0, 0.0, 1.0]),
                       ("surface_step_px", 0)):
        with pytest.raises(ConfigError, match=key):
            StageNode(CameraStage, context=ros_context, parameter_overrides=[Parameter(key, value=value)])
