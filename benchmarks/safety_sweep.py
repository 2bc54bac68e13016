"""Safety and convergence over generated scenarios: the minimum hull-centre separation and the convergence time over
the physical bound, in the in-process mode with ideal sensing.

Scenario s is `hawkeye config generate --seed s` with N and the shape taken in turn from --usvs and --shapes
(seed s takes combination (s - 1) mod the number of combinations), for s = FIRST_SEED .. FIRST_SEED + COUNT - 1 or
the --seeds given. Each runs in process for 1.6 T + 20 s (T: the generator's estimate of the slowest
USV's physical bound), so that convergence times up to 1.6 T are measured; printed per scenario: N, shape, the least
distance between hull centres, t_c / T (the convergence time to +/-0.005 m over the physical bound from the
run's own UAV path; inf if later than 1.6 T) and the least distance between hull centres on the bound's own paths
(hawkeye_eval.metrics.bound_paths: below the safety distance, some USV must leave its path); then the
distribution of the first two per N, and the scenarios that miss 2.0 m or 1.1 T.

    .venv/bin/python benchmarks/safety_sweep.py [--count 200] [--usvs 4 6 8] [--jobs 2] [--set safety.horizon_s=5]
"""

from __future__ import annotations

import argparse
import itertools
import math
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from hawkeye_common.config import from_params
from hawkeye_common.usv import HullConfig, SafetyConfig
from hawkeye_eval.metrics import bound_paths, min_separation
from hawkeye_tools.in_process import run_in_process
from hawkeye_tools.scenario_generator import HOLD_S, SHAPES, generate, write

MIN_SEPARATION_M = 2.0
MAX_BOUND_RATIO = 1.1


def run_one(job: tuple[int, int, str, str, dict[str, Any]]) -> tuple[int, int, str, float, float, float, float]:
    """(seed, N, shape, min separation m, t_c / bound: inf when it does not converge, least separation m on the
    bound's paths, safety distance m) of one generated scenario."""
    seed, n, shape, tmp, shared = job
    path = Path(tmp) / f"scenario_{seed}.yaml"
    scenario = generate(seed, n, shape)
    write(scenario, path)
    overrides = {"/sim": {"duration_s": float(math.ceil(1.6 * scenario.bound_s + HOLD_S))}, "/**": shared}
    result = run_in_process(path, overrides, log_level="error")
    metrics, record = result.metrics, result.record
    t_c, bound = metrics["convergence_times_s"]["0.005"], metrics["physical_bound_s"]
    params = {**scenario.params["/**"]["ros__parameters"], **shared}
    slots = np.reshape(params["formation.slots_m"], (-1, 2))
    ways = min_separation(bound_paths(record.t, record.leader_xy, slots, record.usv[0, :, :2],
                                      metrics["physical_bounds_s"]))
    distance = from_params(SafetyConfig, params, "safety.").distance_m(from_params(HullConfig, params, "hull."))
    return (seed, n, shape, metrics["min_separation_m"], (t_c / bound if t_c is not None else float("inf")), ways,
            distance)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--first-seed", type=int, default=1)
    parser.add_argument("--usvs", type=int, nargs="+", default=[4, 6, 8])
    parser.add_argument("--shapes", nargs="+", choices=SHAPES, default=list(SHAPES))
    parser.add_argument("--seeds", type=int, nargs="+", help="these seeds instead of --first-seed and --count")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="a parameter of every node (YAML value), over the generated scenario's")
    args = parser.parse_args(argv)
    shared = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set takes NAME=VALUE, got {item!r}")
        shared[name] = yaml.safe_load(value)
    combos = list(itertools.product(args.usvs, args.shapes))
    start = time.monotonic()
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(args.jobs) as pool:
        seeds = args.seeds or range(args.first_seed, args.first_seed + args.count)
        jobs = [(seed, *combos[(seed - 1) % len(combos)], tmp, shared) for seed in seeds]
        results = []
        for seed, n, shape, sep, ratio, ways, distance in pool.map(run_one, jobs):
            results.append((seed, n, shape, sep, ratio, ways, distance))
            print(f"seed {seed:4d}  N {n}  {shape:6s}  min separation {sep:6.3f} m  t_c / T {ratio:6.3f}  "
                  f"bound's paths {ways:6.3f} m", flush=True)
    print(f"{len(results)} scenarios in {time.monotonic() - start:.0f} s")
    for n in args.usvs:
        sep = np.array([r[3] for r in results if r[1] == n])
        ratio = np.array([r[4] for r in results if r[1] == n])
        if sep.size == 0:
            continue
        q = [0, 5, 50, 95, 100]
        print(f"N = {n} ({sep.size} scenarios): min separation m (min/5%/median/95%/max) "
              f"{' / '.join(f'{v:.3f}' for v in np.percentile(sep, q))}; t_c / T "
              f"{' / '.join(f'{v:.3f}' for v in np.percentile(ratio, q, method='closest_observation'))}")
    failed = [r for r in results if r[3] < MIN_SEPARATION_M or r[4] > MAX_BOUND_RATIO]
    print(f"{len(failed)} of {len(results)} miss {MIN_SEPARATION_M} m or {MAX_BOUND_RATIO} T: "
          + ", ".join(f"seed {r[0]} (N {r[1]} {r[2]}: {r[3]:.2f} m, {r[4]:.3f})" for r in failed[:30]))
    crossing = [r for r in results if r[5] < r[6]]
    print(f"bound's paths closer than the safety distance: {len(crossing)} of {len(results)} scenarios, "
          f"{sum(r in crossing for r in failed)} of the {len(failed)} that miss")
    return 0 if not failed else 1


if __name__ == "__main__":
    raise SystemExit(main())
