"""A run of the graph while a stranger on its domain publishes bad messages on its input topics.

Starts `scripts/bringup.py --realtime` (paper_ideal.yaml unless `--config`), and from `--start` to `--start` +
`--for` seconds of the run publishes, `--rate` times a second on each topic, messages no node of the graph would
send: PoseStamped on every `usv_<i>/pose`, MultiDOFJointTrajectory on every `usv_<i>/reference`, Odometry on
`uav/odom`, Image and CameraInfo on the camera's topics. Each is, at random: well formed but stamped with the wall
clock (as a node without use_sim_time would) or at a random time of the run, non-finite, in the wrong frame,
truncated, or random bytes. Then prints the run's stale commands, the formation's steady-state error (the last 20 s,
after the bad messages stopped) and closest approach, how often the launcher restarted a node that died, and each
node's count of refused messages per topic and reason (its last /diagnostics report).

    .venv/bin/python benchmarks/hostile_inputs.py [--config config/paper_ideal.yaml] [--duration 60] [--start 15]
        [--for 15] [--rate 50] [--types TYPE ...] [--domain-id 94] [--summary PATH] [--log PATH]

Checked by test/bench/test_hostile_inputs.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from watched_run import ROOT, read_summary, watched_run

TYPES = ("PoseStamped", "MultiDOFJointTrajectory", "Odometry", "Image", "CameraInfo")


def _messages(rng: random.Random, n_usv: int) -> list[tuple[str, type, object]]:
    """One bad message per input topic: (topic, type, message or CDR bytes)."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import CameraInfo, Image
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    from hawkeye_common import conversions as cv
    from hawkeye_common import topics

    wall = time.time_ns()

    def pose() -> PoseStamped:
        kind = rng.choice(["wall", "nan", "frame", "sim"])  # sim: well formed, at a random time of the run
        msg = cv.pose_stamped(wall if kind == "wall" else rng.randrange(0, 60_000_000_000),
                              np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), 0.0]))
        if kind == "nan":
            msg.pose.position.x = float("nan")
        elif kind == "frame":
            msg.header.frame_id = "elsewhere"
        return msg

    def reference(i: int) -> MultiDOFJointTrajectory | bytes:
        good = cv.reference_cdr(cv.Reference(wall, np.array([rng.uniform(-50, 50), 0.0]), np.zeros(2), np.zeros(2),
                                             np.zeros(2)), topics.usv_name(i))
        kind = rng.choice(["wall", "truncated", "random"])
        if kind == "wall":
            return good
        if kind == "truncated":
            return good[:rng.randrange(4, len(good))]
        return b"\x00\x01\x00\x00" + rng.randbytes(rng.randrange(0, 300))

    def odometry() -> Odometry | bytes:
        msg = cv.odometry(wall, "uav/base_link", np.array([1.0, 2.0, 30.0]), (0.0, 0.0, 0.0), np.zeros(3), np.zeros(3))
        kind = rng.choice(["wall", "nan", "random"])
        if kind == "nan":
            msg.pose.pose.position.z = float("inf")
            msg.header.stamp = cv.to_stamp(rng.randrange(0, 60_000_000_000))
        elif kind == "random":
            return serialize_message(msg)[:rng.randrange(4, 100)]
        return msg

    def image() -> Image:
        msg = Image(height=rng.randrange(0, 600), width=rng.randrange(0, 600), encoding=rng.choice(["rgb8", "bgr8"]))
        msg.step = msg.width * 3
        msg.data = bytes(rng.choice([msg.step * msg.height, 17]))
        msg.header.stamp = cv.to_stamp(wall)
        return msg

    def camera_info() -> CameraInfo:
        msg = CameraInfo(width=rng.choice([0, 512, 2**31]), height=512, k=[rng.uniform(-1e3, 1e3)] * 9)
        msg.header.stamp = cv.to_stamp(wall)
        return msg

    out: list[tuple[str, type, object]] = [("/" + topics.UAV_ODOM, Odometry, odometry()),
                                           ("/" + topics.IMAGE, Image, image()),
                                           ("/" + topics.CAMERA_INFO, CameraInfo, camera_info())]
    for i in range(1, n_usv + 1):
        out.append(("/" + topics.pose(i), PoseStamped, pose()))
        out.append(("/" + topics.reference(i), MultiDOFJointTrajectory, reference(i)))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper_ideal.yaml")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--start", type=float, default=15.0, help="s of the run before the bad messages begin")
    p.add_argument("--for", dest="span", type=float, default=15.0, help="s of bad messages")
    p.add_argument("--rate", type=float, default=50.0, help="bad messages a second on each topic")
    p.add_argument("--types", nargs="+", default=list(TYPES), choices=TYPES, help="the message types to send")
    p.add_argument("--n-usv", type=int, default=4)
    p.add_argument("--domain-id", type=int, default=94)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--summary", type=Path, help="also write the run's summary JSON here")
    p.add_argument("--log", type=Path, help="write the launcher's output here")
    args = p.parse_args()
    work = Path(tempfile.mkdtemp(prefix="hostile_"))
    summary = args.summary or work / "summary.json"
    bringup_args = ["--realtime", "--config", str(args.config), "--duration", str(args.duration), "--bag",
                    str(work / "bag"), "--summary", str(summary)]
    reports: list = []
    sent, cpu = 0, 0.0
    with watched_run(bringup_args, args.domain_id, "stranger", args.log) as (launcher, node, executor):
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock

        from hawkeye_common.diagnostics import refused_counts
        from hawkeye_common.topics import DIAGNOSTICS, STATE_QOS

        node.create_subscription(DiagnosticArray, DIAGNOSTICS, lambda m: reports.extend(m.status), 100)
        rng = random.Random(args.seed)
        pubs: dict[str, object] = {}
        # The run's time starts with the sim's first step.
        started: list[float] = []
        node.create_subscription(Clock, "/clock", lambda m: started or started.append(time.monotonic()), 10)
        while not started and launcher.poll() is None:
            executor.spin_once(timeout_sec=0.1)
        if not started:
            raise SystemExit(f"the run ended before its first step (launcher exit {launcher.returncode})")
        begin, end = started[0] + args.start, started[0] + args.start + args.span
        next_burst = begin
        while launcher.poll() is None:
            now = time.monotonic()
            if begin <= now < end and now >= next_burst:
                cpu -= time.process_time()
                for topic, msg_type, msg in _messages(rng, args.n_usv):
                    if msg_type.__name__ not in args.types:
                        continue
                    if topic not in pubs:
                        pubs[topic] = node.create_publisher(msg_type, topic, STATE_QOS)
                    pubs[topic].publish(msg)
                    sent += 1
                next_burst += 1.0 / args.rate
                cpu += time.process_time()
            executor.spin_once(timeout_sec=0.002 if now < end else 0.1)
    code = launcher.returncode
    print(f"{sent} bad messages sent from t = {args.start:g} to {args.start + args.span:g} s "
          f"({100 * cpu / max(args.span, 1e-9):.0f} % of a core to make and send them); launcher exit {code}")
    s = read_summary(summary)
    if s is None:
        return 1
    steps = s["steps"] * args.n_usv
    print(f"stale commands {s['stale_commands']} of {steps} ({100 * s['stale_commands'] / steps:.2f} %), "
          f"steady-state max error {1000 * s['steady_state_max_error_m']:.2f} mm, "
          f"hulls at least {s['min_separation_m']:.2f} m apart; nodes restarted "
          f"{sum(s.get('restarts', {}).values())} times")
    for name, counts in sorted(refused_counts(reports).items()):
        print(f"  {name}: {sum(counts.values())} refused")
        for what, n in sorted(counts.items()):
            print(f"    {n:6d}  {what}")
    subprocess.run(["rm", "-rf", str(work)])
    return 0 if code == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
