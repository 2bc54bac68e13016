#!/usr/bin/env python3
"""Run a scenario end to end (the paper's by default) inside `.venv`. See `--help`."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _venv import exec_in_venv  # noqa: E402

if __name__ == "__main__":
    exec_in_venv(["-m", "hawkeye_tools.bringup", *sys.argv[1:]])
