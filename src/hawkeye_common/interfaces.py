"""What the stages tell each other, as plain numpy data (no ROS types): hawkeye_common.conversions turns these into
messages and back, so the pure cores never see a message."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hawkeye_common.constants import G_MPS2


@dataclass(frozen=True)
class UavObservation:
    """What the UAV knows of itself: position (3,), velocity (3,), attitude (roll, pitch, yaw), and the horizontal
    acceleration implied by the attitude (Eq. 9: x_dd = g pitch, y_dd = -g roll)."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray
    attitude: tuple[float, float, float]

    @property
    def acceleration_xy(self) -> np.ndarray:
        roll, pitch, _ = self.attitude
        return np.array([G_MPS2 * pitch, -G_MPS2 * roll])


@dataclass(frozen=True)
class Reference:
    """One USV's reference at `stamp_ns` (world frame, m and m/s).

    `point`/`velocity`: where the controlled point (l ahead of the hull centre) must be and the feed-forward
    velocity for it (leader motion minus the APF gradient, Eq. 35); `slot`/`slot_velocity`: the formation slot
    P_A + delta_i itself, for inspection and evaluation; `intercept`: where the control point can meet its reference
    soonest at full speed (a third joint, absent when unknown). For keeping clear of the other USVs, the hull states
    [x, y, yaw, vx, vy, yaw rate] (m, rad, m/s, rad/s; world frame) as the camera saw them this frame: `own` (6,),
    this USV's (None when it was not seen), and `neighbours` (K, 6), the other USVs seen near it, which keep clear of
    it as it keeps clear of them; `shares` (K,): this USV's share of avoiding each neighbour (0.5: half each; 1: it
    gives way, the neighbour standing on; 0: it stands on); `obstacles` (M, 2): where USVs not seen were last seen,
    which this one keeps clear of alone; `neighbour_ids`, `obstacle_ids`: their 0-based indices.
    """

    stamp_ns: int
    point: np.ndarray
    velocity: np.ndarray
    slot: np.ndarray
    slot_velocity: np.ndarray
    intercept: np.ndarray | None = None
    own: np.ndarray | None = None
    neighbours: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    shares: np.ndarray = field(default_factory=lambda: np.zeros(0))
    obstacles: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    neighbour_ids: tuple[int, ...] = ()
    obstacle_ids: tuple[int, ...] = ()
