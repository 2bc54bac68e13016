"""The in-process mode against the graph, side by side: wall time of a whole run each way, and whether the two give
the same results.

For each scenario the graph (`bringup.py --no-record`, one process per node) and the in-process mode
(`bringup.py --in-process`) run in turn, RUNS times each, A B A B ...; each wall time is the whole command's, from
its start to its exit (start-up and shut-down included). Printed per pair: both wall times and their ratio; per
scenario: the median ratio, and whether every run of both gave the same summary on every key but the timings.

    .venv/bin/python benchmarks/in_process.py [--scenarios config/paper_ideal.yaml config/paper.yaml] [--runs 3]
        [--duration S]

Checked by test/bench/test_in_process_speedup.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from hawkeye_eval.summary import RUN_KEYS, metric_differences

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("convergence_times_s", "steady_state_max_error_m", "min_separation_m", "max_abs_error_after_convergence_m",
        "perception_rms_error_m", "heading_rms_error_rad", "saturation_fraction")


def run(config: Path, summary: Path, in_process: bool, domain_id: int, duration: float | None = None
        ) -> tuple[float, dict]:
    """(wall s of the whole command, its summary) of one run of `config`, in process or as the graph."""
    # Resolved here: the run's working directory is the repository's, not the caller's.
    argv = [sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(config.resolve()), "--summary",
            str(summary)]
    argv += ["--in-process"] if in_process else ["--no-record", "--domain-id", str(domain_id)]
    argv += ["--duration", str(duration)] if duration else []
    start = time.monotonic()
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True)
    wall = time.monotonic() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return wall, json.loads(summary.read_text())


@dataclass
class Comparison:
    """`runs` pairs of runs of one scenario: each pair's wall times (graph, in process), and every run's summary."""

    walls: list[tuple[float, float]] = field(default_factory=list)
    summaries: list[dict] = field(default_factory=list)

    @property
    def ratios(self) -> list[float]:
        """How many times faster the in-process run was than the graph's, per pair."""
        return [graph / alone for graph, alone in self.walls]

    @property
    def same(self) -> bool:
        """Whether every run gave the first's summary on every key but the timings."""
        return all(not metric_differences(s, self.summaries[0]) for s in self.summaries)


def compare(config: Path, runs: int, domain_id: int, duration: float | None = None,
            on_pair: Callable[[int, float, float], None] | None = None) -> Comparison:
    """The graph and the in-process mode run in turn on `config`, `runs` times each (A B A B ...); `on_pair` is
    called with each pair's index and wall times as it ends."""
    found = Comparison()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            graph_s, graph = run(config, Path(tmp) / "graph.json", False, domain_id, duration)
            alone_s, alone = run(config, Path(tmp) / "in_process.json", True, domain_id, duration)
            found.walls.append((graph_s, alone_s))
            found.summaries += [graph, alone]
            if on_pair is not None:
                on_pair(k, graph_s, alone_s)
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenarios", type=Path, nargs="+",
                        default=[ROOT / "config" / "paper_ideal.yaml", ROOT / "config" / "paper.yaml"])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--duration", type=float, help="simulated s of each run (default: the scenario's)")
    parser.add_argument("--domain-id", type=int, default=88)
    args = parser.parse_args(argv)
    same_everywhere = True
    for config in args.scenarios:
        print(f"{config.name}: graph and in-process, {args.runs} runs each, whole-command wall times", flush=True)
        found = compare(config, args.runs, args.domain_id, args.duration, lambda k, graph_s, alone_s: print(
            f"  run {k + 1}: graph {graph_s:6.2f} s, in-process {alone_s:6.2f} s, {graph_s / alone_s:5.2f} times "
            "faster", flush=True))
        ratios, first = found.ratios, found.summaries[0]
        same_everywhere &= found.same
        print(f"  median {statistics.median(ratios):.2f} times faster (min {min(ratios):.2f}, max "
              f"{max(ratios):.2f}); every summary equal on all {len(first.keys() - RUN_KEYS)} result keys: "
              f"{'yes' if found.same else 'NO'}")
        for key in KEYS:
            print(f"    {key}: {json.dumps(first[key])}")
    return 0 if same_everywhere else 1


if __name__ == "__main__":
    raise SystemExit(main())
