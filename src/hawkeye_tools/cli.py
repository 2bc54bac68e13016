"""`hawkeye`: ros2cli-style inspection of a running graph, built on rclpy (there is no `ros2` command here).

    hawkeye topic list [-t]
    hawkeye topic echo TOPIC [TYPE] [--once] [-n N] [--field a.b] [--no-arr]
    hawkeye topic hz TOPIC [--window N] [--duration S] [--header-stamp]
    hawkeye topic delay TOPIC [--window N] [--duration S] [--use-sim-time]
    hawkeye topic info TOPIC [-v]
    hawkeye topic bw TOPIC [--window N] [--duration S]
    hawkeye topic pub TOPIC TYPE 'yaml' [--once | -r HZ] [--times N]
    hawkeye node list
    hawkeye node info NODE
    hawkeye param list|dump NODE
    hawkeye param get NODE NAME
    hawkeye param set NODE NAME VALUE
    hawkeye param describe NODE NAME ...
    hawkeye bag record (-a | TOPIC ... [-e RE]) [--exclude-regex RE] [--exclude-topics T ...] [-o DIR]
        [--compression C]                                                     (hawkeye_tools.bag_tools)
    hawkeye bag info DIR
    hawkeye bag reindex DIR
    hawkeye bag play DIR [--rate R] [--clock] [--topics ...] [--loop] [--start-offset S]
    hawkeye analyze DIR [--out OUT] [--config PARAMS] [--band B]               (hawkeye_eval.analyze)
    hawkeye config generate --seed S [--usvs N] [--shape SHAPE] [-o FILE]      (hawkeye_tools.scenario_generator)
    hawkeye config check FILE | show FILE [NODE]                               (hawkeye_tools.scenario_check)
    hawkeye interface show TYPE [--all-comments | --no-comments]               (hawkeye_tools.interface_verbs)
    hawkeye interface list|packages [-m|-s|-a] | package PKG | proto TYPE [--no-quotes]
    hawkeye foxglove [--address HOST:PORT] [--use-sim-time] [--params-file F]  (hawkeye_tools.foxglove_verb)

Like ros2cli, a topic's type is found from the graph. An unknown topic, node, type or parameter gives a one-line
error and exit 1.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from typing import Any

from hawkeye_tools.cli_error import CliError
from hawkeye_tools.graph import Graph
from hawkeye_tools.node_verbs import cmd_node_info, cmd_node_list
from hawkeye_tools.param_verbs import (cmd_param_describe, cmd_param_dump, cmd_param_get, cmd_param_list,
                                       cmd_param_set)
from hawkeye_tools.topic_verbs import (cmd_topic_bw, cmd_topic_delay, cmd_topic_echo, cmd_topic_hz, cmd_topic_info,
                                       cmd_topic_list, cmd_topic_pub)


def _periodic(topic: Any, name: str, help: str, func: Any, window: int, window_help: str) -> Any:
    """A `topic` verb that reports once a second over a window of recent messages (hz, bw)."""
    sub = topic.add_parser(name, help=help)
    sub.add_argument("topic")
    sub.add_argument("--window", "-w", type=int, default=window, help=window_help)
    sub.add_argument("--duration", type=float, help="stop after this many seconds (default: until Ctrl-C)")
    sub.set_defaults(func=func)
    return sub


def parser(complete: bool = False) -> argparse.ArgumentParser:
    """The command's parser. With `complete` (shell completion) the verbs that work on files get their own whole
    parsers, which cost their modules' imports; otherwise they are named only, and take over before it runs."""
    p = argparse.ArgumentParser(prog="hawkeye", description="Inspect a running Hawk-eye (or any ROS 2) graph, its "
                                "bags, scenario files and message definitions, as ros2cli does. "
                                "'hawkeye VERB --help' for a verb's own options.")
    verbs = p.add_subparsers(dest="verb", required=True)
    for name, help_text in OFFLINE_HELP.items():
        if complete:
            importlib.import_module(OFFLINE_VERBS[name]).arguments(verbs.add_parser(name, help=help_text))
        else:
            verbs.add_parser(name, help=help_text, add_help=False)
    _topic_verbs(verbs.add_parser("topic", help="topics of the graph").add_subparsers(dest="cmd", required=True))
    _node_verbs(verbs.add_parser("node", help="nodes of the graph").add_subparsers(dest="cmd", required=True))
    _param_verbs(verbs.add_parser("param", help="parameters of a node").add_subparsers(dest="cmd", required=True))
    return p


def _topic_verbs(topic: Any) -> None:
    t_list = topic.add_parser("list", help="list topics")
    t_list.add_argument("-t", "--show-types", action="store_true", help="also show each topic's type")
    t_list.set_defaults(func=cmd_topic_list)
    echo = topic.add_parser("echo", help="print messages as YAML")
    echo.add_argument("topic")
    echo.add_argument("message_type", nargs="?", help="e.g. geometry_msgs/msg/Twist: no need to wait for a publisher")
    echo.add_argument("--once", action="store_true", help="print one message and exit")
    echo.add_argument("-n", type=int, default=None, help="print N messages and exit")
    echo.add_argument("--field", help="print only this field (a.b.c)")
    echo.add_argument("--no-arr", action="store_true", help="summarise every array")
    echo.set_defaults(func=cmd_topic_echo)
    hz = _periodic(topic, "hz", "message rate", cmd_topic_hz, 10000, "number of periods in the statistics")
    hz.add_argument("--header-stamp", action="store_true",
                    help="the rate of the messages' header stamps (in lockstep: per simulated second), not of "
                    "their arrivals")
    delay = _periodic(topic, "delay", "delay from the messages' header stamps", cmd_topic_delay, 10000,
                      "number of messages in the statistics")
    delay.add_argument("--use-sim-time", action="store_true", help="measure on /clock's time, not the wall clock")
    info = topic.add_parser("info", help="type and endpoints of a topic")
    info.add_argument("topic")
    info.add_argument("-v", "--verbose", action="store_true", help="each endpoint's node, GID and QoS")
    info.set_defaults(func=cmd_topic_info)
    _periodic(topic, "bw", "bandwidth of the serialized messages", cmd_topic_bw, 100,
              "number of messages in the statistics")
    _topic_pub(topic)


def _topic_pub(topic: Any) -> None:
    pub = topic.add_parser("pub", help="publish a message given as YAML")
    pub.add_argument("topic")
    pub.add_argument("message_type", help="e.g. geometry_msgs/msg/Twist")
    pub.add_argument("values", nargs="?", default="{}", help="YAML mapping of the fields, e.g. '{linear: {x: 1.0}}'; "
                     "a Time field given 'now' and a Header given 'auto' are stamped as each message is sent")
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


def _node_verbs(node: Any) -> None:
    node.add_parser("list", help="list nodes").set_defaults(func=cmd_node_list)
    n_info = node.add_parser("info", help="a node's publishers, subscribers, services and actions")
    n_info.add_argument("node", help="full node name, e.g. /usv_1/controller")
    n_info.add_argument("--include-hidden", action="store_true", help="also show hidden topics and services")
    n_info.set_defaults(func=cmd_node_info)


def _param_verbs(param: Any) -> None:
    for verb, func, help_text, extra in (("list", cmd_param_list, "list parameter names", ()),
                                         ("get", cmd_param_get, "print a parameter's value", ("name",)),
                                         ("set", cmd_param_set, "set a parameter (VALUE is YAML)", ("name", "value")),
                                         ("dump", cmd_param_dump, "print all parameters as a params file", ()),
                                         ("describe", cmd_param_describe, "show parameters' types, descriptions "
                                          "and constraints", ("names",))):
        sub = param.add_parser(verb, help=help_text)
        sub.add_argument("node", help="full node name, e.g. /usv_1/controller")
        for name in extra:
            sub.add_argument(name, nargs="+" if name == "names" else None)
        if verb == "get":
            sub.add_argument("--hide-type", action="store_true", help="print only the value")
        sub.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the node's services")
        sub.set_defaults(func=func)


# Verbs handed over whole, before any ROS context exists: those that work on files, and the live view (a node of
# its own).
OFFLINE_VERBS = {"bag": "hawkeye_tools.bag_tools", "analyze": "hawkeye_eval.analyze",
                 "config": "hawkeye_tools.config_verbs", "interface": "hawkeye_tools.interface_verbs",
                 "foxglove": "hawkeye_tools.foxglove_verb"}
OFFLINE_HELP = {"bag": "record, inspect and play bags (record, info, play)",
                "analyze": "metrics, plots and a report from a recorded run's bag",
                "config": "scenario params files (generate, check, show)",
                "interface": "message, service and action definitions (show, list, packages, package, proto)",
                "foxglove": "serve the live graph to Foxglove over WebSocket"}


def main(argv: list[str] | None = None) -> int:
    if "_ARGCOMPLETE" in os.environ:  # the shell asks for completions (register-python-argcomplete hawkeye)
        import argcomplete

        argcomplete.autocomplete(parser(complete=True))  # prints them and exits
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
