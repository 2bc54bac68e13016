"""Recorder throughput with the camera topic: publishes 512x512 rgb8 Images at a set rate, records them with the
project's recorder in its own process, and prints published vs recorded counts, messages/s and MB/s.

    .venv/bin/python benchmarks/recorder_throughput.py [--rates 20 50 100 200] [--frames 300]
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

import numpy as np
import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import Image

from hawkeye_common import conversions as cv
from hawkeye_common.topics import IMAGE_QOS

DOMAIN = 201


def run(rate_hz: float, frames: int, compression: str, workdir: Path) -> dict:
    bag = workdir / f"bag_{int(rate_hz)}_{compression}"
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.recorder_node", "--ros-args", "-p",
                            f"output:={bag}", "-p", "topics:=['/bench/image']", "-p", f"compression:={compression}"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    ctx.init(domain_id=DOMAIN)
    node = rclpy.create_node("bench_camera", context=ctx)
    pub = node.create_publisher(Image, "/bench/image", IMAGE_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    rgb = np.random.default_rng(0).integers(0, 255, (512, 512, 3), dtype=np.uint8)
    try:
        while pub.get_subscription_count() == 0:
            ex.spin_once(timeout_sec=0.05)
        ex.spin_once(timeout_sec=0.5)  # let the match settle both ways
        t0 = time.monotonic()
        for k in range(frames):
            due = t0 + k / rate_hz
            while (wait := due - time.monotonic()) > 0:
                ex.spin_once(timeout_sec=wait)
            pub.publish(cv.image_msg(k, "bench", rgb))
        elapsed = time.monotonic() - t0
        pub.wait_for_all_acked(rclpy.duration.Duration(seconds=30))
    finally:
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=60)
        node.destroy_node()
        ctx.try_shutdown()
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = sum(t["message_count"] for t in meta["topics_with_message_count"])
    size_mb = sum(f.stat().st_size for f in bag.glob("*.mcap")) / 1e6
    dur = max(meta["duration"]["nanoseconds"] / 1e9, 1e-9)
    return {"rate_hz": rate_hz, "compression": compression, "published": frames, "recorded": recorded,
            "publish_s": elapsed, "recorded_msgs_per_s": recorded / dur, "written_MB_per_s": size_mb / dur}


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rates", type=float, nargs="+", default=[20.0, 50.0, 100.0, 200.0])
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--compression", nargs="+", default=["none", "lz4"])
    args = p.parse_args()
    print(f"{'rate Hz':>8} {'compr.':>7} {'published':>9} {'recorded':>8} {'msg/s':>8} {'MB/s':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for compression in args.compression:
            for rate in args.rates:
                r = run(rate, args.frames, compression, Path(tmp))
                print(f"{r['rate_hz']:8.0f} {compression:>7} {r['published']:9d} {r['recorded']:8d} "
                      f"{r['recorded_msgs_per_s']:8.1f} {r['written_MB_per_s']:8.1f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
