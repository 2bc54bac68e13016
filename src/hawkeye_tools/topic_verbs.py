"""`hawkeye topic list|echo|hz|delay|info|bw|pub`, with the rate, delay and bandwidth statistics of hz, delay and bw."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import deque
from typing import Any

import yaml

from hawkeye_tools.cli_error import CliError, one_line
from hawkeye_tools.graph import DISCOVERY_TIMEOUT_S, Graph
from hawkeye_tools.message_yaml import import_message, message_yaml, set_message_fields


def _qos_for(graph: Graph, topic: str):
    """A subscription's QoS that every publisher of `topic` can serve, as ros2cli adapts it: best effort if they
    all are, and transient local, to get what they keep for late joiners, if they all are."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    pubs = graph.node.get_publishers_info_by_topic(topic)
    if pubs and all(p.qos_profile.reliability == ReliabilityPolicy.BEST_EFFORT for p in pubs):
        return qos_profile_sensor_data
    latched = bool(pubs) and all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in pubs)
    return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def cmd_topic_list(graph: Graph, args: argparse.Namespace) -> int:
    for name, types in sorted(graph.topics().items()):
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_topic_echo(graph: Graph, args: argparse.Namespace) -> int:
    # With its type given it need not wait for a publisher, as ros2 topic echo TOPIC TYPE.
    msg_type = import_message(args.message_type or graph.topic_type(args.topic))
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


def _mean_std(values: list[float]) -> tuple[float, float]:
    mean = sum(values) / len(values)
    return mean, math.sqrt(sum((v - mean) ** 2 for v in values) / len(values))


def rate_stats(stamps: list[float]) -> tuple[float, float, float, float] | None:
    """(rate Hz, min, max, std of the periods in s) of arrival times, or None for fewer than two."""
    if len(stamps) < 2:
        return None
    periods = [b - a for a, b in zip(stamps, stamps[1:])]
    mean, std = _mean_std(periods)
    return (1.0 / mean if mean > 0 else math.inf), min(periods), max(periods), std


def _header_stamp_s(data: bytes) -> float | None:
    """The header stamp (s) of a serialized message that starts with a std_msgs/Header; None if it cannot be read."""
    from hawkeye_common.cdr import header_stamp_ns

    try:
        return header_stamp_ns(data) * 1e-9
    except ValueError:
        return None


def _require_header(msg_type: type, topic: str) -> None:
    """CliError unless `msg_type` starts with a std_msgs/Header, whose stamp hz and delay read."""
    fields = msg_type.get_fields_and_field_types()
    if not fields or next(iter(fields.items())) != ("header", "std_msgs/Header"):
        raise CliError(f"topic '{topic}' carries {msg_type.__name__}, which has no header to take stamps from")


def cmd_topic_hz(graph: Graph, args: argparse.Namespace) -> int:
    msg_type = import_message(graph.topic_type(args.topic))
    stamps: deque[float] = deque(maxlen=args.window + 1)
    if args.header_stamp:
        # The rate in the messages' own time: in lockstep, steps per simulated second, whatever the wall clock does.
        _require_header(msg_type, args.topic)

        def on_raw(data: bytes) -> None:
            stamp = _header_stamp_s(data)
            if stamp is not None and (not stamps or stamp > stamps[-1]):  # a re-sent step counts once
                stamps.append(stamp)
    else:
        def on_raw(data: bytes) -> None:
            stamps.append(time.monotonic())
    graph.node.create_subscription(msg_type, args.topic, on_raw, _qos_for(graph, args.topic), raw=True)

    def report() -> str:
        stats = rate_stats(list(stamps))
        if stats is None:
            return "no new messages"
        rate, lo, hi, std = stats
        return f"average rate: {rate:.3f}\n\tmin: {lo:.3f}s max: {hi:.3f}s std dev: {std:.5f}s window: {len(stamps)}"

    _print_every_second(graph, args.duration, report)
    return 0


def delay_stats(delays: list[float]) -> tuple[float, float, float, float] | None:
    """(mean, min, max, std) of delays in s, or None for none."""
    if not delays:
        return None
    mean, std = _mean_std(delays)
    return mean, min(delays), max(delays), std


def cmd_topic_delay(graph: Graph, args: argparse.Namespace) -> int:
    """The time from each message's header stamp to its arrival, on this node's clock (the sim's with
    --use-sim-time), as ros2 topic delay prints it."""
    msg_type = import_message(graph.topic_type(args.topic))
    _require_header(msg_type, args.topic)
    if args.use_sim_time:
        from rclpy.parameter import Parameter

        graph.node.set_parameters([Parameter("use_sim_time", value=True)])
    delays: deque[float] = deque(maxlen=args.window)
    fresh = [False]

    def on_raw(data: bytes) -> None:
        stamp, now_ns = _header_stamp_s(data), graph.node.get_clock().now().nanoseconds
        if stamp is not None and now_ns > 0:  # a clock at 0: sim time before its first /clock
            delays.append(now_ns * 1e-9 - stamp)
            fresh[0] = True

    graph.node.create_subscription(msg_type, args.topic, on_raw, _qos_for(graph, args.topic), raw=True)

    def report() -> str:
        stats = delay_stats(list(delays))
        if stats is None or not fresh[0]:
            return "no new messages"
        fresh[0] = False
        mean, lo, hi, std = stats
        return f"average delay: {mean:.3f}\n\tmin: {lo:.3f}s max: {hi:.3f}s std dev: {std:.5f}s window: {len(delays)}"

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
        raise CliError(f"the message values are not valid YAML: {one_line(exc)}") from None
    stamps: list = []  # `now` / `auto` fields, stamped as each message goes
    msg = set_message_fields(msg_type(), values, stamps=stamps)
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
            now = graph.node.get_clock().now().to_msg()
            for stamp in stamps:
                stamp(now)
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
