"""Declare a node's ROS parameters from a frozen config dataclass and build the validated instance."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from hawkeye_common.config import build_config, field_default, field_description

C = TypeVar("C")


def declare_config(node: Node, cls: type[C], prefix: str = "") -> C:
    """Declare every field of `cls` as parameter `prefix + name` (default, description, units) and return the
    config built from the parameters' values. Raises ConfigError naming the key on a bad value."""
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = field_default(f)
        if isinstance(default, tuple):
            default = list(default)
        descriptor = ParameterDescriptor(description=field_description(f), dynamic_typing=True)
        values[f.name] = node.declare_parameter(prefix + f.name, default, descriptor).value
    return build_config(cls, values, prefix)


class NodeParams:
    """Params from a node's declared parameters (hawkeye_common.config.Params)."""

    def __init__(self, node: Node) -> None:
        self.node = node

    def config(self, cls: type[C], prefix: str = "") -> C:
        return declare_config(self.node, cls, prefix)
