"""`hawkeye config ...`: verbs that work on scenario params files (no ROS graph).

    hawkeye config generate --seed S [--usvs N] [--shape v|line|ring|grid|random] [-o FILE]
"""

from __future__ import annotations

import argparse
import importlib
import sys

VERBS = {"generate": "hawkeye_tools.scenario_generator"}


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with `hawkeye config`'s verbs and theirs (the shell completion builds one tree of every verb)."""
    verbs = parser.add_subparsers(dest="verb", required=True)
    for name, module in VERBS.items():
        importlib.import_module(module).arguments(verbs.add_parser(name))
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] not in VERBS:
        asked = bool(argv) and argv[0] in ("-h", "--help")
        print(f"usage: hawkeye config {{{','.join(VERBS)}}} ...\n{__doc__.splitlines()[2].strip()}",
              file=sys.stdout if asked else sys.stderr)
        return 0 if asked else 2
    return importlib.import_module(VERBS[argv[0]]).main(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
