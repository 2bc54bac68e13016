"""Declare a node's ROS parameters from a frozen config dataclass and build the validated instance."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

from hawkeye_common.config import PacingConfig, build_config, field_default, field_description, paced

C = TypeVar("C")


def declare_config(node: Node, cls: type[C], prefix: str = "") -> C:
    """Declare every field of `cls` as parameter `prefix + name` (default, description, units) and return the
    config built from the parameters' values (for a class with paced defaults, `pacing` is declared first and
    picks them). Raises ConfigError naming the key on a bad value."""
    pacing = "lockstep"
    if paced(cls):
        pacing = (PacingConfig(node.get_parameter("pacing").value) if node.has_parameter("pacing")
                  else declare_config(node, PacingConfig)).pacing
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        default = field_default(f, pacing)
        if isinstance(default, tuple):
            default = list(default)
        descriptor = ParameterDescriptor(description=field_description(f), dynamic_typing=True)
        values[f.name] = node.declare_parameter(prefix + f.name, default, descriptor).value
    return build_config(cls, values, prefix, pacing)


class NodeParams:
    """Params from a node's declared parameters (hawkeye_common.config.Params)."""

    def __init__(self, node: Node) -> None:
        self.node = node

    def config(self, cls: type[C], prefix: str = "") -> C:
        return declare_config(self.node, cls, prefix)
