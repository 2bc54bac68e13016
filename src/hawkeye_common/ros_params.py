"""Declare a node's ROS parameters from a frozen config dataclass and build the validated instance."""

from __future__ import annotations

import dataclasses
import typing
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from hawkeye_common.config import ConfigError

C = TypeVar("C")


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Convert a ROS parameter value to the dataclass field's type, or raise ConfigError naming `key`."""
    origin = typing.get_origin(hint)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(key, f"expected a list, got {value!r}")
        (elem, *_) = typing.get_args(hint) or (float,)
        return tuple(_coerce(key, v, elem) for v in value)
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(key, f"expected true/false, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(key, f"expected a number, got {value!r}")
        return float(value)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(key, f"expected an integer, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(key, f"expected a string, got {value!r}")
        return value
    return value


def declare_config(node: Node, cls: type[C], prefix: str = "") -> C:
    """Declare every field of `cls` as parameter `prefix + name` (default, description, units) and return the
    config built from the parameters' values. Raises ConfigError naming the key on a bad value."""
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        key = prefix + f.name
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]
        if isinstance(default, tuple):
            default = list(default)
        units = f.metadata.get("units", "")
        description = f.metadata.get("description", "") + (f" [{units}]" if units else "")
        descriptor = ParameterDescriptor(description=description, dynamic_typing=True)
        value = node.declare_parameter(key, default, descriptor).value
        values[f.name] = _coerce(key, value, hints[f.name])
    try:
        return cls(**values)
    except ConfigError as exc:
        if prefix and not exc.key.startswith(prefix):
            raise ConfigError(prefix + exc.key, str(exc).split(": ", 1)[-1]) from None
        raise
