"""`hawkeye node list|info`."""

from __future__ import annotations

import argparse

from hawkeye_tools.graph import Graph


def cmd_node_list(graph: Graph, _args: argparse.Namespace) -> int:
    nodes = graph.settle(lambda: sorted(graph.node.get_node_names_and_namespaces()))
    names = sorted({f"{ns.rstrip('/')}/{name}" for name, ns in nodes if name != graph.node.get_name()})
    print("\n".join(names))
    return 0


def _is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def cmd_node_info(graph: Graph, args: argparse.Namespace) -> int:
    from rclpy.action.graph import get_action_client_names_and_types_by_node, get_action_server_names_and_types_by_node

    name, ns = graph.find_node(args.node)
    n = graph.node
    # the node's endpoints are discovered just after the node itself
    graph.settle(lambda: (n.get_publisher_names_and_types_by_node(name, ns),
                          n.get_subscriber_names_and_types_by_node(name, ns),
                          n.get_service_names_and_types_by_node(name, ns)), min_s=0.2)
    sections = (
        ("Subscribers", n.get_subscriber_names_and_types_by_node(name, ns)),
        ("Publishers", n.get_publisher_names_and_types_by_node(name, ns)),
        ("Service Servers", n.get_service_names_and_types_by_node(name, ns)),
        ("Service Clients", n.get_client_names_and_types_by_node(name, ns)),
        ("Action Servers", get_action_server_names_and_types_by_node(n, name, ns)),
        ("Action Clients", get_action_client_names_and_types_by_node(n, name, ns)),
    )
    print(f"{ns.rstrip('/')}/{name}")
    for title, entries in sections:
        print(f"  {title}:")
        for topic, types in sorted(entries):
            if args.include_hidden or not _is_hidden(topic):
                print(f"    {topic}: {', '.join(types)}")
    return 0
