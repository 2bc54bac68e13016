"""hawkeye_perception."""
