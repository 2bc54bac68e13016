"""What the busiest messages cost as CDR bytes against rclpy's message objects (benchmarks/messages.py).

README.md quotes the reference (the planner's message with the hull's own state and two neighbours): 245 against
75 us to write, 363 against 117 us to read, 3.3 and 3.1 times; docs/experiments/realtime.md ("The changes") has the
odometry and the pose report, 2.2 to 6.1 times. Both sides of each ratio are measured in this process, one after
the other, in CPU time of its thread, so the machine's load hardly moves it. The check holds every message, both
ways, to 1.5 times and the reference to 2 times, a third below the least quoted ratio of each; 500 calls a repeat
instead of the benchmark's 2000 (best of 5 either way)."""

from __future__ import annotations

from benchmark_runs import BENCH

pytestmark = BENCH

LEAST_SPEED_UP = {"reference": 2.0, "odometry": 1.5, "pose": 1.5}


def test_the_cdr_codec_writes_and_reads_the_busiest_messages_faster_than_rclpy() -> None:
    import messages

    rows = messages.figures(500)
    assert {row[0] for row in rows} == LEAST_SPEED_UP.keys()
    for name, _size, write_rclpy, write_cdr, read_rclpy, read_cdr in rows:
        print(f"{name}: write {write_rclpy:.1f} / {write_cdr:.1f} us ({write_rclpy / write_cdr:.2f}x), read "
              f"{read_rclpy:.1f} / {read_cdr:.1f} us ({read_rclpy / read_cdr:.2f}x)")
        assert write_rclpy / write_cdr >= LEAST_SPEED_UP[name], name
        assert read_rclpy / read_cdr >= LEAST_SPEED_UP[name], name
