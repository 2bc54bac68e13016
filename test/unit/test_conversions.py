"""Unit tests for hawkeye_common.conversions (message <-> numpy; no ROS graph, no rclpy.init)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from geometry_msgs.msg import Quaternion, Transform, Twist
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from conftest import corrupted
from hawkeye_common import conversions as cv

G = 9.81  # m/s^2, the gravity of Eq. (9) (hawkeye_common.constants)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


def _random_angles(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 3) roll, pitch, yaw with |pitch| < pi/2 kept away from gimbal lock."""
    return np.column_stack([rng.uniform(-math.pi, math.pi, n), rng.uniform(-1.5, 1.5, n),
                            rng.uniform(-math.pi, math.pi, n)])


def _matrix_from_quaternion(q: tuple[float, float, float, float]) -> np.ndarray:
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def _matrix_zyx(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll) from the elementary rotations."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


# --- time -------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("ns", [0, 1, 999_999_999, 1_000_000_000, 12_345_678_901, 3_600_000_000_050])
def test_stamp_round_trip(ns: int) -> None:
    stamp = cv.to_stamp(ns)
    assert 0 <= stamp.nanosec < 1_000_000_000
    assert cv.to_ns(stamp) == ns


# --- rotations --------------------------------------------------------------------------------------------------
def test_quaternion_euler_round_trip() -> None:
    rng = np.random.default_rng(7)
    for roll, pitch, yaw in _random_angles(rng, 300):
        q = cv.quaternion_xyzw(roll, pitch, yaw)
        assert math.sqrt(sum(v * v for v in q)) == pytest.approx(1.0, abs=1e-12)
        out = np.array(cv.euler_from_xyzw(*q))
        np.testing.assert_allclose(_wrap(out - [roll, pitch, yaw]), 0.0, atol=1e-9)


def test_rotation_is_orthonormal_and_matches_quaternion() -> None:
    rng = np.random.default_rng(8)
    for roll, pitch, yaw in _random_angles(rng, 200):
        r = cv.rotation_from_euler(roll, pitch, yaw)
        np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(r, _matrix_from_quaternion(cv.quaternion_xyzw(roll, pitch, yaw)),
                                   atol=1e-12)
        np.testing.assert_allclose(r, _matrix_zyx(roll, pitch, yaw), atol=1e-12)


def test_pure_yaw_quaternion() -> None:
    q = cv.quaternion_xyzw(0.0, 0.0, 1.2)
    np.testing.assert_allclose(q, [0.0, 0.0, math.sin(0.6), math.cos(0.6)], atol=1e-15)


@pytest.mark.parametrize("q", [Quaternion(x=0.0, y=0.0, z=0.0, w=2.0), Quaternion(x=0.0, y=0.0, z=0.0, w=0.0),
                               Quaternion(x=math.nan, y=0.0, z=0.0, w=1.0)])
def test_non_unit_quaternion_raises(q: Quaternion) -> None:
    with pytest.raises(cv.MessageError, match="unit quaternion"):
        cv.euler_from_quaternion(q)


# --- USV poses --------------------------------------------------------------------------------------------------
def test_pose_round_trip() -> None:
    rng = np.random.default_rng(9)
    for k in range(50):
        pose = np.array([*rng.uniform(-100, 100, 2), rng.uniform(-math.pi, math.pi)])
        stamp = 1_000_000_007 * k
        msg = cv.pose_stamped(stamp, pose)
        assert msg.header.frame_id == "map"
        assert cv.to_ns(msg.header.stamp) == stamp
        out = cv.pose2d(msg)
        assert out is not None
        np.testing.assert_allclose(out[:2], pose[:2], rtol=0, atol=0)
        assert _wrap(out[2] - pose[2]) == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_array_equal(cv.pose2d(cv.pose_stamped_cdr(stamp, pose)), out)  # read without rclpy


def test_not_seen_report_is_all_nan_and_reads_back_as_none() -> None:
    msg = cv.pose_stamped(5_000, None)
    p, q = msg.pose.position, msg.pose.orientation
    assert all(math.isnan(v) for v in (p.x, p.y, p.z, q.x, q.y, q.z, q.w))
    assert msg.header.frame_id == "map" and cv.to_ns(msg.header.stamp) == 5_000
    assert cv.pose2d(msg) is None
    assert cv.pose2d(cv.pose_stamped_cdr(5_000, None)) is None


@pytest.mark.parametrize(("x", "y"), [(math.nan, 1.0), (1.0, math.nan), (math.inf, 1.0), (1.0, -math.inf)])
def test_partly_nan_position_raises(x: float, y: float) -> None:
    msg = cv.pose_stamped(0, np.array([0.0, 0.0, 0.3]))
    msg.pose.position.x, msg.pose.position.y = x, y
    with pytest.raises(cv.MessageError, match="not finite"):
        cv.pose2d(msg)
    with pytest.raises(cv.MessageError, match="not finite"):
        cv.pose2d(serialize_message(msg))


def test_nan_orientation_with_finite_position_raises() -> None:
    msg = cv.pose_stamped(0, np.array([1.0, 2.0, 0.3]))
    msg.pose.orientation = Quaternion(x=math.nan, y=math.nan, z=math.nan, w=math.nan)
    with pytest.raises(cv.MessageError):
        cv.pose2d(msg)


def test_wrong_frame_raises() -> None:
    msg = cv.pose_stamped(0, np.array([1.0, 2.0, 0.3]), frame_id="odom")
    with pytest.raises(cv.MessageError, match="odom"):
        cv.pose2d(msg)
    with pytest.raises(cv.MessageError, match="odom"):
        cv.pose2d(cv.pose_stamped_cdr(0, np.array([1.0, 2.0, 0.3]), frame_id="odom"))


@settings(max_examples=200, deadline=None)
@given(corrupted(cv.pose_stamped_cdr(5, np.array([1.0, 2.0, 0.3]))))
def test_corrupt_pose_bytes_raise_message_error_or_read(data: bytes) -> None:
    try:
        cv.pose2d(data)
    except cv.MessageError:
        pass


# --- odometry ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("attitude", [(0.2, -0.3, 1.1), (-0.05, 0.4, -2.8), (0.0, 0.0, 0.0)])
def test_odometry_round_trip_through_body_twist(attitude: tuple[float, float, float]) -> None:
    position = np.array([3.0, -4.0, 30.0])
    vel = np.array([1.0, -2.0, 0.5])
    ang = np.array([0.1, -0.2, 0.3])
    msg = cv.odometry(123_456_789_000, "uav/base_link", position, attitude, vel, ang)
    assert msg.header.frame_id == "map" and msg.child_frame_id == "uav/base_link"
    r = _matrix_zyx(*attitude)  # body -> world
    tw = msg.twist.twist
    np.testing.assert_allclose([tw.linear.x, tw.linear.y, tw.linear.z], r.T @ vel, atol=1e-12)
    np.testing.assert_allclose([tw.angular.x, tw.angular.y, tw.angular.z], r.T @ ang, atol=1e-12)
    obs = cv.uav_observation(msg)
    assert obs.stamp_ns == 123_456_789_000
    np.testing.assert_allclose(obs.position, position, rtol=0, atol=0)
    np.testing.assert_allclose(obs.velocity, vel, atol=1e-12)
    np.testing.assert_allclose(obs.attitude, attitude, atol=1e-12)
    roll, pitch, _ = attitude
    np.testing.assert_allclose(obs.acceleration_xy, [G * pitch, -G * roll], atol=1e-11)
    np.testing.assert_allclose(cv.odometry_pose2d(msg), [3.0, -4.0, attitude[2]], atol=1e-12)
    # Its CDR, read without rclpy, gives the same to the bit.
    data = cv.odometry_cdr(123_456_789_000, "uav/base_link", position, attitude, vel, ang)
    from_bytes = cv.uav_observation(data)
    assert from_bytes.stamp_ns == obs.stamp_ns and from_bytes.attitude == obs.attitude
    np.testing.assert_array_equal(np.r_[from_bytes.position, from_bytes.velocity], np.r_[obs.position, obs.velocity])
    np.testing.assert_array_equal(cv.odometry_pose2d(data), cv.odometry_pose2d(msg))
    np.testing.assert_array_equal(cv.odometry_rates2d(data), cv.odometry_rates2d(msg))


@settings(max_examples=200, deadline=None)
@given(corrupted(cv.odometry_cdr(5, "usv_1/base_link", np.array([1.0, 2.0, 0.0]), (0.0, 0.0, 0.4),
                                 np.array([0.5, 0.1, 0.0]), np.zeros(3))))
def test_corrupt_odometry_bytes_raise_message_error_or_read(data: bytes) -> None:
    for read in (cv.uav_observation, cv.odometry_pose2d, cv.odometry_rates2d):
        try:
            read(data)
        except cv.MessageError:
            pass


def test_uav_observation_rejects_non_finite() -> None:
    msg = cv.odometry(0, "uav/base_link", np.array([0.0, 0.0, 30.0]), (0.0, 0.0, 0.0), np.zeros(3), np.zeros(3))
    msg.twist.twist.linear.y = math.nan
    with pytest.raises(cv.MessageError):
        cv.uav_observation(msg)


# --- images -----------------------------------------------------------------------------------------------------
def test_image_round_trip() -> None:
    rgb = np.random.default_rng(10).integers(0, 256, size=(5, 7, 3), dtype=np.uint8)
    msg = cv.image_msg(42, "uav/camera_optical", rgb)
    assert (msg.height, msg.width, msg.step, msg.encoding) == (5, 7, 21, "rgb8")
    assert msg.header.frame_id == "uav/camera_optical" and cv.to_ns(msg.header.stamp) == 42
    out = cv.image_array(msg)
    assert out.shape == (5, 7, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out, rgb)


def test_image_with_row_padding() -> None:
    rgb = np.random.default_rng(12).integers(0, 256, size=(4, 3, 3), dtype=np.uint8)
    msg = cv.image_msg(0, "cam", rgb)
    padded = np.concatenate([rgb.reshape(4, 9), np.full((4, 3), 77, np.uint8)], axis=1)
    msg.step = 12
    msg.data = padded.tobytes()
    np.testing.assert_array_equal(cv.image_array(msg), rgb)


def test_image_msg_rejects_non_rgb8_array() -> None:
    with pytest.raises(ValueError):
        cv.image_msg(0, "cam", np.zeros((4, 4, 3), np.float32))
    with pytest.raises(ValueError):
        cv.image_msg(0, "cam", np.zeros((4, 4), np.uint8))


@pytest.mark.parametrize("encoding", ["bgr8", "mono8", "rgba8", ""])
def test_image_array_rejects_other_encodings(encoding: str) -> None:
    msg = cv.image_msg(0, "cam", np.zeros((2, 2, 3), np.uint8))
    msg.encoding = encoding
    with pytest.raises(cv.MessageError, match="encoding"):
        cv.image_array(msg)


@pytest.mark.parametrize("field", ["short_data", "long_data", "height", "width_step"])
def test_image_array_rejects_inconsistent_size(field: str) -> None:
    msg = cv.image_msg(0, "cam", np.zeros((4, 5, 3), np.uint8))
    if field == "short_data":
        msg.data = bytes(4 * 15 - 1)
    elif field == "long_data":
        msg.data = bytes(4 * 15 + 3)
    elif field == "height":
        msg.height = 5
    else:
        msg.width = 6  # step 15 < 6 * 3
    with pytest.raises(cv.MessageError):
        cv.image_array(msg)


def test_camera_info_uses_ros_pixel_convention() -> None:
    msg = cv.camera_info_msg(7, "cam", 512, 480, 214.81, 210.0, 256.0, 240.0)
    assert (msg.width, msg.height, msg.header.frame_id, cv.to_ns(msg.header.stamp)) == (512, 480, "cam", 7)
    np.testing.assert_allclose(np.array(msg.k).reshape(3, 3),
                               [[214.81, 0.0, 255.5], [0.0, 210.0, 239.5], [0.0, 0.0, 1.0]], rtol=0, atol=0)
    np.testing.assert_allclose(np.array(msg.p).reshape(3, 4),
                               [[214.81, 0.0, 255.5, 0.0], [0.0, 210.0, 239.5, 0.0], [0.0, 0.0, 1.0, 0.0]],
                               rtol=0, atol=0)
    np.testing.assert_array_equal(np.array(msg.r).reshape(3, 3), np.eye(3))
    np.testing.assert_array_equal(msg.d, np.zeros(5))
    intr = cv.camera_intrinsics(msg)  # back to the camera model's convention, pixel centres at +0.5
    assert (intr.width_px, intr.height_px, intr.fx, intr.fy, intr.cx, intr.cy) == (512, 480, 214.81, 210.0, 256.0,
                                                                                  240.0)
    msg.k[0] = 0.0
    with pytest.raises(cv.MessageError, match="intrinsics"):
        cv.camera_intrinsics(msg)


# --- references -------------------------------------------------------------------------------------------------
def _reference() -> cv.Reference:
    return cv.Reference(9_876_543_210, np.array([1.25, -3.5]), np.array([0.7, 0.1]), np.array([0.95, -3.5]),
                        np.array([1.0, 0.0]))


def test_reference_round_trip() -> None:
    ref = _reference()
    msg = cv.reference_msg(ref, "usv_3")
    assert msg.header.frame_id == "map"
    assert list(msg.joint_names) == ["usv_3/control_point", "usv_3/slot"]
    out = cv.reference(msg)
    assert out.stamp_ns == ref.stamp_ns
    for name in ("point", "velocity", "slot", "slot_velocity"):
        np.testing.assert_array_equal(getattr(out, name), getattr(ref, name))


def _broken(kind: str) -> MultiDOFJointTrajectory:
    """A valid reference message with one defect."""
    msg = cv.reference_msg(_reference(), "usv_1")
    if kind == "no_points":
        msg.points = []
    elif kind == "two_points":
        msg.points = [msg.points[0], MultiDOFJointTrajectoryPoint()]
    elif kind == "one_transform":
        msg.points[0].transforms = [Transform()]
    elif kind == "three_velocities":
        msg.points[0].velocities = [Twist(), Twist(), Twist()]
    elif kind == "nan_point":
        msg.points[0].transforms[0].translation.y = math.nan
    elif kind == "inf_velocity":
        msg.points[0].velocities[1].linear.x = math.inf
    return msg


@pytest.mark.parametrize("kind", ["no_points", "two_points", "one_transform", "three_velocities", "nan_point",
                                  "inf_velocity"])
def test_malformed_reference_raises(kind: str) -> None:
    with pytest.raises(cv.MessageError):
        cv.reference(_broken(kind))
    with pytest.raises(cv.MessageError):
        cv.reference_from_cdr(serialize_message(_broken(kind)))


def test_reference_with_intercept_round_trips_as_a_third_joint() -> None:
    ref = cv.Reference(5, np.array([1.0, 2.0]), np.array([0.5, 0.0]), np.array([0.7, 2.0]), np.array([0.5, 0.0]),
                       np.array([9.0, -1.0]))
    msg = cv.reference_msg(ref, "usv_2")
    assert msg.joint_names == ["usv_2/control_point", "usv_2/slot", "usv_2/intercept"]
    back = cv.reference(msg)
    np.testing.assert_array_equal(back.intercept, [9.0, -1.0])
    no_intercept = cv.Reference(5, ref.point, ref.velocity, ref.slot, ref.slot_velocity, np.array([np.nan, np.nan]))
    msg2 = cv.reference_msg(no_intercept, "usv_2")
    assert len(msg2.joint_names) == 2 and cv.reference(msg2).intercept is None


def _keeping_clear_reference() -> cv.Reference:
    return cv.Reference(5, np.array([1.0, 2.0]), np.array([0.5, 0.0]), np.array([0.7, 2.0]), np.array([0.5, 0.0]),
                        own=np.array([0.9, 2.0, 0.25, 0.5, 0.1, -0.2]),
                        neighbours=np.array([[4.0, 2.0, 3.0, -1.0, 0.0, 0.1], [0.0, -3.0, -1.5, 0.0, 1.2, 0.0],
                                             [-3.0, 2.5, 0.0, 0.3, 0.3, 0.0]]),
                        shares=np.array([0.5, 1.0, 0.0]), obstacles=np.array([[9.0, 9.0]]), neighbour_ids=(0, 2, 3),
                        obstacle_ids=(5,))


def test_keeping_clear_round_trips_as_hull_neighbour_and_obstacle_joints() -> None:
    ref = _keeping_clear_reference()
    msg = cv.reference_msg(ref, "usv_2")
    assert msg.joint_names == ["usv_2/control_point", "usv_2/slot", "usv_2/hull", "usv_2/neighbour/usv_1",
                               "usv_2/give_way/usv_3", "usv_2/stand_on/usv_4", "usv_2/obstacle/usv_6"]
    back = cv.reference(msg)
    np.testing.assert_allclose(back.own, ref.own, atol=1e-12)
    np.testing.assert_allclose(back.neighbours, ref.neighbours, atol=1e-12)
    np.testing.assert_array_equal(back.shares, ref.shares)
    np.testing.assert_array_equal(back.obstacles, ref.obstacles)
    assert back.neighbour_ids == (0, 2, 3) and back.obstacle_ids == (5,)


def test_a_share_that_is_no_role_is_refused() -> None:
    ref = _keeping_clear_reference()
    with pytest.raises(ValueError, match="shares"):
        cv.reference_msg(cv.Reference(**{**vars(ref), "shares": np.array([0.5, 0.7, 0.0])}), "usv_2")


def test_a_reference_with_an_unknown_joint_kind_is_malformed() -> None:
    msg = cv.reference_msg(_keeping_clear_reference(), "usv_2")
    msg.joint_names[3] = "usv_2/friend/usv_1"
    with pytest.raises(cv.MessageError, match="unknown kinds"):
        cv.reference(msg)
    msg.joint_names[3] = "usv_2/neighbour/boat_1"
    with pytest.raises(cv.MessageError, match="joint names"):
        cv.reference(msg)


_finite = st.floats(-cv.MAX_ABS_POSITION_M, cv.MAX_ABS_POSITION_M)
_speed = st.floats(-cv.MAX_ABS_SPEED_MPS, cv.MAX_ABS_SPEED_MPS)
_xy = st.tuples(_finite, _finite).map(np.array)
_vxy = st.tuples(_speed, _speed).map(np.array)
_state = st.tuples(_finite, _finite, st.floats(-math.pi, math.pi), _speed, _speed, _speed)


@st.composite
def _references(draw: st.DrawFn) -> cv.Reference:
    others = draw(st.lists(st.integers(0, 9), unique=True, max_size=5))
    k = draw(st.integers(0, len(others)))
    return cv.Reference(draw(st.integers(0, 2**31 * 10**9 - 1)), draw(_xy), draw(_vxy), draw(_xy), draw(_vxy),
                        draw(st.none() | _xy), own=draw(st.none() | _state.map(np.array)),
                        neighbours=np.array([draw(_state) for _ in others[:k]]).reshape(-1, 6),
                        shares=np.array([draw(st.sampled_from([0.0, 0.5, 1.0])) for _ in others[:k]]),
                        obstacles=np.array([draw(_xy) for _ in others[k:]]).reshape(-1, 2),
                        neighbour_ids=tuple(others[:k]), obstacle_ids=tuple(others[k:]))


def _fields(ref: cv.Reference) -> list:
    return [ref.stamp_ns, ref.neighbour_ids, ref.obstacle_ids] + [
        None if v is None else np.asarray(v).tolist() for v in (ref.point, ref.velocity, ref.slot, ref.slot_velocity,
                                                                ref.intercept, ref.own, ref.neighbours, ref.shares,
                                                                ref.obstacles)]


@settings(max_examples=150, deadline=None)
@given(_references())
def test_reference_bytes_read_the_same_through_rclpy_and_directly(ref: cv.Reference) -> None:
    data = cv.reference_cdr(ref, "usv_2")
    direct = cv.reference_from_cdr(data)
    assert _fields(direct) == _fields(cv.reference(deserialize_message(data, MultiDOFJointTrajectory)))
    assert _fields(direct)[:-6] == _fields(ref)[:-6]  # stamp, ids, point, velocity, slot (exact)
    if ref.own is not None:
        np.testing.assert_allclose(direct.own, ref.own, atol=1e-9)  # the yaw through a quaternion
    np.testing.assert_allclose(direct.neighbours, ref.neighbours, atol=1e-9)
    np.testing.assert_array_equal(direct.obstacles, ref.obstacles)


def test_values_no_boat_or_uav_has_are_refused_as_implausible() -> None:
    far, fast = 1.01 * cv.MAX_ABS_POSITION_M, 1.01 * cv.MAX_ABS_SPEED_MPS
    at = cv.MAX_ABS_POSITION_M
    assert cv.pose2d(cv.pose_stamped(0, np.array([at, -at, 0.0])))[:2].tolist() == [at, -at]  # the bound itself
    with pytest.raises(cv.ImplausibleError, match="pose position beyond"):
        cv.pose2d(cv.pose_stamped(0, np.array([0.0, far, 0.0])))
    with pytest.raises(cv.ImplausibleError, match="odometry position beyond"):
        cv.odometry_pose2d(cv.odometry(0, "usv_1/base_link", np.array([far, 0.0, 0.0]), (0.0, 0.0, 0.0),
                                       np.zeros(3), np.zeros(3)))
    with pytest.raises(cv.ImplausibleError, match="UAV odometry velocity beyond"):
        cv.uav_observation(cv.odometry(0, "uav/base_link", np.array([0.0, 0.0, 30.0]), (0.0, 0.0, 0.0),
                                       np.array([fast, 0.0, 0.0]), np.zeros(3)))
    with pytest.raises(cv.MessageError, match="not finite"):
        cv.odometry_pose2d(cv.odometry(0, "usv_1/base_link", np.array([math.nan, 0.0, 0.0]), (0.0, 0.0, 0.0),
                                       np.zeros(3), np.zeros(3)))
    slow = cv.Reference(0, np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    for field, value, what in (("point", np.array([far, 0.0]), "position"), ("velocity", np.array([0.0, fast]),
                                                                              "velocity")):
        with pytest.raises(cv.ImplausibleError, match=f"reference {what} beyond"):
            cv.reference_from_cdr(cv.reference_cdr(dataclasses.replace(slow, **{field: value}), "usv_1"))


@settings(max_examples=200, deadline=None)
@given(corrupted(cv.reference_cdr(_keeping_clear_reference(), "usv_2")))
def test_corrupt_reference_bytes_raise_message_error_or_read(data: bytes) -> None:
    try:
        cv.reference_from_cdr(data)
    except cv.MessageError:
        pass


def test_odometry_rates2d_turns_the_body_twist_back_to_the_world() -> None:
    msg = cv.odometry(5, "usv_1/base_link", np.array([1.0, 2.0, 0.0]), (0.0, 0.0, 1.1), np.array([0.7, -0.4, 0.0]),
                      np.array([0.0, 0.0, 0.3]))
    np.testing.assert_allclose(cv.odometry_rates2d(msg), [0.7, -0.4, 0.3], atol=1e-12)
