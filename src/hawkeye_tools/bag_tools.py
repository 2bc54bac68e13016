"""`hawkeye bag record`, `hawkeye bag info` and `hawkeye bag play` for rosbag2 bags with MCAP storage (no rosbag2
needed).

    python -m hawkeye_tools.bag_tools record (-a | TOPIC ... [-e REGEX]) [--exclude-regex REGEX]
        [--exclude-topics T ...] [-o DIR] [--compression lz4|zstd|none]
    python -m hawkeye_tools.bag_tools info DIR
    python -m hawkeye_tools.bag_tools reindex DIR
    python -m hawkeye_tools.bag_tools play DIR [--rate R] [--clock] [--topics T ...] [--loop] [--start-offset S]

`record` runs the recorder node (hawkeye_tools.recorder_node) until Ctrl-C, which finishes the bag.

`play` republishes the serialized CDR messages as they were recorded (no decode/encode), keeping their original
spacing in log time divided by --rate; --clock also publishes /clock with each message's log time (in place of a
recorded /clock).
"""

from __future__ import annotations

import argparse
import json
import struct
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Schema
from mcap.stream_reader import StreamReader

from hawkeye_common.dds import default_environment
from hawkeye_common.diagnostics import published_per_node, published_total
from hawkeye_common.topics import DIAGNOSTICS
from hawkeye_bag.layout import mcap_file
from hawkeye_bag.writer import SCENARIO_KEY
from hawkeye_bag.messages import MessageDefinitionError, message_class


class BagError(Exception):
    """A bag that cannot be read: printed as one line, exit 1."""


def _mcap_file(bag_dir: Path) -> Path:
    try:
        return mcap_file(bag_dir)
    except FileNotFoundError as exc:
        raise BagError(str(exc)) from None


@dataclass(frozen=True)
class TopicInfo:
    name: str
    type: str
    count: int
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagInfo:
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


def _summary(f: BinaryIO) -> tuple[Any, Any]:
    """(a reader, the MCAP summary with its statistics) of an open file; the summary None for a file without (an
    unfinished one, even one too short to hold its magic)."""
    try:
        reader = make_reader(f)
        summary = reader.get_summary()
    except Exception:  # the mcap reader raises several types for a damaged or unfinished file
        return None, None
    return reader, summary if summary is not None and summary.statistics is not None else None


def reindex(bag_dir: Path) -> tuple[Path, int, Path | None]:
    """Make a bag whose recording was killed (no MCAP summary, no metadata.yaml, a torn last chunk) whole again, as
    `ros2 bag reindex` does: every message of its completed chunks, its topics with their QoS, and the scenario it
    keeps, written again into a finished MCAP file with its metadata.yaml. The original file is kept beside it as
    `<file>.torn`. Returns (the new file, messages written, the kept original; None for a bag that was whole,
    which is left alone)."""
    from hawkeye_bag.writer import BagWriter

    path = _mcap_file(bag_dir)
    with open(path, "rb") as f:
        finished = _summary(f)[1] is not None
    if finished and (path.parent / "metadata.yaml").is_file():
        return path, read_info(bag_dir).message_count, None
    staging = path.parent / ".reindex" / path.parent.name  # the same name, so the same file name inside
    if staging.parent.exists():
        raise BagError(f"'{staging.parent}' is in the way: a reindex that did not finish? Remove it and try again")
    schemas: dict[int, str] = {}
    written = 0
    with BagWriter(staging) as bag:
        topics: dict[int, str] = {}
        for record in readable_records(path):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                try:
                    bag.add_topic(record.topic, schemas[record.schema_id],
                                  record.metadata.get("offered_qos_profiles", ""))
                except (KeyError, ValueError, MessageDefinitionError) as exc:
                    print(f"hawkeye bag: reindex leaves out '{record.topic}': {exc}", file=sys.stderr)
                    continue
                topics[record.id] = record.topic
            elif isinstance(record, Message) and record.channel_id in topics:
                bag.write(topics[record.channel_id], record.data, record.log_time, record.publish_time,
                          record.sequence)
                written += 1
            elif isinstance(record, Attachment) and record.media_type == "application/yaml":  # keep_scenario's
                bag.attach(record.name, record.data, record.media_type, record.log_time)
                bag.set_custom_data(SCENARIO_KEY, record.name)
    kept = path.with_name(path.name + ".torn")
    path.rename(kept)
    new = path.parent / bag.file_name
    (staging / bag.file_name).rename(new)
    (staging / "metadata.yaml").replace(path.parent / "metadata.yaml")
    staging.rmdir()
    staging.parent.rmdir()
    return new, written, kept


def read_info(bag_dir: Path) -> BagInfo:
    """Summary of a bag from its MCAP summary section (channels, schemas, statistics); for a file without one
    (the recorder was killed) from the records that can still be read."""
    path = _mcap_file(bag_dir)
    published_by: dict[str, dict[str, int]] = {}
    with open(path, "rb") as f:
        reader, summary = _summary(f)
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


def _published_in(reader) -> dict[str, dict[str, int]]:
    """Per node, per-topic publish counts from the nodes' final reports on /diagnostics (hawkeye_common.node_main)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message

    reports = []
    for _schema, _channel, message in reader.iter_messages(topics=[DIAGNOSTICS]):
        reports.extend(deserialize_message(message.data, DiagnosticArray).status)
    return published_per_node(reports)


def _human_size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"


def _when(ns: int) -> str:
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


def play(bag_dir: Path, rate: float = 1.0, clock: bool = False, topics: list[str] | None = None,
         wait_for_subscribers_s: float = 2.0, loop: bool = False, start_offset_s: float = 0.0) -> int:
    """Republish the bag's messages with their recorded spacing, from `start_offset_s` (s) after the bag's first
    message, again and again with `loop` (until Ctrl-C); returns the number published. Playing starts once every
    topic has a subscriber, or after wait_for_subscribers_s (s) at the latest. With `clock` the player's own /clock
    takes the place of a recorded one, so that the nodes see one clock."""
    import rclpy
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock


    if rate <= 0:
        raise BagError(f"--rate must be > 0, got {rate}")
    if start_offset_s < 0:
        raise BagError(f"--start-offset must be >= 0 s, got {start_offset_s}")
    info = read_info(bag_dir)
    known = {t.name for t in info.topics}
    wanted = set(topics) if topics else known
    unknown = wanted - known
    if unknown:
        raise BagError(f"topics not in the bag: {', '.join(sorted(unknown))}")
    if clock:
        wanted.discard("/clock")
    default_environment()
    rclpy.init()
    node = rclpy.create_node("hawkeye_bag_player")
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST, depth=100)
    pubs = {t.name: node.create_publisher(message_class(t.type), t.name, qos)
            for t in info.topics if t.name in wanted and t.type.count("/") == 2}
    clock_pub = node.create_publisher(Clock, "/clock", 10) if clock else None
    sent = 0
    try:
        deadline = time.monotonic() + wait_for_subscribers_s
        while time.monotonic() < deadline and not all(p.get_subscription_count() for p in pubs.values()):
            rclpy.spin_once(node, timeout_sec=0.05)
        start_ns = info.start_ns + round(start_offset_s * 1e9)
        while True:
            t0_wall, t0_bag = time.monotonic(), None
            with open(_mcap_file(bag_dir), "rb") as f:
                for _schema, channel, message in make_reader(f).iter_messages(topics=sorted(pubs),
                                                                              start_time=start_ns):
                    if t0_bag is None:
                        t0_bag = message.log_time
                    due = t0_wall + (message.log_time - t0_bag) / 1e9 / rate
                    while (wait := due - time.monotonic()) > 0:
                        rclpy.spin_once(node, timeout_sec=min(wait, 0.05))
                    if clock_pub is not None:
                        clock_pub.publish(Clock(clock=_stamp(message.log_time)))
                    pubs[channel.topic].publish(message.data)
                    sent += 1
            if not loop or t0_bag is None:
                break
        for pub in pubs.values():
            pub.wait_for_all_acked()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return sent


def _stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def recorder_arguments(topics: list[str], output: Path, compression: str, regex: str = "",
                       exclude_regex: str = "", exclude_topics: list[str] | None = None) -> list[str]:
    """The ROS arguments (from `--ros-args` on) that give the recorder node `bag record`'s choices."""
    # Its own node name, so that it can run beside a launcher's /recorder.
    argv = ["--ros-args", "-r", "__node:=hawkeye_bag_recorder", "-p", f"output:={output}",
            "-p", f"compression:={compression}"]
    for key, names in (("topics", topics), ("exclude_topics", exclude_topics)):
        if names:
            argv += ["-p", f"{key}:=[" + ",".join(json.dumps(t) for t in names) + "]"]
    for key, value in (("regex", regex), ("exclude_regex", exclude_regex)):
        if value:
            argv += ["-p", f"{key}:={json.dumps(value)}"]  # quoted: a YAML string, whatever it holds
    return argv


def record(topics: list[str], output: Path | None, compression: str, regex: str = "", exclude_regex: str = "",
           exclude_topics: list[str] | None = None) -> int:
    """Run the recorder node on `topics` (every topic if empty and no `regex`) until Ctrl-C, less the excluded
    ones; its exit code (2: bad parameter)."""
    from hawkeye_tools.recorder_node import main as recorder_main

    out = output or Path(datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S"))  # ros2 bag record's default name
    return recorder_main(["hawkeye bag record",
                          *recorder_arguments(topics, out, compression, regex, exclude_regex, exclude_topics)])


def arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`p` with `hawkeye bag`'s verbs (the shell completion builds one tree of every verb)."""
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="record topics into a bag until Ctrl-C")
    r.add_argument("topics", nargs="*", help="topics to record (relative names are taken from /)")
    r.add_argument("-a", "--all", action="store_true", help="record every topic, including ones that appear later")
    r.add_argument("-o", "--output", type=Path, help="bag directory to create (default rosbag2_<date>-<time>)")
    r.add_argument("--compression", choices=["lz4", "zstd", "none"], default="lz4",
                   help="MCAP chunk compression (default lz4)")
    r.add_argument("-e", "--regex", default="", help="record only the topics this regular expression finds")
    r.add_argument("--exclude-regex", default="", help="record no topic this regular expression finds")
    r.add_argument("--exclude-topics", nargs="+", default=[], metavar="TOPIC", help="topics not to record")
    i = sub.add_parser("info", help="print a bag's summary like ros2 bag info")
    i.add_argument("bag", type=Path)
    ri = sub.add_parser("reindex", help="make a bag whose recording was killed whole again, like ros2 bag reindex")
    ri.add_argument("bag", type=Path)
    pl = sub.add_parser("play", help="republish a bag's messages with their original timing")
    pl.add_argument("bag", type=Path)
    pl.add_argument("--rate", "-r", type=float, default=1.0, help="playback speed factor")
    pl.add_argument("--clock", action="store_true", help="also publish /clock from the messages' log times")
    pl.add_argument("--topics", nargs="+", help="only these topics")
    pl.add_argument("-l", "--loop", action="store_true", help="play again from the start when the bag ends")
    pl.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                    help="start S seconds after the bag's first message")
    pl.add_argument("--wait-for-subscribers", type=float, default=2.0, metavar="S",
                    help="wait up to S seconds for every topic to have a subscriber before playing (default 2)")
    return p


def main(argv: list[str] | None = None) -> int:
    p = arguments(argparse.ArgumentParser(prog="hawkeye bag",
                                          description="Record, inspect and replay rosbag2 (MCAP) bags."))
    args = p.parse_args(argv)
    if args.cmd == "record":
        if [args.all, bool(args.topics or args.regex)].count(True) != 1:
            p.error("record needs either -a/--all, or topics and/or -e/--regex")
        return record(args.topics, args.output, args.compression, args.regex, args.exclude_regex,
                      args.exclude_topics)
    try:
        if args.cmd == "info":
            sys.stdout.write(format_info(read_info(args.bag)))
        elif args.cmd == "reindex":
            path, n, kept = reindex(args.bag)
            print(f"{args.bag} is whole: nothing to do" if kept is None else
                  f"reindexed {args.bag}: {n} messages in {path.name}, with metadata.yaml (the original kept as "
                  f"{kept.name})")
        else:
            n = play(args.bag, args.rate, args.clock, args.topics, args.wait_for_subscribers, args.loop,
                     args.start_offset)
            print(f"played {n} messages", file=sys.stderr)
    except (BagError, MessageDefinitionError) as exc:
        print(f"hawkeye bag: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
