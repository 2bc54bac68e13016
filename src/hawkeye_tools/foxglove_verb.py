"""`hawkeye foxglove`: the live view (hawkeye_tools.foxglove_bridge) on its own, for any running graph.

    hawkeye foxglove [--address HOST:PORT] [--use-sim-time] [--params-file F] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import sys


def arguments(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """`p` with `hawkeye foxglove`'s arguments (those before any --ros-args)."""
    p.add_argument("--address", help="HOST:PORT to serve on (default: 127.0.0.1:8765)")
    p.add_argument("--use-sim-time", action="store_true", help="stamp and clock on /clock's time (a lockstep graph)")
    p.add_argument("--params-file", help="a scenario params file, for the formation of the derived views")
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    args = arguments(argparse.ArgumentParser(
        prog="hawkeye foxglove", description="Serve the running graph to Foxglove over WebSocket (foxglove.sdk.v1): "
        "every topic, the scene and the formation errors; Ctrl-C stops it.")).parse_args(argv[:split])
    ros = (["--params-file", args.params_file] if args.params_file else []) \
        + (["-p", f"address:={args.address}"] if args.address else []) \
        + (["-p", "use_sim_time:=true"] if args.use_sim_time else []) + argv[split + 1:]
    from hawkeye_tools.foxglove_bridge import main as serve  # after argparse: --help stays fast

    return serve(["hawkeye foxglove", "--ros-args", *ros])


if __name__ == "__main__":
    sys.exit(main())
