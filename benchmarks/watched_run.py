"""What the benchmarks that act on a running graph share: the launcher's run, a node of their own in its domain, and
the summary it leaves. Not a benchmark itself: kill_node.py and hostile_inputs.py import it."""

from __future__ import annotations

import contextlib
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

from hawkeye_common.dds import default_environment

ROOT = Path(__file__).resolve().parents[1]


@contextlib.contextmanager
def watched_run(bringup_args: list[str], domain_id: int, node_name: str, log: Path | None = None
                ) -> Iterator[tuple[subprocess.Popen, object, object]]:
    """The launcher (hawkeye_tools.bringup, which `scripts/bringup.py` runs) started with `BRINGUP_ARGS --domain-id
    DOMAIN_ID` (its output to `log`, else only its stderr shown), and a node `node_name` in a context of that domain
    with an executor: yields (launcher, node, executor). On leaving, waits for the launcher to end (its exit code is
    then `launcher.returncode`) and shuts the node down."""
    default_environment()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    argv = [sys.executable, "-m", "hawkeye_tools.bringup", *bringup_args, "--domain-id", str(domain_id)]
    out = log.open("w") if log else None
    launcher = subprocess.Popen(argv, cwd=ROOT, stdout=out or subprocess.DEVNULL,
                                stderr=subprocess.STDOUT if out else None)
    ctx = rclpy.Context()
    ctx.init(domain_id=domain_id)
    node = rclpy.create_node(node_name, context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        yield launcher, node, executor
    finally:
        launcher.wait()
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
        if out:
            out.close()


def read_summary(path: Path) -> dict | None:
    """The launcher's summary at `path`, or None (printing so) if the run left none."""
    if not path.exists():
        print("no summary: the run failed")
        return None
    return json.loads(path.read_text())
