"""Message <-> numpy conversion: the one place where ROS message types meet the pure cores.

Times are integer nanoseconds so that lockstep stamps match exactly. Angles in rad, positions in m (frame `map`).
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Quaternion, Transform, Twist, Vector3Stamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo, Image
from trajectory_msgs.msg import MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from hawkeye_common import topics
from hawkeye_common.camera_model import CameraIntrinsics
from hawkeye_common.interfaces import Reference, UavObservation
from hawkeye_common.rotations import rotation_zyx as rotation_from_euler  # body -> world, ZYX (shared with the cores)

WORLD_FRAME = "map"


class MessageError(ValueError):
    """A received message is malformed (wrong size, encoding, non-finite where a number is required)."""


# --- time -----------------------------------------------------------------------------------------------------
def to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def to_stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


# --- rotations (REP-103, ZYX: yaw, then pitch, then roll) ----------------------------------------------------
def quaternion_from_euler(roll: float, pitch: float, yaw: float) -> Quaternion:
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return Quaternion(
        x=sr * cp * cy - cr * sp * sy,
        y=cr * sp * cy + sr * cp * sy,
        z=cr * cp * sy - sr * sp * cy,
        w=cr * cp * cy + sr * sp * sy,
    )


def euler_from_quaternion(q: Quaternion) -> tuple[float, float, float]:
    """(roll, pitch, yaw) of a unit quaternion; raises MessageError if it is not finite or far from unit norm."""
    x, y, z, w = q.x, q.y, q.z, q.w
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if not math.isfinite(norm) or abs(norm - 1.0) > 1e-3:
        raise MessageError(f"orientation is not a unit quaternion (norm {norm})")
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


# --- USV poses ------------------------------------------------------------------------------------------------
def pose_stamped(stamp_ns: int, pose: np.ndarray | None, frame_id: str = WORLD_FRAME) -> PoseStamped:
    """A PoseStamped for pose [x, y, yaw]; `None` gives the "looked for, not seen" report: every field NaN."""
    msg = PoseStamped()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    if pose is None:
        nan = float("nan")
        msg.pose.position.x = msg.pose.position.y = msg.pose.position.z = nan
        msg.pose.orientation = Quaternion(x=nan, y=nan, z=nan, w=nan)
    else:
        msg.pose.position.x, msg.pose.position.y = float(pose[0]), float(pose[1])
        msg.pose.orientation = quaternion_from_euler(0.0, 0.0, float(pose[2]))
    return msg


def pose2d(msg: PoseStamped) -> np.ndarray | None:
    """[x, y, yaw] of a pose report, or None for a "not seen" report (NaN position). Raises MessageError if the
    message is neither (partly NaN, bad quaternion, wrong frame)."""
    p = msg.pose.position
    if math.isnan(p.x) and math.isnan(p.y):
        return None
    if not (math.isfinite(p.x) and math.isfinite(p.y)):
        raise MessageError(f"pose position is not finite: ({p.x}, {p.y})")
    if msg.header.frame_id != WORLD_FRAME:
        raise MessageError(f"pose frame_id is '{msg.header.frame_id}', expected '{WORLD_FRAME}'")
    _, _, yaw = euler_from_quaternion(msg.pose.orientation)
    return np.array([p.x, p.y, yaw])


# --- odometry -------------------------------------------------------------------------------------------------
def vector_stamped(stamp_ns: int, xy: np.ndarray, frame_id: str = WORLD_FRAME) -> Vector3Stamped:
    """A per-world-axis pair (x, y) as Vector3Stamped with z = 0."""
    msg = Vector3Stamped()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = frame_id
    msg.vector.x, msg.vector.y = float(xy[0]), float(xy[1])
    return msg


def odometry(stamp_ns: int, child_frame: str, position: np.ndarray, attitude: tuple[float, float, float],
             velocity_world: np.ndarray, angular_velocity_world: np.ndarray) -> Odometry:
    """Odometry: pose in `map`, twist in the child (body) frame as nav_msgs/Odometry specifies."""
    msg = Odometry()
    msg.header.stamp = to_stamp(stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    msg.child_frame_id = child_frame
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (float(v) for v in position)
    msg.pose.pose.orientation = quaternion_from_euler(*attitude)
    r_t = rotation_from_euler(*attitude).T
    lin, ang = r_t @ np.asarray(velocity_world, float), r_t @ np.asarray(angular_velocity_world, float)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y, msg.twist.twist.linear.z = (float(v) for v in lin)
    msg.twist.twist.angular.x, msg.twist.twist.angular.y, msg.twist.twist.angular.z = (float(v) for v in ang)
    return msg


def uav_observation(msg: Odometry) -> UavObservation:
    """The UAV's own state from its odometry (twist rotated back from the body frame to `map`)."""
    p, v = msg.pose.pose.position, msg.twist.twist.linear
    position = np.array([p.x, p.y, p.z])
    velocity_body = np.array([v.x, v.y, v.z])
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(velocity_body))):
        raise MessageError("UAV odometry has non-finite position or velocity")
    attitude = euler_from_quaternion(msg.pose.pose.orientation)
    return UavObservation(to_ns(msg.header.stamp), position, rotation_from_euler(*attitude) @ velocity_body, attitude)


def odometry_pose2d(msg: Odometry) -> np.ndarray:
    """[x, y, yaw] of an odometry message."""
    p = msg.pose.pose.position
    return np.array([p.x, p.y, euler_from_quaternion(msg.pose.pose.orientation)[2]])


def odometry_rates2d(msg: Odometry) -> np.ndarray:
    """[vx, vy, yaw rate] in the world frame of an odometry message (its twist is in the body frame)."""
    attitude = euler_from_quaternion(msg.pose.pose.orientation)
    v, w = msg.twist.twist.linear, msg.twist.twist.angular
    r = rotation_from_euler(*attitude)
    lin, ang = r @ np.array([v.x, v.y, v.z]), r @ np.array([w.x, w.y, w.z])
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


def _transform(xy: np.ndarray, yaw: float | None = None) -> Transform:
    t = Transform()
    t.translation.x, t.translation.y = float(xy[0]), float(xy[1])
    if yaw is None:
        t.rotation.w = 1.0
    else:
        t.rotation = quaternion_from_euler(0.0, 0.0, float(yaw))
    return t


def _twist(vxy: np.ndarray, yaw_rate: float = 0.0) -> Twist:
    t = Twist()
    t.linear.x, t.linear.y = float(vxy[0]), float(vxy[1])
    t.angular.z = float(yaw_rate)
    return t


def reference_msg(ref: Reference, usv_name: str) -> MultiDOFJointTrajectory:
    """The reference as one trajectory point: joints `<usv>/control_point`, `<usv>/slot`, `<usv>/intercept` (when
    known), `<usv>/hull` (its own hull state, when seen), then one per neighbour, `<usv>/neighbour/<other>`,
    `<usv>/give_way/<other>` or `<usv>/stand_on/<other>` by its share (hull states: pose in the transform, velocity
    and yaw rate in the twist), and `<usv>/obstacle/<other>` (hull centres). ValueError for a share that is none of
    the roles'."""
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = to_stamp(ref.stamp_ns)
    msg.header.frame_id = WORLD_FRAME
    known = ref.intercept is not None and bool(np.all(np.isfinite(ref.intercept)))
    msg.joint_names = [f"{usv_name}/{j}" for j in REFERENCE_JOINTS[: 3 if known else 2]]
    point = MultiDOFJointTrajectoryPoint()
    point.transforms = [_transform(ref.point), _transform(ref.slot)]
    point.velocities = [_twist(ref.velocity), _twist(ref.slot_velocity)]
    if known:
        point.transforms.append(_transform(ref.intercept))
        point.velocities.append(_twist(np.zeros(2)))
    if ref.own is not None:
        msg.joint_names.append(f"{usv_name}/{HULL_JOINT}")
        point.transforms.append(_transform(ref.own[:2], ref.own[2]))
        point.velocities.append(_twist(ref.own[3:5], ref.own[5]))
    if (len(ref.neighbours) != len(ref.neighbour_ids) or len(ref.neighbours) != len(ref.shares)
            or len(ref.obstacles) != len(ref.obstacle_ids)):
        raise ValueError("a neighbour or obstacle without its index, or a neighbour without its share")
    role_of = {share: role for role, share in NEIGHBOUR_ROLES.items()}
    unknown = sorted({float(x) for x in ref.shares} - set(role_of))
    if unknown:
        raise ValueError(f"neighbour shares {unknown} are none of {NEIGHBOUR_ROLES}")
    msg.joint_names += [f"{usv_name}/{role_of[float(x)]}/{topics.usv_name(i + 1)}"
                        for i, x in zip(ref.neighbour_ids, ref.shares)]
    point.transforms += [_transform(s[:2], s[2]) for s in ref.neighbours]
    point.velocities += [_twist(s[3:5], s[5]) for s in ref.neighbours]
    msg.joint_names += [f"{usv_name}/{OBSTACLE_JOINT}/{topics.usv_name(i + 1)}" for i in ref.obstacle_ids]
    point.transforms += [_transform(p) for p in ref.obstacles]
    point.velocities += [_twist(np.zeros(2)) for _ in ref.obstacle_ids]
    msg.points = [point]
    return msg


def reference(msg: MultiDOFJointTrajectory) -> Reference:
    """The Reference of a reference message (reference_msg); MessageError if it is malformed."""
    point = msg.points[0] if len(msg.points) == 1 else None
    n = len(msg.joint_names)
    if point is None or len(point.transforms) != n or len(point.velocities) != n or n < 2:
        raise MessageError("reference must hold one point with as many transforms and velocities as joint names "
                           f"({', '.join(REFERENCE_JOINTS)}, then the hull, neighbours and obstacles)")
    kinds = [name.split("/")[1] if name.count("/") >= 1 else "" for name in msg.joint_names]
    if kinds[:2] != list(REFERENCE_JOINTS[:2]):
        raise MessageError(f"reference joints must start with {REFERENCE_JOINTS[0]} and {REFERENCE_JOINTS[1]}, got "
                           f"{msg.joint_names[:2]}")
    unknown = sorted(set(kinds) - {*REFERENCE_JOINTS, HULL_JOINT, *NEIGHBOUR_ROLES, OBSTACLE_JOINT})
    if unknown:
        raise MessageError(f"reference joints of unknown kinds {unknown}")
    states = [kind == HULL_JOINT or kind in NEIGHBOUR_ROLES for kind in kinds]
    arr = np.array([[tf.translation.x, tf.translation.y,
                     euler_from_quaternion(tf.rotation)[2] if state else 0.0,
                     tw.linear.x, tw.linear.y, tw.angular.z]
                    for tf, tw, state in zip(point.transforms, point.velocities, states)])
    if not np.all(np.isfinite(arr)):
        raise MessageError("reference holds non-finite values")
    kinds_a = np.array(kinds)
    intercept = arr[2, :2] if n > 2 and kinds[2] == REFERENCE_JOINTS[2] else None
    own = arr[kinds_a == HULL_JOINT]
    if len(own) > 1:
        raise MessageError("reference holds more than one hull joint")
    try:
        ids = [topics.usv_index(name.rpartition("/")[2]) if kind in NEIGHBOUR_ROLES or kind == OBSTACLE_JOINT else -1
               for name, kind in zip(msg.joint_names, kinds)]
    except ValueError as exc:
        raise MessageError(f"reference joint names: {exc}") from None
    neighbour = np.isin(kinds_a, list(NEIGHBOUR_ROLES))
    return Reference(to_ns(msg.header.stamp), arr[0, :2], arr[0, 3:5], arr[1, :2], arr[1, 3:5], intercept,
                     own=own[0] if len(own) else None, neighbours=arr[neighbour],
                     shares=np.array([NEIGHBOUR_ROLES[k] for k in kinds_a[neighbour]]),
                     obstacles=arr[kinds_a == OBSTACLE_JOINT, :2],
                     neighbour_ids=tuple(i for i, k in zip(ids, neighbour) if k),
                     obstacle_ids=tuple(i for i, k in zip(ids, kinds) if k == OBSTACLE_JOINT))
