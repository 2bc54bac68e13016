"""Step traces (hawkeye_common.timing) and what the launcher makes of them (hawkeye_eval.step_timing), against
traces built by hand; and the settings every process starts with (hawkeye_common.dds, hawkeye_common.memory)."""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from hawkeye_common.dds import NETWORK_PROFILES_FILE, PROFILES_FILE, default_environment
from hawkeye_common.timing import StepTrace, trace_file
from hawkeye_eval.step_timing import load_traces, timing_summary

MS = 1_000_000
STEP = 50 * MS  # ns of sim time a step


def test_a_trace_keeps_the_first_mark_and_the_cpu_of_each_end(tmp_path: Path) -> None:
    trace = StepTrace(trace_file(tmp_path, "/usv_1/controller"))
    trace.mark(0, "ready", 5)
    trace.mark(0, "ready", 9)  # a re-sent step does not move the mark
    trace.end(0)
    trace.end(STEP)
    trace.end(STEP)
    path = trace.write()
    assert path == tmp_path / "usv_1.controller.npz"
    with np.load(path) as data:
        assert data["stamp_ns"].tolist() == [0, STEP]
        assert data["ready"].tolist() == [5, -1]
        assert (data["end"] > 0).all() and (data["cpu_ns"] > 0).all()
        assert data["cpu_ns"][1] >= data["cpu_ns"][0]


def test_a_trace_without_a_file_keeps_nothing() -> None:
    trace = StepTrace(None)
    trace.mark(0, "ready")
    trace.end(0)
    assert not trace.enabled and trace.write() is None


def _save(directory: Path, node: str, **columns: list[int]) -> None:
    np.savez(trace_file(directory, node), **{k: np.array(v, dtype=np.int64) for k, v in columns.items()})


def test_the_summary_times_each_node_from_the_sims_publishing_of_the_step(tmp_path: Path) -> None:
    # Four steps, 40 ms apart in wall time; the camera has its inputs 1 ms after the sim published the step and
    # answers 6 ms after that; one USV's command comes 20 ms after the step, except for the last step's (never).
    stamps = [k * STEP for k in range(4)]
    published = [1000 * MS + 40 * MS * k for k in range(4)]
    _save(tmp_path, "/sim", stamp_ns=stamps, start=[t - 3 * MS for t in published], end=published,
          cpu_ns=[10 * MS * k for k in range(4)], ack_1=[t + 20 * MS for t in published[:3]] + [-1])
    _save(tmp_path, "/camera", stamp_ns=stamps, ready=[t + MS for t in published],
          start=[t + MS for t in published], answered=[t + 7 * MS for t in published],
          end=[t + 7 * MS for t in published], cpu_ns=[8 * MS * k for k in range(4)])
    timing = timing_summary(load_traces(tmp_path), skip_steps=0)
    assert timing["steps"] == 4
    assert timing["step_ms"] == {"mean": 40.0, "p50": 40.0, "p99": 40.0, "max": 40.0}
    assert timing["image_to_command_ms"]["max"] == 20.0 and timing["commands_answered"] == "3 of 4"
    camera, sim = timing["nodes"]["camera"], timing["nodes"]["sim"]
    assert camera["cpu_ms_per_step"] == 8.0 and sim["cpu_ms_per_step"] == 10.0
    assert camera["work_ms"]["p50"] == 6.0 and sim["work_ms"]["p50"] == 3.0
    assert camera["ready_after_step_ms"]["p50"] == 1.0 and camera["answered_after_step_ms"]["max"] == 7.0
    assert camera["rate_hz"] == pytest.approx(25.0)
    # Start-up steps are left out.
    assert timing_summary(load_traces(tmp_path), skip_steps=2)["steps"] == 2


def test_nodes_of_one_process_show_its_cpu_once(tmp_path: Path) -> None:
    stamps = [k * STEP for k in range(3)]
    ends = [MS + 50 * MS * k for k in range(3)]
    _save(tmp_path, "/sim", stamp_ns=stamps, end=ends, cpu_ns=[MS * k for k in range(3)], pid=7)
    for node in ("/planner", "/usv_1/controller"):
        _save(tmp_path, node, stamp_ns=stamps, end=ends, cpu_ns=[6 * MS * k for k in range(3)], pid=9)
    nodes = timing_summary(load_traces(tmp_path), skip_steps=0)["nodes"]
    assert (nodes["planner"]["cpu_ms_per_step"], nodes["usv_1.controller"]["cpu_ms_per_step"]) == (6.0, None)
    assert nodes["planner"]["process"] == nodes["usv_1.controller"]["process"] == ["planner", "usv_1.controller"]
    assert "process" not in nodes["sim"] and nodes["sim"]["cpu_ms_per_step"] == 1.0


def test_processes_stay_on_loopback_with_frames_in_shared_memory_unless_told_otherwise() -> None:
    env = default_environment({})
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(PROFILES_FILE)
    assert default_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"})["FASTRTPS_DEFAULT_PROFILES_FILE"] == \
        str(NETWORK_PROFILES_FILE)
    assert default_environment({"FASTRTPS_DEFAULT_PROFILES_FILE": "mine.xml"})["FASTRTPS_DEFAULT_PROFILES_FILE"] == \
        "mine.xml"
    ns = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    for path, loopback in ((PROFILES_FILE, True), (NETWORK_PROFILES_FILE, False)):
        root = ET.parse(path).getroot()
        transports = {t.findtext("p:transport_id", namespaces=ns): t
                      for t in root.iterfind("p:transport_descriptors/p:transport_descriptor", ns)}
        used = [t.text for t in root.iterfind("p:participant/p:rtps/p:userTransports/p:transport_id", ns)]
        assert root.findtext("p:participant/p:rtps/p:useBuiltinTransports", namespaces=ns) == "false"
        kinds = {transports[t].findtext("p:type", namespaces=ns): transports[t] for t in used}
        assert set(kinds) == {"SHM", "UDPv4"}
        assert int(kinds["SHM"].findtext("p:maxMessageSize", namespaces=ns)) >= 512 * 512 * 3 + 1024  # one frame
        assert int(kinds["SHM"].findtext("p:segment_size", namespaces=ns)) >= 4 * 512 * 512 * 3
        addresses = [a.text for a in kinds["UDPv4"].iterfind("p:interfaceWhiteList/p:address", ns)]
        assert addresses == (["127.0.0.1"] if loopback else [])


def test_processes_run_one_blas_and_one_opencv_thread_unless_told_otherwise() -> None:
    env = default_environment({"PATH": os.environ.get("PATH", "")})
    assert (env["OPENBLAS_NUM_THREADS"], env["OPENCV_FOR_THREADS_NUM"]) == ("1", "1")
    assert default_environment({"OPENCV_FOR_THREADS_NUM": "4"})["OPENCV_FOR_THREADS_NUM"] == "4"
    # OpenCV reads it at its first parallel call, after a node's module imported cv2.
    code = ("import os, cv2; from hawkeye_common.dds import default_environment; "
            "os.environ.pop('OPENCV_FOR_THREADS_NUM', None); default_environment(); print(cv2.getNumThreads())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={k: v for k, v in os.environ.items() if k != "OPENCV_FOR_THREADS_NUM"})
    assert out.stdout.strip() == "1"


def test_frames_allocated_and_freed_again_fault_in_their_pages_once() -> None:
    """Four 6 MB arrays allocated and freed frame after frame fault in their pages every time with malloc's
    defaults (the heap's top is trimmed), and about never once the process keeps freed memory
    (hawkeye_common.memory)."""
    code = """
import resource, sys
import numpy as np
from hawkeye_common.memory import retain_freed_memory
if sys.argv[1] == "retain":
    assert retain_freed_memory()
def frame():
    return [np.ones((512, 512, 3)) for _ in range(4)]  # 6 MB of float64 each, written through
frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(20):
    frame()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 20)
"""
    faults = {mode: float(subprocess.run([sys.executable, "-c", code, mode], capture_output=True, text=True,
                                         check=True).stdout) for mode in ("default", "retain")}
    assert faults["default"] > 1000  # of the 6144 pages of 4 KB a frame writes
    assert faults["retain"] < 10
