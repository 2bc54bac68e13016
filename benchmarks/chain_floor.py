"""The floor of a step of the node graph on this machine: eight rclpy processes in a lockstep loop that do no work.

    sim -> state (Odometry) -> camera -> image (512x512 rgb8 Image) -> detector -> poses (PoseArray) -> planner
        -> reference (PoseArray) -> controller_1..4 -> ack_i (TwistStamped) -> sim

The sim publishes step k once every controller has answered step k-1. Each process runs one node under the executor
the graph's nodes use (the EventsExecutor; `--executor single` for the SingleThreadedExecutor), with the graph's DDS
environment (hawkeye_common.dds: loopback discovery, the Fast DDS profile with shared memory for a frame). What a
step costs here is what DDS, rclpy and eight processes on two cores cost by themselves, so a benchmark of the graph
reports its step time as a ratio to this one, measured in the same run (absolute times on a shared machine vary by
2-3x from day to day). The sim starts once every process is matched, re-sends a step not answered within 0.5 s
(a message right after discovery may be lost) and times the steps after the first 20. Prints:

    chain floor (events): 380 steps in 4.76 s -> 80 steps/s (12.53 ms/step), 0 re-sent

    .venv/bin/python benchmarks/chain_floor.py [--steps 400] [--executor events|single] [--small] [--domain-id 42]

`--small` sends a 1-pixel image instead of the frame. Exit status 1 if the chain did not finish within --timeout s.

test/bench/test_step_time.py measures the graph's step over this floor (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

CONTROLLERS = 4
WARM_UP_STEPS = 20
RESEND_S = 0.5
ROLES = ("camera", "detector", "planner", *(f"controller_{i}" for i in range(1, CONTROLLERS + 1)))


def run_role(role: str, steps: int, executor: str, small: bool) -> int:
    """One process of the chain (imports rclpy here: the launching process needs none of it)."""
    import numpy as np
    import rclpy
    from geometry_msgs.msg import Pose, PoseArray, TwistStamped
    from nav_msgs.msg import Odometry
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import Image

    from hawkeye_common.topics import STATE_QOS

    rclpy.init()
    node = rclpy.create_node(role)
    done: list[str] = []
    if role == "sim":
        state = node.create_publisher(Odometry, "state", STATE_QOS)
        answered: set[int] = set()
        clock = {"step": -1, "sent": 0.0, "t0": 0.0, "resent": 0}

        def publish() -> None:
            msg = Odometry()
            msg.header.stamp.sec = clock["step"]
            state.publish(msg)
            clock["sent"] = time.perf_counter()

        def on_ack(i: int):
            def take(msg: TwistStamped) -> None:
                if msg.header.stamp.sec != clock["step"]:
                    return  # an answer to a step re-sent before
                answered.add(i)
                if len(answered) < CONTROLLERS:
                    return
                answered.clear()
                clock["step"] += 1
                if clock["step"] == WARM_UP_STEPS:
                    clock["t0"] = time.perf_counter()
                if clock["step"] == steps:
                    timed = steps - WARM_UP_STEPS
                    wall = time.perf_counter() - clock["t0"]
                    done.append(f"chain floor ({executor}{', small' if small else ''}): {timed} steps in {wall:.2f} s "
                                f"-> {timed / wall:.0f} steps/s ({1e3 * wall / timed:.2f} ms/step), "
                                f"{clock['resent']} re-sent")
                    return
                publish()
            return take

        for i in range(1, CONTROLLERS + 1):
            node.create_subscription(TwistStamped, f"ack_{i}", on_ack(i), STATE_QOS)

        def tick() -> None:
            if clock["step"] < 0:  # started once every reader and writer of the loop has matched
                matched = state.get_subscription_count() >= 1 and all(
                    node.count_publishers(f"ack_{i}") >= 1 for i in range(1, CONTROLLERS + 1))
                if matched and all(node.count_subscribers(t) >= n for t, n in (("image", 1), ("poses", 1),
                                                                                ("reference", CONTROLLERS))):
                    clock["step"] = 0
                    publish()
            elif time.perf_counter() - clock["sent"] > RESEND_S:
                clock["resent"] += 1
                publish()

        node.create_timer(0.05, tick)
    elif role == "camera":
        image = node.create_publisher(Image, "image", STATE_QOS)
        side = 1 if small else 512
        frame = np.full((side, side, 3), 40, np.uint8).tobytes()

        def render(msg: Odometry) -> None:
            out = Image(height=side, width=side, encoding="rgb8", step=3 * side)
            out.header = msg.header
            out.data = frame
            image.publish(out)

        node.create_subscription(Odometry, "state", render, STATE_QOS)
    elif role == "detector":
        poses = node.create_publisher(PoseArray, "poses", STATE_QOS)

        def detect(msg: Image) -> None:
            np.frombuffer(msg.data, np.uint8)  # the frame as the detector takes it, without looking at it
            out = PoseArray(poses=[Pose() for _ in range(CONTROLLERS)])
            out.header = msg.header
            poses.publish(out)

        node.create_subscription(Image, "image", detect, STATE_QOS)
    elif role == "planner":
        reference = node.create_publisher(PoseArray, "reference", STATE_QOS)
        node.create_subscription(PoseArray, "poses", reference.publish, STATE_QOS)
    else:
        ack = node.create_publisher(TwistStamped, f"ack_{role.rsplit('_', 1)[1]}", STATE_QOS)

        def answer(msg: PoseArray) -> None:
            out = TwistStamped()
            out.header = msg.header
            ack.publish(out)

        node.create_subscription(PoseArray, "reference", answer, STATE_QOS)
    spinner = EventsExecutor() if executor == "events" else SingleThreadedExecutor()
    spinner.add_node(node)
    try:
        while rclpy.ok() and not done:
            spinner.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    if done:
        print(done[0], flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=400, help="steps in all, the first 20 untimed (default 400)")
    p.add_argument("--executor", choices=("events", "single"), default="events")
    p.add_argument("--small", action="store_true", help="a 1-pixel image instead of the 512x512 frame")
    p.add_argument("--domain-id", type=int, default=42)
    p.add_argument("--timeout", type=float, default=120.0, help="wall seconds the chain may take (default 120)")
    p.add_argument("--role", choices=("sim", *ROLES), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.steps <= WARM_UP_STEPS:
        p.error(f"--steps must be more than the {WARM_UP_STEPS} untimed ones")
    if args.role:
        return run_role(args.role, args.steps, args.executor, args.small)
    from hawkeye_common.dds import default_environment

    env = {**default_environment(dict(os.environ)), "ROS_DOMAIN_ID": str(args.domain_id)}
    common = ["--steps", str(args.steps), "--executor", args.executor, *(["--small"] if args.small else [])]
    others = [subprocess.Popen([sys.executable, __file__, "--role", role, *common], env=env) for role in ROLES]
    sim = subprocess.Popen([sys.executable, __file__, "--role", "sim", *common], env=env, stdout=subprocess.PIPE,
                           text=True)
    try:
        out, _ = sim.communicate(timeout=args.timeout)
    except subprocess.TimeoutExpired:
        sim.kill()
        out = ""
    finally:
        for proc in others:
            proc.terminate()
        for proc in others:
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
    if "ms/step" not in out:
        print(f"chain floor: no result within {args.timeout:g} s", file=sys.stderr)
        return 1
    print(out.strip(), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
