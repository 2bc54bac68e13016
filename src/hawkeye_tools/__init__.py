"""hawkeye_tools."""
