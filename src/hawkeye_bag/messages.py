"""ROS 2 message types by name, their complete `ros2msg` definitions as rosbag2 stores them in an MCAP schema, and
their type description hashes (RIHS01)."""

from __future__ import annotations

import importlib
import json
import os
import re
import sys
from collections.abc import Sequence
from pathlib import Path

DEFINITION_SEPARATOR = "=" * 80

# .msg builtin types (ROS 2 interface spec); anything else on a field line names another message.
_BUILTIN_TYPES = frozenset(
    {
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
        "int32", "uint32", "int64", "uint64", "string", "wstring",
    }
)
# A field type: base name, optional string bound "<=N", optional array suffix "[]", "[N]" or "[<=N]".
_FIELD_TYPE = re.compile(
    r"^(?P<base>[A-Za-z][A-Za-z0-9_]*(?:/[A-Za-z][A-Za-z0-9_]*){0,2})(?:<=\d+)?(?:\[(?:<=)?\d*\])?$"
)
_TYPE_NAME = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:msg/)?([A-Za-z][A-Za-z0-9_]*)$")


class MessageDefinitionError(LookupError):
    """A message type's .msg file cannot be found or its name is malformed."""


def split_type_name(type_name: str) -> tuple[str, str]:
    """("pkg", "Type") from "pkg/msg/Type" or "pkg/Type"; raises MessageDefinitionError on anything else."""
    m = _TYPE_NAME.match(type_name)
    if m is None:
        raise MessageDefinitionError(f"message type '{type_name}' is not of the form pkg/msg/Type or pkg/Type")
    return m.group(1), m.group(2)


def message_class(type_name: str) -> type:
    """The Python class of message type "pkg/msg/Type" (or "pkg/Type"); MessageDefinitionError if not installed."""
    pkg, name = split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except (ImportError, AttributeError):
        raise MessageDefinitionError(f"message type '{type_name}' is not installed") from None


def default_share_dirs() -> list[Path]:
    """<sys.prefix>/share first, then <prefix>/share for every AMENT_PREFIX_PATH entry."""
    dirs = [Path(sys.prefix) / "share"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix and (Path(prefix) / "share") not in dirs:
            dirs.append(Path(prefix) / "share")
    return dirs


def _msg_dependencies(text: str, package: str) -> list[str]:
    """Sorted, unique "pkg/Type" names of the non-builtin field types in a .msg text of `package`."""
    deps: set[str] = set()
    for line in text.splitlines():
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        m = _FIELD_TYPE.match(words[0])
        if m is None:
            continue
        base = m.group("base")
        if base in _BUILTIN_TYPES:
            continue
        parts = base.split("/")
        if len(parts) == 1:
            # "Header" is the one bare name that means another package's type.
            deps.add("std_msgs/Header" if base == "Header" else f"{package}/{base}")
        else:
            deps.add(f"{parts[0]}/{parts[-1]}")
    return sorted(deps)


def _read_msg(package: str, name: str, share_dirs: Sequence[Path], root: str) -> str:
    for share in share_dirs:
        path = Path(share) / package / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text(encoding="utf-8")
    where = ", ".join(str(Path(s) / package / "msg") for s in share_dirs)
    context = "" if root == f"{package}/{name}" else f" (needed by {root})"
    raise MessageDefinitionError(f"no .msg file for message type '{package}/msg/{name}'{context}; looked in {where}")


def message_definition(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The complete ``ros2msg`` definition of `type_name` as rosbag2 concatenates it.

    The type's own .msg text comes first; then, depth first in sorted order and each once, every message it
    depends on as a line of 80 '=', a line ``MSG: pkg/Type`` and that type's .msg text. Texts are kept verbatim
    (so, as in rosbag2, a blank line precedes each separator); only trailing whitespace at the very end is removed.
    `share_dirs` defaults to <sys.prefix>/share then the AMENT_PREFIX_PATH shares.
    """
    package, name = split_type_name(type_name)
    dirs = list(share_dirs) if share_dirs is not None else default_share_dirs()
    root = f"{package}/{name}"
    seen = {root}

    def expand(pkg: str, typ: str, depth: int) -> str:
        if depth > 64:
            raise MessageDefinitionError(f"message type '{type_name}' nests deeper than 64 levels")
        text = _read_msg(pkg, typ, dirs, root)
        out = [text]
        for dep in _msg_dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_pkg, dep_name = dep.split("/")
            out.append(f"\n{DEFINITION_SEPARATOR}\nMSG: {dep}\n")
            out.append(expand(dep_pkg, dep_name, depth + 1))
        return "".join(out)

    return expand(package, name, 0).rstrip()


def message_type_hash(type_name: str, share_dirs: Sequence[Path] | None = None) -> str:
    """The type description hash of `type_name` ("RIHS01_<sha256 hex>", REP 2011), as rosidl generated it into the
    type's .json beside its .msg: what rclpy reports as a topic's type hash and rosbag2 records."""
    package, name = split_type_name(type_name)
    full = f"{package}/msg/{name}"
    for share in share_dirs if share_dirs is not None else default_share_dirs():
        path = Path(share) / package / "msg" / f"{name}.json"
        if path.is_file():
            try:
                hashes = json.loads(path.read_text(encoding="utf-8"))["type_hashes"]
                return next(h["hash_string"] for h in hashes if h["type_name"] == full)
            except (ValueError, KeyError, TypeError, StopIteration):
                raise MessageDefinitionError(f"{path} holds no type hash of {full}") from None
    raise MessageDefinitionError(f"no type description (.json) for message type '{full}'")
