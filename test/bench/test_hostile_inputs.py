"""The graph under a stranger's bad messages (benchmarks/hostile_inputs.py): every node refuses them and none dies.

README.md and docs/experiments/faults.md ("Bad messages on the graph's input topics"): a stranger publishing 50
bad messages a second on each input topic for 15 s of a 60 s real-time run of paper_ideal.yaml; launcher exit 0,
no node restarted, 0 and 3 of 4804 commands stale, the formation within 1.00 mm over the last 20 s, each node's
refusals counted. Before the nodes refused them, the controllers took inputs stamped with the wall clock as the
newest step, refused every later one, and such a run ended 22 m off. The check runs 30 s with the bad messages
from 5 to 15 s, and asserts what does not follow the machine's load: launcher exit 0, no node restarted, the
planner and every controller refusing both the unreadable messages and those stamped ahead of its clock (the wall
clock's) on the topics the stranger floods, the evaluator the unreadable ones, and the hulls at least 2.0 m apart
(the safety layers' least; quoted 4.36 m). Not asserted, only printed: the stale commands and how far the
formation is from its slots, which in real time follow the machine's load (at t = 30 s 0.43 m on a quiet day,
1.65 m on a loaded one with 24 % of the commands stale, against 0.40 m in an undisturbed lockstep run); the last
20 s's error needs the full 60 s."""

from __future__ import annotations

import json
from pathlib import Path

from benchmark_runs import BENCH, ROOT, in_process_summary, run_benchmark
from hawkeye_common import topics
from hawkeye_common.lockstep import AHEAD_OF_CLOCK
from hawkeye_common.stage_runner import MALFORMED

pytestmark = BENCH

CONFIG = ROOT / "config" / "paper_ideal.yaml"
DURATION_S = 30.0
N_USV = 4


def test_the_graph_refuses_a_stranger_s_bad_messages_and_no_node_dies(tmp_path: Path) -> None:
    proc = run_benchmark("hostile_inputs.py", "--config", str(CONFIG), "--duration", str(DURATION_S), "--start",
                         "5", "--for", "10", "--domain-id", "175", "--summary", str(tmp_path / "hostile.json"))
    print(proc.stdout.split("\n  ")[0])
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    hostile = json.loads((tmp_path / "hostile.json").read_text())
    calm = in_process_summary(CONFIG, tmp_path / "calm.json", DURATION_S)
    flooded = {"/" + t for t in (topics.UAV_ODOM, topics.IMAGE, topics.CAMERA_INFO,
                                 *(f(i) for i in range(1, N_USV + 1) for f in (topics.pose, topics.reference)))}
    # node -> the reasons it refused messages of the flooded topics for
    reasons = {node: {what.partition(": ")[2] for what, n in counts["refused"].items()
                      if n > 0 and what.partition(": ")[0] in flooded}
               for node, counts in hostile["inputs"].items()}
    print(f"refusing nodes: {sorted(node for node, why in reasons.items() if why)}; hulls "
          f"{hostile['min_separation_m']:.2f} m apart; stale commands {hostile['stale_commands']}; final error "
          f"{hostile['final_abs_error_m']:.3f} m (undisturbed lockstep {calm['final_abs_error_m']:.3f} m)")
    assert not any(hostile["restarts"].values()), hostile["restarts"]
    for node in ["/planner", *(f"/usv_{i}/controller" for i in range(1, N_USV + 1))]:
        assert {MALFORMED, AHEAD_OF_CLOCK} <= reasons[node], (node, hostile["inputs"][node])
    assert MALFORMED in reasons["/evaluator"], hostile["inputs"]["/evaluator"]
    assert hostile["min_separation_m"] >= 2.0
