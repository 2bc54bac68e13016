"""Formation planner: topology, APF (Eq. 18-25), per-USV references and the planner node."""
