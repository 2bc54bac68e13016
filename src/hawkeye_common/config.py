"""Frozen-dataclass configuration: one source of names, defaults, units and docs for ROS parameters.

A field may have a second default for real-time pacing (`param(..., realtime=...)`): a node that takes such a
config also declares `pacing` (PacingConfig), and the field's default is the one of the pacing it runs with. The
launcher sets `pacing` and nothing else of the kind, so what a node runs with in real time is its declared defaults,
which `hawkeye config show --pacing realtime` prints.

A config class is a frozen dataclass whose fields are declared with :func:`param`; its `__post_init__`
validates values and raises :class:`ConfigError` naming the offending key. Nodes turn such a class into
declared ROS parameters with :func:`hawkeye_common.ros_params.declare_config`; without a node, :func:`from_params`
builds it from a parameter mapping the same way (the same type coercion and checks), so that the in-process mode and
the graph configure their stages alike. A stage takes its configs from a :class:`Params` source, either one.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or out of range; `key` names it."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"parameter '{key}': {message}")
        self.key = key


PACINGS = ("lockstep", "realtime")
_SAME = object()


def param(default: Any, description: str, units: str = "", realtime: Any = _SAME) -> Any:
    """A dataclass field that is also a ROS parameter (lists become tuples so the class stays hashable); `realtime`:
    its default under real-time pacing, if that differs."""
    meta: dict[str, Any] = {"description": description, "units": units}
    if realtime is not _SAME:
        meta["realtime"] = realtime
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


def _coerce(key: str, value: Any, hint: Any) -> Any:
    """Convert a parameter value to the dataclass field's type, or raise ConfigError naming `key`."""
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


def field_default(f: dataclasses.Field, pacing: str = "lockstep") -> Any:
    """A config field's default value under `pacing`."""
    if pacing == "realtime" and "realtime" in f.metadata:
        return f.metadata["realtime"]
    return f.default if f.default is not dataclasses.MISSING else f.default_factory()  # type: ignore[misc]


def field_description(f: dataclasses.Field) -> str:
    """A config field's description, its units after it in brackets and its real-time default if it has one: what
    its ROS parameter's descriptor says."""
    units = f.metadata.get("units", "")
    text = f.metadata.get("description", "") + (f" [{units}]" if units else "")
    if "realtime" in f.metadata:
        text += f" (default {field_default(f)!r} in lockstep, {f.metadata['realtime']!r} in real time)"
    return text


def paced(cls: type) -> bool:
    """Whether a config class has a field whose default depends on the pacing."""
    return any("realtime" in f.metadata for f in dataclasses.fields(cls))


@dataclass(frozen=True)
class PacingConfig:
    """The pacing a node's paced parameters take their defaults for."""

    pacing: str = param("lockstep", "the run's pacing, 'lockstep' or 'realtime': the defaults of the parameters "
                        "that differ between them (the launcher sets it with the sim's)")

    def __post_init__(self) -> None:
        require(self.pacing in PACINGS, "pacing", f"must be one of {PACINGS}, got {self.pacing!r}")


def build_config(cls: type[T], values: Mapping[str, Any], prefix: str = "", pacing: str = "lockstep") -> T:
    """`cls` from {field name: value} (the defaults of `pacing` for missing fields), each value coerced to its field's
    type; a ConfigError names the parameter, `prefix` + field."""
    hints = typing.get_type_hints(cls)
    fields = [f for f in dataclasses.fields(cls) if f.init]
    values = {**{f.name: field_default(f, pacing) for f in fields if "realtime" in f.metadata}, **values}
    kwargs = {f.name: _coerce(prefix + f.name, values[f.name], hints[f.name]) for f in fields if f.name in values}
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        if prefix and not exc.key.startswith(prefix):
            raise ConfigError(prefix + exc.key, str(exc).split(": ", 1)[-1]) from None
        raise


def from_params(cls: type[T], params: Mapping[str, Any], prefix: str = "") -> T:
    """`cls` from a flat parameter mapping, as a node declares it: the keys named `prefix` + a field of cls (the
    others are ignored), the defaults for the rest."""
    names = {f.name for f in dataclasses.fields(cls)}
    pacing = from_params(PacingConfig, params).pacing if paced(cls) else "lockstep"
    return build_config(cls, {key[len(prefix):]: value for key, value in params.items()
                              if key.startswith(prefix) and key[len(prefix):] in names}, prefix, pacing)


class Params(Protocol):
    """Where a stage takes its configuration from: a node's declared parameters or a parameter mapping."""

    def config(self, cls: type[T], prefix: str = "") -> T:
        """`cls` from the parameters named `prefix` + its fields."""
        ...


class MappingParams:
    """Params from a flat mapping of parameter values (a node's merged params-file sections)."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        self.values = dict(values)

    def config(self, cls: type[T], prefix: str = "") -> T:
        return from_params(cls, self.values, prefix)


class RecordingParams(MappingParams):
    """MappingParams that keeps each config it builds, with its prefix: what a node built from the same values
    declares (`declared`)."""

    def __init__(self, values: Mapping[str, Any]) -> None:
        super().__init__(values)
        self.built: list[tuple[str, Any]] = []

    def config(self, cls: type[T], prefix: str = "") -> T:
        cfg = from_params(cls, self.values, prefix)
        if paced(cls):
            self.built.append(("", from_params(PacingConfig, self.values)))
        self.built.append((prefix, cfg))
        return cfg

    def declared(self) -> dict[str, tuple[Any, str]]:
        """{parameter name: (value, description with its units)} of every config built so far."""
        out: dict[str, tuple[Any, str]] = {}
        for prefix, cfg in self.built:
            for f in dataclasses.fields(cfg):
                if f.init:
                    out[prefix + f.name] = (getattr(cfg, f.name), field_description(f))
        return out

