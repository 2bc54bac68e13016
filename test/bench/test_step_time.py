"""The graph's lockstep step over the project's floor, measured side by side (benchmarks/latency.py beside
benchmarks/chain_floor.py).

The goals of docs/experiments/realtime.md ("`benchmarks/latency.py`: the new code, the previous commit's, the new code
again": 1x, 2x and 4x for paper_ideal, paper and harsh) are in steps of the earlier chain, which took about 3.5 times
the project's chain's step for the same work ("The project's own floor"); in the project's chain's steps they are
3.5x, 7x and 14x. The check holds each scenario's mean step to that, as a ratio to the chain's runs just before and
after it, because absolute times on this shared machine vary 2-3x from day to day and the chain varies with them.
A loaded machine slows the chain more than the graph (a loaded day gave paper_ideal 0.9x, a quiet one 2.3x), so a
quiet day is the one that tells. The runs are 10 simulated s (the benchmark's 20 s: the same mean within a few
per cent, the timing skips the start-up) and the chain 200 steps (its 400); the real-time runs of the benchmark are
not checked: their figures (stale commands, delay p99, the camera's rate) follow the machine's load, not the code
(a loaded day's undisturbed real-time run had 3079 of 4804 commands stale)."""

from __future__ import annotations

from pathlib import Path

from benchmark_runs import BENCH

pytestmark = BENCH

EARLIER_CHAIN_STEPS = 3.5  # the earlier chain's step over the project's chain's (realtime.md)
GOALS = {"ideal": 1.0, "camera": 2.0, "harsh": 4.0}  # in the earlier chain's steps (realtime.md)


def test_each_scenario_s_lockstep_step_is_within_its_goal_over_the_chain_floor(tmp_path: Path) -> None:
    import latency

    figures = latency.lockstep(list(GOALS), duration=10.0, chain_steps=200, domain_id=170, out=tmp_path)
    ratios = {case: run["ratio"] for case, run in figures["lockstep"].items()}
    print(f"chain ms {figures['chain_ms']}; step over chain {ratios}")
    for case, goal in GOALS.items():
        assert ratios[case] <= goal * EARLIER_CHAIN_STEPS, (case, figures["lockstep"][case]["timing"]["step_ms"],
                                                            figures["chain_ms"])
