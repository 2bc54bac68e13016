"""A node killed in the middle of a run: does the launcher bring it back, and does the formation recover?

Starts `scripts/bringup.py` (real time unless `--pacing lockstep`; paper_ideal.yaml unless `--config`), and once
/clock reaches `--at` seconds sends `--signal` (SIGKILL) to the process of `--node` (one that runs in a process of
its own). Then prints the launcher's exit code, the restarts the summary counts, how long the node's output topic
went silent (the longest gap between its messages, wall time, within 10 s after the signal), the stale commands, the
formation's steady-state error (the last 20 s), when it was back within +/-0.02 m for good, and the closest
approach of two hulls.

    .venv/bin/python benchmarks/kill_node.py [--node planner] [--at 15] [--config config/paper_ideal.yaml]
        [--duration 60] [--pacing realtime|lockstep] [--signal KILL] [--domain-id 95] [--summary PATH] [--log PATH]

Checked by test/bench/test_node_restart.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hawkeye_common.scenario import load_scenario

from watched_run import ROOT, read_summary, watched_run


SILENCE_WINDOW_S = 10.0  # wall time after the signal in which the node's output topic is watched for its gap


def watched_topic(node: str) -> str:
    """The output topic whose silence shows that `node` is gone (absolute: the graph runs in /)."""
    name = node.rpartition("/")[2]
    if name == "controller":
        return f"/{node.rpartition('/')[0]}/cmd_vel"
    return {"planner": "/usv_1/reference", "detector": "/usv_1/pose", "ideal_sensor": "/usv_1/pose",
            "camera": "/uav/camera/image_raw"}[name]


def _descendants(pid: int) -> list[int]:
    children: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                ppid = int(Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(entry))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def node_pid(launcher_pid: int, node: str) -> int:
    """The pid of the process that runs `node` ("planner", "usv_1/controller") under the launcher."""
    ns, _, name = node.rpartition("/")
    for pid in _descendants(launcher_pid):
        try:
            argv = Path(f"/proc/{pid}/cmdline").read_bytes().decode().split("\0")
        except OSError:
            continue
        if f"__node:={name}" in argv and (not ns or f"__ns:=/{ns}" in argv):
            return pid
    raise SystemExit(f"no process of the launcher runs {node}")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--node", default="planner", help="the node to kill: planner, usv_<i>/controller, detector, ...")
    p.add_argument("--at", type=float, default=15.0, help="simulated s of the run at which it is killed")
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper_ideal.yaml")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--pacing", choices=("realtime", "lockstep"), default="realtime")
    p.add_argument("--signal", default="KILL", help="signal name without SIG")
    p.add_argument("--domain-id", type=int, default=95)
    p.add_argument("--summary", type=Path, help="also write the run's summary JSON here")
    p.add_argument("--log", type=Path, help="write the launcher's output here")
    p.add_argument("bringup_args", nargs="*", help="more arguments for bringup.py (after --)")
    args = p.parse_args()
    sig = signal.Signals["SIG" + args.signal.upper()]
    topic = watched_topic(args.node)
    work = Path(tempfile.mkdtemp(prefix="kill_node_"))
    summary = args.summary or work / "summary.json"
    bringup_args = ["--config", str(args.config), "--duration", str(args.duration), "--bag", str(work / "bag"),
                    "--summary", str(summary), *(["--realtime"] if args.pacing == "realtime" else ["--respawn"]),
                    *args.bringup_args]
    clock_ns: list[int] = [0]
    arrivals: list[float] = []
    killed_at: float | None = None
    with watched_run(bringup_args, args.domain_id, "watcher", args.log) as (launcher, node, executor):
        from rosgraph_msgs.msg import Clock

        from hawkeye_common.topics import STATE_QOS

        node.create_subscription(Clock, "/clock",
                                 lambda m: clock_ns.__setitem__(0, m.clock.sec * 10**9 + m.clock.nanosec), 10)
        node.create_subscription(node_msg_type(topic), topic, lambda _m: arrivals.append(time.monotonic()),
                                 STATE_QOS, raw=True)
        while launcher.poll() is None:
            executor.spin_once(timeout_sec=0.05)
            if killed_at is None and clock_ns[0] >= args.at * 1e9:
                pid = node_pid(launcher.pid, args.node)
                os.kill(pid, sig)
                killed_at = time.monotonic()
                print(f"t = {clock_ns[0] * 1e-9:.2f} s: {sig.name} to {args.node} (pid {pid})", flush=True)
    code = launcher.returncode
    print(f"launcher exit {code}")
    if killed_at is None:
        print("the run ended before the node was killed")
        return 1
    before = [t for t in arrivals if t <= killed_at]
    after = [t for t in arrivals if t > killed_at]
    if before and after:
        # The longest gap, not the first after the signal: what the node sent just before it died may be taken
        # in after it.
        window = [before[-1], *(t for t in after if t <= killed_at + SILENCE_WINDOW_S)]
        gap = max(b - a for a, b in zip(window, window[1:])) if len(window) > 1 else after[0] - before[-1]
        print(f"{topic} silent for {gap:.2f} s of wall time (the longest gap within {SILENCE_WINDOW_S:g} s after "
              f"the signal; last message {killed_at - before[-1]:.3f} s before it)")
    else:
        print(f"{topic}: {len(before)} messages before the signal, {len(after)} after")
    s = read_summary(summary)
    if s is None:
        return 1
    commands = s["steps"] * int(load_scenario(args.config)[1]["n_usv"])
    back = s["convergence_times_s"].get("0.02")
    print(f"restarts {s['restarts']}; stale commands {s['stale_commands']} of {commands}; steady-state max error "
          f"(last 20 s) {1000 * s['steady_state_max_error_m']:.2f} mm; within +/-0.02 m for good from t = "
          f"{back if back is None else f'{back:.2f}'} s; hulls at least "
          f"{s['min_separation_m']:.2f} m apart; bag complete {s.get('recording', {}).get('complete')}")
    subprocess.run(["rm", "-rf", str(work)])
    return 0 if code == 0 else 1


def node_msg_type(topic: str) -> type:
    from geometry_msgs.msg import PoseStamped, Twist
    from sensor_msgs.msg import Image
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    return {"cmd_vel": Twist, "reference": MultiDOFJointTrajectory, "pose": PoseStamped,
            "image_raw": Image}[topic.rpartition("/")[2]]


if __name__ == "__main__":
    sys.exit(main())
