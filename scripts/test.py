#!/usr/bin/env python3
"""Run the whole test suite inside `.venv` (created on first use). Extra arguments go to pytest."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _venv import ROOT, exec_in_venv  # noqa: E402

if __name__ == "__main__":
    exec_in_venv(["-m", "pytest", "-p", "no:cacheprovider", "--rootdir", str(ROOT), str(ROOT / "test"), *sys.argv[1:]])
