"""`hawkeye`: ros2cli-style inspection of a running graph, built on rclpy (there is no `ros2` command here).

    hawkeye topic list [-t]
    hawkeye topic echo TOPIC [--once] [-n N] [--field a.b] [--no-arr]
    hawkeye topic hz TOPIC [--window N] [--duration S]
    hawkeye node list

Like ros2cli, a topic's type is found from the graph. An unknown topic gives a one-line error and exit 1.
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
import time
from collections import deque
from typing import Any

import yaml

ARRAY_SUMMARY_LEN = 16  # longer arrays are printed as a one-line summary, like ros2 topic echo


class CliError(Exception):
    """A user-facing failure: printed as one line, exit 1."""


def import_message(type_name: str) -> type:
    """`pkg/msg/Type` -> the message class."""
    try:
        pkg, kind, name = type_name.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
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


class Graph:
    """A short-lived node for looking at the graph."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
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

    def topics(self, wait_s: float = 1.0) -> dict[str, list[str]]:
        self.spin_for(wait_s)  # discovery
        return dict(self.node.get_topic_names_and_types())

    def topic_type(self, topic: str, wait_s: float = 3.0) -> str:
        deadline = time.monotonic() + wait_s
        while True:
            types = dict(self.node.get_topic_names_and_types()).get(topic)
            if types:
                if len(types) > 1:
                    raise CliError(f"topic '{topic}' has more than one type: {', '.join(types)}")
                return types[0]
            if time.monotonic() > deadline:
                raise CliError(f"topic '{topic}' does not appear to be published yet")
            self.spin_for(0.1)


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
    end = math.inf if args.duration is None else time.monotonic() + args.duration
    next_print = time.monotonic() + 1.0
    while graph.rclpy.ok() and time.monotonic() < end:
        graph.executor.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_print:
            next_print += 1.0
            stats = rate_stats(list(stamps))
            if stats is None:
                print("no new messages")
            else:
                rate, lo, hi, std = stats
                print(f"average rate: {rate:.3f}\n\tmin: {lo:.3f}s max: {hi:.3f}s std dev: {std:.5f}s "
                      f"window: {len(stamps)}", flush=True)
    return 0


def cmd_node_list(graph: Graph, _args: argparse.Namespace) -> int:
    graph.spin_for(1.0)
    names = sorted({f"{ns.rstrip('/')}/{name}" for name, ns in graph.node.get_node_names_and_namespaces()
                    if name != graph.node.get_name()})
    print("\n".join(names))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hawkeye", description="Inspect a running Hawk-eye (or any ROS 2) graph.")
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
    hz = topic.add_parser("hz", help="message rate")
    hz.add_argument("topic")
    hz.add_argument("--window", "-w", type=int, default=10000, help="number of periods in the statistics")
    hz.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    hz.set_defaults(func=cmd_topic_hz)
    node = verbs.add_parser("node", help="nodes of the graph").add_subparsers(dest="cmd", required=True)
    node.add_parser("list", help="list nodes").set_defaults(func=cmd_node_list)
    return p


def main(argv: list[str] | None = None) -> int:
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
