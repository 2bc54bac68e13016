"""Safety and convergence over generated scenarios (benchmarks/safety_sweep.py), on a sample of its seeds.

README.md and docs/experiments/keeping-clear.md: over the sweep's 200 scenarios (N = 4, 6, 8; ideal sensing, in
lockstep) the hull centres stayed 2.5 m apart or more, 179 converged to +/-0.005 m within 1.1 times their physical
bound (median 1.02) and the slowest took 1.39 times it; docs/design.md and docs/experiments/late-inputs.md: over
the radio, no run of 60 scenarios at any delay and loss came closer than 2.0 m, and at 100 ms and 30 % all were
within +/-0.02 m by 1.3 times the bound (the largest 1.190). The full sweeps take 15-80 minutes; the check runs
seeds 1, 7 and 13 (N 4, 6 and 8, as the sweep assigns them), in lockstep and over the radio at 100 ms and 30 %,
each through the sweep's own code, and holds them to the sweep's own criteria: 2.0 m apart; in lockstep each
within 1.6 times its bound (the longest the sweep measures) and their median within 1.1; over the radio each
within +/-0.02 m by 1.3 times it. In-process runs: their figures are the code's, whatever the machine's load."""

from __future__ import annotations

import numpy as np

from benchmark_runs import BENCH

pytestmark = BENCH

SEEDS = (1, 7, 13)


def test_a_sample_of_the_sweep_keeps_its_hulls_apart_and_converges_near_its_bound() -> None:
    import safety_sweep

    # One sweep of both, so that its two processes share the six runs out between them.
    results = safety_sweep.sweep(SEEDS, (4, 6, 8), safety_sweep.SHAPES, radio_runs=[(None, None), (100.0, 30.0)])
    lockstep, radio = [r for r in results if r[7] is None], [r for r in results if r[7] is not None]
    for r in results:
        print(f"seed {r[0]} N {r[1]} {r[2]}: min separation {r[3]:.3f} m, t_c / T {r[4]:.3f}"
              + ("" if r[7] is None else f", over the radio t_c(0.02) / T {r[9]:.3f}"))
    assert [r[1] for r in lockstep] == [4, 6, 8]
    assert min(r[3] for r in lockstep + radio) >= safety_sweep.MIN_SEPARATION_M
    assert max(r[4] for r in lockstep) <= 1.6
    assert np.median([r[4] for r in lockstep]) <= safety_sweep.MAX_BOUND_RATIO
    assert max(r[9] for r in radio) <= 1.3
