"""Message <-> numpy conversion: the one place where ROS message types meet the pure cores.

Times are integer nanoseconds so that lockstep stamps match exactly. Angles in rad, positions in m (frame `map`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Quaternion, Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image
from rclpy.serialization import deserialize_message
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_common import cdr, topics
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_common.interfaces import Reference, UavObservation
from hawkeye_common.rotations import rotation_zyx as rotation_from_euler  # body -> world, ZYX (shared with the cores)

WORLD_FRAME = "map"


class MessageError(ValueError):
    """A received message is malformed (wrong size, encoding, non-finite where a number is required)."""


class ImplausibleError(MessageError):
    """A received message is well formed but holds a value no real boat or UAV has (beyond MAX_ABS_POSITION_M or
    MAX_ABS_SPEED_MPS)."""


# The largest magnitudes a position (m) or a velocity (m/s, rad/s) read from a message may have: beyond any radio
# link's reach and any boat's or UAV's speed, and far below where the planner's and the controllers' arithmetic
# overflows (a pose at 1e300 m does).
MAX_ABS_POSITION_M = 1e6
MAX_ABS_SPEED_MPS = 1e3


def _plausible(what: str, positions: Sequence[float], speeds: Sequence[float] = ()) -> None:
    """ImplausibleError if a (finite) position or speed of `what` is beyond its bound."""
    if any(abs(v) > MAX_ABS_POSITION_M for v in positions):
        raise ImplausibleError(f"{what} position beyond +/-{MAX_ABS_POSITION_M:g} m: {tuple(positions)}")
    if any(abs(v) > MAX_ABS_SPEED_MPS for v in speeds):
        raise ImplausibleError(f"{what} velocity beyond +/-{MAX_ABS_SPEED_MPS:g} m/s or rad/s: {tuple(speeds)}")


# --- time -----------------------------------------------------------------------------------------------------
def to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def to_stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


# --- rotations (REP-103, ZYX: yaw, then pitch, then roll) ----------------------------------------------------
def quaternion_xyzw(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the unit quaternion of ZYX Euler angles."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy)


def euler_from_quaternion(q: Quaternion) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a unit quaternion; raises MessageError if it is not finite or far from unit norm."""
    return euler_from_xyzw(q.x, q.y, q.z, q.w)


def euler_from_xyzw(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """euler_from_quaternion of the quaternion (x, y, z, w)."""
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise MessageError(f"orientation is not a unit quaternion (norm {norm})")
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


# --- USV poses ------------------------------------------------------------------------------------------------
def pose_stamped_cdr(stamp_ns: int, pose: np.ndarray | None, frame_id: str = WORLD_FRAME) -> bytes:
    """A serialized PoseStamped (hawkeye_common.cdr) for pose [x, y, yaw]; `None` gives the "looked for, not seen"
    report: every field NaN."""
    fields = ((math.nan,) * cdr.POSE_FIELDS if pose is None
              else (float(pose[0]), float(pose[1]), 0.0, *quaternion_xyzw(0.0, 0.0, float(pose[2]))))
    return cdr.pose_stamped(stamp_ns, frame_id, fields)


def pose_stamped(stamp_ns: int, pose: np.ndarray | None, frame_id: str = WORLD_FRAME) -> PoseStamped:
    """pose_stamped_cdr as a message."""
    return deserialize_message(pose_stamped_cdr(stamp_ns, pose, frame_id), PoseStamped)


def pose_fields(msg: PoseStamped | bytes) -> tuple[int, str, tuple[float, ...]]:
    """(stamp ns, frame_id, pose [x y z qx qy qz qw]) of a PoseStamped or of its CDR; MessageError if the bytes are
    not one."""
    if isinstance(msg, bytes):
        try:
            return cdr.read_pose_stamped(msg)
        except cdr.CdrError as exc:
            raise MessageError(f"pose: {exc}") from None
    p, q = msg.pose.position, msg.pose.orientation
    return to_ns(msg.header.stamp), msg.header.frame_id, (p.x, p.y, p.z, q.x, q.y, q.z, q.w)


def pose2d(msg: PoseStamped | bytes) -> np.ndarray | None:
    """[x, y, yaw] of a pose report (a PoseStamped or its CDR), or None for a "not seen" report (NaN position).
    Raises MessageError if the message is neither (partly NaN, bad quaternion, wrong frame, not a PoseStamped)."""
    _, frame_id, pose = pose_fields(msg)
    return pose_report(frame_id, pose)


def pose_report(frame_id: str, pose: Sequence[float]) -> np.ndarray | None:
    """pose2d of a report's frame and pose fields (pose_fields)."""
    x, y = pose[0], pose[1]
    if math.isnan(x) and math.isnan(y):
        return None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise MessageError(f"pose position is not finite: ({x}, {y})")
    if frame_id != WORLD_FRAME:
        raise MessageError(f"pose frame_id is '{frame_id}', expected '{WORLD_FRAME}'")
    _plausible("pose", (x, y))
    return planar_pose(pose)


def planar_pose(pose: Sequence[float]) -> np.ndarray:
    """[x, y, yaw] of pose fields [x y z qx qy qz qw]; MessageError for a quaternion that is not a unit one."""
    return np.array([pose[0], pose[1], euler_from_xyzw(*pose[3:7])[2]])


# --- odometry -------------------------------------------------------------------------------------------------
def vector_stamped(stamp_ns: int, xy: np.ndarray, frame_id: str = WORLD_FRAME) -> Vector3Stamped:
    """A per-world-axis pair (x, y) as Vector3Stamped with z = 0."""
    msg = Vector3Stamped()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y = float(xy[0]), float(xy[1])
    return msg


def odometry_cdr(stamp_ns: int, child_frame: str, position: np.ndarray, attitude: tuple[float, float, float],
                 velocity_world: np.ndarray, angular_velocity_world: np.ndarray) -> bytes:
    """Odometry, serialized (hawkeye_common.cdr): pose in `map`, twist in the child (body) frame as nav_msgs/Odometry
    specifies."""
    r_t = rotation_from_euler(*attitude).T
    lin, ang = r_t @ np.asarray(velocity_world, float), r_t @ np.asarray(angular_velocity_world, float)
    pose = (*(float(v) for v in position), *quaternion_xyzw(*attitude))
    return cdr.odometry(cdr.OdometryFields(stamp_ns, WORLD_FRAME, child_frame, pose, (*lin.tolist(), *ang.tolist())))


def odometry(stamp_ns: int, child_frame: str, position: np.ndarray, attitude: tuple[float, float, float],
             velocity_world: np.ndarray, angular_velocity_world: np.ndarray) -> Odometry:
    """odometry_cdr as a message."""
    return deserialize_message(odometry_cdr(stamp_ns, child_frame, position, attitude, velocity_world,
                                            angular_velocity_world), Odometry)


def odometry_fields(msg: Odometry | bytes) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """(stamp ns, pose [x y z qx qy qz qw], twist [linear, angular]) of an Odometry or of its CDR; MessageError if
    the bytes are not one."""
    if isinstance(msg, bytes):
        try:
            odom = cdr.read_odometry(msg)
        except cdr.CdrError as exc:
            raise MessageError(f"odometry: {exc}") from None
        return odom.stamp_ns, odom.pose, odom.twist
    p, q, v, w = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist.linear, msg.twist.twist.angular
    return to_ns(msg.header.stamp), (p.x, p.y, p.z, q.x, q.y, q.z, q.w), (v.x, v.y, v.z, w.x, w.y, w.z)


def uav_observation(msg: Odometry | bytes) -> UavObservation:
    """The UAV's own state from its odometry or its CDR (twist rotated back from the body frame to `map`)."""
    stamp_ns, pose, twist = odometry_fields(msg)
    position = np.array(pose[:3])
    velocity_body = np.array(twist[:3])
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(velocity_body))):
        raise MessageError("UAV odometry has non-finite position or velocity")
    _plausible("UAV odometry", position, velocity_body)
    attitude = euler_from_xyzw(*pose[3:])
    return UavObservation(stamp_ns, position, rotation_from_euler(*attitude) @ velocity_body, attitude)


def odometry_pose2d(msg: Odometry | bytes) -> np.ndarray:
    """[x, y, yaw] of an odometry message or its CDR; MessageError for a non-finite or implausible position."""
    pose = odometry_fields(msg)[1]
    if not (math.isfinite(pose[0]) and math.isfinite(pose[1])):
        raise MessageError(f"odometry position is not finite: ({pose[0]}, {pose[1]})")
    _plausible("odometry", pose[:2])
    return planar_pose(pose)


def odometry_rates2d(msg: Odometry | bytes) -> np.ndarray:
    """[vx, vy, yaw rate] in the world frame of an odometry message or its CDR (its twist is in the body frame)."""
    _, pose, twist = odometry_fields(msg)
    r = rotation_from_euler(*euler_from_xyzw(*pose[3:]))
    lin, ang = r @ np.array(twist[:3]), r @ np.array(twist[3:])
    return np.array([lin[0], lin[1], ang[2]])


# --- images ---------------------------------------------------------------------------------------------------
def image_msg(stamp_ns: int, frame_id: str, rgb: np.ndarray) -> Image:
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) uint8 array, got {rgb.shape} {rgb.dtype}")
    msg = Image()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.height, msg.width = int(rgb.shape[0]), int(rgb.shape[1])
    msg.encoding = "rgb8"
    msg.is_bigendian = 0
    msg.step = msg.width * 3
    msg.data = np.ascontiguousarray(rgb).tobytes()
    return msg


def image_array(msg: Image) -> np.ndarray:
    """(H, W, 3) uint8 view of an rgb8 Image; raises MessageError on another encoding or an inconsistent size."""
    if msg.encoding != "rgb8":
        raise MessageError(f"image encoding '{msg.encoding}' is not supported (expected rgb8)")
    if msg.step < msg.width * 3 or len(msg.data) != msg.step * msg.height:
        raise MessageError(f"image data is {len(msg.data)} bytes, expected step {msg.step} x height {msg.height}")
    buf = np.frombuffer(msg.data, np.uint8).reshape(msg.height, msg.step)
    return buf[:, : msg.width * 3].reshape(msg.height, msg.width, 3)


def camera_info_msg(stamp_ns: int, frame_id: str, width: int, height: int, fx: float, fy: float, cx: float,
                    cy: float) -> CameraInfo:
    """CameraInfo in ROS's pixel convention (pixel centres at integer coordinates), so cx_ros = cx - 0.5."""
    msg = CameraInfo()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.width, msg.height = width, height
    msg.distortion_model = "plumb_bob"
    msg.d = [0.0] * 5
    cxr, cyr = cx - 0.5, cy - 0.5
    msg.k = [fx, 0.0, cxr, 0.0, fy, cyr, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [fx, 0.0, cxr, 0.0, 0.0, fy, cyr, 0.0, 0.0, 0.0, 1.0, 0.0]
    return msg


def camera_intrinsics(msg: CameraInfo) -> CameraIntrinsics:
    """The intrinsics of a CameraInfo (the inverse of camera_info_msg: ROS puts pixel centres at integers, the
    camera model at +0.5); raises MessageError if they are unusable."""
    k = msg.k
    if msg.width == 0 or msg.height == 0 or k[0] <= 0 or k[4] <= 0:
        raise MessageError(f"camera_info has no usable intrinsics (size {msg.width}x{msg.height}, K {list(k)})")
    return CameraIntrinsics(int(msg.width), int(msg.height), float(k[0]), float(k[4]), float(k[2]) + 0.5,
                            float(k[5]) + 0.5)


# --- planner -> controller reference ----------------------------------------------------------------------------
REFERENCE_JOINTS = ("control_point", "slot", "intercept")
# Then "<usv>/hull" (its own hull state), "<usv>/<role>/<other>" (hull states of the neighbours, by this USV's
# share of avoiding each), "<usv>/obstacle/<other>".
HULL_JOINT, OBSTACLE_JOINT = "hull", "obstacle"
NEIGHBOUR_ROLES = {"neighbour": 0.5, "give_way": 1.0, "stand_on": 0.0}


def _reference_rows(ref: Reference, usv_name: str) -> tuple[list[str], list[tuple[float, ...]],
                                                            list[tuple[float, ...]]]:
    """The joint names, transforms (7 floats each) and velocities (6 each) of reference_msg's one point."""
    if (len(ref.neighbours) != len(ref.neighbour_ids) or len(ref.neighbours) != len(ref.shares)
            or len(ref.obstacles) != len(ref.obstacle_ids)):
        raise ValueError("a neighbour or obstacle without its index, or a neighbour without its share")
    role_of = {share: role for role, share in NEIGHBOUR_ROLES.items()}
    unknown = sorted({float(x) for x in ref.shares} - set(role_of))
    if unknown:
        raise ValueError(f"neighbour shares {unknown} are none of {NEIGHBOUR_ROLES}")
    known = ref.intercept is not None and bool(np.all(np.isfinite(ref.intercept)))
    names = [f"{usv_name}/{j}" for j in REFERENCE_JOINTS[: 3 if known else 2]]
    # Rows [x, y, yaw or None, vx, vy, yaw rate]: a pose's yaw goes into the rotation, None leaves it the identity.
    rows: list[list[Any]] = [[*ref.point[:2].tolist(), None, *ref.velocity[:2].tolist(), 0.0],
                             [*ref.slot[:2].tolist(), None, *ref.slot_velocity[:2].tolist(), 0.0]]
    if known:
        rows.append([*ref.intercept[:2].tolist(), None, 0.0, 0.0, 0.0])  # type: ignore[index]
    if ref.own is not None:
        names.append(f"{usv_name}/{HULL_JOINT}")
        rows.append(ref.own[:6].tolist())
    names += [f"{usv_name}/{role_of[float(x)]}/{topics.usv_name(i + 1)}"
              for i, x in zip(ref.neighbour_ids, ref.shares)]
    rows += np.asarray(ref.neighbours)[:, :6].tolist()
    names += [f"{usv_name}/{OBSTACLE_JOINT}/{topics.usv_name(i + 1)}" for i in ref.obstacle_ids]
    rows += [[*p[:2], None, 0.0, 0.0, 0.0] for p in np.asarray(ref.obstacles).tolist()]
    transforms = [(x, y, 0.0, *((0.0, 0.0, 0.0, 1.0) if yaw is None else quaternion_xyzw(0.0, 0.0, yaw)))
                  for x, y, yaw, _, _, _ in rows]
    velocities = [(vx, vy, 0.0, 0.0, 0.0, w) for _, _, _, vx, vy, w in rows]
    return names, transforms, velocities


def reference_cdr(ref: Reference, usv_name: str) -> bytes:
    """reference_msg, serialized (hawkeye_common.cdr): what the planner publishes."""
    names, transforms, velocities = _reference_rows(ref, usv_name)
    return cdr.multi_dof_trajectory(ref.stamp_ns, WORLD_FRAME, names, [cdr.TrajectoryPoint(transforms, velocities)])


def reference_msg(ref: Reference, usv_name: str) -> MultiDOFJointTrajectory:
    """The reference as one trajectory point: joints `<usv>/control_point`, `<usv>/slot`, `<usv>/intercept` (when
    known), `<usv>/hull` (its own hull state, when seen), then one per neighbour, `<usv>/neighbour/<other>`,
    `<usv>/give_way/<other>` or `<usv>/stand_on/<other>` by its share (hull states: pose in the transform, velocity
    and yaw rate in the twist), and `<usv>/obstacle/<other>` (hull centres). ValueError for a share that is none of
    the roles'."""
    return deserialize_message(reference_cdr(ref, usv_name), MultiDOFJointTrajectory)


def reference(msg: MultiDOFJointTrajectory) -> Reference:
    """The Reference of a reference message (reference_msg); MessageError if it is malformed."""
    points = [([(t.translation.x, t.translation.y, t.translation.z, t.rotation.x, t.rotation.y, t.rotation.z,
                 t.rotation.w) for t in p.transforms],
               [(v.linear.x, v.linear.y, v.linear.z, v.angular.x, v.angular.y, v.angular.z) for v in p.velocities])
              for p in msg.points]
    return _reference(to_ns(msg.header.stamp), list(msg.joint_names), points)


def reference_from_cdr(data: bytes) -> Reference:
    """The Reference of a serialized reference message (reference_cdr); MessageError if it is malformed."""
    try:
        traj = cdr.read_multi_dof_trajectory(data)
    except cdr.CdrError as exc:
        raise MessageError(f"reference: {exc}") from None
    return _reference(traj.stamp_ns, list(traj.joint_names), [(p.transforms, p.velocities) for p in traj.points])


def _reference(stamp_ns: int, joint_names: list[str], points: list[tuple[Sequence, Sequence]]) -> Reference:
    """The Reference of a reference message's joint names and points' (transforms, velocities) rows."""
    n = len(joint_names)
    if len(points) != 1 or len(points[0][0]) != n or len(points[0][1]) != n or n < 2:
        raise MessageError("reference must hold one point with as many transforms and velocities as joint names "
                           f"({', '.join(REFERENCE_JOINTS)}, then the hull, neighbours and obstacles)")
    transforms, velocities = points[0]
    kinds = [name.split("/")[1] if name.count("/") >= 1 else "" for name in joint_names]
    if kinds[:2] != list(REFERENCE_JOINTS[:2]):
        raise MessageError(f"reference joints must start with {REFERENCE_JOINTS[0]} and {REFERENCE_JOINTS[1]}, got "
                           f"{joint_names[:2]}")
    unknown = sorted(set(kinds) - {*REFERENCE_JOINTS, HULL_JOINT, *NEIGHBOUR_ROLES, OBSTACLE_JOINT})
    if unknown:
        raise MessageError(f"reference joints of unknown kinds {unknown}")
    rows = [(tf[0], tf[1], euler_from_xyzw(*tf[3:7])[2] if kind == HULL_JOINT or kind in NEIGHBOUR_ROLES else 0.0,
             tw[0], tw[1], tw[5]) for tf, tw, kind in zip(transforms, velocities, kinds)]
    if not all(math.isfinite(v) for row in rows for v in row):
        raise MessageError("reference holds non-finite values")
    _plausible("reference", [v for row in rows for v in row[:2]], [v for row in rows for v in row[3:]])
    intercept = np.array(rows[2][:2]) if n > 2 and kinds[2] == REFERENCE_JOINTS[2] else None
    own = [row for row, kind in zip(rows, kinds) if kind == HULL_JOINT]
    if len(own) > 1:
        raise MessageError("reference holds more than one hull joint")
    others = [k for k, kind in enumerate(kinds) if kind in NEIGHBOUR_ROLES or kind == OBSTACLE_JOINT]
    try:
        ids = {k: topics.usv_index(joint_names[k].rpartition("/")[2]) for k in others}
    except ValueError as exc:
        raise MessageError(f"reference joint names: {exc}") from None
    neighbours = [k for k in others if kinds[k] in NEIGHBOUR_ROLES]
    obstacles = [k for k in others if kinds[k] == OBSTACLE_JOINT]
    return Reference(stamp_ns, np.array(rows[0][:2]), np.array(rows[0][3:5]), np.array(rows[1][:2]),
                     np.array(rows[1][3:5]), intercept, own=np.array(own[0]) if own else None,
                     neighbours=np.array([rows[k] for k in neighbours]).reshape(-1, 6),
                     shares=np.array([NEIGHBOUR_ROLES[kinds[k]] for k in neighbours]),
                     obstacles=np.array([rows[k][:2] for k in obstacles]).reshape(-1, 2),
                     neighbour_ids=tuple(ids[k] for k in neighbours), obstacle_ids=tuple(ids[k] for k in obstacles))
