#!/usr/bin/env python3
"""Run the whole test suite inside `.venv` (created on first use). Extra arguments go to pytest."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _venv import ROOT, exec_in_venv  # noqa: E402

# Two pytest-xdist workers (this project's test machine has two cores); tests that share fixed DDS domains stay in
# one worker (their xdist_group). `-n 0` runs in this process.
WORKERS = ["-n", "2", "--dist", "loadgroup"]

if __name__ == "__main__":
    args = sys.argv[1:]
    parallel = [] if any(a.startswith(("-n", "--numprocesses")) for a in args) else WORKERS
    exec_in_venv(["-m", "pytest", "-p", "no:cacheprovider", *parallel, "--rootdir", str(ROOT), str(ROOT / "test"),
                  *args])
