"""Safety and convergence over generated scenarios: the minimum hull-centre separation and the convergence time over
the physical bound, in the in-process mode with ideal sensing; with --delays and --losses, each scenario once per
combination of them over the UAV-boat radio, in virtual real time (hawkeye_tools.links).

Scenario s is `hawkeye config generate --seed s` with N and the shape taken in turn from --usvs and --shapes
(seed s takes combination (s - 1) mod the number of combinations), for s = FIRST_SEED .. FIRST_SEED + COUNT - 1 or
the --seeds given. Each runs in process for 1.6 T + 20 s (T: the generator's estimate of the slowest
USV's physical bound), so that convergence times up to 1.6 T are measured; printed per scenario: N, shape, the least
distance between hull centres, t_c / T (the convergence time to +/-0.005 m over the physical bound from the
run's own UAV path; inf if later than 1.6 T) and the least distance between hull centres on the bound's own paths
(hawkeye_eval.metrics.bound_paths: below the safety distance, some USV must leave its path); then the
distribution of the first two per N, and the scenarios that miss 2.0 m or 1.1 T.

Over the radio (`--delays MS ... --losses PERCENT ...`) every pose report and reference reaches its controller MS
milliseconds after it was sent, plus or minus a quarter of that (uniform), and is lost with probability PERCENT, each
draw seeded by the scenario's seed; the controllers run at real-time pacing, as the launcher gives it
(hawkeye_tools.bringup.plan.paced_in_process). Printed per run besides: the delay and loss, t_c / T at +/-0.02 m and
the steady-state error; then per delay and loss the least separation and how many runs miss 2.0 m or, at +/-0.02 m,
--max-ratio T.

    .venv/bin/python benchmarks/safety_sweep.py [--count 200] [--usvs 4 6 8] [--jobs 2] [--set safety.horizon_s=5]
    .venv/bin/python benchmarks/safety_sweep.py --count 50 --usvs 4 5 6 7 8 --delays 0 50 100 200 --losses 0 30 50

Checked by test/bench/test_keeping_clear_sweep.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import itertools
import math
import multiprocessing
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from hawkeye_common.config import from_params
from hawkeye_common.usv import HullConfig, SafetyConfig
from hawkeye_eval.metrics import bound_paths, min_separation
from hawkeye_tools.bringup.plan import paced_in_process
from hawkeye_tools.in_process import run_in_process
from hawkeye_tools.links import Links
from hawkeye_tools.scenario_generator import HOLD_S, SHAPES, generate, write

MIN_SEPARATION_M = 2.0
MAX_BOUND_RATIO = 1.1


def ratio(t_c: float | None, bound: float) -> float:
    return t_c / bound if t_c is not None else float("inf")


def run_one(job: tuple) -> tuple:
    """(seed, N, shape, min separation m, t_c / bound: inf when it does not converge, least separation m on the
    bound's paths, safety distance m, delay ms, loss %, t_c / bound at +/-0.02 m, steady-state max error m) of one
    generated scenario, in lockstep (delay None) or over the radio."""
    seed, n, shape, tmp, shared, delay, loss = job
    path = Path(tmp) / f"scenario_{seed}.yaml"
    scenario = generate(seed, n, shape)
    write(scenario, path)
    overrides = {"/sim": {"duration_s": float(math.ceil(1.6 * scenario.bound_s + HOLD_S))}, "/**": shared}
    links = None if delay is None else Links.radio(delay, delay / 4, loss, seed)
    if links is not None:
        overrides["/**"] = {**shared, **paced_in_process("realtime")["/**"]}
    result = run_in_process(path, overrides, log_level="error", links=links)
    metrics, record = result.metrics, result.record
    t_c, bound = metrics["convergence_times_s"]["0.005"], metrics["physical_bound_s"]
    params = {**scenario.params["/**"]["ros__parameters"], **shared}
    slots = np.reshape(params["formation.slots_m"], (-1, 2))
    ways = min_separation(bound_paths(record.t, record.leader_xy, slots, record.usv[0, :, :2],
                                      metrics["physical_bounds_s"]))
    distance = from_params(SafetyConfig, params, "safety.").distance_m(from_params(HullConfig, params, "hull."))
    return (seed, n, shape, metrics["min_separation_m"], ratio(t_c, bound), ways, distance, delay, loss,
            ratio(metrics["convergence_times_s"]["0.02"], bound), metrics["steady_state_max_error_m"])


def sweep(seeds: Iterable[int], usvs: Sequence[int], shapes: Sequence[str],
          radio_runs: Sequence[tuple[float | None, float | None]] = ((None, None),), shared: dict | None = None,
          jobs: int = 2, on_result: Callable[[tuple], None] | None = None) -> list[tuple]:
    """run_one's figures of each seed's scenario (seed s: N and shape the combination (s - 1) mod their count of
    `usvs` and `shapes`) once per (delay ms, loss %) of `radio_runs` ((None, None): in lockstep), `shared`
    parameters over every node's, in `jobs` processes; `on_result` is called with each as it comes."""
    combos = list(itertools.product(usvs, shapes))
    results = []
    # Fresh interpreters, not forks: a caller with DDS threads (a test's process) would fork them mid-lock.
    spawn = multiprocessing.get_context("spawn")
    with tempfile.TemporaryDirectory() as tmp, ProcessPoolExecutor(jobs, mp_context=spawn) as pool:
        todo = [(seed, *combos[(seed - 1) % len(combos)], tmp, shared or {}, d, x) for seed in seeds
                for d, x in radio_runs]
        for r in pool.map(run_one, todo):
            results.append(r)
            if on_result is not None:
                on_result(r)
    return results


def _print_run(r: tuple) -> None:
    seed, n, shape, sep, t_ratio, ways, _, delay, loss, ratio02, steady = r
    over = "" if delay is None else (f"  delay {delay:5.0f} ms  loss {loss:4.0f} %  t_c(0.02) / T "
                                     f"{ratio02:6.3f}  steady {steady * 1e3:7.2f} mm")
    print(f"seed {seed:4d}  N {n}  {shape:6s}  min separation {sep:6.3f} m  t_c / T {t_ratio:6.3f}  "
          f"bound's paths {ways:6.3f} m{over}", flush=True)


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
    parser.add_argument("--delays", type=float, nargs="+", metavar="MS",
                        help="run each scenario over the radio with each of these delays (and each of --losses)")
    parser.add_argument("--losses", type=float, nargs="+", metavar="PERCENT",
                        help="... and each of these losses (default 0)")
    parser.add_argument("--max-ratio", type=float, default=1.3,
                        help="over the radio: the t_c / T at +/-0.02 m a run must not pass (default %(default)s)")
    args = parser.parse_args(argv)
    if args.losses and not args.delays:
        args.delays = [0.0]
    radio_runs = [(d, x) for d in args.delays for x in (args.losses or [0.0])] if args.delays else [(None, None)]
    shared = {}
    for item in args.set:
        name, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--set takes NAME=VALUE, got {item!r}")
        shared[name] = yaml.safe_load(value)
    start = time.monotonic()
    seeds = args.seeds or range(args.first_seed, args.first_seed + args.count)
    results = sweep(seeds, args.usvs, args.shapes, radio_runs, shared, args.jobs, on_result=_print_run)
    print(f"{len(results)} runs in {time.monotonic() - start:.0f} s")
    if args.delays:
        for delay, loss in radio_runs:
            runs = [r for r in results if r[7] == delay and r[8] == loss]
            slow = [r for r in runs if r[9] > args.max_ratio]
            print(f"delay {delay:g} ms, loss {loss:g} %: {len(runs)} runs, least separation "
                  f"{min(r[3] for r in runs):.3f} m, {sum(r[3] < MIN_SEPARATION_M for r in runs)} under "
                  f"{MIN_SEPARATION_M} m; within +/-0.02 m by {args.max_ratio} T: {len(runs) - len(slow)} of "
                  f"{len(runs)}; t_c(0.02) / T median {np.median([r[9] for r in runs]):.3f}, max "
                  f"{max(r[9] for r in runs):.3f}"
                  + (f" (slower: {', '.join(f'seed {r[0]} {r[9]:.2f}' for r in slow[:10])})" if slow else ""))
        close = [r for r in results if r[3] < MIN_SEPARATION_M]
        print(f"{len(close)} of {len(results)} runs closer than {MIN_SEPARATION_M} m"
              + (": " + ", ".join(f"seed {r[0]} ({r[7]:g} ms, {r[8]:g} %: {r[3]:.2f} m)" for r in close[:20])
                 if close else ""))
        return 0 if not close else 1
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
