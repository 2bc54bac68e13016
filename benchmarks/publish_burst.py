"""How long a node takes to publish a burst of messages while their readers work, by the readers' scheduling policy.

A publisher sends bursts of `--topics` raw 800-byte messages (one per topic, a planner's four references) at 20 Hz;
`--readers` processes subscribe to every topic and spin `--work-ms` of CPU on each message, as a node does with its
input. Readers that preempt the publisher when a message wakes them stretch its burst; readers that wait for a free
core do not. Each row starts the readers with one policy, through the launcher's own set-up of its children
(hawkeye_tools.bringup._child_setup), and prints the burst's time, p50 and p90 in ms, with the publisher under the
default policy and under the pipeline's (STAGE_POLICY).

    .venv/bin/python benchmarks/publish_burst.py [--bursts 200] [--readers 3] [--work-ms 1.0] [--domain-id 93]

Checked by test/bench/test_publish_burst_policy.py (`python3 scripts/test.py -m bench`).
"""

from __future__ import annotations

import argparse
import functools
import os
import subprocess
import sys
import time

from hawkeye_common.dds import default_environment

TOPIC = "/burst/topic_{}"
POLICIES = ("other", "nice 10", "batch", "idle")


def _start(policy: str) -> None:
    from hawkeye_tools.bringup.supervisor import _child_setup

    if policy == "nice 10":
        _child_setup("other")
        os.nice(10)
    else:
        _child_setup(policy)


def reader(topics: int, work_s: float, seconds: float) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    rclpy.init()
    node = rclpy.create_node(f"burst_reader_{os.getpid()}")

    def work(_: bytes) -> None:
        start = time.thread_time()
        while time.thread_time() - start < work_s:
            pass

    for k in range(topics):
        node.create_subscription(MultiDOFJointTrajectory, TOPIC.format(k), work, 10, raw=True)
    executor = EventsExecutor()
    executor.add_node(node)
    end = time.monotonic() + seconds
    try:
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # terminated once the row is done
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def publisher(topics: int, readers: int, bursts: int) -> list[float]:
    """Each burst's time (s), once every topic has its readers."""
    import rclpy
    from trajectory_msgs.msg import MultiDOFJointTrajectory

    rclpy.init()
    node = rclpy.create_node("burst_publisher")
    pubs = [node.create_publisher(MultiDOFJointTrajectory, TOPIC.format(k), 10) for k in range(topics)]
    deadline = time.monotonic() + 30.0
    while any(p.get_subscription_count() < readers for p in pubs):
        if time.monotonic() > deadline:
            raise RuntimeError("the readers did not match within 30 s")
        time.sleep(0.05)
    time.sleep(1.0)  # the readers' discovery of the publisher, the other way round
    data, times = bytes(800), []
    for _ in range(bursts):
        start = time.perf_counter()
        for pub in pubs:
            pub.publish(data)
        times.append(time.perf_counter() - start)
        time.sleep(0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return times


def burst_ms(reader_policy: str, publisher_policy: str, bursts: int = 200, topics: int = 4, readers: int = 3,
             work_ms: float = 1.0) -> tuple[float, float]:
    """(p50, p90) ms of a burst, the readers started under `reader_policy` and the publisher under
    `publisher_policy` (POLICIES, or a launcher policy name), in this process's ROS_DOMAIN_ID."""
    import numpy as np

    seconds = bursts * 0.05 + 40.0
    argv = [sys.executable, __file__, "--reader", "--topics", str(topics), "--work-ms", str(work_ms),
            "--seconds", str(seconds)]
    procs = [subprocess.Popen(argv, preexec_fn=functools.partial(_start, reader_policy)) for _ in range(readers)]
    try:
        out = subprocess.run([sys.executable, __file__, "--publisher", "--topics", str(topics), "--readers",
                              str(readers), "--bursts", str(bursts)], capture_output=True, text=True,
                             preexec_fn=functools.partial(_start, publisher_policy), timeout=seconds + 60.0)
        if out.returncode != 0:
            raise RuntimeError(f"the publisher failed:\n{out.stderr[-2000:]}")
        times = np.array([float(v) for v in out.stdout.split()]) * 1e3
    finally:
        for proc in procs:
            proc.terminate()
        for proc in procs:
            proc.wait(timeout=30)
    p50, p90 = np.percentile(times, [50, 90])
    return float(p50), float(p90)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bursts", type=int, default=200)
    parser.add_argument("--topics", type=int, default=4, help="messages a burst, one per topic")
    parser.add_argument("--readers", type=int, default=3, help="reader processes, each on every topic")
    parser.add_argument("--work-ms", type=float, default=1.0, help="CPU a reader spends on each message")
    parser.add_argument("--domain-id", type=int, default=93)
    parser.add_argument("--reader", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--publisher", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=60.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    os.environ.setdefault("ROS_DOMAIN_ID", str(args.domain_id))
    default_environment()
    if args.reader:
        return reader(args.topics, args.work_ms * 1e-3, args.seconds)
    if args.publisher:
        print(" ".join(f"{t:.9f}" for t in publisher(args.topics, args.readers, args.bursts)))
        return 0
    from hawkeye_tools.bringup.plan import STAGE_POLICY

    print(f"bursts of {args.topics} messages, {args.readers} readers each spending {args.work_ms:g} ms on a message:")
    for reader_policy in POLICIES:
        for publisher_policy in ("other", STAGE_POLICY):
            p50, p90 = burst_ms(reader_policy, publisher_policy, args.bursts, args.topics, args.readers, args.work_ms)
            print(f"  readers {reader_policy:8s} publisher {publisher_policy:6s}  burst p50 {p50:6.3f} ms, p90 "
                  f"{p90:6.3f} ms", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
