"""What the live view costs a real-time run: the same run without the Foxglove bridge and with it, a client showing
every channel (the camera's frames included), alternating.

Each run is `scripts/bringup.py --realtime --no-record` on `--config` (paper.yaml). With the view, a WebSocket client
(foxglove.sdk.v1, the `websockets` package) subscribes to every channel the bridge advertises and counts what it
receives. Prints per run: stale commands, image stamp to command (p50, p99 ms), the formation's steady-state error
(the last 20 s), when it was within +/-0.02 m for good and the CPU per step of the camera and of the whole graph;
with the view, the CPU (ms per wall second) of the bridge and of the client, and the frames and bytes the client
received per second. With `--skip RE` each round has a third run whose client shows every channel but those RE finds.

    .venv/bin/python docs/experiments/scripts/foxglove_view.py [--rounds 2] [--duration 60] [--skip image_raw]
        [--config F]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parents[3]
IMAGE = "/uav/camera/image_raw"


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _bridge_pid() -> int | None:
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                if b"hawkeye_tools.foxglove_bridge" in Path(f"/proc/{entry}/cmdline").read_bytes():
                    return int(entry)
            except OSError:
                pass
    return None


class Viewer(threading.Thread):
    """Subscribes to every advertised channel; counts messages and bytes per topic, and the bridge's CPU."""

    def __init__(self, port: int, skip: re.Pattern | None) -> None:
        super().__init__(daemon=True)
        self.port, self.skip, self.stop = port, skip, threading.Event()
        self.count: dict[str, int] = {}
        self.bytes = 0
        self.cpu_ms_per_s: float | None = None
        self.client_cpu_ms_per_s: float | None = None

    def run(self) -> None:
        deadline = time.monotonic() + 60
        while True:
            try:
                ws = connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"], max_size=None).__enter__()
                break
            except OSError:
                if time.monotonic() > deadline:
                    return
                time.sleep(0.2)
        pid = _bridge_pid()
        cpu0, own0, t0 = (_cpu_s(pid) if pid else 0.0), time.thread_time(), time.monotonic()
        topic_of: dict[int, str] = {}
        with ws:
            while not self.stop.is_set():
                try:
                    data = ws.recv(timeout=0.5)
                except TimeoutError:
                    continue
                except Exception:  # the run ended and the server went away
                    break
                if isinstance(data, str):
                    op = json.loads(data)
                    if op["op"] == "advertise":
                        shown = [ch for ch in op["channels"] if not (self.skip and self.skip.search(ch["topic"]))]
                        subs = [{"id": len(topic_of) + k + 1, "channelId": ch["id"]} for k, ch in enumerate(shown)]
                        for sub, ch in zip(subs, shown):
                            topic_of[sub["id"]] = ch["topic"]
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif data[0] == 0x01:
                    topic = topic_of.get(struct.unpack_from("<I", data, 1)[0], "?")
                    self.count[topic] = self.count.get(topic, 0) + 1
                    self.bytes += len(data)
                    elapsed = time.monotonic() - t0
                    self.client_cpu_ms_per_s = (time.thread_time() - own0) * 1e3 / elapsed
                    if pid:
                        try:
                            self.cpu_ms_per_s = (_cpu_s(pid) - cpu0) * 1e3 / elapsed
                        except OSError:
                            pass
        self.wall_s = time.monotonic() - t0


def one_run(config: Path, duration: float, view: bool, domain: int, skip: re.Pattern | None = None) -> dict:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    summary = Path(tempfile.mkdtemp()) / "summary.json"
    cmd = [sys.executable, "-m", "hawkeye_tools.bringup", "--config", str(config), "--realtime",
           "--no-record", "--duration", str(duration), "--domain-id", str(domain), "--summary", str(summary)]
    viewer = None
    if view:
        cmd += ["--foxglove", f"127.0.0.1:{port}"]
        viewer = Viewer(port, skip)
        viewer.start()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if viewer is not None:
        viewer.stop.set()
        viewer.join(timeout=5)
    if done.returncode != 0:
        sys.exit(f"run failed ({done.returncode}): {done.stderr[-2000:]}")
    s = json.loads(summary.read_text())
    nodes = s["timing"]["nodes"]
    out = {"view": view, "stale": s["stale_commands"], "image_to_command_ms": s["timing"]["image_to_command_ms"],
           "camera_cpu_ms": nodes["camera"]["cpu_ms_per_step"],
           "graph_cpu_ms": sum(row["cpu_ms_per_step"] for row in nodes.values()),
           "steady_state_mm": 1e3 * s["steady_state_max_error_m"], "within_2cm_s": s["convergence_times_s"]["0.02"]}
    if viewer is not None and viewer.count:
        wall = getattr(viewer, "wall_s", duration)
        out.update(bridge_cpu_ms_per_s=viewer.cpu_ms_per_s, client_cpu_ms_per_s=viewer.client_cpu_ms_per_s,
                   frames_per_s=viewer.count.get(IMAGE, 0) / wall,
                   mb_per_s=viewer.bytes / wall / 1e6, topics=len(viewer.count))
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", type=Path, default=ROOT / "config" / "paper.yaml")
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--domain-id", type=int, default=96)
    p.add_argument("--skip", type=re.compile, help="a third run per round, its client showing every channel but "
                   "those whose topic this regular expression finds (e.g. image_raw)")
    args = p.parse_args()
    cases = [(False, None), (True, None)] + ([(True, args.skip)] if args.skip else [])
    for k in range(args.rounds):
        for view, skip in cases:
            r = one_run(args.config, args.duration, view, args.domain_id, skip)
            p50, p99 = r["image_to_command_ms"]["p50"], r["image_to_command_ms"]["p99"]
            what = "without view" if not view else f"view but {skip.pattern}" if skip else "with view"
            line = (f"round {k + 1} {what:<16}  stale {r['stale']:4d}  CPU/step camera {r['camera_cpu_ms']:5.2f} "
                    f"graph {r['graph_cpu_ms']:6.2f} ms  image to "
                    f"command {p50:6.1f} {p99:6.1f} ms  steady-state {r['steady_state_mm']:6.2f} mm  within 0.02 m "
                    f"from {'never' if r['within_2cm_s'] is None else format(r['within_2cm_s'], '.2f')} s")
            if "topics" in r:
                line += (f"  | bridge CPU {r['bridge_cpu_ms_per_s']:.0f} ms/s, client CPU "
                         f"{r['client_cpu_ms_per_s']:.0f} ms/s, got {r['frames_per_s']:.1f} "
                         f"frames/s, {r['mb_per_s']:.1f} MB/s on {r['topics']} topics")
            print(line, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
