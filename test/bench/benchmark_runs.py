"""What the benchmarks' regression checks share. Each check runs a benchmark's own measuring code (benchmarks/,
importable once this module is) on a small configuration and asserts the figure it defends.

They are not in the default run: `python3 scripts/test.py -m bench` selects them (pyproject.toml's addopts has
`-m 'not bench'`; a later -m replaces it). They also carry the `slow` mark, so the quick tier (`-m "not slow"`)
leaves them out too, and one xdist group, so that they run one after another: two at once would share the
machine's two cores and skew each other's timings. They use DDS domains 170-179 (the launcher tests have 150-169,
the node tests 110-149). Not a conftest.py: the suite's own `from conftest import ...` must keep finding
test/conftest.py."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BENCHMARKS = ROOT / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

BENCH = [pytest.mark.bench, pytest.mark.slow, pytest.mark.xdist_group("bench")]


def run_benchmark(script: str, *args: str, timeout_s: float = 600.0) -> subprocess.CompletedProcess:
    """benchmarks/SCRIPT ARGS run by this interpreter (its environment inherited), output captured."""
    return subprocess.run([sys.executable, str(BENCHMARKS / script), *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout_s)


def in_process_summary(config: Path, out: Path, duration_s: float | None = None) -> dict:
    """The summary of an undisturbed in-process run of `config`: the reference a graph run's figures are held to."""
    argv = [sys.executable, "-m", "hawkeye_tools.bringup", "--in-process", "--config", str(config), "--summary",
            str(out), *(["--duration", str(duration_s)] if duration_s else [])]
    proc = subprocess.run(argv, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    return json.loads(out.read_text())
