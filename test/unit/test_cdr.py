"""Unit tests for hawkeye_common.cdr against rclpy's own serializer (no ROS graph, no rclpy.init)."""

from __future__ import annotations

import struct

import pytest
from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, PoseStamped, Quaternion, Transform, Twist, Vector3
from hypothesis import given, settings
from hypothesis import strategies as st
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from conftest import corrupted
from hawkeye_common import cdr
from hawkeye_common import conversions as cv

_floats = st.floats(allow_nan=False, width=64)
_text = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=12)
_stamps = st.integers(-2**31 * 10**9, 2**31 * 10**9 - 1)
_point = st.builds(cdr.TrajectoryPoint,
                   st.lists(st.tuples(*[_floats] * cdr.TRANSFORM_FIELDS), max_size=4),
                   st.lists(st.tuples(*[_floats] * cdr.TWIST_FIELDS), max_size=4),
                   st.lists(st.tuples(*[_floats] * cdr.TWIST_FIELDS), max_size=3), _stamps)
_trajectories = st.builds(cdr.MultiDofTrajectory, _stamps, _text, st.lists(_text, max_size=5).map(tuple),
                          st.lists(_point, max_size=3).map(tuple))


def _message(traj: cdr.MultiDofTrajectory) -> MultiDOFJointTrajectory:
    """The same trajectory built from rclpy's message classes."""
    def twist(r: tuple[float, ...]) -> Twist:
        return Twist(linear=Vector3(x=r[0], y=r[1], z=r[2]), angular=Vector3(x=r[3], y=r[4], z=r[5]))

    msg = MultiDOFJointTrajectory()
    msg.header.stamp = cv.to_stamp(traj.stamp_ns)
    msg.header.frame_id = traj.frame_id
    msg.joint_names = list(traj.joint_names)
    for p in traj.points:
        sec, nanosec = divmod(p.time_from_start_ns, 10**9)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[Transform(translation=Vector3(x=r[0], y=r[1], z=r[2]),
                                  rotation=Quaternion(x=r[3], y=r[4], z=r[5], w=r[6])) for r in p.transforms],
            velocities=[twist(r) for r in p.velocities], accelerations=[twist(r) for r in p.accelerations],
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    return msg


def _plain(traj: cdr.MultiDofTrajectory) -> tuple:
    """The trajectory as tuples and lists, which compare by value."""
    return (traj.stamp_ns, traj.frame_id, tuple(traj.joint_names),
            [([tuple(r) for r in p.transforms], [tuple(r) for r in p.velocities], [tuple(r) for r in p.accelerations],
              p.time_from_start_ns) for p in traj.points])


@settings(max_examples=200, deadline=None)
@given(_trajectories)
def test_written_bytes_are_what_rclpy_reads_and_rclpy_bytes_read_back(traj: cdr.MultiDofTrajectory) -> None:
    data = cdr.multi_dof_trajectory(traj.stamp_ns, traj.frame_id, traj.joint_names, traj.points)
    msg = _message(traj)
    assert deserialize_message(data, MultiDOFJointTrajectory) == msg
    assert len(data) == len(serialize_message(msg))  # the same layout; rclpy leaves its padding bytes unset
    assert _plain(cdr.read_multi_dof_trajectory(serialize_message(msg))) == _plain(traj)
    assert cdr.header_stamp_ns(data) == traj.stamp_ns


def test_big_endian_data_read_as_it_says() -> None:
    # header {stamp 7 s 9 ns, frame "m"}, joint_names ["a"], one point: one transform, no twists, 2 s from start
    body = struct.pack(">iII2s", 7, 9, 2, b"m\x00") + bytes(2) + struct.pack(">II2s", 1, 2, b"a\x00") + bytes(2)
    body += struct.pack(">II", 1, 1) + bytes(4) + struct.pack(">7d", 1, 2, 3, 0, 0, 0, 1)  # doubles align to 8
    body += struct.pack(">IIiI", 0, 0, 2, 0)
    traj = cdr.read_multi_dof_trajectory(b"\x00\x00\x00\x00" + body)
    assert (traj.stamp_ns, traj.frame_id, traj.joint_names) == (7_000_000_009, "m", ("a",))
    assert list(traj.points[0].transforms) == [(1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0)]
    assert traj.points[0].time_from_start_ns == 2_000_000_000


def _sample() -> bytes:
    point = cdr.TrajectoryPoint([(1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0)] * 2, [(0.5, 0.0, 0.0, 0.0, 0.0, 0.1)] * 2)
    return cdr.multi_dof_trajectory(5, "map", ["usv_1/control_point", "usv_1/slot"], [point])


def test_every_truncation_is_refused() -> None:
    data = _sample()
    for n in range(len(data)):
        with pytest.raises(cdr.CdrError):
            cdr.read_multi_dof_trajectory(data[:n])


@settings(max_examples=300, deadline=None)
@given(corrupted(_sample()))
def test_corrupt_bytes_raise_cdr_error_or_read(data: bytes) -> None:
    try:
        cdr.read_multi_dof_trajectory(data)
    except cdr.CdrError:
        pass


def test_a_count_beyond_the_data_is_refused_before_anything_is_allocated() -> None:
    head = b"\x00\x01\x00\x00" + struct.pack("<iII", 0, 0, 1) + b"\x00" + bytes(3)
    with pytest.raises(cdr.CdrError, match="does not fit"):
        cdr.read_multi_dof_trajectory(head + struct.pack("<I", 2**32 - 1))


@pytest.mark.parametrize("data", [b"", b"\x00", b"\x01\x00\x00\x00" + bytes(8), b"\x00\x07\x00\x00" + bytes(8)])
def test_data_without_a_cdr_header_is_refused(data: bytes) -> None:
    with pytest.raises(cdr.CdrError, match="encapsulation"):
        cdr.header_stamp_ns(data)


def test_a_string_without_its_nul_or_not_utf8_is_refused() -> None:
    head = b"\x00\x01\x00\x00" + struct.pack("<iI", 0, 0)
    with pytest.raises(cdr.CdrError, match="NUL"):
        cdr.read_multi_dof_trajectory(head + struct.pack("<I", 3) + b"map" + bytes(16))
    with pytest.raises(cdr.CdrError, match="UTF-8"):
        cdr.read_multi_dof_trajectory(head + struct.pack("<I", 3) + b"\xff\xfe\x00" + bytes(16))


def test_a_time_beyond_int32_seconds_is_refused_by_the_writer() -> None:
    with pytest.raises(ValueError, match="int32 seconds"):
        cdr.multi_dof_trajectory(2**31 * 10**9, "map", [], [])


_odometries = st.builds(cdr.OdometryFields, _stamps, _text, _text, st.tuples(*[_floats] * cdr.POSE_FIELDS),
                        st.tuples(*[_floats] * cdr.TWIST_FIELDS), st.tuples(*[_floats] * cdr.COVARIANCE_FIELDS),
                        st.tuples(*[_floats] * cdr.COVARIANCE_FIELDS))


def _odometry_message(odom: cdr.OdometryFields) -> Odometry:
    msg = Odometry()
    msg.header.stamp = cv.to_stamp(odom.stamp_ns)
    msg.header.frame_id, msg.child_frame_id = odom.frame_id, odom.child_frame_id
    p = odom.pose
    msg.pose.pose.position = Point(x=p[0], y=p[1], z=p[2])
    msg.pose.pose.orientation = Quaternion(x=p[3], y=p[4], z=p[5], w=p[6])
    msg.pose.covariance = list(odom.pose_covariance)
    t = odom.twist
    msg.twist.twist = Twist(linear=Vector3(x=t[0], y=t[1], z=t[2]), angular=Vector3(x=t[3], y=t[4], z=t[5]))
    msg.twist.covariance = list(odom.twist_covariance)
    return msg


@settings(max_examples=200, deadline=None)
@given(_odometries)
def test_odometry_bytes_are_what_rclpy_reads_and_rclpy_bytes_read_back(odom: cdr.OdometryFields) -> None:
    data = cdr.odometry(odom)
    msg = _odometry_message(odom)
    assert deserialize_message(data, Odometry) == msg
    assert len(data) == len(serialize_message(msg))
    assert cdr.read_odometry(serialize_message(msg)) == odom
    for n in range(0, len(data), 7):
        with pytest.raises(cdr.CdrError):
            cdr.read_odometry(data[:n])


def test_odometry_fields_of_the_wrong_sizes_are_refused() -> None:
    with pytest.raises(ValueError, match="sizes"):
        cdr.odometry(cdr.OdometryFields(0, "map", "b", (0.0,) * 6, (0.0,) * 6))


@settings(max_examples=200, deadline=None)
@given(_stamps, _text, st.tuples(*[st.floats(width=64)] * cdr.POSE_FIELDS))
def test_pose_bytes_are_what_rclpy_reads_and_rclpy_bytes_read_back(stamp_ns: int, frame_id: str,
                                                                  pose: tuple[float, ...]) -> None:
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = cv.to_stamp(stamp_ns), frame_id
    msg.pose.position = Point(x=pose[0], y=pose[1], z=pose[2])
    msg.pose.orientation = Quaternion(x=pose[3], y=pose[4], z=pose[5], w=pose[6])
    data = cdr.pose_stamped(stamp_ns, frame_id, pose)
    back = deserialize_message(data, PoseStamped)
    assert back.header == msg.header
    assert _bits(back.pose.position, "xyz") + _bits(back.pose.orientation, "xyzw") == _bits_of(pose)
    stamp, frame, read = cdr.read_pose_stamped(serialize_message(msg))
    assert (stamp, frame, _bits_of(read)) == (stamp_ns, frame_id, _bits_of(pose))
    for n in range(len(data)):
        with pytest.raises(cdr.CdrError):
            cdr.read_pose_stamped(data[:n])


def _bits_of(values) -> list[bytes]:
    """The float64s' bytes: NaNs compare equal to themselves."""
    return [struct.pack("<d", v) for v in values]


def _bits(obj, names: str) -> list[bytes]:
    return _bits_of(getattr(obj, name) for name in names)
