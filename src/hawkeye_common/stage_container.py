"""Several pipeline stages as the nodes of one process, as a ROS component container holds several components.

    python -m hawkeye_common.stage_container MODULE:STAGE=NAME [MODULE:STAGE=NAME ...] --ros-args [ARGS]

Each MODULE:STAGE is a Stage class (e.g. hawkeye_control.controller_node:ControllerStage) and NAME the node's name
with its namespace (e.g. usv_1/controller). The ROS arguments (params files, log level) apply to every node; each
node takes its own name and namespace. One executor spins them all, so the process pays once for what a ROS
process costs (the middleware's threads, the executor, the clock), where one process per node pays for it per
node. The nodes' inputs still come through DDS; the process exits as `hawkeye_common.node_main.run_nodes` says.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable

from hawkeye_common.node_main import EXIT_CONFIG, run_nodes
from hawkeye_common.stage import Stage
from hawkeye_common.stage_node import StageNode


def parse_member(spec: str) -> tuple[type[Stage], str, str]:
    """(Stage class, node name, namespace) of a MODULE:STAGE=NAME argument; ValueError naming what is wrong."""
    target, sep, full_name = spec.partition("=")
    module_name, colon, stage_name = target.partition(":")
    if not (sep and colon and module_name and stage_name and full_name.strip("/")):
        raise ValueError(f"{spec!r} is not MODULE:STAGE=NAME (e.g. hawkeye_planner.apf_node:PlannerStage=planner)")
    try:
        stage = getattr(importlib.import_module(module_name), stage_name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"{spec!r}: {exc}") from None
    if not (isinstance(stage, type) and issubclass(stage, Stage)):
        raise ValueError(f"{spec!r}: {module_name}.{stage_name} is not a Stage")
    namespace, _, name = full_name.strip("/").rpartition("/")
    return stage, name, "/" + namespace


def member_factory(stage: type[Stage], name: str, namespace: str) -> Callable[[], StageNode]:
    """The node of one member: the stage under its own name and namespace, with the process's ROS arguments."""
    return lambda: StageNode(stage, cli_args=["--ros-args", "-r", f"__node:={name}", "-r", f"__ns:={namespace}"])


def main(argv: list[str] | None = None) -> int:
    args = sys.argv if argv is None else argv
    ros = args.index("--ros-args") if "--ros-args" in args else len(args)
    try:
        members = [parse_member(spec) for spec in args[1:ros]]
        if not members:
            raise ValueError("no MODULE:STAGE=NAME given")
    except ValueError as exc:
        print(f"[stage_container] {exc}", file=sys.stderr, flush=True)
        return EXIT_CONFIG
    return run_nodes([member_factory(*m) for m in members], "stage_container", [args[0], *args[ros:]])


if __name__ == "__main__":
    sys.exit(main())
