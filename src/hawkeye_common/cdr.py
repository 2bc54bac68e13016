"""Serialized messages without message objects: the CDR (XCDR1, as Fast DDS and rosbag2 write it) of the graph's
busiest messages, trajectory_msgs/MultiDOFJointTrajectory, nav_msgs/Odometry and geometry_msgs/PoseStamped,
written from and read into floats.

rclpy builds a Python object per Transform and Twist and converts each field through the C API; for the planner's
references (about 20 Vector3s each) that cost more than the planning, and the sim's five odometries a step cost it
a fifth of its work. Publishers take these bytes as they take a message (rclpy's `publish_raw`), and subscribers
with `raw=True` hand them over unparsed. The layout follows the message definitions: a 4-byte encapsulation header
(0x0001 little-endian, 0x0000 big-endian), then each field in order, every primitive aligned to its size counted
from the end of that header, strings as a uint32 length with the terminating NUL, sequences as a uint32 count. The
wire carries the standard types: any ROS tool reads them.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"
_ENCAPSULATION = {b"\x00\x01": "<", b"\x00\x00": ">"}  # CDR_LE, CDR_BE
# Of a point: transforms (translation x y z, rotation x y z w), velocities and accelerations (linear, angular).
TRANSFORM_FIELDS, TWIST_FIELDS = 7, 6


class CdrError(ValueError):
    """Bytes that are not the CDR of the expected message type (truncated, a count beyond the data, bad text)."""


class _Writer:
    """Collects a struct format and its values; `data()` packs them at once (a pack per field cost more than the
    fields)."""

    def __init__(self) -> None:
        self.fmt: list[str] = []
        self.values: list = []
        self.size = 0  # bytes after the encapsulation header

    def align(self, size: int) -> None:
        pad = -self.size % size
        if pad:
            self.fmt.append(f"{pad}x")
            self.size += pad

    def uint32(self, value: int) -> None:
        self.align(4)
        self.fmt.append("I")
        self.values.append(value)
        self.size += 4

    def stamp(self, stamp_ns: int) -> None:
        sec = stamp_ns // 1_000_000_000
        if not -2**31 <= sec < 2**31:
            raise ValueError(f"time {stamp_ns} ns is beyond the int32 seconds of a ROS time")
        self.align(4)
        self.fmt.append("iI")
        self.values += (sec, stamp_ns % 1_000_000_000)
        self.size += 8

    def string(self, text: str) -> None:
        data = text.encode() + b"\x00"
        self.uint32(len(data))
        self.fmt.append(f"{len(data)}s")
        self.values.append(data)
        self.size += len(data)

    def float64s(self, values: Sequence[float]) -> None:
        self.align(8)
        self.fmt.append(f"{len(values)}d")
        self.values += values
        self.size += 8 * len(values)

    def data(self) -> bytes:
        return _ENCAPSULATION_LE + struct.pack("<" + "".join(self.fmt), *self.values)


class _Reader:
    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or bytes(data[:2]) not in _ENCAPSULATION:
            raise CdrError(f"no CDR encapsulation header (first bytes {bytes(data[:4]).hex() or 'none'})")
        self.data, self.pos, self.order = memoryview(data), 4, _ENCAPSULATION[bytes(data[:2])]

    def _take(self, size: int, align: int) -> int:
        start = self.pos + (-(self.pos - 4) % align)
        if start + size > len(self.data):
            raise CdrError(f"truncated: {size} bytes wanted at offset {start}, {len(self.data)} in all")
        self.pos = start + size
        return start

    def uint32(self) -> int:
        return struct.unpack_from(self.order + "I", self.data, self._take(4, 4))[0]

    def count(self, item_size: int) -> int:
        """A sequence's length, checked against the bytes left (each item at least `item_size` bytes)."""
        n = self.uint32()
        if n * item_size > len(self.data) - self.pos:
            raise CdrError(f"a sequence of {n} items does not fit in the {len(self.data) - self.pos} bytes left")
        return n

    def stamp_ns(self) -> int:
        sec, nanosec = struct.unpack_from(self.order + "iI", self.data, self._take(8, 4))
        return sec * 1_000_000_000 + nanosec

    def string(self) -> str:
        n = self.count(1)
        start = self._take(n, 1)
        raw = bytes(self.data[start:start + n])
        if n == 0 or raw[-1] != 0:
            raise CdrError("a string without its terminating NUL")
        try:
            return raw[:-1].decode()
        except UnicodeDecodeError as exc:
            raise CdrError(f"a string that is not UTF-8: {exc}") from None

    def rows(self, count: int, width: int) -> list[tuple[float, ...]]:
        """`count` rows of `width` float64s."""
        if count == 0:
            return []
        flat = struct.unpack_from(f"{self.order}{count * width}d", self.data, self._take(8 * count * width, 8))
        return [flat[k:k + width] for k in range(0, len(flat), width)]


@dataclass(frozen=True)
class TrajectoryPoint:
    """One MultiDOFJointTrajectoryPoint: rows of `transforms` (7 floats each), `velocities` and `accelerations` (6
    each; fields in the order of TRANSFORM_FIELDS, TWIST_FIELDS), and `time_from_start_ns`."""

    transforms: Sequence[Sequence[float]]
    velocities: Sequence[Sequence[float]]
    accelerations: Sequence[Sequence[float]] = ()
    time_from_start_ns: int = 0


@dataclass(frozen=True)
class MultiDofTrajectory:
    """A trajectory_msgs/MultiDOFJointTrajectory: its header's stamp and frame, joint names and points."""

    stamp_ns: int
    frame_id: str
    joint_names: tuple[str, ...]
    points: tuple[TrajectoryPoint, ...]


def multi_dof_trajectory(stamp_ns: int, frame_id: str, joint_names: Sequence[str],
                         points: Sequence[TrajectoryPoint]) -> bytes:
    """The CDR of a trajectory_msgs/MultiDOFJointTrajectory (what rclpy's serialize_message gives)."""
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    w.uint32(len(joint_names))
    for name in joint_names:
        w.string(name)
    w.uint32(len(points))
    for point in points:
        for rows, width in ((point.transforms, TRANSFORM_FIELDS), (point.velocities, TWIST_FIELDS),
                            (point.accelerations, TWIST_FIELDS)):
            w.uint32(len(rows))
            if len(rows):
                flat = [float(v) for row in rows for v in row]
                if len(flat) != width * len(rows):
                    raise ValueError(f"rows of {width} values expected, got {[len(row) for row in rows]}")
                w.float64s(flat)
        w.stamp(point.time_from_start_ns)
    return w.data()


def read_multi_dof_trajectory(data: bytes) -> MultiDofTrajectory:
    """The fields of a MultiDOFJointTrajectory's CDR; CdrError if the bytes are not one."""
    r = _Reader(data)
    stamp_ns = r.stamp_ns()
    frame_id = r.string()
    joint_names = tuple(r.string() for _ in range(r.count(5)))
    points = []
    for _ in range(r.count(4 * 3 + 8)):
        transforms = r.rows(r.count(8 * TRANSFORM_FIELDS), TRANSFORM_FIELDS)
        velocities = r.rows(r.count(8 * TWIST_FIELDS), TWIST_FIELDS)
        accelerations = r.rows(r.count(8 * TWIST_FIELDS), TWIST_FIELDS)
        points.append(TrajectoryPoint(transforms, velocities, accelerations, r.stamp_ns()))
    return MultiDofTrajectory(stamp_ns, frame_id, joint_names, tuple(points))


POSE_FIELDS, COVARIANCE_FIELDS = 7, 36  # a Pose (position x y z, orientation x y z w); a 6x6 row-major matrix


@dataclass(frozen=True)
class OdometryFields:
    """A nav_msgs/Odometry: `pose` (position x y z, orientation x y z w), `twist` (linear x y z, angular x y z) and
    their covariances (36 each, row-major)."""

    stamp_ns: int
    frame_id: str
    child_frame_id: str
    pose: tuple[float, ...]
    twist: tuple[float, ...]
    pose_covariance: tuple[float, ...] = (0.0,) * COVARIANCE_FIELDS
    twist_covariance: tuple[float, ...] = (0.0,) * COVARIANCE_FIELDS


def odometry(odom: OdometryFields) -> bytes:
    """The CDR of a nav_msgs/Odometry."""
    parts = (odom.pose, odom.pose_covariance, odom.twist, odom.twist_covariance)
    if tuple(map(len, parts)) != (POSE_FIELDS, COVARIANCE_FIELDS, TWIST_FIELDS, COVARIANCE_FIELDS):
        raise ValueError(f"odometry fields of sizes {tuple(map(len, parts))}, expected (7, 36, 6, 36)")
    w = _Writer()
    w.stamp(odom.stamp_ns)
    w.string(odom.frame_id)
    w.string(odom.child_frame_id)
    w.float64s([float(v) for part in parts for v in part])  # all float64: no padding between the four
    return w.data()


def read_odometry(data: bytes) -> OdometryFields:
    """The fields of an Odometry's CDR; CdrError if the bytes are not one."""
    r = _Reader(data)
    stamp_ns, frame_id, child_frame_id = r.stamp_ns(), r.string(), r.string()
    (v,) = r.rows(1, POSE_FIELDS + COVARIANCE_FIELDS + TWIST_FIELDS + COVARIANCE_FIELDS)
    a, b = POSE_FIELDS, POSE_FIELDS + COVARIANCE_FIELDS
    return OdometryFields(stamp_ns, frame_id, child_frame_id, v[:a], v[b:b + TWIST_FIELDS], v[a:b],
                          v[b + TWIST_FIELDS:])


def pose_stamped(stamp_ns: int, frame_id: str, pose: Sequence[float]) -> bytes:
    """The CDR of a geometry_msgs/PoseStamped; `pose`: position x y z, orientation x y z w."""
    if len(pose) != POSE_FIELDS:
        raise ValueError(f"a pose has {POSE_FIELDS} fields, got {len(pose)}")
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    w.float64s([float(v) for v in pose])
    return w.data()


def read_pose_stamped(data: bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, pose) of a PoseStamped's CDR; CdrError if the bytes are not one."""
    r = _Reader(data)
    stamp_ns, frame_id = r.stamp_ns(), r.string()
    return stamp_ns, frame_id, r.rows(1, POSE_FIELDS)[0]


def header_stamp_ns(data: bytes) -> int:
    """The header stamp (ns) of the CDR of any message that starts with a std_msgs/Header."""
    return _Reader(data).stamp_ns()
