"""Recorder throughput with the camera topic: publishes the paper scenario's camera frames (512x512 rgb8, rendered
by the project's camera model along the scenario's first seconds) at a set rate, records them with the project's
recorder in its own process, and prints published vs recorded counts, messages/s, MB/s of image data taken in, and
the bag's size on disk.

    .venv/bin/python benchmarks/recorder_throughput.py [--rates 20 50 100 200] [--frames 300] [--content noise]
        [--compression none lz4 zstd] [--domain-id 201]

Checked by test/bench/test_recorder_keeps_up.py (`python3 scripts/test.py -m bench`).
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
from hawkeye_common.dds import default_environment
from hawkeye_common.topics import IMAGE_QOS

DOMAIN = 201  # the default --domain-id


def camera_frames(content: str, count: int = 40) -> list[np.ndarray]:
    """`count` distinct frames: the paper scenario's camera view of its USVs as they start to move (the sea is
    flat colour, as the renderer draws it), or uniform noise (incompressible, the worst case for lz4/zstd)."""
    if content == "noise":
        rng = np.random.default_rng(0)
        return [rng.integers(0, 255, (512, 512, 3), dtype=np.uint8) for _ in range(count)]
    from hawkeye_common.scene import AppearanceConfig, CameraConfig
    from hawkeye_sim.renderer import HawkEyeRenderer

    cam, look = CameraConfig(), AppearanceConfig()
    renderer = HawkEyeRenderer(cam.intrinsics, look.hulls(4), tuple(look.sea_rgb), 8)
    start = np.array([[-20.0, -2.5, 0.0], [-20.0, 7.5, 0.0], [-20.0, -7.5, 0.0], [-20.0, 2.5, 0.0]])
    frames = []
    for k in range(count):
        usv = start + np.array([0.1 * k, 0.0, 0.0])
        frames.append(renderer.render(np.array([0.05 * k - 12.0, 0.0, 30.0]), cam.rotation((0.0, 0.0, 0.0)), usv))
    return frames


def run(rate_hz: float, frames: int, compression: str, workdir: Path, content: list[np.ndarray],
        domain_id: int = DOMAIN) -> dict:
    """`frames` of `content` published at `rate_hz` and recorded with `compression` into a bag in `workdir`: the
    counts published and recorded, the recorded messages and MB of image data a second, the bag's MB on disk."""
    bag = workdir / f"bag_{int(rate_hz)}_{compression}"
    # The graph's DDS settings on this side too (the recorder takes them itself): a frame in shared memory.
    default_environment()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rec = subprocess.Popen([sys.executable, "-m", "hawkeye_tools.recorder_node", "--ros-args", "-p",
                            f"output:={bag}", "-p", "topics:=['/bench/image']", "-p", f"compression:={compression}"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ctx = rclpy.Context()
    ctx.init(domain_id=domain_id)
    node = rclpy.create_node("bench_camera", context=ctx)
    pub = node.create_publisher(Image, "/bench/image", IMAGE_QOS)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    msgs = [cv.image_msg(k, "bench", rgb) for k, rgb in enumerate(content)]
    try:
        while pub.get_subscription_count() == 0:
            ex.spin_once(timeout_sec=0.05)
        ex.spin_once(timeout_sec=0.5)  # let the match settle both ways
        t0 = time.monotonic()
        for k in range(frames):
            due = t0 + k / rate_hz
            while (wait := due - time.monotonic()) > 0:
                ex.spin_once(timeout_sec=wait)
            pub.publish(msgs[k % len(msgs)])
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
    data_mb = recorded * len(msgs[0].data) / 1e6
    return {"rate_hz": rate_hz, "compression": compression, "published": frames, "recorded": recorded,
            "publish_s": elapsed, "recorded_msgs_per_s": recorded / dur, "recorded_MB_per_s": data_mb / dur,
            "bag_MB": size_mb}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rates", type=float, nargs="+", default=[20.0, 50.0, 100.0, 200.0])
    p.add_argument("--frames", type=int, default=300)
    p.add_argument("--compression", nargs="+", default=["none", "lz4", "zstd"])
    p.add_argument("--content", choices=["camera", "noise"], default="camera", help="what the frames show")
    p.add_argument("--domain-id", type=int, default=DOMAIN)
    args = p.parse_args(argv)
    content = camera_frames(args.content)
    print(f"{'rate Hz':>8} {'compr.':>7} {'published':>9} {'recorded':>8} {'msg/s':>8} {'MB/s':>8} {'bag MB':>8}")
    with tempfile.TemporaryDirectory() as tmp:
        for compression in args.compression:
            for rate in args.rates:
                r = run(rate, args.frames, compression, Path(tmp), content, args.domain_id)
                print(f"{r['rate_hz']:8.0f} {compression:>7} {r['published']:9d} {r['recorded']:8d} "
                      f"{r['recorded_msgs_per_s']:8.1f} {r['recorded_MB_per_s']:8.1f} {r['bag_MB']:8.1f}",
                      flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
