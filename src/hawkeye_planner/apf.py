"""Artificial potential field of the formation (paper Eq. 18-25, docs/design.md, "Readings of the paper's loose parts").

Per USV i the potential is an attraction to its target (J_a = a/2 |p_i - target_i|^2, Eq. 24) and, per pair of
hulls, the short-range repulsion J_r = -(b c / 2) exp(-|h_i - h_j|^2 / c) (Eq. 24); J = J_a - J_r (Eq. 21).
Its gradient (Eq. 19/25 with the attraction taken about the slot) is

    grad_i J = a (p_i - target_i) - sum_{j != i} b (h_i - h_j) exp(-|h_i - h_j|^2 / c).

With c = 0.15 m^2 the repulsion is below 1e-5 m/s beyond 1.5 m: it only acts as collision avoidance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import param, require_positive


@dataclass(frozen=True)
class ApfConfig:
    """APF gains of Eq. (19)/(24)."""

    a: float = param(0.5, "Attraction gain a of Eq. (19)/(24): grad of J_a = a (p - target)", "1/s")
    b: float = param(5.0, "Repulsion gain b of Eq. (19)/(24)", "1/s")
    c: float = param(0.15, "Repulsion range c of Eq. (19)/(24): exp(-|d|^2 / c)", "m^2")

    def __post_init__(self) -> None:
        require_positive(self, "a", "b", "c")


def _inputs(
    points: ArrayLike,
    targets: ArrayLike,
    hulls: ArrayLike,
    valid: ArrayLike,
    repulsion_mask: ArrayLike | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Check shapes/finiteness; return float arrays with invalid rows zeroed and the pair weight matrix W."""
    p = np.asarray(points, dtype=float)
    t = np.asarray(targets, dtype=float)
    h = np.asarray(hulls, dtype=float)
    ok = np.asarray(valid)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {p.shape}")
    n = p.shape[0]
    for name, arr in (("targets", t), ("hulls", h)):
        if arr.shape != (n, 2):
            raise ValueError(f"{name} must have shape ({n}, 2) like points, got {arr.shape}")
    if ok.shape != (n,) or ok.dtype != bool:
        raise ValueError(f"valid must be a bool array of shape ({n},), got {ok.dtype} {ok.shape}")
    for name, arr in (("points", p), ("targets", t), ("hulls", h)):
        bad = np.flatnonzero(ok & ~np.isfinite(arr).all(axis=1))
        if bad.size:
            raise ValueError(f"{name} rows {bad.tolist()} are marked valid but are not finite")
    if repulsion_mask is None:
        mask = np.ones((n, n), dtype=bool)
    else:
        mask = np.asarray(repulsion_mask)
        if mask.shape != (n, n) or mask.dtype != bool:
            raise ValueError(f"repulsion_mask must be a bool array of shape ({n}, {n}), got {mask.dtype} {mask.shape}")
    # Invalid rows may hold NaN; zero them so they cannot leak into valid rows through 0 * NaN.
    p = np.where(ok[:, None], p, 0.0)
    t = np.where(ok[:, None], t, 0.0)
    h = np.where(ok[:, None], h, 0.0)
    w = mask & ok[:, None] & ok[None, :] & ~np.eye(n, dtype=bool)
    return p, t, h, ok, w


def apf_gradient(
    points: ArrayLike,
    targets: ArrayLike,
    hulls: ArrayLike,
    valid: ArrayLike,
    cfg: ApfConfig,
    repulsion_mask: ArrayLike | None = None,
    held: ArrayLike | None = None,
) -> np.ndarray:
    """grad_i J for every USV, (N, 2) in m/s when a, b are in 1/s (Eq. 19/25).

    points: (N, 2) points attracted to `targets` (N, 2), e.g. hull centres and slots. hulls: (N, 2) hull centres
    used for the pairwise repulsion. valid: (N,) bool, USVs currently seen; invalid USVs feel no forces and their
    rows are NaN. repulsion_mask[i, j] True: USV j repels USV i (default: all pairs). held: (N, 2) where an invalid
    USV is taken to be (its last seen position; NaN = unknown): it still repels the others from there.
    """
    p, t, h, ok, w = _inputs(points, targets, hulls, valid, repulsion_mask)
    if held is not None:
        kept = np.asarray(held, dtype=float)
        if kept.shape != h.shape:
            raise ValueError(f"held must have shape {h.shape} like hulls, got {kept.shape}")
        exerts = ~ok & np.isfinite(kept).all(axis=1)
        h = np.where(exerts[:, None], kept, h)
        mask = np.ones_like(w) if repulsion_mask is None else np.asarray(repulsion_mask)
        w = w | (mask & ok[:, None] & exerts[None, :])
    d = h[:, None, :] - h[None, :, :]  # d_ij = h_i - h_j
    k = np.where(w, cfg.b * np.exp(-np.sum(d * d, axis=-1) / cfg.c), 0.0)
    grad = cfg.a * (p - t) - np.einsum("ij,ijk->ik", k, d)  # Eq. (25)
    grad[~ok] = np.nan
    return grad


def potential(
    points: ArrayLike,
    targets: ArrayLike,
    hulls: ArrayLike,
    valid: ArrayLike,
    cfg: ApfConfig,
    repulsion_mask: ArrayLike | None = None,
) -> float:
    """J = sum_i J_a(p_i - target_i) - sum_{i<j} J_r(h_i - h_j) over valid USVs (Eq. 21-24), in m^2/s.

    Each unordered pair counts once, so with points == hulls the total derivative of J with respect to USV i's
    position equals apf_gradient's row i. A gradient field with an asymmetric repulsion mask has no potential,
    so the mask must be symmetric here.
    """
    p, t, h, ok, w = _inputs(points, targets, hulls, valid, repulsion_mask)
    if not np.array_equal(w, w.T):
        raise ValueError("potential needs a symmetric repulsion_mask: an asymmetric one defines no potential")
    j_a = 0.5 * cfg.a * np.sum((p - t)[ok] ** 2)  # Eq. (24), J_a
    iu, ju = np.triu_indices(p.shape[0], k=1)
    sel = w[iu, ju]
    d2 = np.sum((h[iu[sel]] - h[ju[sel]]) ** 2, axis=-1)
    j_r = np.sum(-0.5 * cfg.b * cfg.c * np.exp(-d2 / cfg.c))  # Eq. (24), J_r
    return float(j_a - j_r)  # Eq. (21)
