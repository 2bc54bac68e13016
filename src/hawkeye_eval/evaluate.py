"""Run metrics from ground truth (docs/design.md, "How results are judged"): the per-step tables, filled from the
graph's messages by the evaluator node (live), the in-process mode and `hawkeye analyze` (from a bag) alike, and
the summary computed from them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from hawkeye_common import conversions as cv
from hawkeye_common.usv import UsvLimits
from hawkeye_eval import metrics as m

BANDS_M = (0.005, 0.01, 0.02, 0.05)
TRACKED_WINDOW_S = 1.0  # a run tracks every USV to its end when each was seen within this of its last step
DEFAULT_BAND_M = BANDS_M[0]  # the paper's band, unless a scenario names another


class IncompleteRun(ValueError):
    """Ground truth is missing for some step of the run."""


@dataclass(frozen=True)
class RunRecord:
    """Time-aligned samples, one row per sim step: t (K,), leader_xy (K, 2) UAV ground projection, usv (K, N, 3)
    true [x, y, yaw], est (K, N, 3) perception estimates (NaN where not seen), v, w (K, N) commands answering
    each step (NaN where none)."""

    t: np.ndarray
    leader_xy: np.ndarray
    usv: np.ndarray
    est: np.ndarray
    v: np.ndarray
    w: np.ndarray


def table_row(table: dict[int, np.ndarray], stamp: int, width: tuple[int, ...]) -> np.ndarray:
    """The row of `stamp` in a per-stamp table, created as NaN on first use."""
    if stamp not in table:
        table[stamp] = np.full(width, np.nan)
    return table[stamp]


def table_rows(table: Mapping[int, np.ndarray], stamps: Sequence[int], width: tuple[int, ...]) -> np.ndarray:
    """(len(stamps), *width) array of the rows of `stamps`, NaN where a stamp has none."""
    nan = np.full(width, np.nan)
    return np.array([table.get(s, nan) for s in stamps]).reshape(len(stamps), *width)


class StepTables:
    """A run's per-step samples keyed by header stamp (ns), filled as messages arrive live or from a bag; a re-sent
    step simply overwrites its identical row. The evaluator node and `hawkeye analyze` both build their RunRecord
    here, so the two agree by construction."""

    def __init__(self, n_usv: int) -> None:
        self.n = n_usv
        self.leader: dict[int, np.ndarray] = {}
        self.usv: dict[int, np.ndarray] = {}
        self.est: dict[int, np.ndarray] = {}
        self.cmd: dict[int, np.ndarray] = {}

    def set_leader(self, stamp: int, xy: Sequence[float]) -> None:
        self.leader[stamp] = np.asarray(xy, dtype=float)

    def set_usv(self, stamp: int, i: int, pose: np.ndarray) -> None:
        table_row(self.usv, stamp, (self.n, 3))[i] = pose

    def set_estimate(self, stamp: int, i: int, pose: np.ndarray) -> None:
        table_row(self.est, stamp, (self.n, 3))[i] = pose

    def set_command(self, stamp: int, i: int, v: float, w: float) -> None:
        table_row(self.cmd, stamp, (self.n, 2))[i] = (v, w)

    def take_uav(self, msg: Any) -> int:
        """The UAV's ground projection from its odometry (or its CDR); returns the stamp (ns). Raises
        conversions.MessageError for bytes that are not an odometry."""
        stamp, pose, _ = cv.odometry_fields(msg)
        self.set_leader(stamp, pose[:2])
        return stamp

    def take_ground_truth(self, i: int, msg: Any) -> int:
        """USV i's true pose from its ground-truth odometry (or its CDR); returns the stamp. Raises
        conversions.MessageError for a malformed one."""
        stamp, pose, _ = cv.odometry_fields(msg)
        self.set_usv(stamp, i, cv.planar_pose(pose))
        return stamp

    def take_pose(self, i: int, msg: Any) -> int:
        """USV i's pose estimate (a PoseStamped or its CDR; a "not seen" report leaves the row NaN); returns the
        stamp. Raises conversions.MessageError for a malformed report, which is not taken."""
        stamp, frame_id, fields = cv.pose_fields(msg)
        pose = cv.pose_report(frame_id, fields)
        if pose is not None:
            self.set_estimate(stamp, i, pose)
        return stamp

    def take_ack(self, i: int, msg: Any) -> int:
        """The command USV i's controller answered a step with (its lockstep/ack); returns the stamp."""
        stamp = cv.to_ns(msg.header.stamp)
        self.set_command(stamp, i, msg.twist.linear.x, msg.twist.angular.z)
        return stamp

    def steps(self, final_stamp: int) -> list[int]:
        """Stamps up to `final_stamp` that have both the UAV's position and ground truth, ascending."""
        return sorted(s for s in self.leader if s in self.usv and s <= final_stamp)

    def record(self, stamps: Sequence[int]) -> RunRecord:
        cmd = table_rows(self.cmd, stamps, (self.n, 2))
        return RunRecord(t=np.array(stamps) * 1e-9, leader_xy=np.array([self.leader[s] for s in stamps]),
                         usv=np.array([self.usv[s] for s in stamps]), est=table_rows(self.est, stamps, (self.n, 3)),
                         v=cmd[:, :, 0], w=cmd[:, :, 1])


def evaluate_run(tables: StepTables, final_stamp: int, sim_report: Mapping[str, str], slots: np.ndarray,
                 band_m: float, limits: UsvLimits) -> dict:
    """The summary of the run that ended at `final_stamp` (ns) with the sim's report; IncompleteRun if some step
    lacks the UAV's position or ground truth."""
    stamps = tables.steps(final_stamp)
    expected = int(sim_report["steps"]) + 1
    if len(stamps) != expected:
        raise IncompleteRun(f"have ground truth for {len(stamps)} of {expected} steps")
    return run_summary(tables.record(stamps), slots, band_m, (limits.v_min_mps, limits.v_max_mps),
                       (-limits.w_max_radps, limits.w_max_radps), sim_report)


def run_summary(rec: RunRecord, slots: np.ndarray, band_m: float, v_limits: tuple[float, float],
                w_limits: tuple[float, float], sim_report: Mapping[str, str] | None) -> dict:
    """summarize() plus the sim's end-of-run report (hawkeye_common.diagnostics.RUN_COMPLETE); without one (a run
    not recorded to its end) the report's fields are None."""
    summary = summarize(rec, slots, band_m, v_limits, w_limits)
    for key, field, kind in (("stale_commands", "stale_commands", int), ("resent_steps", "resent_steps", int),
                             ("sim_time_s", "sim_time_s", float), ("stepping_wall_time_s", "wall_time_s", float),
                             ("pacing", "pacing", str)):
        summary[key] = None if sim_report is None else kind(sim_report[field])
    return summary


def _none_if_nan(x: float) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


def summarize(rec: RunRecord, slots: np.ndarray, band_m: float, v_limits: tuple[float, float],
              w_limits: tuple[float, float]) -> dict:
    """The summary's metric fields (JSON-ready)."""
    errors = m.formation_errors(rec.leader_xy, rec.usv[:, :, :2], slots)
    t_c = m.convergence_time(rec.t, errors, band_m)
    bound = m.physical_bound(rec.t, rec.leader_xy, slots, rec.usv[0, :, :2], v_limits[1])
    answered = np.all(np.isfinite(rec.v), axis=1) & np.all(np.isfinite(rec.w), axis=1)
    n = rec.usv.shape[1]
    est, true = rec.est.reshape(-1, 3), rec.usv.reshape(-1, 3)
    seen = np.all(np.isfinite(est), axis=1)
    return {
        "convergence_time_s": _none_if_nan(t_c),
        "convergence_times_s": {k: _none_if_nan(v) for k, v in m.convergence_times(rec.t, errors, BANDS_M).items()},
        "band_m": band_m,
        "physical_bound_s": _none_if_nan(float(np.nanmax(bound))) if np.any(np.isfinite(bound)) else None,
        "physical_bounds_s": [_none_if_nan(b) for b in bound],
        "max_abs_error_after_convergence_m": _none_if_nan(m.max_abs_error_after(rec.t, errors, t_c)),
        "steady_state_max_error_m": float(m.steady_state_max_error(rec.t, errors)),
        "steady_state_rms_error_m": float(m.steady_state_rms_error(rec.t, errors)),
        "control_effort": _none_if_nan(m.control_effort(rec.v, rec.w)),
        "chattering_radps_per_step": _none_if_nan(m.chattering(rec.w)),
        "final_abs_error_m": float(np.max(np.abs(errors[-1]))),
        "min_separation_m": float(m.min_separation(rec.usv[:, :, :2])),
        "saturation_fraction": float(m.saturation_fraction(rec.v[answered], rec.w[answered], v_limits, w_limits))
        if answered.any() else None,
        "perception_rms_error_m": float(m.rms_position_error(est[:, :2], true[:, :2])) if seen.any() else None,
        "heading_rms_error_rad": float(m.rms_heading_error(est[:, 2], true[:, 2])) if seen.any() else None,
        "missed_detections": int(np.count_nonzero(~seen)),
        # Every USV seen in the run's last second: none lost from the camera's view, or the control of it.
        "tracked_to_end": bool(all(s is not None and s >= rec.t[-1] - TRACKED_WINDOW_S
                                   for s in m.last_seen(rec.t, rec.est))),
        "n_usv": n,
        "steps": int(len(rec.t)),
    }
