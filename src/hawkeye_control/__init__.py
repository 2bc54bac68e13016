"""hawkeye_control."""
