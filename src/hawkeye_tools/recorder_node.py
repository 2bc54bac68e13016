"""Node `recorder`: records every topic of the graph (or a chosen list) into a rosbag2 bag with MCAP storage.

Run as ``python -m hawkeye_tools.recorder_node --ros-args -p output:=DIR [-p topics:="['/a','/b']"]
[-p compression:=zstd] [-p discovery_period_s:=0.2]``. Messages are taken raw (serialized CDR, never
deserialized) and written with log time = publish time = wall-clock receive time (MCAP's rule when the send time
is unknown: rclpy 7.1.6's events executor cannot pass a callback the MessageInfo that holds it, and the
SingleThreadedExecutor that can took twice the CPU here) and a per-topic sequence number counting from 1. Topics
appearing later are picked up by a discovery poll. On Ctrl-C or SIGTERM the recorder first takes in every message
already delivered to it, then finishes the bag; a context shutdown finishes it too.
"""

from __future__ import annotations

import re
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.expand_topic_name import expand_topic_name
from rclpy.timer import Timer
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from hawkeye_common.topics import CLOCK, DIAGNOSTICS, NODE_READY
from hawkeye_common.config import ConfigError
from hawkeye_common.node_main import HawkeyeNode, run
from hawkeye_common.ros_params import NodeParams
from hawkeye_bag.messages import MessageDefinitionError, message_class
from hawkeye_bag.writer import BagWriter, offered_qos_yaml
from hawkeye_tools.recording import RecorderConfig, configure, qos_profile_dict, subscription_qos

NODE_NAME = "recorder"
# Every node publishes these; recording them is wanted even though this node publishes them too.
_SHARED_TOPICS = frozenset({"/rosout", "/parameter_events", DIAGNOSTICS, NODE_READY})
# Stopping: the queues count as drained after this many spins in a row that bring no message.
_IDLE_SPINS = 3


class RecorderNode(HawkeyeNode):
    """Subscribes raw to the graph's topics and writes them into a BagWriter; close() (or destroy_node) finishes it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._closed = True  # nothing to finish until the bag exists
        self._timer: Timer | None = None
        try:
            self.config: RecorderConfig = configure(NodeParams(self))
            self._wanted = self._expand_topics(self.config.topics, "topics")
            self._excluded = self._expand_topics(self.config.exclude_topics, "exclude_topics") or frozenset()
            self._regex = re.compile(self.config.regex) if self.config.regex else None
            self._exclude_regex = re.compile(self.config.exclude_regex) if self.config.exclude_regex else None
            scenario = Path(self.config.scenario_file).expanduser() if self.config.scenario_file else None
            if scenario is not None and not scenario.is_file():
                raise ConfigError("scenario_file", f"no such file: '{scenario}'")
            try:
                self._bag = BagWriter(Path(self.config.output).expanduser(), compression=self.config.compression)
            except OSError as exc:  # FileExistsError included: never overwrite a bag
                raise ConfigError("output", str(exc)) from None
            if scenario is not None:
                self._bag.keep_scenario(scenario)
        except BaseException:
            super().destroy_node()
            raise
        self._closed = False
        self._subscriptions_by_topic: dict[str, Any] = {}
        self._skipped: set[str] = set()  # topics reported once as unrecordable
        try:
            # Steady clock: with use_sim_time, sim time stands still until the sim starts, which may wait for us.
            self._timer = self.create_timer(self.config.discovery_period_s, self.discover,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
            if self.config.flush_period_s > 0.0:
                self.create_timer(self.config.flush_period_s, self._bag.flush,
                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(
                f"recording {'all topics' if self._wanted is None else sorted(self._wanted)} into "
                f"{self._bag.directory} (compression {self.config.compression})"
            )
            self.discover()
        except BaseException:
            # A shutdown racing the start (or any failure) must still leave a finished, readable bag.
            self.close()
            super().destroy_node()
            raise

    def _expand_topics(self, topics: tuple[str, ...], key: str) -> frozenset[str] | None:
        """Fully qualified names of the topics of parameter `key` (relative ones resolve in this node's namespace),
        None for none."""
        if not topics:
            return None
        try:
            return frozenset(expand_topic_name(t, self.get_name(), self.get_namespace()) for t in topics)
        except (ValueError, RuntimeError) as exc:
            raise ConfigError(key, f"invalid topic name: {exc}") from None

    def _chosen(self, topic: str) -> bool:
        """Whether `topic` is one to record: among `topics` or found by `regex` (every topic not hidden when
        neither is set), and neither in `exclude_topics` nor found by `exclude_regex`."""
        if topic in self._excluded or (self._exclude_regex is not None and self._exclude_regex.search(topic)):
            return False
        if self._wanted is not None and topic in self._wanted:
            return True  # named: even a hidden one
        if topic_or_service_is_hidden(topic):
            return False
        return self._regex.search(topic) is not None if self._regex is not None else self._wanted is None

    def on_exit(self, executor: Executor) -> None:
        """Take in what is already queued (the other nodes have stopped and their readers acknowledged), then
        finish the bag."""
        if self._timer is not None:
            self._timer.cancel()
        # The events executor takes a message once the middleware's event for it has been dispatched, which a
        # loaded machine may delay; a wait set sees every message already in a reader's queue.
        executor.remove_node(self)
        drain = SingleThreadedExecutor(context=self.context)
        drain.add_node(self)
        try:
            idle = 0
            while idle < _IDLE_SPINS and self.context.ok():
                before = self._bag.message_count
                drain.spin_once(timeout_sec=0.05)
                idle = idle + 1 if self._bag.message_count == before else 0
        finally:
            drain.remove_node(self)
            drain.shutdown()
        self.close()

    def destroy_node(self) -> None:
        self.close()
        super().destroy_node()

    @property
    def counts(self) -> dict[str, int]:
        """Messages recorded so far per topic."""
        return self._bag.counts

    @property
    def bag_path(self) -> Path:
        """The bag directory being written."""
        return self._bag.directory

    def _is_self(self, info: TopicEndpointInfo) -> bool:
        return info.node_name == self.get_name() and info.node_namespace == self.get_namespace()

    def _skip_once(self, topic: str, reason: str) -> None:
        if topic not in self._skipped:
            self._skipped.add(topic)
            self.get_logger().warning(f"not recording '{topic}': {reason}")

    def _import_type(self, type_name: str) -> type | None:
        try:
            return message_class(type_name)
        except MessageDefinitionError:
            return None

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher (other than this node) and no subscription yet."""
        if self._closed:
            return
        try:
            self._discover()
        except Exception:
            if self.context.ok():
                raise
            # The context was shut down mid-poll (Ctrl-C / SIGTERM): nothing left to subscribe to.

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or topic in self._skipped:
                continue
            if not self._chosen(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if topic not in _SHARED_TOPICS and all(self._is_self(p) for p in publishers):
                continue  # nobody else publishes it (yet): its QoS is unknown, and our own output is not data
            if len(types) != 1:
                self._skip_once(topic, f"it carries several types {types}")
                continue
            type_name = types[0]
            msg_type = self._import_type(type_name)
            if msg_type is None:
                self._skip_once(topic, f"message type {type_name} cannot be imported")
                continue
            offered = offered_qos_yaml(qos_profile_dict(p.qos_profile) for p in publishers)
            try:
                self._bag.add_topic(topic, type_name, offered)
            except MessageDefinitionError as exc:
                self._skip_once(topic, str(exc))
                continue
            self._subscriptions_by_topic[topic] = self.create_subscription(
                msg_type, topic, self._writer_for(topic), subscription_qos(publishers), raw=True
            )
            self.get_logger().info(f"recording '{topic}' ({type_name})")

    def _writer_for(self, topic: str) -> Callable[[bytes], None]:
        """Raw callback of one topic: `data` is the serialized message."""
        sequence = 0
        clock = topic == CLOCK

        def write(data: bytes) -> None:
            nonlocal sequence
            if self._closed:
                return
            now = time.time_ns()
            sequence += 1
            self._bag.write(topic, data, now, now, sequence=sequence)
            if clock:
                self.trace.end(sequence)  # a step, for CPU per step: the recorder does not read stamps

        return write

    def close(self) -> None:
        """Stop recording, finish the bag (MCAP summary and metadata.yaml) and log per-topic counts."""
        if self._closed:
            return
        self._closed = True
        if self._timer is not None:
            self._timer.cancel()
        self._bag.close()
        counts = self._bag.counts
        summary = ", ".join(f"{t}: {n}" for t, n in sorted(counts.items())) or "no topics"
        text = f"bag {self._bag.directory} closed, {sum(counts.values())} messages ({summary})"
        if self.context.ok():
            self.get_logger().info(text)
        else:
            # After a context shutdown the node logger's /rosout publisher is gone and would report an error.
            print(f"[INFO] [{self.get_name()}]: {text}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point: record until Ctrl-C, SIGTERM or shutdown; 2 on a bad parameter, else 0."""
    return run(RecorderNode, NODE_NAME, argv)


if __name__ == "__main__":
    sys.exit(main())
