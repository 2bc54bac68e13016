"""How the graph's cost grows with the number of boats, beside the in-process mode's cost of the same work.

For each N of `--usvs` (default 2 4 6 8), a generated scenario (`hawkeye config generate --seed S --usvs N --shape
ring --perception camera`: random starts and headings onto a ring, camera in the loop) runs, one after another on
this machine: through the launcher in lockstep and in real time (one process per node, recording on; `--duration`
simulated s each), and in process (`hawkeye_tools.in_process`, lockstep, no recording). Printed per N: each node's
CPU per step (its process's; hawkeye_eval.step_timing), their total, the image-to-command delay (p50, p99) and the
stale share in real time, and the in-process run's CPU and wall time per step (the stepping alone, its library
threads included: `time.process_time` around the run, after the graph is built).

    .venv/bin/python benchmarks/scaling.py [--usvs 2 4 6 8] [--duration 20] [--seed 7] [--json results/scaling.json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from latency import graph_run

from hawkeye_tools.in_process import InProcessGraph

ROOT = Path(__file__).resolve().parents[1]


def scenario(n_usv: int, seed: int, out: Path) -> Path:
    """A generated ring scenario of `n_usv` boats with the camera in the loop, written to `out`."""
    path = out / f"ring{n_usv}_seed{seed}.yaml"
    cmd = [sys.executable, "-m", "hawkeye_tools.cli", "config", "generate", "--seed", str(seed), "--usvs",
           str(n_usv), "--shape", "ring", "--perception", "camera", "-o", str(path)]
    subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True, timeout=120)
    return path


def total_cpu_ms(timing: dict) -> float:
    """Every node's CPU per step (ms), summed (a container's counted once, on its first node)."""
    return sum(row["cpu_ms_per_step"] or 0.0 for row in timing["nodes"].values())


def in_process_cost(path: Path, duration_s: float) -> dict:
    """CPU and wall ms per step of the in-process run's stepping (the graph built first, outside the timing)."""
    graph = InProcessGraph(path, {"/sim": {"duration_s": duration_s}}, log_level="error")
    cpu0, wall0 = time.process_time(), time.perf_counter()
    result = graph.run()
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    steps = result.metrics["steps"]
    return {"cpu_ms_per_step": 1e3 * cpu / steps, "wall_ms_per_step": 1e3 * wall / steps, "steps": steps}


def measure(n_usv: int, args: argparse.Namespace, out: Path) -> dict:
    """The figures of one N (module docstring)."""
    path = scenario(n_usv, args.seed, out)
    row: dict = {"n_usv": n_usv, "scenario": path.name}
    for pacing, realtime in (("lockstep", False), ("realtime", True)):
        summary = graph_run(str(path), out / f"{path.stem}_{pacing}", args.duration, realtime, args.domain_id)
        timing = summary["timing"]
        commands = summary["steps"] * summary["n_usv"]
        row[pacing] = {"timing": timing, "total_cpu_ms": total_cpu_ms(timing),
                       "stale_share": summary["stale_commands"] / commands,
                       "steady_state_max_error_m": summary["steady_state_max_error_m"]}
    row["in_process"] = in_process_cost(path, args.duration)
    return row


def report(row: dict) -> None:
    """One N's figures as lines."""
    print(f"\nN = {row['n_usv']} ({row['scenario']})")
    nodes = sorted(row["lockstep"]["timing"]["nodes"])
    print(f"  {'CPU ms/step':24s} {'lockstep':>9s} {'real time':>9s}")
    for name in nodes:
        cpu = [row[p]["timing"]["nodes"].get(name, {}).get("cpu_ms_per_step") for p in ("lockstep", "realtime")]
        print(f"  {name:24s} " + " ".join("        -" if c is None else f"{c:9.2f}" for c in cpu))
    print(f"  {'total':24s} {row['lockstep']['total_cpu_ms']:9.2f} {row['realtime']['total_cpu_ms']:9.2f}")
    rt = row["realtime"]
    delay = rt["timing"]["image_to_command_ms"]
    print(f"  real time: image to command p50 {delay['p50']:.2f} ms, p99 {delay['p99']:.2f} ms; stale "
          f"{100 * rt['stale_share']:.2f} %")
    ip = row["in_process"]
    print(f"  in process: {ip['cpu_ms_per_step']:.2f} ms of CPU and {ip['wall_ms_per_step']:.2f} ms of wall time a "
          f"step; the graph's real-time CPU {rt['total_cpu_ms'] / ip['cpu_ms_per_step']:.2f} times that, "
          f"lockstep's {row['lockstep']['total_cpu_ms'] / ip['cpu_ms_per_step']:.2f} times")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--usvs", type=int, nargs="+", default=[2, 4, 6, 8], help="the numbers of boats (1-8)")
    parser.add_argument("--duration", type=float, default=20.0, help="simulated s of each run")
    parser.add_argument("--seed", type=int, default=7, help="the scenarios' seed")
    parser.add_argument("--domain-id", type=int, default=93)
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n_usv in args.usvs:
            rows.append(measure(n_usv, args, Path(tmp)))
            report(rows[-1])
    print("\n  N  total CPU ms/step (lockstep, real time)  in process  real time / in process  p99 ms  stale %")
    for row in rows:
        rt, ip = row["realtime"], row["in_process"]["cpu_ms_per_step"]
        print(f"  {row['n_usv']}  {row['lockstep']['total_cpu_ms']:8.2f} {rt['total_cpu_ms']:8.2f}"
              f"{ip:24.2f} {rt['total_cpu_ms'] / ip:22.2f} {rt['timing']['image_to_command_ms']['p99']:8.2f}"
              f" {100 * rt['stale_share']:7.2f}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
