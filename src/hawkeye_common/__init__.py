"""hawkeye_common."""
