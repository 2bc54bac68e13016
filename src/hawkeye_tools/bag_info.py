"""What a rosbag2/MCAP bag holds, for `hawkeye bag info`: its topics with their message counts, its time span and
the nodes' publisher reports, read from the MCAP summary, or record by record from a file that has none.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import McapReader, make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader

from hawkeye_common.diagnostics import published_per_node, published_total
from hawkeye_common.topics import DIAGNOSTICS
from hawkeye_bag.layout import mcap_file


class BagError(Exception):
    """A bag that cannot be read: printed as one line, exit 1."""


def bag_mcap_file(bag_dir: Path) -> Path:
    """The MCAP file of the bag in `bag_dir`; BagError if there is none."""
    try:
        return mcap_file(bag_dir)
    except FileNotFoundError as exc:
        raise BagError(str(exc)) from None


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: its name, type, recorded message count and serialization format."""

    name: str
    type: str
    count: int
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagInfo:
    """A bag's summary, as `hawkeye bag info` prints it; start_ns and end_ns are the first and last log times."""

    files: list[str]
    size_bytes: int
    storage: str
    ros_distro: str
    start_ns: int
    end_ns: int
    topics: list[TopicInfo]
    # Messages published per node (fully qualified name) and topic, from the nodes' final reports in the bag.
    published_by: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def published(self) -> dict[str, int]:
        """Messages published per topic, summed over the nodes (topics without a report are absent)."""
        return published_total(self.published_by)

    @property
    def message_count(self) -> int:
        """Messages recorded, over every topic."""
        return sum(t.count for t in self.topics)

    def incomplete(self) -> dict[str, tuple[int, int]]:
        """Topics whose recorded count differs from the published one: topic -> (recorded, published); a reported
        topic missing from the bag counts as recorded 0."""
        recorded = {t.name: t.count for t in self.topics}
        return {topic: (recorded.get(topic, 0), n) for topic, n in sorted(self.published.items())
                if recorded.get(topic, 0) != n}


def readable_records(path: Path) -> Iterator[Any]:
    """The records of an MCAP file up to where it stops making sense (a recorder killed with SIGKILL leaves no
    summary and a torn last chunk), with every completed chunk's CRC checked."""
    with open(path, "rb") as f:
        try:
            yield from StreamReader(f, validate_crcs=True).records
        except (McapError, EndOfFile, ValueError, OSError, struct.error):
            return  # the torn tail


def salvage(path: Path) -> tuple[list[TopicInfo], int, int]:
    """(topics with message counts, first and last log time) of the readable records of an MCAP file."""
    channels: dict[int, tuple[str, str, str]] = {}
    schemas: dict[int, str] = {}
    counts: dict[int, int] = {}
    t_min, t_max = None, None
    for record in readable_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, schemas.get(record.schema_id, "?"), record.message_encoding)
        elif isinstance(record, Message):
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            t_min = record.log_time if t_min is None else min(t_min, record.log_time)
            t_max = record.log_time if t_max is None else max(t_max, record.log_time)
    topics = [TopicInfo(name, type_, counts.get(cid, 0), enc) for cid, (name, type_, enc) in channels.items()]
    return sorted(topics, key=lambda t: t.name), t_min or 0, t_max or 0


def read_summary(f: BinaryIO) -> tuple[Any, Any]:
    """(a reader, the MCAP summary with its statistics) of an open file; the summary None for a file without (an
    unfinished one, even one too short to hold its magic)."""
    try:
        reader = make_reader(f)
        summary = reader.get_summary()
    except Exception:  # the mcap reader raises several types for a damaged or unfinished file
        return None, None
    return reader, summary if summary is not None and summary.statistics is not None else None


def read_info(bag_dir: Path) -> BagInfo:
    """Summary of a bag from its MCAP summary section (channels, schemas, statistics); for a file without one
    (the recorder was killed) from the records that can still be read."""
    path = bag_mcap_file(bag_dir)
    published_by: dict[str, dict[str, int]] = {}
    with open(path, "rb") as f:
        reader, summary = read_summary(f)
        if summary is not None:
            published_by = _published_in(reader)
    if summary is None:
        topics, start, end = salvage(path)
        return BagInfo([path.name + " (not finalised: completed chunks only)"], path.stat().st_size, "mcap",
                       "jazzy", start, end, topics)
    stats = summary.statistics
    topics = [TopicInfo(ch.topic, summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "?",
                        stats.channel_message_counts.get(ch_id, 0), ch.message_encoding)
              for ch_id, ch in summary.channels.items()]
    distro = "jazzy"
    meta = path.parent / "metadata.yaml"
    if meta.exists():
        distro = (yaml.safe_load(meta.read_text()) or {}).get("rosbag2_bagfile_information", {}).get(
            "ros_distro", distro)
    return BagInfo([path.name], path.stat().st_size, "mcap", distro, stats.message_start_time,
                   stats.message_end_time, sorted(topics, key=lambda t: t.name), published_by)


def _published_in(reader: McapReader) -> dict[str, dict[str, int]]:
    """Per node, per-topic publish counts from the nodes' final reports on /diagnostics (hawkeye_common.node_main)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    reports = []
    for _schema, _channel, message in reader.iter_messages(topics=[DIAGNOSTICS]):
        reports.extend(deserialize_message(message.data, DiagnosticArray).status)
    return published_per_node(reports)


def _human_size(n: int) -> str:
    """A size of n bytes as `ros2 bag info` prints it."""
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _when(ns: int) -> str:
    """A time of ns since the epoch as `ros2 bag info` prints it: the UTC date, then the seconds."""
    dt = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc)
    return f"{dt:%b %d %Y %H:%M:%S}.{ns % 1_000_000_000:09d} ({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})"


def format_info(info: BagInfo) -> str:
    """The layout of `ros2 bag info`."""
    lines = [
        f"Files:             {', '.join(info.files)}",
        f"Bag size:          {_human_size(info.size_bytes)}",
        f"Storage id:        {info.storage}",
        f"ROS Distro:        {info.ros_distro}",
        f"Duration:          {(info.end_ns - info.start_ns) / 1e9:.9f}s",
        f"Start:             {_when(info.start_ns)}",
        f"End:               {_when(info.end_ns)}",
        f"Messages:          {info.message_count}",
    ]
    counts = info.published
    for k, t in enumerate(info.topics):
        head = "Topic information: " if k == 0 else " " * 19
        published = f" | Published: {counts[t.name]}" if t.name in counts else ""
        lines.append(f"{head}Topic: {t.name} | Type: {t.type} | Count: {t.count}{published} | "
                     f"Serialization Format: {t.serialization_format}")
    if counts:
        lost = info.incomplete()
        lines.append("Completeness:      " + (
            f"every message of the {len(counts)} topics with publisher reports" if not lost else
            "LOST " + ", ".join(f"{topic} {rec}/{pub}" for topic, (rec, pub) in lost.items())))
    return "\n".join(lines) + "\n"
