"""`hawkeye config ...`: verbs that work on scenario params files (no ROS graph).

    hawkeye config generate --seed S [--usvs N] [--shape v|line|ring|grid|random] [-o FILE]
    hawkeye config check FILE
    hawkeye config show FILE [NODE] [--pacing lockstep|realtime]
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path
from typing import Any

from hawkeye_common.config import PACINGS

# verb -> (module, prefix of its `arguments` and `main`)
VERBS = {"generate": ("hawkeye_tools.scenario_generator", ""), "check": (__name__, "check_"),
         "show": (__name__, "show_")}


def _verb(name: str, what: str) -> Any:
    module, prefix = VERBS[name]
    return getattr(importlib.import_module(module), prefix + what)


def check_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`p` with `hawkeye config check`'s arguments."""
    p.add_argument("file", type=Path, help="scenario params file, e.g. config/paper.yaml")
    return p


def show_arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`p` with `hawkeye config show`'s arguments."""
    check_arguments(p)
    p.add_argument("node", nargs="?", help="only this node, e.g. /planner or usv_1/controller")
    p.add_argument("--pacing", choices=PACINGS, help="for a run at this pacing (default: the sim's in the file; "
                   "the launcher's --realtime is realtime)")
    return p


def _checked(verb: str, path: Path, pacing: str | None = None) -> Any:
    """The scenario_check.ScenarioCheck of `path` at `pacing`, or None when it has problems (each on stderr)."""
    from hawkeye_tools.scenario_check import ScenarioError, check_scenario  # after argparse: --help stays fast

    try:
        checked = check_scenario(path, pacing)
    except ScenarioError as exc:
        print(f"hawkeye config {verb}: {exc}", file=sys.stderr)
        return None
    for problem in checked.problems:
        print(f"hawkeye config {verb}: {problem}", file=sys.stderr)
    return None if checked.problems else checked


def check_main(argv: list[str] | None = None) -> int:
    """0 if the file is a good scenario (one line says so), 2 with each problem on stderr."""
    args = check_arguments(argparse.ArgumentParser(
        prog="hawkeye config check", description="Check a scenario params file against the graph it runs: every "
        "section names a node, every key is a parameter of a node it names, every value is one that node "
        "takes.")).parse_args(argv)
    checked = _checked("check", args.file)
    if checked is None:
        return 2
    from hawkeye_tools.scenario_check import DEFAULT, LAUNCHER

    set_here = sum(d.source not in (DEFAULT, LAUNCHER) for params in checked.nodes.values() for d in params.values())
    print(f"{args.file}: OK: {len(checked.nodes)} nodes, {set_here} node parameters set by the file "
          f"({', '.join(checked.nodes)})")
    return 0


def show_main(argv: list[str] | None = None) -> int:
    """The effective parameters of each node (or one) as a params file with comments; 2 on a bad file or node."""
    args = show_arguments(argparse.ArgumentParser(
        prog="hawkeye config show", description="Print the parameters each node of a scenario's graph takes, "
        "with where each value comes from, its description and units, as a params file.")).parse_args(argv)
    checked = _checked("show", args.file, args.pacing)
    if checked is None:
        return 2
    only = None
    if args.node is not None:
        fqn = "/" + args.node.strip("/")
        if fqn not in checked.nodes:
            print(f"hawkeye config show: no node {fqn} in {args.file}'s graph (its nodes: "
                  f"{', '.join(checked.nodes)})", file=sys.stderr)
            return 2
        only = [fqn]
    from hawkeye_tools.scenario_check import render

    sys.stdout.write(render(checked, only))
    return 0


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with `hawkeye config`'s verbs and theirs (the shell completion builds one tree of every verb)."""
    verbs = parser.add_subparsers(dest="verb", required=True)
    for name in VERBS:
        _verb(name, "arguments")(verbs.add_parser(name))
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in VERBS:
        asked = bool(argv) and argv[0] in ("-h", "--help")
        usage = "\n".join(line.strip() for line in __doc__.splitlines()[2:5])
        print(f"usage: hawkeye config {{{','.join(VERBS)}}} ...\n{usage}", file=sys.stdout if asked else sys.stderr)
        return 0 if asked else 2
    return _verb(argv[0], "main")(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
