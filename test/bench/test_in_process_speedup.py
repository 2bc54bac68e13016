"""The in-process mode against the graph (benchmarks/in_process.py): the same summary, in a fraction of the time.

README.md quotes the speed-up of whole 60 s runs, start-up included: 5.4 to 5.8 times with ideal sensing, 2.6 to
2.8 times with the camera (medians of three pairs). Here each scenario runs one pair of 20 simulated s, graph then
in process, which gave 4.7 and 3.0 times on a quiet day (start-up weighs more in a shorter run). The bound is half
the README's lower figure, 2.7 and 1.3: both runs of a pair share the machine's load, so their ratio varies far less
than their times, and a loaded machine slows the graph's many processes more than the one in-process run. The
summaries must be equal on every result key (README.md: "the same summary, to the last digit"), as the benchmark
prints and test/launch/test_in_process.py checks on the full scenarios."""

from __future__ import annotations

import pytest

from benchmark_runs import BENCH, ROOT

pytestmark = BENCH

LEAST_SPEED_UP = {"paper_ideal.yaml": 2.7, "paper.yaml": 1.3}


@pytest.mark.parametrize("scenario", list(LEAST_SPEED_UP))
def test_the_in_process_mode_gives_the_graph_s_summary_in_a_fraction_of_its_time(scenario: str) -> None:
    import in_process

    found = in_process.compare(ROOT / "config" / scenario, runs=1, domain_id=171, duration=20.0)
    [(graph_s, alone_s)] = found.walls
    print(f"{scenario}: graph {graph_s:.2f} s, in process {alone_s:.2f} s, {graph_s / alone_s:.2f} times faster")
    assert found.same, in_process.metric_differences(*found.summaries)
    assert graph_s / alone_s >= LEAST_SPEED_UP[scenario]
