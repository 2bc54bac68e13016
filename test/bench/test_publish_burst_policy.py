"""Why the stages run under SCHED_BATCH (benchmarks/publish_burst.py): readers woken by a message do not preempt
their publisher.

README.md: a reader woken by a message preempts its publisher whatever its niceness, "which stretched a burst of
four messages from 0.3 to 1.5 ms"; docs/experiments/realtime.md ("A stage's messages wait for their readers") has
the table: with readers and publisher under SCHED_OTHER p50 1.51 ms and p90 2.02 ms, with both under SCHED_BATCH
0.26 and 0.32 ms. The check runs those two rows, through the launcher's own child set-up and with its STAGE_POLICY
for the second, 100 bursts each (the benchmark's 200), and holds their p90s apart by 2 times or more (the table's
6.3). The p90, not the p50: whether a woken reader preempts the publisher or takes an idle core is a matter of
chance, and on a quiet day most bursts go unstretched (p50 0.34 against 0.21 ms, p90 3.56 against 0.30 ms); a
loaded day widened the p90s' ratio (6.2 against 0.29 ms)."""

from __future__ import annotations

import pytest

from benchmark_runs import BENCH

pytestmark = BENCH


def test_readers_under_the_stage_policy_do_not_stretch_their_publisher_s_burst(monkeypatch: pytest.MonkeyPatch
                                                                               ) -> None:
    import publish_burst
    from hawkeye_tools.bringup.plan import STAGE_POLICY

    monkeypatch.setenv("ROS_DOMAIN_ID", "173")  # the readers and the publisher take it from this environment
    preempted = publish_burst.burst_ms("other", "other", bursts=100)
    staged = publish_burst.burst_ms(STAGE_POLICY, STAGE_POLICY, bursts=100)
    print(f"burst p50, p90: {preempted[0]:.3f}, {preempted[1]:.3f} ms under SCHED_OTHER; {staged[0]:.3f}, "
          f"{staged[1]:.3f} ms under {STAGE_POLICY} (p90 {preempted[1] / staged[1]:.1f} times)")
    assert preempted[1] >= 2 * staged[1]
