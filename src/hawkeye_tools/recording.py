"""What the recorder records with, without its node: its parameters, the QoS it subscribes with, and a publisher's
QoS as rosbag2's metadata writes it. The recorder node (hawkeye_tools.recorder_node), the in-process mode's bag and
the live view (hawkeye_tools.foxglove_bridge) share them."""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo

from hawkeye_common.config import ConfigError, Params, param, require, require_nonnegative, require_positive

COMPRESSIONS = ("none", "lz4", "zstd")


@dataclass(frozen=True)
class RecorderConfig:
    """Parameters of the recorder node."""

    output: str = param("", "bag directory to create; must not exist or be empty")
    topics: tuple[str, ...] = param([], "topics to record; empty records every topic in the graph")
    compression: str = param("lz4", "MCAP chunk compression: none, lz4 or zstd (lz4 keeps up with 400 camera "
                             "frames/s and shrinks them about 200 times: benchmarks/recorder_throughput.py)")
    discovery_period_s: float = param(0.2, "period of the poll that finds new topics", "s")
    flush_period_s: float = param(1.0, "wall time between writes of what is buffered to the file: a recorder that "
                                  "is killed (SIGKILL) loses at most this much, which `hawkeye bag reindex` then "
                                  "makes a whole bag of; 0: written only as each chunk fills", "s")
    regex: str = param("", "record only the topics a search with this regular expression finds in their fully "
                       "qualified names (with `topics` too: either), as ros2 bag record -e; empty: no such limit")
    exclude_regex: str = param("", "record no topic a search with this regular expression finds in its fully "
                               "qualified name, as ros2 bag record --exclude-regex; empty: none excluded")
    exclude_topics: tuple[str, ...] = param([], "topics not to record, as ros2 bag record --exclude-topics")
    scenario_file: str = param("", "the run's scenario params file, kept in the bag (an attachment of its name, "
                               "which custom_data hawkeye.scenario names) for an analysis of the bag alone; "
                               "empty keeps none")

    def __post_init__(self) -> None:
        require(bool(self.output.strip()), "output", "must name the bag directory to write, got an empty string")
        require(
            self.compression in COMPRESSIONS,
            "compression",
            f"must be one of {', '.join(COMPRESSIONS)}, got {self.compression!r}",
        )
        require_positive(self, "discovery_period_s")
        require_nonnegative(self, "flush_period_s")
        for key in ("topics", "exclude_topics"):
            names = getattr(self, key)
            require(all(name.strip() for name in names), key, f"topic names must be non-empty, got {list(names)!r}")
        for key in ("regex", "exclude_regex"):
            try:
                re.compile(getattr(self, key))
            except re.error as exc:
                raise ConfigError(key, f"not a regular expression: {exc}") from None


def configure(params: Params) -> RecorderConfig:
    """The recorder node's parameters (all it declares)."""
    return params.config(RecorderConfig)


def _duration_yaml(ns: int) -> dict[str, int]:
    """rmw_time_t as rosbag2 writes it; the infinite duration (INT64_MAX ns) becomes {9223372036, 854775807}."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_profile_dict(qos: QoSProfile) -> dict[str, Any]:
    """A publisher's QoS in rosbag2's metadata version-9 form (policies as strings, durations as {sec, nsec})."""
    return {
        "history": HistoryPolicy(int(qos.history)).short_key,
        "depth": int(qos.depth),
        "reliability": ReliabilityPolicy(int(qos.reliability)).short_key,
        "durability": DurabilityPolicy(int(qos.durability)).short_key,
        "deadline": _duration_yaml(qos.deadline.nanoseconds),
        "lifespan": _duration_yaml(qos.lifespan.nanoseconds),
        "liveliness": LivelinessPolicy(int(qos.liveliness)).short_key,
        "liveliness_lease_duration": _duration_yaml(qos.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def subscription_qos(publishers: list[TopicEndpointInfo]) -> QoSProfile:
    """Keep-all QoS that matches every publisher: reliable unless some publisher is best effort, transient-local
    only when all publishers are (rosbag2's adaptation), volatile otherwise."""
    reliable = all(int(p.qos_profile.reliability) == ReliabilityPolicy.RELIABLE for p in publishers)
    latched = bool(publishers) and all(
        int(p.qos_profile.durability) == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
