"""hawkeye_sim."""
