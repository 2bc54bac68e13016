"""The one `main()` every Hawk-eye node uses: init, announce, spin, report, clean exit on Ctrl-C/SIGTERM.

A `HawkeyeNode` counts the messages it publishes per topic (its `CountedPublisher`s). `run()` announces the node once
it is built (hawkeye_common.readiness: latched, re-announced when a match count changes, until the sim has started)
and, when it stops, publishes the final counts on /diagnostics (hawkeye_common.diagnostics) and waits until reliable
readers have acknowledged everything. The sim can so hold its first step until every message will reach every
subscriber (the recorder included), and a bag can be checked against what was really published.
"""

from __future__ import annotations

import faulthandler
import gc
import signal
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.timer import Timer

from hawkeye_common import topics
from hawkeye_common.config import ConfigError
from hawkeye_common.conversions import to_ns
from hawkeye_common.dds import default_environment
from hawkeye_common.diagnostics import published_report, refused_report
from hawkeye_common.memory import retain_freed_memory
from hawkeye_common.readiness import Announcement
from hawkeye_common.scenario import flattened, read_params_file
from hawkeye_common.throttled_log import ThrottledLogger
from hawkeye_common.timing import StepTrace

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_CONFIG = 2
# Wall time a stopping node gives reliable readers (the recorder) to acknowledge its last messages.
FINAL_DELIVERY_TIMEOUT_S = 5.0
ANNOUNCE_PERIOD_S = 0.1  # how often match counts are checked for a change
REFUSED_REPORT_PERIOD_S = 1.0  # how often a node's count of refused messages is published, when it has changed
# On this signal a node prints every thread's Python stack to stderr and goes on: the launcher sends it to a node
# that has not stopped within its SIGINT grace, to show where it is stuck (faulthandler works inside C calls too).
STACK_DUMP_SIGNAL = signal.SIGUSR1


def fully_qualified_name(name: str, namespace: str) -> str:
    return f"{namespace.rstrip('/')}/{name}"


class CountedPublisher:
    """A publisher that counts the messages it publishes, for its node's final report."""

    def __init__(self, publisher: Publisher) -> None:
        self.publisher = publisher
        self.count = 0

    @property
    def topic_name(self) -> str:
        return self.publisher.topic_name

    @property
    def msg_type(self) -> Any:
        return self.publisher.msg_type

    def publish(self, msg: Any) -> None:
        self.publisher.publish(msg)
        self.count += 1

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()

    def wait_for_all_acked(self, timeout: Duration) -> bool:
        return self.publisher.wait_for_all_acked(timeout)


class HawkeyeNode(Node):
    """A node that counts what it publishes and may end its own process: complete `finished` with an exit code.

    Its data goes out through `create_counted_publisher`; publishers made by rclpy itself (/rosout,
    /parameter_events) are not counted: they fire while the node is being built, before anybody can subscribe."""

    # The C++ events executor dispatches about ten times faster than SingleThreadedExecutor.
    executor_type: type[Executor] = EventsExecutor

    def __init__(self, name: str, **kwargs: Any) -> None:
        super().__init__(name, **kwargs)
        self.finished: Future = Future()
        self.counted: list[CountedPublisher] = []
        self.diagnostics_pub = self.create_counted_publisher(DiagnosticArray, topics.DIAGNOSTICS, 10)
        self._ready_pub = self.create_counted_publisher(DiagnosticStatus, topics.NODE_READY, topics.NODE_READY_QOS)
        self._announced: Announcement | None = None
        self._announce_timer: Timer | None = None
        self.trace = StepTrace.from_environment(self.fully_qualified_name)
        self.log = ThrottledLogger(self.get_logger())  # for what may repeat at a high rate
        self.refused: dict[tuple[str, str], int] = {}  # (topic, reason) -> messages refused
        self._refused_reported: dict[tuple[str, str], int] = {}
        self.create_timer(REFUSED_REPORT_PERIOD_S, self._report_refused, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def refuse(self, topic: str, reason: str, detail: str = "") -> None:
        """Count a message on `topic` refused for `reason` (on /diagnostics, at most every REFUSED_REPORT_PERIOD_S and
        at the end) and say so in the log, throttled."""
        self.refused[(topic, reason)] = self.refused.get((topic, reason), 0) + 1
        self.log.warning(f"message on {topic} refused: {reason}{': ' + detail if detail else ''} "
                         f"({sum(self.refused.values())} refused so far)", throttle_duration_sec=1.0)

    def _report_refused(self) -> None:
        if self.refused != self._refused_reported:
            self._refused_reported = dict(self.refused)
            self.diagnostics_pub.publish(refused_report(self.fully_qualified_name, self.refused,
                                                        self.get_clock().now().nanoseconds))

    def create_counted_publisher(self, msg_type: Any, topic: str, qos: Any, **kwargs: Any) -> CountedPublisher:
        """A publisher whose messages count in this node's final report; `kwargs` go to create_publisher."""
        pub = CountedPublisher(self.create_publisher(msg_type, topic, qos, **kwargs))
        self.counted.append(pub)
        return pub

    @property
    def published(self) -> dict[str, int]:
        """Messages published so far per topic (counted publishers only)."""
        counts: dict[str, int] = {}
        for pub in self.counted:
            counts[pub.topic_name] = counts.get(pub.topic_name, 0) + pub.count
        return counts

    @property
    def fully_qualified_name(self) -> str:
        return fully_qualified_name(self.get_name(), self.get_namespace())

    def latest_only(self, fn: Callable[..., None]) -> Callable[..., None]:
        """A stand-in for `fn` that keeps only the arguments of its latest call and runs `fn` with them once the
        executor has taken in what is already queued. A node that falls behind (real-time pacing on a loaded
        machine) so skips to its newest input instead of working through a backlog; in lockstep, with one step in
        flight, every call runs."""
        latest: list[tuple[Any, ...]] = []

        def run_latest() -> None:
            timer.cancel()
            if latest:
                fn(*latest.pop())

        # A timer, not a guard condition: the events executor does not support the latter. Steady clock: sim time
        # may stand still.
        timer = self.create_timer(1e-6, run_latest, clock=Clock(clock_type=ClockType.STEADY_TIME))
        timer.cancel()

        def call(*args: Any) -> None:
            latest[:] = [args]
            timer.reset()

        return call

    def finish(self, code: int = EXIT_OK) -> None:
        if not self.finished.done():
            self.finished.set_result(code)

    def announce_ready(self) -> None:
        """Say, latched, that this node is built: its publications (counted ones only: rcl's /rosout and rclpy's
        /parameter_events are left out) with their match counts, and its subscriptions. Then say it again
        whenever a match count changes, until the sim has started stepping."""
        if self._announced is None:
            self._announce_timer = self.create_timer(ANNOUNCE_PERIOD_S, self.announce_ready,
                                                     clock=Clock(clock_type=ClockType.STEADY_TIME))
        elif self.get_parameter("use_sim_time").value and self.get_clock().now().nanoseconds > 0:
            # Sim time moves only once the sim's start barrier, the one reader of these counts, has passed.
            self.stop_announcing()
            return
        subs = list(self.subscriptions)
        announcement = Announcement(self.fully_qualified_name,
                                    {p.topic_name: _type_name(p.msg_type) for p in self.counted},
                                    {s.topic_name: _type_name(s.msg_type) for s in subs},
                                    _least(self.counted, CountedPublisher.get_subscription_count),
                                    _least(subs, Subscription.get_publisher_count))
        if announcement == self._announced:
            return
        self._announced = announcement
        self._ready_pub.publish(announcement.to_status())

    def stop_announcing(self) -> None:
        """No more re-announcements (the latched last one stays)."""
        if self._announce_timer is not None:
            self.destroy_timer(self._announce_timer)
            self._announce_timer = None

    def trace_notes(self) -> dict[str, Any]:
        """What the step trace keeps beside its marks (hawkeye_common.timing): the messages refused, per topic and
        reason."""
        return {"refused": {f"{topic}: {reason}": n for (topic, reason), n in sorted(self.refused.items())}}

    def on_exit(self, executor: Executor) -> None:
        """Called after the final report, with the context still up; the recorder drains its queues here."""

    def report_published(self, timeout_s: float = FINAL_DELIVERY_TIMEOUT_S) -> bool:
        """Publish the final per-topic counts on /diagnostics (this report included), then wait until reliable
        readers acknowledged every message; False if some did not within `timeout_s`. The count of refused
        messages goes out before, if it has changed."""
        self._report_refused()
        counts = self.published
        counts[topics.DIAGNOSTICS] = counts.get(topics.DIAGNOSTICS, 0) + 1
        self.diagnostics_pub.publish(published_report(self.fully_qualified_name, counts,
                                                      to_ns(self.get_clock().now().to_msg())))
        deadline = time.monotonic() + timeout_s
        acked = True
        for pub in self.counted:
            left = max(deadline - time.monotonic(), 0.0)
            acked = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
        return acked


def _least(endpoints: Iterable[Any], count: Callable[[Any], int]) -> dict[str, int]:
    """topic -> the smallest match count among `endpoints` on it."""
    least: dict[str, int] = {}
    for e in endpoints:
        n = count(e)
        least[e.topic_name] = min(least.get(e.topic_name, n), n)
    return least


def _type_name(msg_type: Any) -> str:
    """ "pkg/msg/Type" of a message class."""
    module = msg_type.__module__.split(".")
    return f"{module[0]}/{module[1]}/{msg_type.__name__}"


class _StopRequest:
    """SIGINT/SIGTERM handler: the first signal asks the spin loop to stop (so the node can still report and let
    its last messages be delivered); a second one stops at once."""

    def __init__(self) -> None:
        self.requested = False

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True


def params_files(args: Iterable[str]) -> list[str]:
    """The files a node's command line passes with `--params-file`, in order."""
    args = list(args)
    return [args[k + 1] for k in range(len(args) - 1) if args[k] == "--params-file"]


def check_own_sections(node: Node, files: Iterable[str]) -> None:
    """Raise ConfigError for a key of a params file's section of this node's own name (`/sim`, `/usv_1/controller`)
    that the node has not declared: a misspelt key would otherwise leave its parameter at the default, silently.
    Keys of sections that name nodes by wildcards (`/**`, `/**/controller`) may be meant for others; the launcher
    checks those against the whole graph (hawkeye_tools.scenario_check)."""
    fqn = node.get_fully_qualified_name()
    for file in files:
        for key, section in read_params_file(Path(file)).items():
            if key in (fqn, fqn.lstrip("/")) and isinstance(section, dict):
                for name in flattened(section.get("ros__parameters") or {}):
                    if not node.has_parameter(name):
                        raise ConfigError(name, f"{fqn} declares no such parameter (section '{key}' of {file})")


def run(factory: Callable[[], HawkeyeNode], name: str, argv: list[str] | None = None) -> int:
    """Build the node with `factory`, announce it, and spin it until it finishes or the process is asked to stop.

    Returns 0 on a normal end or Ctrl-C/SIGTERM, 2 on a configuration error (the message names the key), 1 on
    any other failure.
    """
    return run_nodes([factory], name, argv)


def run_nodes(factories: Sequence[Callable[[], HawkeyeNode]], name: str, argv: list[str] | None = None) -> int:
    """`run` for several nodes in one process (a container, `name` in its messages): built in order, spun by one
    executor until every node has finished or the process is asked to stop, then each reports. The exit code is
    that of the first node that finished with one other than 0, else 0 (2 on a configuration error)."""
    default_environment()
    retain_freed_memory()
    stop = _StopRequest()
    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    faulthandler.register(STACK_DUMP_SIGNAL, all_threads=True)
    # rclpy's own handlers would shut the context down at the first signal, before the final report.
    args = sys.argv if argv is None else argv
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[HawkeyeNode] = []
    code = EXIT_OK
    try:
        for factory in factories:
            nodes.append(factory())
            check_own_sections(nodes[-1], params_files(args))
        executor = type(nodes[0]).executor_type()
        for node in nodes:
            executor.add_node(node)
            node.announce_ready()
        # What exists now (modules, the nodes, their cores) lives as long as the process: frozen, the collector's
        # full passes no longer scan it. Those passes delayed steps by tens of ms (docs/experiments/realtime.md).
        gc.collect()
        gc.freeze()
        while not stop.requested and rclpy.ok() and not all(node.finished.done() for node in nodes):
            # Short spins let the signal handler run between them.
            executor.spin_once(timeout_sec=0.1)
        code = next((c for c in (n.finished.result() for n in nodes if n.finished.done()) if c != EXIT_OK), EXIT_OK)
        if rclpy.ok():
            for node in nodes:
                node.stop_announcing()  # the report is a node's last word: it counts every announcement
            for node in nodes:
                if not node.report_published():
                    node.get_logger().warning("some reliable readers did not acknowledge the last messages in "
                                              f"{FINAL_DELIVERY_TIMEOUT_S:g} s")
            for node in nodes:
                node.on_exit(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        files = params_files(args)
        where = f" (params file {', '.join(files)})" if files else ""
        print(f"[{name}] configuration error: {exc}{where}", file=sys.stderr, flush=True)
        code = EXIT_CONFIG
    finally:
        for node in nodes:
            node.trace.write(node.trace_notes())
            node.destroy_node()
        rclpy.try_shutdown()
        # The stack dump stays registered to the end of the process: a node stuck after this (in the interpreter's
        # exit, DDS teardown) would otherwise die of the launcher's STACK_DUMP_SIGNAL without saying where it was.
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code
