"""The recorder keeps up with the camera, and lz4 shrinks its frames (benchmarks/recorder_throughput.py).

docs/tools.md ("Recorder throughput"): with lz4, the default, every one of 400 frames was recorded at 20 to 400 Hz,
so "the recorder has 20 times [the camera's 20 Hz] in hand", and the paper's flat-sea frames shrink about 200 times
(1.5 MB of bag for 314 MB of frames). The check publishes 200 of the paper scenario's frames at 100 Hz, five times
the camera's rate and a quarter of the highest quoted, which leaves the recorder's process room for a loaded day:
all of them must be in the bag, taken in at 90 % of that rate or more, and the bag 50 times smaller than the
frames or more (a quarter of the quoted ratio, which depends on the frames, not on the machine)."""

from __future__ import annotations

from pathlib import Path

from benchmark_runs import BENCH

pytestmark = BENCH

RATE_HZ, FRAMES = 100.0, 200


def test_the_recorder_takes_every_camera_frame_at_five_times_the_camera_s_rate(tmp_path: Path) -> None:
    import recorder_throughput

    content = recorder_throughput.camera_frames("camera")
    r = recorder_throughput.run(RATE_HZ, FRAMES, "lz4", tmp_path, content, domain_id=172)
    frames_mb = FRAMES * content[0].nbytes / 1e6
    print(f"{r['recorded']} of {r['published']} recorded, {r['recorded_msgs_per_s']:.1f} msg/s, bag {r['bag_MB']:.2f} "
          f"MB for {frames_mb:.0f} MB of frames ({frames_mb / r['bag_MB']:.0f} times smaller)")
    assert r["recorded"] == r["published"] == FRAMES
    assert r["recorded_msgs_per_s"] >= 0.9 * RATE_HZ
    assert r["bag_MB"] * 50 <= frames_mb
