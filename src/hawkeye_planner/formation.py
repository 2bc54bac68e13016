"""Formation geometry and communication topology (paper Eq. 12-13; docs/design.md, "Readings of the paper's loose
parts").

Node 0 is the virtual leader (the UAV's ground projection), nodes 1..N are the USVs. ``a_ij = 1`` means node i
can send to node j (Eq. 12), so USV j's in-neighbours are ``{i : a_ij = 1}``.
"""

from __future__ import annotations

import math
import numbers
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from hawkeye_common.config import ConfigError, param, require


class TopologyError(ValueError):
    """An adjacency matrix is malformed or has no spanning tree rooted at the leader (node 0)."""


# Paper Fig. 3: the leader sends to USV 1 and USV 2; every USV is reachable from it.
PAPER_ADJACENCY: tuple[tuple[int, ...], ...] = (
    (0, 1, 1, 0, 0),
    (0, 0, 1, 1, 0),
    (0, 1, 0, 0, 1),
    (0, 1, 0, 0, 1),
    (0, 0, 1, 1, 0),
)
# Isosceles right triangle, right-angle vertex at the leader, opening backwards (docs/design.md, "The paper's
# scenario").
PAPER_SLOTS_M: tuple[tuple[float, float], ...] = ((-5.0, -5.0), (-10.0, 10.0), (-10.0, -10.0), (-5.0, 5.0))


def _binary_square(adjacency: ArrayLike) -> np.ndarray:
    """Check shape (square, 2-D, >= 2 nodes), 0/1 entries and zero diagonal; return an int copy."""
    a = np.asarray(adjacency)
    if a.ndim != 2 or a.shape[0] != a.shape[1]:
        raise TopologyError(f"adjacency must be a square 2-D matrix, got shape {a.shape}")
    if a.shape[0] < 2:
        raise TopologyError(f"adjacency needs the leader and at least one USV (>= 2 nodes), got {a.shape[0]}")
    try:
        af = a.astype(float)
    except (TypeError, ValueError) as exc:
        raise TopologyError(f"adjacency entries must be numbers 0 or 1: {exc}") from None
    bad = np.argwhere(~((af == 0.0) | (af == 1.0)))
    if bad.size:
        where = ", ".join(f"({i},{j})={a[i, j]!r}" for i, j in bad[:5])
        raise TopologyError(f"adjacency entries must be 0 or 1; offending entries (row, col): {where}")
    ai = af.astype(int)
    diag = np.flatnonzero(np.diag(ai))
    if diag.size:
        raise TopologyError(f"adjacency diagonal must be zero (no self-loops); nonzero at nodes {diag.tolist()}")
    return ai


def validate_topology(adjacency: ArrayLike) -> np.ndarray:
    """Return the adjacency as an int array after checking it is a valid leader-follower topology.

    Raises TopologyError unless: square 2-D, entries 0/1, zero diagonal, the leader (node 0) has no
    in-neighbours (column 0 all zero) and every USV is reachable from node 0 along i->j edges.
    """
    a = _binary_square(adjacency)
    senders = np.flatnonzero(a[:, 0])
    if senders.size:
        raise TopologyError(
            f"the leader (node 0) must have no in-neighbours (column 0 all zero); nodes {senders.tolist()} send to it"
        )
    n = a.shape[0]
    reached = np.zeros(n, dtype=bool)
    reached[0] = True
    queue: deque[int] = deque([0])
    while queue:
        i = queue.popleft()
        for j in np.flatnonzero(a[i]):
            if not reached[j]:
                reached[j] = True
                queue.append(int(j))
    unreachable = np.flatnonzero(~reached)
    if unreachable.size:
        raise TopologyError(
            "no spanning tree rooted at the leader (node 0): USVs (nodes) "
            f"{unreachable.tolist()} cannot be reached from node 0 along i->j edges"
        )
    return a


def in_neighbours(adjacency: ArrayLike, j: int) -> list[int]:
    """Nodes that can send to node j: {i : a_ij = 1} (Eq. 12)."""
    a = _binary_square(adjacency)
    n = a.shape[0]
    if not (0 <= j < n):
        raise IndexError(f"node index {j} out of range for a {n}-node topology")
    return [int(i) for i in np.flatnonzero(a[:, j])]


def laplacian(adjacency: ArrayLike) -> np.ndarray:
    """Laplacian in the in-degree convention L = D_in - A^T (rows are receivers).

    (L x)_j = sum_i a_ij (x_j - x_i): row j sums the disagreement of node j with what it hears.
    """
    a = _binary_square(adjacency)
    return np.diag(a.sum(axis=0)) - a.T


def paper_laplacian(adjacency: ArrayLike) -> np.ndarray:
    """Laplacian as the paper prints it (Eq. 13 text): L = D_out - A with D_out the row sums of A."""
    a = _binary_square(adjacency)
    return np.diag(a.sum(axis=1)) - a


def _finite_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(float(value))


@dataclass(frozen=True)
class FormationConfig:
    """Formation slots (offsets from the leader, world-fixed) and the communication topology."""

    slots_m: tuple[float, ...] = param(
        [c for xy in PAPER_SLOTS_M for c in xy],
        "Flat slot offsets from the leader [x1, y1, x2, y2, ...] of USV 1..N in the map frame",
        "m",
    )
    adjacency: tuple[int, ...] = param(
        [v for row in PAPER_ADJACENCY for v in row],
        "Flat row-major (N+1)x(N+1) adjacency, node 0 = virtual leader; a_ij = 1 if node i sends to node j",
        "",
    )

    def __post_init__(self) -> None:
        slots = tuple(self.slots_m)
        require(all(_finite_number(v) for v in slots), "slots_m", f"entries must be finite numbers, got {slots!r}")
        require(len(slots) % 2 == 0, "slots_m", f"needs an even number of entries [x1, y1, ...], got {len(slots)}")
        require(len(slots) >= 2, "slots_m", "needs at least one slot (N >= 1)")
        n = len(slots) // 2
        adj = tuple(self.adjacency)
        require(all(_finite_number(v) for v in adj), "adjacency", f"entries must be numbers 0 or 1, got {adj!r}")
        require(
            len(adj) == (n + 1) ** 2,
            "adjacency",
            f"needs (N+1)^2 = {(n + 1) ** 2} entries for N = {n} slots, got {len(adj)}",
        )
        xy = np.asarray(slots, dtype=float).reshape(n, 2)
        d = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
        iu, ju = np.triu_indices(n, k=1)
        same = [(int(i) + 1, int(j) + 1) for i, j in zip(iu, ju) if d[i, j] <= 1e-9]
        require(not same, "slots_m", f"slots must be distinct; USV pairs sharing a slot: {same}")
        try:
            validate_topology(np.asarray(adj, dtype=object).reshape(n + 1, n + 1))
        except TopologyError as exc:
            raise ConfigError("adjacency", str(exc)) from None
        # ROS hands lists; store tuples of plain numbers so the frozen config stays hashable.
        object.__setattr__(self, "slots_m", tuple(float(v) for v in slots))
        object.__setattr__(self, "adjacency", tuple(int(float(v)) for v in adj))

    @property
    def n_usv(self) -> int:
        """Number of USVs N."""
        return len(self.slots_m) // 2

    @property
    def slots(self) -> np.ndarray:
        """Slot offsets delta_i as an (N, 2) array in m."""
        return np.asarray(self.slots_m, dtype=float).reshape(self.n_usv, 2)

    @property
    def adjacency_matrix(self) -> np.ndarray:
        """Adjacency as an (N+1, N+1) int array (node 0 = leader)."""
        n = self.n_usv + 1
        return np.asarray(self.adjacency, dtype=int).reshape(n, n)


def slot_positions(leader_xy: ArrayLike, slots: ArrayLike) -> np.ndarray:
    """World positions of the slots, p_A + delta_i, for a world-fixed formation; (N, 2) in m."""
    p_a = np.asarray(leader_xy, dtype=float)
    delta = np.asarray(slots, dtype=float)
    if p_a.shape != (2,):
        raise ValueError(f"leader_xy must have shape (2,), got {p_a.shape}")
    if delta.ndim != 2 or delta.shape[1] != 2:
        raise ValueError(f"slots must have shape (N, 2), got {delta.shape}")
    return p_a[None, :] + delta
