"""The one `main()` every Hawk-eye node uses: init, spin, clean exit on Ctrl-C/SIGTERM, exit codes."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.task import Future

from hawkeye_common.config import ConfigError
from hawkeye_common.conversions import MessageError

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_CONFIG = 2


class HawkeyeNode(Node):
    """A node that may end its own process: complete `finished` with an exit code."""

    def __init__(self, name: str, **kwargs) -> None:
        super().__init__(name, **kwargs)
        self.finished: Future = Future()

    def finish(self, code: int = EXIT_OK) -> None:
        if not self.finished.done():
            self.finished.set_result(code)


def run(factory: Callable[[], HawkeyeNode], name: str, argv: list[str] | None = None) -> int:
    """Build the node with `factory` and spin it until it finishes or the process is asked to stop.

    Returns 0 on a normal end or Ctrl-C/SIGTERM (rclpy turns both into a context shutdown), 2 on a configuration
    error (the message names the key), 1 on any other failure.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    rclpy.init(args=sys.argv if argv is None else argv)
    node: HawkeyeNode | None = None
    code = EXIT_OK
    try:
        node = factory()
        # The C++ events executor dispatches about ten times faster than SingleThreadedExecutor; blocking in its
        # spin() ignores SIGINT, short spin_once calls do not.
        executor = EventsExecutor()
        executor.add_node(node)
        while rclpy.ok() and not node.finished.done():
            executor.spin_once(timeout_sec=0.1)
        if node.finished.done():
            code = node.finished.result()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except ConfigError as exc:
        print(f"[{name}] configuration error: {exc}", file=sys.stderr, flush=True)
        code = EXIT_CONFIG
    except MessageError as exc:  # only reached if a node lets one escape; handlers should log and drop instead
        print(f"[{name}] bad message: {exc}", file=sys.stderr, flush=True)
        code = EXIT_FAILURE
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
