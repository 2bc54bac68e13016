"""DDS settings every Hawk-eye process starts with, unless the user has set their own (no rclpy import here, so
that launchers can use it before any node exists)."""

from __future__ import annotations

import os
from collections.abc import MutableMapping
from pathlib import Path

PROFILES_FILE = Path(__file__).with_name("fastdds_profiles.xml")  # UDP on loopback only
NETWORK_PROFILES_FILE = Path(__file__).with_name("fastdds_profiles_network.xml")  # for ranges beyond the host


def default_environment(env: MutableMapping[str, str] | None = None) -> MutableMapping[str, str]:
    """Fill in (never overwrite) discovery on loopback only and the project's Fast DDS profile; `env` defaults to
    this process's environment, which must happen before rclpy.init."""
    env = os.environ if env is None else env
    on_host = env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST") == "LOCALHOST"
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(PROFILES_FILE if on_host else NETWORK_PROFILES_FILE))
    # One BLAS thread per process: a graph of ten processes on a few cores gains nothing from OpenBLAS's threads,
    # and loses a lot (the camera's sea-slope product ran 10x slower with them on the 2-core test machine). It only
    # takes effect for processes started with this environment (the launcher's children).
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    # Likewise one OpenCV thread: its pool's second thread cost the detector 5.7 ms of CPU a step beside the 12 ms
    # of its own thread, and sped nothing up (docs/experiments/realtime.md). OpenCV reads this at its first
    # parallel call, so it also holds for a node that imported cv2 before run() set it.
    env.setdefault("OPENCV_FOR_THREADS_NUM", "1")
    return env
