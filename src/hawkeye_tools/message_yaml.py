"""Message classes by type name, messages as YAML (`hawkeye topic echo`) and set from YAML mappings (`topic pub`)."""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

import yaml

from hawkeye_bag.messages import MessageDefinitionError, message_class
from hawkeye_tools.cli_error import CliError, one_line

ARRAY_SUMMARY_LEN = 16  # longer arrays are printed as a one-line summary, like ros2 topic echo


def import_message(type_name: str) -> type:
    """`pkg/msg/Type` (or `pkg/Type`) -> the message class."""
    try:
        return message_class(type_name)
    except MessageDefinitionError:
        raise CliError(f"message type '{type_name}' is not installed") from None


def _to_plain(value: Any, no_arr: bool) -> Any:
    """A message (or field) as plain YAML-able data; long arrays summarised, all arrays hidden with --no-arr."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: _to_plain(getattr(value, f), no_arr) for f in value.get_fields_and_field_types()}
    if isinstance(value, (bytes, bytearray)) or (hasattr(value, "__len__") and not isinstance(value, str)):
        n = len(value)
        if no_arr or n > ARRAY_SUMMARY_LEN:
            return f"<sequence of {n} values>"
        return [_to_plain(v, no_arr) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    return value


def message_yaml(msg: Any, field: str | None = None, no_arr: bool = False) -> str:
    data: Any = msg
    if field:
        for part in field.split("."):
            if not hasattr(data, "get_fields_and_field_types") or part not in data.get_fields_and_field_types():
                raise CliError(f"field '{field}' does not exist in {type(msg).__name__}")
            data = getattr(data, part)
    plain = _to_plain(data, no_arr)
    if not isinstance(plain, (dict, list)):
        return f"{plain}\n"
    return yaml.safe_dump(plain, sort_keys=False, default_flow_style=False)


def _is_float_slot(slot: Any) -> bool:
    from rosidl_parser.definition import AbstractNestedType, BasicType

    if isinstance(slot, AbstractNestedType):
        slot = slot.value_type
    return isinstance(slot, BasicType) and slot.typename in ("float", "double", "long double")


def _nested_message_class(slot: Any) -> type | None:
    """The element class of a sequence/array of messages, else None."""
    from rosidl_parser.definition import AbstractNestedType, NamespacedType

    if isinstance(slot, AbstractNestedType) and isinstance(slot.value_type, NamespacedType):
        vt = slot.value_type
        return getattr(importlib.import_module(".".join(vt.namespaces)), vt.name)
    return None


def _check_scalar(slot: Any, value: Any, name: str) -> None:
    """CliError unless `value` suits a scalar field (Jazzy's generated setters skip this check by default)."""
    from rosidl_parser.definition import AbstractGenericString, BasicType

    if isinstance(slot, AbstractGenericString):
        ok, want = isinstance(value, str), "a string"
    elif isinstance(slot, BasicType) and slot.typename == "boolean":
        ok, want = isinstance(value, bool), "a boolean"
    elif isinstance(slot, BasicType) and slot.typename in ("float", "double", "long double"):
        ok, want = isinstance(value, float), "a number"
    elif isinstance(slot, BasicType) and ("int" in slot.typename or slot.typename in ("octet", "char")):
        ok, want = isinstance(value, int) and not isinstance(value, bool), "an integer"
    else:
        return
    if not ok:
        raise CliError(f"field '{name}' needs {want}, got {value!r}")


def _setter(target: Any, attr: str) -> Callable[[Any], None]:
    def set_stamp(stamp: Any) -> None:
        setattr(target, attr, stamp)
    return set_stamp


def _type_name(msg: Any) -> str:
    """"pkg/msg/Type" of a message instance."""
    return f"{type(msg).__module__.split('.')[0]}/msg/{type(msg).__name__}"


def set_message_fields(msg: Any, values: Any, path: str = "", stamps: list[Callable[[Any], None]] | None = None
                       ) -> Any:
    """Set `msg`'s fields from a (nested) mapping, like ros2 topic pub; returns `msg`.

    Integers given for float fields are widened; an unknown field or a bad value is a CliError naming the field.
    As in ros2 topic pub, a builtin_interfaces/Time field given `now` and a std_msgs/Header field given `auto` take
    the time each message is sent: with `stamps`, a setter per such field (called with a Time) is appended there;
    without it they are refused.
    """
    if values is None:
        return msg
    if not isinstance(values, dict):
        raise CliError(f"expected a mapping of fields for '{path or type(msg).__name__}', got {values!r}")
    fields = list(msg.get_fields_and_field_types())
    for key, value in values.items():
        name = f"{path}{key}"
        if key not in fields:
            raise CliError(f"field '{name}' does not exist in {type(msg).__name__ if not path else 'the message'}")
        slot = msg.SLOT_TYPES[fields.index(key)]
        current = getattr(msg, key)
        stamped = {"now": "builtin_interfaces/msg/Time", "auto": "std_msgs/msg/Header"}.get(value) \
            if isinstance(value, str) else None
        if stamped is not None and hasattr(current, "get_fields_and_field_types") and _type_name(current) == stamped:
            if stamps is None:
                raise CliError(f"field '{name}': '{value}' stamps a message as it is sent, which only pub does")
            stamps.append(_setter(current, "stamp") if stamped.startswith("std_msgs") else _setter(msg, key))
            continue
        if hasattr(current, "get_fields_and_field_types"):
            set_message_fields(current, value, f"{name}.", stamps)
            continue
        element_cls = _nested_message_class(slot)
        if element_cls is not None:
            if not isinstance(value, list):
                raise CliError(f"field '{name}' needs a list of mappings, got {value!r}")
            value = [set_message_fields(element_cls(), v, f"{name}[{i}].", stamps) for i, v in enumerate(value)]
        elif _is_float_slot(slot):
            if isinstance(value, list):
                value = [float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value]
            elif isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
        _check_scalar(slot, value, name)
        try:
            setattr(msg, key, value)
        except (AssertionError, TypeError, ValueError, OverflowError) as exc:
            raise CliError(f"field '{name}': {one_line(exc)}") from None
    return msg
