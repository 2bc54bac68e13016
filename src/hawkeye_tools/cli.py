"""`hawkeye`: ros2cli-style inspection of a running graph, built on rclpy (there is no `ros2` command here).

    hawkeye topic list [-t]
    hawkeye topic echo TOPIC [--once] [-n N] [--field a.b] [--no-arr]
    hawkeye topic hz TOPIC [--window N] [--duration S]
    hawkeye topic info TOPIC [-v]
    hawkeye topic bw TOPIC [--window N] [--duration S]
    hawkeye topic pub TOPIC TYPE 'yaml' [--once | -r HZ] [--times N]
    hawkeye node list
    hawkeye node info NODE
    hawkeye param list|dump NODE
    hawkeye param get NODE NAME
    hawkeye param set NODE NAME VALUE
    hawkeye bag record (-a | TOPIC ...) [-o DIR] [--compression C]          (hawkeye_tools.bag_tools)
    hawkeye bag info DIR
    hawkeye bag play DIR [--rate R] [--clock] [--topics ...]
    hawkeye analyze DIR [--out OUT] [--config PARAMS] [--band B]               (hawkeye_eval.analyze)

Like ros2cli, a topic's type is found from the graph. An unknown topic, node, type or parameter gives a one-line
error and exit 1.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import yaml

from hawkeye_common.dds import default_environment
from hawkeye_bag.messages import MessageDefinitionError, message_class

ARRAY_SUMMARY_LEN = 16  # longer arrays are printed as a one-line summary, like ros2 topic echo
DISCOVERY_TIMEOUT_S = 3.0  # how long a named topic or node may take to show up once discovery is under way
DISCOVERY_CAP_S = 10.0  # ... and in any case (on a loaded machine the first discovery alone can take seconds)


class CliError(Exception):
    """A user-facing failure: printed as one line, exit 1."""


def import_message(type_name: str) -> type:
    """`pkg/msg/Type` (or `pkg/Type`) -> the message class."""
    try:
        return message_class(type_name)
    except MessageDefinitionError:
        raise CliError(f"message type '{type_name}' is not installed") from None


def _to_plain(value: Any, no_arr: bool) -> Any:
    """A message (or field) as plain YAML-able data; long arrays summarised, all arrays hidden with --no-arr."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: _to_plain(getattr(value, f), no_arr) for f in value.get_fields_and_field_types()}
    if isinstance(value, (bytes, bytearray)) or (hasattr(value, "__len__") and not isinstance(value, str)):
        n = len(value)
        if no_arr or n > ARRAY_SUMMARY_LEN:
            return f"<sequence of {n} values>"
        return [_to_plain(v, no_arr) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    return value


def message_yaml(msg: Any, field: str | None = None, no_arr: bool = False) -> str:
    data: Any = msg
    if field:
        for part in field.split("."):
            if not hasattr(data, "get_fields_and_field_types") or part not in data.get_fields_and_field_types():
                raise CliError(f"field '{field}' does not exist in {type(msg).__name__}")
            data = getattr(data, part)
    plain = _to_plain(data, no_arr)
    if not isinstance(plain, (dict, list)):
        return f"{plain}\n"
    return yaml.safe_dump(plain, sort_keys=False, default_flow_style=False)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


def _is_float_slot(slot: Any) -> bool:
    from rosidl_parser.definition import AbstractNestedType, BasicType

    if isinstance(slot, AbstractNestedType):
        slot = slot.value_type
    return isinstance(slot, BasicType) and slot.typename in ("float", "double", "long double")


def _nested_message_class(slot: Any) -> type | None:
    """The element class of a sequence/array of messages, else None."""
    from rosidl_parser.definition import AbstractNestedType, NamespacedType

    if isinstance(slot, AbstractNestedType) and isinstance(slot.value_type, NamespacedType):
        vt = slot.value_type
        return getattr(importlib.import_module(".".join(vt.namespaces)), vt.name)
    return None


def _check_scalar(slot: Any, value: Any, name: str) -> None:
    """CliError unless `value` suits a scalar field (Jazzy's generated setters skip this check by default)."""
    from rosidl_parser.definition import AbstractGenericString, BasicType

    if isinstance(slot, AbstractGenericString):
        ok, want = isinstance(value, str), "a string"
    elif isinstance(slot, BasicType) and slot.typename == "boolean":
        ok, want = isinstance(value, bool), "a boolean"
    elif isinstance(slot, BasicType) and slot.typename in ("float", "double", "long double"):
        ok, want = isinstance(value, float), "a number"
    elif isinstance(slot, BasicType) and ("int" in slot.typename or slot.typename in ("octet", "char")):
        ok, want = isinstance(value, int) and not isinstance(value, bool), "an integer"
    else:
        return
    if not ok:
        raise CliError(f"field '{name}' needs {want}, got {value!r}")


def set_message_fields(msg: Any, values: Any, path: str = "") -> Any:
    """Set `msg`'s fields from a (nested) mapping, like ros2 topic pub; returns `msg`.

    Integers given for float fields are widened; an unknown field or a bad value is a CliError naming the field.
    """
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise CliError(f"expected a mapping of fields for '{path or type(msg).__name__}', got {values!r}")
    fields = list(msg.get_fields_and_field_types())
    for key, value in values.items():
        name = f"{path}{key}"
        if key not in fields:
            raise CliError(f"field '{name}' does not exist in {type(msg).__name__ if not path else 'the message'}")
        slot = msg.SLOT_TYPES[fields.index(key)]
        current = getattr(msg, key)
        if hasattr(current, "get_fields_and_field_types"):
            set_message_fields(current, value, f"{name}.")
            continue
        element_cls = _nested_message_class(slot)
        if element_cls is not None:
            if not isinstance(value, list):
                raise CliError(f"field '{name}' needs a list of mappings, got {value!r}")
            value = [set_message_fields(element_cls(), v, f"{name}[{i}].") for i, v in enumerate(value)]
        elif _is_float_slot(slot):
            if isinstance(value, list):
                value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
            elif isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
        _check_scalar(slot, value, name)
        try:
            setattr(msg, key, value)
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            raise CliError(f"field '{name}': {_one_line(exc)}") from None
    return msg


class Graph:
    """A short-lived node for looking at the graph."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        default_environment()
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("hawkeye_cli", start_parameter_services=False)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.rclpy.ok():
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def _sees_other_nodes(self) -> bool:
        me = (self.node.get_name(), self.node.get_namespace())
        return any(n != me for n in self.node.get_node_names_and_namespaces())

    def settle(self, snapshot: Any, min_s: float = 1.0, max_s: float = DISCOVERY_TIMEOUT_S) -> Any:
        """`snapshot()` once discovery has settled: after min_s and once another node is seen (at most
        DISCOVERY_CAP_S after the start: an empty graph takes that long to report), as soon as it is unchanged for
        0.5 s; at the latest max_s after the first other node was seen."""
        start = time.monotonic()
        self.spin_for(min_s)
        # without a daemon every participant is discovered afresh, which can take seconds on a loaded machine
        while time.monotonic() - start < DISCOVERY_CAP_S and not self._sees_other_nodes():
            self.spin_for(0.1)
        seen_at = time.monotonic()
        last, last_change = snapshot(), seen_at
        while time.monotonic() - seen_at < max_s and time.monotonic() - last_change < 0.5:
            self.spin_for(0.1)
            now = snapshot()
            if now != last:
                last, last_change = now, time.monotonic()
        return last

    def topics(self, wait_s: float = 1.0) -> dict[str, list[str]]:
        # a late participant's topics trickle in, so wait until the list stops growing
        return self.settle(lambda: dict(self.node.get_topic_names_and_types()), min_s=wait_s)

    def wait_for(self, found: Callable[[], Any], wait_s: float = DISCOVERY_TIMEOUT_S) -> Any:
        """found() once it is truthy; None if it is still falsy wait_s after this process first saw another node,
        or DISCOVERY_CAP_S after it started looking."""
        start, seen_at = time.monotonic(), None
        while not (value := found()):
            now = time.monotonic()
            if seen_at is None and self._sees_other_nodes():
                seen_at = now
            if now - start > DISCOVERY_CAP_S or (seen_at is not None and now - seen_at > wait_s):
                return None
            self.spin_for(0.1)
        return value

    def find_node(self, full_name: str, wait_s: float = DISCOVERY_TIMEOUT_S) -> tuple[str, str]:
        """`/ns/name` -> (name, namespace) once it is in the graph; CliError if it does not show up."""
        full_name = full_name if full_name.startswith("/") else f"/{full_name}"
        namespace, _, name = full_name.rpartition("/")
        namespace = namespace or "/"
        if not self.wait_for(lambda: (name, namespace) in self.node.get_node_names_and_namespaces(), wait_s):
            raise CliError(f"node '{full_name}' not found")
        return name, namespace

    def call(self, srv_type: type, service: str, request: Any, timeout_s: float) -> Any:
        """Call `service` and spin until the response arrives; CliError if unavailable or too slow."""
        client = self.node.create_client(srv_type, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise CliError(f"service '{service}' is not available")
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
            if not future.done():
                raise CliError(f"service '{service}' did not answer within {timeout_s:g} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def topic_type(self, topic: str, wait_s: float = DISCOVERY_TIMEOUT_S) -> str:
        types = self.wait_for(lambda: dict(self.node.get_topic_names_and_types()).get(topic), wait_s)
        if not types:
            raise CliError(f"topic '{topic}' does not appear to be published yet")
        if len(types) > 1:
            raise CliError(f"topic '{topic}' has more than one type: {', '.join(types)}")
        return types[0]


def _qos_for(graph: Graph, topic: str):
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    pubs = graph.node.get_publishers_info_by_topic(topic)
    if pubs and all(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs):
        return qos_profile_sensor_data
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def cmd_topic_list(graph: Graph, args: argparse.Namespace) -> int:
    for name, types in sorted(graph.topics().items()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_topic_echo(graph: Graph, args: argparse.Namespace) -> int:
    msg_type = import_message(graph.topic_type(args.topic))
    count = 1 if args.once else args.n
    seen = 0

    def on_msg(msg: Any) -> None:
        nonlocal seen
        if count is None or seen < count:
            sys.stdout.write(message_yaml(msg, args.field, args.no_arr) + "---\n")
            sys.stdout.flush()
            seen += 1

    graph.node.create_subscription(msg_type, args.topic, on_msg, _qos_for(graph, args.topic))
    while graph.rclpy.ok() and (count is None or seen < count):
        graph.executor.spin_once(timeout_sec=0.1)
    return 0


def rate_stats(stamps: list[float]) -> tuple[float, float, float, float] | None:
    """(rate Hz, min, max, std of the periods in s) of arrival times, or None for fewer than two."""
    if len(stamps) < 2:
        return None
    periods = [b - a for a, b in zip(stamps, stamps[1:])]
    mean = sum(periods) / len(periods)
    std = math.sqrt(sum((p - mean) ** 2 for p in periods) / len(periods))
    return (1.0 / mean if mean > 0 else math.inf), min(periods), max(periods), std


def cmd_topic_hz(graph: Graph, args: argparse.Namespace) -> int:
    msg_type = import_message(graph.topic_type(args.topic))
    stamps: deque[float] = deque(maxlen=args.window + 1)
    graph.node.create_subscription(msg_type, args.topic, lambda _m: stamps.append(time.monotonic()),
                                   _qos_for(graph, args.topic), raw=True)

    def report() -> str:
        stats = rate_stats(list(stamps))
        if stats is None:
            return "no new messages"
        rate, lo, hi, std = stats
        return f"average rate: {rate:.3f}\n\tmin: {lo:.3f}s max: {hi:.3f}s std dev: {std:.5f}s window: {len(stamps)}"

    _print_every_second(graph, args.duration, report)
    return 0


def _print_every_second(graph: Graph, duration_s: float | None, report) -> None:
    """Spin and print `report()` once a second, until Ctrl-C or `duration_s`."""
    end = math.inf if duration_s is None else time.monotonic() + duration_s
    next_print = time.monotonic() + 1.0
    while graph.rclpy.ok() and time.monotonic() < end:
        graph.executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_print:
            next_print += 1.0
            print(report(), flush=True)


def cmd_topic_info(graph: Graph, args: argparse.Namespace) -> int:
    topic_type = graph.topic_type(args.topic)
    deadline = time.monotonic() + DISCOVERY_TIMEOUT_S
    while True:
        pubs = graph.node.get_publishers_info_by_topic(args.topic)
        subs = graph.node.get_subscriptions_info_by_topic(args.topic)
        # an endpoint can be discovered before the node that owns it; give its node a moment to show up
        if time.monotonic() > deadline or not any(e.node_name == "_NODE_NAME_UNKNOWN_" for e in pubs + subs):
            break
        graph.spin_for(0.1)
    print(f"Type: {topic_type}")
    # TopicEndpointInfo.__str__ is exactly what `ros2 topic info -v` prints per endpoint
    for label, endpoints in (("Publisher", pubs), ("Subscription", subs)):
        if args.verbose:
            print(f"\n{label} count: {len(endpoints)}\n")
            for info in endpoints:
                print(f"{info}\n")
        else:
            print(f"{label} count: {len(endpoints)}")
    return 0


def ascii_bytes(n: float) -> str:
    """A byte count the way ros2 topic bw prints it (decimal prefixes)."""
    if n < 1000:
        return f"{n:.2f} B"
    if n < 1000_000:
        return f"{n / 1000:.2f} KB"
    return f"{n / 1000_000:.2f} MB"


def bandwidth_stats(stamps: list[float], sizes: list[int], now: float) -> tuple[float, float, int, int] | None:
    """(bytes/s, mean, min, max message size in bytes) over arrivals `stamps` (s) up to `now`, or None."""
    if not stamps or now <= stamps[0]:
        return None
    total = sum(sizes)
    return total / (now - stamps[0]), total / len(sizes), min(sizes), max(sizes)


def cmd_topic_bw(graph: Graph, args: argparse.Namespace) -> int:
    msg_type = import_message(graph.topic_type(args.topic))
    stamps: deque[float] = deque(maxlen=args.window)
    sizes: deque[int] = deque(maxlen=args.window)

    def on_raw(data: bytes) -> None:
        stamps.append(time.monotonic())
        sizes.append(len(data))

    graph.node.create_subscription(msg_type, args.topic, on_raw, _qos_for(graph, args.topic), raw=True)
    print(f"Subscribed to [{args.topic}]", flush=True)

    def report() -> str:
        stats = bandwidth_stats(list(stamps), list(sizes), time.monotonic())
        if stats is None:
            return "no new messages"
        rate, mean, lo, hi = stats
        return (f"{ascii_bytes(rate)}/s from {len(sizes)} messages\n\tMessage size mean: {ascii_bytes(mean)} "
                f"min: {ascii_bytes(lo)} max: {ascii_bytes(hi)}")

    _print_every_second(graph, args.duration, report)
    return 0


def cmd_topic_pub(graph: Graph, args: argparse.Namespace) -> int:
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    msg_type = import_message(args.message_type)
    try:
        values = yaml.safe_load(args.values)
    except yaml.YAMLError as exc:
        raise CliError(f"the message values are not valid YAML: {_one_line(exc)}") from None
    msg = set_message_fields(msg_type(), values)
    times = 1 if args.once else args.times
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)  # ros2 topic pub's default
    pub = graph.node.create_publisher(msg_type, args.topic, qos)
    wait_for = args.wait_matching_subscriptions if args.wait_matching_subscriptions is not None else int(args.once)
    deadline = time.monotonic() + args.max_wait_time_secs
    while pub.get_subscription_count() < wait_for:
        if time.monotonic() > deadline:
            raise CliError(f"no subscription matched '{args.topic}' within {args.max_wait_time_secs:g} s")
        graph.spin_for(0.05)
    print("publisher: beginning loop", flush=True)
    sent = 0
    next_pub = time.monotonic()
    while graph.rclpy.ok() and (times == 0 or sent < times):
        if time.monotonic() >= next_pub:
            pub.publish(msg)
            sent += 1
            if args.print and (sent - 1) % args.print == 0:
                print(f"publishing #{sent}: {msg}\n", flush=True)
            next_pub += 1.0 / args.rate
        if times == 0 or sent < times:
            graph.executor.spin_once(timeout_sec=max(0.0, min(0.05, next_pub - time.monotonic())))
    # reliable delivery of the last message needs this process alive until it is acknowledged
    pub.wait_for_all_acked(Duration(seconds=args.max_wait_time_secs))
    graph.spin_for(args.keep_alive)
    return 0


def cmd_node_list(graph: Graph, _args: argparse.Namespace) -> int:
    nodes = graph.settle(lambda: sorted(graph.node.get_node_names_and_namespaces()))
    names = sorted({f"{ns.rstrip('/')}/{name}" for name, ns in nodes if name != graph.node.get_name()})
    print("\n".join(names))
    return 0


def _is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def cmd_node_info(graph: Graph, args: argparse.Namespace) -> int:
    from rclpy.action.graph import get_action_client_names_and_types_by_node, get_action_server_names_and_types_by_node

    name, ns = graph.find_node(args.node)
    n = graph.node
    # the node's endpoints are discovered just after the node itself
    graph.settle(lambda: (n.get_publisher_names_and_types_by_node(name, ns),
                          n.get_subscriber_names_and_types_by_node(name, ns),
                          n.get_service_names_and_types_by_node(name, ns)), min_s=0.2)
    sections = (
        ("Subscribers", n.get_subscriber_names_and_types_by_node(name, ns)),
        ("Publishers", n.get_publisher_names_and_types_by_node(name, ns)),
        ("Service Servers", n.get_service_names_and_types_by_node(name, ns)),
        ("Service Clients", n.get_client_names_and_types_by_node(name, ns)),
        ("Action Servers", get_action_server_names_and_types_by_node(n, name, ns)),
        ("Action Clients", get_action_client_names_and_types_by_node(n, name, ns)),
    )
    print(f"{ns.rstrip('/')}/{name}")
    for title, entries in sections:
        print(f"  {title}:")
        for topic, types in sorted(entries):
            if args.include_hidden or not _is_hidden(topic):
                print(f"    {topic}: {', '.join(types)}")
    return 0


def _full_node_name(graph: Graph, node: str) -> str:
    name, ns = graph.find_node(node)
    return f"{ns.rstrip('/')}/{name}"


def _list_parameters(graph: Graph, node: str, timeout_s: float) -> list[str]:
    from rcl_interfaces.srv import ListParameters

    req = ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE)
    return sorted(graph.call(ListParameters, f"{node}/list_parameters", req, timeout_s).result.names)


def _get_parameters(graph: Graph, node: str, names: list[str], timeout_s: float) -> list[Any]:
    """The ParameterValue messages of `names`; CliError naming the node if any is not declared."""
    from rcl_interfaces.srv import GetParameters

    values = graph.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=names), timeout_s).values
    if len(values) != len(names):  # rclpy answers an empty list if any name is undeclared
        raise CliError(f"parameter '{names[0] if len(names) == 1 else ', '.join(names)}' is not set on node '{node}'")
    return list(values)


def _python_value(value: Any) -> Any:
    from rclpy.parameter import parameter_value_to_python

    plain = parameter_value_to_python(value)
    if hasattr(plain, "tolist"):
        return plain.tolist()
    if not isinstance(plain, (str, bytes)) and hasattr(plain, "__len__"):
        return [v.item() if hasattr(v, "item") else v for v in plain]
    return plain


_TYPE_LABELS = {1: "Boolean value is", 2: "Integer value is", 3: "Double value is", 4: "String value is",
                5: "Byte values are", 6: "Boolean values are", 7: "Integer values are", 8: "Double values are",
                9: "String values are"}


def cmd_param_list(graph: Graph, args: argparse.Namespace) -> int:
    for name in _list_parameters(graph, _full_node_name(graph, args.node), args.timeout):
        print(f"  {name}")
    return 0


def cmd_param_get(graph: Graph, args: argparse.Namespace) -> int:
    node = _full_node_name(graph, args.node)
    (value,) = _get_parameters(graph, node, [args.name], args.timeout)
    if value.type == 0:  # PARAMETER_NOT_SET
        raise CliError(f"parameter '{args.name}' is not set on node '{node}'")
    plain = _python_value(value)
    print(plain if args.hide_type else f"{_TYPE_LABELS[value.type]}: {plain}")
    return 0


def cmd_param_set(graph: Graph, args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import get_parameter_value

    node = _full_node_name(graph, args.node)
    try:
        value = get_parameter_value(args.value)  # YAML, as ros2 param set: 1.5 -> double, [1, 2] -> integers
    except yaml.YAMLError:
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=args.value)
    req = SetParameters.Request(parameters=[Parameter(name=args.name, value=value)])
    (result,) = graph.call(SetParameters, f"{node}/set_parameters", req, args.timeout).results
    if not result.successful:
        reason = " ".join(result.reason.split()) or "rejected by the node"
        raise CliError(f"setting parameter '{args.name}' on '{node}' failed: {reason}")
    print("Set parameter successful")
    return 0


def nest_parameters(flat: dict[str, Any]) -> dict[str, Any]:
    """Dotted names -> nested mappings, as ros2 param dump writes them; a name that is also a prefix stays flat."""
    nested: dict[str, Any] = {}
    for name in sorted(flat):
        *parents, leaf = name.split(".")
        level = nested
        for part in parents:
            child = level.setdefault(part, {})
            if not isinstance(child, dict):
                break
            level = child
        else:
            if leaf not in level:
                level[leaf] = flat[name]
                continue
        nested[name] = flat[name]
    return nested


def cmd_param_dump(graph: Graph, args: argparse.Namespace) -> int:
    node = _full_node_name(graph, args.node)
    names = _list_parameters(graph, node, args.timeout)
    values = _get_parameters(graph, node, names, args.timeout) if names else []
    params = {n: _python_value(v) for n, v in zip(names, values) if v.type != 0}
    doc = {node: {"ros__parameters": nest_parameters(params)}}
    sys.stdout.write(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))
    return 0


def _periodic(topic: Any, name: str, help: str, func: Any, window: int, window_help: str) -> None:
    """A `topic` verb that reports once a second over a window of recent messages (hz, bw)."""
    sub = topic.add_parser(name, help=help)
    sub.add_argument("topic")
    sub.add_argument("--window", "-w", type=int, default=window, help=window_help)
    sub.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    sub.set_defaults(func=func)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hawkeye", description="Inspect a running Hawk-eye (or any ROS 2) graph. "
                                "Also: 'hawkeye bag record|info|play ...' and 'hawkeye analyze DIR' for bags.")
    verbs = p.add_subparsers(dest="verb", required=True)
    topic = verbs.add_parser("topic", help="topics of the graph").add_subparsers(dest="cmd", required=True)
    t_list = topic.add_parser("list", help="list topics")
    t_list.add_argument("-t", "--show-types", action="store_true", help="also show each topic's type")
    t_list.set_defaults(func=cmd_topic_list)
    echo = topic.add_parser("echo", help="print messages as YAML")
    echo.add_argument("topic")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("-n", type=int, default=None, help="print N messages and exit")
    echo.add_argument("--field", help="print only this field (a.b.c)")
    echo.add_argument("--no-arr", action="store_true", help="summarise every array")
    echo.set_defaults(func=cmd_topic_echo)
    _periodic(topic, "hz", "message rate", cmd_topic_hz, 10000, "number of periods in the statistics")
    info = topic.add_parser("info", help="type and endpoints of a topic")
    info.add_argument("topic")
    info.add_argument("-v", "--verbose", action="store_true", help="each endpoint's node, GID and QoS")
    info.set_defaults(func=cmd_topic_info)
    _periodic(topic, "bw", "bandwidth of the serialized messages", cmd_topic_bw, 100,
              "number of messages in the statistics")
    pub = topic.add_parser("pub", help="publish a message given as YAML")
    pub.add_argument("topic")
    pub.add_argument("message_type", help="e.g. geometry_msgs/msg/Twist")
    pub.add_argument("values", nargs="?", default="{}", help="YAML mapping of the fields, e.g. '{linear: {x: 1.0}}'")
    pub_mode = pub.add_mutually_exclusive_group()
    pub_mode.add_argument("-1", "--once", action="store_true", help="publish one message and exit")
    pub_mode.add_argument("-r", "--rate", type=float, default=1.0, help="publishing rate in Hz (default: 1)")
    pub.add_argument("-t", "--times", type=int, default=0, help="publish this many messages, then exit (0: forever)")
    pub.add_argument("-p", "--print", type=int, default=1, help="print every N-th message (0: none)")
    pub.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None,
                     help="wait for this many subscriptions before publishing (default: 1 with --once, else 0)")
    pub.add_argument("--max-wait-time-secs", type=float, default=10.0,
                     help="give up waiting for subscriptions / acknowledgements after this many seconds")
    pub.add_argument("--keep-alive", type=float, default=0.1, help="seconds to stay alive after the last message")
    pub.set_defaults(func=cmd_topic_pub)
    node = verbs.add_parser("node", help="nodes of the graph").add_subparsers(dest="cmd", required=True)
    node.add_parser("list", help="list nodes").set_defaults(func=cmd_node_list)
    n_info = node.add_parser("info", help="a node's publishers, subscribers, services and actions")
    n_info.add_argument("node", help="full node name, e.g. /usv_1/controller")
    n_info.add_argument("--include-hidden", action="store_true", help="also show hidden topics and services")
    n_info.set_defaults(func=cmd_node_info)
    param = verbs.add_parser("param", help="parameters of a node").add_subparsers(dest="cmd", required=True)
    for verb, func, help_text, extra in (("list", cmd_param_list, "list parameter names", ()),
                                         ("get", cmd_param_get, "print a parameter's value", ("name",)),
                                         ("set", cmd_param_set, "set a parameter (VALUE is YAML)", ("name", "value")),
                                         ("dump", cmd_param_dump, "print all parameters as a params file", ())):
        sub = param.add_parser(verb, help=help_text)
        sub.add_argument("node", help="full node name, e.g. /usv_1/controller")
        for name in extra:
            sub.add_argument(name)
        if verb == "get":
            sub.add_argument("--hide-type", action="store_true", help="print only the value")
        sub.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the node's services")
        sub.set_defaults(func=func)
    return p


# Verbs that work on files, not on the graph: handed over whole, before any ROS context exists.
OFFLINE_VERBS = {"bag": "hawkeye_tools.bag_tools", "analyze": "hawkeye_eval.analyze"}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] in OFFLINE_VERBS:
        return importlib.import_module(OFFLINE_VERBS[argv[0]]).main(argv[1:])
    args = parser().parse_args(argv)
    from rclpy.executors import ExternalShutdownException

    graph = Graph()
    try:
        return args.func(graph, args)
    except CliError as exc:
        print(f"hawkeye: {exc}", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    except BrokenPipeError:  # `hawkeye topic echo ... | head`
        sys.stderr.close()
        return 0
    finally:
        graph.close()


if __name__ == "__main__":
    sys.exit(main())
