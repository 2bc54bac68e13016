"""The graph split across hosts over a lossy radio gives the single host's metrics in lockstep
(benchmarks/weak_link.py; needs root and iptables, as CI has, else skipped).

README.md and docs/experiments/faults.md ("Lockstep: the single host's summary, to the last digit"): `weak_link.py
--loss 30 --pacing lockstep --single-host` on paper.yaml (60 s, camera) printed "the split run's metrics equal the
single host's", in 463 s of wall time for the split run (a lost sample waits for the next heartbeat). The check
runs the same comparison on 5 s of paper_ideal.yaml (a minute here), and also holds the radio's measured loss over
all directions to 25-35 % (thousands of packets: a few tenths of a per cent either way by chance), so that the
equality was earned over a lossy radio. The real-time figures over the radio (within +/-0.02 m from 1.009 times
the bound at 30 % loss) are not checked: they need 60 s and follow the machine's load."""

from __future__ import annotations

import re

import pytest

from benchmark_runs import BENCH, ROOT, run_benchmark
from hawkeye_tools.hosts import unavailable

pytestmark = [*BENCH, pytest.mark.skipif(unavailable() is not None, reason=f"hosts unavailable: {unavailable()}")]


def test_lockstep_over_a_lossy_radio_gives_the_single_host_s_metrics() -> None:
    proc = run_benchmark("weak_link.py", "--loss", "30", "--pacing", "lockstep", "--single-host", "--config",
                         str(ROOT / "config" / "paper_ideal.yaml"), "--duration", "5", "--domain-id", "176")
    print(proc.stdout)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    assert "the split run's metrics equal the single host's" in proc.stdout
    counts = [(int(a), int(d)) for a, d in re.findall(r"(\d+) packets arrived, (\d+) dropped", proc.stdout)]
    assert len(counts) == 8  # each of the four boats' links, both ways
    arrived, dropped = map(sum, zip(*counts))
    print(f"the radio lost {dropped} of {arrived} packets ({100 * dropped / arrived:.1f} %)")
    assert 0.25 <= dropped / arrived <= 0.35
