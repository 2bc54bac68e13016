#!/usr/bin/env python3
"""`hawkeye` inspection tool (topic list/echo/hz, node list) inside `.venv`. See `--help`."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _venv import exec_in_venv  # noqa: E402

if __name__ == "__main__":
    exec_in_venv(["-m", "hawkeye_tools.cli", *sys.argv[1:]])
