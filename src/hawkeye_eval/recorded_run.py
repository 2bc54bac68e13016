"""A recorded run read back from a rosbag2/MCAP bag: the evaluator's RunRecord and the arrays the plots need."""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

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


def read_run(bag_dir: Path, progress: bool = False) -> RecordedRun:
    """The run recorded in `bag_dir` (see RecordedRun); with `progress`, a bar on stderr while reading a bag of at
    least PROGRESS_MIN_MESSAGES messages.

    Rows are the header stamps (ns) that have UAV odometry and ground truth and are <= the stamp of the sim's
    "sim: run complete" report; a re-sent step simply overwrites its identical row. Raises BagContentError if ground
    truth of some step is missing. A bag without the report (its recorder killed, the bag reindexed: `hawkeye bag
    reindex`) gives the steps it holds the UAV's odometry and every hull's ground truth of, and no sim_report.
    """
    path = mcap_file(bag_dir)
    uav: dict[int, np.ndarray] = {}
    ref_slot: dict[int, np.ndarray] = {}
    ref_point: dict[int, np.ndarray] = {}
    state: dict[str, dict[int, np.ndarray]] = {key: {} for key in CONTROLLER_STATE}
    sim_report: dict[str, str] | None = None
    final_stamp: int | None = None
    intrinsics: CameraIntrinsics | None = None
    dropped = 0
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        if summary is None:
            raise BagContentError(f"'{path}' has no MCAP summary section (unfinished recording?)")
        topics = {ch.topic for ch in summary.channels.values()}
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
        tables = StepTables(n)
        base = prefix if prefix.startswith("/") else "/" + prefix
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
        wanted = [t for t in handlers if t in topics]
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        total = sum(counts.get(cid, 0) for cid, ch in summary.channels.items() if ch.topic in handlers)
        bar = _Progress(total, progress and total >= PROGRESS_MIN_MESSAGES)
        try:
            for schema, channel, message in reader.iter_messages(topics=wanted):
                bar.step()
                kind, i = handlers[channel.topic]
                msg = deserialize_message(message.data, message_class(schema.name))
                if kind == "diag":
                    report = run_complete_values(msg)
                    if report is not None and sim_report is None:
                        final_stamp, sim_report = report
                    continue
                if kind == "info":
                    if intrinsics is None:
                        intrinsics = cv.camera_intrinsics(msg)
                    continue
                stamp = cv.to_ns(msg.header.stamp)
                if kind == "uav":
                    tables.take_uav(msg)
                    p = msg.pose.pose.position
                    uav[stamp] = np.array([p.x, p.y, p.z, cv.euler_from_quaternion(msg.pose.pose.orientation)[2]])
                elif kind == "gt":
                    tables.take_ground_truth(i, msg)
                elif kind == "pose":
                    try:
                        tables.take_pose(i, msg)
                    except cv.MessageError:
                        dropped += 1  # the evaluator drops these too
                elif kind == "ack":
                    tables.take_ack(i, msg)
                elif kind in state:
                    table_row(state[kind], stamp, (n, 2))[i] = (msg.vector.x, msg.vector.y)
                else:
                    try:
                        ref = cv.reference(msg)
                    except cv.MessageError:
                        continue
                    table_row(ref_slot, stamp, (n, 2))[i] = ref.slot
                    table_row(ref_point, stamp, (n, 2))[i] = ref.point
        finally:
            bar.close()
    if sim_report is None or final_stamp is None:
        sim_report = None
        stamps = [t for t in tables.steps(max(tables.leader, default=-1)) if np.all(np.isfinite(tables.usv[t]))]
        if not stamps:
            raise BagContentError(f"bag '{bag_dir}' holds no whole step (the UAV's odometry and every ground truth)")
        final_stamp = stamps[-1]
    else:
        stamps = tables.steps(final_stamp)
        expected = int(sim_report["steps"]) + 1
        if len(stamps) != expected:
            raise BagContentError(f"bag has UAV odometry and ground truth for {len(stamps)} of {expected} steps")
    rec = tables.record(stamps)
    if intrinsics is None:
        intrinsics = CameraConfig().intrinsics
    uav_rows = np.array([uav[s] for s in stamps])
    pixels_true, pixels_est = np.full((len(stamps), n, 2), np.nan), np.full((len(stamps), n, 2), np.nan)
    for k, (x, y, z, yaw) in enumerate(uav_rows):
        cam_pos, r_wc = np.array([x, y, z]), camera_rotation(yaw=float(yaw))  # nadir gimbal keeps only yaw
        for rows, out in ((rec.usv, pixels_true), (rec.est, pixels_est)):
            points = np.column_stack([rows[k, :, :2], np.zeros(n)])  # hull centres on the water plane z = 0
            out[k] = project(points, cam_pos, r_wc, intrinsics)[0]
    ref_slot_rows = table_rows(ref_slot, stamps, (n, 2))
    return RecordedRun(
        record=rec,
        t_s=rec.t,
        uav_xyz=uav_rows[:, :3],
        uav_yaw=uav_rows[:, 3],
        ref_slot_xy=ref_slot_rows,
        ref_point_xy=table_rows(ref_point, stamps, (n, 2)),
        pixels_true=pixels_true,
        pixels_est=pixels_est,
        intrinsics=intrinsics,
        sim_report=sim_report,
        final_stamp_ns=final_stamp,
        slots=_infer_slots(ref_slot_rows, rec.leader_xy),
        controller_state={key: table_rows(rows, stamps, (n, 2)) for key, rows in state.items()},
        dropped_poses=dropped,
        topic_prefix=base,
    )
