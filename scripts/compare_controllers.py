#!/usr/bin/env python3
"""The controller comparison of docs/controller-comparison.md (fuzzy adaptive SMC against a plain SMC and a
proportional law) inside `.venv`. See `--help`."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _venv import exec_in_venv  # noqa: E402

if __name__ == "__main__":
    exec_in_venv(["-m", "hawkeye_eval.compare", *sys.argv[1:]])
