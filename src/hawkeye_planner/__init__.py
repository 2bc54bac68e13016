"""hawkeye_planner."""
