"""`hawkeye interface show TYPE [--all-comments | --no-comments]`: an interface's definition as `ros2 interface show`
prints it, from the installed .msg/.srv/.action files (no ROS graph).

The file's own lines come as written, comments and blank lines included (none with `--no-comments`); after each
field of a message type, that type's definition follows one tab further in, without its comments and blank lines
(with them under `--all-comments`). Field types are resolved as rosidl does: a bare name is of the same package.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from hawkeye_bag.messages import default_share_dirs

_KINDS = ("msg", "srv", "action")
_SEPARATOR = "---"  # between a service's request and response, and an action's goal, result and feedback


def interface_path(type_name: str, share_dirs: Sequence[Path] | None = None) -> Path:
    """The installed file of `type_name` ("pkg/msg/Type", "pkg/srv/Type" or "pkg/action/Type"); LookupError when
    there is none, ValueError for a malformed name."""
    parts = type_name.split("/")
    if len(parts) != 3 or parts[1] not in _KINDS or not all(parts):
        raise ValueError(f"invalid interface name '{type_name}': expected pkg/msg|srv|action/Type")
    package, kind, name = parts
    for share in share_dirs if share_dirs is not None else default_share_dirs():
        path = Path(share) / package / kind / f"{name}.{kind}"
        if path.is_file():
            return path
    raise LookupError(f"unknown interface '{type_name}'")


def show_lines(type_name: str, comments: bool = True, nested_comments: bool = False, indent: int = 0,
               share_dirs: Sequence[Path] | None = None) -> Iterator[str]:
    """The lines `ros2 interface show` prints for `type_name` (module docstring)."""
    from rosidl_adapter.parser import parse_message_string

    package = type_name.split("/")[0]
    for raw in interface_path(type_name, share_dirs).read_text(encoding="utf-8").splitlines():
        text = raw.rstrip()
        spec = None if text == _SEPARATOR else parse_message_string(package, "Line", text)
        field = spec.fields[0] if spec is not None and spec.fields else None
        if not comments:
            if not text or (spec is not None and spec.annotations.get("comment")):
                continue  # a blank or a comment line
            note = field.annotations.get("comment") if field is not None else None
            if note:  # a field's trailing comment
                text = text[:text.find(note[0]) - 1].strip()
        yield "\t" * indent + text if text else ""
        if field is not None and not field.type.is_primitive_type():
            nested = f"{field.type.pkg_name}/msg/{field.type.type}"
            yield from show_lines(nested, nested_comments, nested_comments, indent + 1, share_dirs)


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with `hawkeye interface`'s verbs (the shell completion builds one tree of every verb)."""
    verbs = parser.add_subparsers(dest="verb", required=True)
    show = verbs.add_parser("show", help="output the interface definition, as `ros2 interface show`")
    show.add_argument("type", help="e.g. geometry_msgs/msg/Twist; '-' reads it from stdin")
    which = show.add_mutually_exclusive_group()
    which.add_argument("--all-comments", action="store_true", help="also the nested definitions' comments")
    which.add_argument("--no-comments", action="store_true", help="no comments and no blank lines")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = arguments(argparse.ArgumentParser(prog="hawkeye interface", description="ROS 2 interface definitions."))
    args = parser.parse_args(argv)
    type_name = sys.stdin.readline().strip() if args.type == "-" else args.type
    try:
        for line in show_lines(type_name, comments=not args.no_comments, nested_comments=args.all_comments):
            print(line)
    except (ValueError, LookupError) as exc:
        print(f"hawkeye interface: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
