"""The launcher's command line."""

from __future__ import annotations

import argparse
from pathlib import Path

from hawkeye_tools.bringup.plan import ROOT
from hawkeye_tools.bringup.supervisor import RESTART_WINDOW_S, RespawnPolicy
from hawkeye_tools.foxglove_bridge import host_port
from hawkeye_tools.links import Links

DESCRIPTION = ("Run a scenario: one process per node (or every stage in this process, --in-process), the nodes' log "
               "lines prefixed with their names, the run recorded and summarised.")
# Options that exclude each other: (whether they are both given, the error).
EXCLUSIONS = (
    (lambda a: a.in_process and a.realtime, "--in-process runs in lockstep; --realtime needs the graph"),
    (lambda a: a.in_process and a.container, "--in-process runs every stage in this process already; --container "
                                             "is for the graph"),
    (lambda a: a.in_process and a.domain_id is not None, "--in-process uses no DDS domain"),
    (lambda a: a.respawn is not None and a.no_respawn, "--respawn and --no-respawn exclude each other"),
    (lambda a: a.in_process and a.prefix, "--in-process starts no node processes to prefix"),
    (lambda a: a.in_process and a.foxglove, "--in-process has no graph to serve; --foxglove is for the graph"),
    (lambda a: a.in_process and a.respawn is not None, "--in-process runs no processes to respawn"),
    (lambda a: a.command_delay and not a.in_process, "--command-delay needs --in-process (in the graph, commands "
                                                     "arrive when they arrive)"),
    (lambda a: (a.delay or a.loss) and not a.in_process, "--delay and --loss need --in-process (the graph's links "
                                                         "delay and lose what they do)"),
    (lambda a: (a.delay or a.loss) and a.command_delay, "--command-delay is a --delay of '/usv_*/cmd_vel>/sim' "
                                                        "when there are links"),
)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="bringup", description=DESCRIPTION)
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper.yaml", help="scenario params file")
    p.add_argument("--duration", type=float, help="simulated seconds (default: the scenario's sim duration_s)")
    p.add_argument("--realtime", action="store_true", help="pace the sim by the wall clock instead of lockstep "
                   "(every node that declares `pacing` takes its real-time defaults)")
    p.add_argument("--no-record", action="store_true", help="do not record an MCAP bag")
    p.add_argument("--bag", type=Path, help="bag directory (default results/<scenario>/bag, replaced each run)")
    p.add_argument("--summary", type=Path, help="summary JSON (default results/<scenario>/summary.json)")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID for the run's nodes")
    p.add_argument("--log-level", choices=["debug", "info", "warn", "error"], help="log level of every node")
    _processes(p)
    p.add_argument("--foxglove", metavar="HOST:PORT",
                   help="serve the live graph to Foxglove over WebSocket (hawkeye_tools.foxglove_bridge), e.g. "
                        "127.0.0.1:8765; connect Foxglove to ws://HOST:PORT")
    _in_process(p)
    return p


def _processes(p: argparse.ArgumentParser) -> None:
    p.add_argument("--container", action="append", default=[], metavar="NODES",
                   help="run these pipeline stages (comma-separated names or patterns, e.g. "
                        "'camera,detector,planner' or 'usv_*/controller') as nodes of one process; repeatable "
                        "(default: one process per node)")
    p.add_argument("--prefix", action="append", default=[], metavar="NODES=COMMAND",
                   help="start these nodes (comma-separated names or patterns) under COMMAND, as a launch file's "
                        "prefix: 'usv_*/controller=ip netns exec boat'; repeatable")
    p.add_argument("--respawn", nargs="?", const="*", metavar="NODES",
                   help="start these pipeline stages again when they die (comma-separated names or patterns; "
                        "without NODES: every stage); default: every stage in real time, none in lockstep")
    p.add_argument("--no-respawn", action="store_true", help="restart no node: the first death stops the run")
    p.add_argument("--respawn-delay", type=float, default=RespawnPolicy.delay_s, metavar="S",
                   help="seconds between a node's death and its restart (default %(default)s)")
    p.add_argument("--max-restarts", type=int, default=RespawnPolicy.max_restarts, metavar="N",
                   help=f"a node that dies more than N times within {RESTART_WINDOW_S:g} s stops the run "
                        "(default %(default)s)")


def _in_process(p: argparse.ArgumentParser) -> None:
    p.add_argument("--in-process", action="store_true",
                   help="run every stage in this process, in lockstep and without DDS (records only with --bag)")
    p.add_argument("--command-delay", type=float, default=0.0, metavar="S",
                   help="with --in-process: every command reaches its hull S seconds after its frame (at most 1 s; "
                        "beyond a step, several are on their way at once), as in real time")
    p.add_argument("--delay", action="append", default=[], metavar="TOPICS[>NODES]=MS[~JITTER_MS]",
                   help="with --in-process: run in virtual real time, the messages of these topics (to these nodes) "
                        "MS +/- JITTER_MS late (hawkeye_tools.links), e.g. '/usv_*/pose>/usv_*/controller=100~25'; "
                        "repeatable")
    p.add_argument("--loss", action="append", default=[], metavar="TOPICS[>NODES]=PERCENT",
                   help="with --in-process: ... and lost with this probability; repeatable")
    p.add_argument("--link-seed", type=int, default=0, metavar="N", help="the seed of the delays' and losses' draws")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    """The options, checked (argparse's exit 2 with the reason on a bad one); `links` parsed from --delay/--loss."""
    p = parser()
    args = p.parse_args(argv)
    for clash, message in EXCLUSIONS:
        if clash(args):
            p.error(message)
    for ok, message in ((args.duration is None or args.duration > 0, "--duration must be > 0"),
                        (args.respawn_delay >= 0.0, "--respawn-delay must be >= 0"),
                        (args.max_restarts >= 0, "--max-restarts must be >= 0"),
                        (args.command_delay >= 0.0, "--command-delay must be >= 0")):
        if not ok:
            p.error(message)
    if args.foxglove:
        try:
            host_port(args.foxglove)
        except ValueError as exc:
            p.error(f"--foxglove {exc}")
    try:
        args.links = Links.parse(args.delay, args.loss, args.link_seed) if args.delay or args.loss else None
    except ValueError as exc:
        p.error(f"--{exc}")
    return args
