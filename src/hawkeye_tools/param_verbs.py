"""`hawkeye param list|get|set|dump|describe`, through the node's parameter services."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import yaml

from hawkeye_tools.cli_error import CliError
from hawkeye_tools.graph import Graph


def _full_node_name(graph: Graph, node: str) -> str:
    name, ns = graph.find_node(node)
    return f"{ns.rstrip('/')}/{name}"


def _list_parameters(graph: Graph, node: str, timeout_s: float) -> list[str]:
    from rcl_interfaces.srv import ListParameters

    req = ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE)
    return sorted(graph.call(ListParameters, f"{node}/list_parameters", req, timeout_s).result.names)


def _get_parameters(graph: Graph, node: str, names: list[str], timeout_s: float) -> list[Any]:
    """The ParameterValue messages of `names`; CliError naming the node if any is not declared."""
    from rcl_interfaces.srv import GetParameters

    values = graph.call(GetParameters, f"{node}/get_parameters", GetParameters.Request(names=names), timeout_s).values
    if len(values) != len(names):  # rclpy answers an empty list if any name is undeclared
        raise CliError(f"parameter '{names[0] if len(names) == 1 else ', '.join(names)}' is not set on node '{node}'")
    return list(values)


def _python_value(value: Any) -> Any:
    from rclpy.parameter import parameter_value_to_python

    plain = parameter_value_to_python(value)
    if hasattr(plain, "tolist"):
        return plain.tolist()
    if not isinstance(plain, (str, bytes)) and hasattr(plain, "__len__"):
        return [v.item() if hasattr(v, "item") else v for v in plain]
    return plain


_TYPE_LABELS = {1: "Boolean value is", 2: "Integer value is", 3: "Double value is", 4: "String value is",
                5: "Byte values are", 6: "Boolean values are", 7: "Integer values are", 8: "Double values are",
                9: "String values are"}


def cmd_param_list(graph: Graph, args: argparse.Namespace) -> int:
    for name in _list_parameters(graph, _full_node_name(graph, args.node), args.timeout):
        print(f"  {name}")
    return 0


def cmd_param_get(graph: Graph, args: argparse.Namespace) -> int:
    node = _full_node_name(graph, args.node)
    (value,) = _get_parameters(graph, node, [args.name], args.timeout)
    if value.type == 0:  # PARAMETER_NOT_SET
        raise CliError(f"parameter '{args.name}' is not set on node '{node}'")
    plain = _python_value(value)
    print(plain if args.hide_type else f"{_TYPE_LABELS[value.type]}: {plain}")
    return 0


# rcl_interfaces/msg/ParameterType as ros2 param describe names the types
_TYPE_NAMES = {0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array",
               6: "boolean array", 7: "integer array", 8: "double array", 9: "string array"}


def describe_lines(descriptor: Any) -> list[str]:
    """A ParameterDescriptor as `ros2 param describe` prints it."""
    lines = [f"Parameter name: {descriptor.name}", f"  Type: {_TYPE_NAMES.get(descriptor.type, descriptor.type)}"]
    if descriptor.description:
        lines.append(f"  Description: {descriptor.description}")
    lines.append("  Constraints:")
    if descriptor.read_only:
        lines.append("    Read only: true")
    ranges = [*descriptor.floating_point_range, *descriptor.integer_range]
    if ranges:
        lines += [f"    Min value: {ranges[0].from_value}", f"    Max value: {ranges[0].to_value}"]
        if ranges[0].step:
            lines.append(f"    Step: {ranges[0].step}")
    if descriptor.additional_constraints:
        lines.append(f"    Additional constraints: {descriptor.additional_constraints}")
    return lines


def cmd_param_describe(graph: Graph, args: argparse.Namespace) -> int:
    from rcl_interfaces.srv import DescribeParameters

    node = _full_node_name(graph, args.node)
    req = DescribeParameters.Request(names=list(args.names))
    descriptors = graph.call(DescribeParameters, f"{node}/describe_parameters", req, args.timeout).descriptors
    if len(descriptors) != len(args.names):  # rclpy answers an empty list if any name is undeclared
        raise CliError(f"parameter '{', '.join(args.names)}' is not declared on node '{node}'")
    for descriptor in descriptors:
        print("\n".join(describe_lines(descriptor)))
    return 0


def cmd_param_set(graph: Graph, args: argparse.Namespace) -> int:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import get_parameter_value

    node = _full_node_name(graph, args.node)
    try:
        value = get_parameter_value(args.value)  # YAML, as ros2 param set: 1.5 -> double, [1, 2] -> integers
    except yaml.YAMLError:
        value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=args.value)
    req = SetParameters.Request(parameters=[Parameter(name=args.name, value=value)])
    (result,) = graph.call(SetParameters, f"{node}/set_parameters", req, args.timeout).results
    if not result.successful:
        reason = " ".join(result.reason.split()) or "rejected by the node"
        raise CliError(f"setting parameter '{args.name}' on '{node}' failed: {reason}")
    print("Set parameter successful")
    return 0


def nest_parameters(flat: dict[str, Any]) -> dict[str, Any]:
    """Dotted names -> nested mappings, as ros2 param dump writes them; a name that is also a prefix stays flat."""
    nested: dict[str, Any] = {}
    for name in sorted(flat):
        *parents, leaf = name.split(".")
        level = nested
        for part in parents:
            child = level.setdefault(part, {})
            if not isinstance(child, dict):
                break
            level = child
        else:
            if leaf not in level:
                level[leaf] = flat[name]
                continue
        nested[name] = flat[name]
    return nested


def cmd_param_dump(graph: Graph, args: argparse.Namespace) -> int:
    node = _full_node_name(graph, args.node)
    names = _list_parameters(graph, node, args.timeout)
    values = _get_parameters(graph, node, names, args.timeout) if names else []
    params = {n: _python_value(v) for n, v in zip(names, values) if v.type != 0}
    doc = {node: {"ros__parameters": nest_parameters(params)}}
    sys.stdout.write(yaml.safe_dump(doc, sort_keys=False, default_flow_style=False))
    return 0
