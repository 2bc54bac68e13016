"""Physical constants every stage uses (SI units)."""

# Gravity: the UAV's Eq. (9) and the planner's reading of its attitude, the sea's dispersion and drift force, the
# Otter's thrust limits. 9.81 m/s^2 as in Fossen's MSS toolbox, which the hull and sea models follow.
G_MPS2 = 9.81
