"""Live view in Foxglove: a node that serves the running graph over the Foxglove WebSocket protocol.

    python3 scripts/bringup.py --foxglove 127.0.0.1:8765 ...      (the launcher starts it beside the graph)
    hawkeye foxglove [--address HOST:PORT] [--use-sim-time] [--params-file F]   (alone: hawkeye_tools.foxglove_verb)

The server is foxglove-sdk's (subprotocol foxglove.sdk.v1). Each topic of the graph is a channel of CDR messages
with its ros2msg schema (the definition rosbag2 writes into MCAP), passed through as it comes: a topic is
subscribed only while a client subscribes to its channel, best effort but for latched topics. Two channels are the
view's own, derived from the UAV's odometry, the USVs' ground truth and references: `/hawkeye/scene`
(foxglove.SceneUpdate: each hull, its reference point and its slot in `map`) and `/hawkeye/formation_error` (JSON:
each USV's formation error e_i = p_i - (p_A + delta_i) as the evaluator computes it). On sim time the server
broadcasts /clock's time. Open Foxglove, connect to ws://HOST:PORT and import docs/foxglove/hawkeye_layout.json.
"""

from __future__ import annotations

import sys
import threading
from dataclasses import dataclass
from typing import Any

import foxglove
import numpy as np
from foxglove import Channel, Schema
from foxglove.channels import SceneUpdateChannel
from foxglove.websocket import Capability, ServerListener
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from trajectory_msgs.msg import MultiDOFJointTrajectory

from hawkeye_bag.messages import message_class, message_definition
from hawkeye_common import conversions as cv
from hawkeye_common import topics
from hawkeye_common.appearance import DEFAULT_HULL_COLOURS
from hawkeye_common.config import ConfigError, Params, param, require_positive
from hawkeye_common.interfaces import Reference
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_common.stage_runner import MALFORMED
from hawkeye_eval.metrics import formation_errors
from hawkeye_planner.formation import FormationConfig
from hawkeye_tools.recording import subscription_qos

NODE_NAME = "foxglove"
SCENE_TOPIC = "/hawkeye/scene"
ERROR_TOPIC = "/hawkeye/formation_error"
WORLD_FRAME = "map"
HULL_M = (2.0, 1.0, 0.5)  # length, beam and height of the hull boxes in the scene
SLOT_SIZE_M, REFERENCE_SIZE_M = 0.6, 0.3  # of the spheres that show them
ERROR_SCHEMA = {
    "type": "object", "title": "hawkeye.FormationError",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "error_m": {"type": "array", "items": {"type": "number"}, "description": "|e_i| of each USV [m]"},
        "error_x_m": {"type": "array", "items": {"type": "number"}, "description": "e_i along x [m]"},
        "error_y_m": {"type": "array", "items": {"type": "number"}, "description": "e_i along y [m]"},
        "max_error_m": {"type": "number", "description": "max_i |e_i| [m]"}}}


@dataclass(frozen=True)
class FoxgloveConfig:
    """Parameters of the Foxglove bridge node (besides the formation, `formation.*`, for the derived views)."""

    address: str = param("127.0.0.1:8765", "HOST:PORT the Foxglove WebSocket server listens on (port 0: any free "
                         "one, which the node logs)")
    discovery_period_s: float = param(0.2, "period of the poll that finds new topics and the clients' "
                                      "subscriptions", "s")
    depth: int = param(10, "queue of each topic's subscription: how many messages a slow view may fall behind by")

    def __post_init__(self) -> None:
        require_positive(self, "discovery_period_s", "depth")
        try:
            host_port(self.address)
        except ValueError as exc:
            raise ConfigError("address", str(exc)) from None


def host_port(address: str) -> tuple[str, int]:
    """(host, port) of "HOST:PORT"; ValueError naming what is wrong."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ValueError(f"must be HOST:PORT with a port in [0, 65535], got {address!r}")
    return host.strip("[]"), int(port)


def configure(params: Params) -> tuple[FoxgloveConfig, FormationConfig]:
    """The bridge node's parameters (all it declares)."""
    return params.config(FoxgloveConfig), params.config(FormationConfig, "formation.")


def _colour(i: int, alpha: float = 1.0) -> Any:
    from foxglove.messages import Color

    r, g, b = DEFAULT_HULL_COLOURS[i % len(DEFAULT_HULL_COLOURS)]
    return Color(r=r / 255, g=g / 255, b=b / 255, a=alpha)


def _pose(x: float, y: float, z: float = 0.0, yaw: float = 0.0) -> Any:
    from foxglove.messages import Pose, Quaternion, Vector3

    qx, qy, qz, qw = cv.quaternion_xyzw(0.0, 0.0, yaw)
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))


@dataclass(frozen=True)
class StepView:
    """What the view shows of one step (m, rad; `map`): the formation errors (ERROR_SCHEMA's fields) and, per USV,
    its hull pose [x, y, yaw], its slot and its newest reference point (None before the first)."""

    stamp_ns: int
    errors: dict[str, Any]
    hulls: np.ndarray
    slots: np.ndarray
    references: list[np.ndarray | None]


class FormationView:
    """The derived views: fed the UAV's odometry, the USVs' ground truth (any order, by stamp) and references, it
    gives a step's StepView once the UAV and every hull of the step are in."""

    def __init__(self, slots: np.ndarray, keep: int = 50) -> None:
        self.slots = np.asarray(slots, dtype=float)
        self.n = len(self.slots)
        self.keep = keep  # steps held while they wait for their other messages
        self._leader: dict[int, np.ndarray] = {}
        self._hulls: dict[int, dict[int, np.ndarray]] = {}
        self.references: dict[int, Reference] = {}  # the newest of each USV

    def take_uav(self, stamp_ns: int, xy: np.ndarray) -> StepView | None:
        self._leader[stamp_ns] = np.asarray(xy[:2], dtype=float)
        return self._complete(stamp_ns)

    def take_hull(self, stamp_ns: int, i: int, pose: np.ndarray) -> StepView | None:
        self._hulls.setdefault(stamp_ns, {})[i] = np.asarray(pose[:3], dtype=float)
        return self._complete(stamp_ns)

    def take_reference(self, i: int, ref: Reference) -> None:
        self.references[i] = ref

    def _complete(self, stamp_ns: int) -> StepView | None:
        for table in (self._leader, self._hulls):
            for old in sorted(table)[:-self.keep]:
                del table[old]
        hulls = self._hulls.get(stamp_ns, {})
        if stamp_ns not in self._leader or len(hulls) < self.n:
            return None
        poses = np.array([hulls[i] for i in range(self.n)])
        leader = self._leader.pop(stamp_ns)
        del self._hulls[stamp_ns]
        e = formation_errors(leader[None, :], poses[None, :, :2], self.slots)[0]
        norms = np.hypot(e[:, 0], e[:, 1])
        errors = {"timestamp": {"sec": stamp_ns // 1_000_000_000, "nsec": stamp_ns % 1_000_000_000},
                  "error_m": norms.tolist(), "error_x_m": e[:, 0].tolist(), "error_y_m": e[:, 1].tolist(),
                  "max_error_m": float(norms.max())}
        refs = [self.references[i].point if i in self.references else None for i in range(self.n)]
        return StepView(stamp_ns, errors, poses, leader + self.slots, refs)


def scene_update(step: StepView) -> Any:
    """The step as a foxglove.SceneUpdate: per USV an entity, its hull (a box), its slot (a faint sphere), its
    reference point and its name."""
    from foxglove.messages import (Color, CubePrimitive, SceneEntity, SceneUpdate, SpherePrimitive, TextPrimitive,
                                   Timestamp, Vector3)

    stamp = Timestamp(sec=step.stamp_ns // 1_000_000_000, nsec=step.stamp_ns % 1_000_000_000)

    def sphere(xy: np.ndarray, size_m: float, colour: Any) -> Any:
        return SpherePrimitive(pose=_pose(float(xy[0]), float(xy[1])), size=Vector3(x=size_m, y=size_m, z=size_m),
                               color=colour)

    entities = []
    for i, ((x, y, yaw), slot, ref) in enumerate(zip(step.hulls, step.slots, step.references)):
        name = topics.usv_name(i + 1)
        spheres = [sphere(slot, SLOT_SIZE_M, _colour(i, 0.3))]
        if ref is not None:
            spheres.append(sphere(ref, REFERENCE_SIZE_M, _colour(i)))
        entities.append(SceneEntity(
            timestamp=stamp, frame_id=WORLD_FRAME, id=name, spheres=spheres,
            cubes=[CubePrimitive(pose=_pose(float(x), float(y), HULL_M[2] / 2, float(yaw)),
                                 size=Vector3(x=HULL_M[0], y=HULL_M[1], z=HULL_M[2]), color=_colour(i))],
            texts=[TextPrimitive(pose=_pose(float(x), float(y), 1.5), billboard=True, font_size=14.0,
                                 scale_invariant=True, color=Color(r=1.0, g=1.0, b=1.0, a=1.0), text=name)]))
    return SceneUpdate(entities=entities)


def layout(n_usv: int = 4) -> str:
    """The Foxglove layout of docs/foxglove/hawkeye_layout.json (JSON): the camera's image, a 3D view of `map`
    with the scene and the pose estimates, and plots of the formation errors and of the sliding surfaces."""
    import foxglove.layouts as fl

    three_d = fl.ThreeDeePanel(title="map", config=fl.ThreeDeeConfig(
        follow_tf=WORLD_FRAME, topics={SCENE_TOPIC: fl.BaseRendererSceneUpdateTopicSettings(visible=True),
                                       **{"/" + topics.pose(i + 1): fl.BaseRendererPoseTopicSettings(visible=True)
                                          for i in range(n_usv)}}))
    image = fl.ImagePanel(title="UAV camera", config=fl.ImageConfig(
        image_mode=fl.ImageModeConfig(image_topic="/" + topics.IMAGE)))
    errors = fl.PlotPanel(title="formation error |e_i| [m]", config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=f"{ERROR_TOPIC}.error_m[{i}]", label=topics.usv_name(i + 1)) for i in range(n_usv)]))
    surfaces = fl.PlotPanel(title="sliding surface S", config=fl.PlotConfig(paths=[
        fl.PlotSeries(value=f"/{topics.controller_state(i + 1, 'S')}.vector.{axis}",
                      label=f"{topics.usv_name(i + 1)} S_{axis}") for i in range(n_usv) for axis in "xy"]))
    column = fl.SplitContainer(direction="column", items=[fl.SplitItem(content=image), fl.SplitItem(content=errors),
                                                          fl.SplitItem(content=surfaces)])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=three_d), fl.SplitItem(proportion=1, content=column)])).to_json()


class _Clients(ServerListener):
    """How many clients subscribe to each channel (the server calls this from a thread of its own)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count: dict[int, int] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._count[channel.id] = self._count.get(channel.id, 0) + 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            left = self._count.pop(channel.id, 0) - 1
            if left > 0:
                self._count[channel.id] = left

    def wanted(self) -> set[int]:
        """The ids of the channels some client subscribes to."""
        with self._lock:
            return set(self._count)


class FoxgloveBridge(HawkeyeNode):
    """Serves the graph's topics, and the derived views, to Foxglove clients (see the module's docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.cfg, formation = configure(NodeParams(self))
        host, port = host_port(self.cfg.address)
        sim_time = bool(self.get_parameter("use_sim_time").value)
        self._fox = foxglove.Context()
        self._viewers = _Clients()
        try:
            self.server = foxglove.start_server(
                name="hawkeye", host=host, port=port, server_listener=self._viewers, context=self._fox,
                capabilities=[Capability.Time] if sim_time else [], supported_encodings=["cdr", "json", "protobuf"])
        except (RuntimeError, OSError, ValueError) as exc:
            raise ConfigError("address", f"cannot serve on {self.cfg.address}: {exc}") from None
        self.port = self.server.port
        self._channels: dict[str, tuple[Channel, str]] = {}  # topic -> its channel and type
        self._subs: dict[str, Any] = {}  # topic -> its subscription, while a client wants the channel
        self._unserved: set[str] = set()  # topics of types without a definition here, said once
        self.view = FormationView(formation.slots)
        self._scene = SceneUpdateChannel(SCENE_TOPIC, context=self._fox)
        self._errors = Channel(ERROR_TOPIC, schema=ERROR_SCHEMA, context=self._fox)
        self._view_subs: list[Any] = []
        if sim_time:
            self.create_subscription(ClockMsg, topics.CLOCK, lambda m: self.server.broadcast_time(cv.to_ns(m.clock)),
                                     QoSProfile(depth=10))
        self.create_timer(self.cfg.discovery_period_s, self._poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.port} (foxglove.sdk.v1)"
                               f"{', on sim time' if sim_time else ''}")

    def _poll(self) -> None:
        """Advertise new topics, withdraw vanished ones, and subscribe to what clients want, and only to that."""
        present = {name: types[0] for name, types in self.get_topic_names_and_types() if len(types) == 1}
        for topic, (channel, type_name) in list(self._channels.items()):
            if present.get(topic) != type_name:
                self._unsubscribe(topic)
                channel.close()
                del self._channels[topic]
        for topic, type_name in present.items():
            if topic not in self._channels and topic not in self._unserved:
                try:
                    definition = message_definition(type_name)
                except (LookupError, OSError, ValueError) as exc:  # a type not installed here
                    self._unserved.add(topic)
                    self.get_logger().warning(f"{topic} not served: no definition of {type_name} here ({exc})")
                    continue
                self._channels[topic] = (Channel(topic, schema=Schema(name=type_name, encoding="ros2msg",
                                                                      data=definition.encode()),
                                                 message_encoding="cdr", context=self._fox), type_name)
        wanted = self._viewers.wanted()
        for topic, (channel, type_name) in self._channels.items():
            if channel.id() in wanted and topic not in self._subs:
                self._subscribe(topic, channel, type_name)
            elif channel.id() not in wanted and topic in self._subs:
                self._unsubscribe(topic)
        viewed = bool({self._scene.id(), self._errors.id()} & wanted)
        if viewed and not self._view_subs:
            self._view_subs = self._view_subscriptions()
        elif not viewed and self._view_subs:
            for sub in self._view_subs:
                self.destroy_subscription(sub)
            self._view_subs = []

    def _subscribe(self, topic: str, channel: Channel, type_name: str) -> None:
        # Best effort but for latched topics (which need reliability to be handed what they keep): a view that falls
        # behind then costs the publishers no resending.
        qos = subscription_qos(self.get_publishers_info_by_topic(topic))
        qos.history, qos.depth = HistoryPolicy.KEEP_LAST, self.cfg.depth
        if qos.durability != DurabilityPolicy.TRANSIENT_LOCAL:
            qos.reliability = ReliabilityPolicy.BEST_EFFORT
        try:
            msg_type = message_class(type_name)
        except (LookupError, ValueError) as exc:
            self.log.warning(f"{topic} not subscribed: {exc}", throttle_duration_sec=10.0)
            return

        def forward(data: bytes) -> None:
            channel.log(data, log_time=self.get_clock().now().nanoseconds)

        self._subs[topic] = self.create_subscription(msg_type, topic, forward, qos, raw=True)

    def _unsubscribe(self, topic: str) -> None:
        sub = self._subs.pop(topic, None)
        if sub is not None:
            self.destroy_subscription(sub)

    def _view_subscriptions(self) -> list[Any]:
        def read(topic: str, take: Any) -> Any:
            def on_data(data: bytes) -> None:
                try:
                    done = take(data)
                except ValueError as exc:  # conversions.MessageError, cdr.CdrError
                    self.refuse(topic, MALFORMED, str(exc))
                    return
                if done is not None:
                    now = self.get_clock().now().nanoseconds
                    self._errors.log(done.errors, log_time=now)
                    self._scene.log(scene_update(done), log_time=now)
            return on_data

        def uav(data: bytes) -> Any:
            stamp, pose, _ = cv.odometry_fields(data)
            return self.view.take_uav(stamp, np.array(pose[:2]))

        def hull(i: int) -> Any:
            def take(data: bytes) -> Any:
                stamp, pose, _ = cv.odometry_fields(data)
                return self.view.take_hull(stamp, i, cv.planar_pose(pose))
            return take

        def reference(i: int) -> Any:
            return lambda data: self.view.take_reference(i, cv.reference_from_cdr(data))

        wanted = [("/" + topics.UAV_ODOM, Odometry, uav)]
        for i in range(self.view.n):
            wanted += [("/" + topics.ground_truth(i + 1), Odometry, hull(i)),
                       ("/" + topics.reference(i + 1), MultiDOFJointTrajectory, reference(i))]
        return [self.create_subscription(msg_type, topic, read(topic, take), topics.STATE_QOS, raw=True)
                for topic, msg_type, take in wanted]

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """The node's process, as the launcher starts it (`python -m hawkeye_tools.foxglove_bridge --ros-args ...`)."""
    return run(FoxgloveBridge, NODE_NAME, argv)


if __name__ == "__main__":
    sys.exit(main())
