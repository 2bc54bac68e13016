"""Neighbour claims: the pixels of a hull's patch that belong to other hulls close by, and the white it shares with
a touching one."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from hawkeye_common.appearance import HullAppearance
from hawkeye_perception.segmentation import KERNEL_3X3, Box, Seeds, components_holding
from hawkeye_perception.unmixing import Mixing, unmixed

# Hull fraction from which a pixel joins another hull's region when this hull's support leaves it out: sea pixels
# with sensor noise unmix to a few hundredths, a hull's faint edge (which one pixel's growth takes) to anything.
_CLAIM_FRACTION = 0.3


def claims(i: int, hulls: Sequence[HullAppearance], seeds: Sequence[Seeds], image: np.ndarray, sea: np.ndarray,
          box: Box, reach: int, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Masks over the patch `box` (r0, r1, c0, c1) of the pixels that belong to other hulls rather than to hull
    i (each other hull's pixels grown by one pixel, its faint anti-aliased edge, where they are not hull i's),
    and of the white that hull i shares with a touching neighbour.

    A hull's blob is the 8-connected region of pixels its colours explain (against `sea`, within `tolerance`) with
    at least _CLAIM_FRACTION of hull that holds its seeds: body, bow patch and the boundary between them. Hulls apart
    by a few pixels of sea have disjoint blobs. Touching ones share the pixels both explain: the white of their
    bow patches stays hull i's (its rectangle sorts out a neighbour's), anything hull i takes for more body
    than marker goes to the neighbour (the mixes along its edge, which would tilt hull i's axis). A
    neighbour's seeds up to `reach` px outside the patch count, so that its bow patch in the patch is claimed
    while its body is not in it.
    """
    r0, r1, c0, c1 = box
    claimed = np.zeros((r1 - r0, c1 - c0), dtype=bool)
    shared = np.zeros_like(claimed)
    for j in range(len(hulls)):
        if j == i:
            continue
        rows, cols = seeds[j]
        near = (rows >= r0 - reach) & (rows < r1 + reach) & (cols >= c0 - reach) & (cols < c1 + reach)
        if not near.any():
            continue
        rows, cols = rows[near], cols[near]
        # Both blobs are found in the patch and hull j's seeds' box together, then cut back to the patch.
        b0, b1 = min(r0, int(rows.min())), max(r1, int(rows.max()) + 1)
        d0, d1 = min(c0, int(cols.min())), max(c1, int(cols.max()) + 1)
        q = image[b0:b1, d0:d1].astype(np.float64) - sea
        theirs, _ = blob(hulls[j], (rows, cols), q, sea, b0, d0, tolerance)
        ours, f = blob(hulls[i], seeds[i], q, sea, b0, d0, tolerance)
        white = f[..., 1] >= f[..., 0]
        ours &= ~theirs | white
        grown = (cv2.dilate((theirs & ~ours).astype(np.uint8), KERNEL_3X3) > 0) & ~ours
        claimed |= grown[r0 - b0:r1 - b0, c0 - d0:c1 - d0]
        shared |= (ours & theirs)[r0 - b0:r1 - b0, c0 - d0:c1 - d0]
    return claimed, shared


def blob(hull: HullAppearance, seeds: Seeds, q: np.ndarray, sea: np.ndarray, r0: int, c0: int, tolerance: float
         ) -> tuple[np.ndarray, np.ndarray]:
    """The hull's blob (see claims) over a box (q: its colours minus `sea`; rows r0.., columns c0..; empty
    without seeds there), and the box's fractions (H, W, 2) of body and marker in the hull's colours."""
    rows, cols = seeds
    h, w = q.shape[:2]
    f, explained = unmixed(q, Mixing.of(hull, sea), tolerance)
    inside = (rows >= r0) & (rows < r0 + h) & (cols >= c0) & (cols < c0 + w)
    if not inside.any():
        return np.zeros((h, w), dtype=bool), f
    rows, cols = rows[inside] - r0, cols[inside] - c0
    held = explained & (np.clip(f, 0.0, 1.0).sum(axis=2) >= _CLAIM_FRACTION)
    held[rows, cols] = True
    return components_holding(held.astype(np.uint8), (rows, cols)), f
