"""Graph discovery for the `hawkeye` command: a short-lived node that waits for topics and nodes and calls services."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from hawkeye_common.dds import default_environment
from hawkeye_tools.cli_error import CliError

DISCOVERY_TIMEOUT_S = 3.0  # how long a named topic or node may take to show up once discovery is under way
DISCOVERY_CAP_S = 10.0  # ... and in any case (on a loaded machine the first discovery alone can take seconds)


class Graph:
    """A short-lived node for looking at the graph."""

    def __init__(self) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        default_environment()
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("hawkeye_cli", start_parameter_services=False)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and self.rclpy.ok():
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def _sees_other_nodes(self) -> bool:
        me = (self.node.get_name(), self.node.get_namespace())
        return any(n != me for n in self.node.get_node_names_and_namespaces())

    def settle(self, snapshot: Any, min_s: float = 1.0, max_s: float = DISCOVERY_TIMEOUT_S) -> Any:
        """`snapshot()` once discovery has settled: after min_s and once another node is seen (at most
        DISCOVERY_CAP_S after the start: an empty graph takes that long to report), as soon as it is unchanged for
        0.5 s; at the latest max_s after the first other node was seen."""
        start = time.monotonic()
        self.spin_for(min_s)
        # without a daemon every participant is discovered afresh, which can take seconds on a loaded machine
        while time.monotonic() - start < DISCOVERY_CAP_S and not self._sees_other_nodes():
            self.spin_for(0.1)
        seen_at = time.monotonic()
        last, last_change = snapshot(), seen_at
        while time.monotonic() - seen_at < max_s and time.monotonic() - last_change < 0.5:
            self.spin_for(0.1)
            now = snapshot()
            if now != last:
                last, last_change = now, time.monotonic()
        return last

    def topics(self, wait_s: float = 1.0) -> dict[str, list[str]]:
        # a late participant's topics trickle in, so wait until the list stops growing
        return self.settle(lambda: dict(self.node.get_topic_names_and_types()), min_s=wait_s)

    def wait_for(self, found: Callable[[], Any], wait_s: float = DISCOVERY_TIMEOUT_S) -> Any:
        """found() once it is truthy; None if it is still falsy wait_s after this process first saw another node,
        or DISCOVERY_CAP_S after it started looking."""
        start, seen_at = time.monotonic(), None
        while not (value := found()):
            now = time.monotonic()
            if seen_at is None and self._sees_other_nodes():
                seen_at = now
            if now - start > DISCOVERY_CAP_S or (seen_at is not None and now - seen_at > wait_s):
                return None
            self.spin_for(0.1)
        return value

    def find_node(self, full_name: str, wait_s: float = DISCOVERY_TIMEOUT_S) -> tuple[str, str]:
        """`/ns/name` -> (name, namespace) once it is in the graph; CliError if it does not show up."""
        full_name = full_name if full_name.startswith("/") else f"/{full_name}"
        namespace, _, name = full_name.rpartition("/")
        namespace = namespace or "/"
        if not self.wait_for(lambda: (name, namespace) in self.node.get_node_names_and_namespaces(), wait_s):
            raise CliError(f"node '{full_name}' not found")
        return name, namespace

    def call(self, srv_type: type, service: str, request: Any, timeout_s: float) -> Any:
        """Call `service` and spin until the response arrives; CliError if unavailable or too slow."""
        client = self.node.create_client(srv_type, service)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise CliError(f"service '{service}' is not available")
            future = client.call_async(request)
            self.executor.spin_until_future_complete(future, timeout_sec=timeout_s)
            if not future.done():
                raise CliError(f"service '{service}' did not answer within {timeout_s:g} s")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def topic_type(self, topic: str, wait_s: float = DISCOVERY_TIMEOUT_S) -> str:
        types = self.wait_for(lambda: dict(self.node.get_topic_names_and_types()).get(topic), wait_s)
        if not types:
            raise CliError(f"topic '{topic}' does not appear to be published yet")
        if len(types) > 1:
            raise CliError(f"topic '{topic}' has more than one type: {', '.join(types)}")
        return types[0]
