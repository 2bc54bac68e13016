"""`hawkeye bag record`, `hawkeye bag info`, `hawkeye bag reindex` and `hawkeye bag play` for rosbag2 bags with
MCAP storage (no rosbag2 needed).

    python -m hawkeye_tools.bag_tools record (-a | TOPIC ... [-e REGEX]) [--exclude-regex REGEX]
        [--exclude-topics T ...] [-o DIR] [--compression lz4|zstd|none]
    python -m hawkeye_tools.bag_tools info DIR
    python -m hawkeye_tools.bag_tools reindex DIR
    python -m hawkeye_tools.bag_tools play DIR [--rate R] [--clock] [--topics T ...] [--loop] [--start-offset S]

`record` runs the recorder node (hawkeye_tools.recorder_node) until Ctrl-C, which finishes the bag. `info` is
:mod:`hawkeye_tools.bag_info`, `reindex` :mod:`hawkeye_tools.bag_reindex` and `play` :mod:`hawkeye_tools.bag_play`.

`play` republishes the serialized CDR messages as they were recorded (no decode/encode), keeping their original
spacing in log time divided by --rate; --clock also publishes /clock with each message's log time (in place of a
recorded /clock).
"""

from __future__ import annotations

import argparse
import json
import sys
from datetime import datetime
from pathlib import Path

from hawkeye_bag.messages import MessageDefinitionError
from hawkeye_tools.bag_info import BagError, format_info, read_info
from hawkeye_tools.bag_play import play
from hawkeye_tools.bag_reindex import reindex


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
    """`hawkeye bag` with the arguments argv (sys.argv's if None); its exit code."""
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
