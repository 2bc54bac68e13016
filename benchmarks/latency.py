"""Where a step's time goes, and how the graph keeps up in real time, side by side with the toy lockstep chain.

Runs, one after another on this machine: the toy chain (`benchmarks/chain_floor.py`: eight rclpy processes passing a
512x512 frame, no work; the floor for a step of a graph here); the scenarios in lockstep through the launcher
(hawkeye_tools.bringup, which `scripts/bringup.py` runs: one process per node, recording on), each `--duration`
simulated seconds, with the chain again after each; then the default scenario in real time, twice (see below). Each
graph run's per-node step traces (hawkeye_common.timing, summarised by hawkeye_eval.step_timing) give, per node, CPU
per step, its work per step, and when after the sim published a step it had its inputs and had answered: so render
(the camera's work), image transport (from the camera's answer to the detector's inputs), detection, planning, each
controller, the plant (the sim's work), the recorder and the evaluator. Printed: each lockstep run's mean step time
and its ratio to the chain's (the mean of the chain's runs just before and after it); every node's figures; and for
the real-time runs (one process per node, then with the UAV's stages and the USVs' controllers each in one process:
`--container`) the delay from an image's stamp to each USV's command arriving at the sim (p50, p99, max), the stale
commands, the camera's rate and the steady-state error.

    .venv/bin/python benchmarks/latency.py [--duration 20] [--realtime-duration 60] [--json results/latency.json]

Its lockstep ratios are checked by test/bench/test_step_time.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from hawkeye_eval.step_timing import print_timing

ROOT = Path(__file__).resolve().parents[1]
CASES = {"camera": "config/paper.yaml", "ideal": "config/paper_ideal.yaml", "harsh": "config/harsh.yaml"}
# Process layouts of the real-time runs: the default, and the UAV's stages and the USVs' controllers each in one.
LAYOUTS = {"default": [], "containers": ["--container", "camera,detector,planner", "--container", "usv_*/controller"]}


def chain_ms(steps: int, domain_id: int) -> float:
    """Mean ms a step of the toy chain (benchmarks/chain_floor.py), as it prints it."""
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "chain_floor.py"), "--steps", str(steps),
                           "--domain-id", str(domain_id)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    found = re.search(r"\(([\d.]+) ms/step\)", proc.stdout)
    if proc.returncode != 0 or found is None:
        raise RuntimeError(f"the toy chain printed no step time:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return float(found.group(1))


def graph_run(config: str, out: Path, duration: float | None, realtime: bool, domain_id: int,
              extra: list[str] | None = None) -> dict:
    """The summary of one launcher run (its `timing` included); `extra`: more launcher arguments."""
    argv = [sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(ROOT / config), "--summary",
            str(out / "summary.json"), "--bag", str(out / "bag"), "--domain-id", str(domain_id)]
    argv += ["--duration", str(duration)] if duration else []
    argv += ["--realtime"] if realtime else []
    argv += extra or []
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}{proc.stderr[-3000:]}")
    return json.loads((out / "summary.json").read_text())


def lockstep(cases: list[str], duration: float, chain_steps: int, domain_id: int, out: Path) -> dict:
    """The toy chain, then each case in lockstep (`duration` simulated s, recording into `out`) and the chain again:
    {"chain_ms": every chain run's ms a step, "lockstep": {case: {"timing", "chain_ms": the mean of the chain runs
    just before and after it, "ratio": its mean step time over that}}}."""
    # The chain before and after each run: these machines' speed drifts within minutes.
    chains = [chain_ms(chain_steps, domain_id)]
    figures: dict = {"lockstep": {}, "chain_ms": chains}
    print(f"toy chain: {chains[-1]:.2f} ms a step", flush=True)
    for case in cases:
        summary = graph_run(CASES[case], out / case, duration, False, domain_id)
        chains.append(chain_ms(chain_steps, domain_id))
        step, chain = summary["timing"]["step_ms"]["mean"], (chains[-2] + chains[-1]) / 2
        figures["lockstep"][case] = {"timing": summary["timing"], "chain_ms": chain, "ratio": step / chain}
        print(f"{case} ({CASES[case]}, lockstep): {step:.2f} ms a step; toy chain {chains[-1]:.2f} ms", flush=True)
    return figures


def realtime(layout: str, duration: float, domain_id: int, out: Path) -> dict:
    """The default scenario (the camera's) in real time for `duration` simulated s, recording into `out`, in a process
    layout of LAYOUTS: its timing, stale commands of all its commands, the camera's rate and the steady-state
    error."""
    summary = graph_run(CASES["camera"], out, duration, True, domain_id, LAYOUTS[layout])
    timing = summary["timing"]
    return {"timing": timing, "stale_commands": summary["stale_commands"],
            "commands": summary["steps"] * summary["n_usv"], "camera_hz": timing["nodes"]["camera"]["rate_hz"],
            "steady_state_max_error_m": summary["steady_state_max_error_m"]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated s of each lockstep run")
    parser.add_argument("--realtime-duration", type=float, default=60.0, help="simulated s of the real-time run")
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES))
    parser.add_argument("--no-realtime", action="store_true")
    parser.add_argument("--chain-steps", type=int, default=400)
    parser.add_argument("--domain-id", type=int, default=91)
    parser.add_argument("--json", type=Path, help="also write the figures here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        figures = lockstep(args.cases, args.duration, args.chain_steps, args.domain_id, Path(tmp))
        print("\nlockstep, recording (CPU per step, work, and when after the sim published the step)")
        for case, run in figures["lockstep"].items():
            timing = run["timing"]
            print(f"  {case}: {timing['step_ms']['mean']:.2f} ms a step, {run['ratio']:.2f} times the toy chain's "
                  f"{run['chain_ms']:.2f} ms (the mean of its runs just before and after)")
            print_timing(timing, f"  {case}")
        for layout, extra in ({} if args.no_realtime else LAYOUTS).items():
            run = realtime(layout, args.realtime_duration, args.domain_id, Path(tmp) / f"realtime_{layout}")
            figures.setdefault("realtime", {})[layout] = run
            timing, stale, commands = run["timing"], run["stale_commands"], run["commands"]
            delay = timing["image_to_command_ms"]
            print(f"\nreal time ({CASES['camera']}, camera, recording, {args.realtime_duration:g} s, {layout}: "
                  f"{' '.join(extra) or 'one process per node'})")
            print(f"  image stamp to command: p50 {delay['p50']:.2f} ms, p99 {delay['p99']:.2f} ms, max "
                  f"{delay['max']:.2f} ms ({timing['commands_answered']} answered)")
            print(f"  stale commands {stale} of {commands} ({100 * stale / commands:.2f} %), camera "
                  f"{run['camera_hz']:.2f} Hz, steady-state max error {1000 * run['steady_state_max_error_m']:.2f} mm")
            print_timing(timing, f"  real time, {layout}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
