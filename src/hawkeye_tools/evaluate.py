"""Run metrics from ground truth (design.md "How results are judged"): pure, fed by the evaluator node (live) and
usable on arrays read back from a bag."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hawkeye_tools import metrics as m

BANDS_M = (0.005, 0.01, 0.02, 0.05)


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
        "final_abs_error_m": float(np.max(np.abs(errors[-1]))),
        "min_separation_m": float(m.min_separation(rec.usv[:, :, :2])),
        "saturation_fraction": float(m.saturation_fraction(rec.v[answered], rec.w[answered], v_limits, w_limits))
        if answered.any() else None,
        "perception_rms_error_m": float(m.rms_position_error(est[:, :2], true[:, :2])) if seen.any() else None,
        "heading_rms_error_rad": float(m.rms_heading_error(est[:, 2], true[:, 2])) if seen.any() else None,
        "missed_detections": int(np.count_nonzero(~seen)),
        "n_usv": n,
        "steps": int(len(rec.t)),
    }
