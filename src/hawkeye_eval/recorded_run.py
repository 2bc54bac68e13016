"""A recorded run read back from a rosbag2/MCAP bag: the evaluator's RunRecord and the arrays the plots need."""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from hawkeye_common import conversions as cv
from hawkeye_common.diagnostics import run_complete_values
from hawkeye_common.topics import CONTROLLER_STATE
from hawkeye_common.camera_model import CameraIntrinsics, camera_rotation, project
from hawkeye_common.scene import CameraConfig
from hawkeye_bag.layout import mcap_file
from hawkeye_bag.messages import message_class
from hawkeye_eval.evaluate import RunRecord, StepTables, table_row, table_rows

# Slots inferred from the references (slot joint minus leader) are rounded to this many decimals (1e-9 m) so that
# float noise of the subtraction does not change the metrics.
SLOT_DECIMALS = 9
# A progress bar is only worth drawing for bags with at least this many messages to read.
PROGRESS_MIN_MESSAGES = 1000

_GT_TOPIC = re.compile(r"^(?P<prefix>.*/)?usv_(?P<i>\d+)/ground_truth/odom$")


class BagContentError(ValueError):
    """The bag lacks what an analysis needs (run-complete report, ground truth of every step, ...)."""


@dataclass(frozen=True)
class RecordedRun:
    """A run read back from its bag, one row per sim step (K steps, N USVs)."""

    # The run's RunRecord, built exactly as the live evaluator builds it.
    record: RunRecord
    # (K,) step times in s (the header stamps), the same as record.t.
    t_s: np.ndarray
    # (K, 3) UAV position in m and (K,) UAV yaw in rad.
    uav_xyz: np.ndarray
    uav_yaw: np.ndarray
    # (K, N, 2) reference slot joints and reference points in m, NaN where a USV had no reference.
    ref_slot_xy: np.ndarray
    ref_point_xy: np.ndarray
    # (K, N, 2) true and estimated hull centres in px, projected through the nadir gimbal camera at the UAV.
    pixels_true: np.ndarray
    pixels_est: np.ndarray
    # The camera's intrinsics from camera_info, else CameraConfig's.
    intrinsics: CameraIntrinsics
    # The sim's "sim: run complete" report on /diagnostics, and its header stamp in ns; None for a run the bag does
    # not hold to its end (a recording cut short), of which the rows are the steps it holds whole.
    sim_report: dict[str, str] | None
    final_stamp_ns: int
    # (N, 2) slot offsets in m inferred from the references, or None if a USV has none or they change.
    slots: np.ndarray | None
    # {"S", "R", "Pi"} -> (K, N, 2) per world axis, NaN where a controller published none.
    controller_state: dict[str, np.ndarray]
    # Malformed pose reports skipped (the evaluator drops these too).
    dropped_poses: int
    # Namespace of the run's topics, with leading and trailing "/" ("/" for none).
    topic_prefix: str


class _Progress:
    """A text progress bar drawn in place on `stream` (no dependency)."""

    def __init__(self, total: int, enabled: bool, stream: TextIO = sys.stderr, width: int = 40) -> None:
        self.total, self.enabled, self.stream, self.width = max(total, 1), enabled, stream, width
        self.count = 0
        self._shown = -1

    def step(self) -> None:
        self.count += 1
        if not self.enabled:
            return
        percent = min(100, 100 * self.count // self.total)
        if percent != self._shown:
            self._shown = percent
            filled = self.width * percent // 100
            self.stream.write(f"\rreading bag [{'#' * filled}{'.' * (self.width - filled)}] {percent:3d}% "
                              f"{self.count}/{self.total}")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self._shown >= 0:
            self.stream.write("\n")
            self.stream.flush()


def _infer_slots(ref_slot: np.ndarray, leader_xy: np.ndarray) -> np.ndarray | None:
    """Slot offsets delta_i (N, 2) in m from reference slot joints minus the leader, or None if a USV has no
    reference or the offsets change during the run."""
    offsets = np.round(ref_slot - leader_xy[:, None, :], SLOT_DECIMALS)
    slots = np.empty(offsets.shape[1:])
    for i in range(offsets.shape[1]):
        rows = offsets[:, i][np.all(np.isfinite(offsets[:, i]), axis=1)]
        if len(rows) == 0 or np.any(np.abs(rows - rows[0]) > 10.0 ** -SLOT_DECIMALS):
            return None
        slots[i] = rows[0]
    return slots


def _usv_topics(topics: set[str], bag_dir: Path) -> tuple[str, int]:
    """(namespace of the USV topics, with leading and trailing "/"; number N of USVs) from the ground-truth topics
    among `topics`; raises BagContentError unless they are usv_1 .. usv_N under one namespace."""
    gt = {t: _GT_TOPIC.match(t) for t in topics}
    gt = {t: g for t, g in gt.items() if g is not None}
    if not gt:
        raise BagContentError(f"bag '{bag_dir}' has no usv_<i>/ground_truth/odom topic")
    prefixes = {g.group("prefix") or "" for g in gt.values()}
    if len(prefixes) != 1:
        raise BagContentError(f"bag '{bag_dir}' holds USV topics under several namespaces: {sorted(prefixes)}")
    prefix = prefixes.pop()
    ids = sorted(int(g.group("i")) for g in gt.values())
    n = len(ids)
    if ids != list(range(1, n + 1)):
        raise BagContentError(f"USV ground-truth topics are numbered {ids}, expected 1..{n}")
    return (prefix if prefix.startswith("/") else "/" + prefix), n


def _handlers(base: str, n: int) -> dict[str, tuple[str, int]]:
    """Topic -> (kind of message, USV index, -1 for none) of the topics a run under namespace `base` is read from."""
    handlers: dict[str, tuple[str, int]] = {
        f"{base}uav/odom": ("uav", -1),
        "/diagnostics": ("diag", -1),
        f"{base}uav/camera/camera_info": ("info", -1),
    }
    for i in range(n):
        name = f"{base}usv_{i + 1}/"
        handlers |= {name + "ground_truth/odom": ("gt", i), name + "pose": ("pose", i),
                     name + "lockstep/ack": ("ack", i), name + "reference": ("ref", i)}
        handlers |= {f"{name}controller/{suffix}": (key, i) for key, suffix in CONTROLLER_STATE.items()}
    return handlers


class _RunMessages:
    """What the messages of a run's bag hold, taken in one by one; rows are keyed by header stamp (ns)."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.tables = StepTables(n)
        self.uav: dict[int, np.ndarray] = {}  # [x m, y m, z m, yaw rad]
        self.ref_slot: dict[int, np.ndarray] = {}
        self.ref_point: dict[int, np.ndarray] = {}
        self.state: dict[str, dict[int, np.ndarray]] = {key: {} for key in CONTROLLER_STATE}
        self.sim_report: dict[str, str] | None = None
        self.final_stamp: int | None = None
        self.intrinsics: CameraIntrinsics | None = None
        self.dropped = 0

    def take(self, kind: str, i: int, msg: Any) -> None:
        """Take in a message of `kind` (see _handlers) about USV i (-1 for none)."""
        if kind == "diag":
            report = run_complete_values(msg)
            if report is not None and self.sim_report is None:
                self.final_stamp, self.sim_report = report
            return
        if kind == "info":
            if self.intrinsics is None:
                self.intrinsics = cv.camera_intrinsics(msg)
            return
        stamp = cv.to_ns(msg.header.stamp)
        if kind == "uav":
            self.tables.take_uav(msg)
            p = msg.pose.pose.position
            self.uav[stamp] = np.array([p.x, p.y, p.z, cv.euler_from_quaternion(msg.pose.pose.orientation)[2]])
        elif kind == "gt":
            self.tables.take_ground_truth(i, msg)
        elif kind == "pose":
            try:
                self.tables.take_pose(i, msg)
            except cv.MessageError:
                self.dropped += 1  # the evaluator drops these too
        elif kind == "ack":
            self.tables.take_ack(i, msg)
        elif kind in self.state:
            table_row(self.state[kind], stamp, (self.n, 2))[i] = (msg.vector.x, msg.vector.y)
        else:
            try:
                ref = cv.reference(msg)
            except cv.MessageError:
                return
            table_row(self.ref_slot, stamp, (self.n, 2))[i] = ref.slot
            table_row(self.ref_point, stamp, (self.n, 2))[i] = ref.point


def _read_messages(bag_dir: Path, progress: bool) -> tuple[_RunMessages, str]:
    """(the run's messages taken in, the namespace of its topics) of the bag in `bag_dir`; see read_run."""
    path = mcap_file(bag_dir)
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            raise BagContentError(f"'{path}' has no MCAP summary section (unfinished recording?)")
        topics = {ch.topic for ch in summary.channels.values()}
        base, n = _usv_topics(topics, bag_dir)
        run = _RunMessages(n)
        handlers = _handlers(base, n)
        wanted = [t for t in handlers if t in topics]
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        total = sum(counts.get(cid, 0) for cid, ch in summary.channels.items() if ch.topic in handlers)
        bar = _Progress(total, progress and total >= PROGRESS_MIN_MESSAGES)
        try:
            for schema, channel, message in reader.iter_messages(topics=wanted):
                bar.step()
                kind, i = handlers[channel.topic]
                run.take(kind, i, deserialize_message(message.data, message_class(schema.name)))
        finally:
            bar.close()
    return run, base


def _step_stamps(run: _RunMessages, bag_dir: Path) -> tuple[list[int], dict[str, str] | None, int]:
    """(the header stamps in ns of the run's rows, the sim's report, the final stamp in ns); see read_run."""
    if run.sim_report is None or run.final_stamp is None:
        tables = run.tables
        stamps = [t for t in tables.steps(max(tables.leader, default=-1)) if np.all(np.isfinite(tables.usv[t]))]
        if not stamps:
            raise BagContentError(f"bag '{bag_dir}' holds no whole step (the UAV's odometry and every ground truth)")
        return stamps, None, stamps[-1]
    stamps = run.tables.steps(run.final_stamp)
    expected = int(run.sim_report["steps"]) + 1
    if len(stamps) != expected:
        raise BagContentError(f"bag has UAV odometry and ground truth for {len(stamps)} of {expected} steps")
    return stamps, run.sim_report, run.final_stamp


def _hull_pixels(rec: RunRecord, uav_rows: np.ndarray, n: int,
                 intrinsics: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """(K, N, 2) true and estimated hull centres in px, seen through the nadir gimbal camera from the UAV rows
    (K, 4) [x m, y m, z m, yaw rad]; NaN where a hull is not known."""
    pixels_true, pixels_est = np.full((len(uav_rows), n, 2), np.nan), np.full((len(uav_rows), n, 2), np.nan)
    for k, (x, y, z, yaw) in enumerate(uav_rows):
        cam_pos, r_wc = np.array([x, y, z]), camera_rotation(yaw=float(yaw))  # nadir gimbal keeps only yaw
        for rows, out in ((rec.usv, pixels_true), (rec.est, pixels_est)):
            points = np.column_stack([rows[k, :, :2], np.zeros(n)])  # hull centres on the water plane z = 0
            out[k] = project(points, cam_pos, r_wc, intrinsics)[0]
    return pixels_true, pixels_est


def read_run(bag_dir: Path, progress: bool = False) -> RecordedRun:
    """The run recorded in `bag_dir` (see RecordedRun); with `progress`, a bar on stderr while reading a bag of at
    least PROGRESS_MIN_MESSAGES messages.

    Rows are the header stamps (ns) that have UAV odometry and ground truth and are <= the stamp of the sim's
    "sim: run complete" report; a re-sent step simply overwrites its identical row. Raises BagContentError if ground
    truth of some step is missing. A bag without the report (its recorder killed, the bag reindexed: `hawkeye bag
    reindex`) gives the steps it holds the UAV's odometry and every hull's ground truth of, and no sim_report.
    """
    run, base = _read_messages(bag_dir, progress)
    n = run.n
    stamps, sim_report, final_stamp = _step_stamps(run, bag_dir)
    rec = run.tables.record(stamps)
    intrinsics = CameraConfig().intrinsics if run.intrinsics is None else run.intrinsics
    uav_rows = np.array([run.uav[s] for s in stamps])
    pixels_true, pixels_est = _hull_pixels(rec, uav_rows, n, intrinsics)
    ref_slot_rows = table_rows(run.ref_slot, stamps, (n, 2))
    return RecordedRun(
        record=rec,
        t_s=rec.t,
        uav_xyz=uav_rows[:, :3],
        uav_yaw=uav_rows[:, 3],
        ref_slot_xy=ref_slot_rows,
        ref_point_xy=table_rows(run.ref_point, stamps, (n, 2)),
        pixels_true=pixels_true,
        pixels_est=pixels_est,
        intrinsics=intrinsics,
        sim_report=sim_report,
        final_stamp_ns=final_stamp,
        slots=_infer_slots(ref_slot_rows, rec.leader_xy),
        controller_state={key: table_rows(rows, stamps, (n, 2)) for key, rows in run.state.items()},
        dropped_poses=run.dropped,
        topic_prefix=base,
    )
