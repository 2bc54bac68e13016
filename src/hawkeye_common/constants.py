"""Physical constants every stage uses (SI units)."""

G_MPS2 = 9.80665  # standard gravity: the UAV's Eq. (9), the planner's reading of its attitude, the sea, the hulls
