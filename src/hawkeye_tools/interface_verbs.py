"""`hawkeye interface ...`: the installed interfaces, as `ros2 interface` shows them (no ROS graph).

    hawkeye interface show TYPE [--all-comments | --no-comments]
    hawkeye interface list [-m | -s | -a]
    hawkeye interface packages [-m | -s | -a]
    hawkeye interface package PACKAGE
    hawkeye interface proto TYPE [--no-quotes]

`show` prints an interface's definition from its installed .msg/.srv/.action file.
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


def installed(share_dirs: Sequence[Path] | None = None) -> dict[str, list[str]]:
    """Every installed interface by package, as the ament index lists them ({"std_msgs": ["std_msgs/msg/Bool",
    ...]}), packages and names sorted."""
    found: dict[str, set[str]] = {}
    for share in share_dirs if share_dirs is not None else default_share_dirs():
        index = Path(share) / "ament_index" / "resource_index" / "rosidl_interfaces"
        for entry in sorted(index.iterdir()) if index.is_dir() else ():
            names = found.setdefault(entry.name, set())
            for line in entry.read_text(encoding="utf-8").split():
                stem, _, suffix = line.rpartition(".")
                if suffix in _KINDS and stem.startswith(f"{suffix}/"):
                    names.add(f"{entry.name}/{stem}")
    return {package: sorted(names) for package, names in sorted(found.items())}


def proto(type_name: str) -> str:
    """A message type's default value as YAML, what `ros2 interface proto` prints (for `topic pub` to start from)."""
    from hawkeye_bag.messages import message_class
    from hawkeye_tools.message_yaml import message_yaml

    if type_name.split("/")[1:2] != ["msg"]:
        raise ValueError(f"'{type_name}' is not a message type (pkg/msg/Type)")
    return message_yaml(message_class(type_name)())


def _kind_flags(p: argparse.ArgumentParser) -> None:
    kind = p.add_mutually_exclusive_group()
    for flag, long, const, what in (("-m", "--only-msgs", "msg", "messages"), ("-s", "--only-srvs", "srv", "services"),
                                    ("-a", "--only-actions", "action", "actions")):
        kind.add_argument(flag, long, dest="only", action="store_const", const=const, help=f"only {what}")


def arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`parser` with `hawkeye interface`'s verbs (the shell completion builds one tree of every verb)."""
    verbs = parser.add_subparsers(dest="verb", required=True)
    show = verbs.add_parser("show", help="output the interface definition, as `ros2 interface show`")
    show.add_argument("type", help="e.g. geometry_msgs/msg/Twist; '-' reads it from stdin")
    which = show.add_mutually_exclusive_group()
    which.add_argument("--all-comments", action="store_true", help="also the nested definitions' comments")
    which.add_argument("--no-comments", action="store_true", help="no comments and no blank lines")
    _kind_flags(verbs.add_parser("list", help="list all interface types available"))
    _kind_flags(verbs.add_parser("packages", help="output a list of packages that provide interfaces"))
    verbs.add_parser("package", help="output a list of available interface types within one package").add_argument(
        "package", help="e.g. geometry_msgs")
    proto_verb = verbs.add_parser("proto", help="output a message's prototype (its default value as YAML)")
    proto_verb.add_argument("type", help="e.g. geometry_msgs/msg/Twist")
    proto_verb.add_argument("--no-quotes", action="store_true", help="without the outer quotes")
    return parser


def _run(args: argparse.Namespace) -> list[str]:
    """The verb's output lines; ValueError or LookupError for an unknown or malformed name."""
    if args.verb == "show":
        type_name = sys.stdin.readline().strip() if args.type == "-" else args.type
        return list(show_lines(type_name, comments=not args.no_comments, nested_comments=args.all_comments))
    if args.verb == "proto":
        text = proto(args.type)
        return [text.rstrip("\n") if args.no_quotes else f'"{text}"']
    every = installed()
    if args.verb == "package":
        if args.package not in every:
            raise LookupError(f"unknown package '{args.package}'")
        return every[args.package]
    if args.verb == "packages":
        return [package for package, names in every.items()
                if args.only is None or any(name.split("/")[1] == args.only for name in names)]
    lines = []
    for kind, title in (("msg", "Messages"), ("srv", "Services"), ("action", "Actions")):
        if args.only in (None, kind):
            lines += [f"{title}:"] + [f"    {name}" for names in every.values() for name in names
                                      if name.split("/")[1] == kind]
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = arguments(argparse.ArgumentParser(prog="hawkeye interface", description="ROS 2 interface definitions."))
    args = parser.parse_args(argv)
    try:
        lines = _run(args)
    except (ValueError, LookupError) as exc:
        print(f"hawkeye interface: {exc}", file=sys.stderr)
        return 1
    try:
        for line in lines:
            print(line)
    except BrokenPipeError:  # `hawkeye interface list | head`
        sys.stderr.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
