"""A node killed in the middle of a run is started again and the formation recovers (benchmarks/kill_node.py).

docs/experiments/faults.md ("A node killed"): in lockstep (`--pacing lockstep --at 10`, the planner) the run ended
with exit 0 and no stale command, the formation within +/-0.02 m from 30.80 s and within 0.63 mm over the last 20
s, an undisturbed run's figures; README.md quotes the real-time runs (exit 0, the restart counted, the formation
back within +/-0.02 m). The check runs that lockstep case (paper_ideal.yaml, 60 s, as quoted): lockstep, so that
the figures are the code's, not the machine's load's. Launcher exit 0, the planner restarted once and no other
node, no stale command, and the formation as in an undisturbed in-process run of the same scenario: within
+/-0.02 m no more than 0.5 s later (a step is 0.05 s) and its steady-state error no more than 10 % above (the
restarted planner starts without the state its predecessor had; the quoted run matched to 0.01 mm)."""

from __future__ import annotations

import json
from pathlib import Path

from benchmark_runs import BENCH, ROOT, in_process_summary, run_benchmark

pytestmark = BENCH

CONFIG = ROOT / "config" / "paper_ideal.yaml"


def test_a_planner_killed_in_lockstep_is_restarted_and_the_formation_recovers(tmp_path: Path) -> None:
    proc = run_benchmark("kill_node.py", "--node", "planner", "--pacing", "lockstep", "--at", "10", "--config",
                         str(CONFIG), "--domain-id", "174", "--summary", str(tmp_path / "killed.json"))
    print(proc.stdout)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    killed = json.loads((tmp_path / "killed.json").read_text())
    calm = in_process_summary(CONFIG, tmp_path / "calm.json")
    assert killed["restarts"].pop("planner") == 1
    assert not any(killed["restarts"].values()), killed["restarts"]
    assert killed["stale_commands"] == 0
    back, calm_back = killed["convergence_times_s"]["0.02"], calm["convergence_times_s"]["0.02"]
    steady, calm_steady = killed["steady_state_max_error_m"], calm["steady_state_max_error_m"]
    print(f"within +/-0.02 m from {back} s (undisturbed {calm_back} s), steady-state max {1e3 * steady:.3f} mm "
          f"(undisturbed {1e3 * calm_steady:.3f} mm)")
    assert back is not None and back <= calm_back + 0.5, (back, calm_back)
    assert steady <= 1.1 * calm_steady
