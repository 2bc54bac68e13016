"""Evaluation figures of a run (docs/design.md, "How results are judged"), pure numpy.

Inputs are time-aligned arrays sampled at the simulation steps: ``t`` (K,) in s, ``leader_xy`` (K, 2) the UAV's
ground projection in m, ``usv_xy`` (K, N, 2) hull centres in m (ground truth), ``slots`` (N, 2) the formation
offsets delta_i in m, expressed in the world frame ``map``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.kinematics import wrap_angle

DEFAULT_BANDS_M: tuple[float, ...] = (0.005, 0.01, 0.02, 0.05)


def _times(t: ArrayLike) -> np.ndarray:
    """Check that `t` is a non-empty, finite, non-decreasing 1-D array of seconds and return it as float."""
    ta = np.asarray(t, dtype=float)
    if ta.ndim != 1 or ta.size == 0:
        raise ValueError(f"t must be a non-empty 1-D array of seconds, got shape {ta.shape}")
    if not np.all(np.isfinite(ta)):
        raise ValueError("t must be finite")
    if np.any(np.diff(ta) < 0.0):
        raise ValueError("t must be non-decreasing")
    return ta


def _errors(errors: ArrayLike, k: int) -> np.ndarray:
    """Check that `errors` has shape (k, N, 2) and return it as float."""
    e = np.asarray(errors, dtype=float)
    if e.ndim != 3 or e.shape[0] != k or e.shape[2] != 2:
        raise ValueError(f"errors must have shape (K={k}, N, 2), got {e.shape}")
    return e


def formation_errors(leader_xy: ArrayLike, usv_xy: ArrayLike, slots: ArrayLike) -> np.ndarray:
    """Formation error e_i = p_i - (p_A + delta_i) in m, shape (K, N, 2)."""
    p_a = np.asarray(leader_xy, dtype=float)
    p = np.asarray(usv_xy, dtype=float)
    delta = np.asarray(slots, dtype=float)
    if p_a.ndim != 2 or p_a.shape[1] != 2:
        raise ValueError(f"leader_xy must have shape (K, 2), got {p_a.shape}")
    if p.ndim != 3 or p.shape[0] != p_a.shape[0] or p.shape[2] != 2:
        raise ValueError(f"usv_xy must have shape (K={p_a.shape[0]}, N, 2), got {p.shape}")
    if delta.shape != (p.shape[1], 2):
        raise ValueError(f"slots must have shape (N={p.shape[1]}, 2), got {delta.shape}")
    return p - (p_a[:, None, :] + delta[None, :, :])


def convergence_time(
    t: ArrayLike, errors: ArrayLike, band_m: float, min_tail_s: float = 20.0
) -> float | None:
    """First sample time t_c from which |e_x| and |e_y| of every USV stay <= band_m (m) to the end of the run,
    provided t_end - t_c >= min_tail_s (s); None otherwise. NaN errors count as outside the band."""
    ta = _times(t)
    e = _errors(errors, ta.size)
    if not band_m >= 0.0:
        raise ValueError(f"band_m must be >= 0, got {band_m!r}")
    inside = np.all(np.abs(e) <= band_m, axis=(1, 2))  # NaN compares False: outside
    if not inside[-1]:
        return None
    outside = np.flatnonzero(~inside)
    k_c = 0 if outside.size == 0 else int(outside[-1]) + 1
    t_c = float(ta[k_c])
    if ta[-1] - t_c < min_tail_s:
        return None
    return t_c


def convergence_times(
    t: ArrayLike, errors: ArrayLike, bands: tuple[float, ...] = DEFAULT_BANDS_M, min_tail_s: float = 20.0
) -> dict[str, float | None]:
    """convergence_time for each band (m), keyed by format(band, "g") ("0.005", "0.01", ...)."""
    return {format(b, "g"): convergence_time(t, errors, b, min_tail_s) for b in bands}


STAY_STEP_S = 0.05  # the sampling of the leader's path on which physical_bound checks that a slot can be kept


def physical_bound(
    t: ArrayLike, leader_xy: ArrayLike, slots: ArrayLike, p0: ArrayLike, v_max_mps: float = 1.5,
    band_m: float = 0.005, window_s: float = 30.0
) -> np.ndarray:
    """Earliest time (s, on the clock of `t`) from which each USV, at speed v_max_mps, could be in its moving slot
    and stay within band_m of it, shape (N,).

    T_i = min{t >= t_stay : |p_A(t) + delta_i - p_i(0)| <= v_max (t - t[0])}, with p_i(0) = p0[i] the position at
    t[0]; the crossing is interpolated linearly between samples. A USV within band_m of its slot at times a < b has
    moved |p_A(b) - p_A(a)| - 2 band_m at least, so no USV stays in its band over [a, b] when that exceeds
    v_max (b - a): t_stay is the earliest sample from which no pair of times within window_s of each other does (the
    same for every slot, as they move with the leader). NaN where the slot is never within reach."""
    ta = _times(t)
    p_a = np.asarray(leader_xy, dtype=float)
    delta = np.asarray(slots, dtype=float)
    start = np.asarray(p0, dtype=float)
    if p_a.shape != (ta.size, 2):
        raise ValueError(f"leader_xy must have shape (K={ta.size}, 2), got {p_a.shape}")
    if delta.ndim != 2 or delta.shape[1] != 2 or start.shape != delta.shape:
        raise ValueError(f"slots and p0 must both have shape (N, 2), got {delta.shape} and {start.shape}")
    if not v_max_mps > 0.0:
        raise ValueError(f"v_max_mps must be > 0, got {v_max_mps!r}")
    elapsed = ta - ta[0]
    # outrun[a]: the leader outruns v_max between sample a and a later one within the window, on samples about
    # STAY_STEP_S apart (fewer pairs checked can only make t_stay earlier: the bound stays a bound).
    stride = max(1, int(round(STAY_STEP_S / float(np.median(np.diff(ta))))) if ta.size > 1 else 1)
    ts, ps = ta[::stride], p_a[::stride]
    outrun = np.zeros(ts.size, dtype=bool)
    for lag in range(1, ts.size):
        span = ts[lag:] - ts[:-lag]
        if span.min() > window_s:
            break
        chord = np.linalg.norm(ps[lag:] - ps[:-lag], axis=1)
        outrun[:-lag] |= (chord - v_max_mps * span > 2.0 * band_m) & (span <= window_s)
    last = np.flatnonzero(outrun)
    k_stay = (int(last[-1]) + 1) * stride if last.size else 0
    # g_i(t) = distance still to cover minus reachable radius; T_i is its first zero crossing from t_stay on.
    g = np.linalg.norm(p_a[:, None, :] + delta[None, :, :] - start[None, :, :], axis=2) - v_max_mps * elapsed[:, None]
    out = np.full(delta.shape[0], np.nan)
    for i in range(delta.shape[0]):
        hits = np.flatnonzero(g[k_stay:, i] <= 0.0) + k_stay
        if hits.size == 0:
            continue
        k = int(hits[0])
        if k == k_stay:
            out[i] = ta[k]
            continue
        g0, g1 = g[k - 1, i], g[k, i]
        out[i] = ta[k - 1] + (ta[k] - ta[k - 1]) * g0 / (g0 - g1)
    return out


def min_separation(usv_xy: ArrayLike) -> float:
    """Minimum hull-centre distance (m) over all times and all pairs of USVs."""
    p = np.asarray(usv_xy, dtype=float)
    if p.ndim != 3 or p.shape[2] != 2 or p.shape[0] == 0:
        raise ValueError(f"usv_xy must have shape (K>=1, N, 2), got {p.shape}")
    if p.shape[1] < 2:
        raise ValueError(f"min_separation needs at least 2 USVs, got {p.shape[1]}")
    i, j = np.triu_indices(p.shape[1], k=1)
    return float(np.min(np.linalg.norm(p[:, i, :] - p[:, j, :], axis=2)))


def bound_paths(t: ArrayLike, leader_xy: ArrayLike, slots: ArrayLike, p0: ArrayLike, bounds: ArrayLike) -> np.ndarray:
    """Hull centres (K, N, 2) in m on the paths of the physical bound: each USV in a straight line from p0[i] at
    t[0], at constant speed, to its slot at its bound bounds[i] (s, on the clock of `t`), then in its slot. Where
    two of these come closer than the safety distance, a USV must leave its path (or wait), and the
    formation can converge at its bound only if another USV has the time to spare."""
    ta = _times(t)
    p_a = np.asarray(leader_xy, dtype=float)
    delta = np.asarray(slots, dtype=float)
    start = np.asarray(p0, dtype=float)
    end_t = np.asarray(bounds, dtype=float)
    if p_a.shape != (ta.size, 2):
        raise ValueError(f"leader_xy must have shape (K={ta.size}, 2), got {p_a.shape}")
    if delta.ndim != 2 or delta.shape[1] != 2 or start.shape != delta.shape or end_t.shape != delta.shape[:1]:
        raise ValueError(f"slots, p0 (N, 2) and bounds (N,) must agree, got {delta.shape}, {start.shape} and "
                         f"{end_t.shape}")
    if not np.all(np.isfinite(end_t)):
        raise ValueError(f"bounds must be finite, got {end_t.tolist()}")
    leader_at_end = np.column_stack([np.interp(end_t, ta, p_a[:, 0]), np.interp(end_t, ta, p_a[:, 1])])
    span = np.maximum(end_t - ta[0], 1e-12)
    frac = np.clip((ta[:, None] - ta[0]) / span[None, :], 0.0, 1.0)  # (K, N)
    on_way = start[None] + frac[..., None] * (leader_at_end + delta - start)[None]
    in_slot = p_a[:, None, :] + delta[None]
    return np.where((ta[:, None] < end_t[None, :])[..., None], on_way, in_slot)


def max_abs_error_after(t: ArrayLike, errors: ArrayLike, t0: float | None) -> float:
    """Largest |error component| (m) over samples with t >= t0 (s); NaN if t0 is None or no sample qualifies."""
    ta = _times(t)
    e = _errors(errors, ta.size)
    if t0 is None:
        return math.nan
    sel = ta >= t0
    if not np.any(sel):
        return math.nan
    return float(np.max(np.abs(e[sel])))


def steady_state_max_error(t: ArrayLike, errors: ArrayLike, window_s: float = 20.0) -> float:
    """Largest |error component| (m) over the last window_s seconds of the run (t >= t_end - window_s)."""
    ta = _times(t)
    e = _errors(errors, ta.size)
    if not window_s > 0.0:
        raise ValueError(f"window_s must be > 0, got {window_s!r}")
    return float(np.max(np.abs(e[ta >= ta[-1] - window_s])))


def steady_state_rms_error(t: ArrayLike, errors: ArrayLike, window_s: float = 20.0) -> float:
    """RMS of the error components (m) over the last window_s seconds, all USVs and both axes together."""
    ta = _times(t)
    e = _errors(errors, ta.size)
    if not window_s > 0.0:
        raise ValueError(f"window_s must be > 0, got {window_s!r}")
    return float(np.sqrt(np.mean(e[ta >= ta[-1] - window_s] ** 2)))


def control_effort(v: ArrayLike, w: ArrayLike) -> float:
    """Mean over the answered commands (one per USV per step) of v^2 + w^2, in (m/s)^2 + (rad/s)^2: the quadratic
    cost of the commands with unit weights. Unanswered steps (NaN) are left out."""
    va, wa = np.asarray(v, dtype=float), np.asarray(w, dtype=float)
    if va.shape != wa.shape:
        raise ValueError(f"v and w must have the same shape, got {va.shape} and {wa.shape}")
    ok = np.isfinite(va) & np.isfinite(wa)
    return float(np.mean(va[ok] ** 2 + wa[ok] ** 2)) if ok.any() else math.nan


def chattering(w: ArrayLike) -> float:
    """Mean |w[k+1] - w[k]| (rad/s per step) over consecutive answered steps of every USV; w has shape (K, N)."""
    wa = np.asarray(w, dtype=float)
    if wa.ndim != 2:
        raise ValueError(f"w must have shape (K, N), got {wa.shape}")
    dw = np.abs(np.diff(wa, axis=0))
    ok = np.isfinite(dw)
    return float(np.mean(dw[ok])) if ok.any() else math.nan


def saturation_fraction(
    v: ArrayLike,
    w: ArrayLike,
    v_limits: tuple[float, float] = (0.0, 1.5),
    w_limits: tuple[float, float] = (-10.0, 10.0),
    tol: float = 1e-9,
) -> float:
    """Fraction of commands (one per USV per step) with v (m/s) or w (rad/s) at or beyond a limit, within tol."""
    va = np.asarray(v, dtype=float)
    wa = np.asarray(w, dtype=float)
    if va.shape != wa.shape or va.size == 0:
        raise ValueError(f"v and w must be non-empty arrays of the same shape (K, N), got {va.shape} and {wa.shape}")
    (v_lo, v_hi), (w_lo, w_hi) = v_limits, w_limits
    if not (v_lo < v_hi and w_lo < w_hi):
        raise ValueError(f"limits must be (low, high) with low < high, got v {v_limits} and w {w_limits}")
    at_limit = (va <= v_lo + tol) | (va >= v_hi - tol) | (wa <= w_lo + tol) | (wa >= w_hi - tol)
    return float(np.count_nonzero(at_limit)) / at_limit.size


def last_seen(t: ArrayLike, est: ArrayLike) -> list[float | None]:
    """Per USV, the last time (s) the camera saw it (its estimate finite), None if never: est (K, N, >= 2)."""
    t, est = np.asarray(t, dtype=float), np.asarray(est, dtype=float)
    seen = np.all(np.isfinite(est[..., :2]), axis=-1)  # (K, N)
    return [float(t[np.flatnonzero(seen[:, i])[-1]]) if seen[:, i].any() else None for i in range(seen.shape[1])]


def _valid_rows(est: np.ndarray) -> np.ndarray:
    """Rows of an estimate array with no NaN component (a missing detection is NaN)."""
    return ~np.any(np.isnan(est), axis=1) if est.ndim == 2 else ~np.isnan(est)


def rms_position_error(est_xy: ArrayLike, true_xy: ArrayLike) -> float:
    """RMS of the Euclidean position error (m) over rows whose estimate is not NaN; NaN if none is."""
    est = np.asarray(est_xy, dtype=float)
    true = np.asarray(true_xy, dtype=float)
    if est.shape != true.shape or est.ndim != 2 or est.shape[1] != 2:
        raise ValueError(f"est_xy and true_xy must both have shape (M, 2), got {est.shape} and {true.shape}")
    ok = _valid_rows(est)
    if not np.any(ok):
        return math.nan
    return float(np.sqrt(np.mean(np.sum((est[ok] - true[ok]) ** 2, axis=1))))


def rms_heading_error(est_yaw: ArrayLike, true_yaw: ArrayLike) -> float:
    """RMS of the heading error (rad) wrapped to (-pi, pi], over samples whose estimate is not NaN; NaN if none is."""
    est = np.asarray(est_yaw, dtype=float).ravel()
    true = np.asarray(true_yaw, dtype=float).ravel()
    if est.shape != true.shape:
        raise ValueError(f"est_yaw and true_yaw must have the same length, got {est.size} and {true.size}")
    ok = _valid_rows(est)
    if not np.any(ok):
        return math.nan
    return float(np.sqrt(np.mean(wrap_angle(est[ok] - true[ok]) ** 2)))
