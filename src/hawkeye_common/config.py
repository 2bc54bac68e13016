"""Frozen-dataclass configuration: one source of names, defaults, units and docs for ROS parameters.

A config class is a frozen dataclass whose fields are declared with :func:`param`; its `__post_init__`
validates values and raises :class:`ConfigError` naming the offending key. Nodes turn such a class into
declared ROS parameters with :func:`hawkeye_common.ros_params.declare_config`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range; `key` names it."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"parameter '{key}': {message}")
        self.key = key


def param(default: Any, description: str, units: str = "") -> Any:
    """A dataclass field that is also a ROS parameter (lists become tuples so the class stays hashable)."""
    meta = {"description": description, "units": units}
    if isinstance(default, list):
        value = tuple(default)
        return dataclasses.field(default_factory=lambda: value, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def require(condition: bool, key: str, message: str) -> None:
    """Raise ConfigError(key, message) unless `condition` holds."""
    if not condition:
        raise ConfigError(key, message)


def require_positive(obj: Any, *keys: str) -> None:
    """Every named float/int attribute of `obj` must be > 0."""
    for key in keys:
        require(getattr(obj, key) > 0, key, f"must be > 0, got {getattr(obj, key)!r}")


def require_finite(obj: Any, *keys: str) -> None:
    """Every named float attribute of `obj` must be finite."""
    for key in keys:
        require(math.isfinite(getattr(obj, key)), key, f"must be finite, got {getattr(obj, key)!r}")


def require_nonnegative(obj: Any, *keys: str) -> None:
    """Every named float/int attribute of `obj` must be >= 0."""
    for key in keys:
        require(getattr(obj, key) >= 0.0, key, f"must be >= 0, got {getattr(obj, key)}")


def from_params(cls: type[T], params: Mapping[str, Any], prefix: str = "") -> T:
    """`cls` from a flat parameter mapping, as a node declares it: the keys named `prefix` + a field of cls (the
    others are ignored), the defaults for the rest."""
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{key[len(prefix):]: value for key, value in params.items()
                  if key.startswith(prefix) and key[len(prefix):] in names})
